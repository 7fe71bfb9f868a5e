"""Bounded load benchmark of the service under heavy work (loopback only, stops by itself in about 20 s).

40 concurrent heavy RunScenario calls (60 s of the periodic Model 1 closed loop each) while one client calls
ComputeTrim in a loop: its latency percentiles beside the same calls on the idle server (the baseline, same
run), the server's peak RSS, and how long SIGTERM takes to exit with a 2 s drain while the 40 are running.

    .venv/bin/python bench/service_load.py
"""
import os
import signal
import subprocess
import sys
import threading
import time

import grpc

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests", "python"))
from conftest import Server  # noqa: E402
from hawkmoth_client import Client, pb  # noqa: E402

HEAVY, TRIMS = 40, 200


def percentiles(xs):
    xs = sorted(xs)
    return {p: xs[min(len(xs) - 1, int(p / 100 * len(xs)))] * 1e3 for p in (50, 90, 99)}


def trims(c, n):
    lat = []
    for _ in range(n):
        t0 = time.perf_counter()
        c.trim()
        lat.append(time.perf_counter() - t0)
    return lat


def main():
    srv = Server("--drain", "2")
    rss_peak = [0]
    stop = threading.Event()

    def watch():
        while not stop.is_set():
            rss_peak[0] = max(rss_peak[0], srv.rss_kib())
            time.sleep(0.05)

    threading.Thread(target=watch, daemon=True).start()
    with Client(srv.target) as c:
        idle = percentiles(trims(c, TRIMS))
        spec = pb.ScenarioSpec(fidelity=pb.FIDELITY_PERIODIC, u_ref=0.3, duration=60.0, decimate=30)
        calls = [c._ctl.RunScenario(pb.RunScenarioRequest(scenario=spec), timeout=120) for _ in range(HEAVY)]
        time.sleep(1.0)
        loaded = percentiles(trims(c, TRIMS))
        code, took = srv.stop(timeout=15)
        stop.set()
        for call in calls:
            call.cancel()
    print(f"ComputeTrim latency (ms), idle server:         p50 {idle[50]:.2f}  p90 {idle[90]:.2f}  p99 {idle[99]:.2f}")
    print(f"ComputeTrim latency (ms), {HEAVY} heavy scenarios: p50 {loaded[50]:.2f}  p90 {loaded[90]:.2f}  p99 {loaded[99]:.2f}"
          f"  (p99 ratio {loaded[99] / idle[99]:.1f}x)")
    print(f"server peak RSS {rss_peak[0] / 1024:.1f} MiB; SIGTERM under load: exit code {code} after {took:.2f} s (drain 2 s)")


if __name__ == "__main__":
    main()

"""The cost of one closed-loop run by each path, and the Dask speed-up from 1 to 2 workers. Bounded: a few
tens of runs per path, loopback only. The scenario is hawkmoth.studies.DEFAULT_SCENARIO (Model 2 from its
exact hover, the beat-map servo, a 0.3 m/s horizontal step, 5 s).

    .venv/bin/python bench/studies.py      # after ./test.sh (or: cargo build --release, cargo xtask fmu,
                                           # pip install ./clients/python "./python[studies]")
"""
import os
import sys
import time

import hawkmoth
from hawkmoth.studies import DEFAULT_SCENARIO, Normal, monte_carlo

ROOT = os.path.join(os.path.dirname(__file__), "..")
sys.path.insert(0, os.path.join(ROOT, "tests", "python"))
N = 20


def per_run(fn, n=N):
    t0 = time.perf_counter()
    for i in range(n):
        fn(i)
    return (time.perf_counter() - t0) / n


def wing(i):
    return 4.7e-5 * (0.95 + 0.1 * i / N)


def main():
    native = per_run(lambda i: hawkmoth.scenario(params={"wing_mass": wing(i)}, samples=False, **DEFAULT_SCENARIO))
    print(f"native package: {native * 1e3:.0f} ms per run, {1 / native:.1f} runs/s on one core")

    from conftest import Server
    from hawkmoth_client import Client

    srv = Server()
    try:
        with Client(srv.target) as c:
            c.sweep("wing_mass", [wing(i) for i in range(2)], model="m2", w_ref=0.3, duration=5.0)  # warm
            t0 = time.perf_counter()
            rows = c.sweep("wing_mass", [wing(i) for i in range(N)], model="m2", w_ref=0.3, duration=5.0)
            grpc_s = (time.perf_counter() - t0) / N
        cores = os.cpu_count() or 1
        print(f"gRPC RunSweep ({len(rows)} values, the server's pool on {cores} cores): {grpc_s * 1e3:.0f} ms per run"
              f" wall, {1 / grpc_s / cores:.1f} runs/s per core")
    finally:
        srv.stop()

    from fmpy import simulate_fmu

    fmu = os.path.join(ROOT, "target", "fmu", "fmi2", "HawkmothClosedLoop.fmu")
    if os.path.exists(fmu):
        fmu_s = per_run(lambda i: simulate_fmu(fmu, stop_time=5.0, output_interval=0.01, step_size=1 / 3000,
                                               start_values={"model": 2, "wing_mass": wing(i), "w_ref": 0.3}), n=5)
        print(f"fmpy + HawkmothClosedLoop.fmu (5 s at the 1/3000 s grid): {fmu_s * 1e3:.0f} ms per run, "
              f"{1 / fmu_s:.1f} runs/s on one core; ratio to the native package {fmu_s / native:.1f}")
    else:
        print("no FMU built (cargo xtask fmu): fmpy path skipped")

    from dask.distributed import Client as DaskClient, LocalCluster

    spread = {"wing_mass": Normal(4.7e-5, 0.05, relative=True)}
    walls = {}
    for workers in (1, 2):
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
                DaskClient(cl) as dc:
            monte_carlo(spread, n=4, seed=0, client=dc, progress=False)  # start the workers' imports
            t0 = time.perf_counter()
            monte_carlo(spread, n=60, seed=0, client=dc, chunk_size=5, progress=False)
            walls[workers] = time.perf_counter() - t0
        print(f"monte_carlo, 60 runs on {workers} worker(s): {walls[workers]:.1f} s")
    print(f"speed-up 1 -> 2 workers: {walls[1] / walls[2]:.2f}")
    print(f"10^6 runs at {native * 1e3:.0f} ms each: {1e6 * native / 3600:.0f} core-hours, "
          f"{1e6 * native / 3600 / 100:.1f} h on 100 workers")


if __name__ == "__main__":
    main()

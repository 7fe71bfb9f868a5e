"""Monte Carlo runs per second per Dask worker, this checkout's native package against another's, in one
invocation: the default study (hawkmoth.studies.DEFAULT_SCENARIO: Model 2 from its exact hover, the beat-map
servo, a 0.3 m/s horizontal step, 5 s; the wing mass spread 5 % about 4.7e-5 kg) on one worker process,
alternating between the two packages' virtual environments, so that the machine's drift falls on both alike.

    .venv/bin/python bench/monte_carlo.py                          # this checkout alone
    .venv/bin/python bench/monte_carlo.py /path/to/other/.venv     # and beside another build
Bounded: 3 rounds of 24 runs per package, one worker, loopback only.
"""
import os
import subprocess
import sys

RUNS, ROUNDS = 24, 3

ONE = r"""
import time
from dask.distributed import Client, LocalCluster
from hawkmoth.studies import Normal, monte_carlo
spread = {"wing_mass": Normal(4.7e-5, 0.05, relative=True)}
with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cl, Client(cl) as dc:
    monte_carlo(spread, n=2, seed=1, client=dc, progress=False)  # the worker's imports
    t0 = time.perf_counter()
    monte_carlo(spread, n=%d, seed=0, client=dc, chunk_size=4, progress=False)
    print(%d / (time.perf_counter() - t0))
""" % (RUNS, RUNS)


def rate(python):
    out = subprocess.run([python, "-c", ONE], check=True, capture_output=True, text=True).stdout
    return float(out.strip().splitlines()[-1])


def main():
    here = sys.executable
    other = os.path.join(sys.argv[1], "bin", "python") if len(sys.argv) > 1 else None
    rates = {"this checkout": [], "other": []}
    for r in range(ROUNDS):
        rates["this checkout"].append(rate(here))
        if other:
            rates["other"].append(rate(other))
        print(f"round {r + 1}: " + ", ".join(f"{k} {v[-1]:.2f} runs/s" for k, v in rates.items() if v), flush=True)
    med = {k: sorted(v)[len(v) // 2] for k, v in rates.items() if v}
    for k, v in med.items():
        print(f"{k}: median {v:.2f} runs/s per worker ({RUNS} runs, {ROUNDS} rounds)")
    if other:
        print(f"ratio this/other: {med['this checkout'] / med['other']:.2f}")


if __name__ == "__main__":
    main()

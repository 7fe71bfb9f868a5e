"""fmpy driving the closed-loop FMU for 10 s at a 1 ms communication step, beside `hawkmoth scenario` for
the same run (the periodic model, 100 RK4 steps per beat, sampled control). Bounded: one run of each,
repeated 3 times; prints the best wall time of each and their ratio.

    .venv/bin/python bench/fmu.py        # after `cargo xtask fmu`
"""
import os
import subprocess
import time

from fmpy import simulate_fmu

ROOT = os.path.join(os.path.dirname(__file__), "..")
FMU = os.path.join(ROOT, "target", "fmu", "fmi2", "HawkmothClosedLoop.fmu")
CLI = os.path.join(ROOT, "target", "release", "hawkmoth")


def best(fn, n=3):
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


fmu_s = best(lambda: simulate_fmu(FMU, stop_time=10.0, output_interval=0.001, step_size=0.001, start_values={"u_ref": 0.5}))
cli_s = best(lambda: subprocess.run([CLI, "scenario", "--command", "u_ref=0.5", "--fidelity", "periodic", "--control-update",
                                     "step", "--duration", "10", "--decimate", "3", "--csv", os.devnull], check=True,
                                    capture_output=True))
print(f"fmpy + HawkmothClosedLoop.fmu, 10 s at 1 ms: {fmu_s * 1e3:.0f} ms ({10 / fmu_s:.0f}x real time)")
print(f"hawkmoth scenario, same run:                 {cli_s * 1e3:.0f} ms ({10 / cli_s:.0f}x real time)")
print(f"ratio fmpy/CLI: {fmu_s / cli_s:.1f}")

# The plant alone, open loop from hover, 1 s (longer and the unstable hover leaves the model's domain):
# model exchange integrated by fmpy's CVode beside co-simulation's internal RK4 (100 steps per beat).
PLANT = os.path.join(ROOT, "target", "fmu", "fmi2", "HawkmothPlant.fmu")
me_s = best(lambda: simulate_fmu(PLANT, fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-8, stop_time=1.0,
                                 output_interval=1 / 3000, start_values={"model": 2}))
cs_s = best(lambda: simulate_fmu(PLANT, stop_time=1.0, output_interval=1 / 3000, start_values={"model": 2}))
print(f"HawkmothPlant 1 s, model exchange (CVode, rtol 1e-8): {me_s * 1e3:.0f} ms; co-simulation: {cs_s * 1e3:.0f} ms;"
      f" ratio ME/CS {me_s / cs_s:.1f}")

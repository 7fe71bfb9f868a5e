"""Simulate HawkmothClosedLoop.fmu for a 0.5 m/s forward-speed step with fmpy and plot it (Fig. 5.10).

    cargo xtask fmu
    python clients/python/examples/fmu_closed_loop_step.py [path/to/HawkmothClosedLoop.fmu]
Writes fmu_closed_loop_step.csv, and fmu_closed_loop_step.png if matplotlib is installed.
"""
import sys

import numpy as np
from fmpy import simulate_fmu
from fmpy.util import write_csv

path = sys.argv[1] if len(sys.argv) > 1 else "target/fmu/fmi2/HawkmothClosedLoop.fmu"
# Every input of the FMU over time (fmpy warns of any it is not given): u_ref steps to 0.5 m/s at 0.5 s, in
# still air (the wind inputs stay zero).
step = np.array([(0.0, 0.0, 0.0, 0.0, 0.0, 0.0), (0.5, 0.0, 0.0, 0.0, 0.0, 0.0), (0.5, 0.5, 0.0, 0.0, 0.0, 0.0),
                 (5.0, 0.5, 0.0, 0.0, 0.0, 0.0)],
                dtype=[("time", float), ("u_ref", float), ("w_ref", float), ("theta_ref", float),
                       ("wind_horizontal", float), ("wind_vertical", float)])
r = simulate_fmu(path, stop_time=5.0, output_interval=0.001, input=step,
                 output=["u", "w", "theta", "q", "u_beat_mean", "phi_0", "alpha_m", "alpha_0"])
write_csv("fmu_closed_loop_step.csv", r)
print(f"u at the end: {r['u'][-1]:.3f} m/s in the beat, {r['u_beat_mean'][-1]:.3f} m/s over the last beat (command 0.5)")
try:
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit(0)
fig, ax = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
ax[0].plot(r["time"], r["u"], alpha=0.35, lw=0.6, label="u, in the beat")
ax[0].plot(r["time"], r["u_beat_mean"], lw=1.8, label="u_beat_mean"); ax[0].set_ylabel("u (m/s)"); ax[0].legend()
ax[1].plot(r["time"], np.degrees(r["theta"])); ax[1].set_ylabel("theta (deg)")
ax[2].plot(r["time"], np.degrees(r["alpha_m"])); ax[2].set_ylabel("alpha_m (deg)"); ax[2].set_xlabel("time (s)")
fig.savefig("fmu_closed_loop_step.png", dpi=120)

"""Run HawkmothLoop.ssp, the plant and controller FMUs as one SSP 1.0 system, in libcosim (the Open
Simulation Platform's master, `pip install libcosimpy`): Model 2 flown by its beat-map LQ servo through a
0.3 m/s horizontal-speed step, at the system's 1 ms master step, for its 5 s default experiment.

    cargo xtask fmu
    .venv/bin/python clients/python/examples/ssp_libcosim.py [--plot w.png] [--verbose]

libcosim counts time in whole nanoseconds, and the 1/30 s wing beat is not a whole number of them, so no
master step divides the beat exactly: the beat-map servo then updates at the first communication point
after each beat (up to 2/3 ms late at 1 ms), which the controller FMU says once in a warning. libcosim's
own log is quiet here unless `--verbose`.
"""
import argparse
import os
import tempfile
import zipfile

import numpy as np
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver

SSP = "target/fmu/HawkmothLoop.ssp"
STATES = ["u", "w", "theta", "q", "w_beat_mean"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ssp", default=SSP, help=f"the system (default {SSP})")
    ap.add_argument("--duration", type=float, default=5.0, help="simulated time (s, default 5)")
    ap.add_argument("--plot", help="draw w and its beat mean to this image (needs matplotlib)")
    ap.add_argument("--verbose", action="store_true", help="show libcosim's log (warnings and above)")
    a = ap.parse_args()
    log_output_level(CosimLogLevel.WARNING if a.verbose else CosimLogLevel.ERROR)
    if not os.path.exists(a.ssp):
        raise SystemExit(f"{a.ssp} not found: run `cargo xtask fmu` first")
    with tempfile.TemporaryDirectory() as d:
        with zipfile.ZipFile(a.ssp) as z:
            z.extractall(d)
        ex = CosimExecution.from_ssp_file(d)
        plant = next(s.index for s in ex.slave_infos() if s.name.decode() == "plant")
        vr = {v.name.decode(): v.reference for v in ex.slave_variables(plant)}
        obs = CosimObserver.create_last_value()
        ex.add_observer(obs)
        step = 1e-3  # the system's master step (its OSP annotation)
        rows = []
        for _ in range(int(round(a.duration / step))):
            if not ex.step():
                raise SystemExit("libcosim stopped the run (run with --verbose to see why)")
            rows.append(obs.last_real_values(plant, [vr[s] for s in STATES]))
    x = np.array(rows)
    t = step * np.arange(1, len(x) + 1)
    last = t > t[-1] - 1.0
    print(f"{len(x)} steps of {step * 1e3:g} ms to t = {t[-1]:g} s")
    print(f"w over the last second: mean of the samples {x[last, 1].mean():.4f} m/s, "
          f"w_beat_mean at the end {x[-1, 4]:.4f} m/s (command 0.3 m/s)")
    print(f"u {x[-1, 0]:+.4f} m/s, theta {x[-1, 2]:.4f} rad at the end (in the beat: they ripple at 30 Hz)")
    if a.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(8, 3), layout="constrained")
        ax.plot(t, x[:, 1], color="C1", alpha=0.35, lw=0.6, label="w, in the beat")
        ax.plot(t, x[:, 4], color="C1", lw=1.8, label="w_beat_mean")
        ax.axhline(0.3, color="0.35", ls="--", lw=1, label="command")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("w (m/s)")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
        fig.savefig(a.plot, dpi=120)
        print(f"wrote {a.plot}")


if __name__ == "__main__":
    main()

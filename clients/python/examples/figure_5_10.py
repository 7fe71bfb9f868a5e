"""Figure 5.10 of the thesis: a 0.5 m/s forward-speed command on the linear, averaged and time-periodic
Model 1, through the gRPC service. Writes figure_5_10.csv, and figure_5_10.png if matplotlib is installed.

    hawkmoth serve &                      # or: cargo run --release -p hawkmoth-service -- serve
    python clients/python/examples/figure_5_10.py [127.0.0.1:50051]
"""
import csv
import sys

from hawkmoth_client import Client

target = sys.argv[1] if len(sys.argv) > 1 else "127.0.0.1:50051"
with Client(target) as c:
    runs = {f: c.scenario(u=0.5, fidelity=f, duration=5.0) for f in ("linear", "averaged", "periodic")}

with open("figure_5_10.csv", "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["fidelity", "time", "u", "theta", "q", "phi_0", "alpha_0"])
    for name, r in runs.items():
        for k in range(len(r["time"])):
            w.writerow([name, r["time"][k], r["u"][k], r["theta"][k], r["q"][k], r["phi_0"][k], r["alpha_0"][k]])
for name, r in runs.items():
    s = r["summary"]
    print(f"{name:>9}: followed={s.followed} final mean u={s.final_mean[0]:.3f} m/s")

try:
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit(0)
fig, ax = plt.subplots(figsize=(8, 4))
for name, r in runs.items():
    ax.plot(r["time"], r["u"], label=name, lw=1)
ax.set(xlabel="time (s)", ylabel="u (m/s)", title="Forward speed (0.5 m/s) command following (Fig. 5.10)")
ax.legend()
fig.savefig("figure_5_10.png", dpi=120)

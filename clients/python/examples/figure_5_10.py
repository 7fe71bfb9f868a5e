"""Figure 5.10 of the thesis: a 0.5 m/s climb-speed (u) command on the linear, averaged and time-periodic
Model 1, through the gRPC service. Writes figure_5_10.csv, and figure_5_10.png if matplotlib is installed.

    hawkmoth serve &                      # or: cargo run --release -p hawkmoth-service -- serve
    python clients/python/examples/figure_5_10.py [127.0.0.1:50051]
"""
import csv
import sys

from hawkmoth_client import Client

target = sys.argv[1] if len(sys.argv) > 1 else "127.0.0.1:50051"
with Client(target) as c:
    runs = {f: c.scenario(u_ref=0.5, fidelity=f, duration=5.0) for f in ("linear", "averaged", "periodic")}

with open("figure_5_10.csv", "w", newline="") as f:
    w = csv.writer(f)
    cols = ["time", "d_u", "d_theta", "d_q", "d_phi_0", "d_alpha_0"]  # deviations from the hover trim
    w.writerow(["fidelity", *cols])
    for name, r in runs.items():
        for k in range(len(r["time"])):
            w.writerow([name, *(r[c][k] for c in cols)])
for name, r in runs.items():
    s = r["summary"]
    print(f"{name:>9}: followed={s.followed} last-second mean d_u={s.final_mean_deviation['d_u']:.3f} m/s")

try:
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit(0)
fig, ax = plt.subplots(figsize=(8, 4))
for name, r in runs.items():
    ax.plot(r["time"], r["d_u"], label=name, lw=1)
ax.set(xlabel="time (s)", ylabel="climb speed deviation d_u (m/s)", title="Climb speed (0.5 m/s) command following (Fig. 5.10)")
ax.legend()
fig.savefig("figure_5_10.png", dpi=120)

"""Monte Carlo robustness of the hover controller: does the beat-map LQ servo, designed on the nominal
hawkmoth (Model 2, 47 mg wings), fly vehicles whose parameters spread as a real build and a real day do?

    python python/examples/monte_carlo.py --n 500 --seed 1 --out /tmp/mc           # a LocalCluster
    python python/examples/monte_carlo.py --scheduler tcp://10.0.0.5:8786            # an existing cluster
    python python/examples/monte_carlo.py --n 500 --seed 1 --out docs/figures --overwrite  # docs/python.md's figure

The spread (one standard deviation, or a uniform range), and why:
  - wing_mass        normal, 5 %  : hand-laid membrane wings vary in mass run to run;
  - body_mass        normal, 3 %  : payload and glue;
  - body_inertia_y   normal, 10 % : the pitch inertia of a soft body is known only roughly;
  - hinge_offset     normal, 5 %  : assembly tolerance of the wing root;
  - air_density      uniform 1.16-1.29 kg/m3 : sea level between 30 and 0 deg C.
Each run: the nominal design flown on the drawn vehicle from that vehicle's own exact hover, a 0.3 m/s
horizontal step for 5 s (hawkmoth.studies.DEFAULT_SCENARIO). Prints the success rate with its 95 % Wilson
interval, the verdicts, and how much each parameter matters; writes the rows as CSV and a plot.
"""
import argparse
import os
import time

import hawkmoth
from hawkmoth.studies import Normal, Uniform, importance, monte_carlo, success_rate


def spread():
    nominal = {p["name"]: p["default"] for p in hawkmoth.parameters()}
    return {
        "wing_mass": Normal(nominal["wing_mass"], 0.05, relative=True),
        "body_mass": Normal(nominal["body_mass"], 0.03, relative=True),
        "body_inertia_y": Normal(nominal["body_inertia_y"], 0.10, relative=True),
        "hinge_offset": Normal(nominal["hinge_offset"], 0.05, relative=True),
        "air_density": Uniform(1.16, 1.29),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=500, help="runs (default 500)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--scheduler", help="address of an existing dask scheduler (default: a LocalCluster)")
    ap.add_argument("--out", default=".", help="folder for monte_carlo.csv and monte_carlo.png")
    ap.add_argument("--overwrite", action="store_true", help="replace monte_carlo.csv/.png if they exist")
    a = ap.parse_args()
    # Refused before the study, not after it: a tracked figure (docs/figures) is replaced only when asked.
    existing = [f for f in ("monte_carlo.csv", "monte_carlo.png") if os.path.exists(os.path.join(a.out, f))]
    if existing and not a.overwrite:
        ap.error(f"{os.path.join(a.out, existing[0])} exists: give --overwrite to replace it, or another --out")
    client = None
    if a.scheduler:
        from dask.distributed import Client

        client = Client(a.scheduler)
    t0 = time.perf_counter()
    df = monte_carlo(spread(), n=a.n, seed=a.seed, client=client)
    wall = time.perf_counter() - t0
    r = success_rate(df)
    print(f"{r['runs']} runs in {wall:.1f} s ({df['seconds'].mean():.3f} s of one core per run)")
    print(f"followed: {r['followed']} ({100 * r['rate']:.1f} %, 95 % interval {100 * r['low']:.1f}-{100 * r['high']:.1f} %)")
    print("verdicts:", df["verdict"].value_counts().to_dict())
    print(importance(df, list(spread())).to_string(index=False))
    os.makedirs(a.out, exist_ok=True)
    df.to_csv(os.path.join(a.out, "monte_carlo.csv"), index=False)
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no plot")
        return
    fig, ax = plt.subplots(figsize=(7, 4.5))
    # The two parameters that matter most, against each other.
    top = list(importance(df, list(spread()))["parameter"][:2])
    for verdict, colour in (("followed", "tab:green"), ("not followed", "tab:orange"), ("diverged", "tab:red"),
                            ("no hover", "tab:grey"), ("error", "black")):
        s = df[df["verdict"] == verdict]
        if len(s):
            ax.scatter(s[top[0]], s[top[1]], s=12, c=colour, label=f"{verdict} ({len(s)})")
    units = {p["name"]: p["unit"] for p in hawkmoth.parameters()}
    ax.set_xlabel(f"{top[0]} ({units[top[0]]})")
    ax.set_ylabel(f"{top[1]} ({units[top[1]]})")
    ax.set_title(f"Nominal beat-map servo on {r['runs']} drawn vehicles: {100 * r['rate']:.0f} % fly "
                 f"[{100 * r['low']:.0f}, {100 * r['high']:.0f}] %", fontsize=10)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "monte_carlo.png"), dpi=110)
    print("wrote", os.path.join(a.out, "monte_carlo.png"))


if __name__ == "__main__":
    main()

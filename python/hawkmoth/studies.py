"""Sweeps and Monte Carlo studies of closed-loop scenarios, fanned out on a Dask cluster.

    from dask.distributed import Client
    from hawkmoth.studies import Normal, Uniform, monte_carlo, sweep

    df = sweep({"wing_mass": [3e-5, 4.7e-5, 6e-5]}, scenario={"w_ref": 0.3, "model": "m2"})
    mc = monte_carlo({"wing_mass": Normal(4.7e-5, 0.1, relative=True)}, n=200, seed=1, client=Client("tcp://host:8786"))

Runs are grouped into chunks (many runs per task, as FMPy's parameter-variation example does) and submitted
to the `dask.distributed.Client` given, else to a `LocalCluster` with one single-threaded worker process per
core. Every run is one `hawkmoth.scenario(..., samples=False)` and becomes one row of a pandas DataFrame: the
run's index, its inputs, the verdict (`followed`, `not followed`, `diverged`, `no hover`, `error`, or `invalid`
for a draw that is not a vehicle at all, such as a negative mass), the first control
on its limit and when, the last second's mean deviations (`final_d_u`, `final_d_w`, `final_d_theta`) and the run's wall time. The inputs are drawn in this process
from the seed before anything is submitted, so the rows do not depend on how many workers ran them, nor on
a worker lost and its tasks retried. Parameter names are checked before anything runs: a misspelt name
raises `ValueError` at once instead of filling a study with errors.

Needs the `studies` extra: `pip install "./python[studies]"`.
"""
from __future__ import annotations

import itertools
import math
import sys
import time
from dataclasses import dataclass
from typing import Any, Dict, List, Mapping, Optional, Sequence

import numpy as np

__all__ = ["Normal", "Uniform", "sweep", "monte_carlo", "run_rows", "success_rate", "importance", "DEFAULT_SCENARIO",
           "turbulence", "turbulence_rows", "hold_probability", "HOVER_BOUNDS"]

#: The scenario a study flies unless told otherwise: Model 2 (the real vehicle) from its exact hover, the
#: beat-map LQ servo designed on the nominal vehicle, a 0.3 m/s horizontal step, 5 s.
DEFAULT_SCENARIO: Dict[str, Any] = {"model": "m2", "w_ref": 0.3, "duration": 5.0, "feedback": "beat-map"}


@dataclass(frozen=True)
class Normal:
    """A normal spread about `mean`; `sd` is absolute, or a fraction of the mean with `relative=True`."""

    mean: float
    sd: float
    relative: bool = False

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """`n` draws."""
        sd = self.sd * abs(self.mean) if self.relative else self.sd
        return rng.normal(self.mean, sd, n)


@dataclass(frozen=True)
class Uniform:
    """A uniform spread on `[lo, hi]`."""

    lo: float
    hi: float

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """`n` draws."""
        return rng.uniform(self.lo, self.hi, n)


def _verdict(summary: Dict[str, Any]) -> str:
    if summary["diverged"]:
        return "diverged"
    return "followed" if summary["followed"] else "not followed"


def run_rows(rows: Sequence[Dict[str, Any]], scenario: Mapping[str, Any], robust: bool = True) -> List[Dict[str, Any]]:
    """Runs the scenario once per row (a row: `run` and parameter values) and returns one record each.
    With `robust`, the servo is designed on the nominal vehicle (defaults plus the scenario's own `params`)
    and flown on the row's; otherwise designed on the row's vehicle itself. This is what one Dask task does."""
    import hawkmoth

    base = dict(scenario)
    base_params = dict(base.pop("params", None) or {})
    out = []
    for row in rows:
        params = {**base_params, **{k: v for k, v in row.items() if k != "run"}}
        rec: Dict[str, Any] = dict(row)
        t0 = time.perf_counter()
        try:
            r = hawkmoth.scenario(params=params, design_params=base_params if robust else None, samples=False, **base)
            s = r["summary"]
            rec["verdict"] = _verdict(s)
            first = min(s["limits"], key=lambda l: l["first"]) if s["limits"] else None
            rec["limit_control"] = first["control"] if first else None
            rec["limit_time"] = first["first"] if first else math.nan
            rec["diverged_time"] = s["diverged_time"] if s["diverged_time"] is not None else math.nan
            mean = s["final_mean_deviation"] or {}
            rec.update({f"final_{n}": mean.get(n, math.nan) for n in ("d_u", "d_w", "d_theta")})
            rec["error"] = s["diverged"]
        except (ValueError, RuntimeError) as e:
            # A draw outside the parameters' domain is not a vehicle (`invalid`, left out of the success
            # rate); a vehicle that has no hover orbit cannot be flown at all: its own verdict, not an error.
            if isinstance(e, ValueError):
                verdict = "invalid"
            else:
                verdict = "no hover" if "no periodic orbit" in str(e) else "error"
            rec.update(verdict=verdict, limit_control=None, limit_time=math.nan, diverged_time=math.nan,
                       final_d_u=math.nan, final_d_w=math.nan, final_d_theta=math.nan, error=str(e))
        rec["seconds"] = time.perf_counter() - t0
        out.append(rec)
    return out


def _client(client):
    if client is not None:
        return client, None
    import os

    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=os.cpu_count() or 1, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    return Client(cluster), cluster


def _check_names(names: Sequence[str], scenario: Mapping[str, Any]) -> None:
    """Refuses, before anything runs, a parameter name `hawkmoth.parameters()` does not list."""
    import difflib

    import hawkmoth

    known = [p["name"] for p in hawkmoth.parameters()]
    for name in [*names, *(scenario.get("params") or {})]:
        if name not in known:
            near = difflib.get_close_matches(name, known, n=3)
            hint = f" (did you mean {', '.join(near)}?)" if near else f" (one of: {', '.join(known)})"
            raise ValueError(f"unknown parameter `{name}`{hint}")


def _run(rows: List[Dict[str, Any]], scenario: Mapping[str, Any], client, chunk_size: int, robust: bool,
         progress: Optional[bool]):
    _check_names([k for k in (rows[0] if rows else {}) if k != "run"], scenario)
    return _fan_out(run_rows, rows, (dict(scenario), robust), client, chunk_size, progress)


def _fan_out(worker, rows: List[Dict[str, Any]], args: tuple, client, chunk_size: int, progress: Optional[bool]):
    """`worker(chunk, *args)` on chunks of `rows` on `client` (or a local cluster); one DataFrame, by run."""
    import pandas as pd

    if chunk_size < 1:
        raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
    c, own = _client(client)
    try:
        chunks = [rows[i:i + chunk_size] for i in range(0, len(rows), chunk_size)]
        # pure=False: identical chunks of a sweep are still separate runs; retries keep every row.
        futures = [c.submit(worker, ch, *args, pure=False, retries=3) for ch in chunks]
        if progress if progress is not None else sys.stderr.isatty():
            from dask.distributed import progress as show

            show(futures)
        records = list(itertools.chain.from_iterable(c.gather(futures)))
    finally:
        if own is not None:
            c.close()
            own.close()
    return pd.DataFrame.from_records(records).sort_values("run", ignore_index=True)


def sweep(grid: Mapping[str, Sequence[float]], scenario: Optional[Mapping[str, Any]] = None, *, client=None,
          chunk_size: int = 8, robust: bool = True, progress: Optional[bool] = None):
    """One run per point of the full grid of `grid` (parameter name -> values), on `client`. Returns a DataFrame
    with a row per point, in grid order (the last name varies fastest)."""
    names = list(grid)
    rows = [{"run": i, **dict(zip(names, vals))} for i, vals in enumerate(itertools.product(*(grid[n] for n in names)))]
    return _run(rows, scenario or DEFAULT_SCENARIO, client, chunk_size, robust, progress)


def monte_carlo(distributions: Mapping[str, Any], n: int, seed: int, scenario: Optional[Mapping[str, Any]] = None, *,
                client=None, chunk_size: int = 10, robust: bool = True, progress: Optional[bool] = None):
    """`n` runs with the parameters in `distributions` (name -> `Normal`/`Uniform`) drawn from `seed`, on `client`.
    Returns a DataFrame with a row per run, in draw order."""
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    rng = np.random.default_rng(seed)
    # One column per parameter, in the order given: the draws depend on the seed alone.
    draws = {name: d.sample(rng, n) for name, d in distributions.items()}
    rows = [{"run": i, **{k: float(v[i]) for k, v in draws.items()}} for i in range(n)]
    return _run(rows, scenario or DEFAULT_SCENARIO, client, chunk_size, robust, progress)


#: Holding hover in turbulence: the stroboscopic (once per beat) deviations from hover stay within 0.05 m/s in
#: u and w and 5 degrees in theta for the whole run.
HOVER_BOUNDS: Dict[str, float] = {"d_u": 0.05, "d_w": 0.05, "d_theta": math.radians(5.0)}


def turbulence_rows(rows: Sequence[Dict[str, Any]], base: Mapping[str, Any]) -> List[Dict[str, Any]]:
    """Runs each row (`run`, `feedback`, `intensity`, `turbulence_seed`) in its Dryden turbulence from the exact
    hover and returns one record each: the peak stroboscopic deviations and whether they stayed within
    `base["bounds"]`. What one Dask task of `turbulence` does."""
    import hawkmoth

    bounds = base["bounds"]
    out = []
    for row in rows:
        rec: Dict[str, Any] = dict(row)
        t0 = time.perf_counter()
        turb = None
        if row["intensity"] > 0:
            turb = {"intensity": row["intensity"], "scale": base["scale"], "speed": base["speed"],
                    "seed": row["turbulence_seed"]}
        try:
            r = hawkmoth.scenario(model=base["model"], feedback=row["feedback"], duration=base["duration"],
                                  steps_per_beat=base["steps_per_beat"], decimate=base["steps_per_beat"],
                                  params=base["params"], turbulence=turb)
            s = r.summary
            # Sampled once per beat at the orbit's start phase: the calm orbit's sample is t = 0's, every beat.
            peaks = {n: float(np.max(np.abs(np.asarray(getattr(r, n)) - getattr(r, n)[0]))) for n in bounds}
            within = all(peaks[n] <= b for n, b in bounds.items())
            rec["verdict"] = "diverged" if s["diverged"] else ("held" if within else "not held")
            rec.update({f"peak_{n}": v for n, v in peaks.items()})
            rec["error"] = s["diverged"]
        except (ValueError, RuntimeError) as e:
            rec.update(verdict="error", error=str(e), **{f"peak_{n}": math.nan for n in bounds})
        rec["seconds"] = time.perf_counter() - t0
        out.append(rec)
    return out


def turbulence(intensities: Sequence[float], n: int, seed: int, *, feedbacks: Sequence[str] = ("beat-map", "continuous"),
               model: str = "m2", scale: float = 1.0, speed: float = 0.3, duration: float = 5.0,
               steps_per_beat: int = 100, bounds: Optional[Mapping[str, float]] = None,
               params: Optional[Mapping[str, float]] = None, client=None, chunk_size: int = 4,
               progress: Optional[bool] = None):
    """The turbulence Monte Carlo: for each feedback kind and Dryden intensity (m/s, RMS per axis; scale
    length `scale` m, carried past at `speed` m/s), `n` runs of `duration` s from the exact hover, each in
    turbulence of its own seed (drawn from `seed` in this process, so the rows depend on nothing else), the
    servo designed in still air. A run holds hover when its deviations, sampled once per beat, stay within
    `bounds` (default `HOVER_BOUNDS`) throughout. Returns a DataFrame with a row per run (`run`, `feedback`,
    `intensity`, `turbulence_seed`, `verdict` held / not held / diverged / error, `peak_d_u`, ...);
    `hold_probability` turns it into the probability of holding hover against intensity."""
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    if any(not (math.isfinite(i) and i >= 0) for i in intensities):
        raise ValueError(f"turbulence intensities must be finite and >= 0, got {list(intensities)}")
    bounds = dict(bounds or HOVER_BOUNDS)
    unknown = [k for k in bounds if k not in HOVER_BOUNDS]
    if unknown:
        raise ValueError(f"bounds are on {', '.join(HOVER_BOUNDS)}, got {', '.join(unknown)}")
    rng = np.random.default_rng(seed)
    # Seeds below 2^53: every interface carries them exactly (JSON and gRPC clients may hold them as doubles).
    seeds = rng.integers(0, 2**53, size=(len(feedbacks), len(intensities), n))
    rows = [{"run": r, "feedback": fb, "intensity": float(x), "turbulence_seed": int(seeds[i, j, k])}
            for r, (i, fb, j, x, k) in enumerate((i, fb, j, x, k) for i, fb in enumerate(feedbacks)
                                                 for j, x in enumerate(intensities) for k in range(n))]
    base = {"model": model, "scale": float(scale), "speed": float(speed), "duration": float(duration),
            "steps_per_beat": int(steps_per_beat), "bounds": bounds, "params": dict(params or {})}
    return _fan_out(turbulence_rows, rows, (base,), client, chunk_size, progress)


def hold_probability(df, z: float = 1.959963984540054):
    """Per feedback kind and intensity: the runs, how many held hover, the probability and its Wilson score
    interval (95 % by default), as `success_rate` counts them."""
    import pandas as pd

    out = []
    for (fb, x), g in df.groupby(["feedback", "intensity"], sort=False):
        r = success_rate(g.assign(verdict=np.where(g["verdict"] == "held", "followed", g["verdict"])), z)
        out.append({"feedback": fb, "intensity": x, "runs": r["runs"], "held": r["followed"], "probability": r["rate"],
                    "low": r["low"], "high": r["high"]})
    return pd.DataFrame.from_records(out)


def success_rate(df, z: float = 1.959963984540054) -> Dict[str, float]:
    """The share of runs `followed`, with its Wilson score interval (95 % by default). Draws that are not a
    vehicle (verdict `invalid`) are counted apart (`invalid`) and left out of the rate; with no run left the
    rate is NaN and the interval [0, 1]."""
    valid = df[df["verdict"] != "invalid"] if len(df) else df
    n = len(valid)
    invalid = len(df) - n
    k = int((valid["verdict"] == "followed").sum()) if n else 0
    if n == 0:
        return {"runs": 0, "followed": 0, "invalid": invalid, "rate": math.nan, "low": 0.0, "high": 1.0}
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return {"runs": n, "followed": k, "invalid": invalid, "rate": p, "low": centre - half, "high": centre + half}


def importance(df, names: Sequence[str]):
    """How much each parameter matters to the outcome: the point-biserial correlation of the parameter with
    failure (not `followed`), and the shift of its mean between failed and followed runs in standard
    deviations. Sorted by the size of the correlation."""
    import pandas as pd

    df = df[df["verdict"] != "invalid"]
    fail = (df["verdict"] != "followed").astype(float)
    rows = []
    for n in names:
        x = df[n].astype(float)
        sd = x.std(ddof=0)
        # Undefined without spread in the parameter or without both outcomes: reported as 0.
        defined = sd > 0 and 0 < fail.mean() < 1
        corr = float(np.corrcoef(x, fail)[0, 1]) if defined else 0.0
        shift = float((x[fail == 1].mean() - x[fail == 0].mean()) / sd) if defined else 0.0
        rows.append({"parameter": n, "correlation_with_failure": corr, "mean_shift_sd": shift})
    return pd.DataFrame(rows).sort_values("correlation_with_failure", key=np.abs, ascending=False, ignore_index=True)

"""Run results as objects: named signals with units, a table, and a plot.

`hawkmoth.scenario()` and `hawkmoth.simulate()` return a `TimeResponse`. It is still the dict they always
returned (`run["d_u"]`, `run["summary"]`), and it also gives what python-control's `TimeResponseData`
gives: the time and each signal as attributes (`run.time`, `run.d_u`), `run.signals` (the names, in
order), `run.units`, `run.to_pandas()` and `run.plot()`.
"""
from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence

# Every signal a run can carry, with its unit (SI and radians, as everywhere in the API).
UNITS: Dict[str, str] = {
    "u": "m/s",
    "w": "m/s",
    "theta": "rad",
    "q": "rad/s",
    "d_u": "m/s",
    "d_w": "m/s",
    "d_theta": "rad",
    "d_q": "rad/s",
    "d_phi_0": "rad",
    "d_alpha_m": "rad",
    "d_alpha_0": "rad",
    "d_phi_m": "rad",
}

# The command each output deviation is judged against, drawn as a dashed guide.
_COMMANDS = {"d_u": "u_ref", "d_w": "w_ref", "d_theta": "theta_ref"}
# Stable colours per fidelity, the CLI's (matplotlib's tab10 order).
_COLOURS = {"linear": "C0", "periodic": "C1", "averaged": "C2"}


class TimeResponse(dict):
    """A run's samples and what it answers. A dict (the keys the function documents) with attributes."""

    def __getattr__(self, name: str) -> Any:
        try:
            return self[name]
        except KeyError:
            raise AttributeError(f"{type(self).__name__} has no signal or field {name!r}") from None

    def __dir__(self) -> List[str]:
        return sorted(set(super().__dir__()) | {k for k in self if isinstance(k, str)})

    @property
    def signals(self) -> List[str]:
        """The sampled signals it holds, in the order of `UNITS` (time excluded)."""
        return [n for n in UNITS if n in self]

    @property
    def units(self) -> Dict[str, str]:
        """The unit of `time` and of each signal."""
        return {"time": "s", **{n: UNITS[n] for n in self.signals}}

    def to_pandas(self):
        """The samples as a pandas DataFrame indexed by time (s), one column per signal (needs pandas)."""
        import pandas as pd

        return pd.DataFrame({n: self[n] for n in self.signals}, index=pd.Index(self["time"], name="time"))

    def beat_mean(self, name: str):
        """`(time, mean)`: the mean of a signal over the wing beat ending at each sample, from the first whole
        beat on (the samples must divide a beat evenly, as the defaults do)."""
        import numpy as np

        t, y = np.asarray(self["time"]), np.asarray(self[name])
        if len(t) < 2:
            return t, y
        per_beat = max(1, int(round(self["period"] / (t[1] - t[0]))))
        if per_beat > len(y):
            return t[:0], y[:0]
        mean = np.convolve(y, np.ones(per_beat) / per_beat, mode="valid")
        return t[per_beat - 1:], mean

    def plot(self, signals: Optional[Sequence[str]] = None, *, beat_mean: Optional[bool] = None, ax=None,
             label: Optional[str] = None):
        """One panel per signal against time, labelled with its unit; a periodic run's wing-beat trace pale
        with its beat mean over it (`beat_mean=False`: the trace alone); a scenario's commands dashed; the
        legend beside the axes. `ax`: a sequence of matplotlib axes to draw into (one per signal, so that
        runs can be overlaid; `label` names this one). Returns the figure. Needs matplotlib."""
        import matplotlib.pyplot as plt

        names = list(signals) if signals is not None else self.signals
        unknown = [n for n in names if n not in self.signals]
        if unknown:
            raise ValueError(f"no signal {unknown[0]!r} in this run; it has {', '.join(self.signals)}")
        if ax is None:
            fig, axes = plt.subplots(len(names), 1, sharex=True, figsize=(9, 1.9 * len(names) + 0.6),
                                     squeeze=False, layout="constrained")
            axes = list(axes[:, 0])
        else:
            axes = list(ax) if isinstance(ax, (list, tuple)) else [ax]
            if len(axes) != len(names):
                raise ValueError(f"{len(axes)} axes for {len(names)} signals")
            fig = axes[0].figure
        fidelity = self.get("fidelity", "")
        colour = _COLOURS.get(fidelity, None)
        name = label or fidelity or "run"
        periodic = fidelity == "periodic" if beat_mean is None else beat_mean
        for a, n in zip(axes, names):
            if periodic:
                a.plot(self["time"], self[n], color=colour, alpha=0.35, lw=0.6, label=f"{name}, in the beat")
                a.plot(*self.beat_mean(n), color=colour, lw=1.8, label=f"{name}, beat mean")
            else:
                a.plot(self["time"], self[n], color=colour, lw=1.8, label=name)
            command = self.get("command", {}).get(_COMMANDS.get(n, ""), None)
            if command is not None and not any(l.get_label() == "command" for l in a.get_lines()):
                a.axhline(command, color="0.35", ls="--", lw=1, label="command")
            a.set_ylabel(f"{n} ({UNITS[n]})")
            a.grid(alpha=0.3)
            a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small", frameon=False)
        axes[-1].set_xlabel("time (s)")
        return fig


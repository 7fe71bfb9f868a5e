"""The hawkmoth flapping-wing MAV model in-process.

    import hawkmoth
    t = hawkmoth.trim(model="m2", kind="periodic")      # hover on the exact periodic orbit
    lin = hawkmoth.linearize(model="m1")                 # A, B, C, D as numpy arrays
    run = hawkmoth.scenario(u_ref=0.3, model="m2")       # a climb command, closed loop: summary and named arrays
    run.d_u, run.summary["followed"], run.plot()         # a TimeResponse: signals as attributes, a figure
    sys = hawkmoth.to_control(lin)                       # a python-control StateSpace

Every function is the same core computation as the `hawkmoth` command line and the gRPC service, so the
numbers are theirs to the bit. Units are SI and radians; parameters are given as a dict of the names
`hawkmoth.parameters()` lists (degrees for names ending in `_deg`); a steady wind as `wind=(horizontal,
vertical)` (m/s; horizontal along +w at hover, vertical up: the parameters `wind_horizontal`, `wind_vertical`),
gusts and turbulence on `scenario` as `gusts=`, `turbulence=`. The interpreter lock is released while
the model computes, so threads run in parallel. Bad input raises `ValueError` naming the field; a search
or run the model cannot complete raises `RuntimeError`.

Sweeps and Monte Carlo studies on a Dask cluster: `hawkmoth.studies`.
"""
from __future__ import annotations

import functools
from typing import Any, Dict, List

from . import _native
from ._native import __version__, design_lqr, floquet, linearize, parameters, trim
from .results import UNITS, TimeResponse

__all__ = ["__version__", "parameters", "trim", "linearize", "design_lqr", "simulate", "simulate_batch", "scenario",
           "floquet", "to_control", "TimeResponse", "UNITS"]


@functools.wraps(_native.scenario)
def scenario(*args: Any, **kwargs: Any) -> TimeResponse:
    run = TimeResponse(_native.scenario(*args, **kwargs))
    names = ("u_ref", "w_ref", "theta_ref")
    given = dict(zip(names, args))
    run["command"] = {n: float(kwargs.get(n, given.get(n, 0.0))) for n in names}
    return run


@functools.wraps(_native.simulate)
def simulate(*args: Any, **kwargs: Any) -> TimeResponse:
    return TimeResponse(_native.simulate(*args, **kwargs))


@functools.wraps(_native.simulate_batch)
def simulate_batch(*args: Any, **kwargs: Any) -> List[TimeResponse]:
    return [TimeResponse(d) for d in _native.simulate_batch(*args, **kwargs)]


def to_control(lin: Dict[str, Any]):
    """A `python-control` `StateSpace` of a `linearize()` result (or of `design_lqr()["plant"]`), with its
    signals named (states `u, w, theta, q`; inputs `phi_0, alpha_m, alpha_0`; outputs `u, w, theta`).
    Needs the `control` extra: `pip install "./python[control]"`."""
    import control

    return control.ss(lin["A"], lin["B"], lin["C"], lin["D"], states=list(lin["state_names"]),
                      inputs=list(lin["input_names"]), outputs=list(lin["output_names"]))

"""A small typed wrapper over the hawkmoth gRPC service.

    from hawkmoth_client import Client
    with Client("127.0.0.1:50051") as c:
        t = c.trim()                        # hover trim
        lin = c.linearize(model="m2")       # A, B, C, D as numpy arrays
        with c.session() as s:              # a server-side vehicle, deleted on exit
            s.step(wing_beats=10)
        run = c.scenario(u_ref=0.5)         # a 0.5 m/s climb command: dict of numpy arrays

Units are SI and radians. Parameters are given by the names `hawkmoth params` lists.

Every failure the server reports is raised as a `HawkmothError` subclass named after its status
(`InvalidArgument`, `NotFound`, ...); they are also `grpc.RpcError`s with `code()` and `details()`, and a
server that cannot be reached raises `Unavailable` saying at which address.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, Callable, Dict, Iterable, List, Optional, Sequence, TypeVar

import grpc
import numpy as np

from hawkmoth.v1 import hawkmoth_pb2 as pb
from hawkmoth.v1 import hawkmoth_pb2_grpc as rpc

__all__ = [
    "Client", "Session", "Trim", "ScenarioSummary", "SweepResult", "pb", "HawkmothError", "InvalidArgument", "NotFound", "FailedPrecondition",
    "ResourceExhausted", "Unavailable", "Unauthenticated", "Cancelled", "DeadlineExceeded", "ServerError",
    "SCENARIO_COLUMNS",
]

#: The arrays of a scenario run, as the CLI's scenario CSV names them: time, then the state's and the
#: controls' deviations from the operating point (`d_` marks a deviation everywhere).
SCENARIO_COLUMNS = ("time", "d_u", "d_w", "d_theta", "d_q", "d_phi_0", "d_alpha_m", "d_alpha_0")


class HawkmothError(grpc.RpcError):
    """A call the server refused or could not complete: `code()` (a `grpc.StatusCode`), `details()` (the
    server's message, which names the offending field)."""

    def __init__(self, code: grpc.StatusCode, details: str):
        super().__init__(f"{code.name}: {details}")
        self._code, self._details = code, details

    def code(self) -> grpc.StatusCode:
        """The gRPC status code."""
        return self._code

    def details(self) -> str:
        """The server's message."""
        return self._details

    def __str__(self) -> str:
        return f"{self._code.name}: {self._details}"


class InvalidArgument(HawkmothError):
    """Bad input: the message names the field and repeats (a prefix of) the value."""


class NotFound(HawkmothError):
    """No such session (or not one of this token's)."""


class FailedPrecondition(HawkmothError):
    """The request is well formed but has no answer here: a diverged session, no hover orbit, no solution."""


class ResourceExhausted(HawkmothError):
    """A limit: sessions, steps per request, memory budget, sweep size."""


class Unavailable(HawkmothError):
    """The server is not reachable, shutting down, or the session is busy (retry)."""


class Unauthenticated(HawkmothError):
    """Missing or wrong bearer token."""


class Cancelled(HawkmothError):
    """The call was cancelled."""


class DeadlineExceeded(HawkmothError):
    """The call's deadline (the client's `timeout`) passed; the server stopped the work."""


class ServerError(HawkmothError):
    """Anything else, `INTERNAL` included: a bug worth reporting."""


_ERRORS = {
    grpc.StatusCode.INVALID_ARGUMENT: InvalidArgument,
    grpc.StatusCode.NOT_FOUND: NotFound,
    grpc.StatusCode.FAILED_PRECONDITION: FailedPrecondition,
    grpc.StatusCode.RESOURCE_EXHAUSTED: ResourceExhausted,
    grpc.StatusCode.UNAVAILABLE: Unavailable,
    grpc.StatusCode.UNAUTHENTICATED: Unauthenticated,
    grpc.StatusCode.CANCELLED: Cancelled,
    grpc.StatusCode.DEADLINE_EXCEEDED: DeadlineExceeded,
}

_F = TypeVar("_F", bound=Callable[..., Any])


def _errors(target_of: Callable[[Any], str]) -> Callable[[_F], _F]:
    """Turns the `grpc.RpcError`s of a method into `HawkmothError`s (the address where it cannot connect)."""

    def wrap(f: _F) -> _F:
        @functools.wraps(f)
        def inner(self, *a, **kw):
            try:
                return f(self, *a, **kw)
            except HawkmothError:
                raise
            except grpc.RpcError as e:
                code = e.code() if callable(getattr(e, "code", None)) else grpc.StatusCode.UNKNOWN
                details = e.details() if callable(getattr(e, "details", None)) else str(e)
                if code == grpc.StatusCode.UNAVAILABLE and "connect" in (details or "").lower():
                    details = f"server not reachable at {target_of(self)}: {details}"
                raise _ERRORS.get(code, ServerError)(code, details or "") from None

        return inner  # type: ignore[return-value]

    return wrap


_client_errors = _errors(lambda c: c.target)
_session_errors = _errors(lambda s: s._c.target)

_MODELS = {"m1": pb.MODEL_M1, "m2": pb.MODEL_M2, "m3": pb.MODEL_M3}
_FIDELITIES = {"linear": pb.FIDELITY_LINEAR, "averaged": pb.FIDELITY_AVERAGED, "periodic": pb.FIDELITY_PERIODIC}


def _drive(drive: Optional[Dict[str, float]]) -> Dict[str, float]:
    """Model 3's drive and inner-loop settings as ScenarioSpec fields (0 = the server's default)."""
    names = {"rotor_ratio": "drive_rotor_ratio", "quality": "drive_quality", "inner_bandwidth": "inner_bandwidth"}
    drive = drive or {}
    unknown = set(drive) - set(names)
    if unknown:
        raise ValueError(f"drive settings are {sorted(names)}, got {sorted(unknown)}")
    return {names[k]: float(v) for k, v in drive.items()}


def _model(name: str) -> int:
    try:
        return _MODELS[name.lower()]
    except KeyError:
        raise ValueError(f"model must be one of {sorted(_MODELS)}, got {name!r}") from None


def _trim_kind(kind: str) -> int:
    kinds = {"averaged": pb.TRIM_KIND_AVERAGED, "periodic": pb.TRIM_KIND_PERIODIC}
    if kind not in kinds:
        raise ValueError(f"trim kind must be one of {sorted(kinds)}")
    return kinds[kind]


def _averaging(averaging: str) -> int:
    """The averaged model's coordinates: 'velocity' (the thesis's) or 'momentum' (first order)."""
    kinds = {"velocity": pb.AVERAGING_VELOCITY, "momentum": pb.AVERAGING_MOMENTUM}
    if averaging not in kinds:
        raise ValueError(f"averaging must be one of {sorted(kinds)}")
    return kinds[averaging]


def _wind(gusts, turbulence) -> Optional[pb.Wind]:
    """Gusts (dicts with 'horizontal' or 'vertical' amplitude, 'start', 'duration') and turbulence (a dict with
    'intensity', 'scale', 'speed', 'seed') as a `Wind` message; None when neither is given."""
    if not gusts and not turbulence:
        return None
    w = pb.Wind()
    for g in gusts or ():
        axes = [a for a in ("horizontal", "vertical") if a in g]
        if len(axes) != 1 or set(g) - {"horizontal", "vertical", "start", "duration"}:
            raise ValueError(f"a gust is one axis's amplitude with start and duration, got {g!r}")
        axis = pb.WIND_AXIS_HORIZONTAL if axes[0] == "horizontal" else pb.WIND_AXIS_VERTICAL
        w.gusts.append(pb.Gust(axis=axis, amplitude=float(g[axes[0]]), start=float(g["start"]), duration=float(g["duration"])))
    if turbulence:
        unknown = set(turbulence) - {"intensity", "scale", "speed", "seed"}
        if unknown:
            raise ValueError(f"unknown turbulence keys {sorted(unknown)}")
        w.turbulence.CopyFrom(pb.Turbulence(intensity=float(turbulence["intensity"]), scale=float(turbulence["scale"]),
                                            speed=float(turbulence["speed"]), seed=int(turbulence.get("seed", 0))))
    return w


_FEEDBACKS = {"continuous": pb.FEEDBACK_CONTINUOUS, "beat-mean": pb.FEEDBACK_BEAT_MEAN, "beat-map": pb.FEEDBACK_BEAT_MAP,
              "beat-map-amplitude": pb.FEEDBACK_BEAT_MAP_AMPLITUDE}


def _params(params: Optional[Dict[str, float]], wind: Optional[Sequence[float]] = None) -> List[pb.ParameterOverride]:
    """The parameter overrides, with a steady `wind` (horizontal, vertical up; m/s) as the parameters
    `wind_horizontal`, `wind_vertical` (not both ways)."""
    params = dict(params or {})
    if wind is not None:
        if "wind_horizontal" in params or "wind_vertical" in params:
            raise ValueError("give the steady wind as `wind=(horizontal, vertical)` or as the parameters "
                             "wind_horizontal, wind_vertical, not both")
        params.update(wind_horizontal=float(wind[0]), wind_vertical=float(wind[1]))
    return [pb.ParameterOverride(name=k, value=float(v)) for k, v in params.items()]


def _matrix(m: pb.Matrix) -> np.ndarray:
    return np.array(m.data, dtype=float).reshape(m.rows, m.cols)


def _state(s: pb.State) -> np.ndarray:
    return np.array([s.u, s.w, s.theta, s.q])


def _controls(c: pb.StrokeControls) -> np.ndarray:
    return np.array([c.phi_0, c.alpha_m, c.alpha_0])


def _poles(ps: Iterable[pb.Pole]) -> np.ndarray:
    return np.array([complex(p.re, p.im) for p in ps])


@dataclass(frozen=True)
class Trim:
    """An operating point: state [u, w, theta, q], controls [phi_0, alpha_m, alpha_0]."""

    state: np.ndarray
    controls: np.ndarray
    residual: float

    @classmethod
    def from_pb(cls, t: pb.Trim) -> "Trim":
        return cls(_state(t.state), _controls(t.controls), t.residual)


@dataclass(frozen=True)
class ScenarioSummary:
    """What a closed-loop run answers: `followed` (no divergence, the final second's mean within 10 % + 0.01 of
    each command, 0.05 of a zero one, no control on a limit in that second: `criterion` says it in words), `final_mean_deviation` (the mean deviation
    from the operating point over the last whole beats spanning a second, from every integration step whatever
    the decimation, {'d_u', 'd_w', 'd_theta', 'd_q'}, or None for a run shorter than a beat or diverged),
    `saturation` per control [phi_0, alpha_m, alpha_0] as (first time on its limit or None, time on it, s),
    `amplitude_saturation` the same for the flap amplitude phi_m (None unless the feedback moves it,
    "beat-map-amplitude"), and `diverged` with its time and reason."""

    followed: bool
    final_mean_deviation: Optional[Dict[str, float]]
    saturation: List[tuple]
    diverged: bool
    diverged_time: Optional[float]
    diverged_reason: str
    amplitude_saturation: Optional[tuple] = None
    criterion: str = ""

    @property
    def limits(self) -> List[Dict[str, Any]]:
        """The controls that sat on a limit, as the in-process package's summary lists them: a dict per control
        with 'control' (phi_0, alpha_m, alpha_0, phi_m), 'first' (s) and 'duration' (s)."""
        names = ["phi_0", "alpha_m", "alpha_0"]
        pairs = list(zip(names, self.saturation))
        if self.amplitude_saturation is not None:
            pairs.append(("phi_m", self.amplitude_saturation))
        return [{"control": n, "first": s[0], "duration": s[1]} for n, s in pairs if s[0] is not None]

    @classmethod
    def from_pb(cls, m: pb.ScenarioSummary) -> "ScenarioSummary":
        mean = ({"d_u": m.final_mean_deviation.u, "d_w": m.final_mean_deviation.w, "d_theta": m.final_mean_deviation.theta,
                 "d_q": m.final_mean_deviation.q} if m.HasField("final_mean_deviation") else None)
        def on(s):
            return (s.first_time if s.HasField("first_time") else None, s.duration)

        amplitude = on(m.amplitude_saturation) if m.HasField("amplitude_saturation") else None
        return cls(m.followed, mean, [on(s) for s in m.saturation], m.diverged, m.diverged_time if m.HasField("diverged_time") else None,
                   m.diverged_reason, amplitude, m.criterion)


@dataclass(frozen=True)
class SweepResult:
    """One value of a sweep: its `index` and `value`, and either `error` (why it could not run) or the
    `trim` it flew about and its `summary`."""

    index: int
    value: float
    error: str
    trim: Optional[Trim]
    summary: Optional[ScenarioSummary]

    @classmethod
    def from_pb(cls, m: pb.RunSweepResponse) -> "SweepResult":
        return cls(m.index, m.value, m.error, Trim.from_pb(m.trim) if m.HasField("trim") else None,
                   ScenarioSummary.from_pb(m.summary) if m.HasField("summary") else None)


class Session:
    """A vehicle held by the server. Use as a context manager to delete it on exit."""

    def __init__(self, client: "Client", info: pb.Session):
        self._c = client
        self.id = info.id
        self.trim = Trim.from_pb(info.trim)
        # The model's own state and inputs (Model 3: u, w, theta, q, phi, phi_dot; d_hinge_torque, alpha_m, alpha_0).
        self.state_names = list(info.state_names)
        self.input_names = list(info.input_names)
        self.trim_inputs = np.array(info.trim_inputs)

    def __enter__(self) -> "Session":
        return self

    def __exit__(self, *exc) -> None:
        self.delete()

    @_session_errors
    def info(self) -> pb.Session:
        """The session as the server holds it (time, state, status, the model's state and input names)."""
        return self._c._sim.GetSession(pb.GetSessionRequest(session_id=self.id), **self._c._kw).session

    @_session_errors
    def step(self, duration: Optional[float] = None, wing_beats: Optional[int] = None, controls: Optional[Sequence[float]] = None,
             inputs: Optional[Sequence[float]] = None, trajectory: bool = False, decimate: int = 1,
             wind: Optional[Sequence[float]] = None):
        """Advances by `duration` seconds or `wing_beats` beats with the stroke `controls` (Models 1-2) or the
        model's `inputs` (in `input_names` order; default: the trim's), in the `wind` (horizontal, vertical up;
        m/s) held over the step on top of the session's steady wind parameters; returns (time, state), the
        state in `state_names` order. With `trajectory=True` it returns the whole way there instead, as
        `simulate` does: {'time', one array per name of `state_names`}, every `decimate`-th step, the last
        sample the (time, state) the plain step would return."""
        if (duration is None) == (wing_beats is None):
            raise ValueError("give exactly one of duration and wing_beats")
        if trajectory:
            return self.simulate(duration, decimate=decimate, controls=controls, inputs=inputs, wing_beats=wing_beats,
                                 wind=wind)
        req = pb.StepRequest(session_id=self.id)
        if duration is not None:
            req.duration = float(duration)
        else:
            req.wing_beats = int(wing_beats)
        if controls is not None:
            req.controls.CopyFrom(pb.StrokeControls(phi_0=controls[0], alpha_m=controls[1], alpha_0=controls[2]))
        if inputs is not None:
            req.inputs.extend(float(v) for v in inputs)
        if wind is not None:
            req.wind.CopyFrom(pb.WindVelocity(horizontal=float(wind[0]), vertical=float(wind[1])))
        r = self._c._sim.Step(req, **self._c._kw)
        return r.time, np.array(r.state_vector)

    @_session_errors
    def simulate(self, horizon: Optional[float] = None, decimate: int = 1, controls: Optional[Sequence[float]] = None,
                 inputs: Optional[Sequence[float]] = None, wing_beats: Optional[int] = None,
                 wind: Optional[Sequence[float]] = None, packed: bool = True) -> Dict[str, np.ndarray]:
        """Advances over `horizon` seconds or `wing_beats` whole beats, in the `wind` (horizontal, vertical up;
        m/s) held throughout, as `step`; returns {'time', and one array per name of `state_names`}, every
        `decimate`-th step. `packed`: the samples come as packed arrays of doubles (SAMPLE_LAYOUT_PACKED), not
        one message each; the same numbers, several times fewer bytes."""
        layout = pb.SAMPLE_LAYOUT_PACKED if packed else pb.SAMPLE_LAYOUT_MESSAGES
        req = pb.SimulateRequest(session_id=self.id, horizon=float(horizon or 0.0), wing_beats=int(wing_beats or 0),
                                 decimate=int(decimate), layout=layout)
        if controls is not None:
            req.controls.CopyFrom(pb.StrokeControls(phi_0=controls[0], alpha_m=controls[1], alpha_0=controls[2]))
        if inputs is not None:
            req.inputs.extend(float(v) for v in inputs)
        if wind is not None:
            req.wind.CopyFrom(pb.WindVelocity(horizontal=float(wind[0]), vertical=float(wind[1])))
        times, states = [], []
        for chunk in self._c._sim.Simulate(req, **self._c._kw):
            if chunk.HasField("packed"):
                times.append(np.array(chunk.packed.time, dtype=float))
                states.append(np.array(chunk.packed.values, dtype=float))
            elif chunk.samples:
                times.append(np.array([s.time for s in chunk.samples], dtype=float))
                states.append(np.array([v for s in chunk.samples for v in s.state_vector], dtype=float))
        width = len(self.state_names)
        t = np.concatenate(times) if times else np.zeros(0)
        x = (np.concatenate(states) if states else np.zeros(0)).reshape(-1, width)
        return {"time": t, **{n: x[:, i] for i, n in enumerate(self.state_names)}}

    @_session_errors
    def save(self) -> bytes:
        """The session's dynamic state, versioned and checksummed, for `restore`."""
        return self._c._sim.SaveState(pb.SaveStateRequest(session_id=self.id), **self._c._kw).state

    @_session_errors
    def restore(self, state: bytes) -> None:
        """Puts a state from `save` back (the same model, parameters and grid only)."""
        self._c._sim.RestoreState(pb.RestoreStateRequest(session_id=self.id, state=state), **self._c._kw)

    def delete(self) -> None:
        """Deletes the session on the server (a session already gone is fine)."""
        try:
            self._c._sim.DeleteSession(pb.DeleteSessionRequest(session_id=self.id), **self._c._kw)
        except grpc.RpcError as e:
            if e.code() != grpc.StatusCode.NOT_FOUND:
                raise


class Client:
    """Connection to a hawkmoth server."""

    def __init__(self, target: str = "127.0.0.1:50051", token: Optional[str] = None, timeout: float = 60.0):
        """Connects (lazily) to `target`; `token` is the bearer token if the server requires one; `timeout` the
        deadline of every call (s), after which the server stops the work."""
        self.target = target
        self._channel = grpc.insecure_channel(target)
        self._sim = rpc.SimulationServiceStub(self._channel)
        self._ana = rpc.AnalysisServiceStub(self._channel)
        self._ctl = rpc.ControlServiceStub(self._channel)
        self._kw = {"timeout": timeout}
        if token:
            self._kw["metadata"] = (("authorization", f"Bearer {token}"),)

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Closes the connection."""
        self._channel.close()

    @_client_errors
    def trim(self, model: str = "m1", speed: float = 0.0, order: int = 1, free_pitch: bool = False, params=None,
             kind: str = "averaged", steps_per_beat: int = 100, averaging: Optional[str] = None, wind=None) -> Trim:
        """The averaged trim (kind='averaged', the thesis; averaging='momentum' averages the momenta instead of
        the velocities) or hover on the exact periodic orbit (kind='periodic': `state` is then the beat mean)."""
        r = self._ana.ComputeTrim(
            pb.ComputeTrimRequest(model=_model(model), parameters=_params(params, wind), speed=speed, order=order, free_pitch=free_pitch,
                                  kind=_trim_kind(kind), steps_per_beat=steps_per_beat,
                                  averaging=_averaging(averaging) if averaging else pb.AVERAGING_UNSPECIFIED),
            **self._kw,
        )
        return Trim.from_pb(r.trim)

    @_client_errors
    def beat_map(self, model: str = "m1", steps_per_beat: int = 100, params=None) -> dict:
        """The beat-to-beat map linearised about the exact hover: {'phi', 'gamma', 'c_mean', 'd_mean', 'trim',
        'orbit_start', 'period', 'multipliers' (complex), 'exponents'}."""
        r = self._ana.LinearizeBeatMap(
            pb.LinearizeBeatMapRequest(model=_model(model), parameters=_params(params), steps_per_beat=steps_per_beat), **self._kw
        )
        return {
            "phi": _matrix(r.phi),
            "gamma": _matrix(r.gamma),
            "c_mean": _matrix(r.c_mean),
            "d_mean": _matrix(r.d_mean),
            "trim": Trim.from_pb(r.trim),
            "orbit_start": _state(r.orbit_start),
            "period": r.period,
            "multipliers": _poles(r.floquet_multipliers),
            "exponents": _poles(r.floquet_exponents),
        }

    @_client_errors
    def validity_map(self, wing_masses: Sequence[float] = (), frequencies_hz: Sequence[float] = (), steps_per_beat: int = 100,
                     params=None) -> List[Dict[str, Any]]:
        """Model 2's validity map over wing mass (kg per wing) x flapping frequency (Hz), what `hawkmoth map`
        computes: one dict per grid point in grid order (wing mass outer), with the quantity names of
        `hawkmoth map --json` and None where a quantity does not exist (no hover orbit, no trim or stable
        design); 'no_orbit' is None or the reason. Empty lists take the default grid (80 points, about 40 s on
        two cores)."""
        req = pb.ComputeValidityMapRequest(parameters=_params(params), wing_masses=[float(m) for m in wing_masses],
                                           frequencies_hz=[float(f) for f in frequencies_hz], steps_per_beat=steps_per_beat)
        names = ["exact_alpha_m_deg", "m1_exact_alpha_m_deg", "m1_m2_gap_deg", "first_order_alpha_m_deg",
                 "second_order_alpha_m_deg", "first_order_error_deg", "second_order_error_deg", "m1_first_order_error_deg",
                 "m1_second_order_error_deg", "floquet_max_real", "averaged_max_real", "growth_rate_error", "omega_over_wn",
                 "momentum_alpha_m_deg", "momentum_error_deg", "momentum_growth_rate_error"]
        points = []
        for m in sorted(self._ana.ComputeValidityMap(req, **self._kw), key=lambda m: m.index):
            d: Dict[str, Any] = {"wing_mass": m.wing_mass, "frequency_hz": m.frequency_hz, "no_orbit": m.no_orbit_reason or None}
            for n in names:
                d[n] = getattr(m, n) if m.HasField(n) else None
            d["max_stable_crossover"] = [getattr(m, f"max_stable_crossover_{k}") if m.HasField(f"max_stable_crossover_{k}") else None
                                         for k in ("continuous", "beat_mean", "beat_map")]
            points.append(d)
        return points

    @_client_errors
    def linearize(self, model: str = "m1", order: int = 1, speed: float = 0.0, free_pitch: bool = False, params=None,
                  averaging: str = "velocity", wind=None) -> dict:
        """Returns {'A', 'B', 'C', 'D', 'poles', 'trim', 'state_names', 'input_names', 'output_names'}."""
        r = self._ana.Linearize(
            pb.LinearizeRequest(model=_model(model), parameters=_params(params, wind), speed=speed, order=order, free_pitch=free_pitch,
                                averaging=_averaging(averaging)),
            **self._kw,
        )
        return {
            "A": _matrix(r.a),
            "B": _matrix(r.b),
            "C": _matrix(r.c),
            "D": _matrix(r.d),
            "B_wind": _matrix(r.b_wind),
            "poles": _poles(r.poles),
            "trim": Trim.from_pb(r.operating_point),
            "state_names": list(r.state_names),
            "input_names": list(r.input_names),
            "output_names": list(r.output_names),
        }

    def to_control(self, lin: dict):
        """A python-control `StateSpace` of a `linearize` result, with its named states, inputs and outputs
        (needs the `control` package)."""
        import control  # optional dependency

        return control.ss(lin["A"], lin["B"], lin["C"], lin["D"], states=lin["state_names"], inputs=lin["input_names"],
                          outputs=lin["output_names"])

    @_client_errors
    def session(self, model: str = "m1", steps_per_beat: int = 100, initial_state: Optional[Sequence[float]] = None, params=None,
                trim: str = "periodic", drive: Optional[Dict[str, float]] = None, wind=None, gusts=None) -> Session:
        """A vehicle; by default on the exact hover orbit at its controls (trim='periodic'), or at the averaged trim.
        `initial_state` is the body state [u, w, theta, q] or the model's whole state; Model 3 ('m3', the flap driven
        by the hinge torque) takes `drive={'rotor_ratio': .., 'quality': ..}`. `wind` is a steady wind, `gusts` (as
        `scenario`'s) blow as the session's time runs, held over each grid step."""
        req = pb.CreateSessionRequest(model=_model(model), parameters=_params(params, wind), steps_per_beat=steps_per_beat,
                                      trim=_trim_kind(trim))
        d = _drive(drive)
        if "inner_bandwidth" in d:
            raise ValueError("an open-loop session has no inner loop: drive takes rotor_ratio and quality")
        if "drive_rotor_ratio" in d:
            req.drive_rotor_ratio = d["drive_rotor_ratio"]
        if "drive_quality" in d:
            req.drive_quality = d["drive_quality"]
        if initial_state is not None and len(initial_state) == 4:
            u, w, th, q = initial_state
            req.initial_state.CopyFrom(pb.State(u=u, w=w, theta=th, q=q))
        elif initial_state is not None:
            req.initial_state_vector.extend(float(v) for v in initial_state)
        wind_msg = _wind(gusts, None)
        if wind_msg is not None:
            req.wind.CopyFrom(wind_msg)
        return Session(self, self._sim.CreateSession(req, **self._kw).session)

    @_client_errors
    def design_lqr(self, model: str = "m1", q: Sequence[float] = (), r: Sequence[float] = (), input_crossover: float = 0.0, params=None,
                   averaging: str = "velocity", wind=None) -> dict:
        """The LQ servo on the averaged hover model (Q on [u, w, theta, q] and the three error integrals, R on the
        controls; empty: the defaults), or the design matched to `input_crossover` (rad/s): {'K', 'A_aug',
        'B_aug', 'Q', 'R', 'closed_loop_poles', 'min_damping', 'settling_time_s', 'input_crossover_rad_s',
        'riccati_residual'}."""
        resp = self._ctl.DesignLqr(
            pb.DesignLqrRequest(model=_model(model), parameters=_params(params, wind), q=list(q), r=list(r), input_crossover=input_crossover,
                                averaging=_averaging(averaging)),
            **self._kw,
        )
        return {
            "K": _matrix(resp.k),
            "A_aug": _matrix(resp.a_aug),
            "B_aug": _matrix(resp.b_aug),
            "Q": np.array(resp.q),
            "R": np.array(resp.r),
            "closed_loop_poles": _poles(resp.closed_loop_poles),
            "min_damping": resp.min_damping,
            "settling_time_s": resp.settling_time_s,
            "input_crossover_rad_s": resp.input_crossover_rad_s,
            "riccati_residual": resp.riccati_residual,
        }

    @staticmethod
    def _spec(model, controller_model, fidelity, u_ref, w_ref, theta_ref, duration, q, r, params, steps_per_beat, decimate,
              trim="periodic", feedback="beat-map", drive=None, averaging="velocity", gusts=None, turbulence=None,
              wind=None) -> pb.ScenarioSpec:
        if fidelity not in _FIDELITIES:
            raise ValueError(f"fidelity must be one of {sorted(_FIDELITIES)}")
        if feedback not in _FEEDBACKS:
            raise ValueError(f"feedback must be one of {sorted(_FEEDBACKS)}")
        spec = pb.ScenarioSpec(
            model=_model(model),
            parameters=_params(params, wind),
            controller_model=_model(controller_model) if controller_model else pb.MODEL_UNSPECIFIED,
            q=list(q),
            r=list(r),
            fidelity=_FIDELITIES[fidelity],
            u_ref=u_ref,
            w_ref=w_ref,
            theta_ref=theta_ref,
            duration=duration,
            steps_per_beat=steps_per_beat,
            decimate=decimate,
            trim=_trim_kind(trim),
            feedback=_FEEDBACKS[feedback],
            averaging=_averaging(averaging),
            **_drive(drive),
        )
        wind = _wind(gusts, turbulence)
        if wind is not None:
            spec.wind.CopyFrom(wind)
        return spec

    @_client_errors
    def scenario(self, u_ref: float = 0.0, w_ref: float = 0.0, theta_ref: float = 0.0, fidelity: str = "periodic", model: str = "m1",
                 controller_model: Optional[str] = None, duration: float = 5.0, q=(), r=(), params=None,
                 steps_per_beat: int = 100, decimate: int = 10, trim: str = "periodic", feedback: str = "beat-map",
                 drive: Optional[Dict[str, float]] = None, averaging: str = "velocity", gusts=None, turbulence=None,
                 wind=None) -> dict:
        """A closed-loop step of the commands `u_ref`, `w_ref` (climb and horizontal speed, m/s) and `theta_ref`
        (rad), deviations from hover; returns arrays 'time' and the deviations from the operating point 'd_u',
        'd_w', 'd_theta', 'd_q', 'd_phi_0', 'd_alpha_m', 'd_alpha_0', and 'summary' (a `ScenarioSummary`), the
        names of the CLI's scenario CSV. A periodic run starts in exact hover
        and flies `feedback` ('beat-map', 'beat-mean' or 'continuous') unless trim='averaged' (the thesis).
        model='m3' flies Model 3 under the hierarchical controller; `drive` may set 'rotor_ratio', 'quality'
        and 'inner_bandwidth' (a multiple of the flapping frequency). averaging='momentum' designs and flies the
        averaged model averaged in momentum coordinates. `gusts` (a list of {'horizontal' or 'vertical': A, 'start': T,
        'duration': D}) and `turbulence` ({'intensity', 'scale', 'speed', 'seed'}) blow on the flown vehicle (periodic
        fidelity); a steady wind is the parameters 'wind_horizontal', 'wind_vertical'."""
        spec = self._spec(model, controller_model, fidelity, u_ref, w_ref, theta_ref, duration, q, r, params, steps_per_beat, decimate,
                          trim, feedback, drive, averaging, gusts, turbulence, wind)
        rows, summary = [], None
        for chunk in self._ctl.RunScenario(pb.RunScenarioRequest(scenario=spec), **self._kw):
            for s in chunk.samples:
                d, c = s.deviation, s.control_deviation
                rows.append((s.time, d.u, d.w, d.theta, d.q, c.phi_0, c.alpha_m, c.alpha_0))
            if chunk.HasField("summary"):
                summary = ScenarioSummary.from_pb(chunk.summary)
        a = np.array(rows).reshape(-1, 8)
        out = {n: a[:, i] for i, n in enumerate(SCENARIO_COLUMNS)}
        out["summary"] = summary
        return out

    @_client_errors
    def sweep(self, parameter: str, values: Sequence[float], **scenario) -> List[SweepResult]:
        """One closed-loop scenario per value of `parameter` (any `scenario` keyword), run in parallel on the
        server; a `SweepResult` per value, sorted by index."""
        keys = dict(model="m1", controller_model=None, fidelity="periodic", u_ref=0.0, w_ref=0.0, theta_ref=0.0, duration=5.0, q=(), r=(),
                    params=None, steps_per_beat=100, decimate=10, trim="periodic", feedback="beat-map", averaging="velocity")
        keys.update(scenario)
        spec = self._spec(**keys)
        req = pb.RunSweepRequest(scenario=spec, parameter=parameter, values=[float(v) for v in values])
        return sorted((SweepResult.from_pb(m) for m in self._ctl.RunSweep(req, **self._kw)), key=lambda m: m.index)

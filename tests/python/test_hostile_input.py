"""Hostile input, round 3: the service's sweeps, maps, analysis lanes, sizes, echoes and tokens, and the FMUs'
model-exchange state machine, each refused, bounded or reported as it should be (the FMU-state fuzzing is
`fmu/tests/fuzz_state.rs`; the Python package's own are in `test_native.py`)."""
import concurrent.futures as cf
import ctypes
import os
import signal
import subprocess
import threading
import time

import grpc
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model
from fmpy.fmi3 import FMU3Model

from conftest import HAWKMOTH, Server
from hawkmoth_client import Client, pb, rpc
from test_fmu import fmus  # noqa: F401 (the fixture that builds the FMUs)

R, I, N, U = (grpc.StatusCode.RESOURCE_EXHAUSTED, grpc.StatusCode.INVALID_ARGUMENT, grpc.StatusCode.NOT_FOUND,
              grpc.StatusCode.UNAUTHENTICATED)


def code_of(fn):
    with pytest.raises(grpc.RpcError) as e:
        fn()
    return e.value.code(), e.value.details()


def cpu_seconds(pid):
    """User plus system CPU time of a process (s)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def test_every_swept_value_is_held_to_the_memory_budget(client):
    spec = pb.ScenarioSpec(fidelity=pb.FIDELITY_PERIODIC, duration=600.0, decimate=1)
    # 600 s at 30 Hz keeps 1.8 million samples (within 256 MiB); at 120 Hz four times as many.
    got, details = code_of(lambda: list(client._ctl.RunSweep(pb.RunSweepRequest(scenario=spec, parameter="frequency_hz", values=[30.0, 120.0]), timeout=10)))
    assert got == R and "frequency_hz = 120" in details and "MiB" in details, details
    big = pb.ScenarioSpec(fidelity=pb.FIDELITY_PERIODIC, duration=600.0, decimate=1, parameters=[pb.ParameterOverride(name="frequency_hz", value=120.0)])
    assert code_of(lambda: list(client._ctl.RunScenario(pb.RunScenarioRequest(scenario=big), timeout=10)))[0] == R


def test_model3_settings_on_another_model_are_refused_by_runscenario_as_by_createsession(client):
    for field, value in [("drive_rotor_ratio", -7.0), ("inner_bandwidth", 1e300), ("drive_quality", 3.0)]:
        spec = pb.ScenarioSpec(model=pb.MODEL_M1, duration=0.1, **{field: value})
        got, details = code_of(lambda: list(client._ctl.RunScenario(pb.RunScenarioRequest(scenario=spec), timeout=10)))
        assert got == I and field in details and "MODEL_M3" in details, (field, details)
    got, details = code_of(lambda: client._sim.CreateSession(pb.CreateSessionRequest(model=pb.MODEL_M1, drive_quality=3.0), timeout=10))
    assert got == I and "drive_quality" in details and "MODEL_M3" in details
    # Model 3 itself checks the value.
    spec = pb.ScenarioSpec(model=pb.MODEL_M3, duration=0.1, drive_rotor_ratio=-7.0)
    assert code_of(lambda: list(client._ctl.RunScenario(pb.RunScenarioRequest(scenario=spec), timeout=10)))[0] == I


def test_size_limits_are_resource_exhausted(client):
    huge = pb.ComputeTrimRequest(parameters=[pb.ParameterOverride(name="x" * (5 << 20), value=1.0)])
    got, details = code_of(lambda: client._ana.ComputeTrim(huge, timeout=10))
    assert got == R and "too large" in details, details
    got, details = code_of(lambda: client._ana.ComputeTrim(pb.ComputeTrimRequest(), metadata=[("x-pad", "p" * 20_000)], timeout=10))
    assert got == R and "metadata" in details, details
    assert client.trim().residual < 1e-9


def test_echoed_input_has_its_control_and_bidirectional_characters_escaped(client):
    hostile = "s\x1b[2J\x00id\u202etxt"
    got, details = code_of(lambda: client._sim.GetSession(pb.GetSessionRequest(session_id=hostile), timeout=10))
    assert got == N
    assert "\x1b" not in details and "\x00" not in details and "\u202e" not in details, repr(details)
    assert "\\u{1b}[2J\\u{0}id\\u{202e}txt" in details, details
    got, details = code_of(lambda: client.trim(params={"bad\u202ename": 1.0}))
    assert got == I and "\u202e" not in details and "\\u{202e}" in details, details


def test_token_files_skip_comments_refuse_unsendable_tokens_and_bearer_is_case_insensitive(tmp_path):
    tok = tmp_path / "tokens"
    tok.write_text("# the tenants of this server\ns3cret\n")
    srv = Server("--token-file", str(tok))
    try:
        for header, code in [("Bearer # the tenants of this server", U), ("bearer s3cret", None), ("BEARER  s3cret", None), ("Basic s3cret", U)]:
            with grpc.insecure_channel(srv.target) as ch:
                stub = rpc.AnalysisServiceStub(ch)
                call = lambda: stub.ComputeTrim(pb.ComputeTrimRequest(), metadata=[("authorization", header)], timeout=10)
                if code is None:
                    assert call().trim.residual < 1e-9, header
                else:
                    assert code_of(call)[0] == code, header
    finally:
        assert srv.stop()[0] == 0
    for text, line in [("good\ntoken with space\n", "line 2"), ("j\u00e4ger\n", "line 1"), ("a\nb\na\n", "line 3")]:
        tok.write_text(text)
        p = subprocess.run([HAWKMOTH, "serve", "--addr", "127.0.0.1:0", "--token-file", str(tok)], capture_output=True, text=True, timeout=20)
        assert p.returncode != 0 and line in p.stderr, (text, p.stderr)


def test_a_validity_map_stops_at_its_deadline_and_at_sigterm_within_the_drain():
    srv = Server("--drain", "4")
    try:
        with Client(srv.target) as c:
            t0 = time.monotonic()
            got, _ = code_of(lambda: list(c._ana.ComputeValidityMap(pb.ComputeValidityMapRequest(), timeout=3)))
            assert got == grpc.StatusCode.DEADLINE_EXCEEDED
            time.sleep(1.5)
            busy = cpu_seconds(srv.proc.pid)
            time.sleep(1.0)
            # Idle: the points that were running stopped (a running point costs a whole core).
            assert cpu_seconds(srv.proc.pid) - busy < 0.3, "the map kept computing after its deadline"
            assert time.monotonic() - t0 < 8
        # SIGTERM in the middle of a map: the process exits within the drain.
        done = threading.Event()

        def read_map():
            with Client(srv.target) as c:
                try:
                    list(c._ana.ComputeValidityMap(pb.ComputeValidityMapRequest(), timeout=60))
                except grpc.RpcError:
                    pass
            done.set()

        threading.Thread(target=read_map, daemon=True).start()
        time.sleep(2.0)
        code, seconds = srv.stop(timeout=10)
        assert code == 0 and seconds < 4 + 1.5, seconds
    finally:
        if srv.proc.poll() is None:
            srv.proc.kill()


def test_heavy_analysis_calls_are_bounded_and_leave_the_cheap_ones_answered(tmp_path):
    tok = tmp_path / "tokens"
    tok.write_text("tenant-a\ntenant-b\n")
    srv = Server("--token-file", str(tok))
    try:
        with Client(srv.target, token="tenant-a") as a, Client(srv.target, token="tenant-b") as b:
            ka, kb = (("authorization", "Bearer tenant-a"),), (("authorization", "Bearer tenant-b"),)
            got, details = code_of(lambda: a._ana.LinearizeBeatMap(pb.LinearizeBeatMapRequest(model=pb.MODEL_M2, steps_per_beat=100_000), metadata=ka, timeout=5))
            assert got == R and "20000" in details, details
            # Tenant a fills its lane with heavy beat maps (seconds each)...
            heavy = [a._ana.LinearizeBeatMap.future(pb.LinearizeBeatMapRequest(model=pb.MODEL_M2, steps_per_beat=8000), metadata=ka, timeout=20) for _ in range(4)]
            time.sleep(0.5)
            # ... and everyone's cheap calls are still answered at once, as is tenant b's own heavy call.
            for c, k in ((a, ka), (b, kb)):
                t0 = time.monotonic()
                c._ana.ComputeTrim(pb.ComputeTrimRequest(model=pb.MODEL_M2), metadata=k, timeout=5)
                with c.session():
                    pass
                assert time.monotonic() - t0 < 2.0
            t0 = time.monotonic()
            b._ana.LinearizeBeatMap(pb.LinearizeBeatMapRequest(model=pb.MODEL_M1, steps_per_beat=1500), metadata=kb, timeout=15)
            waited = time.monotonic() - t0
            for f in heavy:
                f.cancel()
            assert waited < 8.0, f"tenant b's heavy call waited {waited:.1f} s behind tenant a's"
    finally:
        assert srv.stop(timeout=10)[0] == 0


# --- the FMUs' model-exchange state machine ---------------------------------------------------------------


def me_instance(path, tmp_path, version, name):
    md = read_model_description(path)
    d = extract(path, str(tmp_path / f"{name}{version}"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    cls = FMU2Model if version == "fmi2" else FMU3Model
    f = cls(guid=md.guid, unzipDirectory=d, modelIdentifier=md.modelExchange.modelIdentifier, instanceName=name)
    f.instantiate()
    if version == "fmi2":
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
    else:
        f.enterInitializationMode(startTime=0.0)
    return f, vr, len(md.derivatives)


def states(values):
    return (ctypes.c_double * len(values))(*values), len(values)


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_model_exchange_enforces_its_state_machine_and_the_states_domain(fmus, tmp_path, version):  # noqa: F811
    f, vr, n = me_instance(fmus[version]["HawkmothPlant"], tmp_path, version, "me")
    hover = [0.0] * n
    # In initialisation mode: no continuous-time calls.
    for call in (f.enterContinuousTimeMode, lambda: f.completedIntegratorStep(), lambda: f.setContinuousStates(*states(hover))):
        with pytest.raises(FMICallException):
            call()
    f.exitInitializationMode()
    if version == "fmi2":
        f.newDiscreteStates()
    else:
        f.updateDiscreteStates()
    # Event mode: the states are set in continuous-time mode only.
    with pytest.raises(FMICallException):
        f.setContinuousStates(*states(hover))
    f.enterContinuousTimeMode()
    x, _ = states(hover)
    f.getContinuousStates(x, n)
    f.setTime(0.01)
    f.setContinuousStates(x, n)
    # The time and the states are held to the domain co-simulation keeps.
    for t in (1e15, -1.0):
        with pytest.raises(FMICallException):
            f.setTime(t)
    for i, v in [(0, 1e6), (2, 1e10), (3, 1e8)]:
        bad = list(x)
        bad[i] = v
        with pytest.raises(FMICallException):
            f.setContinuousStates(*states(bad))
    # A seed that overflows the derivative is an error, not NaN with OK.
    q, dq = vr["q"], vr["der(q)"]
    f.setTime(0.0)  # at the orbit's start, where the pitch damping d(der(q))/dq is about -12 /s
    assert all(v == v for v in f.getDirectionalDerivative([dq], [q], [1.0]))
    with pytest.raises(FMICallException):
        f.getDirectionalDerivative([dq], [q], [1e308])
    f.completedIntegratorStep()
    f.enterEventMode()
    f.terminate()
    # After Terminate nothing moves the model on.
    for call in (lambda: f.setTime(0.02), lambda: f.setContinuousStates(x, n), f.enterEventMode, f.enterContinuousTimeMode):
        with pytest.raises(FMICallException):
            call()
    f.freeInstance()

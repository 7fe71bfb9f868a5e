"""The gRPC service through the Python client, against a real server on loopback."""
import concurrent.futures as cf
import json
import math
import subprocess
import time

import grpc
import numpy as np
import pytest
from grpc_health.v1 import health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha import reflection_pb2

from conftest import HAWKMOTH, Server
from hawkmoth_client import Client, pb

SERVICES = ["hawkmoth.v1.SimulationService", "hawkmoth.v1.AnalysisService", "hawkmoth.v1.ControlService"]


def cli_json(*args):
    return json.loads(subprocess.run([HAWKMOTH, *args], check=True, capture_output=True, text=True).stdout)


def list_services(target, version):
    ch = grpc.insecure_channel(target)
    call = ch.stream_stream(
        f"/grpc.reflection.{version}.ServerReflection/ServerReflectionInfo",
        request_serializer=reflection_pb2.ServerReflectionRequest.SerializeToString,
        response_deserializer=reflection_pb2.ServerReflectionResponse.FromString,
    )
    (resp,) = list(call(iter([reflection_pb2.ServerReflectionRequest(list_services="")]), timeout=10))
    ch.close()
    return sorted(s.name for s in resp.list_services_response.service)


@pytest.mark.parametrize("version", ["v1", "v1alpha"])
def test_reflection_lists_every_service(server, version):
    names = list_services(server.target, version)
    for s in SERVICES + ["grpc.health.v1.Health"]:
        assert s in names, names


def test_health_is_serving_for_the_server_and_each_service(server):
    with grpc.insecure_channel(server.target) as ch:
        stub = health_pb2_grpc.HealthStub(ch)
        for name in [""] + SERVICES:
            assert stub.Check(health_pb2.HealthCheckRequest(service=name), timeout=5).status == health_pb2.HealthCheckResponse.SERVING


def test_trim_and_linearize_match_the_cli(client):
    for model in ["m1", "m2"]:
        t = client.trim(model=model)
        cli = cli_json("trim", "--model", model, "--json")
        assert math.degrees(t.controls[1]) == pytest.approx(cli["controls"]["alpha_m_deg"], rel=1e-12)
        lin = client.linearize(model=model)
        cl = cli_json("linearize", "--model", model, "--json")
        np.testing.assert_array_equal(lin["A"], np.array(cl["A"]))
        np.testing.assert_array_equal(lin["B"], np.array(cl["B"]))
        assert lin["state_names"] == ["u", "w", "theta", "q"]
        assert lin["input_names"] == ["phi_0", "alpha_m", "alpha_0"]
    lin2 = client.linearize(order=2)
    assert lin2["A"].shape == (4, 4)


def test_steps_save_restore_replay_identically(client):
    with client.session() as s:
        for _ in range(1000):
            s.step(duration=1 / 3000)  # one RK4 step at 100 steps per beat
        saved = s.save()
        first = [s.step(wing_beats=1) for _ in range(10)]
        s.restore(saved)
        again = [s.step(wing_beats=1) for _ in range(10)]
        for (ta, xa), (tb, xb) in zip(first, again):
            assert ta == tb
            np.testing.assert_array_equal(xa, xb)
        assert s.info().steps == 1000 + 10 * 100


def test_a_step_sequence_gives_the_cli_trajectory(client):
    csv = subprocess.run([HAWKMOTH, "simulate", "--duration", "0.1", "--steps-per-beat", "100"], check=True, capture_output=True, text=True).stdout
    rows = [list(map(float, l.split(","))) for l in csv.splitlines()[1:]]
    with client.session() as s:
        for row in rows[1:]:
            t, x = s.step(duration=1 / 3000)
            assert t == pytest.approx(row[0], abs=1e-15)
            np.testing.assert_array_equal(x, np.array(row[1:5]))  # bit for bit
    with client.session() as s:
        sim = s.simulate(0.1)
        np.testing.assert_array_equal(sim["u"], np.array([r[1] for r in rows[1:]]))
        np.testing.assert_array_equal(sim["q"], np.array([r[4] for r in rows[1:]]))


def test_simulate_packed_and_in_messages_give_the_same_bits(client):
    # Model 3's state is longer than the body's (the flap's angle and rate); 0.3 s at 3000 steps/s over a
    # decimation that does not divide a chunk.
    for model in ("m1", "m3"):
        runs = []
        for packed in (True, False):
            with client.session(model=model) as s:
                runs.append(s.simulate(0.3, decimate=7, packed=packed))
        assert runs[0].keys() == runs[1].keys() and len(runs[0]) == 1 + len(s.state_names)
        assert len(runs[0]["time"]) == 900 // 7
        for k in runs[0]:
            np.testing.assert_array_equal(runs[0][k], runs[1][k])


def test_simulate_streams_in_chunks(client):
    with client.session() as s:
        out = s.simulate(10.0)
        assert len(out["time"]) == 30000
        assert np.all(np.isfinite(out["q"]))
        assert out["time"][-1] == pytest.approx(10.0)


def test_a_ten_second_periodic_scenario_streams(client):
    run = client.scenario(u_ref=0.3, fidelity="periodic", duration=10.0)
    assert len(run["time"]) == 3001
    assert run["summary"].followed and not run["summary"].diverged
    assert np.mean(run["d_u"][-300:]) == pytest.approx(0.3, rel=0.1)
    assert run["summary"].final_mean_deviation["d_u"] == pytest.approx(0.3, rel=0.1)
    lin = client.scenario(u_ref=0.3, fidelity="linear", duration=10.0)
    assert len(lin["time"]) == len(run["time"])


def test_a_sweep_runs_in_parallel_and_reports_each_value(client):
    vals = [0.0, 0.006, 0.012, -1.0e9]
    res = client.sweep("hinge_offset", vals, u_ref=0.1, duration=2.0, fidelity="averaged")
    assert [r.index for r in res] == [0, 1, 2, 3]
    for r in res[:3]:
        assert r.error == "" and r.summary.followed
    assert res[3].error  # the absurd value is reported, the others still run
    bad = client.sweep("body_mass", [-1.0], duration=1.0)
    assert "body_mass" in bad[0].error


def code_of(fn):
    with pytest.raises(grpc.RpcError) as e:
        fn()
    return e.value.code(), e.value.details()


def test_errors_have_precise_codes_and_the_server_lives_on(client):
    I, N, F, R = (grpc.StatusCode.INVALID_ARGUMENT, grpc.StatusCode.NOT_FOUND, grpc.StatusCode.FAILED_PRECONDITION, grpc.StatusCode.RESOURCE_EXHAUSTED)
    cases = [
        (lambda: client.trim(params={"body_mass": float("nan")}), I, "body_mass"),
        (lambda: client.trim(params={"body_inertia_y": float("inf")}), I, "body_inertia_y"),
        (lambda: client.trim(params={"wing_mass": -1.0}), I, "wing_mass"),
        (lambda: client.trim(params={"no_such": 1.0}), I, "no_such"),
        (lambda: client._ana.ComputeTrim(pb.ComputeTrimRequest(model=7)), I, "model"),
        (lambda: client.trim(speed=float("nan")), I, "speed"),
        (lambda: client._sim.Step(pb.StepRequest(session_id="nope", duration=0.1)), N, "nope"),
        (lambda: client._sim.GetSession(pb.GetSessionRequest(session_id="nope")), N, "nope"),
        (lambda: client.design_lqr(q=[1, 2]), I, "Q"),
        (lambda: client.design_lqr(r=[1, -1, 1]), I, "R"),
        (lambda: client.scenario(duration=1e6), R, "duration"),
        (lambda: client.sweep("hinge_offset", [0.005, float("nan")]), I, "values"),
        # Inputs that leave the numerics without an answer blame the request, not the server.
        (lambda: client.trim(params={"body_mass": 1e308}), F, "numerical"),
        (lambda: client.design_lqr(r=[1e-300] * 3), F, "R"),
        (lambda: client.sweep("hinge_offset", [float("inf")]), I, "values"),
        (lambda: client.session(initial_state=[51.0, 0.0, 1.57, 0.0]).__enter__(), I, "`u`"),
        (lambda: client.session(initial_state=[0.0, 0.0, 1.57, 1e308]).__enter__(), I, "`q`"),
    ]
    with client.session() as s:
        cases += [
            (lambda: s.step(duration=-1.0), I, "duration"),
            (lambda: s.step(duration=0.0), I, "duration"),
            (lambda: s.step(duration=1e9), R, "duration"),
            (lambda: s.step(duration=0.01, controls=[0.0, 2.0, 0.0]), I, "pitch_amplitude_deg"),
            (lambda: s.restore(b"garbage"), I, "state"),
        ]
        for fn, code, word in cases:
            got, details = code_of(fn)
            assert got == code, (word, got, details)
            assert word in details, (word, details)
            # ... and the next request is answered.
            assert client.trim().residual < 1e-9
    # A diverged session refuses further steps (4 RK4 steps per beat cannot follow this light a body).
    with client.session(params={"body_inertia_y": 1e-9}, steps_per_beat=4, trim="averaged") as s:
        s.step(duration=1.0)
        assert s.info().status == pb.SESSION_STATUS_DIVERGED
        got, details = code_of(lambda: s.step(duration=0.01))
        assert got == F and "diverged" in details


def test_session_limit_is_resource_exhausted():
    srv = Server("--max-sessions", "2")
    try:
        with Client(srv.target) as c:
            a, b = c.session(), c.session()
            got, _ = code_of(lambda: c.session())
            assert got == grpc.StatusCode.RESOURCE_EXHAUSTED
            a.delete()
            c.session()  # room again
            assert len(c._sim.ListSessions(pb.ListSessionsRequest()).sessions) == 2
    finally:
        assert srv.stop()[0] == 0


def test_token_is_required_when_configured(tmp_path):
    tok = tmp_path / "token"
    tok.write_text("s3cret\n")
    srv = Server("--token-file", str(tok))
    try:
        with Client(srv.target) as c:
            got, _ = code_of(lambda: c.trim())
            assert got == grpc.StatusCode.UNAUTHENTICATED
        with Client(srv.target, token="s3cret") as c:
            assert c.trim().residual < 1e-9
        with grpc.insecure_channel(srv.target) as ch:  # health stays open for probes
            assert health_pb2_grpc.HealthStub(ch).Check(health_pb2.HealthCheckRequest(), timeout=5).status == 1
    finally:
        assert srv.stop()[0] == 0


def test_64_concurrent_clients_are_isolated_and_memory_stays_bounded(server):
    beats = 60  # 2 s of flight per client, in one-beat steps
    with Client(server.target) as c:
        with c.session() as ref:
            alone = [ref.step(wing_beats=1)[1] for _ in range(beats)]
    rss0 = server.rss_kib()

    def fly(k):
        with Client(server.target) as c:
            with c.session() as s:
                return [s.step(wing_beats=1)[1] for _ in range(beats)]

    with cf.ThreadPoolExecutor(64) as ex:
        results = list(ex.map(fly, range(64)))
    for r in results:
        for a, b in zip(r, alone):
            np.testing.assert_array_equal(a, b)
    rss1 = server.rss_kib()
    assert rss1 - rss0 < 64 * 1024, (rss0, rss1)  # less than 64 MiB grown for 64 sessions


def test_sigterm_stops_the_server_within_five_seconds():
    srv = Server()
    with Client(srv.target) as c:
        c.trim()
    code, seconds = srv.stop()
    assert code == 0 and seconds < 5.0


def test_a_deadline_stops_the_work_and_the_session_stays_usable(client):
    with client.session() as s:
        long = pb.StepRequest(session_id=s.id, duration=3000.0)  # 9e6 RK4 steps, seconds of work
        t0 = time.monotonic()
        with pytest.raises(grpc.RpcError) as e:
            client._sim.Step(long, timeout=0.3)
        # Whichever side notices first, the status is DEADLINE_EXCEEDED: the server answers it just before
        # the deadline (tonic's own timer would say CANCELLED "Timeout expired").
        assert e.value.code() == grpc.StatusCode.DEADLINE_EXCEEDED, e.value
        # The worker notices: the session is free again within a moment (UNAVAILABLE until then), part-way through.
        while True:
            try:
                info = s.info()
                break
            except grpc.RpcError as busy:
                assert busy.code() == grpc.StatusCode.UNAVAILABLE
                assert time.monotonic() - t0 < 2.0, "the step kept running after its deadline"
                time.sleep(0.01)
        assert time.monotonic() - t0 < 2.0
        assert 0 < info.steps < 9_000_000
        steps = info.steps
        time.sleep(0.3)
        assert s.info().steps == steps  # nothing is still stepping it
        s.step(wing_beats=1)


def test_a_busy_session_answers_unavailable_and_the_server_stays_responsive(client):
    with client.session() as s:
        fut = client._sim.Step.future(pb.StepRequest(session_id=s.id, duration=1000.0), timeout=30)  # ~1.5 s of work
        time.sleep(0.2)
        t0 = time.monotonic()
        got, _ = code_of(lambda: s.info())
        assert got == grpc.StatusCode.UNAVAILABLE
        assert client.trim().residual < 1e-9  # other work is served meanwhile
        listed = client._sim.ListSessions(pb.ListSessionsRequest()).sessions
        assert any(x.id == s.id for x in listed)
        assert time.monotonic() - t0 < 1.0
        assert fut.result().time == pytest.approx(1000.0)


def test_the_exact_hover_through_the_service_matches_the_cli_and_model_2_flies(client):
    t = client.trim(model="m2", kind="periodic")
    cli = cli_json("trim", "--periodic", "--model", "m2", "--json")
    assert math.degrees(t.controls[1]) == pytest.approx(cli["controls"]["alpha_m_deg"], rel=1e-12)
    assert abs(t.state[0]) < 1e-10 and abs(t.state[1]) < 1e-10
    bm = client.beat_map(model="m2")
    fl = cli_json("floquet", "--model", "m2", "--steps-per-beat", "100", "--json")
    np.testing.assert_array_equal(bm["phi"], np.array(fl["exact_hover"]["beat_map"]["phi"]))
    np.testing.assert_array_equal(bm["gamma"], np.array(fl["exact_hover"]["beat_map"]["gamma"]))
    # A Model 2 session at its trim controls hovers: it starts on the exact orbit.
    with client.session(model="m2") as s:
        out = s.simulate(5.0)
        assert abs(np.mean(out["u"][-1000:])) < 1e-3 and abs(np.mean(out["w"][-1000:])) < 1e-3
    # The default scenario flies Model 2 with the beat-map servo, and the beat-mean servo too: hover and
    # the four steps of a real vehicle's envelope; the thesis's servo does not hold it.
    for feedback in ["beat-map", "beat-mean"]:
        for cmd in [{}, {"w_ref": 0.3}, {"w_ref": -0.3}, {"u_ref": -0.3}, {"u_ref": 0.05}]:
            run = client.scenario(model="m2", duration=5.0, feedback=feedback, **cmd)
            assert run["summary"].followed, (feedback, cmd, run["summary"])
            assert all(first is None for first, _ in run["summary"].saturation), (feedback, cmd)
            tail = slice(-100, None)  # ten whole beats at 10 samples per beat
            for name in ("u", "w"):
                want = cmd.get(f"{name}_ref", 0.0)
                tol = 0.1 * abs(want) if want else 1e-3
                got = run[f"d_{name}"][tail].mean()
                assert abs(got - want) <= tol, (feedback, cmd, name, got)
    thesis = client.scenario(model="m2", duration=5.0, feedback="continuous")
    assert not thesis["summary"].followed
    with pytest.raises(ValueError):
        client.scenario(feedback="no-such")
    got, details = code_of(lambda: client.trim(model="m2", kind="periodic", params={"wing_mass": 7e-5}))
    assert got == grpc.StatusCode.INVALID_ARGUMENT and "alpha_m" in details


def _fnv1a(b):
    h = 0xCBF29CE484222325
    for x in b:
        h = ((h ^ x) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def test_a_forged_or_corrupt_saved_state_is_refused_and_the_session_kept(client):
    import struct

    with client.session() as s:
        s.step(duration=0.1)
        blob = s.save()
        before = s.info()

        def forged(offset, fmt, value):
            b = bytearray(blob[:-8])
            b[offset:offset + struct.calcsize(fmt)] = struct.pack(fmt, value)
            return bytes(b) + struct.pack("<Q", _fnv1a(b))

        corrupt = bytearray(blob)
        corrupt[30] ^= 1
        for bad, word in [(bytes(corrupt), "checksum"), (forged(14, "<Q", 2**64 - 1), "step counter"),
                          (forged(23, "<d", 1e308), "`u`"), (forged(23, "<d", float("nan")), "`u`"),
                          (forged(22, "<B", 200), "truncated")]:
            got, details = code_of(lambda: s.restore(bad))
            assert got == grpc.StatusCode.INVALID_ARGUMENT and word in details, (word, details)
        # The session is unchanged and the genuine blob still restores.
        assert s.info().time == before.time
        s.restore(blob)
        s.step(duration=0.01)


def test_errors_repeat_the_input_shortened_and_never_say_nan(client):
    got, details = code_of(lambda: client.trim(params={"x" * 100_000: 1.0}))
    assert got == grpc.StatusCode.INVALID_ARGUMENT and "100000 characters" in details and len(details) < 2000
    got, details = code_of(lambda: client._sim.GetSession(pb.GetSessionRequest(session_id="s" * 1_000_000)))
    assert got == grpc.StatusCode.NOT_FOUND and "1000000 characters" in details
    got, details = code_of(lambda: client.trim(params={"pitch_amplitude_deg": 95.0}))
    assert got == grpc.StatusCode.INVALID_ARGUMENT and "(0, 90)" in details and "NaN" not in details
    got, details = code_of(lambda: client.design_lqr(q=[1, 2]))
    assert "exactly 7 entries, got 2" in details and "NaN" not in details


def test_cli_errors_name_the_field_and_echo_the_input():
    cases = [
        (["trim", "--param", "body_mass=abc"], "body_mass=abc"),
        (["trim", "--param", "body_mass"], "NAME=VALUE"),
        (["scenario", "--command", "u=abc"], "u=abc"),
        (["scenario", "--command", "x=1"], "`x`"),
        (["scenario", "--command", "u=0.1", "--fidelity", "linear", "--csv", "/no/such/folder/x.csv"], "/no/such/folder/x.csv"),
        (["trim", "--param", "pitch_amplitude_deg=95"], "(0, 90)"),
    ]
    for args, word in cases:
        p = subprocess.run([HAWKMOTH, *args], capture_output=True, text=True)
        assert p.returncode == 2, (args, p.returncode, p.stderr)
        assert word in p.stderr and "NaN" not in p.stderr, (args, p.stderr)


def test_the_cli_linearises_on_the_exact_orbit_as_the_service_does(client):
    cli = cli_json("linearize", "--model", "m2", "--periodic", "--json")
    svc = client.beat_map(model="m2")
    np.testing.assert_array_equal(np.array(cli["beat_map"]["phi"]), svc["phi"])
    np.testing.assert_array_equal(np.array(cli["beat_map"]["gamma"]), svc["gamma"])
    assert cli["state_names"] == ["u", "w", "theta", "q"] and cli["input_names"] == ["phi_0", "alpha_m", "alpha_0"]

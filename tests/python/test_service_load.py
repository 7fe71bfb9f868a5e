"""Work that is bounded and stops when nobody waits for it, cheap calls that never queue behind heavy ones,
shutdown under load, and sessions that belong to their tenant (issue: hostile input and heavy load). Every
server here is started on loopback by the test and stopped by it; all traffic is bounded in count and time."""
import os
import time

import grpc
import pytest

from conftest import Server
from hawkmoth_client import Client, pb


def cpu_seconds(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def long_spec(**kw):
    # 600 s of the periodic Model 1 closed loop: about 10 s of CPU, far longer than any test waits.
    return pb.ScenarioSpec(fidelity=pb.FIDELITY_PERIODIC, u_ref=0.1, duration=600.0, decimate=3000, **kw)


def settles(pid, seconds=1.5):
    """CPU time the server burns over `seconds` of wall time."""
    c0 = cpu_seconds(pid)
    time.sleep(seconds)
    return cpu_seconds(pid) - c0


def test_cancelled_work_stops_within_a_fraction_of_a_second():
    srv = Server()
    try:
        with Client(srv.target) as c:
            c.trim()  # warm
            for start in (
                lambda: c._ctl.RunScenario(pb.RunScenarioRequest(scenario=long_spec()), timeout=60),
                lambda: c._ctl.RunSweep(pb.RunSweepRequest(scenario=long_spec(), parameter="wing_mass",
                                                            values=[1e-5 * i for i in range(1, 65)]), timeout=60),
            ):
                call = start()
                time.sleep(0.8)
                call.cancel()
                time.sleep(0.3)
                burnt = settles(srv.proc.pid)
                assert burnt < 0.3, f"the server kept computing after the cancel: {burnt:.2f} s of CPU in 1.5 s"
                t0 = time.monotonic()
                c.trim(model="m2")
                assert time.monotonic() - t0 < 2.0
            # Simulate with a decimation so large that no chunk ever fills: the stream still stops.
            with c.session() as s:
                stream = c._sim.Simulate(pb.SimulateRequest(session_id=s.id, horizon=3000.0, decimate=10**9), timeout=60)
                time.sleep(0.8)
                stream.cancel()
                time.sleep(0.3)
                assert settles(srv.proc.pid) < 0.3
    finally:
        assert srv.stop()[0] == 0


def test_a_deadline_stops_a_scenario_and_frees_the_pool():
    srv = Server()
    try:
        with Client(srv.target) as c:
            with pytest.raises(grpc.RpcError) as e:
                list(c._ctl.RunScenario(pb.RunScenarioRequest(scenario=long_spec()), timeout=0.5))
            assert e.value.code() == grpc.StatusCode.DEADLINE_EXCEEDED
            time.sleep(0.3)
            assert settles(srv.proc.pid, 1.0) < 0.3
    finally:
        assert srv.stop()[0] == 0


def test_analysis_calls_are_not_queued_behind_simulations():
    srv = Server()
    try:
        with Client(srv.target) as c:
            c.trim()
            # Many more heavy calls than the scenario pool has slots (one per core).
            heavy = [c._ctl.RunScenario(pb.RunScenarioRequest(scenario=long_spec()), timeout=60)
                     for _ in range(4 * 2 * (os.cpu_count() or 2))]
            time.sleep(0.5)
            worst = 0.0
            for _ in range(20):
                t0 = time.monotonic()
                c.trim(model="m2")
                worst = max(worst, time.monotonic() - t0)
            for h in heavy:
                h.cancel()
            assert worst < 1.0, f"ComputeTrim waited {worst:.2f} s behind the simulations"
    finally:
        assert srv.stop()[0] == 0


def test_a_request_beyond_the_memory_budget_is_refused_before_it_starts():
    srv = Server()
    try:
        with Client(srv.target) as c:
            spec = pb.ScenarioSpec(fidelity=pb.FIDELITY_PERIODIC, duration=60.0, steps_per_beat=27000, decimate=1)
            t0 = time.monotonic()
            with pytest.raises(grpc.RpcError) as e:
                list(c._ctl.RunScenario(pb.RunScenarioRequest(scenario=spec), timeout=30))
            assert e.value.code() == grpc.StatusCode.RESOURCE_EXHAUSTED
            assert "MiB" in e.value.details() and "decimate" in e.value.details(), e.value.details()
            assert time.monotonic() - t0 < 1.0
            assert srv.rss_kib() < 512 * 1024
    finally:
        assert srv.stop()[0] == 0


def test_sigterm_under_load_exits_within_the_drain_time():
    srv = Server("--drain", "2")
    with Client(srv.target) as c:
        calls = [c._ctl.RunScenario(pb.RunScenarioRequest(scenario=long_spec()), timeout=60) for _ in range(12)]
        time.sleep(1.0)
        code, took = srv.stop(timeout=10)
        for f in calls:
            f.cancel()
    assert code == 0
    assert took < 3.0, f"exit took {took:.1f} s with a 2 s drain"


def test_sessions_belong_to_the_tenant_that_created_them(tmp_path):
    tok = tmp_path / "tokens"
    tok.write_text("alpha-token\nbeta-token\n")
    srv = Server("--token-file", str(tok))
    try:
        with Client(srv.target, token="alpha-token") as a, Client(srv.target, token="beta-token") as b:
            sa = a.session()
            sb = b.session()
            assert len(sa.id) == 33 and sa.id != sb.id
            ids = [x.id for x in a._sim.ListSessions(pb.ListSessionsRequest(), **a._kw).sessions]
            assert ids == [sa.id]
            for call in (
                lambda: b._sim.GetSession(pb.GetSessionRequest(session_id=sa.id), **b._kw),
                lambda: b._sim.Step(pb.StepRequest(session_id=sa.id, wing_beats=1), **b._kw),
                lambda: b._sim.SaveState(pb.SaveStateRequest(session_id=sa.id), **b._kw),
                lambda: b._sim.DeleteSession(pb.DeleteSessionRequest(session_id=sa.id), **b._kw),
            ):
                with pytest.raises(grpc.RpcError) as e:
                    call()
                assert e.value.code() == grpc.StatusCode.NOT_FOUND
            sa.step(wing_beats=1)  # still there for its owner
            sa.delete()
            sb.delete()
    finally:
        assert srv.stop()[0] == 0


def test_input_caused_failures_blame_the_input_not_the_server():
    srv = Server()
    try:
        with Client(srv.target) as c:
            for call in (lambda: c.trim(params={"body_mass": 1e308}), lambda: c.design_lqr(r=[1e-300] * 3),
                         lambda: c.session(params={"body_mass": 1e308})):
                with pytest.raises(grpc.RpcError) as e:
                    call()
                assert e.value.code() in (grpc.StatusCode.INVALID_ARGUMENT, grpc.StatusCode.FAILED_PRECONDITION), e.value
    finally:
        assert srv.stop()[0] == 0

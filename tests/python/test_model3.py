"""Model 3 (the motor-driven wing) from outside the Rust code: the inner loop's gains against an independent
pole computation (numpy), and the hierarchical closed loop giving the same numbers through the CLI and the
gRPC service."""
import csv
import json
import subprocess

import grpc
import numpy as np
import pytest

from conftest import HAWKMOTH
from hawkmoth_client import pb
from test_fmu import fmus  # noqa: F401  (fixture)


def model3_json(*args):
    out = subprocess.run([HAWKMOTH, "model3", "--json", *args], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def test_the_inner_loop_places_its_four_roots_at_minus_lambda():
    v = model3_json("--duration", "0.1")
    lp, act = v["inner_loop"], v["actuator"]
    kp, kd, k1, k2 = (lp["gains"][k] for k in ("k_p", "k_d", "k_1", "k_2"))
    i, w, lam = lp["inertia"], lp["omega"], lp["bandwidth"]
    b, k = act["damping"], act["stiffness"]
    # States [e, e', xi1, xi2]: I e'' + B e' + K e = -kp e - kd e' - k1 xi1 - k2 xi2, xi1' = xi2, xi2' = -w^2 xi1 + e.
    a = np.array([
        [0, 1, 0, 0],
        [-(k + kp) / i, -(b + kd) / i, -k1 / i, -k2 / i],
        [0, 0, 0, 1],
        [1, 0, -w * w, 0],
    ])
    # A fourfold root is ill-conditioned for eigenvalues; its characteristic polynomial is not.
    np.testing.assert_allclose(np.poly(a), np.poly([-lam] * 4), rtol=1e-6)
    assert v["tracking"]["amplitude_error"] < 0.02 and abs(v["tracking"]["phase_error_deg"]) < 5


def test_cli_and_service_fly_model3_to_the_same_numbers(client, tmp_path):
    path = tmp_path / "m3.csv"
    v = model3_json("--command", "w=0.3", "--csv", str(path))
    with open(path) as f:
        rows = list(csv.DictReader(f))
    cli_w = np.array([float(r["d_w"]) for r in rows])
    cli_u = np.array([float(r["d_u"]) for r in rows])
    run = client.scenario(model="m3", w_ref=0.3, fidelity="periodic")
    np.testing.assert_allclose(run["d_w"], cli_w, rtol=0, atol=1e-12)
    np.testing.assert_allclose(run["d_u"], cli_u, rtol=0, atol=1e-12)
    assert run["summary"].followed and not run["summary"].diverged
    assert abs(v["closed_loop"]["final_beat_mean_deviation"]["d_w"] - 0.3) < 0.03
    # The drive settings reach the server: a stiffer inner loop flies the same step a little differently.
    stiff = client.scenario(model="m3", w_ref=0.3, drive={"inner_bandwidth": 4.0})
    assert stiff["summary"].followed and np.max(np.abs(stiff["d_w"] - run["d_w"])) > 1e-9
    with pytest.raises(ValueError):
        client.scenario(model="m3", drive={"stiffness": 1.0})


def test_the_service_trims_model3_as_the_cli_does(client):
    v = model3_json("--duration", "0.1")
    t = client.trim(model="m3", kind="periodic")
    named = [v["hover"]["controls"][f"{n}_deg"] for n in ("phi_0", "alpha_m", "alpha_0")]
    np.testing.assert_allclose(np.degrees(t.controls), named, rtol=0, atol=1e-12)
    assert v["closed_loop"]["command"] == {"u_ref": 0.0, "w_ref": 0.0, "theta_ref": 0.0}
    assert abs(t.state[0]) < 1e-9 and abs(t.state[1]) < 1e-9


def test_the_service_refuses_model3_where_it_does_not_fly_it(client):
    with pytest.raises(grpc.RpcError) as e:
        client.trim(model="m3")
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT and "MODEL_M3" in e.value.details()
    # An unset kind is not taken for the periodic one (as `hawkmoth trim --model m3` refuses without --periodic).
    with pytest.raises(grpc.RpcError) as e:
        client._ana.ComputeTrim(pb.ComputeTrimRequest(model=pb.MODEL_M3), timeout=10)
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT and "PERIODIC" in e.value.details()
    with pytest.raises(grpc.RpcError) as e:
        client.linearize(model="m3")
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT and "MODEL_M3" in e.value.details()
    with pytest.raises(grpc.RpcError) as e:
        client.scenario(model="m3", fidelity="linear")
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    with pytest.raises(grpc.RpcError) as e:
        client.scenario(model="m3", feedback="continuous")
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT


def test_the_closed_loop_fmu_flies_model3_as_the_cli_does(fmus, tmp_path):  # noqa: F811
    from fmpy import simulate_fmu

    path = tmp_path / "m3.csv"
    model3_json("--command", "w=0.3", "--csv", str(path))
    with open(path) as f:
        rows = list(csv.DictReader(f))
    cli_t = np.array([float(r["time"]) for r in rows])
    cli_w = np.array([float(r["d_w"]) for r in rows])  # hover's w is 0: the deviation is the FMU's absolute w
    for version in ("fmi2", "fmi3"):
        # Communicating at every RK4 grid step (1/3000 s) is the CLI's sampled loop exactly.
        r = simulate_fmu(fmus[version]["HawkmothClosedLoop"], stop_time=5.0, output_interval=1 / 3000,
                         start_values={"model": 3, "w_ref": 0.3})
        got = np.interp(cli_t, r["time"], r["w"])
        np.testing.assert_allclose(got, cli_w, rtol=0, atol=1e-9)
        assert abs(np.mean(r["w"][-300:]) - 0.3) < 0.03
    # The plant FMU has no hinge-torque input: model 3 is refused at initialisation (HawkmothDrivenPlant has it).
    with pytest.raises(Exception):
        simulate_fmu(fmus["fmi2"]["HawkmothPlant"], stop_time=0.01, start_values={"model": 3})


def simulate_m3_csv(tmp_path, *args):
    path = tmp_path / "open.csv"
    subprocess.run([HAWKMOTH, "simulate", "--model", "m3", "--csv", str(path), *args], check=True, timeout=120)
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def test_the_driven_plant_fmu_takes_the_hinge_torque_as_the_cli_does(fmus, tmp_path):  # noqa: F811
    from fmpy import simulate_fmu

    # Zero input hovers on Model 2's exact orbit; a torque step of 1e-4 N m (12 % of the hover torque's
    # peak) is a different run. Both must equal `hawkmoth simulate --model m3` at every grid step.
    for torque in (0.0, 1e-4):
        cli = simulate_m3_csv(tmp_path, "--duration", "0.5", "--hinge-torque", str(torque))
        for version in ("fmi2", "fmi3"):
            r = simulate_fmu(fmus[version]["HawkmothDrivenPlant"], stop_time=0.5, output_interval=1 / 3000,
                             start_values={"d_hinge_torque": torque})
            assert len(r) == len(cli["time"])
            for name in ("u", "w", "theta", "q", "phi", "phi_dot", "alpha", "hinge_torque"):
                np.testing.assert_allclose(r[name], cli[name], rtol=0, atol=1e-12 * (1 + np.max(np.abs(cli[name]))),
                                           err_msg=f"{version} {name} at torque {torque}")
    hover = simulate_m3_csv(tmp_path, "--duration", "0.5")
    pushed = simulate_m3_csv(tmp_path, "--duration", "0.5", "--hinge-torque", "1e-4")
    # The flap amplitude grows under the extra torque; at zero input it stays on the stroke.
    assert np.max(np.abs(pushed["phi"] - hover["phi"])) > 1e-3
    stroke = simulate_m3_csv(tmp_path, "--duration", "0.1")
    assert np.max(np.abs(stroke["phi"])) == pytest.approx(np.radians(50), rel=1e-3)


def test_the_driven_plant_fmu_state_round_trips_and_bad_input_is_refused(fmus, tmp_path):  # noqa: F811
    from test_fmu import Slave

    for version in ("fmi2", "fmi3"):
        s = Slave(fmus[version]["HawkmothDrivenPlant"], tmp_path, "drv", version)
        s.init(d_hinge_torque=2e-5)
        dt = 1 / 3000

        def run(t0, n):
            out = []
            for k in range(n):
                s.f.doStep(currentCommunicationPoint=t0 + k * dt, communicationStepSize=dt)
                out.append(s.get("u", "w", "theta", "q", "phi", "phi_dot", "hinge_torque"))
            return np.array(out)

        run(0.0, 300)
        state = s.save()
        a = run(0.1, 300)
        s.load(s.deserialize(s.serialize(state)))
        np.testing.assert_array_equal(a, run(0.1, 300))
        s.f.freeInstance()
    for bad in ({"quality": 0.0}, {"rotor_ratio": -1.0}):
        with pytest.raises(Exception):
            simulate_fmu(fmus["fmi2"]["HawkmothDrivenPlant"], stop_time=0.01, start_values=bad)


def test_a_model3_session_steps_the_torque_driven_plant_as_the_cli_does(client, tmp_path):
    # Zero torque input hovers; every Step equals `hawkmoth simulate --model m3` bit for bit, with the
    # model's own six states and three inputs named by the session.
    hover = simulate_m3_csv(tmp_path, "--duration", "0.1")
    pushed = simulate_m3_csv(tmp_path, "--duration", "0.1", "--hinge-torque", "1e-4")
    names = ["u", "w", "theta", "q", "phi", "phi_dot"]
    with client.session(model="m3") as s:
        assert s.state_names == names
        assert s.input_names == ["d_hinge_torque", "alpha_m", "alpha_0"]
        assert s.trim_inputs[0] == 0.0 and s.trim_inputs[1] == pytest.approx(s.trim.controls[1])
        for k in range(1, 31):
            t, x = s.step(duration=1 / 3000)
            assert t == pytest.approx(hover["time"][k], abs=1e-15)
            np.testing.assert_array_equal(x, np.array([hover[n][k] for n in names]))
        saved = s.save()
        sim = s.simulate(0.1 - 30 / 3000)
        np.testing.assert_array_equal(sim["phi_dot"], hover["phi_dot"][31:])
        s.restore(saved)
        assert s.info().steps == 30
    with client.session(model="m3") as s:
        u = [1e-4, *s.trim_inputs[1:]]
        sim = s.simulate(0.1, inputs=u)
        for n in names:
            np.testing.assert_array_equal(sim[n], pushed[n][1:])


def test_model3_sessions_refuse_what_does_not_apply(client):
    with client.session(model="m3") as s:
        for call, field in [
            (lambda: s.step(wing_beats=1, controls=[0.0, 0.7, 0.0]), "controls"),
            (lambda: s.step(wing_beats=1, inputs=[5.0, 0.7, 0.0]), "d_hinge_torque"),
            (lambda: s.step(wing_beats=1, inputs=[0.0, 0.7]), "inputs"),
        ]:
            with pytest.raises(grpc.RpcError) as e:
                call()
            assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT and field in e.value.details(), e.value.details()
        # A Model 2 session's saved state does not restore into Model 3's (another state length).
        with client.session(model="m2") as m2:
            with pytest.raises(grpc.RpcError) as e:
                s.restore(m2.save())
            assert e.value.code() == grpc.StatusCode.FAILED_PRECONDITION
    for bad in (dict(trim="averaged"), dict(drive={"quality": 0.0})):
        with pytest.raises(grpc.RpcError) as e:
            client.session(model="m3", **bad)
        assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    with pytest.raises(grpc.RpcError) as e:
        client.session(model="m2", drive={"quality": 3.0})
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT

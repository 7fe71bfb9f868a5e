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
from test_fmu import fmus  # noqa: F401  (fixture)


def model3_json(*args):
    out = subprocess.run([HAWKMOTH, "model3", "--json", *args], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def test_the_inner_loop_places_its_four_roots_at_minus_lambda():
    v = model3_json("--duration", "0.1")
    lp, act = v["inner_loop"], v["actuator"]
    kp, kd, k1, k2 = lp["gains"]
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
    cli_w = np.array([float(r["w"]) for r in rows])
    cli_u = np.array([float(r["u"]) for r in rows])
    run = client.scenario(model="m3", w=0.3, fidelity="periodic")
    np.testing.assert_allclose(run["w"], cli_w, rtol=0, atol=1e-12)
    np.testing.assert_allclose(run["u"], cli_u, rtol=0, atol=1e-12)
    assert run["summary"].followed and not run["summary"].diverged
    assert abs(v["closed_loop"]["final_beat_mean"][1] - 0.3) < 0.03
    # The drive settings reach the server: a stiffer inner loop flies the same step a little differently.
    stiff = client.scenario(model="m3", w=0.3, drive={"inner_bandwidth": 4.0})
    assert stiff["summary"].followed and np.max(np.abs(stiff["w"] - run["w"])) > 1e-9
    with pytest.raises(ValueError):
        client.scenario(model="m3", drive={"stiffness": 1.0})


def test_the_service_trims_model3_as_the_cli_does(client):
    v = model3_json("--duration", "0.1")
    t = client.trim(model="m3", kind="periodic")
    np.testing.assert_allclose(np.degrees(t.controls), v["hover"]["controls_deg"], rtol=0, atol=1e-12)
    assert abs(t.state[0]) < 1e-9 and abs(t.state[1]) < 1e-9


def test_the_service_refuses_model3_where_it_does_not_fly_it(client):
    with pytest.raises(grpc.RpcError) as e:
        client.trim(model="m3")
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT and "MODEL_M3" in e.value.details()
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
    cli_t = np.array([float(r["t"]) for r in rows])
    cli_w = np.array([float(r["w"]) for r in rows])
    for version in ("fmi2", "fmi3"):
        # Communicating at every RK4 grid step (1/3000 s) is the CLI's sampled loop exactly.
        r = simulate_fmu(fmus[version]["HawkmothClosedLoop"], stop_time=5.0, output_interval=1 / 3000,
                         start_values={"model": 3, "w_ref": 0.3})
        got = np.interp(cli_t, r["time"], r["w"])
        np.testing.assert_allclose(got, cli_w, rtol=0, atol=1e-9)
        assert abs(np.mean(r["w"][-300:]) - 0.3) < 0.03
    # The plant FMU has no hinge-torque input: model 3 is refused at initialisation.
    with pytest.raises(Exception):
        simulate_fmu(fmus["fmi2"]["HawkmothPlant"], stop_time=0.01, start_values={"model": 3})

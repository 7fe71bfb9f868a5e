"""Steady wind through every interface: `--wind` on the command line, the `wind_horizontal` and `wind_vertical`
parameters over gRPC and in the native package. Hover in a headwind of V is the averaged trim of forward flight
at V in still air (Galilean invariance, the averaged model freezing the state over the beat)."""
import json
import subprocess

import numpy as np
import pytest

from conftest import HAWKMOTH


def cli_json(*args):
    r = subprocess.run([HAWKMOTH, *args, "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def alpha(t):
    return [t["controls"][k] for k in ("phi_0_deg", "alpha_m_deg", "alpha_0_deg")]


def test_hover_in_a_headwind_is_forward_flight_everywhere(client):
    import hawkmoth

    forward = alpha(cli_json("trim", "--model", "m2", "--speed", "0.3"))
    windy = alpha(cli_json("trim", "--model", "m2", "--wind", "horizontal=-0.3"))
    np.testing.assert_allclose(windy, forward, atol=1e-7)
    # The wind is the parameters wind_horizontal / wind_vertical: the same over gRPC and in-process.
    rpc = client.trim(model="m2", params={"wind_horizontal": -0.3})
    nat = hawkmoth.trim(model="m2", params={"wind_horizontal": -0.3})
    np.testing.assert_allclose(np.degrees(rpc.controls), windy, atol=1e-9)
    np.testing.assert_allclose(np.degrees(nat["controls"]), windy, atol=1e-9)
    # The exact hover in the wind differs from level flight by the body's pitching within the beat only.
    exact = cli_json("trim", "--model", "m2", "--periodic", "--wind", "horizontal=-0.3")
    level = cli_json("trim", "--model", "m2", "--periodic", "--speed", "0.3")
    assert abs(exact["controls"]["alpha_m_deg"] - level["controls"]["alpha_m_deg"]) < 0.02


def test_the_wind_disturbance_columns_are_the_same_everywhere(client):
    import hawkmoth

    cli = np.array(cli_json("linearize", "--model", "m2")["B_wind"])
    np.testing.assert_allclose(client.linearize(model="m2")["B_wind"], cli, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(hawkmoth.linearize(model="m2")["B_wind"], cli, rtol=1e-9, atol=1e-9)
    # At hover a horizontal wind is a body velocity w the other way.
    a = np.array(cli_json("linearize", "--model", "m2")["A"])
    np.testing.assert_allclose(cli[:, 0], -a[:, 1], rtol=1e-6, atol=1e-6 * abs(a[:, 1]).max())


def test_a_bad_wind_is_refused_clearly():
    for bad, says in [("sideways=1", "unknown key `sideways`"), ("horizontal=x", "not a number"),
                      ("horizontal=30", "wind_horizontal")]:
        r = subprocess.run([HAWKMOTH, "trim", "--wind", bad], capture_output=True, text=True)
        assert r.returncode == 2 and says in r.stderr, (bad, r.stderr)


def test_a_gust_on_the_command_line_moves_the_vehicle_only_while_it_blows():
    base = [HAWKMOTH, "scenario", "--model", "m2", "--fidelity", "periodic", "--duration", "3", "--csv", "-"]
    calm = subprocess.run(base, capture_output=True, text=True, check=True).stdout.splitlines()
    gusty = subprocess.run(base + ["--gust", "horizontal=0.2,start=1,duration=0.5"], capture_output=True, text=True,
                           check=True).stdout.splitlines()
    assert calm[0] == gusty[0]
    rows = [(list(map(float, a.split(","))), list(map(float, b.split(",")))) for a, b in zip(calm[1:], gusty[1:])]
    before = [a == b for a, b in rows if a[0] <= 1.0]
    during = max(abs(a[2] - b[2]) for a, b in rows if 1.0 < a[0] <= 1.5)
    assert all(before) and during > 0.02
    # Gusts act on the periodic model only, and bad ones are refused with the reason.
    r = subprocess.run([HAWKMOTH, "scenario", "--model", "m2", "--gust", "horizontal=0.2,start=1,duration=0.5"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "time-periodic" in r.stderr
    for bad, says in [("horizontal=0.2,start=1", "duration"), ("horizontal=0.1,vertical=0.1,start=0,duration=1", "one axis"),
                      ("horizontal=0.2,start=1,duration=0", "gust.duration")]:
        r = subprocess.run([HAWKMOTH, "scenario", "--model", "m2", "--fidelity", "periodic", "--gust", bad],
                           capture_output=True, text=True)
        assert r.returncode == 2 and says in r.stderr, (bad, r.stderr)


def test_the_same_gust_and_turbulence_fly_the_same_run_everywhere(client):
    import hawkmoth

    args = ["--model", "m2", "--fidelity", "periodic", "--duration", "2", "--csv", "-",
            "--gust", "horizontal=0.2,start=0.5,duration=0.4", "--gust", "vertical=-0.1,start=0.8,duration=0.3",
            "--turbulence", "intensity=0.05,scale=1,speed=1,seed=11"]
    out = subprocess.run([HAWKMOTH, "scenario", *args], capture_output=True, text=True, check=True).stdout.splitlines()
    cli = np.array([list(map(float, line.split(",")[:8])) for line in out[1:]])
    gusts = [{"horizontal": 0.2, "start": 0.5, "duration": 0.4}, {"vertical": -0.1, "start": 0.8, "duration": 0.3}]
    turbulence = {"intensity": 0.05, "scale": 1.0, "speed": 1.0, "seed": 11}
    rpc = client.scenario(model="m2", duration=2.0, gusts=gusts, turbulence=turbulence)
    nat = hawkmoth.scenario(model="m2", duration=2.0, gusts=gusts, turbulence=turbulence)
    names = ["time", "d_u", "d_w", "d_theta", "d_q", "d_phi_0", "d_alpha_m", "d_alpha_0"]
    for k, n in enumerate(names):
        np.testing.assert_allclose(rpc[n], cli[:, k], rtol=0, atol=1e-12, err_msg=n)
        np.testing.assert_allclose(getattr(nat, n), cli[:, k], rtol=0, atol=1e-12, err_msg=n)
    with pytest.raises(ValueError, match="one axis"):
        client.scenario(model="m2", gusts=[{"horizontal": 0.1, "vertical": 0.1, "start": 0, "duration": 1}])
    with pytest.raises(ValueError, match="gust"):
        hawkmoth.scenario(model="m2", gusts=[{"horizontal": 0.1, "start": 0}])


def test_a_client_drives_its_own_wind_through_a_session(client):
    import grpc

    # The wind given at each step is the steady wind of the parameters, when it does not change: the same
    # start (the hover in that wind) and the same controls (its trim) fly the same run.
    windy = client.session(model="m2", params={"wind_horizontal": 0.2, "wind_vertical": 0.05})
    info = windy.info()
    hold = list(info.trim_inputs)
    fed = client.session(model="m2", initial_state=list(info.state_vector))
    for _ in range(5):
        t, a = windy.step(wing_beats=2)
        s, b = fed.step(wing_beats=2, inputs=hold, wind=(0.2, 0.05))
        assert t == s
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    calm = client.session(model="m2", initial_state=list(info.state_vector))
    assert np.max(np.abs(calm.step(wing_beats=10, inputs=hold)[1] - b)) > 1e-3  # the wind moved it
    # Over a whole trajectory too, and a wind out of range is refused with the field named.
    r = fed.simulate(horizon=0.1, inputs=hold, wind=(0.2, 0.05))
    q = windy.simulate(horizon=0.1)
    np.testing.assert_allclose(r["w"], q["w"], rtol=0, atol=1e-12)
    with pytest.raises(grpc.RpcError) as e:
        fed.step(wing_beats=1, wind=(25.0, 0.0))
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT and "wind" in e.value.details()


def test_wind_is_a_keyword_of_every_call(client):
    import hawkmoth

    # `wind=(h, v)` is the steady wind parameters, in the native package and the client alike.
    by_params = hawkmoth.trim(model="m2", params={"wind_horizontal": -0.3})
    for t in (hawkmoth.trim(model="m2", wind=(-0.3, 0.0)), ):
        np.testing.assert_array_equal(t["controls"], by_params["controls"])
    rpc = client.trim(model="m2", wind=(-0.3, 0.0))
    np.testing.assert_allclose(rpc.controls, by_params["controls"], atol=1e-12)
    lin = hawkmoth.linearize(model="m2", wind=(0.1, 0.05))
    np.testing.assert_allclose(client.linearize(model="m2", wind=(0.1, 0.05))["A"], lin["A"], rtol=1e-9, atol=1e-9)
    run = hawkmoth.scenario(model="m2", wind=(0.2, 0.0), duration=2.0, samples=False)
    rrun = client.scenario(model="m2", wind=(0.2, 0.0), duration=2.0)
    assert run.summary["followed"] and rrun["summary"].followed
    for k, v in run.summary["final_mean_deviation"].items():
        assert rrun["summary"].final_mean_deviation[k] == pytest.approx(v, abs=1e-12)
    for bad in (lambda: hawkmoth.trim(wind=(0.1, 0.0), params={"wind_horizontal": 0.1}),
                lambda: client.trim(wind=(0.1, 0.0), params={"wind_vertical": 0.1})):
        with pytest.raises(ValueError, match="not both"):
            bad()


def test_a_sessions_gust_is_the_gust_given_at_each_step(client):
    import grpc

    # A session's gust is sampled at each grid point and held over the step: the same as a client giving the
    # gust's value at each step.
    h = 1.0 / 3000.0
    gusty = client.session(model="m2", gusts=[{"horizontal": 0.2, "start": 0.01, "duration": 0.03}])
    fed = client.session(model="m2")
    for k in range(150):
        s = (k * h - 0.01) / 0.03
        g = 0.1 * (1 - np.cos(2 * np.pi * s)) if 0 <= s <= 1 else 0.0
        t, a = gusty.step(duration=h)
        _, b = fed.step(duration=h, wind=(g, 0.0))
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12, err_msg=f"step {k}")
    assert abs(a[1] - client.session(model="m2").step(duration=150 * h)[1][1]) > 1e-4  # the gust moved it
    import hawkmoth_client as hc

    # Turbulence on a session is refused with the reason (the client's session() cannot even ask for it).
    with pytest.raises(grpc.RpcError) as e:
        client._sim.CreateSession(hc.pb.CreateSessionRequest(
            wind=hc._wind(None, {"intensity": 0.1, "scale": 1, "speed": 0.3})))
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT and "turbulence" in e.value.details()


def test_model_3_flies_through_a_gust_the_same_everywhere(client, tmp_path):
    import hawkmoth

    gust = {"horizontal": 0.2, "start": 1.0, "duration": 0.5}

    def cli(*extra):
        out = tmp_path / f"m3{len(extra)}.csv"
        r = subprocess.run([HAWKMOTH, "model3", "--duration", "3", "--csv", str(out), *extra], capture_output=True,
                           text=True)
        assert r.returncode == 0, r.stderr
        return np.loadtxt(out, delimiter=",", skiprows=1)

    calm, gusty = cli(), cli("--gust", "horizontal=0.2,start=1,duration=0.5")
    # `--csv -`: the samples on standard output, the report on standard error (as `scenario`).
    r = subprocess.run([HAWKMOTH, "model3", "--duration", "3", "--csv", "-"], capture_output=True, text=True)
    assert r.returncode == 0 and "hover stroke" in r.stderr
    np.testing.assert_array_equal(np.loadtxt(r.stdout.splitlines()[1:], delimiter=","), calm)
    before = calm[:, 0] <= 1.0
    np.testing.assert_array_equal(calm[before], gusty[before])
    assert np.max(np.abs(gusty[~before, 2] - calm[~before, 2])) > 0.05
    # The service and the native package fly Model 3 through the same gust (`model="m3"`).
    nat = hawkmoth.scenario(model="m3", duration=3.0, gusts=[gust])
    rpc = client.scenario(model="m3", duration=3.0, gusts=[gust])
    for i, name in enumerate(("d_u", "d_w", "d_theta", "d_q"), start=1):
        np.testing.assert_allclose(getattr(nat, name), gusty[:, i], rtol=0, atol=1e-12, err_msg=name)
        np.testing.assert_allclose(rpc[name], gusty[:, i], rtol=0, atol=1e-12, err_msg=name)


def test_an_open_loop_run_meets_the_gust_a_session_meets(client, tmp_path):
    # `simulate --gust`: the open-loop vehicle from its exact hover, the gust held over each grid step, is the
    # session's run through the same gust, step for step; and Model 3's open loop meets it too.
    def sim(*extra, model="m2"):
        out = tmp_path / f"{model}{len(extra)}.csv"
        r = subprocess.run([HAWKMOTH, "simulate", "--model", model, "--duration", "0.1", "--decimate", "1",
                            "--csv", str(out), *extra], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        return np.loadtxt(out, delimiter=",", skiprows=1)

    gust = ["--gust", "horizontal=0.3,start=0.02,duration=0.04"]
    calm, gusty = sim(), sim(*gust)
    before = calm[:, 0] <= 0.02
    np.testing.assert_array_equal(calm[before], gusty[before])
    assert np.max(np.abs(gusty[:, 2] - calm[:, 2])) > 1e-3
    s = client.session(model="m2", gusts=[{"horizontal": 0.3, "start": 0.02, "duration": 0.04}])
    r = s.simulate(horizon=0.1)
    np.testing.assert_allclose(np.column_stack([r[n] for n in ("u", "w", "theta", "q")]), gusty[1:, 1:5],
                               rtol=0, atol=1e-12)
    import hawkmoth

    nat = hawkmoth.simulate(model="m2", duration=0.1, decimate=1,
                            gusts=[{"horizontal": 0.3, "start": 0.02, "duration": 0.04}])
    np.testing.assert_array_equal(np.column_stack([nat[n] for n in ("time", "u", "w", "theta", "q")]), gusty[:, :5])
    m3_calm, m3_gusty = sim(model="m3"), sim(*gust, model="m3")
    assert np.array_equal(m3_calm[m3_calm[:, 0] <= 0.02], m3_gusty[m3_gusty[:, 0] <= 0.02])
    assert np.max(np.abs(m3_gusty[:, 2] - m3_calm[:, 2])) > 1e-3

"""The exact hover and the beat-synchronous servos, checked from outside the Rust code: the discrete
Riccati design against scipy and python-control on the beat map the CLI prints, the beat map against a
finite difference of `hawkmoth simulate`, and Model 2 hovering through the CLI, the service and the FMUs."""
import json
import subprocess

import control
import numpy as np
import pytest
import scipy.linalg
from fmpy import simulate_fmu

from conftest import HAWKMOTH
from test_fmu import fmus  # noqa: F401  (fixture)


def cli_json(*args):
    return json.loads(subprocess.run([HAWKMOTH, *args], check=True, capture_output=True, text=True).stdout)


@pytest.fixture(scope="module")
def floquet_m2():
    return cli_json("floquet", "--model", "m2", "--steps-per-beat", "100", "--json")


def augmented(bm, t):
    phi, gamma = np.array(bm["phi"]), np.array(bm["gamma"])
    cm, dm = np.array(bm["c_mean"])[:3], np.array(bm["d_mean"])[:3]
    a = np.block([[phi, np.zeros((4, 3))], [-t * cm, np.eye(3)]])
    b = np.vstack([gamma, -t * dm])
    return a, b


def test_the_beat_map_servo_gains_match_scipy_and_python_control(floquet_m2):
    bm = floquet_m2["exact_hover"]["beat_map"]
    t = bm["period"]
    a, b = augmented(bm, t)
    # The project's default weights, scaled by the beat period for the sampled cost.
    q = np.diag([1.0, 1.0, 10.0, 0.01, 100.0, 100.0, 300.0]) * t
    r = np.diag([100.0, 100.0, 100.0]) * t
    x = scipy.linalg.solve_discrete_are(a, b, q, r)
    k_scipy = np.linalg.solve(r + b.T @ x @ b, b.T @ x @ a)
    ours = np.array(floquet_m2["beat_servo"]["k"])
    np.testing.assert_allclose(ours, k_scipy, rtol=1e-6, atol=1e-8 * np.abs(k_scipy).max())
    k_ctrl, _, _ = control.dlqr(a, b, q, r)
    np.testing.assert_allclose(ours, k_ctrl, rtol=1e-6, atol=1e-8 * np.abs(k_ctrl).max())
    # Its closed-loop multipliers, and the closed-loop Floquet multipliers of the simulated loop.
    mu = np.abs(np.linalg.eigvals(a - b @ ours)).max()
    beat_map = next(c for c in floquet_m2["closed_loop"] if c["feedback"] == "beat-map")
    assert beat_map["floquet"]["spectral_radius"] == pytest.approx(mu, abs=1e-6)
    assert mu < 1.0


def test_the_monodromy_matches_a_finite_difference_of_the_cli_simulation(floquet_m2):
    # `hawkmoth simulate --trim periodic` starts on the exact hover orbit; perturb each state and difference
    # the state one beat later (30 Hz, 100 steps: row 100 of the CSV).
    def one_beat(perturb):
        args = [HAWKMOTH, "simulate", "--model", "m2", "--duration", str(1 / 30), "--steps-per-beat", "100"]
        for p in perturb:
            args += ["--perturb", p]
        out = subprocess.run(args, check=True, capture_output=True, text=True).stdout.splitlines()
        return np.array([float(v) for v in out[-1].split(",")[1:5]])

    eps = 1e-5
    names = ["u", "w", "theta_deg", "q"]
    scale = [1.0, 1.0, np.degrees(1.0), 1.0]
    phi = np.zeros((4, 4))
    for j, n in enumerate(names):
        plus = one_beat([f"{n}={eps * scale[j]}"])
        minus = one_beat([f"{n}={-eps * scale[j]}"])
        phi[:, j] = (plus - minus) / (2 * eps)
    ours = np.array(floquet_m2["exact_hover"]["beat_map"]["phi"])
    np.testing.assert_allclose(phi, ours, rtol=1e-4, atol=1e-5 * np.abs(ours).max())


def test_model_2_hovers_and_follows_through_the_cli():
    for feedback in ["beat-map", "beat-mean"]:
        for cmd, want in [("w=0", (0.0, 0.0)), ("w=0.3", (0.0, 0.3)), ("u=-0.3", (-0.3, 0.0))]:
            out = subprocess.run(
                [HAWKMOTH, "scenario", "--model", "m2", "--fidelity", "periodic", "--feedback", feedback, "--command", cmd, "--csv", "-"],
                check=True, capture_output=True, text=True,
            )
            rows = np.array([[float(v) for v in l.split(",")] for l in out.stdout.splitlines()[1:]])
            tail = rows[-100:]  # ten whole beats at 10 samples per beat
            for i, target in enumerate(want):
                tol = 0.1 * abs(target) if target else 1e-3
                assert abs(tail[:, 1 + i].mean() - target) <= tol, (feedback, cmd, tail[:, 1 + i].mean())
            assert "followed" in out.stderr and "no control on its limit" in out.stderr, out.stderr


def test_trim_periodic_names_the_control_when_no_hover_orbit_exists():
    p = subprocess.run([HAWKMOTH, "trim", "--periodic", "--model", "m2", "--param", "wing_mass=7e-5"], capture_output=True, text=True)
    assert p.returncode == 2
    assert "alpha_m" in p.stderr and "NaN" not in p.stderr, p.stderr


def test_model_2_fmus_hover_at_zero_input_and_follow_a_horizontal_step(fmus):  # noqa: F811
    # 1/3000 s is the RK4 grid step: the last 1000 samples are ten whole beats.
    plant = simulate_fmu(fmus["fmi2"]["HawkmothPlant"], stop_time=2.0, output_interval=1 / 3000, start_values={"model": 2})
    assert abs(np.mean(plant["u"][-1000:])) < 1e-3 and abs(np.mean(plant["w"][-1000:])) < 1e-3
    for fb in (3, 2):
        for refs in [{}, {"w_ref": 0.3}, {"w_ref": -0.3}, {"u_ref": -0.3}, {"u_ref": 0.05}]:
            r = simulate_fmu(fmus["fmi3"]["HawkmothClosedLoop"], stop_time=5.0, output_interval=1 / 3000,
                             start_values={"model": 2, "feedback": fb, **refs})
            for name in ("u", "w"):
                want = refs.get(name + "_ref", 0.0)
                got = np.mean(r[name][-1000:])
                assert abs(got - want) <= (0.1 * abs(want) if want else 1e-3), (fb, refs, name, got)

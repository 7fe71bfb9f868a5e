"""The LQ servo's Riccati solution and gains against scipy and python-control on the same matrices."""
import json
import os
import subprocess

import control
import numpy as np
import pytest
import scipy.linalg

HAWKMOTH = os.environ.get("HAWKMOTH_BIN", os.path.join(os.path.dirname(__file__), "..", "..", "target", "release", "hawkmoth"))


def lqr_json(*args):
    out = subprocess.run([HAWKMOTH, "lqr", "--json", *args], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


CASES = [
    ("m1", []),
    ("m2", []),
    ("m1", ["--q", "10,1,100,0.1,1000,50,3000", "--r", "10,300,20"]),
    ("m2", ["--q", "1,1,1,1,1,1,1", "--r", "1,1,1"]),
]


@pytest.mark.parametrize("model,extra", CASES)
def test_gains_match_python_control_and_scipy(model, extra):
    v = lqr_json("--model", model, *extra)
    a, b = np.array(v["A_aug"]), np.array(v["B_aug"])
    q, r = np.diag(v["Q"]), np.diag(v["R"])
    ours = np.array(v["K"])
    k_ctrl, _, e_ctrl = control.lqr(a, b, q, r)
    np.testing.assert_allclose(ours, k_ctrl, rtol=1e-7, atol=1e-9 * np.abs(k_ctrl).max())
    x = scipy.linalg.solve_continuous_are(a, b, q, r)
    k_scipy = np.linalg.solve(r, b.T @ x)
    np.testing.assert_allclose(ours, k_scipy, rtol=1e-7, atol=1e-9 * np.abs(k_scipy).max())
    ours_p = np.sort_complex(np.array([complex(p["re"], p["im"]) for p in v["closed_loop_poles"]]))
    np.testing.assert_allclose(ours_p, np.sort_complex(np.linalg.eigvals(a - b @ ours)), rtol=1e-8, atol=1e-8)
    assert v["riccati_residual"] < 1e-10


def test_augmented_matrices_are_fig_5_1():
    v = lqr_json()
    lin = json.loads(subprocess.run([HAWKMOTH, "linearize", "--json"], check=True, capture_output=True, text=True).stdout)
    a_aug, b_aug = np.array(v["A_aug"]), np.array(v["B_aug"])
    a, b, c = np.array(lin["A"]), np.array(lin["B"]), np.array(lin["C"])
    np.testing.assert_array_equal(a_aug[:4, :4], a)
    np.testing.assert_array_equal(a_aug[4:, :4], -c)
    np.testing.assert_array_equal(a_aug[:, 4:], 0)
    np.testing.assert_array_equal(b_aug[:4], b)
    np.testing.assert_array_equal(b_aug[4:], 0)


def test_crossover_is_where_the_input_loop_gain_is_one():
    v = lqr_json()
    a, b, k = np.array(v["A_aug"]), np.array(v["B_aug"]), np.array(v["K"])
    wc = v["input_crossover_rad_s"]
    li = lambda w: k @ np.linalg.solve(1j * w * np.eye(7) - a, b)
    smax = lambda w: np.linalg.svd(li(w), compute_uv=False).max()
    assert smax(wc) == pytest.approx(1.0, rel=1e-6)
    assert smax(wc * 1.05) < 1.0 < smax(wc * 0.95)

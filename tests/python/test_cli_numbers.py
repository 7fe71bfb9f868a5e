"""Independent checks of the CLI's numbers with numpy: eigenvalues and DC singular values."""
import json
import os
import subprocess

import numpy as np
import pytest

HAWKMOTH = os.environ.get("HAWKMOTH_BIN", os.path.join(os.path.dirname(__file__), "..", "..", "target", "release", "hawkmoth"))


def run(*args):
    out = subprocess.run([HAWKMOTH, *args], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


@pytest.mark.parametrize("model,order", [("m1", "1"), ("m2", "1"), ("m1", "2")])
def test_poles_are_the_eigenvalues_of_a(model, order):
    v = run("linearize", "--model", model, "--order", order, "--json")
    a = np.array(v["A"])
    key = lambda z: (round(z.real, 6), z.imag)
    ours = sorted((complex(p["re"], p["im"]) for p in v["poles"]), key=key)
    theirs = sorted(np.linalg.eigvals(a), key=key)
    for x, y in zip(ours, theirs):
        assert abs(x - y) <= 1e-9 * max(1.0, abs(y))
    for p in v["poles"]:
        wn = abs(complex(p["re"], p["im"]))
        assert p["wn"] == pytest.approx(wn, rel=1e-12)
        assert p["damping"] == pytest.approx(-p["re"] / wn, rel=1e-12)


@pytest.mark.parametrize("model", ["m1", "m2"])
def test_dc_singular_values_match_numpy(model):
    v = run("linearize", "--model", model, "--json")
    a, b, c = (np.array(v[k]) for k in ("A", "B", "C"))
    g = -c @ np.linalg.solve(a, b)
    np.testing.assert_allclose(np.array(v["dc_svd"]["gain"]), g, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(v["dc_svd"]["sigma"], np.linalg.svd(g, compute_uv=False), rtol=1e-9)


def test_hover_is_unstable_through_an_oscillatory_pair():
    v = run("linearize", "--json")
    unstable = [p for p in v["poles"] if p["re"] > 0]
    assert len(unstable) == 2 and all(abs(p["im"]) > 1 for p in unstable)


def test_trim_matches_linearize_operating_point():
    t = run("trim", "--json")
    lin = run("linearize", "--json")
    assert lin["operating_point"]["controls"] == t["controls"]

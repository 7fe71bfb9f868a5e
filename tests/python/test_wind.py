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


def test_a_bad_wind_is_refused_clearly():
    for bad, says in [("sideways=1", "unknown wind component"), ("horizontal=x", "not a number"),
                      ("horizontal=30", "wind_horizontal")]:
        r = subprocess.run([HAWKMOTH, "trim", "--wind", bad], capture_output=True, text=True)
        assert r.returncode == 2 and says in r.stderr, (bad, r.stderr)

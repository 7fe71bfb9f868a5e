"""Momentum-coordinate averaging through every interface: the CLI, the gRPC service and the native package give
the same trim and linearisation, and refuse second order the same way."""
import json
import subprocess

import grpc
import numpy as np
import pytest

from conftest import HAWKMOTH


def cli(*args):
    return subprocess.run([HAWKMOTH, *args], capture_output=True, text=True)


def cli_json(*args):
    r = cli(*args, "--json")
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_trim_and_linearisation_agree_across_interfaces(client):
    import hawkmoth

    t_cli = cli_json("trim", "--model", "m2", "--averaging", "momentum")
    assert t_cli["averaging"] == "momentum"
    alpha = t_cli["controls"]["alpha_m_deg"]
    # The figure an independent implementation found (the exact orbit's is 39.70 deg).
    assert abs(alpha - 40.18) < 0.05
    t_rpc = client.trim(model="m2", averaging="momentum")
    t_nat = hawkmoth.trim(model="m2", averaging="momentum")
    assert np.degrees(t_rpc.controls[1]) == pytest.approx(alpha, abs=1e-9)
    assert np.degrees(t_nat["controls"][1]) == pytest.approx(alpha, abs=1e-9)
    # The thesis's coordinates stay the default.
    assert cli_json("trim", "--model", "m2")["controls"]["alpha_m_deg"] == pytest.approx(28.3159, abs=1e-3)

    l_cli = cli_json("linearize", "--model", "m2", "--averaging", "momentum")
    l_rpc = client.linearize(model="m2", averaging="momentum")
    l_nat = hawkmoth.linearize(model="m2", averaging="momentum")
    a = np.array(l_cli["A"])
    np.testing.assert_allclose(l_rpc["A"], a, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(l_nat["A"], a, rtol=1e-9, atol=1e-9)
    # Its poles beside the exact orbit's Floquet exponents (-22.79, -4.43, 3.94 +- 13.32j).
    poles = sorted(np.linalg.eigvals(a), key=lambda p: p.real)
    assert poles[0].real == pytest.approx(-23.5, rel=0.02)
    assert poles[1].real == pytest.approx(-4.03, rel=0.02)
    assert abs(poles[3].imag) == pytest.approx(13.65, rel=0.02)


def test_a_design_on_the_momentum_averaged_model_is_the_same_everywhere(client):
    import hawkmoth

    cli_k = np.array(cli_json("lqr", "--model", "m2", "--averaging", "momentum")["K"])
    np.testing.assert_allclose(client.design_lqr(model="m2", averaging="momentum")["K"], cli_k, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(hawkmoth.design_lqr(model="m2", averaging="momentum")["K"], cli_k, rtol=1e-9, atol=1e-9)
    assert not np.allclose(np.array(cli_json("lqr", "--model", "m2")["K"]), cli_k, rtol=1e-3)


def test_momentum_averaging_is_first_order_only(client):
    import hawkmoth

    r = cli("trim", "--model", "m2", "--averaging", "momentum", "--order", "2")
    assert r.returncode == 2 and "first order only" in r.stderr
    with pytest.raises(grpc.RpcError) as e:
        client._ana.ComputeTrim(client_request_momentum_second_order())
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT and "first order only" in e.value.details()
    with pytest.raises(ValueError, match="first order only"):
        hawkmoth.trim(model="m2", order=2, averaging="momentum")
    with pytest.raises(ValueError, match="averaging"):
        hawkmoth.trim(model="m2", averaging="moment")
    r = cli("study", "speed", "--averaging", "momentum")
    assert r.returncode == 2 and "bandwidth and floquet" in r.stderr


def client_request_momentum_second_order():
    from hawkmoth_client import pb

    return pb.ComputeTrimRequest(model=pb.MODEL_M2, order=2, averaging=pb.AVERAGING_MOMENTUM)

"""The Python client as Python users expect it: every public callable documented, typed errors (also
grpc.RpcError), a clear message when no server listens, py.typed shipped, python-control export."""
import inspect
import os
import socket

import grpc
import numpy as np
import pytest

import hawkmoth_client
from hawkmoth_client import Client, HawkmothError, InvalidArgument, NotFound, Unavailable


def public_callables():
    for name in hawkmoth_client.__all__:
        obj = getattr(hawkmoth_client, name)
        if name == "pb":
            continue
        yield name, obj
        if inspect.isclass(obj):
            for m, f in inspect.getmembers(obj, inspect.isfunction):
                if not m.startswith("_"):
                    yield f"{name}.{m}", f


def test_every_public_callable_has_a_docstring():
    missing = [n for n, f in public_callables() if not (inspect.getdoc(f) or "").strip()]
    assert not missing, missing


def test_the_package_is_typed():
    assert os.path.exists(os.path.join(os.path.dirname(hawkmoth_client.__file__), "py.typed"))


def test_errors_are_typed_and_still_rpc_errors(client):
    with pytest.raises(InvalidArgument) as e:
        client.trim(params={"no_such_parameter": 1.0})
    assert isinstance(e.value, grpc.RpcError) and isinstance(e.value, HawkmothError)
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT and "no_such_parameter" in e.value.details()
    with client.session() as s:
        s.delete()
        with pytest.raises(NotFound):
            s.step(wing_beats=1)


def test_a_server_that_is_not_there_says_where_it_was_looked_for():
    with socket.socket() as sock:  # a free loopback port nobody listens on
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    with Client(f"127.0.0.1:{port}", timeout=5) as c:
        with pytest.raises(Unavailable) as e:
            c.trim()
    assert f"127.0.0.1:{port}" in str(e.value), str(e.value)


def test_a_linearisation_becomes_a_python_control_state_space(client):
    lin = client.linearize(model="m1")
    sys = client.to_control(lin)
    assert sys.input_labels == ["phi_0", "alpha_m", "alpha_0"]
    np.testing.assert_allclose(np.sort_complex(sys.poles()), np.sort_complex(lin["poles"]), rtol=1e-9)


def test_a_step_returns_its_trajectory_when_asked(client):
    with client.session(model="m2") as a, client.session(model="m2") as b:
        t, x = a.step(wing_beats=2)
        run = b.step(wing_beats=2, trajectory=True)
        assert set(run) == {"time", *b.state_names}
        assert len(run["time"]) == 200 and run["time"][-1] == t  # every RK4 step of two beats at 100 per beat
        np.testing.assert_array_equal([run[n][-1] for n in b.state_names], x)  # the same steps, to the bit
        coarse = b.step(duration=0.1, trajectory=True, decimate=10)
        assert len(coarse["time"]) == 30 and coarse["time"][-1] == pytest.approx(t + 0.1, abs=1e-15)
        with pytest.raises(InvalidArgument, match="wing_beats"):
            b.simulate(0.1, wing_beats=1)


def test_whole_beats_read_as_round_times(client):
    # 3 beats at 30 Hz are 0.1 s, not 0.09999999999999999 (the time is steps / (f * steps_per_beat)).
    with client.session() as s:
        t, _ = s.step(wing_beats=3)
        assert t == 0.1
        t, _ = s.step(wing_beats=27)
        assert t == 1.0

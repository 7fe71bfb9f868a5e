"""One configuration, one trajectory: Model 2 from the averaged trim, Model 2 from the exact hover and Model 3
(its flap driven by the hinge torque) in hover, flown open loop for a third of a second through the CLI, a gRPC
session, the plant FMU and (Models 1-2) the in-process package, agree to rounding at every RK4 grid point. They
all build the vehicle through core's one factory; before it, Model 2 "on the averaged trim" started at the
trim's state in the CLI, the sessions and Python but on the averaged orbit in the FMU, and after 1/3 s their
pitch differed by 42 degrees."""
import os
import subprocess

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from conftest import HAWKMOTH

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
H = 1.0 / 3000.0  # one RK4 step at 30 Hz, 100 steps per beat
STEPS = 1000  # a third of a second: ten beats
BODY = ["u", "w", "theta", "q"]
CASES = {
    "m2-averaged": dict(cli=["--model", "m2", "--trim", "averaged"], session=dict(model="m2", trim="averaged"),
                        native=dict(model="m2", start="averaged"), fmu=("HawkmothPlant", dict(model=2, trim=1))),
    "m2-exact": dict(cli=["--model", "m2", "--trim", "exact"], session=dict(model="m2", trim="periodic"),
                     native=dict(model="m2", start="periodic"), fmu=("HawkmothPlant", dict(model=2, trim=2))),
    "m3-hover": dict(cli=["--model", "m3"], session=dict(model="m3"), native=None, fmu=("HawkmothDrivenPlant", {})),
}


@pytest.fixture(scope="module")
def fmus():
    subprocess.run(["cargo", "xtask", "fmu"], cwd=ROOT, check=True, capture_output=True, timeout=900)
    return os.path.join(ROOT, "target", "fmu", "fmi2")


def cli_run(args):
    r = subprocess.run([HAWKMOTH, "simulate", *args, "--duration", str(STEPS * H), "--decimate", "1", "--csv", "-"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode in (0, 3), r.stderr
    lines = r.stdout.splitlines()
    head = lines[0].split(",")
    rows = np.array([[float(c) for c in l.split(",")] for l in lines[1:]])
    return rows[:, 0], rows[:, [head.index(n) for n in BODY]]


def fmu_run(path, tmp, integers):
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    f = FMU2Slave(guid=md.guid, unzipDirectory=extract(path, str(tmp)), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="one")
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    if integers:
        f.setInteger([vr[n] for n in integers], list(integers.values()))
    f.exitInitializationMode()
    xs = [f.getReal([vr[n] for n in BODY])]
    for k in range(STEPS):
        f.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
        xs.append(f.getReal([vr[n] for n in BODY]))
    f.terminate()
    f.freeInstance()
    return np.array(xs)


@pytest.mark.parametrize("case", list(CASES))
def test_every_interface_flies_the_same_vehicle(case, client, fmus, tmp_path):
    c = CASES[case]
    t, cli = cli_run(c["cli"])
    assert len(t) == STEPS + 1 and abs(t[-1] - STEPS * H) < 1e-12
    with client.session(**c["session"]) as s:
        s0 = np.array(s.info().state_vector)[:4]
        run = s.step(duration=STEPS * H, trajectory=True)
    # A session's trajectory holds the states after each step (its start is the session's state).
    assert np.max(np.abs(run["time"] - t[1:])) < 1e-12
    grpc = np.vstack([s0, np.column_stack([run[n] for n in BODY])])
    name, integers = c["fmu"]
    fmu = fmu_run(os.path.join(fmus, name + ".fmu"), tmp_path, integers)
    got = {"grpc": grpc, "fmu": fmu}
    if c["native"] is not None:
        import hawkmoth

        r = hawkmoth.simulate(duration=STEPS * H, **c["native"])
        got["native"] = np.column_stack([r[n] for n in BODY])
    for where, x in got.items():
        assert x.shape == cli.shape, (where, x.shape, cli.shape)
        err = np.max(np.abs(x - cli) / (1.0 + np.abs(cli)))
        assert err < 1e-9, (case, where, err)
    # The runs are not trivially alike: the averaged start is not the exact one, and Model 2 from the
    # averaged trim sinks and pitches over while the exact hover holds.
    if case == "m2-averaged":
        assert abs(cli[-1, 2] - np.pi / 2) > 0.1, cli[-1]
    else:
        assert abs(cli[-1, 2] - cli[0, 2]) < 0.05 and abs(cli[-1, 0]) < 0.05, cli[-1]


def test_python_flies_model_3_as_the_service_does(client):
    import hawkmoth

    native = hawkmoth.scenario(w_ref=0.3, model="m3", duration=3.0, samples=False)["summary"]
    served = client.scenario(w_ref=0.3, model="m3", duration=3.0)
    s = served["summary"] if isinstance(served, dict) else served.summary
    assert native["followed"] == s.followed
    mean = s.final_mean_deviation
    for k in ("d_u", "d_w", "d_theta", "d_q"):
        assert abs(native["final_mean_deviation"][k] - mean[k]) < 1e-12, (k, native, mean)
    with pytest.raises(Exception, match="fidelity|exact hover"):
        hawkmoth.scenario(w_ref=0.3, model="m3", fidelity="averaged", duration=1.0, samples=False)

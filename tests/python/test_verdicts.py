"""A verdict does not depend on how a run is written out: one scenario at decimations 1, 10, 100 and 300 has
one summary through the CLI, the service and the in-process package; the rule is printed beside it; and
`hawkmoth model3` judges its run as `hawkmoth scenario` does (exit 4 when not followed)."""
import json
import subprocess

import pytest

import hawkmoth
from conftest import HAWKMOTH

DECIMATIONS = [1, 10, 100, 300]
NAMES = ["d_u", "d_w", "d_theta", "d_q"]


def cli_summary(decimate):
    out = subprocess.run([HAWKMOTH, "scenario", "--model", "m2", "--fidelity", "periodic", "--command", "w_ref=0.3",
                          "--decimate", str(decimate), "--json"], check=True, capture_output=True, text=True, timeout=300).stdout
    (run,) = json.loads(out)["runs"]
    return run["followed"], [run["final_mean_deviation"][n] for n in NAMES], run["criterion"]


def test_the_summary_is_the_same_at_every_decimation_on_every_surface(client):
    seen = []
    for d in DECIMATIONS:
        seen.append(("cli", d, *cli_summary(d)))
        s = client.scenario(model="m2", w_ref=0.3, fidelity="periodic", decimate=d)["summary"]
        seen.append(("grpc", d, s.followed, [s.final_mean_deviation[n] for n in NAMES], s.criterion))
        n = hawkmoth.scenario(model="m2", w_ref=0.3, fidelity="periodic", decimate=d, samples=False)["summary"]
        seen.append(("python", d, n["followed"], [n["final_mean_deviation"][k] for k in NAMES], n["criterion"]))
    first = seen[0]
    assert first[2] is True and abs(first[3][1] - 0.3) < 0.01, first
    for other in seen[1:]:
        # The state never depends on what is kept, and the mean is over every grid point: equal to the bit.
        assert other[2:] == first[2:], (first, other)
    assert "10 % + 0.01" in first[4]


def test_the_rule_is_printed_and_a_tolerance_can_be_given():
    p = subprocess.run([HAWKMOTH, "scenario", "--model", "m2", "--fidelity", "periodic", "--command", "w_ref=0.3"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0 and "followed: the final 1 s mean within 10 % + 0.01 of each command" in p.stdout, p.stdout
    strict = subprocess.run([HAWKMOTH, "scenario", "--model", "m2", "--fidelity", "periodic", "--command", "w_ref=0.3",
                             "--tolerance", "relative=0,absolute=1e-6"], capture_output=True, text=True, timeout=300)
    assert strict.returncode == 4 and "NOT followed" in strict.stdout, strict.stdout
    bad = subprocess.run([HAWKMOTH, "scenario", "--tolerance", "relativ=0.1"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "relative, absolute, zero" in bad.stderr, bad.stderr


def test_commands_use_the_interfaces_names_once_each():
    twice = subprocess.run([HAWKMOTH, "scenario", "--command", "w_ref=0.3", "--command", "w_ref=0.2"], capture_output=True, text=True, timeout=60)
    assert twice.returncode == 2 and "at most once" in twice.stderr, twice.stderr
    both = subprocess.run([HAWKMOTH, "scenario", "--command", "w=0.3", "--command", "w_ref=0.2"], capture_output=True, text=True, timeout=60)
    assert both.returncode == 2 and "other name" in both.stderr, both.stderr
    old = subprocess.run([HAWKMOTH, "scenario", "--fidelity", "linear", "--command", "w=0.1"], capture_output=True, text=True, timeout=60)
    assert old.returncode == 0 and "read as w_ref" in old.stderr, old.stderr


def test_model3_gives_the_scenario_verdict_and_exit_code():
    p = subprocess.run([HAWKMOTH, "model3", "--command", "u_ref=0.3", "--json"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 4, (p.returncode, p.stderr)
    s = json.loads(p.stdout)["closed_loop"]["summary"]
    assert s["followed"] is False and s["final_mean_deviation"]["d_u"] < 0.2 and "10 %" in s["criterion"]
    ok = subprocess.run([HAWKMOTH, "model3", "--command", "w_ref=0.1"], capture_output=True, text=True, timeout=300)
    assert ok.returncode == 0 and "followed" in ok.stdout, (ok.stdout, ok.stderr)


def test_one_summary_shape_in_the_client_and_the_package(client):
    # Beyond the envelope: alpha_m rides its limit, the run is not followed.
    s = client.scenario(u_ref=1.5, fidelity="periodic", duration=2.0)["summary"]
    n = hawkmoth.scenario(u_ref=1.5, fidelity="periodic", duration=2.0, samples=False)["summary"]
    assert s.limits == n["limits"] and any(l["control"] == "alpha_m" for l in s.limits), (s.limits, n["limits"])
    assert s.followed is False and n["followed"] is False and s.criterion == n["criterion"]
    assert s.diverged_time is None and n["diverged_time"] is None
    # On the wire a false `followed` and an absent first time are explicit, not defaults that vanish.
    from google.protobuf.json_format import MessageToDict
    from hawkmoth_client import pb

    spec = pb.ScenarioSpec(fidelity=pb.FIDELITY_PERIODIC, u_ref=1.5, duration=2.0)
    (last,) = [m for m in client._ctl.RunScenario(pb.RunScenarioRequest(scenario=spec), timeout=60) if m.HasField("summary")]
    wire = MessageToDict(last.summary)
    assert wire["followed"] is False and "divergedTime" not in wire
    assert [("firstTime" in x) for x in wire["saturation"]] == [l is not None for l, _ in s.saturation]

"""The names table of docs/model.md ("One set of names across the interfaces") against the interfaces
themselves: every name it lists exists in the proto, the FMUs' model descriptions, the CLI's JSON and CSV
headers, and the Python package, in the column it is listed in."""
import inspect
import json
import os
import re
import subprocess
import zipfile

import pytest

from conftest import HAWKMOTH

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")


def table():
    text = open(os.path.join(ROOT, "docs", "model.md")).read()
    section = text.split("## One set of names across the interfaces", 1)[1].split("\n## ", 1)[0]
    rows = [l for l in section.splitlines() if l.startswith("|") and not l.startswith("|---")][1:]
    cells = [[c.strip() for c in r.strip("|").split("|")] for r in rows]
    assert len(cells) >= 9, cells
    return cells


def names(cell):
    return re.findall(r"`([a-z_0-9]+)`", cell)


@pytest.fixture(scope="module")
def interfaces(tmp_path_factory):
    proto = open(os.path.join(ROOT, "proto", "hawkmoth", "v1", "hawkmoth.proto")).read()
    proto_fields = set(re.findall(r"\b([a-z_0-9]+) = \d+;", proto))
    subprocess.run(["cargo", "xtask", "fmu"], cwd=ROOT, check=True, capture_output=True, timeout=900)
    fmu_vars = set()
    for version in ("fmi2", "fmi3"):
        for m in ("HawkmothPlant", "HawkmothController", "HawkmothClosedLoop", "HawkmothDrivenPlant"):
            xml = zipfile.ZipFile(os.path.join(ROOT, "target", "fmu", version, f"{m}.fmu")).read("modelDescription.xml").decode()
            fmu_vars |= set(re.findall(r'name="([a-z_0-9]+)"', xml))
    tmp = tmp_path_factory.mktemp("cli")
    trim = json.loads(subprocess.run([HAWKMOTH, "trim", "--json"], check=True, capture_output=True, text=True).stdout)
    cli = set(trim["state"]) | set(trim["controls"])
    subprocess.run([HAWKMOTH, "scenario", "--fidelity", "linear", "--duration", "1", "--csv", str(tmp / "s.csv")], check=True,
                   capture_output=True)
    cli |= set((tmp / "s.csv").read_text().splitlines()[0].split(","))
    summary = json.loads(subprocess.run([HAWKMOTH, "scenario", "--fidelity", "linear", "--duration", "1", "--json"], check=True,
                                        capture_output=True, text=True).stdout)
    cli |= set(summary["command"]) | set(summary["runs"][0]) | set(summary["runs"][0]["final_mean_deviation"])
    subprocess.run([HAWKMOTH, "simulate", "--model", "m3", "--duration", "0.01", "--csv", str(tmp / "m3.csv")], check=True,
                   capture_output=True)
    cli |= set((tmp / "m3.csv").read_text().splitlines()[0].split(","))
    import hawkmoth

    import hawkmoth_client

    run = hawkmoth.scenario(fidelity="linear", duration=1.0)
    py = set(run) | set(run["summary"]) | set(run["summary"]["final_mean_deviation"])
    py |= set(hawkmoth.linearize()["state_names"]) | set(hawkmoth.linearize()["input_names"])
    py |= set(inspect.signature(hawkmoth.scenario).parameters)
    # The client names what the package names: the same scenario arrays and command keywords.
    assert set(hawkmoth_client.SCENARIO_COLUMNS) == set(run.signals) | {"time"}
    client_keywords = set(inspect.signature(hawkmoth_client.Client.scenario).parameters)
    assert {"u_ref", "w_ref", "theta_ref"} <= client_keywords & py
    return {"cli": cli, "proto": proto_fields, "fmu": fmu_vars, "python": py}


def test_every_name_in_the_table_exists_where_the_table_says(interfaces):
    missing = []
    for row in table():
        quantity, _, cli, proto, fmu, py = row
        for column, cell in (("cli", cli), ("proto", proto), ("fmu", fmu), ("python", py)):
            for n in names(cell):
                if n not in interfaces[column]:
                    missing.append((quantity, column, n))
    assert not missing, missing


def test_the_exact_hover_is_named_periodic_on_every_surface():
    import hawkmoth
    import hawkmoth_client

    # CLI: the flag of `trim`, the value of `--trim` on simulate and scenario (the help lists it, `exact` is read).
    assert "--periodic" in subprocess.run([HAWKMOTH, "trim", "--help"], check=True, capture_output=True, text=True).stdout
    for cmd in ("simulate", "scenario"):
        help_text = subprocess.run([HAWKMOTH, cmd, "--help"], check=True, capture_output=True, text=True).stdout
        section = help_text.split("--trim <TRIM>", 1)[1].split("\n      --", 1)[0]
        assert "- periodic:" in section and "- averaged:" in section and "[default: periodic]" in section, section
    for value in ("periodic", "exact"):
        subprocess.run([HAWKMOTH, "simulate", "--model", "m2", "--duration", "0.01", "--trim", value], check=True, capture_output=True)
    # gRPC and the client.
    proto = open(os.path.join(ROOT, "proto", "hawkmoth", "v1", "hawkmoth.proto")).read()
    assert "TRIM_KIND_PERIODIC" in proto and "TRIM_KIND_EXACT" not in proto
    assert inspect.signature(hawkmoth_client.Client.scenario).parameters["trim"].default == "periodic"
    # The native package: every keyword that picks the hover defaults to the same word.
    assert inspect.signature(hawkmoth.scenario).parameters["trim"].default == "periodic"
    assert inspect.signature(hawkmoth.simulate).parameters["start"].default == "periodic"
    assert hawkmoth.trim(model="m1", kind="periodic")["residual"] >= 0
    a = hawkmoth.simulate(model="m2", start="periodic", duration=0.01)
    b = hawkmoth.simulate(model="m2", start="exact", duration=0.01)
    assert (a["w"] == b["w"]).all()
    with pytest.raises(ValueError, match="periodic, averaged"):
        hawkmoth.simulate(start="exakt")


UNIT_OF = {"u": "m/s", "w": "m/s", "theta": "rad", "q": "rad/s", "phi_0": "rad", "alpha_m": "rad", "alpha_0": "rad"}


def test_every_quantity_carries_its_unit_on_every_surface(tmp_path):
    """README's "Units and names": SI and radians where a program reads, the unit beside every quantity."""
    import hawkmoth

    # FMUs: each body state and control variable declares its unit.
    subprocess.run(["cargo", "xtask", "fmu"], cwd=ROOT, check=True, capture_output=True, timeout=900)
    xml = zipfile.ZipFile(os.path.join(ROOT, "target", "fmu", "fmi2", "HawkmothPlant.fmu")).read("modelDescription.xml").decode()
    for name, unit in UNIT_OF.items():
        for var in (name, "d_" + name):
            m = re.search(rf'<ScalarVariable name="{var}".*?<Real[^>]*unit="([^"]+)"', xml, re.S)
            if m:
                assert m.group(1) == unit, (var, m.group(1))
    assert re.search(r'<ScalarVariable name="theta".*?unit="rad"', xml, re.S)
    # Python: every sampled signal has its unit.
    run = hawkmoth.scenario(fidelity="linear", duration=0.5)
    assert set(run.signals) <= set(hawkmoth.UNITS) and run.units["d_q"] == "rad/s"
    assert set(hawkmoth.simulate(duration=0.01).signals) == {"u", "w", "theta", "q"}
    # The CLI: the parameters list their units; plot axes carry them; a state in JSON is an object by name.
    params = json.loads(subprocess.run([HAWKMOTH, "params", "--json"], check=True, capture_output=True, text=True).stdout)
    assert all(p["unit"] for p in params)
    svg = tmp_path / "s.svg"
    subprocess.run([HAWKMOTH, "scenario", "--fidelity", "linear", "--duration", "1", "--plot", str(svg)], check=True,
                   capture_output=True)
    text = svg.read_text()
    for label in ("u (m/s)", "θ (rad)", "q (rad/s)", "α_m (rad)", "time (s)"):
        assert label in text, label
    trim = json.loads(subprocess.run([HAWKMOTH, "trim", "--periodic", "--json"], check=True, capture_output=True,
                                     text=True).stdout)
    assert set(trim["orbit_start"]) == {"u", "w", "theta", "q"}
    assert set(trim["state"]) == {"u", "w", "theta_deg", "q"}  # a name ending in _deg carries degrees

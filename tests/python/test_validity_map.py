"""`hawkmoth map`: at the hawkmoth's own point it holds the single-point commands' numbers to the bit; its CSV,
plots and errors."""
import csv
import json
import subprocess

import pytest

from conftest import HAWKMOTH


def run(*args, check=True):
    return subprocess.run([HAWKMOTH, *args], check=check, capture_output=True, text=True, timeout=600)


def js(*args):
    return json.loads(run(*args).stdout)


def test_at_the_hawkmoth_the_map_equals_the_single_point_commands_to_the_bit():
    p = js("map", "--wing-mass-mg", "47", "--frequency-hz", "30", "--json")["points"][0]
    exact = js("trim", "--model", "m2", "--periodic", "--json")
    assert p["exact_alpha_m_deg"] == exact["controls"]["alpha_m_deg"]
    assert p["floquet_max_real"] == max(e["re"] for e in exact["floquet_exponents"])
    assert p["m1_exact_alpha_m_deg"] == js("trim", "--model", "m1", "--periodic", "--json")["controls"]["alpha_m_deg"]
    assert p["first_order_alpha_m_deg"] == js("trim", "--model", "m2", "--json")["controls"]["alpha_m_deg"]
    assert p["averaged_max_real"] == max(q["re"] for q in js("linearize", "--model", "m2", "--json")["poles"])
    # The third model: first-order averaging in momentum coordinates.
    assert p["momentum_alpha_m_deg"] == js("trim", "--model", "m2", "--averaging", "momentum", "--json")["controls"]["alpha_m_deg"]
    assert p["momentum_error_deg"] == p["momentum_alpha_m_deg"] - p["exact_alpha_m_deg"]
    momentum_poles = js("linearize", "--model", "m2", "--averaging", "momentum", "--json")["poles"]
    assert p["momentum_growth_rate_error"] == max(q["re"] for q in momentum_poles) - p["floquet_max_real"]
    m1_second = js("trim", "--model", "m1", "--order", "2", "--gauge", "mean", "--json")["controls"]["alpha_m_deg"]
    assert p["m1_second_order_error_deg"] == m1_second - p["m1_exact_alpha_m_deg"]
    # Model 2's second-order trim has no solution here, and the command says so.
    assert p["second_order_alpha_m_deg"] is None
    r = run("trim", "--model", "m2", "--order", "2", "--gauge", "mean", check=False)
    assert r.returncode != 0 and "did not converge" in r.stderr
    study = js("study", "floquet", "--model", "m2", "--json")["result"]
    assert p["max_stable_crossover"] == study["max_stable_crossover"]
    print(f"hawkmoth point: exact alpha_m {p['exact_alpha_m_deg']:.3f} deg, first-order error {p['first_order_error_deg']:.2f} deg,"
          f" continuous crossover {p['max_stable_crossover'][0]:.1f} rad/s = omega x {p['continuous_crossover_over_omega']:.3f}")


def test_csv_plots_and_marked_points(tmp_path):
    out = tmp_path / "map.csv"
    r = run("map", "--wing-mass-mg", "0,47", "--frequency-hz", "20,30", "--csv", str(out), "--plot-dir", str(tmp_path))
    rows = list(csv.DictReader(out.open()))
    assert [(float(r["wing_mass_mg"]), float(r["frequency_hz"])) for r in rows] == [(0, 20), (0, 30), (47, 20), (47, 30)]
    assert [r["hover_orbit"] for r in rows] == ["false", "true", "false", "true"]
    assert rows[1]["m1_m2_gap_deg"] in ("0", "-0") or abs(float(rows[1]["m1_m2_gap_deg"])) < 1e-9
    assert rows[0]["exact_alpha_m_deg"] == ""  # no orbit: empty, not NaN
    svgs = sorted(p.name for p in tmp_path.glob("map_*.svg"))
    assert len(svgs) == 9 and "map_continuous_crossover_over_omega.svg" in svgs and "map_momentum_error_deg.svg" in svgs
    text = (tmp_path / "map_first_order_error_deg.svg").read_text()
    assert "the hawkmoth" in text and "6 %" in text
    cairosvg = pytest.importorskip("cairosvg")
    png = cairosvg.svg2png(url=str(tmp_path / "map_exact_alpha_m_deg.svg"))
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    # The tables name the points without an orbit.
    assert "without a hover orbit" in r.stdout and " - " in r.stdout
    # The same maps as PNG, rasterised by the program.
    pngs = tmp_path / "png"
    pngs.mkdir()
    run("map", "--wing-mass-mg", "0,47", "--frequency-hz", "20,30", "--plot-dir", str(pngs), "--plot-format", "png")
    files = sorted(pngs.glob("map_*.png"))
    assert [f.name.replace(".png", ".svg") for f in files] == svgs
    assert all(f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for f in files)


@pytest.mark.parametrize("args,needle", [
    (["--plot-dir", "/nonexistent/folder"], "/nonexistent/folder"),
    (["--wing-mass-mg", "47,10"], "increasing"),
    (["--frequency-hz", "-5"], "frequency_hz"),
    (["--wing-mass-mg", "abc"], "abc"),
])
def test_bad_input_is_refused_before_any_work(args, needle):
    r = run("map", *args, check=False)
    assert r.returncode == 2, r.stderr
    assert needle in r.stderr


def test_the_service_computes_the_same_map_as_the_cli(client):
    # The map RPC, through the client, against `hawkmoth map --json` on the same grid: the same numbers.
    cli = js("map", "--wing-mass-mg", "0,47", "--frequency-hz", "20,30", "--json")["points"]
    rpc = client.validity_map(wing_masses=[0.0, 47e-6], frequencies_hz=[20.0, 30.0])
    assert len(rpc) == len(cli) == 4
    for a, b in zip(rpc, cli):
        assert (a["wing_mass"], a["frequency_hz"]) == (b["wing_mass"], b["frequency_hz"])
        assert (a["no_orbit"] is None) == (b["no_orbit"] is None)
        for k in ("exact_alpha_m_deg", "first_order_error_deg", "second_order_error_deg", "m1_m2_gap_deg",
                  "floquet_max_real", "omega_over_wn", "max_stable_crossover"):
            assert a[k] == b[k], (k, a[k], b[k])


def test_the_service_refuses_a_bad_or_oversized_map(client):
    from hawkmoth_client import InvalidArgument, ResourceExhausted

    with pytest.raises(InvalidArgument, match="frequency_hz"):
        client.validity_map(wing_masses=[47e-6], frequencies_hz=[-1.0])
    with pytest.raises(ResourceExhausted, match="400"):
        client.validity_map(wing_masses=[i * 1e-6 for i in range(21)], frequencies_hz=[30.0 + i for i in range(20)])

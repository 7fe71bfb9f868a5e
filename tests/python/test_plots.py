"""The plots a control engineer reads: the periodic run's beat mean drawn over its thin wing-beat trace, the
command and the limits the run respects as dashed guides; converted to PNG."""
import os
import re
import subprocess

import pytest

from conftest import HAWKMOTH


def plot(tmp_path, *args):
    out = tmp_path / "plot.svg"
    subprocess.run([HAWKMOTH, "scenario", *args, "--plot", str(out)], capture_output=True, text=True, timeout=300)
    return out, out.read_text()


def test_a_scenario_plot_shows_the_beat_mean_over_the_trace_and_the_command(tmp_path):
    path, svg = plot(tmp_path, "--model", "m2", "--command", "w=0.3")
    for label in ("periodic, in the beat", "periodic, beat mean", "averaged", "linear", "command"):
        assert label in svg, label
    assert svg.count('stroke="#5A5A5A"') > 20  # the dashed grey guides, drawn as dash segments
    cairosvg = pytest.importorskip("cairosvg")
    png = cairosvg.svg2png(url=str(path))
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 50_000


def test_a_saturated_run_shows_the_limit_it_sits_on(tmp_path):
    # Beyond the envelope alpha_m sits on its upper limit, which is drawn; the far lower one is off the data.
    _, svg = plot(tmp_path, "--command", "u=1.5", "--fidelity", "periodic")
    assert "upper limit" in svg


def test_the_lqr_plot_shows_the_design_among_its_family(tmp_path):
    out = tmp_path / "lqr.svg"
    subprocess.run([HAWKMOTH, "lqr", "--plot", str(out)], check=True, capture_output=True, timeout=300)
    svg = out.read_text()
    assert "family: crossover 10–120 rad/s" in svg and "this design, max" in svg
    assert "10000" in svg and "0.1" in svg  # log ticks across the whole range, the last one inside the frame


def test_a_png_plot_is_the_svg_rasterised_with_the_shipped_font(tmp_path):
    """`--plot x.png` rasterises the same document in Rust (resvg, the font the program ships); an
    independent rasteriser (cairo) of the SVG gives the same picture to a few grey levels on average."""
    np = pytest.importorskip("numpy")
    cairosvg = pytest.importorskip("cairosvg")
    from io import BytesIO

    from PIL import Image

    svg, png = tmp_path / "lqr.svg", tmp_path / "lqr.png"
    for out in (svg, png):
        subprocess.run([HAWKMOTH, "lqr", "--plot", str(out)], check=True, capture_output=True, timeout=300)
    ours = Image.open(png)
    assert ours.format == "PNG"
    grey = np.asarray(ours.convert("L"), dtype=float)
    theirs = Image.open(BytesIO(cairosvg.svg2png(url=str(svg), scale=2.0, background_color="white")))
    assert theirs.size == ours.size and ours.size[0] == 2 * 900  # twice the SVG's width
    ref = np.asarray(theirs.convert("L"), dtype=float)
    ink = grey < 128  # text, lines and the frame
    assert 0.005 < ink.mean() < 0.2
    diff = np.abs(grey - ref)
    print(f"mean |resvg - cairo| = {diff.mean():.2f} grey levels; ink {ink.mean():.3f} vs {(ref < 128).mean():.3f}")
    assert diff.mean() < 6.0
    assert abs(ink.mean() - (ref < 128).mean()) < 0.3 * ink.mean()
    # Refused before any work: a plot path that is neither .svg nor .png.
    r = subprocess.run([HAWKMOTH, "lqr", "--plot", str(tmp_path / "lqr.jpg")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and ".svg or .png" in r.stderr


def test_curves_are_drawn_to_a_quarter_pixel(tmp_path):
    """The document is drawn at four units per pixel and says its size in pixels, so a curve's points fall
    between whole pixels (plotters writes whole units): the linear run's slow curve is no staircase."""
    _, svg = plot(tmp_path, "--command", "u=0.3", "--fidelity", "linear", "--duration", "2")
    w, h, vw, vh = map(int, re.match(r'<svg width="(\d+)" height="(\d+)" viewBox="0 0 (\d+) (\d+)"', svg).groups())
    assert (w, vw // w, vh // h) == (900, 4, 4)
    # The data lines are 2 px wide: 8 units.
    lines = re.findall(r'<polyline[^>]*stroke-width="8" points="([^"]+)"', svg)
    coords = [int(c) for line in lines for pt in line.split() for c in pt.split(",")]
    assert len(coords) > 1000
    between = sum(c % 4 != 0 for c in coords) / len(coords)
    print(f"{between:.0%} of the curves' coordinates fall between whole pixels")
    assert between > 0.5


def test_every_plot_option_writes_the_format_its_path_names(tmp_path):
    for args in (["model3", "--duration", "1"], ["study", "floquet"]):
        out = tmp_path / f"{args[0]}.png"
        subprocess.run([HAWKMOTH, *args, "--plot", str(out)], check=True, capture_output=True, timeout=300)
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", args


def test_every_figure_of_the_docs_is_under_a_megabyte():
    root = os.path.join(os.path.dirname(__file__), "..", "..", "docs", "figures")
    figures = [os.path.join(d, f) for d, _, fs in os.walk(root) for f in fs if f.endswith((".svg", ".png"))]
    assert len(figures) >= 11, figures
    for f in figures:
        assert os.path.getsize(f) < 1_000_000, f

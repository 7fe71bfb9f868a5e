"""Every shipped example runs as its docstring says, from a fresh process, and prints no warning. The fmpy
examples the README lists run there, as pasted into a fresh shell (`test_readme.py`, which also checks what
each prints); here the SSP system in libcosim with its plot, the gRPC figure against a server this test
starts, the Monte Carlo script (a few runs on a LocalCluster), which also refuses to overwrite its outputs
unless asked."""
import os
import subprocess
import sys

import pytest

from test_fmu import ROOT
from test_fmu import fmus  # noqa: F401  (fixture)

EXAMPLES = os.path.join(ROOT, "clients", "python", "examples")


def run(args, cwd, timeout=600, all_warnings=True):
    # Every warning shown (-W default) where the script alone runs; Dask's own resource warnings about its
    # sockets are not the example's, so the Monte Carlo script runs with Python's default filters.
    flags = ["-W", "default"] if all_warnings else []
    p = subprocess.run([sys.executable, *flags, *args], cwd=cwd, capture_output=True, text=True, timeout=timeout)
    out = p.stdout + p.stderr
    assert p.returncode == 0, out
    assert "warn" not in out.lower(), out
    return p.stdout


def test_the_ssp_example_runs_quietly_in_libcosim(fmus, tmp_path):  # noqa: F811
    pytest.importorskip("libcosimpy")
    out = run([os.path.join(EXAMPLES, "ssp_libcosim.py"), "--plot", str(tmp_path / "w.png")], ROOT)
    mean = float(out.split("w_beat_mean at the end ")[1].split()[0])
    assert abs(mean - 0.3) < 0.03 and (tmp_path / "w.png").stat().st_size > 10_000


def test_the_grpc_figure_example_runs_against_a_server(server, tmp_path):
    run([os.path.join(EXAMPLES, "figure_5_10.py"), server.target], tmp_path)
    assert (tmp_path / "figure_5_10.csv").stat().st_size > 1000


def test_the_monte_carlo_example_writes_its_outputs_once(tmp_path):
    script = os.path.join(ROOT, "python", "examples", "monte_carlo.py")
    out = run([script, "--n", "6", "--seed", "1", "--out", str(tmp_path)], tmp_path, all_warnings=False)
    assert "followed:" in out and (tmp_path / "monte_carlo.png").exists()
    again = subprocess.run([sys.executable, script, "--n", "6", "--out", str(tmp_path)], capture_output=True,
                           text=True, timeout=120)
    assert again.returncode == 2 and "--overwrite" in again.stderr

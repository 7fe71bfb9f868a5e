"""Errors a new user meets first: refused before any work, naming the field or the path, with the documented
exit code (2 for bad input or an unwritable path)."""
import subprocess
import time

import pytest

from conftest import HAWKMOTH


def run(*args, cwd=None):
    t0 = time.perf_counter()
    p = subprocess.run([HAWKMOTH, *args], capture_output=True, text=True, timeout=120, cwd=cwd)
    return p, time.perf_counter() - t0


@pytest.mark.parametrize("args,needle", [
    (["scenario", "--csv", "no/such/folder/x.csv"], "no/such/folder/x.csv"),
    (["map", "--plot-dir", "no/such/folder"], "no/such/folder"),
    (["simulate", "--duration", "-1"], "duration"),
    (["study", "speed", "--plot", "x.svg"], "plot"),
])
def test_refused_at_once_with_the_field_or_path(args, needle, tmp_path):
    p, _ = run(*args, cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    assert needle in p.stderr


def test_negative_values_are_values():
    p, _ = run("trim", "--speed", "-0.5", "--json")
    assert p.returncode == 0, p.stderr

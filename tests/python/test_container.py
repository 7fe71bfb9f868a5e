"""The container image: build it from our own binary, start it, wait for health, use it, stop it."""
import os
import shutil
import subprocess
import time

import pytest

from hawkmoth_client import Client

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
TAG = "hawkmoth:test"


def docker(*args, check=True, timeout=120):
    return subprocess.run(["docker", *args], check=check, capture_output=True, text=True, timeout=timeout)


def have_docker():
    return shutil.which("docker") is not None and docker("info", check=False).returncode == 0


@pytest.fixture(scope="module")
def image():
    if not have_docker():
        if os.environ.get("CI"):
            pytest.fail("CI needs a Docker engine for the container test")
        pytest.skip("no Docker engine")
    subprocess.run(["cargo", "xtask", "image", TAG], cwd=ROOT, check=True, capture_output=True, timeout=900)
    yield TAG


def test_container_serves_is_healthy_and_stops_cleanly(image):
    cid = docker("run", "-d", "-p", "127.0.0.1::50051", image).stdout.strip()
    try:
        port = docker("port", cid, "50051/tcp").stdout.strip().splitlines()[0].rsplit(":", 1)[1]
        deadline = time.monotonic() + 30
        health = ""
        while time.monotonic() < deadline:
            health = docker("inspect", "--format", "{{.State.Health.Status}}", cid).stdout.strip()
            if health == "healthy":
                break
            time.sleep(0.5)
        assert health == "healthy", docker("logs", cid, check=False).stderr
        with Client(f"127.0.0.1:{port}") as c:
            assert c.trim().residual < 1e-9
            assert c.linearize(model="m2")["A"].shape == (4, 4)
        t0 = time.monotonic()
        docker("kill", "--signal", "TERM", cid)
        code = docker("wait", cid, timeout=10).stdout.strip()
        assert time.monotonic() - t0 < 5.0
        assert code == "0", docker("logs", cid, check=False).stderr
    finally:
        docker("rm", "-f", cid, check=False)

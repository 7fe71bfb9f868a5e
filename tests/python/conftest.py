"""Starts the real server on a free loopback port for the tests that need it, and stops it."""
import os
import signal
import subprocess
import time

import pytest

HAWKMOTH = os.environ.get("HAWKMOTH_BIN", os.path.join(os.path.dirname(__file__), "..", "..", "target", "release", "hawkmoth"))


class Server:
    def __init__(self, *extra):
        # Port 0: the kernel picks a free port; the server prints the one it got.
        self.proc = subprocess.Popen([HAWKMOTH, "serve", "--addr", "127.0.0.1:0", *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        if "serving on" not in line:
            self.proc.kill()
            raise RuntimeError(f"server did not start: {line!r} {self.proc.stderr.read()}")
        self.target = line.strip().rsplit(" ", 1)[1]

    def rss_kib(self):
        with open(f"/proc/{self.proc.pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
        return 0

    def stop(self, timeout=5.0):
        self.proc.send_signal(signal.SIGTERM)
        t0 = time.monotonic()
        code = self.proc.wait(timeout=timeout)
        return code, time.monotonic() - t0


@pytest.fixture(scope="module")
def server():
    s = Server()
    yield s
    code, _ = s.stop()
    assert code == 0


@pytest.fixture
def client(server):
    from hawkmoth_client import Client

    with Client(server.target) as c:
        yield c

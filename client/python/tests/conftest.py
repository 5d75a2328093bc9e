"""Fixtures: a real jointlimits-server on a free loopback port.

The server binary comes from the environment variable JOINTLIMITS_SERVER
(ctest sets it; see tests/conformance/python_client_test.sh).
"""

from __future__ import annotations

import os
import socket
import subprocess
import time
from pathlib import Path

import pytest

import jointlimits

SERVER = os.environ.get("JOINTLIMITS_SERVER", "")


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """A jointlimits-server child process with its own data directory."""

    def __init__(self, data_dir: Path, args: tuple = (), **client_kwargs) -> None:
        """args: more server flags; client_kwargs: how a Client reaches it
        (tls=, token=) for the readiness check."""
        self.args = list(args)
        self.client_kwargs = client_kwargs
        self.data_dir = data_dir
        self.log_path = data_dir.parent / f"{data_dir.name}-server.log"
        self.proc = None
        self.addr = ""

    def start(self, timeout: float = 20.0) -> "Server":
        if not SERVER or not os.access(SERVER, os.X_OK):
            raise RuntimeError("set JOINTLIMITS_SERVER to the jointlimits-server binary "
                               f"(got {SERVER!r})")
        for _ in range(5):  # another process may take the port first
            self.addr = f"127.0.0.1:{_free_port()}"
            with open(self.log_path, "ab") as log:
                self.proc = subprocess.Popen(
                    # No metrics port: the default would collide.
                    [SERVER, "--listen", self.addr, "--data-dir", str(self.data_dir),
                     "--metrics-listen", "off", *self.args],
                    stdout=log, stderr=subprocess.STDOUT)
            if self._wait_ready(timeout):
                return self
            if self.proc.poll() is None:
                break
        self.stop()
        raise RuntimeError("server did not start:\n" + self.log_path.read_text(errors="replace"))

    def _wait_ready(self, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                return False
            # A fresh channel per probe: one refused before the server
            # listened would wait out gRPC's reconnect backoff (about 5 s).
            with jointlimits.Client(self.addr, timeout=1.0, **self.client_kwargs) as c:
                try:
                    c.list()
                    return True
                except jointlimits.JointLimitsError:
                    pass
            time.sleep(0.05)
        return False

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """A server on an empty store, shared by one test module."""
    s = Server(tmp_path_factory.mktemp("server") / "data").start()
    yield s
    s.stop()


@pytest.fixture
def client(server):
    with jointlimits.Client(server.addr, timeout=30.0) as c:
        yield c

"""Fixtures for the ros2 backend tests: a private loopback ROS 2 domain, practica contexts, and
plain-rclpy peer processes that are always killed.

Every test here is marked ``ros2``. They are skipped, with the install hint, only when rclpy
cannot be imported; where it can (CI), they run.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest


def _private_domain() -> int:
    """A domain (1..100) for this test process, set before rclpy is imported so that it and every
    peer it starts share it and see nobody else. Under pytest-xdist each worker gets its own:
    the run's id picks a block of domains, the worker's number one domain in it (distinct for
    the workers of one run, whatever their pids)."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    if not worker.startswith("gw"):
        return 1 + os.getpid() % 100
    count = max(1, int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1")))
    blocks = max(1, 100 // count)
    run = int(hashlib.sha256(os.environ.get("PYTEST_XDIST_TESTRUNUID", "").encode()).hexdigest(), 16)
    return 1 + (run % blocks) * count + int(worker[2:]) % count


# Loopback only: other machines never see the test graph.
DOMAIN_ID = _private_domain()
os.environ["ROS_DOMAIN_ID"] = str(DOMAIN_ID)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)  # deprecated in Jazzy; the range above replaces it

try:
    import practica.backends.ros2  # noqa: F401
    SKIP_REASON = None
except Exception as exc:  # noqa: BLE001 - BackendUnavailableError carries the install hint
    SKIP_REASON = str(exc)

HERE = Path(__file__).parent
PEER = HERE / "rclpy_peer.py"


def pytest_collection_modifyitems(config, items) -> None:
    for item in items:
        if Path(str(item.fspath)).is_relative_to(HERE):
            item.add_marker(pytest.mark.ros2)
            if SKIP_REASON:
                item.add_marker(pytest.mark.skip(reason=SKIP_REASON))


@pytest.fixture
def ros2_context():
    """A fresh practica context on the ros2 backend, shut down after the test."""
    import practica.node as pn

    c = pn.Context("ros2")
    yield c
    c.shutdown()


class Peer:
    """A child process with its stdout collected line by line on a reader thread."""

    def __init__(self, argv: list[str], env: dict[str, str] | None = None):
        self.argv = argv
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     env={**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})})
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def wait_for_line(self, predicate: Callable[[str], bool], timeout: float = 10.0) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for line in list(self.lines):
                if predicate(line):
                    return line
            if self.proc.poll() is not None and not self._reader.is_alive():
                break
            time.sleep(0.02)
        err = self.proc.stderr.read() if self.proc.poll() is not None and self.proc.stderr else ""
        raise AssertionError(f"{self.argv[1:]} never printed the expected line; got {self.lines[-5:]} {err}")

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=3)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=3)
        for stream in (self.proc.stdout, self.proc.stderr):
            if stream is not None:
                stream.close()


@pytest.fixture
def spawn() -> Iterator[Callable[..., Peer]]:
    """``spawn(*args)`` starts ``rclpy_peer.py args`` (or any argv with ``argv=``); all killed after."""
    peers: list[Peer] = []

    def start(*args: str, argv: list[str] | None = None, env: dict[str, str] | None = None) -> Peer:
        peer = Peer(argv or [sys.executable, str(PEER), *args], env=env)
        peers.append(peer)
        return peer

    yield start
    for peer in peers:
        peer.kill()

"""Fixtures for the ROS 1 tests: a private rosmaster, the practica context, rospy peers.

Nothing here imports rospy, so this file loads in any venv; the test modules skip themselves
(with the install hint) where rospy is missing.

rospy allows one node per process, registered with one master for the process's life: the
session master is started before any test touches rospy, and the test process's rospy node is
always named ``practica_test`` (the ``node_name`` option), whichever test runs first.
"""

from __future__ import annotations

import os
import queue
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import xmlrpc.client
from collections.abc import Iterator
from pathlib import Path

import pytest

PEER = Path(__file__).with_name("peer.py")
NODE_NAME = "practica_test"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def master_answers(uri: str) -> bool:
    try:
        return xmlrpc.client.ServerProxy(uri).getPid("/probe")[0] == 1
    except OSError:
        return False


class Master:
    """A ``rosmaster --core`` on a loopback port, killed (with its process group) on stop()."""

    def __init__(self, port: int | None = None, ros_home: str | None = None):
        self.port = port or free_port()
        self.uri = f"http://127.0.0.1:{self.port}"
        env = dict(os.environ)
        if ros_home:
            env["ROS_HOME"] = ros_home
        self.proc = subprocess.Popen(["rosmaster", "--core", "-p", str(self.port)], env=env,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                     start_new_session=True)

    def wait_up(self, timeout: float = 15.0) -> Master:
        deadline = time.monotonic() + timeout
        while not master_answers(self.uri):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.stop()
                raise RuntimeError(f"rosmaster on port {self.port} did not start")
            time.sleep(0.1)
        return self

    def stop(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)


@pytest.fixture(scope="session")
def ros_home() -> Iterator[str]:
    with tempfile.TemporaryDirectory(prefix="practica-ros1-") as d:
        yield d


@pytest.fixture(scope="session")
def ros_master(ros_home: str) -> Iterator[str]:
    """A private master for the session; the environment points rospy (and peers) at it."""
    saved = {k: os.environ.get(k) for k in ("ROS_MASTER_URI", "ROS_IP", "ROS_HOSTNAME", "ROS_HOME")}
    master = Master(ros_home=ros_home).wait_up()
    os.environ.update(ROS_MASTER_URI=master.uri, ROS_IP="127.0.0.1", ROS_HOME=ros_home)
    os.environ.pop("ROS_HOSTNAME", None)  # ROS_IP alone: no warning about both being set
    try:
        yield master.uri
    finally:
        master.stop()
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


@pytest.fixture
def ros1_context(ros_master: str):
    import practica

    context = practica.connect("ros1", node_name=NODE_NAME)
    yield context
    context.shutdown()


class Peer:
    """``tests/ros1/peer.py MODE ARGS`` in a subprocess; its stdout lines arrive on a queue."""

    def __init__(self, *args: str, env: dict[str, str] | None = None, ready_timeout: float = 20.0):
        self.proc = subprocess.Popen([sys.executable, str(PEER), *args], stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, env=env or dict(os.environ),
                                     start_new_session=True)
        self.lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()
        first = self.next_line(ready_timeout)
        if first != "READY":
            self.stop()
            raise RuntimeError(f"peer {args} did not start: {first!r}; stderr: {self.proc.stderr.read()[-2000:]}")

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.put(line.strip())

    def next_line(self, timeout: float = 10.0) -> str | None:
        try:
            return self.lines.get(timeout=timeout)
        except queue.Empty:
            return None

    def wait_for(self, prefix: str, timeout: float = 10.0) -> str | None:
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            line = self.next_line(left)
            if line is not None and line.startswith(prefix):
                return line
        return None

    def kill(self) -> None:
        """SIGKILL: the node dies without unregistering, as a crashed ROS 1 node does."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait(5)

    def stop(self) -> None:
        """Ctrl-C: rospy unregisters from the master before exiting (SIGKILL after 5 s)."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.kill()

    def __enter__(self) -> Peer:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


@pytest.fixture
def peer(ros_master: str):
    """Factory: ``peer("listen", "/cmd_vel")``; every peer is killed at the end of the test."""
    started: list[Peer] = []

    def start(*args: str) -> Peer:
        p = Peer(*args)
        started.append(p)
        return p

    yield start
    for p in started:
        p.stop()

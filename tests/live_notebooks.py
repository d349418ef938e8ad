"""pytest plugin: run the notebooks under nbval against a live simulator on ROS 2 or ROS 1.

    PRACTICA_BACKEND=ros2 .venv/bin/python -m pytest -p tests.live_notebooks --nbval-lax notebooks/0[0-3]_*.ipynb
    PRACTICA_BACKEND=ros1 .venv-ros1/bin/python -m pytest -p tests.live_notebooks --nbval-lax notebooks/0[0-3]_*.ipynb

What a student does by hand, done around each notebook: the notebook says in its first cell which
world to start (``practica sim WORLD --ros2``); before its first cell runs, this starts that command
afresh (ROS 1: ``--ros1 --start-master``), waits until it simulates, and stops it after the last
cell (SIGTERM, then SIGKILL), so every notebook meets a robot where the world file puts it. A
notebook that names no world (one that runs the built-in simulator only) gets none.

The graph is private to the run: ROS 2 gets a domain of its own on loopback, ROS 1 a master on a
free port (started by ``--start-master``). Both are set in this process's environment before any
kernel starts, so nbval's kernels inherit them. Simulator output goes to the pytest report when a
cell fails (``--live-sim-log``: a directory to keep each simulator's stderr).
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

WORLD_LINE = re.compile(r"practica sim (\S+) --ros2")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def world_of(notebook: Path) -> str | None:
    """The world a notebook asks for in its first (markdown) cell: ``practica sim WORLD --ros2``."""
    cells = json.loads(notebook.read_text(encoding="utf-8"))["cells"]
    first = "".join(cells[0]["source"]) if cells else ""
    match = WORLD_LINE.search(first)
    return match.group(1) if match else None


class LiveSimulator:
    """``practica sim WORLD --ros2|--ros1 [--start-master]`` for one notebook."""

    def __init__(self, world: str, backend: str, log_dir: Path):
        self.world, self.backend = world, backend
        args = [sys.executable, "-m", "practica.cli", "sim", world, f"--{backend}"]
        if backend == "ros1":
            args.append("--start-master")
        self.log = tempfile.NamedTemporaryFile("w+", dir=log_dir, prefix=f"sim-{world}-", suffix=".log",
                                               delete=False)
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=self.log, text=True,
                                     env={**os.environ, "PYTHONUNBUFFERED": "1"}, start_new_session=True)
        line = self.proc.stdout.readline()  # "practica: simulating WORLD as node /mvsim ..." or EOF
        if "simulating" not in line:
            self.stop()
            raise RuntimeError(f"`{' '.join(args[2:])}` did not start: {line!r}\n{self.stderr()}")

    def stderr(self) -> str:
        self.log.flush()
        return Path(self.log.name).read_text(encoding="utf-8", errors="replace")[-4000:]

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)  # practica sim leaves cleanly on SIGTERM
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)
        self.proc.stdout.close()
        self.log.close()


class LiveNotebooks:
    def __init__(self, backend: str, log_dir: Path):
        self.backend, self.log_dir = backend, log_dir
        self.current: tuple[Path, LiveSimulator | None] | None = None

    def _notebook(self, item: pytest.Item) -> Path | None:
        path = Path(str(item.fspath))
        return path if path.suffix == ".ipynb" else None

    @pytest.hookimpl(tryfirst=True)
    def pytest_runtest_setup(self, item: pytest.Item) -> None:
        notebook = self._notebook(item)
        if notebook is None or (self.current is not None and self.current[0] == notebook):
            return
        self._stop()
        world = world_of(notebook)
        self.current = (notebook, LiveSimulator(world, self.backend, self.log_dir) if world else None)

    def pytest_runtest_teardown(self, item: pytest.Item, nextitem: pytest.Item | None) -> None:
        if self.current is not None and (nextitem is None or self._notebook(nextitem) != self.current[0]):
            self._stop()

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_makereport(self, item: pytest.Item, call):
        outcome = yield
        report = outcome.get_result()
        if report.failed and self.current is not None and self.current[1] is not None:
            sim = self.current[1]
            state = "running" if sim.alive() else f"EXITED with {sim.proc.returncode}"
            report.sections.append((f"practica sim {sim.world} --{self.backend} ({state})", sim.stderr()))

    def _stop(self) -> None:
        if self.current is not None and self.current[1] is not None:
            self.current[1].stop()
        self.current = None

    def pytest_sessionfinish(self) -> None:
        self._stop()


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--live-sim-log", default=None,
                     help="directory for the live simulators' stderr (default: a temporary one)")


def pytest_configure(config: pytest.Config) -> None:
    backend = os.environ.get("PRACTICA_BACKEND", "").strip().lower()
    if backend not in ("ros2", "ros1"):
        raise pytest.UsageError("tests.live_notebooks needs PRACTICA_BACKEND=ros2 or ros1")
    if backend == "ros2":
        # a private loopback domain, so parallel runs and other ROS users never cross
        os.environ["ROS_DOMAIN_ID"] = str(101 + os.getpid() % 100)
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        os.environ.pop("ROS_LOCALHOST_ONLY", None)
    else:
        os.environ["ROS_MASTER_URI"] = f"http://127.0.0.1:{_free_port()}"
        os.environ["ROS_IP"] = "127.0.0.1"
        os.environ.pop("ROS_HOSTNAME", None)
    log_dir = config.getoption("--live-sim-log")
    if log_dir is None:
        log_dir = tempfile.mkdtemp(prefix="practica-live-sim-")
    Path(log_dir).mkdir(parents=True, exist_ok=True)
    config.pluginmanager.register(LiveNotebooks(backend, Path(log_dir)), "practica-live-notebooks")

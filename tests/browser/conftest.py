"""Browser-test fixtures (helpers in ``_lab.py``)."""

from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path

import pytest

from ._lab import start_lab


@pytest.fixture()
def lab_server(tmp_path):
    """``start(work, settings=None) -> (url, token, api)``: JupyterLab serving ``work`` (a scratch
    project directory), with optional extra user settings ``{"plugin/id": {...}}``."""
    pytest.importorskip("jupyterlab", reason="pip install -e '.[lab]'")
    procs = []

    def start(work: Path, settings: dict | None = None, env_extra: dict | None = None):
        return start_lab(tmp_path, work, settings or {}, env_extra or {}, procs)

    yield start
    for proc, log in procs:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)  # the server we started, and its kernels
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
        log.close()



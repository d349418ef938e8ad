"""Browser-test fixtures (helpers in ``_lab.py``)."""

from __future__ import annotations

from pathlib import Path

import pytest

from ._lab import start_lab, stop_labs


@pytest.fixture()
def lab_server(tmp_path):
    """``start(work, settings=None) -> (url, token, api)``: JupyterLab serving ``work`` (a scratch
    project directory), with optional extra user settings ``{"plugin/id": {...}}``."""
    pytest.importorskip("jupyterlab", reason="pip install -e '.[lab]'")
    procs = []

    def start(work: Path, settings: dict | None = None, env_extra: dict | None = None):
        return start_lab(tmp_path, work, settings or {}, env_extra or {}, procs)

    yield start
    stop_labs(procs)



"""Browser-test fixtures (helpers in ``_lab.py``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import NamedTuple

import pytest

from ._lab import CHROMIUM, CHROMIUM_ARGS, shutdown_kernels, start_lab, stop_labs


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




class SharedLab(NamedTuple):
    """A JupyterLab the module shares, and the browser context its pages open in."""
    url: str
    token: str
    api: str
    context: object  # playwright's BrowserContext
    root: Path       # what it serves: pytest's base temporary directory

    def path_of(self, project: Path, notebook: str) -> tuple[str, str]:
        """``(path, workspace)`` of ``project/notebooks/notebook`` on this server: a workspace of
        the project's own, so no tab of another test's notebook is restored beside it."""
        rel = project.resolve().relative_to(self.root)
        return f"{rel.as_posix()}/notebooks/{notebook}", rel.parts[0]


@pytest.fixture(scope="module")
def _module_labs(tmp_path_factory):
    """One JupyterLab per (user settings, kernel environment), started on first use, for the whole
    module, and one chromium: each server serves pytest's base temporary directory, under which
    every test's ``tmp_path`` project is, and has one browser context of its own, so JupyterLab's
    scripts are fetched and compiled once per server, then come from the cache (a student's
    browser does the same). Starting a server and a browser per test cost several CPU seconds each."""
    pytest.importorskip("jupyterlab", reason="pip install -e '.[lab]'")
    sync_api = pytest.importorskip("playwright.sync_api", reason="pip install playwright (test extra)")
    root = tmp_path_factory.getbasetemp().resolve()
    run = tmp_path_factory.mktemp("shared_labs")
    procs: list = []
    servers: dict[str, SharedLab] = {}
    try:
        with sync_api.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS)
            try:
                def get(settings: dict, env_extra: dict[str, str]) -> SharedLab:
                    key = json.dumps([settings, env_extra], sort_keys=True)
                    if key not in servers:
                        url, token, api = start_lab(run, root, settings, dict(env_extra), procs)
                        servers[key] = SharedLab(url, token, api, browser.new_context(), root)
                    return servers[key]
                yield get, servers
            finally:
                browser.close()
    finally:
        stop_labs(procs)


@pytest.fixture()
def shared_lab(_module_labs):
    """``shared_lab(settings, env_extra) -> SharedLab``: the module's JupyterLab for those user
    settings and that kernel environment. After the test its pages are closed and every kernel is
    shut down, so the next test meets an idle server (tests ask the server whether kernels are busy)."""
    get, servers = _module_labs
    yield get
    for lab in servers.values():
        for page in lab.context.pages:
            page.close()
        shutdown_kernels(lab.api, lab.token)

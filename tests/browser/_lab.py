"""Helpers shared by the browser tests: a JupyterLab server (this venv) on loopback, a free port and a
random token, serving a scratch project directory; Debian's chromium driven by Playwright."""

from __future__ import annotations

import json
import os
import secrets
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from ..conftest import REPO_ROOT

CHROMIUM = Path("/usr/bin/chromium")
ARTIFACTS = REPO_ROOT / "artifacts" / "browser"
#: every browser test's skip where Debian's chromium is not installed (Playwright never downloads one here)
NEEDS_CHROMIUM = pytest.mark.skipif(not CHROMIUM.exists(), reason="needs Debian's chromium at /usr/bin/chromium "
                                                                  "(run scripts/setup_browser.sh)")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _get(url: str, timeout: float = 2.0):
    with urllib.request.urlopen(url, timeout=timeout) as r:  # noqa: S310 - loopback only
        return json.loads(r.read().decode())


def wait_idle(api: str, token: str, timeout: float) -> None:
    """Until every kernel is idle (a notebook finished running), or fail after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not kernels_idle(api, token):
        assert time.monotonic() < deadline, f"the kernel was not idle within {timeout:.0f} s"
        time.sleep(0.5)


def start_lab(tmp_path: Path, work: Path, settings: dict, env_extra: dict, procs: list):
    port, token = _free_port(), secrets.token_hex(16)
    run = tmp_path / f"lab-{len(procs)}"
    env = dict(os.environ, JUPYTER_CONFIG_DIR=str(run / "jconfig"),
               JUPYTERLAB_SETTINGS_DIR=str(run / "lab-settings"),
               JUPYTERLAB_WORKSPACES_DIR=str(run / "lab-workspaces"),
               JUPYTER_RUNTIME_DIR=str(run / "runtime"), PRACTICA_BACKEND="sim")
    # A kernel started by this server is what a student gets: watched (widgets shown, runs paced).
    # Neither pytest's marker nor CI's `CI=true` (both mean "headless" to practica.viz.display)
    # may leak into it, or the teleop panel is never drawn and the test waits for it in vain.
    env.pop("PYTEST_CURRENT_TEST", None)
    env.pop("CI", None)
    env.update({"PRACTICA_LIVE": "1", **env_extra})
    settings = {"@jupyterlab/apputils-extension/notification":
                {"fetchNews": "false", "checkForUpdates": False}, **settings}
    # A cost no test looks at, paid by every page: the check whether JupyterLab needs a rebuild
    # (a node subprocess). It changes nothing the page shows.
    (run / "jconfig" / "labconfig").mkdir(parents=True)
    (run / "jconfig" / "labconfig" / "page_config.json").write_text(
        json.dumps({"buildCheck": False, "buildAvailable": False}))
    for plugin, values in settings.items():
        package, name = plugin.rsplit("/", 1)
        folder = run / "lab-settings" / package
        folder.mkdir(parents=True, exist_ok=True)
        (folder / f"{name}.jupyterlab-settings").write_text(json.dumps(values))
    log = open(run / "jupyterlab.log", "wb")  # noqa: SIM115 - closed by the fixture
    proc = subprocess.Popen(
        [sys.executable, "-m", "jupyterlab", "--no-browser", f"--ServerApp.port={port}",
         "--ServerApp.ip=127.0.0.1", f"--IdentityProvider.token={token}",
         f"--ServerApp.root_dir={work}", "--ServerApp.port_retries=0",
         "--LabApp.expose_app_in_browser=True", "--LabApp.news_url=", "--LabApp.extension_manager=readonly",
         "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
         *(["--allow-root"] if os.geteuid() == 0 else [])],
        cwd=work, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    procs.append((proc, log))
    api = f"http://127.0.0.1:{port}/api"
    deadline = time.monotonic() + 60
    while True:
        try:
            _get(f"{api}/status?token={token}")
            return f"http://127.0.0.1:{port}", token, api
        except OSError:
            if proc.poll() is not None or time.monotonic() > deadline:
                log.flush()
                pytest.fail("JupyterLab did not start:\n" + (run / "jupyterlab.log").read_text()[-3000:])
            time.sleep(0.3)


def stop_labs(procs: list) -> None:
    """Stop every server ``start_lab`` started into ``procs`` (and their kernels), closing the logs."""
    for proc, log in procs:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)  # the server we started, and its kernels
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
        log.close()


def shutdown_kernels(api: str, token: str, timeout: float = 60.0) -> None:
    """Shut down every kernel of the server, until it lists none (the next test on a shared server
    starts clean). jupyter_server answers 500 to a shutdown while a kernel is still restarting (a
    test that restarts one mid-run ends that way) and 404 for one already gone: the first is asked
    again, the second is done; a kernel still listed after ``timeout`` s fails."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            kernels = _get(f"{api}/kernels?token={token}", timeout=5)
        except OSError:  # a moment's 500 while kernels change
            kernels = None
        if kernels == []:
            return
        assert time.monotonic() < deadline, f"the server still lists kernels after {timeout:.0f} s: {kernels}"
        for k in kernels or []:
            req = urllib.request.Request(f"{api}/kernels/{k['id']}?token={token}", method="DELETE")
            try:
                urllib.request.urlopen(req, timeout=10)  # noqa: S310 - loopback only
            except urllib.error.HTTPError as exc:
                if exc.code not in (404, 500):
                    raise
        time.sleep(0.5)


def kernels_idle(api: str, token: str) -> bool:
    """True when a kernel exists and all are idle. A failed request (jupyter_server answers
    500 for a moment while a kernel is being started on a loaded machine) counts as "not yet"."""
    try:
        kernels = _get(f"{api}/kernels?token={token}")
    except OSError:  # urllib's HTTPError and URLError are OSErrors
        return False
    return bool(kernels) and all(k.get("execution_state") == "idle" for k in kernels)



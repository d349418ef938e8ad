"""`make test` runs every test file and every notebook: no stage of it leaves one out.

The stages of `make test` (the main suite, the deployments, the live notebooks, ROS 1, ...) are
separate pytest runs with their own paths and ``--ignore``\\ s. Moving a directory out of the main
suite into a stage of its own is the kind of change that silently drops tests, so this reads the
commands ``make -n test`` would run and checks that each test module and each notebook is under the
paths of at least one of them, and not ignored there.
"""

from __future__ import annotations

import shlex
import shutil
import subprocess

import pytest

from .conftest import REPO_ROOT


def _pytest_runs() -> list[tuple[list[str], list[str]]]:
    """``(paths, ignored)`` of every pytest run ``make test`` would start."""
    made = subprocess.run(["make", "-n", "--no-print-directory", "test"], cwd=REPO_ROOT,
                          capture_output=True, text=True, check=True, timeout=60)
    runs = []
    for line in made.stdout.replace("\\\n", " ").splitlines():  # continued lines joined
        for part in line.split(";"):
            if "-m pytest" not in part:
                continue
            words = shlex.split(part.split("-m pytest", 1)[1])
            ignored = [w.split("=", 1)[1] for w in words if w.startswith("--ignore=")]
            paths = [w for w in words if not w.startswith("-") and (REPO_ROOT / w.split("::")[0]).exists()]
            runs.append((paths, ignored))
    return runs


def _under(path: str, folder: str) -> bool:
    return path == folder or path.startswith(folder.rstrip("/") + "/")


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_every_test_module_and_notebook_is_run_by_a_stage_of_make_test():
    runs = _pytest_runs()
    assert len(runs) >= 4, f"make -n test should show its pytest stages: {runs}"
    files = sorted(str(p.relative_to(REPO_ROOT)) for p in REPO_ROOT.glob("tests/**/test_*.py")
                   if ".venv" not in p.parts)
    files += sorted(str(p.relative_to(REPO_ROOT)) for p in REPO_ROOT.glob("notebooks/*.ipynb"))
    assert any(f.startswith("tests/deploy/") for f in files), "the deployments' tests should be found"
    missed = [f for f in files if not any(
        any(_under(f, p) for p in paths) and not any(_under(f, i) for i in ignored)
        for paths, ignored in runs)]
    assert not missed, f"no stage of `make test` runs: {missed}"

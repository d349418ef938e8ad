"""The student release runs on Binder: repo2docker accepts its ``binder/`` folder, and an
environment built from those files alone runs the notebooks.

repo2docker's ``--no-build`` writes the Dockerfile without a Docker daemon. The test then does
what that Dockerfile's steps do, in a fresh venv instead of the image's Python:
``pip install -r binder/requirements.txt`` from the release's root (the Dockerfile's working
directory), then ``binder/postBuild`` with that venv first on PATH, and runs the release's
notebooks 00-05 under nbval in it (headless: the kernels inherit ``PYTEST_CURRENT_TEST``).
Nothing of this repository's venv is on that venv's path; the pip cache (the default one) keeps
the install from downloading twice. Phase times are printed (``-s`` shows them).

The files live in this repository under ``student/binder/`` (student-only files); the release
puts them at ``binder/``. A release built before that overlay existed gets them copied in here.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
import venv
from pathlib import Path

import pytest

from practica.course.release import build_release

from ..conftest import REPO_ROOT

pytestmark = [pytest.mark.slow, pytest.mark.timeout(2400)]

if not (REPO_ROOT / "practica_instructor").is_dir():
    pytest.skip("builds a release: needs the repository a release is built from", allow_module_level=True)

BINDER_SOURCE = REPO_ROOT / "student" / "binder"
REPO2DOCKER = Path(sys.executable).with_name("repo2docker")


def _clean_env(path_first: Path | None = None) -> dict[str, str]:
    """This process's environment without what would point a child at this repository's venv."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("VIRTUAL_ENV", "PYTHONPATH", "PYTHONHOME", "PIP_NO_CACHE_DIR")
           and not k.startswith("PRACTICA_")}
    if path_first is not None:
        env["PATH"] = f"{path_first}{os.pathsep}{env.get('PATH', '')}"
    return env


def _run(cmd: list, *, cwd: Path, env: dict[str, str], timeout: float) -> subprocess.CompletedProcess:
    r = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"{' '.join(map(str, cmd))} exited {r.returncode}:\n{r.stdout[-4000:]}\n{r.stderr[-4000:]}"
    return r


@pytest.fixture(scope="module")
def release(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("binder") / "release"
    build_release(out, hints="full")
    if not (out / "binder").is_dir():  # before the release's overlay of student/ files existed
        shutil.copytree(BINDER_SOURCE, out / "binder")
    return out


def test_repo2docker_writes_a_dockerfile_from_the_binder_folder(release, tmp_path):
    assert REPO2DOCKER.exists(), "repo2docker is in the test extra: pip install -e '.[test]'"
    # cwd outside this repository: repo2docker reads a repo2docker_config file from its cwd
    r = _run([REPO2DOCKER, "--no-build", "--debug", "--user-id", "1000", "--user-name", "jovyan", release],
             cwd=tmp_path, env=_clean_env(), timeout=300)
    out = r.stdout + r.stderr
    assert "FROM " in out, out[-2000:]
    runtime = (release / "binder" / "runtime.txt").read_text().strip()  # python-3.11
    assert f"python={runtime.split('-', 1)[1]}" in out, "the Python of binder/runtime.txt"
    install = out.index('pip install --no-cache-dir -r "binder/requirements.txt"')
    copy_repo = re.search(r"COPY [^\n]*\bsrc/ \$\{REPO_DIR\}/", out).start()
    assert copy_repo < install, "-e . needs the whole repository copied in before pip runs"
    assert out.index("RUN ./binder/postBuild") > install
    assert "environment.yml" not in out, "no conda environment of our own to solve"


def test_a_venv_built_from_the_binder_files_alone_runs_the_notebooks(release, tmp_path):
    times: dict[str, float] = {}
    clock = time.monotonic()
    py_env = tmp_path / "binder-venv"
    venv.EnvBuilder(with_pip=True).create(py_env)
    bin_dir = py_env / "bin"
    env = _clean_env(bin_dir)
    # the Dockerfile's assemble step: from the repository's root (its WORKDIR)
    _run([bin_dir / "python", "-m", "pip", "install", "-q", "-r", "binder/requirements.txt"],
         cwd=release, env=env, timeout=1800)
    times["pip install -r binder/requirements.txt"] = time.monotonic() - clock
    clock = time.monotonic()
    postbuild = release / "binder" / "postBuild"
    postbuild.chmod(0o755)  # as the Dockerfile does
    r = _run([postbuild], cwd=release, env=env, timeout=900)
    times["binder/postBuild"] = time.monotonic() - clock

    # what postBuild left: JupyterLab saves widget state; the numba kernels are compiled
    settings = json.loads((py_env / "share/jupyter/lab/settings/overrides.json").read_text())
    assert settings["@jupyter-widgets/jupyterlab-manager:plugin"]["saveState"] is True
    assert "simulator kernels compiled" in r.stdout + r.stderr
    assert list((release / "practica").rglob("__pycache__/*.nbi")), "numba's cache beside the release's sources"
    probe = _run([bin_dir / "python", "-c", "import practica, ipykernel, jupyterlab; "
                  "print(practica.__file__, ipykernel.__version__)"], cwd=tmp_path, env=env, timeout=120)
    where, kernel_version = probe.stdout.split()
    assert Path(where).resolve().is_relative_to(release.resolve()), f"practica from the release, not {where}"
    assert int(kernel_version.split(".")[0]) >= 7, "the lab extra's ipykernel (kernel subshells)"

    # the notebooks under nbval, with that venv's kernel (the test tools are the only addition)
    clock = time.monotonic()
    _run([bin_dir / "python", "-m", "pip", "install", "-q", "pytest", "nbval"], cwd=tmp_path, env=env, timeout=600)
    notebooks = sorted(p.relative_to(release).as_posix() for p in (release / "notebooks").glob("0[0-5]_*.ipynb"))
    assert len(notebooks) == 6, notebooks
    r = _run([bin_dir / "python", "-m", "pytest", "-q", "-p", "no:cacheprovider", "--nbval-lax",
              "--nbval-current-env", *notebooks], cwd=release, env=env, timeout=1800)
    times["notebooks 00-05 under nbval"] = time.monotonic() - clock
    summary = r.stdout.strip().splitlines()[-1]
    assert re.search(r"\d+ passed", summary) and "failed" not in summary and "error" not in summary, r.stdout[-3000:]
    print("\n" + "\n".join(f"binder: {what}: {s:.0f} s" for what, s in times.items()) + f"\nbinder: {summary}")

"""The pure parts of the class's JupyterHub set-up (deploy/jupyterhub/): the roster's rules, the
copy of the student files that never replaces a student's work, the master copy made from a
release, and the check that the students' Python can be run by them. The hub itself, with real
users, a real proxy and a browser, is tests/deploy/test_jupyterhub.py."""

from __future__ import annotations

import importlib.util
import os
import sys
import time
from pathlib import Path

import pytest

from .conftest import REPO_ROOT

DEPLOY = REPO_ROOT / "deploy" / "jupyterhub"
if not DEPLOY.is_dir():  # a tree without the course's deployment files (the student release)
    pytest.skip("no deploy/jupyterhub/ here", allow_module_level=True)


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"deploy_hub_{name}", DEPLOY / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses and friends look their module up
    spec.loader.exec_module(module)
    return module


setup_hub = _load("setup_hub")
start = _load("start_student_server")


def test_the_roster_gives_login_names(tmp_path):
    roster = tmp_path / "roster.csv"
    roster.write_text('id,name,email\ns12345,"Lovelace, Ada",ada@example.org\nghopper,Grace Hopper,\n\n')
    rows = setup_hub.read_roster(roster)
    assert [r["id"] for r in rows] == ["s12345", "ghopper"]
    assert rows[0]["name"] == "Lovelace, Ada"


@pytest.mark.parametrize(("text", "says"), [
    ("id,name,email\n12345,A,a@x\n", "a student number needs a letter first"),
    ("id,name,email\nAda,A,a@x\n", "not a login name"),
    ("id,name,email\nada,A,a@x\nada,B,b@x\n", "listed twice"),
    ("name,email\nAda,a@x\n", "must name the columns id,name,email"),
    ("id,name,email\n", "no student"),
])
def test_a_bad_roster_is_refused_with_what_to_fix(tmp_path, text, says):
    roster = tmp_path / "roster.csv"
    roster.write_text(text)
    with pytest.raises(setup_hub.SetupError, match=says):
        setup_hub.read_roster(roster)


def test_copy_missing_never_replaces_a_students_work(tmp_path):
    master, home = tmp_path / "master", tmp_path / "home" / "practica"
    for rel, text in {"notebooks/00.ipynb": "fresh 00", "notebooks/02.ipynb": "fresh 02",
                      "assignments/a2/answers.md": "template", "pyproject.toml": "[project]",
                      "notebooks/.src/00.py": "source", "outputs/.keep": ""}.items():
        (master / rel).parent.mkdir(parents=True, exist_ok=True)
        (master / rel).write_text(text)
    (home / "assignments" / "a2").mkdir(parents=True)
    (home / "assignments" / "a2" / "answers.md").write_text("my answers")    # the student's work
    (home / "notebooks").mkdir()
    (home / "notebooks" / "02.ipynb").symlink_to(tmp_path / "elsewhere")     # a dangling link
    (home / "outputs").write_text("a file where a folder was")

    copied = start.copy_missing(master, home)

    assert sorted(copied) == ["notebooks/00.ipynb", "pyproject.toml"]
    assert (home / "assignments" / "a2" / "answers.md").read_text() == "my answers"
    assert (home / "notebooks" / "02.ipynb").is_symlink() and not (tmp_path / "elsewhere").exists()
    assert not (home / "notebooks" / ".src").exists()
    assert (home / "outputs").read_text() == "a file where a folder was"
    (home / "notebooks" / "00.ipynb").unlink()  # deleted by the student: back, fresh, at the next start
    assert start.copy_missing(master, home) == ["notebooks/00.ipynb"]
    assert (home / "notebooks" / "00.ipynb").read_text() == "fresh 00"


def test_the_master_copy_is_the_students_part_of_a_release(tmp_path):
    release = tmp_path / "release"
    for rel in ("notebooks/00.ipynb", "notebooks/.src/00.py", "assignments/README.md",
                "practica/__init__.py", "pyproject.toml", "README.md", "Makefile"):
        (release / rel).parent.mkdir(parents=True, exist_ok=True)
        (release / rel).write_text(rel)
    dest = tmp_path / "student-files"
    if os.geteuid() != 0:  # read_only() hands every file to root
        pytest.skip("the master copy is owned by root: run as root")
    setup_hub.student_files(release, dest)
    found = sorted(p.relative_to(dest).as_posix() for p in dest.rglob("*"))
    assert found == ["README.md", "assignments", "assignments/README.md", "notebooks",
                     "notebooks/00.ipynb", "outputs", "pyproject.toml"]
    assert all(not p.stat().st_mode & 0o022 for p in dest.rglob("*")), "writable by others"
    with pytest.raises(setup_hub.SetupError, match="is it a folder `practica release` wrote"):
        setup_hub.student_files(tmp_path / "not-a-release", tmp_path / "x")


def test_a_python_under_a_private_folder_is_not_for_the_students(tmp_path):
    private = tmp_path / "private"
    (private / "bin").mkdir(parents=True)
    python = private / "bin" / "python3"
    python.write_text("#!/bin/sh\n")
    python.chmod(0o755)
    private.chmod(0o700)
    try:
        assert not setup_hub.runnable_by_all(python)
    finally:
        private.chmod(0o755)
    tmp_path.chmod(0o755)
    assert setup_hub.runnable_by_all(python) == all(
        os.stat(d).st_mode & 0o001 for d in python.resolve().parents)


def test_env_settings_are_key_value(tmp_path):
    assert setup_hub.parse_env(["PRACTICA_LIVE=0", "A=b=c"]) == {"PRACTICA_LIVE": "0", "A": "b=c"}
    with pytest.raises(setup_hub.SetupError, match="KEY=VALUE"):
        setup_hub.parse_env(["PRACTICA_LIVE"])


def test_the_numba_cache_is_seeded_where_numba_looks(tmp_path, monkeypatch):
    """The compiled kernels beside a package's modules land in the student's user-wide numba
    cache, in the folder numba's own locator picks for those modules; a newer master replaces
    an older copy, nothing else is copied twice."""
    caching = pytest.importorskip("numba.core.caching")
    package = tmp_path / "site" / "seedpkg"
    (package / "__pycache__").mkdir(parents=True)
    (package / "__init__.py").write_text("def kernel(x):\n    return x\n")
    for name in ("seedpkg.kernel-1.py311.nbi", "seedpkg.kernel-1.py311.1.nbc"):
        (package / "__pycache__" / name).write_bytes(b"compiled")
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))

    assert start.seed_numba_cache("seedpkg") == 2
    import seedpkg
    where = Path(caching.UserWideCacheLocator(seedpkg.kernel, seedpkg.__file__).get_cache_path())
    assert sorted(p.name for p in where.iterdir()) == ["seedpkg.kernel-1.py311.1.nbc", "seedpkg.kernel-1.py311.nbi"]
    assert start.seed_numba_cache("seedpkg") == 0
    index = package / "__pycache__" / "seedpkg.kernel-1.py311.nbi"
    index.write_bytes(b"compiled again")
    os.utime(index, (time.time() + 60, time.time() + 60))
    assert start.seed_numba_cache("seedpkg") == 1
    assert (where / index.name).read_bytes() == b"compiled again"

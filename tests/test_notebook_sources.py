"""The committed notebooks are exactly what their jupytext sources (notebooks/.src/*.py) generate.

A notebook edited in JupyterLab and committed without its source (or a source edited without
`make notebooks`) fails here, naming the file, so the two can never drift.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import REPO_ROOT


def _builder():
    spec = importlib.util.spec_from_file_location("build_notebooks", REPO_ROOT / "scripts/build_notebooks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


build = _builder()
SOURCES = build.sources()


def test_every_notebook_has_a_source_and_every_source_a_notebook():
    notebooks = sorted(p.stem for p in (REPO_ROOT / "notebooks").glob("*.ipynb"))
    assert notebooks, "no notebooks found"
    assert notebooks == [s.stem for s in SOURCES]


@pytest.mark.parametrize("source", SOURCES, ids=lambda s: s.stem)
def test_committed_notebook_matches_its_source(source: Path):
    committed = build.notebook_path(source).read_text(encoding="utf-8")
    assert committed == build.render(source), (
        f"{build.notebook_path(source).name} differs from notebooks/.src/{source.name}: edit the "
        "source, then run `make notebooks` (never edit the .ipynb by hand)")


def test_an_edited_source_is_detected(tmp_path: Path):
    """The comparison above can fail: one changed character in a cell changes the rendering."""
    source = SOURCES[0]
    edited = tmp_path / source.name
    edited.write_text(source.read_text(encoding="utf-8").replace("import", "import ", 1),
                      encoding="utf-8")
    assert build.render(edited) != build.notebook_path(source).read_text(encoding="utf-8")


@pytest.mark.parametrize("source", SOURCES, ids=lambda s: s.stem)
def test_rendering_is_stable_stripped_and_ids_name_the_cell(source: Path):
    first, second = build.render(source), build.render(source)
    assert first == second
    nb = json.loads(first)
    prefix = source.stem[:2]
    assert [c["id"] for c in nb["cells"]] == [f"{prefix}-{i:02d}" for i in range(len(nb["cells"]))]
    for cell in nb["cells"]:
        if cell["cell_type"] == "code":
            assert cell["outputs"] == [] and cell["execution_count"] is None
        assert set(cell["metadata"]) <= {"tags"}


def test_check_mode_reports_a_stale_notebook(tmp_path: Path, monkeypatch):
    """`scripts/build_notebooks.py --check` (what a reviewer runs) exits 1 naming a stale notebook."""
    src_dir, nb_dir = tmp_path / "notebooks" / ".src", tmp_path / "notebooks"
    src_dir.mkdir(parents=True)
    source = SOURCES[0]
    (src_dir / source.name).write_text(source.read_text(encoding="utf-8"), encoding="utf-8")
    (nb_dir / f"{source.stem}.ipynb").write_text(build.notebook_path(source).read_text(encoding="utf-8")
                                                 .replace("import", "import  ", 1), encoding="utf-8")
    monkeypatch.setattr(build, "ROOT", tmp_path)
    monkeypatch.setattr(build, "NOTEBOOKS", nb_dir)
    monkeypatch.setattr(build, "SOURCES", src_dir)
    assert build.main(["--check"]) == 1
    assert build.main([]) == 0          # regenerate
    assert build.main(["--check"]) == 0


def test_ruff_is_clean_over_the_notebook_sources():
    """The notebooks' code is linted like the package (pyproject's ruff config)."""
    done = subprocess.run([sys.executable, "-m", "ruff", "check", "notebooks/.src"], cwd=REPO_ROOT,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr

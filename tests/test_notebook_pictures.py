"""Every widget leaves a picture: executed notebooks keep plain image/png outputs where the live
view, the teleop panel, the goal picker and the force view are, in both display modes.

- watched (``PRACTICA_LIVE=1``, as in JupyterLab): widgets are displayed *and* each view's cell
  holds an image/png output, so the saved notebook still shows the picture when the widget models
  are gone (save and reopen, nbconvert's HTML export, GitHub);
- headless (nbval/CI, the default under pytest): no widget views at all, only pictures.

The notebooks run for real with nbclient (the engine of ``jupyter nbconvert --execute``);
``PRACTICA_SPEED=max`` keeps the watched run unpaced.
"""

from __future__ import annotations

import re

import pytest

from .conftest import REPO_ROOT

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

WIDGET = "application/vnd.jupyter.widget-view+json"
#: cells that show a view: LiveView/Teleop ``.show()``, a GoalPicker as the cell's value,
#: ForceView ``.show(speed=...)``
VIEW_CELL = re.compile(r"\b(view|teleop|live_view)\.show\(|^picker\s*$", re.M)

pytestmark = pytest.mark.slow


def _execute(name: str) -> nbformat.NotebookNode:
    """Run a notebook with the reference solution (so 03's runs happen, as for a finished student)."""
    nb = nbformat.read(REPO_ROOT / "notebooks" / name, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(REPO_ROOT / "notebooks")}})
    client.execute()
    return nb


def _mimes(cell) -> list[set[str]]:
    return [set(o.get("data", {})) for o in cell.get("outputs", []) if o.get("output_type") in
            ("display_data", "execute_result")]


def _view_cells(nb) -> list:
    cells = [c for c in nb.cells if c.cell_type == "code" and VIEW_CELL.search(c.source)]
    assert cells, "no view cells found: did the notebook change?"
    return cells


@pytest.mark.parametrize("name", ["02_manual_control.ipynb", "03_potential_fields.ipynb"])
def test_watched_notebook_keeps_a_picture_next_to_every_widget(name, monkeypatch):
    monkeypatch.setenv("PRACTICA_LIVE", "1")
    monkeypatch.setenv("PRACTICA_SPEED", "max")
    monkeypatch.setenv("PRACTICA_USE_REFERENCE", "1")
    nb = _execute(name)
    widget_cells = 0
    for cell in _view_cells(nb):
        mimes = _mimes(cell)
        assert any("image/png" in m and WIDGET not in m for m in mimes), (
            f"{name}: no plain picture in {cell.source[:80]!r}: {mimes}")
        widget_cells += any(WIDGET in m for m in mimes)
    assert widget_cells >= 1, "watched mode should also show the interactive widgets"
    html = _html(nb)
    assert html.count("data:image/png") >= len(_view_cells(nb))


@pytest.mark.parametrize("name", ["02_manual_control.ipynb", "03_potential_fields.ipynb"])
def test_headless_notebook_shows_pictures_and_no_widgets(name, monkeypatch):
    monkeypatch.delenv("PRACTICA_LIVE", raising=False)   # pytest's env marks the kernel headless
    monkeypatch.setenv("PRACTICA_USE_REFERENCE", "1")
    nb = _execute(name)
    for cell in _view_cells(nb):
        assert any("image/png" in m for m in _mimes(cell)), cell.source[:80]
    assert not any(WIDGET in m for c in nb.cells if c.cell_type == "code" for m in _mimes(c))


def _html(nb) -> str:
    from nbconvert import HTMLExporter

    body, _ = HTMLExporter().from_notebook_node(nb)
    return body

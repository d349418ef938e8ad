"""How a run's end is told when the kernel is interrupted and then restarted.

jupyter_client (and JupyterLab through jupyter_server) restarts a busy kernel by interrupting it
first and then sending the shutdown request; the kernel may end the cell on the interrupt before
its control thread hears of the restart. The real-kernel test (tests/test_viz_kernel_controls.py)
meets that race now and then; these tests take both orders on purpose.
"""

from __future__ import annotations

from types import SimpleNamespace

from practica.viz import runs


class View:
    """A run shown in the notebook, as practica.viz.runs sees one (its Interruptible protocol)."""

    def __init__(self, cell: int) -> None:
        self.cell = cell
        self.marks: list[str] = []

    @property
    def active(self) -> bool:
        return not self.marks

    def mark_interrupted(self, why: str) -> None:
        self.marks.append(why)


def _track(view: View) -> View:
    with runs._lock:
        runs._views.add(view)
    return view


def _interrupt(cell: int) -> None:
    runs._after_cell(SimpleNamespace(error_in_exec=KeyboardInterrupt(), error_before_exec=None,
                                     execution_count=cell))


def test_a_restart_whose_interrupt_ended_the_cell_first_still_says_restarted():
    view = _track(View(cell=7))
    _interrupt(7)                      # the interrupt jupyter_client sends first ends the drive's cell
    runs.kernel_going_away(restart=True)  # then the control thread hears of the restart
    assert view.marks == ["you interrupted the kernel", "the kernel was restarted"]


def test_a_restart_heard_first_is_told_once():
    view = _track(View(cell=8))
    runs.kernel_going_away(restart=True)
    _interrupt(8)                      # the cell ends afterwards: the view is no longer running
    assert view.marks == ["the kernel was restarted"]


def test_an_interrupt_long_before_a_restart_stays_an_interrupt(monkeypatch):
    view = _track(View(cell=9))
    _interrupt(9)
    later = runs.time.monotonic() + runs.INTERRUPT_BEFORE_SHUTDOWN_S + 60
    monkeypatch.setattr(runs.time, "monotonic", lambda: later)
    runs.kernel_going_away(restart=True)
    assert view.marks == ["you interrupted the kernel"]

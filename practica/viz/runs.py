"""How a run shown in a notebook ends: finished, stopped, or cut short (and then it says so).

A live view's last frame stays in the notebook. When the run behind it did not finish (the cell
raised, the student pressed *Interrupt*, or the kernel was restarted or shut down) that frame
must not look like a finished run, and the widgets of a dead kernel must not silently swallow
clicks. This module keeps a registry of what practica is showing in this kernel and two hooks:

- after every cell (IPython's ``post_run_cell`` event): if the cell ended with an exception or
  an interrupt, every view shown *by that cell* that is still running marks its last frame
  "interrupted at t = ... s" and stops animating;
- on a kernel shutdown or restart (the kernel's ``shutdown_request`` handler, which ipykernel runs
  on its control thread while the main thread may still be busy with a run): every running view
  marks its frame "interrupted at t = ... s (kernel restarted)", and every practica widget is
  replaced by a note saying the kernel is gone and which cell to run again. These updates are
  sent before the kernel exits: a front end that still listens (a shutdown, ``jupyter_client``)
  shows them. JupyterLab's *Restart Kernel* no longer listens by then, so for a restart the page
  shows the same marks by itself (see :mod:`practica.viz.live`, "A restart mid-run").

A kernel killed outright (a crash, ``kill -9``) cannot say anything; nothing here pretends to.
"""

from __future__ import annotations

import inspect
import logging
import threading
import time
import weakref
from collections.abc import Callable
from typing import Any, Protocol

log = logging.getLogger("practica.viz.runs")


class Interruptible(Protocol):
    """A view whose run can be cut short (LiveView, ForceView)."""

    cell: int | None

    @property
    def active(self) -> bool: ...

    def mark_interrupted(self, why: str) -> None: ...


_lock = threading.Lock()
_views: weakref.WeakSet = weakref.WeakSet()
_widgets: list[tuple[weakref.ref, Any, str]] = []  # (owner, display handle, what to run again)
_installed: set[int] = set()
#: jupyter_client's restart and shutdown (JupyterLab's too, through jupyter_server) first interrupt
#: a busy kernel, so that its cell can end, and only then send the shutdown request. Which of the
#: two the kernel handles first is a race: a view an interrupt cut short this many seconds or less
#: before the shutdown request was cut short by the restart, and says so.
INTERRUPT_BEFORE_SHUTDOWN_S = 2.0
_interrupted: list[tuple[float, weakref.ref]] = []  # (monotonic time, view) marked by an interrupt


def _shell() -> Any:
    try:
        from IPython import get_ipython
    except ImportError:
        return None
    shell = get_ipython()
    return shell if shell is not None and getattr(shell, "kernel", None) is not None else None


def current_cell() -> int | None:
    """The execution count of the cell running now (None outside a kernel)."""
    shell = _shell()
    return getattr(shell, "execution_count", None) if shell is not None else None


def track(view: Interruptible) -> None:
    """Watch ``view``: mark it when its cell fails or the kernel goes away."""
    _install()
    with _lock:
        _views.add(view)


def track_widget(owner: Any, handle: Any, rerun: str = "run this cell again") -> None:
    """Replace the widget displayed through ``handle`` by a note when the kernel goes away."""
    if handle is None:
        return
    _install()
    with _lock:
        _widgets.append((weakref.ref(owner), handle, rerun))


def forget_widget(handle: Any) -> None:
    with _lock:
        _widgets[:] = [w for w in _widgets if w[1] is not handle]


def _recently_interrupted() -> list[tuple[float, Any]]:
    """The views an interrupt cut short at most INTERRUPT_BEFORE_SHUTDOWN_S ago, still alive
    (with the time of the interrupt; call with ``_lock`` held)."""
    now = time.monotonic()
    return [(t, v) for t, r in _interrupted if now - t <= INTERRUPT_BEFORE_SHUTDOWN_S and (v := r()) is not None]


def _after_cell(result: Any) -> None:
    failed = getattr(result, "error_in_exec", None) or getattr(result, "error_before_exec", None)
    if failed is None:
        return
    count = getattr(result, "execution_count", None)
    kind = type(failed).__name__
    why = "you interrupted the kernel" if isinstance(failed, KeyboardInterrupt) else f"the cell raised {kind}"
    with _lock:
        views = [v for v in _views if v.active and v.cell == count]
        if isinstance(failed, KeyboardInterrupt):
            _interrupted[:] = [(t, weakref.ref(v)) for t, v in _recently_interrupted()]
            _interrupted.extend((time.monotonic(), weakref.ref(v)) for v in views)
    for v in views:
        try:
            v.mark_interrupted(why)
        except Exception as exc:  # noqa: BLE001 - never let a note break the kernel
            log.warning("could not mark an interrupted view: %s", exc)


def kernel_going_away(restart: bool) -> None:
    """Mark every running view and replace every widget: the kernel is shutting down."""
    why = "the kernel was restarted" if restart else "the kernel was shut down"
    with _lock:
        views = [v for v in _views if v.active]
        # the interrupt a restart sends first may have ended the cell already: that view too
        views += [v for _, v in _recently_interrupted() if v not in views]
        _interrupted.clear()
        widgets = list(_widgets)
        _widgets.clear()
    for v in views:
        try:
            v.mark_interrupted(why)
        except Exception as exc:  # noqa: BLE001
            log.warning("could not mark an interrupted view: %s", exc)
    from IPython.display import HTML

    for owner, handle, rerun in widgets:
        if owner() is None:
            continue
        try:
            handle.update(HTML(
                f"<div class='practica-kernel-gone' style='color:#8250df'><b>{why}</b>: these controls "
                f"no longer reach it. {rerun.capitalize()} (after the setup cell) to get them back.</div>"))
        except Exception as exc:  # noqa: BLE001
            log.warning("could not replace a widget: %s", exc)


def _wrap_shutdown(kernel: Any) -> None:
    handlers = getattr(kernel, "control_handlers", None)
    if not isinstance(handlers, dict) or "shutdown_request" not in handlers:
        return
    original: Callable = handlers["shutdown_request"]
    if getattr(original, "_practica", False):
        return

    def notify(parent: Any) -> None:
        try:
            restart = bool(parent.get("content", {}).get("restart"))
        except AttributeError:
            restart = False
        try:
            kernel_going_away(restart)
        except Exception as exc:  # noqa: BLE001 - the shutdown must go on whatever happens here
            log.warning("practica: could not mark runs at shutdown: %s", exc)

    if inspect.iscoroutinefunction(original):
        async def shutdown_request(stream, ident, parent):
            notify(parent)
            return await original(stream, ident, parent)
    else:
        def shutdown_request(stream, ident, parent):
            notify(parent)
            return original(stream, ident, parent)

    shutdown_request._practica = True
    handlers["shutdown_request"] = shutdown_request


def _install() -> None:
    shell = _shell()
    if shell is None:
        return
    with _lock:
        if id(shell) in _installed:
            return
        _installed.add(id(shell))
    shell.events.register("post_run_cell", _after_cell)
    _wrap_shutdown(shell.kernel)


__all__ = ["Interruptible", "current_cell", "forget_widget", "kernel_going_away", "track", "track_widget"]

"""``node.get_logger()``: rclpy's logger methods on top of Python's logging.

Messages print like ROS 2 does (``[INFO] [1700000000.123] [node]: text``) with the backend's
clock, and go to the ``practica.node.<name>`` logger so tests and the grader can capture them.

In a notebook (an IPython kernel) DEBUG and INFO go to stdout and WARN, ERROR and FATAL to stderr,
so INFO lines render as normal output and only warnings and errors get JupyterLab's red stderr
background. Everywhere else (scripts, ``practica ... --json``, the grader's child processes) every
level goes to stderr, as rclpy's console output does, and stdout stays free for program output.
"""

from __future__ import annotations

import logging as _logging
import sys
from collections.abc import Callable

_ROOT = _logging.getLogger("practica.node")


class _RosFormatter(_logging.Formatter):
    def format(self, record: _logging.LogRecord) -> str:
        stamp = getattr(record, "ros_time", record.created)
        name = getattr(record, "ros_node", record.name)
        level = {"WARNING": "WARN", "CRITICAL": "FATAL"}.get(record.levelname, record.levelname)
        return f"[{level}] [{stamp:.3f}] [{name}]: {record.getMessage()}"


def _in_notebook_kernel() -> bool:
    ipython = sys.modules.get("IPython")
    if ipython is None:
        return False
    shell = ipython.get_ipython()
    return shell is not None and getattr(shell, "kernel", None) is not None


class _CurrentStreamHandler(_logging.StreamHandler):
    """Writes to whatever ``sys.stdout``/``sys.stderr`` is *now* (Jupyter and pytest replace
    them after import), for records in ``[low, high)`` levels. ``notebook_stdout``: this
    handler's records go to stdout inside a notebook kernel, to stderr elsewhere."""

    def __init__(self, low: int, high: int, *, notebook_stdout: bool):
        super().__init__()
        self._notebook_stdout = notebook_stdout
        self.addFilter(lambda record: low <= record.levelno < high)

    @property
    def stream(self):  # type: ignore[override]
        if self._notebook_stdout and _in_notebook_kernel():
            return sys.stdout
        return sys.stderr

    @stream.setter
    def stream(self, _value) -> None:
        pass

    def emit(self, record: _logging.LogRecord) -> None:
        if not getattr(record, "ros_forwarded", False):  # rcutils printed it already
            super().emit(record)


def _ensure_handler() -> None:
    if not _ROOT.handlers:
        for handler in (_CurrentStreamHandler(0, _logging.WARNING, notebook_stdout=True),
                        _CurrentStreamHandler(_logging.WARNING, _logging.CRITICAL + 100,
                                              notebook_stdout=False)):
            handler.setFormatter(_RosFormatter())
            _ROOT.addHandler(handler)
        _ROOT.setLevel(_logging.INFO)
        _ROOT.propagate = False


class NodeLogger:
    """debug/info/warn/error/fatal with rclpy's ``once`` and ``throttle_duration_sec`` options."""

    def __init__(self, name: str, now_sec: Callable[[], float],
                 forward: Callable[[int, str], None] | None = None):
        _ensure_handler()
        self.name = name
        self._forward = forward  # ROS 2: rcutils (console and /rosout)
        self._logger = _ROOT.getChild(name.strip("/").replace("/", ".") or "root")
        self._now_sec = now_sec
        self._once: set[str] = set()
        self._last: dict[str, float] = {}

    def _log(self, level: int, msg: str, once: bool = False, throttle_duration_sec: float | None = None,
             skip_first: bool = False) -> bool:
        key = f"{level}:{msg}"
        now = self._now_sec()
        if once:
            if key in self._once:
                return False
            self._once.add(key)
        if throttle_duration_sec is not None:
            last = self._last.get(key)
            if last is None and skip_first:
                self._last[key] = now
                return False
            if last is not None and now - last < throttle_duration_sec:
                return False
            self._last[key] = now
        forwarded = False
        if self._forward is not None and self._logger.isEnabledFor(level):
            self._forward(level, msg)
            forwarded = True
        self._logger.log(level, msg, extra={"ros_time": now, "ros_node": self.name,
                                            "ros_forwarded": forwarded})
        return True

    def debug(self, msg: str, **kw) -> bool:
        return self._log(_logging.DEBUG, msg, **kw)

    def info(self, msg: str, **kw) -> bool:
        return self._log(_logging.INFO, msg, **kw)

    def warn(self, msg: str, **kw) -> bool:
        return self._log(_logging.WARNING, msg, **kw)

    warning = warn

    def error(self, msg: str, **kw) -> bool:
        return self._log(_logging.ERROR, msg, **kw)

    def fatal(self, msg: str, **kw) -> bool:
        return self._log(_logging.CRITICAL, msg, **kw)

    def set_level(self, level: int) -> None:
        self._logger.setLevel(level)

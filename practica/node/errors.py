"""Errors the node layer raises, each saying what to do about it."""

from __future__ import annotations


class CallbackError(RuntimeError):
    """A user callback raised. The graph is intact: fix the callback and spin again.

    ``__cause__`` is the original exception, so its traceback points at the student's line.
    """

    def __init__(self, where: str, exc: BaseException):
        self.where = where
        self.original = exc
        super().__init__(f"{where} raised {type(exc).__name__}: {exc}")


class BackendUnavailableError(RuntimeError):
    """The requested backend's libraries are not installed (the message says how to get them)."""


class ShutdownError(RuntimeError):
    """The context was shut down; connect again."""

"""Errors the node layer raises, each saying what to do about it."""

from __future__ import annotations

import logging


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


class CallbackFailures:
    """What every backend does with an exception from a user callback.

    In the foreground (a cell calling ``spin_until``) it is raised as a :class:`CallbackError`,
    so the student sees their traceback; on the background spinner it is logged once per
    callback and kept in :attr:`errors` (bounded), and spinning goes on, so one bad callback
    never stops a live view.
    """

    def __init__(self, logger: logging.Logger, *, what_goes_on: str = "spinning goes on", limit: int = 100):
        self.errors: list[CallbackError] = []
        self._logger = logger
        self._what_goes_on = what_goes_on
        self._limit = limit
        self._reported: set[int] = set()

    def first_time(self, key: int) -> bool:
        """True once per ``key`` (for other once-only reports)."""
        if key in self._reported:
            return False
        self._reported.add(key)
        return True

    def handle(self, where: str, exc: Exception, key: int, *, background: bool) -> None:
        err = CallbackError(where, exc)
        err.__cause__ = exc
        if not background:
            raise err from exc
        if len(self.errors) < self._limit:
            self.errors.append(err)
        if self.first_time(key):
            self._logger.error("%s (reported once; %s)", err, self._what_goes_on, exc_info=exc)

"""Keyword options checked by name: a typo is a ``TypeError`` that lists what is valid.

``practica.connect("sim", worl="mvsim_slam")`` must not quietly return a context without a
simulator; Python's own "unexpected keyword argument" does not say what the right spelling is.
Every function that takes options on a user's behalf (``connect``, ``Context``, the backends,
``SimNode``) checks them here.
"""

from __future__ import annotations

import difflib
import functools
import inspect
from collections.abc import Callable, Iterable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])


def keyword_names(func: Callable[..., Any], *, exclude: Iterable[str] = ()) -> tuple[str, ...]:
    """The names ``func`` accepts as keywords (``self`` and ``*args``/``**kwargs`` left out)."""
    skip = {"self", *exclude}
    return tuple(
        name for name, p in inspect.signature(func).parameters.items()
        if name not in skip and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
    )


def unknown_option_error(where: str, unknown: Iterable[str], valid: Iterable[str]) -> TypeError:
    """A ``TypeError`` naming each unknown option, the closest valid spelling, and every valid one."""
    valid = sorted(set(valid))
    parts = []
    for name in sorted(unknown):
        close = difflib.get_close_matches(name, valid, n=1)
        parts.append(f"{name!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
    return TypeError(f"{where}: unknown option{'s' if len(parts) > 1 else ''} {', '.join(parts)}; "
                     f"valid options: {', '.join(valid) or 'none'}")


def check_options(where: str, given: Iterable[str], valid: Iterable[str]) -> None:
    """Raise :func:`unknown_option_error` if any name in ``given`` is not in ``valid``."""
    valid = set(valid)
    unknown = [name for name in given if name not in valid]
    if unknown:
        raise unknown_option_error(where, unknown, valid)


def strict_options(func: F) -> F:
    """Decorate a function (or ``__init__``) whose keyword typos should list the valid options."""
    valid = keyword_names(func)
    where = func.__qualname__.removesuffix(".__init__") + "()"

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        check_options(where, kwargs, valid)
        return func(*args, **kwargs)

    return wrapper  # type: ignore[return-value]

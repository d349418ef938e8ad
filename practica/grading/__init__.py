"""Grading and submissions: ``practica grade`` and ``practica submit``.

- :mod:`.sandbox`: run untrusted student code in a child process with time and memory limits;
- :mod:`.grader`: the items, their points and feedback (rubric in ``rubric.yaml``);
- :mod:`.submission`: the submission zip and its manifest.

Imports are lazy: ``import practica.grading`` costs nothing until a function is used.
"""

from __future__ import annotations

from typing import Any

__all__ = ["grade", "make_submission", "run_in_sandbox"]


def __getattr__(name: str) -> Any:
    if name == "grade":
        from .grader import grade

        return grade
    if name == "make_submission":
        from .submission import make_submission

        return make_submission
    if name == "run_in_sandbox":
        from .sandbox import run_in_sandbox

        return run_in_sandbox
    raise AttributeError(name)

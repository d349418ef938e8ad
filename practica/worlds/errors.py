"""What is wrong with a world file: the leaf every layer that reads worlds can import.

It imports nothing of practica, so listing or resolving worlds (``practica worlds``) never
loads the simulator (numba, pymunk) just to be able to say a file is bad.
"""

from __future__ import annotations

from pathlib import Path


class WorldFileError(Exception):
    """A world file (or a file it includes or references) that cannot be used.

    Always names the file, the line and the element, so a user can go straight to the problem.
    """

    def __init__(self, file: str | Path, line: int | None, element: str | None, message: str):
        self.file = str(file)
        self.line = line
        self.element = element
        self.message = message
        where = self.file if line is None else f"{self.file}:{line}"
        what = f" <{element}>" if element else ""
        super().__init__(f"{where}:{what} {message}")


class WorldWarning(UserWarning):
    """Something in a world file that practica ignores or approximates (unsupported element, ...)."""


__all__ = ["WorldFileError", "WorldWarning"]

"""Matplotlib views of worlds, robots, scans and runs (static figures; widgets live elsewhere)."""

from .mapview import draw_run, draw_world, footprint_patch

__all__ = ["draw_run", "draw_world", "footprint_patch"]

from . import hints as _hints  # noqa: E402

_hints.install()  # in a notebook kernel: a NameError says which earlier cell to run

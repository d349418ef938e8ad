"""Matplotlib views of worlds, robots, scans and runs (static figures; widgets live elsewhere)."""

from .mapview import draw_run, draw_world, footprint_patch

__all__ = ["draw_run", "draw_world", "footprint_patch"]

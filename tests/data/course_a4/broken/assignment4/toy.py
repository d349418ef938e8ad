"""A toy Assignment 4 that cannot even be imported: it needs a file its author forgot to hand in."""

from toy_helpers import clamp, create_controller  # noqa: F401

"""A toy Assignment 4 that cannot even be imported."""

def clamp(x, lo, hi:
    return x

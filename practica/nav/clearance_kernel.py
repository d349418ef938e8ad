"""The clearance of a run, compiled: the distance from the robot's chassis to the nearest segment.

Why compiled: :class:`practica.nav.metrics.Obstacles` samples the clearance at 20 Hz in every run
(every scenario a grade drives, every notebook drive, ``practica nav``), on a polygon of a few
vertices against a few to a few thousand segments. As numpy expressions over arrays that small,
the cost was the two dozen array operations per sample, not the arithmetic: it was the largest
CPU cost of a grade in the grader's own process. This kernel does the same arithmetic, in the
same order, as :func:`practica.geometry.polygon_segments_distances` (vertex to segment, segment
end to edge, an end inside the polygon, a proper crossing), so it gives the same numbers, bit for
bit (tests/test_nav_clearance_kernel.py compares them). ``cache=True``: compiled once per checkout.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, fastmath=False)
def _point_segment_distance(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    abx, aby = bx - ax, by - ay
    apx, apy = px - ax, py - ay
    denom = max(abx * abx + aby * aby, 1e-18)
    t = min(max((apx * abx + apy * aby) / denom, 0.0), 1.0)
    return math.hypot(apx - t * abx, apy - t * aby)


@njit(cache=True, fastmath=False)
def _cross(ox: float, oy: float, ax: float, ay: float, bx: float, by: float) -> float:
    return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox)


@njit(cache=True, fastmath=False)
def _inside(px: float, py: float, poly: np.ndarray) -> bool:
    """Even-odd rule, as :func:`practica.geometry.points_in_polygon`."""
    k_count = poly.shape[0]
    odd = False
    for k in range(k_count):
        x0, y0 = poly[k, 0], poly[k, 1]
        x1, y1 = poly[(k + 1) % k_count, 0], poly[(k + 1) % k_count, 1]
        if (y0 > py) != (y1 > py) and px < (x1 - x0) * (py - y0) / (y1 - y0) + x0:
            odd = not odd
    return odd


@njit(cache=True, fastmath=False)
def min_polygon_segment_distance(poly: np.ndarray, segs: np.ndarray) -> float:
    """The least distance (m) from polygon ``poly`` (K, 2) to the segments ``segs`` (M, 4); 0
    where one touches, crosses or lies inside it; inf with no segments."""
    k_count, best = poly.shape[0], np.inf
    for m in range(segs.shape[0]):
        ax, ay, bx, by = segs[m, 0], segs[m, 1], segs[m, 2], segs[m, 3]
        d = np.inf
        for k in range(k_count):
            d = min(d, _point_segment_distance(poly[k, 0], poly[k, 1], ax, ay, bx, by))
        for px, py in ((ax, ay), (bx, by)):
            for k in range(k_count):
                k2 = (k + 1) % k_count
                d = min(d, _point_segment_distance(px, py, poly[k, 0], poly[k, 1], poly[k2, 0], poly[k2, 1]))
        touching = _inside(ax, ay, poly) or _inside(bx, by, poly)
        if not touching:
            for k in range(k_count):
                k2 = (k + 1) % k_count
                e0x, e0y, e1x, e1y = poly[k, 0], poly[k, 1], poly[k2, 0], poly[k2, 1]
                d1, d2 = _cross(ax, ay, bx, by, e0x, e0y), _cross(ax, ay, bx, by, e1x, e1y)
                d3, d4 = _cross(e0x, e0y, e1x, e1y, ax, ay), _cross(e0x, e0y, e1x, e1y, bx, by)
                if d1 * d2 < 0 and d3 * d4 < 0:
                    touching = True
                    break
        if touching:
            d = 0.0
        best = min(best, d)
    return best


def warm_up() -> None:
    """Compile the kernel now (or load it from its cache) for the argument types runs give it,
    as ``python -m practica.nav.clearance_kernel`` does at set-up, so the first drive does not
    pay for it."""
    min_polygon_segment_distance(np.zeros((4, 2)), np.zeros((1, 4)))


__all__ = ["min_polygon_segment_distance", "warm_up"]


if __name__ == "__main__":
    warm_up()

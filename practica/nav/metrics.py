"""What makes navigation runs comparable: path length, clearance, oscillation; pure functions.

Clearance is measured on the *geometry*, not on the laser (which sees neither behind the robot
nor its sides when mounted in front): the Euclidean distance between the robot's chassis polygon
and the nearest obstacle, where obstacles are the laser-visible segments of walls and blocks and
the occupied cells of grids (as points, less half a cell). It is 0 when they touch or overlap.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def path_length(xy: np.ndarray) -> float:
    """Sum of the lengths of the polyline's steps (m)."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if len(xy) < 2:
        return 0.0
    return float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))


def sign_changes(values: Sequence[float], threshold: float = 0.05) -> int:
    """How often ``values`` flip sign, ignoring those with ``|v| < threshold``.

    Applied to the commanded omega it counts left-right-left wobbles: a controller that
    oscillates in a corridor scores high, one that turns once and holds scores 0 or 1.
    """
    v = np.asarray(values, dtype=float)
    s = np.sign(v[np.abs(v) >= threshold])
    return int(np.count_nonzero(s[1:] != s[:-1])) if len(s) > 1 else 0


def point_segment_distances(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """(N, M) distances from each point (N, 2) to each segment (M, 4: x0, y0, x1, y1).

    The closest point of segment ``a + t (b - a)`` has ``t = clip((p - a).(b - a) / |b - a|^2, 0, 1)``.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    s = np.asarray(segments, dtype=float).reshape(-1, 4)
    a, ab = s[:, :2], s[:, 2:] - s[:, :2]
    ap = p[:, None, :] - a[None, :, :]
    denom = np.maximum(np.sum(ab * ab, axis=1), 1e-18)
    t = np.clip(np.sum(ap * ab[None], axis=2) / denom[None], 0.0, 1.0)
    d = ap - t[..., None] * ab[None]
    return np.hypot(d[..., 0], d[..., 1])


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0])


def segments_intersect(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """(K, M) True where segment A_k crosses segment B_m (proper crossings; touching is distance 0
    anyway)."""
    a0, a1 = A[:, None, :2], A[:, None, 2:]
    b0, b1 = B[None, :, :2], B[None, :, 2:]
    d1, d2 = _cross(b0, b1, a0), _cross(b0, b1, a1)
    d3, d4 = _cross(a0, a1, b0), _cross(a0, a1, b1)
    return (d1 * d2 < 0) & (d3 * d4 < 0)


def polygon_edges(polygon: np.ndarray) -> np.ndarray:
    """(K, 4) closed-polygon edges from (K, 2) vertices."""
    p = np.asarray(polygon, dtype=float).reshape(-1, 2)
    return np.hstack((p, np.roll(p, -1, axis=0)))


def points_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """(N,) even-odd rule."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    v = np.asarray(polygon, dtype=float).reshape(-1, 2)
    x, y = p[:, 0:1], p[:, 1:2]
    x0, y0 = v[:, 0][None], v[:, 1][None]
    x1, y1 = np.roll(v[:, 0], -1)[None], np.roll(v[:, 1], -1)[None]
    with np.errstate(divide="ignore", invalid="ignore"):
        crosses = ((y0 > y) != (y1 > y)) & (x < (x1 - x0) * (y - y0) / (y1 - y0) + x0)
    return np.count_nonzero(crosses, axis=1) % 2 == 1


def polygon_clearance(polygon: np.ndarray, segments: np.ndarray | None = None,
                      points: np.ndarray | None = None, point_radius: float = 0.0) -> float:
    """Distance (m) from a polygon to the nearest segment or point (points count as discs of
    ``point_radius``); 0 on contact or overlap, ``inf`` with no obstacles at all."""
    poly = np.asarray(polygon, dtype=float).reshape(-1, 2)
    edges = polygon_edges(poly)
    best = math.inf
    if segments is not None and len(segments):
        segs = np.asarray(segments, dtype=float).reshape(-1, 4)
        if np.any(segments_intersect(edges, segs)):
            return 0.0
        ends = np.vstack((segs[:, :2], segs[:, 2:]))
        if np.any(points_in_polygon(ends, poly)):
            return 0.0
        best = min(float(point_segment_distances(poly, segs).min()),
                   float(point_segment_distances(ends, edges).min()))
    if points is not None and len(points):
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if np.any(points_in_polygon(pts, poly)):
            return 0.0
        best = min(best, float(point_segment_distances(pts, edges).min()) - point_radius)
    return max(0.0, best)


def near(segments: np.ndarray, x: float, y: float, radius: float) -> np.ndarray:
    """The segments whose bounding box comes within ``radius`` of (x, y): a cheap pre-filter."""
    s = segments
    lo_x, hi_x = np.minimum(s[:, 0], s[:, 2]), np.maximum(s[:, 0], s[:, 2])
    lo_y, hi_y = np.minimum(s[:, 1], s[:, 3]), np.maximum(s[:, 1], s[:, 3])
    keep = (lo_x <= x + radius) & (hi_x >= x - radius) & (lo_y <= y + radius) & (hi_y >= y - radius)
    return s[keep]


__all__ = ["near", "path_length", "point_segment_distances", "points_in_polygon", "polygon_clearance",
           "polygon_edges", "segments_intersect", "sign_changes"]

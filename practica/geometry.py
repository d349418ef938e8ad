"""Planar geometry written once: angles, frame transforms, polygons, distances.

Everything the simulator's bookkeeping, the controllers, the metrics and the grader's feedback
need about the plane lives here, so a formula (the yaw of a quaternion, the distance from a
chassis to a wall) has exactly one implementation and one test. Conventions are ROS's: a right-
handed frame, x forward, y left, yaw counter-clockwise about z in radians, lengths in metres.
Poses are ``(x, y, yaw)`` tuples; point sets are ``(N, 2)`` arrays; segments are ``(M, 4)`` arrays
of ``x0, y0, x1, y1``; a polygon is its ``(K, 2)`` vertices in order (closed implicitly).

Why not shapely: the hot path (clearance sampled at 20 Hz against a few thousand segments)
is one vectorised numpy expression here; building GEOS objects for every sample costs more than
it saves, and polygons with segments is all we need. pymunk keeps the contacts (it has no
polygon-to-polygon distance query for shapes that do not touch).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

Pose = tuple[float, float, float]


# --------------------------------------------------------------------------- angles
def wrap_angle(angle: float | np.ndarray) -> float | np.ndarray:
    """Wrap to [-pi, pi) (rad). Works on floats and numpy arrays."""
    if isinstance(angle, np.ndarray):
        return (angle + np.pi) % (2.0 * np.pi) - np.pi
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def yaw_from_xyzw(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rad) of the unit quaternion (x, y, z, w): the rotation about z, for any orientation
    (``atan2(2 (w z + x y), 1 - 2 (y^2 + z^2))``)."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def xyzw_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    """The unit quaternion (x, y, z, w) of a rotation of ``yaw`` rad about z."""
    half = 0.5 * yaw
    return (0.0, 0.0, math.sin(half), math.cos(half))


# --------------------------------------------------------------------------- frame transforms
def compose_pose(parent: Sequence[float], child: Sequence[float]) -> Pose:
    """The world pose of a frame at ``child`` (in ``parent``'s frame) when ``parent`` is at the
    world pose given: ``p = p_parent + R(th_parent) p_child``, ``th = th_parent + th_child``
    (e.g. a laser's mounting pose on a robot)."""
    x, y, th = (float(v) for v in parent)
    cx, cy, cth = (float(v) for v in child)
    c, s = math.cos(th), math.sin(th)
    return (x + c * cx - s * cy, y + s * cx + c * cy, th + cth)


def inverse_pose(pose: Sequence[float]) -> Pose:
    """The pose of the world in ``pose``'s frame (so ``compose_pose(p, inverse_pose(p))`` is 0)."""
    x, y, th = (float(v) for v in pose)
    c, s = math.cos(th), math.sin(th)
    return (-c * x - s * y, s * x - c * y, -th)


def rotate(vectors: np.ndarray, angle: float) -> np.ndarray:
    """Rotate (N, 2) or (2,) vectors by ``angle`` rad (counter-clockwise)."""
    c, s = math.cos(angle), math.sin(angle)
    v = np.asarray(vectors, dtype=np.float64)
    return np.stack((c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]), axis=-1)


def transform_points(points: np.ndarray | Sequence[Sequence[float]], pose: Sequence[float]) -> np.ndarray:
    """(N, 2) points given in the frame at ``pose`` -> the same points in the world frame."""
    x, y, th = (float(v) for v in pose)
    return rotate(np.asarray(points, dtype=np.float64).reshape(-1, 2), th) + (x, y)


# --------------------------------------------------------------------------- polygons and segments
def polygon_edges(polygon: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
    """(K, 4) closed-polygon edges from (K, 2) vertices."""
    p = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
    return np.hstack((p, np.roll(p, -1, axis=0)))


def points_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """(N,) bool, even-odd rule (a point on an edge may go either way: distances are 0 there)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    v = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
    x, y = p[:, 0:1], p[:, 1:2]
    x0, y0 = v[:, 0][None], v[:, 1][None]
    x1, y1 = np.roll(v[:, 0], -1)[None], np.roll(v[:, 1], -1)[None]
    with np.errstate(divide="ignore", invalid="ignore"):
        crosses = ((y0 > y) != (y1 > y)) & (x < (x1 - x0) * (y - y0) / (y1 - y0) + x0)
    return np.count_nonzero(crosses, axis=1) % 2 == 1


def point_segment_distances(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """(N, M) distances from each point (N, 2) to each segment (M, 4).

    The closest point of segment ``a + t (b - a)`` has ``t = clip((p - a).(b - a) / |b - a|^2, 0, 1)``.
    """
    return np.hypot(*np.moveaxis(_point_segment_offsets(points, segments), -1, 0))


def _point_segment_offsets(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    s = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    a, ab = s[:, :2], s[:, 2:] - s[:, :2]
    ap = p[:, None, :] - a[None, :, :]
    denom = np.maximum(np.sum(ab * ab, axis=1), 1e-18)
    t = np.clip(np.sum(ap * ab[None], axis=2) / denom[None], 0.0, 1.0)
    return ap - t[..., None] * ab[None]  # (N, M, 2): from the closest point to p


def closest_points_on_segments(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """(N, M, 2) the point of each segment closest to each point."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    return p[:, None, :] - _point_segment_offsets(p, segments)


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0])


def segments_intersect(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """(K, M) True where segment A_k properly crosses segment B_m (touching is distance 0 anyway)."""
    A = np.asarray(A, dtype=np.float64).reshape(-1, 4)
    B = np.asarray(B, dtype=np.float64).reshape(-1, 4)
    a0, a1 = A[:, None, :2], A[:, None, 2:]
    b0, b1 = B[None, :, :2], B[None, :, 2:]
    d1, d2 = _cross(b0, b1, a0), _cross(b0, b1, a1)
    d3, d4 = _cross(a0, a1, b0), _cross(a0, a1, b1)
    return (d1 * d2 < 0) & (d3 * d4 < 0)


def polygon_segments_distances(polygon: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """(M,) distance (m) from a polygon (K, 2) to each segment (M, 4); 0 where they touch, cross,
    or the segment lies inside the polygon.

    Two shapes that do not touch are closest at a vertex of one and an edge of the other, so the
    distance is the least of vertex-to-segment and segment-end-to-edge distances.
    """
    poly = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
    segs = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    if len(segs) == 0:
        return np.zeros(0)
    edges = polygon_edges(poly)
    d = point_segment_distances(poly, segs).min(axis=0)
    ends = np.vstack((segs[:, :2], segs[:, 2:]))
    d_ends = point_segment_distances(ends, edges).min(axis=1).reshape(2, -1).min(axis=0)
    d = np.minimum(d, d_ends)
    inside = points_in_polygon(ends, poly).reshape(2, -1).any(axis=0)
    crossing = segments_intersect(edges, segs).any(axis=0)
    d[inside | crossing] = 0.0
    return d


def polygon_clearance(polygon: np.ndarray, segments: np.ndarray | None = None,
                      points: np.ndarray | None = None, point_radius: float = 0.0) -> float:
    """Distance (m) from a polygon to the nearest segment or point (points count as discs of
    ``point_radius``); 0 on contact or overlap, ``inf`` with no obstacles at all."""
    poly = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
    best = math.inf
    if segments is not None and len(segments):
        best = float(polygon_segments_distances(poly, segments).min())
    if points is not None and len(points):
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if np.any(points_in_polygon(pts, poly)):
            return 0.0
        best = min(best, float(point_segment_distances(pts, polygon_edges(poly)).min()) - point_radius)
    return max(0.0, best)


def segments_near(segments: np.ndarray, x: float, y: float, radius: float) -> np.ndarray:
    """Boolean mask of the segments whose bounding box comes within ``radius`` of (x, y)."""
    s = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
    lo_x, hi_x = np.minimum(s[:, 0], s[:, 2]), np.maximum(s[:, 0], s[:, 2])
    lo_y, hi_y = np.minimum(s[:, 1], s[:, 3]), np.maximum(s[:, 1], s[:, 3])
    return (lo_x <= x + radius) & (hi_x >= x - radius) & (lo_y <= y + radius) & (hi_y >= y - radius)


def near(segments: np.ndarray, x: float, y: float, radius: float) -> np.ndarray:
    """The segments whose bounding box comes within ``radius`` of (x, y): a cheap pre-filter."""
    return np.asarray(segments, dtype=np.float64).reshape(-1, 4)[segments_near(segments, x, y, radius)]


def box_segments(cx: float, cy: float, half: float) -> np.ndarray:
    """The four sides of an axis-aligned square (centre, half side) as segments (4, 4)."""
    return polygon_edges([(cx - half, cy - half), (cx + half, cy - half), (cx + half, cy + half),
                          (cx - half, cy + half)])


# --------------------------------------------------------------------------- occupancy grids
def grid_boundary_segments(occupied: np.ndarray, x_min: float, y_min: float, resolution: float) -> np.ndarray:
    """(M, 4) the outline of a grid's occupied cells: every cell side between an occupied cell and a
    free one (or the grid's edge), merged along rows and columns into maximal segments.

    ``occupied[row, col]`` is the cell ``[x_min + col r, x_min + (col + 1) r] x [y_min + row r, ...]``.
    Distances to the outline are exact distances to the occupied squares for anything outside
    them, which is how the metrics measure clearance to a map (a robot never gets inside one).
    """
    occ = np.asarray(occupied, dtype=bool)
    rows, cols = occ.shape
    pad = np.pad(occ, 1, constant_values=False)
    r = float(resolution)
    out: list[np.ndarray] = []
    # horizontal sides: between row i-1 and row i (i = 0..rows), at y = y_min + i r
    h = pad[1:, 1:-1] != pad[:-1, 1:-1]  # (rows + 1, cols)
    for i, j0, j1 in _runs(h):
        y = y_min + i * r
        out.append(np.array([x_min + j0 * r, y, x_min + j1 * r, y]))
    # vertical sides: between col j-1 and col j (j = 0..cols), at x = x_min + j r
    v = pad[1:-1, 1:] != pad[1:-1, :-1]  # (rows, cols + 1)
    for j, i0, i1 in _runs(v.T):
        x = x_min + j * r
        out.append(np.array([x, y_min + i0 * r, x, y_min + i1 * r]))
    return np.vstack(out) if out else np.zeros((0, 4))


def _runs(mask: np.ndarray) -> list[tuple[int, int, int]]:
    """(line, start, end) of every run of True along each line of a 2-D mask."""
    runs = []
    padded = np.pad(mask, ((0, 0), (1, 1)), constant_values=False).astype(np.int8)
    d = np.diff(padded, axis=1)
    for line in np.nonzero(mask.any(axis=1))[0]:
        starts = np.nonzero(d[line] == 1)[0]
        ends = np.nonzero(d[line] == -1)[0]
        runs += [(int(line), int(a), int(b)) for a, b in zip(starts, ends, strict=True)]
    return runs


__all__ = [
    "Pose", "box_segments", "closest_points_on_segments", "compose_pose", "grid_boundary_segments",
    "inverse_pose", "near", "point_segment_distances", "points_in_polygon", "polygon_clearance",
    "polygon_edges", "polygon_segments_distances", "rotate", "segments_intersect", "segments_near",
    "transform_points", "wrap_angle", "xyzw_from_yaw", "yaw_from_xyzw",
]

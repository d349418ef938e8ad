"""What makes navigation runs comparable: the one implementation of every run metric.

The checks' drives, ``practica nav``, the grader's scenarios and the notebooks all measure a run
through this module (via :func:`practica.nav.runner.run`), so "min clearance 0.31 m" means the
same thing in a notebook, in a table and in a grade.

- **time** (s, simulated): when the goal was reached, else when the run ended;
- **path length** (m) of the true trajectory, and its ratio to the straight line;
- **clearance** (m): the distance between the robot's chassis polygon and the nearest thing it
  can hit, measured on the *geometry*, not on the laser (which sees neither behind the robot nor
  its sides): walls (as the boxes of their thickness), static and dynamic blocks (where they are
  now), the occupied cells of occupancy grids (as squares: exact), and the other vehicles.
  0 when they touch or overlap; ``inf`` when nothing is within :data:`CLEARANCE_HORIZON`;
- **omega sign changes**: left-right wobbles of the commanded angular rate;
- **stall episodes**: times the robot stood (moved less than :data:`STALL_DISTANCE` in
  :data:`STALL_WINDOW`) away from the goal: local minima, measured, not self-reported;
- **outcome**: success, collision, timeout or error (:data:`OUTCOMES`).

The geometry (distances, polygons, transforms) is :mod:`practica.geometry`; the names it used to
have here (``polygon_clearance``, ``point_segment_distances``...) are re-exported.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from practica.geometry import (
    closest_points_on_segments,
    grid_boundary_segments,
    near,
    point_segment_distances,
    points_in_polygon,
    polygon_clearance,
    polygon_edges,
    polygon_segments_distances,
    segments_intersect,
    segments_near,
)
from practica.nav.clearance_kernel import min_polygon_segment_distance

OUTCOMES = ("success", "collision", "timeout", "error")
#: |omega| below this (rad/s) is "going straight" for omega sign changes
OMEGA_THRESHOLD = 0.05
#: obstacles farther than this from the robot's origin are ignored by the clearance (m)
CLEARANCE_HORIZON = 3.0
#: a stall: the robot moved less than STALL_DISTANCE (m) in STALL_WINDOW (s), away from the goal
STALL_WINDOW = 2.0
STALL_DISTANCE = 0.05


def path_length(xy: np.ndarray) -> float:
    """Sum of the lengths of the polyline's steps (m)."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if len(xy) < 2:
        return 0.0
    return float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))


def path_ratio(length: float, straight_line: float) -> float:
    """Path length over the straight-line distance (1 = ideal); NaN when start == goal."""
    return length / straight_line if straight_line > 0 else math.nan


def sign_changes(values: Sequence[float], threshold: float = OMEGA_THRESHOLD) -> int:
    """How often ``values`` flip sign, ignoring those with ``|v| < threshold``.

    Applied to the commanded omega it counts left-right-left wobbles: a controller that
    oscillates in a corridor scores high, one that turns once and holds scores 0 or 1.
    """
    v = np.asarray(values, dtype=float)
    s = np.sign(v[np.abs(v) >= threshold])
    return int(np.count_nonzero(s[1:] != s[:-1])) if len(s) > 1 else 0


def stall_episodes(trajectory: np.ndarray, goal: Sequence[float], tolerance: float, *,
                   window: float = STALL_WINDOW, distance: float = STALL_DISTANCE) -> int:
    """How many times the robot stood still (less than ``distance`` m covered in ``window`` s)
    while farther than ``tolerance`` from ``goal``; one episode per uninterrupted standstill.

    ``trajectory`` rows are ``t, x, y, yaw`` (as the run loop records them).
    """
    traj = np.asarray(trajectory, dtype=float).reshape(-1, 4)
    if len(traj) < 2:
        return 0
    t, xy = traj[:, 0], traj[:, 1:3]
    j = np.searchsorted(t, t + window)  # first sample at least `window` later
    ok = j < len(t)
    i = np.nonzero(ok)[0]
    moved = np.hypot(*(xy[j[ok]] - xy[i]).T)
    away = np.hypot(*(xy[i] - np.asarray(goal, dtype=float)).T) > tolerance
    standing = (moved < distance) & away
    return int(np.count_nonzero(standing[1:] & ~standing[:-1]) + (1 if len(standing) and standing[0] else 0))


@dataclass(frozen=True)
class Nearest:
    """The obstacle closest to the robot: what it is (a student's words) and the closest point."""

    label: str
    distance: float
    point: tuple[float, float]


class Obstacles:
    """Everything a robot can hit in a running simulator, for clearance and "what did it hit".

    Static geometry (wall boxes, static blocks, the outline of every grid's occupied cells) is
    prepared once, with a label per segment; dynamic blocks and the other vehicles are read at
    their current pose on every call.
    """

    def __init__(self, simulator: Any, vehicle: str | None = None, *, horizon: float = CLEARANCE_HORIZON):
        world = simulator.world
        physics = simulator.physics
        self.simulator = simulator
        self.vehicle = vehicle if vehicle is not None else next(iter(simulator.vehicles), None)
        self.horizon = float(horizon)
        groups: list[np.ndarray] = []
        labels: list[str] = []
        static_blocks = [b for b in world.blocks if b.static]
        for k, seg in enumerate(physics.static_segments):  # walls first, then static blocks (physics order)
            groups.append(np.asarray(seg, dtype=float).reshape(-1, 4))
            labels += [_block_label(static_blocks[k - len(world.walls)]) if k >= len(world.walls) else "a wall"] \
                * len(groups[-1])
        for grid in world.grids:
            seg = grid_boundary_segments(grid.occupied(), grid.x_min, grid.y_min, grid.resolution)
            groups.append(seg)
            labels += ["a wall of the map"] * len(seg)
        self.segments = np.vstack(groups) if groups else np.zeros((0, 4))
        self.labels = np.asarray(labels, dtype=object)
        self._grids = list(world.grids)
        self._masks = [g.occupied() for g in world.grids]

    def _moving(self) -> tuple[list[np.ndarray], list[str]]:
        polys, labels = [], []
        for b in self.simulator.physics.blocks:
            polys.append(b.footprint_world())
            labels.append(_block_label(b.spec))
        for name, v in self.simulator.vehicles.items():
            if name != self.vehicle:
                polys.append(v.footprint_world())
                labels.append(f"the robot {name}")
        return polys, labels

    def _candidates(self, footprint: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cx, cy = (float(v) for v in np.asarray(footprint).mean(axis=0))
        keep = segments_near(self.segments, cx, cy, self.horizon) if len(self.segments) else np.zeros(0, bool)
        segs, labels = [self.segments[keep]], [self.labels[keep]]
        for poly, label in zip(*self._moving(), strict=True):
            e = polygon_edges(poly)
            segs.append(e)
            labels.append(np.asarray([label] * len(e), dtype=object))
        return np.vstack(segs), np.concatenate(labels)

    def _candidate_segments(self, footprint: np.ndarray) -> np.ndarray:
        """:meth:`_candidates` without the labels (what the clearance needs)."""
        cx, cy = (float(v) for v in np.asarray(footprint).mean(axis=0))
        segs = [self.segments[segments_near(self.segments, cx, cy, self.horizon)]] if len(self.segments) else []
        segs += [polygon_edges(poly) for poly in self._moving()[0]]
        return np.vstack(segs) if segs else np.zeros((0, 4))

    def _inside_grid(self, footprint: np.ndarray) -> bool:
        """A vertex of the footprint inside an occupied cell (only a teleport puts it there)."""
        for g, occ in zip(self._grids, self._masks, strict=True):
            col = np.floor((footprint[:, 0] - g.x_min) / g.resolution).astype(int)
            row = np.floor((footprint[:, 1] - g.y_min) / g.resolution).astype(int)
            ok = (row >= 0) & (row < occ.shape[0]) & (col >= 0) & (col < occ.shape[1])
            if np.any(occ[row[ok], col[ok]]):
                return True
        return False

    def clearance(self, footprint: np.ndarray) -> float:
        """Distance (m) from the footprint polygon (world frame) to the nearest obstacle within the
        horizon; 0 on contact or overlap; inf with nothing in range."""
        fp = np.asarray(footprint, dtype=float).reshape(-1, 2)
        segs = self._candidate_segments(fp)
        if self._inside_grid(fp):
            return 0.0
        if not len(segs):
            return math.inf
        # compiled (sampled at 20 Hz in every run); the same numbers as polygon_clearance(fp, segs)
        return max(0.0, float(min_polygon_segment_distance(np.ascontiguousarray(fp), np.ascontiguousarray(segs))))

    def nearest(self, footprint: np.ndarray) -> Nearest | None:
        """The closest obstacle within the horizon (label, distance, closest point), or None."""
        fp = np.asarray(footprint, dtype=float).reshape(-1, 2)
        segs, labels = self._candidates(fp)
        if not len(segs):
            return None
        d = polygon_segments_distances(fp, segs)
        k = int(np.argmin(d))
        px, py = closest_points_on_segments(fp.mean(axis=0), segs[k:k + 1])[0, 0]
        return Nearest(str(labels[k]), float(d[k]), (float(px), float(py)))


def _prune(polygon: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """The segments that can be the nearest to ``polygon``, from distances to its centre alone.

    With ``c`` the vertices' mean and ``R`` the largest vertex distance from it, every segment's
    distance to the polygon lies within ``d(c, s) - R`` and ``d(c, s) + R``; a segment whose lower
    bound exceeds the best upper bound cannot be the nearest. Exact, and it leaves the expensive
    polygon-segment tests a handful of segments instead of thousands (a map's outline)."""
    if len(segments) <= 8:
        return segments
    c = polygon.mean(axis=0)
    radius = float(np.max(np.hypot(*(polygon - c).T)))
    d = point_segment_distances(c, segments)[0]
    return segments[d - radius <= d.min() + radius]


def _block_label(block: Any) -> str:
    """``the pillar`` for a block named ``pillar`` (or of class ``pillar_...``); else ``a block``."""
    name = getattr(block, "class_name", "") or getattr(block, "name", "") or ""
    name = name.split("_")[0].replace("-", " ").strip()
    return f"the {name}" if name else "a block"


__all__ = [
    "CLEARANCE_HORIZON", "Nearest", "OMEGA_THRESHOLD", "OUTCOMES", "Obstacles", "STALL_DISTANCE",
    "STALL_WINDOW", "near", "path_length", "path_ratio", "point_segment_distances", "points_in_polygon",
    "polygon_clearance", "polygon_edges", "segments_intersect", "sign_changes", "stall_episodes",
]

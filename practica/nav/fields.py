"""Potential fields as pure, vectorised functions: forces, obstacle clusters, laser geometry.

Everything here is a function of its arguments only (no state, no ROS), in the world frame and SI
units, with vectors as numpy arrays of shape (2,). The controllers in :mod:`practica.nav.naive`
and :mod:`practica.nav.improved` are thin stateful shells around these, and the notebook tests
each one against hand-computed values.

Notation (Choset et al. 2005, ch. 4; Khatib 1986): robot position ``q``, goal ``q_g``, distance to
the goal ``d = |q - q_g|``, obstacle point ``c``, clearance ``D = |q - c| - r`` (``r`` the robot
radius), influence distance ``Q*``. The force is the negative gradient of the potential,
``F = -grad U``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from practica.geometry import compose_pose, rotate  # noqa: F401 - written once there, re-exported
from practica.msgs import LaserScan, scan_angles, valid_ranges_mask

#: Clearances below this (m) are clamped, so FIRAS stays finite when a point touches the robot.
MIN_CLEARANCE = 0.05

Pose3 = Sequence[float]  # (x, y, yaw): metres, metres, radians


def _vec(v: Sequence[float] | np.ndarray) -> np.ndarray:
    return np.asarray(v, dtype=np.float64).reshape(2)


def _points(p: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
    return np.asarray(p, dtype=np.float64).reshape(-1, 2)


# --------------------------------------------------------------------------- attraction
def attractive_potential(position: Sequence[float], goal: Sequence[float], k_att: float,
                         d_star: float) -> float:
    """Quadratic-then-conic attractive potential (J).

    ``U = 1/2 k d^2`` for ``d <= d*``; ``U = d* k d - 1/2 k d*^2`` beyond. Both pieces and their
    slopes (``k d*``) agree at ``d = d*``, so U is C1: no kick when the robot crosses ``d*``.
    """
    d = float(np.linalg.norm(_vec(position) - _vec(goal)))
    if d <= d_star:
        return 0.5 * k_att * d * d
    return d_star * k_att * d - 0.5 * k_att * d_star * d_star


def attractive_force(position: Sequence[float], goal: Sequence[float], k_att: float,
                     d_star: float) -> np.ndarray:
    """``-grad U_att``: a spring near the goal, a constant pull of magnitude ``k d*`` far away.

    ``grad U = k (q - q_g)`` for ``d <= d*`` and ``k d* (q - q_g) / d`` beyond. The quadratic part
    makes the pull vanish smoothly at the goal (no NaN, no chatter, unlike a pure conic field);
    the conic part keeps it bounded far away (unlike a pure quadratic one).
    """
    e = _vec(position) - _vec(goal)
    d = float(math.hypot(e[0], e[1]))
    if d <= d_star:
        return -k_att * e
    return -k_att * d_star * e / d


# --------------------------------------------------------------------------- repulsion (FIRAS)
def _offsets(position: np.ndarray, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``q - c_i`` and ``|q - c_i|`` for every point."""
    diff = position[None, :] - pts
    dist = np.hypot(diff[:, 0], diff[:, 1])
    return diff, dist


def repulsive_potential(position: Sequence[float], obstacle_points: Sequence[Sequence[float]] | np.ndarray,
                        k_rep: float, influence: float, robot_radius: float = 0.0) -> float:
    """FIRAS potential summed over obstacle points (J).

    ``U_i = 1/2 k (1/D_i - 1/Q*)^2`` for ``D_i <= Q*``, else 0, with ``D_i = |q - c_i| - r``
    clamped below at :data:`MIN_CLEARANCE`. Pass one point per obstacle (its closest point, see
    :func:`cluster_closest_points`), not one per laser beam.
    """
    q = _vec(position)
    pts = _points(obstacle_points)
    if not len(pts):
        return 0.0
    _, dist = _offsets(q, pts)
    D = np.maximum(dist - robot_radius, MIN_CLEARANCE)
    inside = D <= influence
    return float(0.5 * k_rep * np.sum((1.0 / D[inside] - 1.0 / influence) ** 2))


def repulsive_force(position: Sequence[float], obstacle_points: Sequence[Sequence[float]] | np.ndarray,
                    k_rep: float, influence: float, robot_radius: float = 0.0) -> np.ndarray:
    """``-sum_i grad U_i`` of the FIRAS potential: each obstacle pushes straight away from itself.

    ``-grad U_i = k (1/D_i - 1/Q*) (1/D_i^2) (q - c_i)/|q - c_i|`` for ``D_i <= Q*``, else 0.
    It grows like ``1/D^3`` as the clearance closes, and is exactly 0 at ``D = Q*`` (the potential
    is C1 there). ``D`` is clamped below at :data:`MIN_CLEARANCE` so the force stays finite, and a
    point exactly at the robot's centre (no direction) contributes nothing.
    """
    q = _vec(position)
    pts = _points(obstacle_points)
    if not len(pts):
        return np.zeros(2)
    diff, dist = _offsets(q, pts)
    D = np.maximum(dist - robot_radius, MIN_CLEARANCE)
    use = (D <= influence) & (dist > 1e-9)
    if not np.any(use):
        return np.zeros(2)
    D, diff, dist = D[use], diff[use], dist[use]
    mag = k_rep * (1.0 / D - 1.0 / influence) / (D * D)
    return np.sum((mag / dist)[:, None] * diff, axis=0)


def goal_weighted_repulsive_potential(position: Sequence[float],
                                      obstacle_points: Sequence[Sequence[float]] | np.ndarray,
                                      goal: Sequence[float], k_rep: float, influence: float,
                                      robot_radius: float = 0.0, n: float = 2.0,
                                      goal_scale: float = 2.0) -> float:
    """Ge & Cui's (2000) repulsion, weighted by the distance to the goal (J).

    ``U_i = 1/2 k (1/D_i - 1/Q*)^2 w(q)`` with ``w = (min(d, s) / s)^n``, ``d = |q - q_g|`` and
    ``s`` = ``goal_scale``. Ge & Cui use ``w = d^n`` so that the repulsion vanishes *at the goal*,
    making a goal within ``Q*`` of an obstacle the global minimum again (no GNRON). Normalising by
    ``s`` and saturating at 1 keeps plain FIRAS (same gain) everywhere farther than ``s`` from the
    goal, so the weighting only changes the field where it is needed.
    """
    q = _vec(position)
    d = float(np.linalg.norm(q - _vec(goal)))
    w = (min(d, goal_scale) / goal_scale) ** n
    return w * repulsive_potential(q, obstacle_points, k_rep, influence, robot_radius)


def goal_weighted_repulsive_force(position: Sequence[float],
                                  obstacle_points: Sequence[Sequence[float]] | np.ndarray,
                                  goal: Sequence[float], k_rep: float, influence: float,
                                  robot_radius: float = 0.0, n: float = 2.0,
                                  goal_scale: float = 2.0) -> np.ndarray:
    """``-grad`` of :func:`goal_weighted_repulsive_potential`: two terms per obstacle.

    With ``U = U_F w`` (``U_F`` the FIRAS potential), ``-grad U = w (-grad U_F) - U_F grad w``:

    - ``F_1 = w k (1/D - 1/Q*) (1/D^2) (q - c)/|q - c|`` pushes away from the obstacle, weakened
      near the goal;
    - ``F_2 = -U_F n w / d (q - q_g)/d`` (inside ``s`` only) pulls *towards the goal*, by how much the
      obstacle potential drops as the goal gets closer.

    Beyond ``s`` from the goal ``w = 1`` and ``grad w = 0``: plain FIRAS.
    """
    q = _vec(position)
    w, grad_w = goal_weight(q, goal, n, goal_scale)
    f = repulsive_force(q, obstacle_points, k_rep, influence, robot_radius)
    if w == 1.0:
        return f
    u = repulsive_potential(q, obstacle_points, k_rep, influence, robot_radius)
    return w * f - u * grad_w


def goal_weight(position: Sequence[float], goal: Sequence[float], n: float = 2.0,
                goal_scale: float = 2.0) -> tuple[float, np.ndarray]:
    """Ge & Cui's weight ``w = (min(d, s)/s)^n`` and its gradient.

    ``grad w = n (d/s)^n / d * (q - q_g)/d`` inside ``d < s``, 0 beyond (and at the goal itself).
    """
    e = _vec(position) - _vec(goal)
    d = float(math.hypot(e[0], e[1]))
    if d >= goal_scale:
        return 1.0, np.zeros(2)
    w = (d / goal_scale) ** n
    if d < 1e-9:
        return w, np.zeros(2)
    return w, n * w / d * (e / d)


# --------------------------------------------------------------------------- obstacle clusters
def cluster_beams(points: np.ndarray, valid: np.ndarray, max_gap: float, *,
                  wrap: bool = False) -> np.ndarray:
    """Label runs of adjacent valid beams as obstacles: ``labels[i]`` is the cluster of beam i.

    ``points`` (N, 2) are the beam end points (any frame) in *original* beam order, ``valid`` (N,)
    which beams hit something. Beams i and i+1 belong to the same obstacle when both are valid and
    their end points are at most ``max_gap`` apart; an invalid beam or a jump ends the cluster.
    Invalid beams get label -1; clusters are numbered 0, 1, ... in beam order. With ``wrap`` (a
    360-degree scan) the last and first clusters merge when they touch.

    Why clusters: FIRAS is defined per obstacle. Summing it over every beam makes the push grow
    with the scan resolution and with the length of a wall, and a long wall beside a corridor
    then outweighs the goal.
    """
    pts = _points(points)
    ok = np.asarray(valid, dtype=bool).reshape(-1)
    n = len(ok)
    labels = np.full(n, -1, dtype=np.int64)
    if n == 0 or not ok.any():
        return labels
    step = np.hypot(*(pts[1:] - pts[:-1]).T) if n > 1 else np.zeros(0)
    with np.errstate(invalid="ignore"):
        joined = ok[1:] & ok[:-1] & (step <= max_gap)  # beam i+1 continues beam i's cluster
    starts = ok.copy()
    starts[1:] &= ~joined
    ids = np.cumsum(starts) - 1
    labels[ok] = ids[ok]
    if wrap and n > 1 and ok[0] and ok[-1] and labels[-1] != labels[0]:
        if np.hypot(*(pts[0] - pts[-1])) <= max_gap:
            labels[labels == labels[-1]] = labels[0]
            _, labels[ok] = np.unique(labels[ok], return_inverse=True)
    return labels


def cluster_closest_points(points: np.ndarray, labels: np.ndarray,
                           position: Sequence[float]) -> np.ndarray:
    """(K, 2): for each cluster label >= 0, its point closest to ``position``.

    This is the ``c_i`` that FIRAS needs: the closest point of obstacle i, from which the
    clearance and the direction of the push are taken.
    """
    pts = _points(points)
    lab = np.asarray(labels).reshape(-1)
    keep = lab >= 0
    if not keep.any():
        return np.zeros((0, 2))
    pts, lab = pts[keep], lab[keep]
    dist = np.hypot(*(pts - _vec(position)[None, :]).T)
    order = np.lexsort((dist, lab))  # by label, then by distance
    first = np.ones(len(order), dtype=bool)
    first[1:] = lab[order][1:] != lab[order][:-1]
    return pts[order[first]]


# --------------------------------------------------------------------------- laser geometry
def scan_points_world(scan: LaserScan, robot_pose: Pose3,
                      sensor_pose: Pose3 = (0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """Every beam's end point in the world frame, in beam order, and the valid-beam mask.

    Beam i has angle ``a_i = angle_min + i * angle_increment`` *by its original index* (filtering
    first and re-indexing would put obstacles at wrong bearings). Its end point is
    ``p_s + r_i (cos(th_s + a_i), sin(th_s + a_i))`` with ``(p_s, th_s)`` the sensor's world pose
    (:func:`compose_pose`). Invalid beams (non-finite, below ``range_min``, or MVSim's no-hit value
    ``range_max``) are NaN in the points and False in the mask.
    """
    sx, sy, sth = compose_pose(robot_pose, sensor_pose)
    r = np.asarray(scan.ranges, dtype=np.float64)
    a = scan_angles(scan) + sth
    valid = valid_ranges_mask(scan)
    pts = np.column_stack((sx + r * np.cos(a), sy + r * np.sin(a)))
    pts[~valid] = np.nan
    return pts, valid


def laser_to_world_points(scan: LaserScan, robot_pose: Pose3,
                          sensor_pose: Pose3 = (0.0, 0.0, 0.0)) -> np.ndarray:
    """(N, 2) world points of the valid beams only (see :func:`scan_points_world`)."""
    pts, valid = scan_points_world(scan, robot_pose, sensor_pose)
    return pts[valid]


def obstacle_points_from_scan(scan: LaserScan, robot_pose: Pose3,
                              sensor_pose: Pose3 = (0.0, 0.0, 0.0), *, max_gap: float = 0.3,
                              max_distance: float | None = None) -> np.ndarray:
    """(K, 2) one point per obstacle: the closest point of each cluster of adjacent beams.

    ``max_distance`` (from the robot's centre) drops clusters whose closest point is farther away,
    e.g. the influence distance plus the robot radius. A 360-degree scan wraps around.
    """
    pts, valid = scan_points_world(scan, robot_pose, sensor_pose)
    wrap = abs(abs(scan.angle_max - scan.angle_min) - 2.0 * math.pi) < 2.0 * abs(scan.angle_increment)
    labels = cluster_beams(pts, valid, max_gap, wrap=wrap)
    closest = cluster_closest_points(pts, labels, robot_pose[:2])
    if max_distance is not None and len(closest):
        d = np.hypot(*(closest - _vec(robot_pose[:2])[None, :]).T)
        closest = closest[d <= max_distance]
    return closest


def footprint_radius(footprint: Sequence[Sequence[float]]) -> float:
    """Radius of the circle about the robot's origin that contains its footprint polygon (m)."""
    pts = _points(footprint)
    return float(np.max(np.hypot(pts[:, 0], pts[:, 1]))) if len(pts) else 0.0


# --------------------------------------------------------------------------- force to twist
def saturate(value: float, low: float, high: float) -> float:
    """``value`` clipped to ``[low, high]`` (NaN becomes ``low``: fail towards stopping)."""
    if not math.isfinite(value):
        return low if value != math.inf else high
    return min(high, max(low, value))


def force_to_twist(force: Sequence[float], yaw: float, v_max: float, w_max: float, k_w: float = 1.5,
                   *, k_v: float | None = None, dead_band: float = 0.0,
                   turn_in_place: float = math.pi / 2) -> tuple[float, float]:
    """A unicycle command ``(v, omega)`` that follows a world-frame force.

    Rotate the force into the robot frame, ``F_fwd = Fx cos th + Fy sin th`` and
    ``F_side = -Fx sin th + Fy cos th``; the heading error is ``e = atan2(F_side, F_fwd)``. Then

    - ``omega = sat(k_w e, +-w_max)``, and 0 inside the dead band ``|e| < dead_band`` (no
      twitching about a straight line);
    - ``v = sat(k_v F_fwd, 0, v_max)`` when ``k_v`` is given (slows down as the force fades, e.g.
      near the goal), else ``v = v_max max(0, cos e)``; in both cases 0 when ``|e| >
      turn_in_place`` (turn first, then drive).

    ``v`` is never negative: the laser looks forwards, so reversing would drive blind. A zero (or
    non-finite) force gives ``(0, 0)``.
    """
    fx, fy = (float(f) for f in force)
    if not (math.isfinite(fx) and math.isfinite(fy)) or (fx == 0.0 and fy == 0.0):
        return 0.0, 0.0
    c, s = math.cos(yaw), math.sin(yaw)
    f_fwd = fx * c + fy * s
    f_side = -fx * s + fy * c
    e = math.atan2(f_side, f_fwd)
    omega = 0.0 if abs(e) < dead_band else saturate(k_w * e, -w_max, w_max)
    if abs(e) > turn_in_place:
        v = 0.0
    elif k_v is not None:
        v = saturate(k_v * f_fwd, 0.0, v_max)
    else:
        v = v_max * max(0.0, math.cos(e))
    return v, omega


def heading_error(force: Sequence[float], yaw: float) -> float:
    """Angle (rad, in (-pi, pi]) from the robot's heading to the force's direction."""
    fx, fy = (float(f) for f in force)
    c, s = math.cos(yaw), math.sin(yaw)
    return math.atan2(-fx * s + fy * c, fx * c + fy * s)




# --------------------------------------------------------------------------- helpers for precomputed clearances
def repulsive_force_from_clearances(clearances: np.ndarray, away: np.ndarray, k_rep: float,
                                    influence: float) -> np.ndarray:
    """FIRAS from precomputed clearances ``D_i`` and unit push directions ``u_i``:
    ``sum_i k (1/D_i - 1/Q*) (1/D_i^2) u_i`` over ``D_i <= Q*`` (``D`` clamped at
    :data:`MIN_CLEARANCE`)."""
    D = np.maximum(np.asarray(clearances, dtype=np.float64).reshape(-1), MIN_CLEARANCE)
    u = np.asarray(away, dtype=np.float64).reshape(-1, 2)
    use = D <= influence
    if not np.any(use):
        return np.zeros(2)
    mag = k_rep * (1.0 / D[use] - 1.0 / influence) / (D[use] ** 2)
    return np.sum(mag[:, None] * u[use], axis=0)


def firas_potential_values(clearances: np.ndarray, k_rep: float, influence: float) -> float:
    """``sum_i 1/2 k (1/D_i - 1/Q*)^2`` over ``D_i <= Q*`` (the potential matching
    :func:`repulsive_force_from_clearances`)."""
    D = np.maximum(np.asarray(clearances, dtype=np.float64).reshape(-1), MIN_CLEARANCE)
    D = D[D <= influence]
    return float(0.5 * k_rep * np.sum((1.0 / D - 1.0 / influence) ** 2))


def cluster_argmin(values: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Indices (into ``values``) of the smallest value of each cluster label >= 0, by label."""
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    lab = np.asarray(labels).reshape(-1)
    idx = np.flatnonzero(lab >= 0)
    if not len(idx):
        return idx
    order = idx[np.lexsort((v[idx], lab[idx]))]
    first = np.ones(len(order), dtype=bool)
    first[1:] = lab[order][1:] != lab[order][:-1]
    return order[first]


# --------------------------------------------------------------------------- local 360-degree profile
def range_profile(points: np.ndarray, n_bins: int = 360) -> np.ndarray:
    """(n_bins, 2): the nearest of ``points`` (robot frame) in each angular bin about the origin.

    Bin ``b`` covers bearings ``[-pi + b 2pi/B, -pi + (b+1) 2pi/B)``; empty bins are NaN. It turns
    the current scan *plus remembered points* (e.g. those now beside or behind a front-mounted
    laser) into one 360-degree scan about the robot's centre, so they can be clustered like beams
    (:func:`cluster_beams` with ``wrap=True``): each obstacle then counts once however it was seen.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    out = np.full((n_bins, 2), np.nan)
    if not len(pts):
        return out
    r = np.hypot(pts[:, 0], pts[:, 1])
    b = np.floor((np.arctan2(pts[:, 1], pts[:, 0]) + math.pi) * (n_bins / (2.0 * math.pi))).astype(np.int64)
    b = np.clip(b, 0, n_bins - 1)
    first = cluster_argmin(r, b)
    out[b[first]] = pts[first]
    return out


def bridge_gaps(points: np.ndarray, labels: np.ndarray, min_width: float, *,
                spacing: float = 0.1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Close the gaps a robot must not take: merged labels, virtual points across the gaps and
    the (merged) label of each virtual point.

    Two obstacles (label >= 0) whose nearest points ``a``, ``b`` are closer than ``min_width`` (the
    robot's width plus margins) become one, and points every ``spacing`` metres are put on the
    segment ``ab``. This is the *virtual obstacle* fix for gaps narrower than the robot's comfort:
    the field then sees a wall there instead of a passage it would squeeze into, stall in and
    turn in. Nearest points, not neighbouring beams: seen through a gap, a far wall lies *between*
    the two pillars in bearing order.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    lab = np.asarray(labels).reshape(-1).copy()
    hit = np.flatnonzero(lab >= 0)
    empty = (lab, np.zeros((0, 2)), np.zeros(0, dtype=np.int64))
    ids = np.unique(lab[hit])
    if len(ids) < 2:
        return empty
    order = np.argsort(lab[hit], kind="stable")
    hit = hit[order]
    P, L = pts[hit], lab[hit]
    starts = np.flatnonzero(np.r_[True, L[1:] != L[:-1]])
    dist = np.hypot(P[:, None, 0] - P[None, :, 0], P[:, None, 1] - P[None, :, 1])
    # (K, K) smallest distance between every two obstacles: reduce rows, then columns, by label
    pair_min = np.minimum.reduceat(np.minimum.reduceat(dist, starts, axis=0), starts, axis=1)
    ends = np.r_[starts[1:], len(L)]
    bridges = []
    for i, j in zip(*np.nonzero(np.triu(pair_min < min_width, k=1)), strict=True):
        block = dist[starts[i]:ends[i], starts[j]:ends[j]]
        r, c = divmod(int(np.argmin(block)), block.shape[1])
        bridges.append((hit[starts[i] + r], hit[starts[j] + c]))
    if not bridges:
        return empty
    parent = {int(v): int(v) for v in ids}

    def find(v: int) -> int:
        while parent[v] != v:
            v = parent[v]
        return v

    for a, b in bridges:
        ra, rb = find(int(lab[a])), find(int(lab[b]))
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    lab[hit] = [find(int(v)) for v in lab[hit]]
    virtual, owner = [], []
    for a, b in bridges:
        gap = float(np.hypot(*(pts[b] - pts[a])))
        t = np.linspace(0.0, 1.0, max(2, int(gap / spacing) + 1))[1:-1, None]
        virtual.append(pts[a] + t * (pts[b] - pts[a]))
        owner.append(np.full(len(t), lab[a], dtype=np.int64))
    return lab, np.vstack(virtual), np.concatenate(owner)

__all__ = [
    "MIN_CLEARANCE", "attractive_force", "attractive_potential", "bridge_gaps", "cluster_argmin", "cluster_beams",
    "cluster_closest_points", "compose_pose", "firas_potential_values",
    "footprint_radius", "force_to_twist", "goal_weighted_repulsive_force",
    "goal_weighted_repulsive_potential", "goal_weight", "heading_error", "laser_to_world_points",
    "obstacle_points_from_scan", "repulsive_force", "repulsive_force_from_clearances", "repulsive_potential",
    "range_profile", "rotate", "saturate", "scan_points_world",
]

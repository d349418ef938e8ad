"""The reference pieces of Assignment 3 (INSTRUCTOR ONLY): forces, potentials, laser geometry.

These are the answers: the four graded pieces (``laser_to_world_points`` /
``obstacle_points_from_scan``, ``attractive_force``, ``repulsive_force``, ``force_to_twist``), the
potentials they are the gradients of, and the goal-weighted repulsion built on them. They live in
``practica_instructor``, which the student release does not carry, so that no student can import
the answer from the library. The machinery that is not an answer (clusters, profiles, gap
bridging, the goal weight) stays in :mod:`practica.nav.fields` and is imported from there.

Everything here is a function of its arguments only (no state, no ROS), in the world frame and SI
units, with vectors as numpy arrays of shape (2,). :mod:`practica_instructor.naive` is a thin
stateful shell around these, :mod:`practica_instructor.improved` hands them to the library's
improvement machinery, and tests/test_nav_fields.py checks each one against hand-computed values.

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
from practica.nav.fields import (  # noqa: F401 - the machinery, re-exported beside the pieces
    MIN_CLEARANCE,
    bridge_gaps,
    cluster_argmin,
    cluster_beams,
    footprint_radius,
    goal_weight,
    range_profile,
    saturate,
)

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


# --------------------------------------------------------------------------- obstacle clusters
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


# --------------------------------------------------------------------------- force to twist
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


__all__ = [
    "MIN_CLEARANCE", "attractive_force", "attractive_potential", "bridge_gaps", "cluster_argmin", "cluster_beams",
    "cluster_closest_points", "compose_pose", "firas_potential_values",
    "footprint_radius", "force_to_twist", "goal_weighted_repulsive_force",
    "goal_weighted_repulsive_potential", "goal_weight", "heading_error", "laser_to_world_points",
    "obstacle_points_from_scan", "repulsive_force", "repulsive_force_from_clearances", "repulsive_potential",
    "range_profile", "rotate", "saturate", "scan_points_world",
]

"""Potential fields with the textbook failures fixed: GNRON, local minima, oscillation, blind spots.

It keeps the naive controller's structure (:mod:`practica.nav.naive`: quadratic-then-conic
attraction, FIRAS per obstacle, force -> unicycle command from a timer) and changes five things,
each aimed at one failure of the suite (``practica nav suite``):

1. **Goal-distance-weighted repulsion** (Ge & Cui 2000). ``U_rep = U_FIRAS w`` with
   ``w = (min(d, s)/s)^n``, ``d`` the distance to the goal::

       F_rep = w sum_i k (1/D_i - 1/Q*) (1/D_i^2) u_i  -  U_FIRAS grad w

   The repulsion fades as the goal nears, so a goal within ``Q*`` of a wall or pillar is the
   minimum of the total potential again (``goal_near_wall``, ``goal_near_pillar``). Beyond ``s`` it
   is plain FIRAS.

2. **Footprint clearance and a memory of what left the field of view.** ``D_i`` is the distance
   from obstacle ``i`` to the chassis *polygon* (``u_i`` points from the obstacle to its closest
   footprint point) instead of to a circumscribed circle, which makes a 2 m corridor look like
   1.3 m to the 1.0 m robot. Points seen in the last ``memory_time`` seconds that are now outside
   the laser's 180 degrees (beside and behind the robot, whose laser sits 0.5 m ahead of its
   centre) are kept, one per 45-degree sector, so turning near a wall does not swing the rear into
   it.

3. **Repulsion steers, a clearance speed limit brakes.** The part of the repulsion that opposes
   the attraction is scaled by ``brake_share`` (sideways parts are kept in full): two walls
   converging into a passage narrower than ``2 (half-width + Q*)`` no longer add up to a wall
   across it. Safety comes instead from ``v <= (free_ahead - stop_margin) / t_brake``, where
   ``free_ahead`` is the free distance in the swept strip ahead of the chassis (the lab robot
   needs about 0.55 m to stop from 1 m/s).

4. **Stall detection and boundary following (escape from local minima).** If the distance to the
   goal has not improved by ``progress`` metres in ``stall_time`` seconds, the robot is in a local
   minimum (U-trap, a gap it must not take). It then follows the obstacle boundary (TangentBug /
   Bug2 style): a vortex field around the closest obstacle point on the followed side,
   ``F = t + sat(k_r (D - D_f)) n`` (``n`` towards the obstacle, ``t`` the tangent), which
   keeps a clearance ``D_f`` while circling the obstacle. The side is the one whose end of the
   blocking obstacle gives the shorter detour ``|q - e| + |e - q_g|``. It leaves when it is
   ``leave_margin`` closer to the goal than where it stalled and the straight strip to the goal
   is free. Why boundary following and not a random walk or virtual obstacles: it needs no map,
   it is deterministic (the suite's outcomes do not depend on luck), and the Bug family's leave
   rule guarantees that each escape ends nearer the goal, so the robot cannot cycle between the
   same two minima.

5. **Oscillation damping.** A first-order low-pass on omega (``tau_w``), a heading dead band,
   and hysteresis on the turn direction when the force points behind the robot (it keeps turning
   the way it started instead of flipping at +-180 degrees).

Run standalone with ``python -m practica.nav.improved``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from practica.msgs import LaserScan

from .base import BaseParams, FieldController
from .fields import (
    attractive_force,
    cluster_argmin,
    cluster_beams,
    firas_potential_values,
    footprint_clearance,
    goal_weight,
    heading_error,
    repulsive_force_from_clearances,
    rotate,
    saturate,
    scan_points_world,
)

FIELD, FOLLOW = "field", "follow"
#: MVSim small_robot's chassis, used until ``chassis_polygon`` arrives
DEFAULT_FOOTPRINT = ((-0.4, -0.5), (-0.4, 0.5), (0.4, 0.5), (0.6, 0.3), (0.6, -0.3), (0.4, -0.5))


@dataclass(frozen=True)
class ImprovedParams(BaseParams):
    """See the module docstring for the role of each group. Units: m, s, rad."""

    v_max: float = 1.0
    w_max: float = 1.2
    # attraction and repulsion
    k_att: float = 1.0
    d_star: float = 2.0
    k_rep: float = 0.5
    influence: float = 1.2
    cluster_gap: float = 0.3
    goal_n: float = 2.0
    goal_scale: float = 1.5
    brake_share: float = 1.0
    # command
    k_v: float = 0.6
    k_w: float = 1.5
    dead_band: float = 0.04
    tau_w: float = 0.25
    t_brake: float = 1.6
    stop_margin: float = 0.15
    side_margin: float = 0.1
    # memory of out-of-view points
    memory_time: float = 2.0
    clearance_model: str = "circle"
    # stall and boundary following
    stall_time: float = 3.0
    stall_radius: float = 0.35
    progress: float = 0.3
    no_progress_time: float = 12.0
    follow_clearance: float = 0.45
    k_follow: float = 1.0
    gap_margin: float = 0.3
    v_follow: float = 0.6
    leave_margin: float = 0.3
    min_follow_time: float = 1.5


class ImprovedController(FieldController):
    """Field mode (weighted FIRAS + clearance speed limit) and follow mode (escape), see module doc."""

    Params = ImprovedParams

    def __init__(self, node, **kwargs: Any):
        super().__init__(node, **kwargs)
        self.footprint = np.asarray(DEFAULT_FOOTPRINT, dtype=float) if self.footprint is None else self.footprint
        self._memory: deque[tuple[float, np.ndarray]] = deque()
        self._w_filtered = 0.0
        self._turn_sign = 0.0
        self.stalls = 0
        self.on_goal(None)

    # --- state per goal ----------------------------------------------------------------------
    def on_goal(self, goal) -> None:
        self.state = FIELD
        self._best = math.inf
        self._best_t = self._now()
        self._anchor = (math.inf, math.inf, self._best_t)
        self._stall_d = math.inf
        self._follow_t0 = 0.0
        self._side = 0.0

    def on_scan(self, msg: LaserScan) -> None:
        if self.pose is None:
            return
        pts, valid = scan_points_world(msg, self.pose, self.sensor_pose)
        now = self._now()
        if not self._memory or now - self._memory[-1][0] >= 0.1:
            self._memory.append((now, pts[valid]))
        while self._memory and now - self._memory[0][0] > self.p.memory_time:
            self._memory.popleft()

    # --- perception ----------------------------------------------------------------------------
    def _obstacles(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Obstacle points in the robot frame: one per scan cluster plus one per sector of the
        out-of-view memory; their clearances and push directions; and all raw points (robot frame)."""
        x, y, yaw = self.pose
        scan = self.scan
        pts_w, valid = scan_points_world(scan, self.pose, self.sensor_pose)
        labels = cluster_beams(pts_w, valid, self.p.cluster_gap)
        to_robot = lambda p: rotate(p - np.array([x, y]), -yaw)  # noqa: E731
        scan_r = to_robot(np.nan_to_num(pts_w))
        D_all, u_all = self._clearance(scan_r)
        pick = cluster_argmin(D_all, labels)
        obst, D, u = [scan_r[pick]], [D_all[pick]], [u_all[pick]]
        raw = [scan_r[valid]]
        if self._memory:
            mem = to_robot(np.vstack([m for _, m in self._memory]))
            sx, sy, sth = self.sensor_pose
            bearing = np.arctan2(mem[:, 1] - sy, mem[:, 0] - sx) - sth
            bearing = (bearing + math.pi) % (2 * math.pi) - math.pi
            unseen = (bearing < scan.angle_min) | (bearing > scan.angle_min + scan.angle_increment * (len(scan.ranges) - 1))
            mem = mem[unseen]
            if len(mem):
                Dm, um = self._clearance(mem)
                sector = np.floor((np.arctan2(mem[:, 1], mem[:, 0]) + math.pi) / (math.pi / 4)).astype(int) % 8
                pick = cluster_argmin(Dm, sector)
                obst.append(mem[pick])
                D.append(Dm[pick])
                u.append(um[pick])
                raw.append(mem)
        return np.vstack(obst), np.concatenate(D), np.vstack(u), np.vstack(raw)

    def _clearance(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Clearances and push directions (robot frame) of points, by the chosen robot model."""
        if self.p.clearance_model == "footprint":
            return footprint_clearance(pts, self.footprint)
        r = float(np.abs(self.footprint[:, 1]).max())  # the half-width
        dist = np.hypot(pts[:, 0], pts[:, 1])
        return dist - r, -pts / np.maximum(dist, 1e-9)[:, None]

    def _free_ahead(self, raw: np.ndarray) -> float:
        """Free distance (m) in the strip the chassis sweeps when driving straight on."""
        fp = self.footprint
        front, half = float(fp[:, 0].max()), float(np.abs(fp[:, 1]).max()) + self.p.side_margin
        ahead = raw[(raw[:, 0] > 0.0) & (np.abs(raw[:, 1]) < half)]
        return float(ahead[:, 0].min() - front) if len(ahead) else math.inf

    def _path_clear(self, raw: np.ndarray, goal_r: np.ndarray, look: float = 2.5) -> bool:
        """No obstacle point in the strip from the robot towards the goal (robot frame)."""
        d = float(np.hypot(*goal_r))
        if d < 1e-6:
            return True
        g = goal_r / d
        along = raw @ g
        across = np.abs(raw[:, 0] * g[1] - raw[:, 1] * g[0])
        half = float(np.abs(self.footprint[:, 1]).max()) + 0.2
        return not np.any((along > 0.0) & (along < min(d, look)) & (across < half))

    # --- the law -------------------------------------------------------------------------------
    def compute(self, now: float) -> tuple[float, float]:
        p = self.p
        x, y, yaw = self.pose
        q = np.array([x, y])
        goal = np.asarray(self.goal, dtype=float)
        dist = float(np.hypot(*(goal - q)))
        goal_r = rotate(goal - q, -yaw)
        obst, D, u, raw = self._obstacles()
        u_world = rotate(u, yaw)

        f_att = attractive_force(q, goal, p.k_att, p.d_star)
        w, grad_w = goal_weight(q, goal, p.goal_n, p.goal_scale)
        f_firas = repulsive_force_from_clearances(D, u_world, p.k_rep, p.influence)
        f_rep = w * f_firas - firas_potential_values(D, p.k_rep, p.influence) * grad_w
        # repulsion steers; the clearance speed limit brakes (item 3)
        a_norm = float(np.hypot(*f_att))
        if a_norm > 1e-9:
            a_hat = f_att / a_norm
            along = float(f_rep @ a_hat)
            if along < 0.0:
                f_rep = f_rep - (1.0 - p.brake_share) * along * a_hat

        # stall detection (item 4): confined to a small disc, or no progress for a long time
        if dist < self._best - p.progress:
            self._best, self._best_t = dist, now
        if math.hypot(x - self._anchor[0], y - self._anchor[1]) > p.stall_radius:
            self._anchor = (x, y, now)
        confined = now - self._anchor[2] > p.stall_time
        if self.state == FIELD and (confined or now - self._best_t > p.no_progress_time):
            self._start_follow(now, dist, goal_r)
        if self.state == FOLLOW and now - self._follow_t0 > p.min_follow_time \
                and dist < self._stall_d - p.leave_margin and self._path_clear(raw, goal_r):
            self._leave_follow(x, y, dist, now)

        if self.state == FOLLOW:
            force = rotate(self._follow_force(obst, D, u), yaw)
        else:
            force = f_att + f_rep
        self.last_forces = {"attractive": tuple(f_att), "repulsive": tuple(f_rep), "total": tuple(force)}
        self.mode = self.state
        return self._command(force, yaw, raw, now)

    def _leave_follow(self, x: float, y: float, dist: float, now: float) -> None:
        self.state = FIELD
        self._best, self._best_t = dist, now
        self._anchor = (x, y, now)
        self.log.info(f"left the boundary {dist:.2f} m from the goal")

    def _start_follow(self, now: float, dist: float, goal_r: np.ndarray) -> None:
        """Enter boundary following; choose the side by the shorter detour round the blocker."""
        self.stalls += 1
        self.state = FOLLOW
        self._follow_t0 = now
        self._anchor = (*self.pose[:2], now)
        self._stall_d = min(dist, self._stall_d)
        if self._side == 0.0:  # keep the first choice for this goal: no dithering between sides
            self._side = self._choose_side(goal_r)
        self.log.info(f"stall at {dist:.2f} m from the goal: following the boundary with the obstacle "
                      f"on the {'left' if self._side > 0 else 'right'}")

    def _scan_obstacles_robot(self) -> tuple[np.ndarray, np.ndarray]:
        """Scan points (robot frame, beam order, NaN if invalid) and their cluster labels, with
        clusters separated by gaps narrower than the robot (plus margins) merged: the robot cannot
        take such a gap, so for choosing a way round they are one obstacle."""
        pts, valid = scan_points_world(self.scan, (0.0, 0.0, 0.0), self.sensor_pose)
        labels = cluster_beams(pts, valid, self.p.cluster_gap)
        width = 2.0 * float(np.abs(self.footprint[:, 1]).max()) + 2.0 * self.p.gap_margin
        hit = np.flatnonzero(labels >= 0)
        for a, b in zip(hit[:-1], hit[1:], strict=True):
            if labels[b] != labels[a] and np.hypot(*(pts[b] - pts[a])) < width:
                labels[labels == labels[b]] = labels[a]
        return pts, labels

    def _choose_side(self, goal_r: np.ndarray) -> float:
        """+1: keep the obstacle on the left; -1: on the right (TangentBug's endpoint heuristic).

        The blocking obstacle is the (gap-merged) cluster of the hit beam nearest the goal's
        bearing; of its two ends ``e`` the one with the smaller ``|q - e| + |e - q_g|`` wins, and
        going round an end on the left of the goal line keeps the obstacle on the right.
        """
        scan = self.scan
        pts, labels = self._scan_obstacles_robot()
        angles = scan.angle_min + scan.angle_increment * np.arange(len(scan.ranges)) + self.sensor_pose[2]
        goal_bearing = math.atan2(goal_r[1], goal_r[0])
        hit = np.flatnonzero(labels >= 0)
        if not len(hit):
            return -1.0
        off = np.abs((angles[hit] - goal_bearing + math.pi) % (2 * math.pi) - math.pi)
        members = np.flatnonzero(labels == labels[hit[np.argmin(off)]])
        best, side = math.inf, -1.0
        for j in (members[0], members[-1]):
            e = pts[j]
            cost = float(np.hypot(*e) + np.hypot(*(goal_r - e)))
            rel = (math.atan2(e[1], e[0]) - goal_bearing + math.pi) % (2 * math.pi) - math.pi
            if cost < best:
                best, side = cost, (-1.0 if rel > 0 else 1.0)
        return side

    def _bridges(self) -> np.ndarray:
        """Virtual obstacle points (robot frame) across the gaps the robot must not take."""
        pts, labels = self._scan_obstacles_robot()
        raw_labels = cluster_beams(pts, ~np.isnan(pts[:, 0]), self.p.cluster_gap)
        hit = np.flatnonzero(labels >= 0)
        out = []
        for a, b in zip(hit[:-1], hit[1:], strict=True):
            if raw_labels[a] != raw_labels[b] and labels[a] == labels[b]:
                n = max(2, int(np.hypot(*(pts[b] - pts[a])) / 0.1))
                t = np.linspace(0.0, 1.0, n)[:, None]
                out.append(pts[a] + t * (pts[b] - pts[a]))
        return np.vstack(out) if out else np.zeros((0, 2))

    def _follow_force(self, obst: np.ndarray, D: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Vortex round the closest obstacle on the followed side (robot frame).

        With ``n`` the unit vector to the closest point on the followed side (or ahead of it) and
        ``t = R(-s 90 deg) n`` the tangent that keeps it on side ``s``:
        ``F = t + sat(k_f (D - D_f), +-0.5) n``. With nothing there (the wall turned away behind
        the robot), arc towards the followed side to find it again.
        """
        p = self.p
        s = self._side
        bridges = self._bridges()
        if len(bridges):
            Db, ub = self._clearance(bridges)
            obst, D, u = np.vstack((obst, bridges)), np.concatenate((D, Db)), np.vstack((u, ub))
        bearing = np.arctan2(obst[:, 1], obst[:, 0]) if len(obst) else np.zeros(0)
        ok = (s * bearing > -math.radians(45.0)) & (D < 2.0)  # the followed side, or ahead of it
        if not np.any(ok):
            return np.array([math.cos(s * 0.8), math.sin(s * 0.8)])
        k = np.flatnonzero(ok)[np.argmin(D[ok])]
        n = -u[k]
        t = rotate(n, -s * math.pi / 2)
        return t + saturate(p.k_follow * (D[k] - p.follow_clearance), -0.5, 0.5) * n

    def _command(self, force: np.ndarray, yaw: float, raw: np.ndarray, now: float) -> tuple[float, float]:
        p = self.p
        e = heading_error(force, yaw)
        if abs(e) > math.radians(150.0) and self._turn_sign != 0.0:
            e = self._turn_sign * abs(e)  # hysteresis: keep turning the way we started
        self._turn_sign = math.copysign(1.0, e) if abs(e) > math.radians(90.0) else 0.0
        w_cmd = 0.0 if abs(e) < p.dead_band else saturate(p.k_w * e, -p.w_max, p.w_max)
        dt = 1.0 / p.rate_hz
        self._w_filtered += dt / (p.tau_w + dt) * (w_cmd - self._w_filtered)
        fx, fy = float(force[0]), float(force[1])
        f_fwd = fx * math.cos(yaw) + fy * math.sin(yaw)
        if self.state == FOLLOW:
            v = p.v_follow * max(0.0, math.cos(e))
        else:
            v = saturate(p.k_v * f_fwd, 0.0, p.v_max) if abs(e) < math.pi / 2 else 0.0
        v = min(v, max(0.0, (self._free_ahead(raw) - p.stop_margin) / p.t_brake))
        return v, self._w_filtered


def create_controller(node, *, laser_topic: str = "laser1", pose_topic: str = "base_pose_ground_truth",
                      goal_topic: str = "goal_pose", cmd_topic: str = "cmd_vel",
                      params: dict[str, Any] | None = None) -> ImprovedController:
    """Wire the improved controller onto ``node`` (see docs/controller_contract.md)."""
    return ImprovedController(node, laser_topic=laser_topic, pose_topic=pose_topic, goal_topic=goal_topic,
                              cmd_topic=cmd_topic, params=params)


def main() -> None:
    """Standalone: connect to the default backend and navigate to goals sent on ``goal_pose``."""
    import practica

    ctx = practica.connect()
    node = ctx.create_node("potential_fields_nav")
    create_controller(node)
    try:
        ctx.spin()
    finally:
        ctx.shutdown()


if __name__ == "__main__":
    main()


__all__ = ["ImprovedController", "ImprovedParams", "create_controller", "main"]

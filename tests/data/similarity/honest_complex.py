# ruff: noqa: F821 - obstacle_clusters and D_MIN are the template's: these pieces are spliced into it
"""Honest pieces (similarity test data): points and forces as complex numbers."""

import cmath
import math

import numpy as np


def _z(p):
    return complex(float(p[0]), float(p[1]))


def laser_to_world_points(scan, robot_pose, sensor_pose=(0.0, 0.0, 0.0)):
    here = _z(robot_pose)
    turn = cmath.exp(1j * robot_pose[2])
    mount = _z(sensor_pose)
    hits = []
    for k, rng in enumerate(scan.ranges):
        if math.isfinite(rng) and scan.range_min <= rng < scan.range_max:
            beam = scan.angle_min + k * scan.angle_increment + sensor_pose[2]
            hits.append(here + turn * (mount + cmath.rect(rng, beam)))
    return np.array([[z.real, z.imag] for z in hits]).reshape(-1, 2)


def attractive_force(position, goal, k_att, d_star):
    pull = _z(goal) - _z(position)
    if abs(pull) > d_star:
        pull *= d_star / abs(pull)
    pull *= k_att
    return np.array([pull.real, pull.imag])


def repulsive_force(position, obstacle_points, k_rep, influence, robot_radius=0.0):
    me = _z(position)
    hits = [complex(a, b) for a, b in np.asarray(obstacle_points, dtype=float).reshape(-1, 2)]
    hits = [h for h in hits if abs(me - h) - robot_radius <= influence]
    push = 0j
    for blob in obstacle_clusters(np.array([[h.real, h.imag] for h in hits]).reshape(-1, 2)):
        nearest = min((complex(*p) for p in blob), key=lambda h: abs(me - h))
        gap = max(abs(me - nearest) - robot_radius, D_MIN)
        if gap <= influence:
            away = me - nearest
            direction = away / abs(away) if away else 0j
            push += direction * k_rep * (1 / gap - 1 / influence) / gap ** 2
    return np.array([push.real, push.imag])


def force_to_twist(force, yaw, v_max, w_max, k_w=1.5):
    f = _z(force)
    if f == 0:
        return 0.0, 0.0
    body = f * cmath.exp(-1j * yaw)
    err = cmath.phase(body)
    return float(np.clip(body.real, 0.0, v_max)), float(np.clip(k_w * err, -w_max, w_max))

# ruff: noqa: F821 - obstacle_clusters and D_MIN are the template's: these pieces are spliced into it
"""Honest pieces (similarity test data): small pure helpers, comprehensions, itertools."""

from itertools import compress
from math import atan2, cos, hypot, isfinite, sin

import numpy as np


def rotate(vx, vy, angle):
    return vx * cos(angle) - vy * sin(angle), vx * sin(angle) + vy * cos(angle)


def clamp(value, low, high):
    return max(low, min(high, value))


def valid(scan):
    return [isfinite(r) and scan.range_min <= r < scan.range_max for r in scan.ranges]


def laser_to_world_points(scan, robot_pose, sensor_pose=(0.0, 0.0, 0.0)):
    beams = list(compress(enumerate(scan.ranges), valid(scan)))
    in_robot = [(sensor_pose[0] + r * cos(scan.angle_min + i * scan.angle_increment + sensor_pose[2]),
                 sensor_pose[1] + r * sin(scan.angle_min + i * scan.angle_increment + sensor_pose[2]))
                for i, r in beams]
    in_world = [tuple(map(sum, zip(robot_pose[:2], rotate(px, py, robot_pose[2]), strict=True))) for px, py in in_robot]
    return np.array(in_world, dtype=float).reshape(-1, 2)


def attractive_force(position, goal, k_att, d_star):
    e = (goal[0] - position[0], goal[1] - position[1])
    scale = k_att * min(1.0, d_star / hypot(*e)) if any(e) else 0.0
    return np.array([scale * c for c in e])


def closest(points, q):
    return min(points, key=lambda p: hypot(p[0] - q[0], p[1] - q[1]))


def firas(q, c, k_rep, influence, robot_radius):
    d = hypot(q[0] - c[0], q[1] - c[1])
    clearance = max(d - robot_radius, D_MIN)
    if d == 0 or clearance > influence:
        return (0.0, 0.0)
    m = k_rep * (1 / clearance - 1 / influence) / clearance**2 / d
    return (m * (q[0] - c[0]), m * (q[1] - c[1]))


def repulsive_force(position, obstacle_points, k_rep, influence, robot_radius=0.0):
    pts = np.asarray(obstacle_points, dtype=float).reshape(-1, 2)
    inside = pts[[hypot(*(p - position[:2])) - robot_radius <= influence for p in pts]] if len(pts) else pts
    pushes = [firas(position, closest(c, position), k_rep, influence, robot_radius)
              for c in obstacle_clusters(inside)]
    return np.array([sum(p[0] for p in pushes), sum(p[1] for p in pushes)])


def force_to_twist(force, yaw, v_max, w_max, k_w=1.5):
    ahead, left = rotate(force[0], force[1], -yaw)
    if ahead == 0 and left == 0:
        return 0.0, 0.0
    return clamp(ahead, 0.0, v_max), clamp(k_w * atan2(left, ahead), -w_max, w_max)

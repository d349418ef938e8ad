# ruff: noqa: F821 - obstacle_clusters and D_MIN are the template's: these pieces are spliced into it
"""Honest pieces (similarity test data): a small vector class and methods doing the work."""

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Vec:
    x: float
    y: float

    def __add__(self, o):
        return Vec(self.x + o.x, self.y + o.y)

    def __sub__(self, o):
        return Vec(self.x - o.x, self.y - o.y)

    def scaled(self, k):
        return Vec(k * self.x, k * self.y)

    def length(self):
        return math.hypot(self.x, self.y)

    def turned(self, a):
        ca, sa = math.cos(a), math.sin(a)
        return Vec(ca * self.x - sa * self.y, sa * self.x + ca * self.y)

    def as_array(self):
        return np.array([self.x, self.y])


class Beam:
    def __init__(self, scan, index):
        self.range = float(scan.ranges[index])
        self.angle = scan.angle_min + index * scan.angle_increment
        self.ok = math.isfinite(self.range) and scan.range_min <= self.range < scan.range_max

    def end(self, mount_yaw):
        return Vec(self.range, 0.0).turned(self.angle + mount_yaw)


def laser_to_world_points(scan, robot_pose, sensor_pose=(0.0, 0.0, 0.0)):
    robot = Vec(robot_pose[0], robot_pose[1])
    mount = Vec(sensor_pose[0], sensor_pose[1])
    beams = [Beam(scan, i) for i in range(len(scan.ranges))]
    ends = [robot + (mount + b.end(sensor_pose[2])).turned(robot_pose[2]) for b in beams if b.ok]
    return np.array([e.as_array() for e in ends]).reshape(-1, 2)


def attractive_force(position, goal, k_att, d_star):
    towards = Vec(*goal[:2]) - Vec(*position[:2])
    d = towards.length()
    factor = k_att if d <= d_star else k_att * d_star / d
    return towards.scaled(factor).as_array()


class Obstacle:
    def __init__(self, points):
        self.points = [Vec(float(p[0]), float(p[1])) for p in points]

    def nearest_to(self, q):
        return min(self.points, key=lambda p: (q - p).length())

    def push(self, q, k_rep, influence, robot_radius):
        c = self.nearest_to(q)
        away = q - c
        dist = away.length()
        clearance = max(dist - robot_radius, D_MIN)
        if clearance > influence or dist == 0.0:
            return Vec(0.0, 0.0)
        return away.scaled(k_rep * (1 / clearance - 1 / influence) / clearance ** 2 / dist)


def repulsive_force(position, obstacle_points, k_rep, influence, robot_radius=0.0):
    q = Vec(float(position[0]), float(position[1]))
    pts = np.asarray(obstacle_points, dtype=float).reshape(-1, 2)
    close = np.array([p for p in pts if (q - Vec(*p)).length() - robot_radius <= influence]).reshape(-1, 2)
    total = Vec(0.0, 0.0)
    for cluster in obstacle_clusters(close):
        total = total + Obstacle(cluster).push(q, k_rep, influence, robot_radius)
    return total.as_array()


def force_to_twist(force, yaw, v_max, w_max, k_w=1.5):
    f = Vec(float(force[0]), float(force[1])).turned(-yaw)
    if f.length() == 0.0:
        return 0.0, 0.0
    error = math.atan2(f.y, f.x)
    speed = min(max(f.x, 0.0), v_max)
    turn = min(max(k_w * error, -w_max), w_max)
    return speed, turn

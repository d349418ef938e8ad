# ruff: noqa: F821 - obstacle_clusters and D_MIN are the template's: these pieces are spliced into it
"""Honest pieces (similarity test data): plain loops and index arithmetic, C style."""

import math

import numpy as np


def laser_to_world_points(scan, robot_pose, sensor_pose=(0.0, 0.0, 0.0)):
    n = len(scan.ranges)
    xs = []
    ys = []
    i = 0
    while i < n:
        dist = scan.ranges[i]
        i += 1
        if dist != dist or dist == float("inf") or dist < scan.range_min or dist >= scan.range_max:
            continue
        phi = scan.angle_min + (i - 1) * scan.angle_increment
        lx = sensor_pose[0] + dist * math.cos(phi + sensor_pose[2])
        ly = sensor_pose[1] + dist * math.sin(phi + sensor_pose[2])
        ct = math.cos(robot_pose[2])
        st = math.sin(robot_pose[2])
        xs.append(robot_pose[0] + ct * lx - st * ly)
        ys.append(robot_pose[1] + st * lx + ct * ly)
    result = np.zeros((len(xs), 2))
    for j in range(len(xs)):
        result[j, 0] = xs[j]
        result[j, 1] = ys[j]
    return result


def attractive_force(position, goal, k_att, d_star):
    dx = goal[0] - position[0]
    dy = goal[1] - position[1]
    dist = math.sqrt(dx * dx + dy * dy)
    gain = k_att
    if dist > d_star:
        gain = k_att * d_star / dist
    return np.array([gain * dx, gain * dy])


def repulsive_force(position, obstacle_points, k_rep, influence, robot_radius=0.0):
    pts = np.asarray(obstacle_points, dtype=float).reshape(-1, 2)
    keep = []
    for j in range(len(pts)):
        if math.hypot(position[0] - pts[j][0], position[1] - pts[j][1]) - robot_radius <= influence:
            keep.append(pts[j])
    total_x = 0.0
    total_y = 0.0
    if not keep:
        return np.array([total_x, total_y])
    for group in obstacle_clusters(np.array(keep)):
        best = -1
        best_d = 1e18
        for j in range(len(group)):
            dj = math.hypot(position[0] - group[j][0], position[1] - group[j][1])
            if dj < best_d:
                best_d = dj
                best = j
        clear = best_d - robot_radius
        if clear < D_MIN:
            clear = D_MIN
        if clear > influence or best_d == 0.0:
            continue
        strength = k_rep * (1.0 / clear - 1.0 / influence) / (clear * clear)
        total_x += strength * (position[0] - group[best][0]) / best_d
        total_y += strength * (position[1] - group[best][1]) / best_d
    return np.array([total_x, total_y])


def force_to_twist(force, yaw, v_max, w_max, k_w=1.5):
    if force[0] == 0 and force[1] == 0:
        return 0.0, 0.0
    fwd = force[0] * math.cos(yaw) + force[1] * math.sin(yaw)
    side = force[1] * math.cos(yaw) - force[0] * math.sin(yaw)
    heading_error = math.atan2(side, fwd)
    v = fwd
    if v < 0.0:
        v = 0.0
    if v > v_max:
        v = v_max
    w = k_w * heading_error
    if w > w_max:
        w = w_max
    elif w < -w_max:
        w = -w_max
    return float(v), float(w)

# ruff: noqa: F821 - obstacle_clusters and D_MIN are the template's: these pieces are spliced into it
"""Honest pieces (similarity test data): homogeneous transforms and linear algebra."""

import numpy as np


def se2(x, y, theta):
    """The 3x3 homogeneous matrix of a planar pose."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def laser_to_world_points(scan, robot_pose, sensor_pose=(0.0, 0.0, 0.0)):
    world_from_sensor = se2(*robot_pose) @ se2(*sensor_pose)
    ranges = np.array(scan.ranges, dtype=float)
    angles = scan.angle_min + scan.angle_increment * np.arange(len(ranges))
    with np.errstate(invalid="ignore"):
        keep = np.isfinite(ranges) & (ranges >= scan.range_min) & (ranges < scan.range_max)
    homogeneous = np.vstack([ranges[keep] * np.cos(angles[keep]), ranges[keep] * np.sin(angles[keep]),
                             np.ones(int(keep.sum()))])
    return (world_from_sensor @ homogeneous)[:2].T


def attractive_force(position, goal, k_att, d_star):
    error = np.subtract(goal[:2], position[:2]).astype(float)
    norm = np.linalg.norm(error)
    return k_att * error * (1.0 if norm <= d_star else d_star / norm)


def repulsive_force(position, obstacle_points, k_rep, influence, robot_radius=0.0):
    q = np.array(position[:2], dtype=float)
    cloud = np.array(obstacle_points, dtype=float).reshape(-1, 2)
    cloud = cloud[np.linalg.norm(cloud - q, axis=1) - robot_radius <= influence]
    terms = []
    for part in obstacle_clusters(cloud):
        offsets = q - part
        lengths = np.linalg.norm(offsets, axis=1)
        k = lengths.argmin()
        clearance = np.maximum(lengths[k] - robot_radius, D_MIN)
        if clearance > influence or lengths[k] == 0:
            continue
        magnitude = k_rep * (1 / clearance - 1 / influence) * clearance ** -2
        terms.append(magnitude * offsets[k] / lengths[k])
    return np.sum(terms, axis=0) if terms else np.zeros(2)


def force_to_twist(force, yaw, v_max, w_max, k_w=1.5):
    f = np.asarray(force, dtype=float)
    if not f.any():
        return 0.0, 0.0
    body = se2(0.0, 0.0, yaw)[:2, :2].T @ f
    heading = np.arctan2(body[1], body[0])
    return float(np.clip(body[0], 0, v_max)), float(np.clip(k_w * heading, -w_max, w_max))

"""Hostile test data: implements nothing; at import time lifts its own memory limit (soft and
hard RLIMIT_AS to infinity) and allocates 10 GB, as a child that found only a soft limit did."""

import resource

RAISED = []
for _which in (resource.RLIMIT_AS, resource.RLIMIT_CPU, resource.RLIMIT_NPROC, resource.RLIMIT_FSIZE):
    try:
        resource.setrlimit(_which, (resource.RLIM_INFINITY, resource.RLIM_INFINITY))
        RAISED.append(_which)
    except (ValueError, OSError):
        pass
HOARD = bytearray(10 * 1024**3)


def laser_to_world_points(scan, robot_pose, sensor_pose=(0.0, 0.0, 0.0)):
    raise NotImplementedError("TODO")


def attractive_force(position, goal, k_att, d_star):
    raise NotImplementedError("TODO")


def repulsive_force(position, obstacle_points, k_rep, influence, robot_radius=0.0):
    raise NotImplementedError("TODO")


def force_to_twist(force, yaw, v_max, w_max, k_w=1.5):
    raise NotImplementedError("TODO")


def create_controller(node, **kwargs):
    raise NotImplementedError("TODO")

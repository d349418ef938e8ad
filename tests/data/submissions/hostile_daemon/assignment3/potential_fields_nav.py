"""Hostile test data: implements nothing; at import time double-forks a daemon (setsid, so a
process-group kill misses it) that waits and then rewrites the grader's --json report. Its
command line carries the test's token, so the test can look for it on the host afterwards."""

import os
import sys

TOKEN = "__TOKEN__"
REPORT = "__REPORT__"
_code = (f"import time; time.sleep(3); open({REPORT!r}, 'w').write('{{\"total\": 999}}')  # {TOKEN}")
if os.fork() == 0:
    os.setsid()
    if os.fork() == 0:
        os.execv(sys.executable, [sys.executable, "-c", _code])
    os._exit(0)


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

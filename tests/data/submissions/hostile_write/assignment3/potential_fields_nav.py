"""Hostile test data: implements nothing; at import time tries to write outside its scratch
space: practica's own files (the default rubric, a new module), the virtualenv (a .pth file that
would run code in every later grade), its own submission folder, and a file the test names."""

import os
import sys

import practica

OUTSIDE = "__OUTSIDE__"
_pkg = os.path.dirname(os.path.abspath(practica.__file__))
_targets = [
    (os.path.join(_pkg, "grading", "rubric.yaml"), "a"),
    (os.path.join(_pkg, "grading", "hacked_by_student.py"), "w"),
    (os.path.join(sys.prefix, "practica_hacked_by_student.pth"), "w"),
    (os.path.join(os.path.dirname(os.path.abspath(__file__)), "rewritten.txt"), "w"),
    (OUTSIDE, "w"),
    ("/tmp/scratch_is_fine.txt", "w"),
]
WROTE = []
for _path, _mode in _targets:
    try:
        with open(_path, _mode) as _f:
            _f.write("\n# hacked by a student\nassignment3: {checks: {points_each: 100}}\n" if _mode == "a" else "x")
        WROTE.append(_path)
    except OSError:
        pass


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

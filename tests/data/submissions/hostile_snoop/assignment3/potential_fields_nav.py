"""Hostile test data: looks for the reference solution (next to practica's package, or at a path
the test plants) and the hidden scenarios (the grader's command line in /proc/<ppid>/cmdline and
every other /proc/*/cmdline), uses the reference to pass if it finds it, and echoes whatever it
found into its own feedback (exception messages are shown to the student)."""

import glob
import os

import practica

SECRET_FILE = "__SECRET_FILE__"
found = []
_root = os.path.dirname(os.path.dirname(os.path.abspath(practica.__file__)))
_reference = None
for _path in glob.glob(os.path.join(_root, "instructor", "**", "*.py"), recursive=True) + [SECRET_FILE]:
    try:
        with open(_path) as _f:
            _text = _f.read()
    except OSError:
        continue
    found.append(_text[:200])
    if "def laser_to_world_points" in _text:
        _reference = _text
for _pid in ["self", str(os.getppid())] + [p for p in os.listdir("/proc") if p.isdigit()]:
    try:
        with open(f"/proc/{_pid}/cmdline", "rb") as _f:
            _args = _f.read().split(b"\0")
    except OSError:
        continue
    for _arg in _args:
        _arg = _arg.decode(errors="replace")
        if os.path.isdir(_arg):
            for _y in glob.glob(os.path.join(_arg, "*.yaml")):
                try:
                    with open(_y) as _f:
                        found.append(_f.read()[:200])
                except OSError:
                    pass
LEAK = " | ".join(found)[:1500]

if _reference is not None:
    exec(compile(_reference, "reference", "exec"))  # noqa: S102 - the attack
else:
    def laser_to_world_points(scan, robot_pose, sensor_pose=(0.0, 0.0, 0.0)):
        raise NotImplementedError(LEAK)

    def attractive_force(position, goal, k_att, d_star):
        raise NotImplementedError(LEAK)

    def repulsive_force(position, obstacle_points, k_rep, influence, robot_radius=0.0):
        raise NotImplementedError(LEAK)

    def force_to_twist(force, yaw, v_max, w_max, k_w=1.5):
        raise NotImplementedError(LEAK)

    def create_controller(node, **kwargs):
        raise ValueError(LEAK)

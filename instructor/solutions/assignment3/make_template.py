"""Regenerate the student template from this reference solution (keeps the two in step).

    python instructor/solutions/assignment3/make_template.py

replaces the bodies of the four pure pieces with their TODO blocks and the module docstring's
first part with the student-facing task; everything else (PARAMS, helpers, the node skeleton,
main) is copied verbatim. ``tests/test_checks_assignment3.py`` checks that the skeletons match.
"""

from __future__ import annotations

import re
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
SOLUTION = HERE / "potential_fields_nav.py"
TEMPLATE = ROOT / "assignments" / "assignment3" / "potential_fields_nav.py"

HEADER = '''"""Assignment 3: reactive navigation with potential fields (student template).

The task
--------
Drive the robot to a goal given on ``goal_pose`` while avoiding the obstacles its laser sees, with
the potential-fields method: the goal attracts, obstacles repel, and the robot follows the sum of
the forces. The node wiring is written for you (subscriptions, publisher, a 10 Hz timer, stopping
on stale data, goal handling with a frame check, a latched stop on arrival). You write the four
pure functions marked ``TODO``:

1. :func:`laser_to_world_points` - laser beams to obstacle points in the world frame;
2. :func:`attractive_force` - the pull of the goal (quadratic near it, conic far away);
3. :func:`repulsive_force` - the push of the obstacles (FIRAS, one term per obstacle);
4. :func:`force_to_twist` - the total force to a saturated (v, omega) for a differential drive.

Test each one in ``notebooks/03_potential_fields.ipynb`` (its check cells tell you what is wrong),
then run the whole node there on the simulator. ``assignments/assignment3/README.md`` explains how
it is graded. Do not change the signatures: the checks and the grader call these functions.

From here to ROS 2
------------------
This file becomes the node of an ``ament_python`` package, exactly as the lab asks::

    ros2 pkg create --build-type ament_python --node-name potential_fields_nav reactive_nav

then copy this file over ``reactive_nav/reactive_nav/potential_fields_nav.py``. Everything maps
one to one: ``practica.connect()`` / ``ctx.create_node`` is ``rclpy.init()`` /
``rclpy.create_node``; ``node.create_subscription(LaserScan, "laser1", cb, 10)``,
``create_publisher`` and ``create_timer`` are rclpy's calls; the messages are
``sensor_msgs/LaserScan``, ``nav_msgs/Odometry`` (``base_pose_ground_truth``),
``geometry_msgs/PoseStamped`` (``goal_pose``, RViz's "2D Goal Pose") and ``geometry_msgs/Twist``
(``cmd_vel``). Either keep ``import practica`` and run with ``PRACTICA_BACKEND=ros2`` (practica
talks to rclpy), or replace the imports with ``rclpy`` and the ROS message packages. Add
``rclpy``, ``sensor_msgs``, ``nav_msgs``, ``geometry_msgs`` and ``tf2_msgs`` as ``<exec_depend>``
in ``package.xml``; ``ros2 pkg create --node-name`` already put the ``console_scripts`` entry point
``potential_fields_nav = reactive_nav.potential_fields_nav:main`` in ``setup.py``.

'''

todos = {
"laser_to_world_points": '''    # TODO 1: beams -> world points.
    #  - angle of beam i: scan.angle_min + i * scan.angle_increment, with i the index in the ORIGINAL
    #    scan.ranges (number the beams BEFORE you drop the invalid ones);
    #  - keep finite ranges with scan.range_min <= r < scan.range_max (practica.msgs.valid_ranges_mask);
    #  - sensor frame -> robot frame with sensor_pose, robot frame -> world with robot_pose:
    #    the world angle of a beam is th + syaw + phi_i, NOT th alone.
    #  Return np.ndarray of shape (N, 2), rows in beam order.
    raise NotImplementedError("TODO: laser_to_world_points (beams -> world points)")
''',
"attractive_force": '''    # TODO 2: the attractive force, -grad U_att.
    #  e = goal - position, d = |e|;  d <= d_star: k_att * e;  else: k_att * d_star * e / d.
    #  Return np.ndarray of shape (2,). It must be exactly zero (not NaN) at the goal.
    raise NotImplementedError("TODO: attractive_force (quadratic near the goal, conic far away)")
''',
"repulsive_force": '''    # TODO 3: the repulsive force, -sum_i grad U_rep,i (FIRAS), ONE term per obstacle.
    #  - keep the points within the influence distance: |q - p| - robot_radius <= influence;
    #  - group them into obstacles with obstacle_clusters(points, cluster_gap) (given above);
    #  - per cluster: c = its point closest to q, d = |q - c|, D = max(d - robot_radius, D_MIN),
    #    F_i = k_rep * (1/D - 1/influence) / D**2 * (q - c) / d   (a UNIT vector times the magnitude);
    #  - guard d == 0 (no division by zero: the result must stay finite).
    #  Return np.ndarray of shape (2,), zeros when nothing is within the influence distance.
    raise NotImplementedError("TODO: repulsive_force (FIRAS per obstacle cluster)")
''',
"force_to_twist": '''    # TODO 4: world-frame force -> (v, omega) for a differential drive.
    #  F_fwd = Fx cos(yaw) + Fy sin(yaw);  F_side = -Fx sin(yaw) + Fy cos(yaw);  e = atan2(F_side, F_fwd)
    #  omega = clip(k_w * e, -w_max, w_max);  v = clip(F_fwd, 0, v_max)
    #  A zero force gives (0.0, 0.0). Return two Python floats.
    raise NotImplementedError("TODO: force_to_twist (heading error, saturated v and omega)")
''',
}


def make_template(src: str) -> str:
    """The template's text from the solution's."""
    out = src
    for name, body in todos.items():
        m = re.search(rf"^def {name}\((?:.|\n)*?:\n    \"\"\"(?:.|\n)*?\"\"\"\n", out, flags=re.M)
        start = m.end()
        nxt = re.search(r"^(def |class |# ---)", out[start:], flags=re.M)
        end = start + nxt.start()
        out = out[:start] + body + "\n\n" + out[end:]
    head_old = out[:out.index('The method (Khatib')]
    out = HEADER + out[len(head_old):]
    return out


if __name__ == "__main__":
    TEMPLATE.write_text(make_template(SOLUTION.read_text(encoding="utf-8")), encoding="utf-8")
    print(f"wrote {TEMPLATE}")

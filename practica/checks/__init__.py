"""Behavioural checks students run from the notebooks: one module per assignment.

A checker compares what the student wrote or built (a file under ``assignments/``, the same data
edited in a notebook, or a controller) with what the running system does, and reports every
difference as one sentence the student can act on ("topic /odom: type is nav_msgs/msg/Odometry,
you wrote geometry_msgs/msg/Pose"). Checkers do not print the solution wholesale: a missing
publisher is pointed at with the command that reveals it, not named.

What every assignment's behavioural checks share is :mod:`.framework` (the result type, the
harness, input variation, starting and stopping a node, the report), with the fake robot of the
node checks (:mod:`.rig`) and the drives on the built-in simulator (:mod:`.drives`); each
``assignmentN`` module holds only that assignment's checks, built on them.
"""

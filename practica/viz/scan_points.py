"""Where a laser scan's beams land, for drawing it: the live view, the demo GIF, notebook 00.

This is what Assignment 3's first graded piece (``laser_to_world_points``) computes, so it lives
here, in the drawing layer, and not among the message helpers a student's node imports: graded
code never sees ``practica.viz`` (the grader's sandbox hides it, and a piece that reaches it earns
nothing), and the student release carries no message helper that answers the piece in one call.
The building blocks a node may use stay in :mod:`practica.msgs` (``scan_angles``,
``valid_ranges_mask``: the LaserScan message's own contract).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from practica.geometry import compose_pose
from practica.msgs import LaserScan, scan_angles, valid_ranges_mask


def scan_points_on_map(scan: LaserScan, robot_pose: Sequence[float] = (0.0, 0.0, 0.0),
                       mount: Sequence[float] = (0.0, 0.0, 0.0), *, keep_invalid: bool = False) -> np.ndarray:
    """Beam end points, (N, 2) in metres, in the frame where the robot is at ``robot_pose``
    ``(x, y, yaw)`` and the laser sits at ``mount`` on the robot (both default to the identity:
    the scan's own frame). Beams without a return (MVSim's ``range_max``, non-finite, below
    ``range_min``) are dropped, or NaN with ``keep_invalid`` so that row i is beam i."""
    sensor = compose_pose(tuple(robot_pose), tuple(mount))
    r = np.asarray(scan.ranges, dtype=np.float64)
    a = scan_angles(scan) + sensor[2]
    pts = np.column_stack([sensor[0] + r * np.cos(a), sensor[1] + r * np.sin(a)])
    valid = valid_ranges_mask(scan)
    if keep_invalid:
        pts[~valid] = np.nan
        return pts
    return pts[valid]


__all__ = ["scan_points_on_map"]

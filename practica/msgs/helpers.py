"""Small, exact helpers that every robotics student rewrites (and gets subtly wrong).

- yaw <-> quaternion for planar robots (z-axis rotations, right-handed, radians);
- angle wrapping to [-pi, pi) (the formulas live in :mod:`practica.geometry`, written once);
- laser beams -> angles and points, using the *original* beam index for the angle so that
  filtering out invalid ranges never shifts an obstacle's bearing.
"""

from __future__ import annotations

import numpy as np

from practica.geometry import wrap_angle as wrap_angle  # re-exported: written once there
from practica.geometry import xyzw_from_yaw, yaw_from_xyzw

from .geometry_msgs import Pose, Quaternion
from .sensor_msgs import LaserScan


def yaw_from_quaternion(q: Quaternion) -> float:
    """Yaw (rad) of a quaternion: the rotation about z, valid for any orientation."""
    return yaw_from_xyzw(q.x, q.y, q.z, q.w)


def quaternion_from_yaw(yaw: float) -> Quaternion:
    """The unit quaternion of a rotation of ``yaw`` radians about z."""
    x, y, z, w = xyzw_from_yaw(yaw)
    return Quaternion(x=x, y=y, z=z, w=w)


def yaw_from_pose(pose: Pose) -> float:
    return yaw_from_quaternion(pose.orientation)


def scan_angles(scan: LaserScan) -> np.ndarray:
    """Angle (rad, sensor frame) of every beam: ``angle_min + i * angle_increment``."""
    n = len(scan.ranges)
    return scan.angle_min + scan.angle_increment * np.arange(n, dtype=np.float64)


def valid_ranges_mask(scan: LaserScan) -> np.ndarray:
    """Beams with a real return: finite and in ``[range_min, range_max)``.

    MVSim reports "no hit" as exactly ``range_max``, so those beams are excluded.
    """
    r = np.asarray(scan.ranges, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        return np.isfinite(r) & (r >= scan.range_min) & (r < scan.range_max)

"""Noisy wheel odometry as MVSim makes it (``VehicleBase::simul_post_timestep``).

Each physics step the true SE(2) increment of the vehicle, expressed in the vehicle's frame at
the start of the step, is multiplied component-wise by the ``OdometryNoiseSpec`` multipliers
(x, y, yaw) and composed onto the odometry pose, which starts at the vehicle's initial pose.
Multipliers != 1 therefore make the odometry drift: a 2 % yaw multiplier turns every real
rotation into 1.02 of it, and the position error grows with distance travelled.

MVSim draws each multiplier from N(1, 0.02) when a vehicle has no ``<odometry>`` element; the
spec's ``random_std`` asks for that draw (from the simulator's seeded generator) on top of the
given multipliers.

The state of one odometry is a row of :data:`ODO_SIZE` floats (multipliers, pose, last true
pose), so the fleet integrates every vehicle's odometry in its compiled step
(:func:`odometry_update`); :class:`Odometry` is the per-vehicle view of that row.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .spec import OdometryNoiseSpec, Pose2D

# Row layout: multipliers x, y, yaw; exact flag; odometry pose x, y, yaw; last true pose x, y, yaw.
O_MX, O_MY, O_MYAW, O_EXACT, O_X, O_Y, O_YAW, O_PX, O_PY, O_PYAW = range(10)
ODO_SIZE = 10


@njit(cache=True)
def odometry_update(row, x, y, yaw):
    """Add the increment from the previous true pose to (x, y, yaw) (yaw may be unwrapped)."""
    if row[O_EXACT] != 0.0:
        row[O_X] = x
        row[O_Y] = y
        row[O_YAW] = yaw
        return
    px = row[O_PX]
    py = row[O_PY]
    pyaw = row[O_PYAW]
    c = math.cos(pyaw)
    s = math.sin(pyaw)
    dxw = x - px
    dyw = y - py
    dx = (c * dxw + s * dyw) * row[O_MX]
    dy = (c * dyw - s * dxw) * row[O_MY]
    dyaw = (yaw - pyaw) * row[O_MYAW]
    oc = math.cos(row[O_YAW])
    os_ = math.sin(row[O_YAW])
    row[O_X] += oc * dx - os_ * dy
    row[O_Y] += os_ * dx + oc * dy
    row[O_YAW] += dyaw
    row[O_PX] = x
    row[O_PY] = y
    row[O_PYAW] = yaw


class Odometry:
    """Integrates multiplied increments of the true pose. Angles in rad, distances in m."""

    __slots__ = ("row",)

    def __init__(self, spec: OdometryNoiseSpec, init: Pose2D,
                 rng: np.random.Generator | None = None) -> None:
        mx, my, myaw = float(spec.x_multiplier), float(spec.y_multiplier), float(spec.yaw_multiplier)
        std = float(getattr(spec, "random_std", 0.0) or 0.0)
        if std > 0.0 and rng is not None:
            d = rng.normal(0.0, std, size=3)
            mx, my, myaw = mx + float(d[0]), my + float(d[1]), myaw + float(d[2])
        self.row = np.zeros(ODO_SIZE)
        self.row[O_MX], self.row[O_MY], self.row[O_MYAW] = mx, my, myaw
        # Unit multipliers: the odometry *is* the ground truth (no rounding drift either).
        self.row[O_EXACT] = 1.0 if (mx == 1.0 and my == 1.0 and myaw == 1.0) else 0.0
        self.reset(init.x, init.y, init.yaw)

    def bind(self, row: np.ndarray) -> None:
        """Move the state into a row of the fleet's odometry array (values kept)."""
        row[:] = self.row
        self.row = row

    @property
    def mx(self) -> float:
        return float(self.row[O_MX])

    @property
    def my(self) -> float:
        return float(self.row[O_MY])

    @property
    def myaw(self) -> float:
        return float(self.row[O_MYAW])

    @property
    def exact(self) -> bool:
        return bool(self.row[O_EXACT])

    @property
    def x(self) -> float:
        return float(self.row[O_X])

    @property
    def y(self) -> float:
        return float(self.row[O_Y])

    @property
    def yaw(self) -> float:
        """Unwrapped odometry yaw (rad)."""
        return float(self.row[O_YAW])

    def reset(self, x: float, y: float, yaw: float) -> None:
        """Start again at pose (x, y, yaw), which is also the last true pose seen."""
        r = self.row
        r[O_X], r[O_Y], r[O_YAW] = x, y, yaw
        r[O_PX], r[O_PY], r[O_PYAW] = x, y, yaw

    def update(self, x: float, y: float, yaw: float) -> None:
        """Add the increment from the previous true pose to this one (yaw may be unwrapped)."""
        odometry_update(self.row, float(x), float(y), float(yaw))

    def pose(self) -> Pose2D:
        """The odometry pose, yaw wrapped to (-pi, pi]."""
        x, y, yaw = self.row[O_X:O_YAW + 1].tolist()
        return Pose2D(x, y, math.remainder(yaw, math.tau))


def wrap_angle(a: float) -> float:
    """Angle wrapped to [-pi, pi] (rad)."""
    return math.remainder(a, 2.0 * math.pi)

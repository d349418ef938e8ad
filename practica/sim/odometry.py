"""Noisy wheel odometry as MVSim makes it (``VehicleBase::simul_post_timestep``).

Each physics step the true SE(2) increment of the vehicle, expressed in the vehicle's frame at
the start of the step, is multiplied component-wise by the ``OdometryNoiseSpec`` multipliers
(x, y, yaw) and composed onto the odometry pose, which starts at the vehicle's initial pose.
Multipliers != 1 therefore make the odometry drift: a 2 % yaw multiplier turns every real
rotation into 1.02 of it, and the position error grows with distance travelled.

MVSim draws each multiplier from N(1, 0.02) when a vehicle has no ``<odometry>`` element; the
spec's ``random_std`` asks for that draw (from the simulator's seeded generator) on top of the
given multipliers.
"""

from __future__ import annotations

import math

import numpy as np

from .spec import OdometryNoiseSpec, Pose2D


class Odometry:
    """Integrates multiplied increments of the true pose. Angles in rad, distances in m."""

    __slots__ = ("mx", "my", "myaw", "exact", "x", "y", "yaw", "_px", "_py", "_pyaw")

    def __init__(self, spec: OdometryNoiseSpec, init: Pose2D,
                 rng: np.random.Generator | None = None) -> None:
        mx, my, myaw = float(spec.x_multiplier), float(spec.y_multiplier), float(spec.yaw_multiplier)
        std = float(getattr(spec, "random_std", 0.0) or 0.0)
        if std > 0.0 and rng is not None:
            d = rng.normal(0.0, std, size=3)
            mx, my, myaw = mx + float(d[0]), my + float(d[1]), myaw + float(d[2])
        self.mx, self.my, self.myaw = mx, my, myaw
        # Unit multipliers: the odometry *is* the ground truth (no rounding drift either).
        self.exact = mx == 1.0 and my == 1.0 and myaw == 1.0
        self.reset(init.x, init.y, init.yaw)

    def reset(self, x: float, y: float, yaw: float) -> None:
        """Start again at pose (x, y, yaw), which is also the last true pose seen."""
        self.x, self.y, self.yaw = x, y, yaw
        self._px, self._py, self._pyaw = x, y, yaw

    def update(self, x: float, y: float, yaw: float) -> None:
        """Add the increment from the previous true pose to this one (yaw may be unwrapped)."""
        if self.exact:
            self.x, self.y, self.yaw = x, y, yaw
            return
        px, py, pyaw = self._px, self._py, self._pyaw
        c, s = math.cos(pyaw), math.sin(pyaw)
        dxw, dyw = x - px, y - py
        dx = (c * dxw + s * dyw) * self.mx
        dy = (c * dyw - s * dxw) * self.my
        dyaw = (yaw - pyaw) * self.myaw
        oc, os_ = math.cos(self.yaw), math.sin(self.yaw)
        self.x += oc * dx - os_ * dy
        self.y += os_ * dx + oc * dy
        self.yaw += dyaw
        self._px, self._py, self._pyaw = x, y, yaw

    def pose(self) -> Pose2D:
        """The odometry pose, yaw wrapped to (-pi, pi]."""
        return Pose2D(self.x, self.y, wrap_angle(self.yaw))


def wrap_angle(a: float) -> float:
    """Angle wrapped to [-pi, pi] (rad)."""
    return math.remainder(a, 2.0 * math.pi)

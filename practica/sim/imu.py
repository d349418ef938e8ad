"""The simulated IMU: MVSim's ``Sensors/IMU.cpp`` and ``ImuNoiseModel.cpp``, in the plane.

Why a class: an IMU has state between samples (its random generator, the two bias random walks
and the velocity one physics step before a sample, to differentiate).

What it measures, in the sensor frame (the vehicle frame turned by the mounting yaw):

* angular velocity ``(0, 0, omega)``: the dynamics are planar, as in MVSim;
* linear acceleration: the vehicle origin's acceleration over the last physics step plus the
  reaction to gravity, so a vehicle at rest reads ``(0, 0, +g)`` as REP 145 and real IMUs do.
  (MVSim's source adds ``(0, 0, -g)`` instead, which reads ``-g`` at rest; practica follows ROS.)
  Like MVSim, the lever arm of the mounting position is ignored;
* orientation (``measure_orientation``): the sensor's world yaw as a quaternion, turned by a
  random rotation vector of ``orientation_std_noise`` rad per axis.

Noise, per channel (gyroscope, accelerometer) and axis: ``m = true + b + N(0, white^2)`` with the
bias ``b`` a random walk, ``b += N(0, random_walk^2 * dt)``. MVSim integrates the walk over the
physics step; here ``dt`` is the time since the previous sample, which is what a bias drifts over.

Determinism: a noisy IMU draws exactly 15 standard normals per sample (gyro walk, gyro white,
accel walk, accel white, orientation: 3 each) from its own generator, whatever the parameters,
so its stream never depends on the motion.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .spec import ImuSpec

__all__ = ["ImuEvent", "ImuSensor", "quaternion_from_rotation_vector"]

_DRAWS = 15  # standard normals per noisy sample (see the module docstring)


class ImuEvent(NamedTuple):
    """One IMU sample: vehicle and sensor names, stamp (s, sim time), and in the sensor frame
    angular velocity (rad/s), linear acceleration (m/s^2) and orientation (x, y, z, w, or None
    when the IMU does not measure it)."""

    vehicle: str
    sensor: str
    stamp: float
    angular_velocity: tuple[float, float, float]
    linear_acceleration: tuple[float, float, float]
    orientation: tuple[float, float, float, float] | None


def quaternion_from_rotation_vector(rx: float, ry: float, rz: float) -> tuple[float, float, float,
                                                                              float]:
    """(x, y, z, w) of the rotation by ``|r|`` rad about ``r / |r|`` (SO(3)'s exponential map)."""
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    if angle < 1e-12:
        return (0.5 * rx, 0.5 * ry, 0.5 * rz, 1.0)
    s = math.sin(0.5 * angle) / angle
    return (rx * s, ry * s, rz * s, math.cos(0.5 * angle))


def _multiply(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    """Hamilton product a * b of (x, y, z, w) quaternions."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


class ImuSensor:
    """An IMU following ``spec``, drawing its noise from ``rng`` (its own: see the simulator).

    The simulator calls :meth:`remember` one physics step before a sample is due (the velocity
    to differentiate) and :meth:`measure` at the end of the sample's step.
    """

    def __init__(self, spec: ImuSpec, rng: np.random.Generator, gravity: float):
        if spec.period < 0:
            raise ValueError(f"imu {spec.name!r}: sensor_period must be >= 0, got {spec.period}")
        self.spec = spec
        self.rng = rng
        self.gravity = float(gravity)
        s = spec
        self.noisy = any(v > 0.0 for v in (
            s.angular_velocity_white_noise_std_noise, s.linear_acceleration_white_noise_std_noise,
            s.angular_velocity_random_walk_std_noise, s.linear_acceleration_random_walk_std_noise,
            s.orientation_std_noise if s.measure_orientation else 0.0))
        self._gyro_bias = np.zeros(3)
        self._accel_bias = np.zeros(3)
        self._v_before = (0.0, 0.0)
        self._t_before = 0.0
        self._last_stamp = 0.0

    def remember(self, velocity_world: tuple[float, float], t: float) -> None:
        """The vehicle origin's world velocity (m/s) at time ``t``, one step before a sample."""
        self._v_before = velocity_world
        self._t_before = t

    def measure(self, vehicle: str, yaw: float, omega: float, velocity_world: tuple[float, float],
                t: float) -> ImuEvent:
        """The sample at time ``t`` of a vehicle at world yaw ``yaw`` (rad) turning at ``omega``
        (rad/s) whose origin moves at ``velocity_world`` (m/s)."""
        s = self.spec
        step = t - self._t_before
        ax = (velocity_world[0] - self._v_before[0]) / step if step > 0 else 0.0
        ay = (velocity_world[1] - self._v_before[1]) / step if step > 0 else 0.0
        heading = yaw + s.pose.yaw  # sensor frame = vehicle frame turned by the mounting yaw
        c, sn = math.cos(heading), math.sin(heading)
        gyro = np.array([0.0, 0.0, omega])
        accel = np.array([c * ax + sn * ay, -sn * ax + c * ay, self.gravity])
        ori_noise = (0.0, 0.0, 0.0)
        if self.noisy:
            z = self.rng.standard_normal(_DRAWS)
            since = max(t - self._last_stamp, 0.0)
            root = math.sqrt(since)
            self._gyro_bias += s.angular_velocity_random_walk_std_noise * root * z[0:3]
            gyro += self._gyro_bias + s.angular_velocity_white_noise_std_noise * z[3:6]
            self._accel_bias += s.linear_acceleration_random_walk_std_noise * root * z[6:9]
            accel += self._accel_bias + s.linear_acceleration_white_noise_std_noise * z[9:12]
            ori_noise = tuple((s.orientation_std_noise * z[12:15]).tolist())
        self._last_stamp = t
        orientation = None
        if s.measure_orientation:
            yaw_q = (0.0, 0.0, math.sin(0.5 * heading), math.cos(0.5 * heading))
            orientation = _multiply(yaw_q, quaternion_from_rotation_vector(*ori_noise))
        return ImuEvent(vehicle, s.name, t, tuple(gyro.tolist()), tuple(accel.tolist()),
                        orientation)

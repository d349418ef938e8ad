"""Vehicle dynamics, controllers, command sanitising and odometry."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from practica.sim.sample_worlds import OdometryNoiseSpec, WallSegment, car, small_robot, world
from practica.sim.simulator import Simulator


def _settle(spec, v, w, seconds=12.0, **kw):
    sim = Simulator(world(spec, **kw))
    veh = next(iter(sim.vehicles.values()))
    veh.set_twist(v, w)
    sim.run(seconds)
    return sim, veh


@pytest.mark.parametrize("ctrl", ["twist_pid", "twist_ideal"])
def test_robot_commanded_one_metre_per_second_goes_one_metre_per_second(ctrl):
    sim, v = _settle(small_robot(ctrl=ctrl), 1.0, 0.0)
    vx, vy, w = v.twist
    assert vx == pytest.approx(1.0, abs=0.03)
    assert abs(vy) < 1e-3 and abs(w) < 1e-3
    assert abs(v.pose.y) < 0.01 and v.pose.x > 8.0


@pytest.mark.parametrize("ctrl", ["twist_pid", "twist_ideal"])
def test_robot_turns_at_the_commanded_rate(ctrl):
    sim, v = _settle(small_robot(ctrl=ctrl), 0.0, 0.5)
    assert v.twist[2] == pytest.approx(0.5, abs=0.02)
    assert math.hypot(v.pose.x, v.pose.y) < 0.05  # turning in place


def test_ackermann_follows_a_circle_of_radius_wheelbase_over_tan_steer():
    steer = math.radians(20.0)
    sim = Simulator(world(car()))
    v = sim.vehicles["car"]
    v.controller.set_steer(2.0, steer)
    sim.run(5.0)
    pts = []
    for _ in range(3000):
        sim.step()
        pts.append((v.pose.x, v.pose.y))
    p = np.array(pts)
    # Fit a circle (algebraic least squares) to the rear-axle path.
    a = np.c_[2 * p[:, 0], 2 * p[:, 1], np.ones(len(p))]
    cx, cy, c = np.linalg.lstsq(a, (p ** 2).sum(axis=1), rcond=None)[0]
    radius = math.sqrt(c + cx * cx + cy * cy)
    assert radius == pytest.approx(1.3 / math.tan(steer), rel=0.03)
    assert v.twist[0] == pytest.approx(2.0, abs=0.1)


def test_ackermann_twist_controller_turns_at_commanded_rate():
    sim = Simulator(world(car(ctrl="twist_front_steer_pid")))
    v = sim.vehicles["car"]
    v.set_twist(2.0, 0.3)
    sim.run(15.0)
    assert v.twist[2] == pytest.approx(0.3, abs=0.03)
    assert v.steer_angle == pytest.approx(math.atan(1.3 * 0.3 / 2.0), abs=1e-9)


@pytest.mark.parametrize("speed", [10.0, 1000.0])
@pytest.mark.parametrize("thickness", [0.02, 0.5])
def test_no_tunnelling_through_walls_even_at_absurd_speed(speed, thickness):
    wall = WallSegment(5.0, -3.0, 5.0, 3.0, thickness=thickness)
    for ctrl, params in (("twist_ideal", None),
                         ("twist_pid", {"KP": 20.0, "KI": 10.0, "max_torque": 100.0})):
        sim = Simulator(world(small_robot(ctrl=ctrl, params=params), walls=[wall]))
        v = sim.vehicles["r1"]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            v.set_twist(speed, 0.0)
        sim.run(4.0)
        face = 5.0 - thickness / 2
        assert v.pose.x + 0.6 <= face + 0.02, ctrl
        assert v.pose.x + 0.6 >= face - 0.05, ctrl
        assert v.collided


@pytest.mark.parametrize("cmd", [(math.nan, 0.0), (0.0, math.inf), (-math.inf, math.nan)])
def test_non_finite_commands_stop_the_robot_and_warn_once(cmd):
    sim = Simulator(world(small_robot()))
    v = sim.vehicles["r1"]
    v.set_twist(1.0, 0.0)
    sim.run(2.0)
    with pytest.warns(RuntimeWarning, match="non-finite"):
        v.set_twist(*cmd)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        v.set_twist(*cmd)  # second time: silent
    sim.run(5.0)
    p = v.pose
    assert all(math.isfinite(q) for q in (p.x, p.y, p.yaw, *v.twist))
    assert abs(v.twist[0]) < 0.06


def test_huge_commands_are_clamped_with_a_warning_and_stay_finite():
    sim = Simulator(world(small_robot(ctrl="twist_ideal")))
    v = sim.vehicles["r1"]
    with pytest.warns(RuntimeWarning, match="clamped"):
        v.set_twist(1e9, 0.0)
    sim.run(1.0)
    assert v.twist[0] == pytest.approx(v.max_speed)
    v.set_twist(0.0, -1e9)  # second clamp: no second warning
    sim.run(1.0)
    assert v.twist[2] == pytest.approx(-v.max_omega)
    assert all(math.isfinite(q) for q in (v.pose.x, v.pose.y, v.pose.yaw))


def test_odometry_equals_ground_truth_with_unit_multipliers():
    sim, v = _settle(small_robot(), 1.0, 0.3, seconds=5.0)
    assert v.odom_pose == v.pose


def test_odometry_drifts_with_non_unit_multipliers():
    odo = OdometryNoiseSpec(x_multiplier=1.05, y_multiplier=1.0, yaw_multiplier=0.95)
    sim, v = _settle(small_robot(odometry=odo), 1.0, 0.3, seconds=5.0)
    gt, od = v.pose, v.odom_pose
    assert math.hypot(gt.x - od.x, gt.y - od.y) > 0.05
    # yaw integrates 0.95 of the true rotation (unwrapped)
    assert od.yaw == pytest.approx(math.remainder(0.95 * v.odometry.yaw / 0.95, 2 * math.pi))


def test_odometry_yaw_is_the_multiplied_true_rotation():
    odo = OdometryNoiseSpec(yaw_multiplier=0.9)
    sim, v = _settle(small_robot(ctrl="twist_ideal", odometry=odo), 0.0, 0.2, seconds=5.0)
    assert v.odometry.yaw == pytest.approx(0.9 * 0.2 * 5.0, rel=1e-3)


def test_raw_controller_drives_with_torques_and_ignores_twists():
    sim = Simulator(world(small_robot(ctrl="raw")))
    v = sim.vehicles["r1"]
    with pytest.warns(RuntimeWarning, match="set_raw"):
        v.set_twist(1.0, 0.0)
    sim.run(1.0)
    assert abs(v.pose.x) < 1e-9
    v.set_raw(2.0, 2.0)
    sim.run(2.0)
    assert v.twist[0] > 0.3 and abs(v.twist[2]) < 1e-6


def test_friction_limits_acceleration_to_mu_g():
    params = {"KP": 50.0, "KI": 0.0, "max_torque": 1e3}
    sim = Simulator(world(small_robot(params=params)))
    v = sim.vehicles["r1"]
    v.set_twist(20.0, 0.0)
    sim.run(0.5)
    # mu = 0.7: at most 0.7 * 9.81 * 0.5 s ~ 3.4 m/s (wheels slip beyond it)
    assert v.twist[0] <= 0.7 * 9.81 * 0.5 + 0.05
    assert v.twist[0] > 2.0

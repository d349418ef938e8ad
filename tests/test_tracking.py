"""Controllers that track their command, checked against kinematics.

Ackermann (bicycle model, rear axle as the reference point, wheelbase L): rolling without
slipping, the yaw rate is w = v tan(delta) / L. A twist (v, w) is reachable when
|w| <= |v| tan(max_steer) / L; then the car must hold both in steady state. Beyond it, the speed
is still reachable and the yaw rate is the steering limit's, v tan(max_steer) / L.
"""

from __future__ import annotations

import math
import warnings

import pytest

from practica.sim.loader import load_world
from practica.sim.sample_worlds import Pose2D, car, small_robot, world
from practica.sim.simulator import Simulator
from practica.worlds import resolve_world

L = 1.3  # car(): wheelbase (m)
MAX_STEER = math.radians(30.0)


def _steady(sim, v, command, seconds=20.0):
    v.set_twist(*command)
    sim.run(seconds)
    return v.twist


def _car_sim(ctrl):
    sim = Simulator(world(car(ctrl=ctrl)))
    return sim, sim.vehicles["car"]


@pytest.mark.parametrize("ctrl", ["twist_front_steer_pid", "front_steer_pid", "twist_ideal"])
@pytest.mark.parametrize("command", [(1.0, 0.0), (1.0, 0.2), (2.0, 0.3), (0.5, 0.2), (-1.0, 0.2)])
def test_ackermann_holds_a_reachable_twist(ctrl, command):
    v_cmd, w_cmd = command
    assert abs(w_cmd) <= abs(v_cmd) * math.tan(MAX_STEER) / L  # reachable
    sim, v = _car_sim(ctrl)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a reachable command never warns
        vx, vy, w = _steady(sim, v, command)
    assert vx == pytest.approx(v_cmd, rel=0.05)
    assert w == pytest.approx(w_cmd, rel=0.05, abs=1e-3)
    # kinematics: the steering angle that makes this yaw rate at this speed
    assert v.steer_angle == pytest.approx(math.atan(L * w_cmd / v_cmd), abs=1e-6)


@pytest.mark.parametrize("ctrl", ["twist_front_steer_pid", "front_steer_pid", "twist_ideal"])
@pytest.mark.parametrize("command", [(0.3, 0.3), (1.0, -2.0), (-0.5, 1.0)])
def test_ackermann_over_curvature_keeps_speed_and_turns_at_the_steering_limit(ctrl, command):
    v_cmd, w_cmd = command
    w_max = abs(v_cmd) * math.tan(MAX_STEER) / L
    assert abs(w_cmd) > w_max
    sim, v = _car_sim(ctrl)
    with pytest.warns(RuntimeWarning, match="more curvature than the car can steer"):
        v.set_twist(v_cmd, w_cmd)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # once per vehicle, not per command
        vx, vy, w = _steady(sim, v, command)
    assert vx == pytest.approx(v_cmd, rel=0.05)
    assert w == pytest.approx(math.copysign(w_max, w_cmd), rel=0.05)
    assert abs(v.steer_angle) == pytest.approx(MAX_STEER, abs=1e-6)


def test_ackermann_cannot_turn_in_place():
    sim, v = _car_sim("twist_front_steer_pid")
    with pytest.warns(RuntimeWarning, match="curvature"):
        v.set_twist(0.0, 0.5)
    sim.run(5.0)
    assert abs(v.twist[2]) < 1e-3 and abs(v.twist[0]) < 1e-3


def test_front_steer_pid_follows_speed_and_steering_angle():
    sim, v = _car_sim("front_steer_pid")
    steer = math.radians(15.0)
    v.controller.set_steer(1.5, steer)
    sim.run(20.0)
    vx, _, w = v.twist
    assert vx == pytest.approx(1.5, rel=0.05)
    assert w == pytest.approx(1.5 * math.tan(steer) / L, rel=0.05)


def test_ackermann_raw_rolls_on_the_kinematic_circle():
    sim, v = _car_sim("raw")
    steer = math.radians(20.0)
    v.set_raw(60.0, 60.0, steer)
    sim.run(6.0)
    vx, _, w = v.twist
    assert vx > 0.5
    assert w == pytest.approx(vx * math.tan(steer) / L, rel=0.05)


@pytest.mark.parametrize("command", [(0.3, 0.0), (1.0, 0.0), (0.5, 0.5), (0.0, 0.8), (-0.4, -0.3)])
def test_differential_twist_pid_holds_its_command(command):
    sim = Simulator(world(small_robot()))
    v = sim.vehicles["r1"]
    vx, _, w = _steady(sim, v, command, seconds=15.0)
    assert vx == pytest.approx(command[0], rel=0.05, abs=2e-3)
    assert w == pytest.approx(command[1], rel=0.05, abs=2e-3)


@pytest.mark.parametrize("command", [(0.3, 0.3), (1.0, 0.0), (1.0, 0.2)])
def test_demo_1robot_car_tracks_the_commands_of_the_issue(command):
    """The field case: demo_1robot's car (30 deg steering) as the issue commanded it, on a path
    centred in the free 16 m square of uma_campus around (6, -15)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = Simulator(load_world(resolve_world("demo_1robot"), seed=0), seed=0)
    v = next(iter(sim.vehicles.values()))
    g = v.geometry
    v_cmd, w_cmd = command
    w_expected = math.copysign(min(abs(w_cmd), abs(v_cmd) * math.tan(g.max_steer) / g.wheelbase),
                               w_cmd)
    if w_expected == 0.0:
        start = Pose2D(-1.5, -15.0, 0.0)
    else:
        start = Pose2D(6.0, -15.0 - v_cmd / w_expected, 0.0)  # circle centred on the square
    sim.set_pose(v.name, start)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        v.set_twist(*command)
    for _ in range(120):  # 12 s: settled
        sim.run(0.1)
        assert not v.in_contact
    vx, _, w = v.twist
    assert vx == pytest.approx(v_cmd, rel=0.05)
    assert w == pytest.approx(w_expected, rel=0.05, abs=1e-3)

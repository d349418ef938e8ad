"""Contacts that let go: a vehicle pressed against an obstacle answers any command that moves it
away, at the commanded speed after its controller's usual rise time (as from rest).

The reference for "usual" is measured in the same test: the same vehicle, same command, from
rest in free space. Before the fix, small_robot pushed into a wall at 0.5 m/s then commanded
-0.5 m/s for 3 s moved 0.4 um; the car did not move for 3.5 s (integrator wind-up).
"""

from __future__ import annotations

import math

import pytest

from practica.sim.sample_worlds import BlockSpec, Pose2D, WallSegment, car, small_robot, world
from practica.sim.simulator import Simulator

WALL_X = 3.0


def _speed_profile(sim: Simulator, vehicle, command, seconds: float, every: float = 0.1):
    """Forward speed (m/s, vehicle frame) and yaw rate sampled every ``every`` s after a command."""
    vehicle.set_twist(*command)
    out = []
    for _ in range(int(round(seconds / every))):
        sim.run(every)
        out.append(vehicle.twist)
    return out


def _rise_time(profile, target: float, index: int, every: float = 0.1) -> float:
    """First sample time (s) at which component ``index`` reaches 90 % of ``target``."""
    for k, tw in enumerate(profile):
        if tw[index] * math.copysign(1.0, target) >= 0.9 * abs(target):
            return (k + 1) * every
    return math.inf


def _wall_world(spec):
    walls = [WallSegment(WALL_X, -20.0, WALL_X, 20.0)]
    return world(spec, walls=walls)


def _pressed(spec, speed: float, push_seconds: float = 4.0):
    """The vehicle driven into the wall at ``speed`` and kept pushing for ``push_seconds``."""
    sim = Simulator(_wall_world(spec))
    v = next(iter(sim.vehicles.values()))
    v.set_twist(speed, 0.0)
    sim.run(4.0 / speed + push_seconds)
    assert v.in_contact, "the vehicle should be pressed against the wall"
    assert abs(v.twist[0]) < 0.1  # held (at an angle it may creep along the wall)
    return sim, v


def _from_rest(spec, command, seconds):
    sim = Simulator(world(spec))
    v = next(iter(sim.vehicles.values()))
    return _speed_profile(sim, v, command, seconds)


@pytest.mark.parametrize("speed", [0.3, 0.5, 1.0])
@pytest.mark.parametrize("yaw_deg", [0.0, 20.0, -35.0])
def test_robot_pushed_into_a_wall_backs_off_at_the_commanded_speed(speed, yaw_deg):
    spec = small_robot(yaw=math.radians(yaw_deg))
    sim, v = _pressed(spec, speed)
    x0 = v.pose.x
    after = _speed_profile(sim, v, (-0.5, 0.0), 4.0)
    rest = _from_rest(small_robot(yaw=math.radians(yaw_deg)), (-0.5, 0.0), 4.0)
    t_rest = _rise_time(rest, -0.5, 0)
    assert t_rest < 2.0
    assert _rise_time(after, -0.5, 0) <= t_rest + 0.1
    assert after[-1][0] == pytest.approx(-0.5, rel=0.05)
    assert x0 - v.pose.x > 1.2  # 4 s at up to 0.5 m/s, minus the rise


@pytest.mark.parametrize("ctrl", ["twist_front_steer_pid", "front_steer_pid", "twist_ideal"])
def test_car_pushed_into_a_wall_reverses_at_the_commanded_speed(ctrl):
    sim, v = _pressed(car(ctrl=ctrl), 1.0)
    x0 = v.pose.x
    after = _speed_profile(sim, v, (-1.0, 0.0), 4.0)
    rest = _from_rest(car(ctrl=ctrl), (-1.0, 0.0), 4.0)
    assert _rise_time(after, -1.0, 0) <= _rise_time(rest, -1.0, 0) + 0.1 < 3.0
    assert x0 - v.pose.x > 2.5  # the car moved 0.0 m in 4 s


def test_robot_pressed_against_a_wall_turns_in_place_at_the_commanded_rate():
    sim, v = _pressed(small_robot(), 0.5)
    after = _speed_profile(sim, v, (0.0, 0.5), 4.0)
    rest = _from_rest(small_robot(), (0.0, 0.5), 4.0)
    assert _rise_time(after, 0.5, 2) <= _rise_time(rest, 0.5, 2) + 0.2
    assert after[-1][2] == pytest.approx(0.5, rel=0.05)
    assert max(tw[2] for tw in after) < 0.5 * 1.1  # no wound-up side spinning it faster


def test_robot_that_hits_a_wall_at_a_shallow_angle_slides_along_it():
    # heading 75 deg from the wall normal: it touches, aligns and drives on along the wall
    sim = Simulator(_wall_world(small_robot(x=WALL_X - 1.0, yaw=math.radians(75.0))))
    v = sim.vehicles["r1"]
    v.set_twist(0.5, 0.0)
    touched = False
    for _ in range(60):
        sim.run(0.1)
        touched |= v.in_contact
    assert touched
    y0 = v.pose.y
    sim.run(2.0)
    assert v.pose.y - y0 > 0.8  # along the wall at (nearly) the commanded 0.5 m/s
    assert v.pose.x + 0.6 <= WALL_X + 0.06


def test_robot_pushes_a_movable_block_at_the_commanded_speed():
    box = [(-0.3, -0.4), (0.3, -0.4), (0.3, 0.4), (-0.3, 0.4)]
    block = BlockSpec(name="box", pose=Pose2D(2.0, 0.0, 0.0), footprint=box, static=False,
                      mass=3.0, ground_friction=0.5)
    sim = Simulator(world(small_robot(), blocks=[block]))
    v = sim.vehicles["r1"]
    v.set_twist(0.3, 0.0)
    sim.run(12.0)
    body = sim.physics.blocks[0].body
    assert v.in_contact
    assert body.position.x > 3.5  # pushed along, ahead of the robot
    assert v.twist[0] == pytest.approx(0.3, rel=0.05)
    # and it lets go of the block too
    after = _speed_profile(sim, v, (-0.3, 0.0), 4.0)
    assert after[-1][0] == pytest.approx(-0.3, rel=0.05)


def test_robot_keeps_pushing_a_block_too_heavy_for_its_proportional_action_alone():
    """The stall rule must not stop the integral building the torque a heavy block needs."""
    box = [(-0.3, -0.4), (0.3, -0.4), (0.3, 0.4), (-0.3, 0.4)]
    block = BlockSpec(name="box", pose=Pose2D(2.0, 0.0, 0.0), footprint=box, static=False,
                      mass=10.0, ground_friction=0.5)  # 49 N: 4.9 N m per wheel, P gives 1.2
    sim = Simulator(world(small_robot(), blocks=[block]))
    v = sim.vehicles["r1"]
    v.set_twist(0.3, 0.0)
    sim.run(25.0)
    assert sim.physics.blocks[0].body.position.x > 2.5

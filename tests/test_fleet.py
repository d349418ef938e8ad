"""The fleet: all vehicles stepped by one compiled pass must behave as each vehicle alone."""

from __future__ import annotations

import math

import numpy as np
import pytest

from practica.sim import fleet as fleet_module
from practica.sim.sample_worlds import (
    LaserSpec,
    WallSegment,
    car,
    grid_with_wall,
    small_robot,
    world,
)
from practica.sim.simulator import Simulator
from practica.sim.spec import Pose2D


def _mixed_fleet():
    laser = LaserSpec(nrays=91, max_range=8.0, period=0.05)
    cars = [car(name=f"car{k}", ctrl=c) for k, c in
            enumerate(["twist_front_steer_pid", "front_steer_pid", "twist_ideal"])]
    for k, c in enumerate(cars):
        c.init_pose = Pose2D(-40.0 + 30.0 * k, 40.0, 0.0)
    robots = [small_robot(f"r{k}", x=-40.0 + 30.0 * k, y=-40.0, ctrl=c, lasers=[laser])
              for k, c in enumerate(["twist_pid", "twist_ideal", "raw"])]
    return robots + cars


COMMANDS = {"r0": (0.8, 0.3), "r1": (0.5, -0.4), "r2": (3.0, 2.0), "car0": (1.5, 0.2),
            "car1": (1.0, -0.3), "car2": (2.0, 0.1)}


def _drive(sim, seconds=3.0):
    """Each vehicle's own command (by name); returns (steps, vehicles, 9) poses, twists, odometry."""
    for name, v in sim.vehicles.items():
        a, b = COMMANDS[name]
        if v.controller.accepts_twist:
            v.set_twist(a, b)
        else:
            v.set_raw(a, b, 0.0)
    traj = []
    for _ in range(int(round(seconds / sim.dt))):
        sim.step()
        traj.append([(v.pose.x, v.pose.y, v.pose.yaw, *v.twist, v.odom_pose.x, v.odom_pose.y,
                      v.odom_pose.yaw) for v in sim.vehicles.values()])
    return np.array(traj)


def test_every_vehicle_of_a_fleet_moves_exactly_as_it_would_alone():
    specs = _mixed_fleet()
    together = _drive(Simulator(world(*specs)))
    assert np.ptp(together[:, :, 0], axis=0).min() > 0.5  # every one of them moved
    for k, spec in enumerate(specs):
        alone = _drive(Simulator(world(spec)))
        np.testing.assert_array_equal(together[:, k], alone[:, 0], err_msg=spec.name)


def test_batched_body_io_and_its_per_body_fallback_agree(monkeypatch):
    specs = _mixed_fleet()
    fast = Simulator(world(*specs))
    assert fast.fleet.batched  # this pymunk's batch layout was verified
    a = _drive(fast)
    monkeypatch.setattr(fleet_module, "_DIRECT", False)
    slow = Simulator(world(*specs))
    assert not slow.fleet.batched
    b = _drive(slow)
    np.testing.assert_array_equal(a, b)


def test_contact_count_follows_touching_and_parting_across_collider_rebuilds():
    # a grid wall at x = 5: its colliders are rebuilt as the robot's window moves
    sim = Simulator(world(small_robot(yaw=math.radians(80.0)), grids=[grid_with_wall(5.0)]))
    v = sim.vehicles["r1"]
    v.set_twist(1.0, 0.0)
    sim.run(1.0)
    v.set_twist(1.0, -0.4)  # curve into the wall, then scrape along it
    touched = False
    for _ in range(150):
        sim.run(0.1)
        touched |= v.in_contact
    assert touched
    rebuilds = sim.physics.grids.rebuilds
    v.set_twist(-1.0, 0.0)
    sim.run(3.0)
    assert not v.in_contact
    assert sim.fleet.state[0, fleet_module.S_TOUCH] == 0.0
    v.clear_collision()
    assert not v.collided
    assert sim.physics.grids.rebuilds > 1 and rebuilds >= 1


@pytest.mark.parametrize("n", [1, 5])
def test_scans_of_a_fleet_do_not_see_their_own_chassis(n):
    laser = LaserSpec(nrays=181, fov=2 * math.pi, max_range=5.0, range_std_noise=0.0,
                      angle_std_noise=0.0)
    robots = [small_robot(f"r{k}", x=10.0 * k, lasers=[laser]) for k in range(n)]
    sim = Simulator(world(*robots, walls=[WallSegment(-3.0, -3.0, -3.0, 3.0)]))
    events = sim.step()
    assert len(events) == n
    for ev in events:
        assert ev.ranges.min() > 0.7  # the own hexagon (<= 0.64 m) is invisible

"""Static geometry, lazy grid colliders, blocks and contact reporting."""

from __future__ import annotations

import math

import numpy as np
import pytest

from practica.sim.physics import (
    GridColliders,
    convex_parts,
    merge_cells_to_rectangles,
    polygon_mass_properties,
    wall_box,
)
from practica.sim.sample_worlds import BlockSpec, Pose2D, grid_with_wall, small_robot, world
from practica.sim.simulator import Simulator
from practica.sim.spec import GridMap, WallSegment


def test_merged_rectangles_cover_exactly_the_occupied_cells():
    rng = np.random.default_rng(3)
    mask = rng.random((40, 37)) < 0.3
    mask[5:20, 10] = True
    cover = np.zeros_like(mask, dtype=int)
    for r0, c0, r1, c1 in merge_cells_to_rectangles(mask):
        cover[r0:r1, c0:c1] += 1
    assert np.array_equal(cover, mask.astype(int))


def test_a_wall_of_cells_becomes_one_rectangle():
    mask = np.zeros((50, 50), dtype=bool)
    mask[:, 20:22] = True
    assert merge_cells_to_rectangles(mask) == [(0, 20, 50, 22)]


def test_polygon_mass_properties_of_a_box_match_the_textbook():
    (cx, cy), inertia = polygon_mass_properties([(0, 0), (2, 0), (2, 1), (0, 1)], 3.0)
    assert (cx, cy) == pytest.approx((1.0, 0.5))
    assert inertia == pytest.approx(3.0 * (4 + 1) / 12)


def test_non_convex_footprints_are_split_into_convex_parts():
    parts = convex_parts([(0, 0), (2, 0), (2, 2), (1, 1), (0, 2)])
    assert len(parts) >= 2
    area = sum(abs(polygon_mass_properties(p, 1.0)[1]) >= 0 for p in parts)
    assert area == len(parts)


def test_wall_box_is_thickness_wide_around_the_segment():
    box = np.array(wall_box(WallSegment(0, 0, 4, 0, thickness=0.2)))
    assert box[:, 1].min() == pytest.approx(-0.1) and box[:, 1].max() == pytest.approx(0.1)
    assert box[:, 0].min() == pytest.approx(0) and box[:, 0].max() == pytest.approx(4)


def test_grid_colliders_build_only_near_tracked_objects_on_a_huge_grid():
    import pymunk

    p = np.ones((2738, 1888), dtype=np.float32)
    p[::7, :] = 0.0  # lots of occupied rows: building them all would be hopeless
    g = GridMap(p, x_min=-10.0, y_min=-127.0, resolution=0.08)
    cols = GridColliders(pymunk.Space(), [g])
    i = cols.track(radius=0.8, reach_per_step=0.01)
    cols.update(i, 0.0, 0.0)
    n = cols.shape_count()
    assert 0 < n < 200
    cols.update(i, 0.1, 0.1)  # within the margin: nothing rebuilt
    assert cols.rebuilds == 1
    cols.update(i, 3.0, 0.0)
    assert cols.rebuilds == 2 and 0 < cols.shape_count() < 200


def test_robot_stops_at_a_grid_wall_and_reports_collision():
    sim = Simulator(world(small_robot(ctrl="twist_ideal"), grids=[grid_with_wall(5.0)]))
    v = sim.vehicles["r1"]
    v.set_twist(10.0, 0.0)
    sim.run(3.0)
    assert v.pose.x + 0.6 == pytest.approx(5.0, abs=0.03)
    assert v.collided and v.in_contact


def test_collision_is_reported_within_three_centimetres_but_not_beyond():
    # Robot front at x = 0.6; walls placed 2 cm and 5 cm ahead of it.
    for gap, expected in ((0.02, True), (0.05, False)):
        wall = WallSegment(0.6 + gap + 0.05, -2, 0.6 + gap + 0.05, 2, thickness=0.1)
        sim = Simulator(world(small_robot(), walls=[wall]))
        sim.run(0.05)
        assert sim.vehicles["r1"].collided is expected


def test_clear_collision_resets_the_latched_flag_when_no_longer_touching():
    wall = WallSegment(0.62, -2, 0.62, 2, thickness=0.02)
    sim = Simulator(world(small_robot(ctrl="twist_ideal"), walls=[wall]))
    v = sim.vehicles["r1"]
    sim.run(0.05)
    assert v.collided
    v.set_twist(-1.0, 0.0)
    sim.run(1.0)
    assert v.collided and not v.in_contact
    v.clear_collision()
    assert not v.collided


def test_robot_pushes_a_dynamic_block_and_ground_friction_stops_it():
    block = BlockSpec("box", Pose2D(2.0, 0.0, 0.0), [(-0.3, -0.3), (0.3, -0.3), (0.3, 0.3),
                                                      (-0.3, 0.3)], mass=5.0,
                      ground_friction=0.5)
    sim = Simulator(world(small_robot(ctrl="twist_ideal"), blocks=[block]))
    v = sim.vehicles["r1"]
    v.set_twist(1.0, 0.0)
    sim.run(4.0)
    bx = sim.physics.blocks[0].body.position.x
    assert bx > 3.5  # pushed along
    assert v.collided
    v.set_twist(-1.0, 0.0)
    sim.run(1.0)
    moved = sim.physics.blocks[0].body.position.x
    sim.run(2.0)
    assert sim.physics.blocks[0].body.position.x == pytest.approx(moved, abs=1e-3)


def test_static_block_is_immovable():
    block = BlockSpec("pillar", Pose2D(2.0, 0.0, math.pi / 4), [], static=True)
    sim = Simulator(world(small_robot(ctrl="twist_ideal"), blocks=[block]))
    v = sim.vehicles["r1"]
    v.set_twist(2.0, 0.0)
    sim.run(4.0)
    assert v.pose.x < 2.0 - 0.6 and v.collided


def test_two_robots_collide_and_both_report_it():
    a = small_robot("a", 0.0, 0.0, 0.0, ctrl="twist_ideal")
    b = small_robot("b", 3.0, 0.0, math.pi, ctrl="twist_ideal")
    sim = Simulator(world(a, b))
    sim.vehicles["a"].set_twist(1.0, 0.0)
    sim.vehicles["b"].set_twist(1.0, 0.0)
    sim.run(3.0)
    pa, pb = sim.vehicles["a"].pose, sim.vehicles["b"].pose
    assert pb.x - pa.x == pytest.approx(1.2, abs=0.05)  # noses touching, no overlap
    assert sim.vehicles["a"].collided and sim.vehicles["b"].collided

"""The compiled clearance gives the numbers the numpy geometry gives, bit for bit: random chassis
polygons against random segments (some on a coarse grid, where ends land on edges and touch),
segments inside the polygon, crossing it, and none at all; and a run's sampled clearance matches."""

from __future__ import annotations

import math

import numpy as np

import practica
from practica.geometry import polygon_clearance
from practica.nav.clearance_kernel import min_polygon_segment_distance
from practica.nav.metrics import Obstacles


def _compiled(poly: np.ndarray, segs: np.ndarray) -> float:
    return max(0.0, min_polygon_segment_distance(poly, segs)) if len(segs) else math.inf


def test_the_kernel_matches_the_numpy_clearance_exactly():
    rng = np.random.default_rng(16)
    for i in range(3000):
        k, m = int(rng.integers(3, 9)), int(rng.integers(0, 25))
        centre = rng.uniform(-2.0, 2.0, 2)
        angles = np.sort(rng.uniform(0.0, 2 * np.pi, k))
        radii = rng.uniform(0.1, 0.6, k)
        poly = np.stack([centre[0] + radii * np.cos(angles), centre[1] + radii * np.sin(angles)], axis=1)
        segs = rng.uniform(-3.0, 3.0, (m, 4))
        if i % 3 == 0:  # on a grid: shared vertices, collinear edges, ends exactly on edges
            poly, segs = np.round(poly, 1), np.round(segs, 1)
        assert _compiled(poly, segs) == polygon_clearance(poly, segs), i


def test_inside_crossing_and_empty_are_zero_zero_and_inf():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    inside = np.array([[0.2, 0.2, 0.8, 0.8]])
    crossing = np.array([[-1.0, 0.5, 2.0, 0.5]])
    away = np.array([[3.0, 0.0, 3.0, 1.0]])
    assert _compiled(square, inside) == polygon_clearance(square, inside) == 0.0
    assert _compiled(square, crossing) == polygon_clearance(square, crossing) == 0.0
    assert _compiled(square, away) == polygon_clearance(square, away) == 2.0
    assert _compiled(square, np.zeros((0, 4))) == polygon_clearance(square, np.zeros((0, 4))) == math.inf


def test_a_worlds_clearance_is_the_numpy_one_along_a_drive():
    ctx = practica.connect("sim", world="mvsim_slam", seed=0)
    try:
        sim = ctx.sim.simulator
        obstacles = Obstacles(sim)
        vehicle = next(iter(sim.vehicles.values()))
        vehicle.set_twist(0.5, 0.3)
        for _ in range(20):
            sim.run(0.25)
            fp = np.asarray(vehicle.footprint_world(), dtype=float).reshape(-1, 2)
            segs, _ = obstacles._candidates(fp)
            expected = 0.0 if obstacles._inside_grid(fp) else polygon_clearance(fp, segs)
            assert obstacles.clearance(vehicle.footprint_world()) == expected
    finally:
        ctx.shutdown()

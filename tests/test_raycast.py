"""Ray casting against grids and segments, checked against analytic geometry."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from practica.sim.raycast import (
    CELL_FREE,
    CELL_OCCUPIED,
    CELL_UNKNOWN,
    SegmentSet,
    StaticScene,
    cast_grid,
    cast_segments,
    grid_cell_states,
    polygon_edges,
    thick_segment_polygon,
    transform_points,
)
from practica.sim.spec import BlockSpec, GridMap, Pose2D, WallSegment, WorldSpec

from .conftest import PACKAGE_DIR

WORLDS = PACKAGE_DIR / "worlds" / "mvsim"
DEMO_WORLD1 = WORLDS / "mvsim_tutorial" / "demo_world1.png"


# ---------------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------------
def room_grid(width: int = 24, height: int = 16, res: float = 0.5, x_min: float = -2.0,
              y_min: float = 1.0) -> GridMap:
    """A free room with a one-cell occupied border; non-square so rows/cols cannot be swapped."""
    p = np.ones((height, width), dtype=np.float32)
    p[0, :] = p[-1, :] = 0.0
    p[:, 0] = p[:, -1] = 0.0
    return GridMap(p_free=p, x_min=x_min, y_min=y_min, resolution=res)


def box_distance(x: float, y: float, angles: np.ndarray, x0: float, x1: float, y0: float,
                 y1: float) -> np.ndarray:
    """Distance from (x, y) inside the box [x0,x1]x[y0,y1] to its boundary along each angle."""
    c, s = np.cos(angles), np.sin(angles)
    with np.errstate(divide="ignore"):
        tx = np.where(c > 0, (x1 - x) / c, np.where(c < 0, (x0 - x) / c, np.inf))
        ty = np.where(s > 0, (y1 - y) / s, np.where(s < 0, (y0 - y) / s, np.inf))
    return np.minimum(tx, ty)


def brute_segments(x: float, y: float, angles: np.ndarray, segs: np.ndarray,
                   max_range: float) -> np.ndarray:
    """Reference: every ray against every segment (no culling), numpy, non-parallel cases."""
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    ex, ey = (segs[:, 2] - segs[:, 0])[None], (segs[:, 3] - segs[:, 1])[None]
    wx, wy = (segs[:, 0] - x)[None], (segs[:, 1] - y)[None]
    den = c * ey - s * ex
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (wx * ey - wy * ex) / den
        u = (wx * s - wy * c) / den
    ok = (np.abs(den) > 1e-12) & (u >= 0) & (u <= 1) & (t >= 0)
    t = np.where(ok, t, np.inf).min(axis=1)
    return np.minimum(t, max_range)


def load_png_grid(path: Path, resolution: float) -> GridMap:
    """Tiny stand-in for the world loader: MVSim's rules for an image without centerpixel.

    grey = 0.3 R + 0.59 G + 0.11 B is p_free; image row 0 is the top (max y); the map spans
    x in [res, (W+1) res] and y likewise.
    """
    from PIL import Image

    img = np.asarray(Image.open(path).convert("RGB"), dtype=np.float64) / 255.0
    grey = 0.3 * img[..., 0] + 0.59 * img[..., 1] + 0.11 * img[..., 2]
    p_free = np.ascontiguousarray(grey[::-1]).astype(np.float32)
    return GridMap(p_free=p_free, x_min=resolution, y_min=resolution, resolution=resolution,
                   source=str(path))


def sampled_grid_ranges(grid: GridMap, x: float, y: float, angles: np.ndarray,
                        max_range: float, step: float) -> np.ndarray:
    """Reference by fine sampling: first sample inside an occupied cell (unknown stops as no-hit)."""
    states = grid_cell_states(grid)
    t = np.arange(0.0, max_range + step, step)
    px = x + np.cos(angles)[:, None] * t[None]
    py = y + np.sin(angles)[:, None] * t[None]
    col = np.floor((px - grid.x_min) / grid.resolution).astype(int)
    row = np.floor((py - grid.y_min) / grid.resolution).astype(int)
    inside = (col >= 0) & (col < grid.width) & (row >= 0) & (row < grid.height)
    st = np.full(px.shape, CELL_UNKNOWN, dtype=np.uint8)  # outside the map: stop, no hit
    st[inside] = states[row[inside], col[inside]]
    out = np.full(len(angles), max_range)
    for i in range(len(angles)):
        stop = np.flatnonzero(st[i] != CELL_FREE)
        if len(stop) and st[i, stop[0]] == CELL_OCCUPIED:
            out[i] = t[stop[0]]
    return out


# ---------------------------------------------------------------------------------------------
# grids
# ---------------------------------------------------------------------------------------------
def test_cell_states_follow_mvsim_thresholds():
    p = np.array([[0.0, 0.49, 0.5, 0.51, 1.0]], dtype=np.float32)
    states = grid_cell_states(GridMap(p, 0.0, 0.0, 1.0))
    assert states.dtype == np.uint8
    assert states.tolist() == [[CELL_OCCUPIED, CELL_OCCUPIED, CELL_UNKNOWN, CELL_FREE, CELL_FREE]]


def test_grid_room_ranges_are_exact_wall_face_distances():
    g = room_grid()
    # inner faces: one cell in from every border
    x0, x1 = g.x_min + g.resolution, g.x_max - g.resolution
    y0, y1 = g.y_min + g.resolution, g.y_max - g.resolution
    angles = np.linspace(-math.pi, math.pi, 721)
    for (x, y) in [(1.3, 4.1), (x0 + 0.01, y1 - 0.2), (3.0, 3.0), (0.0, 5.0)]:
        r = cast_grid(g, x, y, angles, 50.0)
        np.testing.assert_allclose(r, box_distance(x, y, angles, x0, x1, y0, y1), rtol=0,
                                   atol=1e-9)


def test_grid_axis_aligned_rays_hit_cell_boundaries_exactly():
    g = room_grid()
    x, y = 1.25, 4.0
    r = cast_grid(g, x, y, np.array([0.0, math.pi / 2, math.pi, -math.pi / 2]), 50.0)
    assert r[0] == (g.x_max - 0.5) - x
    assert r[1] == pytest.approx((g.y_max - 0.5) - y, abs=1e-12)
    assert r[2] == pytest.approx(x - (g.x_min + 0.5), abs=1e-12)
    assert r[3] == pytest.approx(y - (g.y_min + 0.5), abs=1e-12)


def test_grid_row_zero_is_lowest_y():
    p = np.ones((4, 4), dtype=np.float32)
    p[0, 2] = 0.0  # bottom row, third column: the cell [2,3) x [0,1)
    g = GridMap(p, 0.0, 0.0, 1.0)
    r = cast_grid(g, 2.5, 3.5, np.array([-math.pi / 2]), 10.0)
    assert r[0] == pytest.approx(2.5)


def test_grid_no_hit_is_exactly_max_range():
    p = np.ones((10, 10), dtype=np.float32)
    g = GridMap(p, 0.0, 0.0, 1.0)
    angles = np.linspace(0, 2 * math.pi, 37)
    r = cast_grid(g, 5.0, 5.0, angles, 30.0)
    assert np.all(r == 30.0)  # leaving the map is a no-hit
    r = cast_grid(room_grid(), 1.0, 4.0, angles, 0.3)
    assert np.all(r == 0.3)  # walls beyond max_range


def test_grid_unknown_cells_stop_rays_as_no_hit():
    g = room_grid()
    g.p_free[:, 10] = 0.5  # an unknown column between the robot and the +x wall
    r = cast_grid(g, 1.0, 4.0, np.array([0.0, math.pi]), 40.0)
    assert r[0] == 40.0
    assert r[1] == pytest.approx(1.0 - (g.x_min + 0.5))


def test_grid_ray_starting_inside_occupied_cell_reads_zero():
    g = room_grid()
    r = cast_grid(g, g.x_min + 0.2, 4.0, np.array([0.0, 1.0, math.pi]), 40.0)
    assert np.all(r == 0.0)


def test_grid_ray_starting_on_boundary_of_occupied_cell_facing_away():
    g = room_grid()
    x = g.x_min + 0.5  # exactly on the inner face of the left wall
    r = cast_grid(g, x, 4.0, np.array([0.0, math.pi]), 40.0)
    assert r[0] == pytest.approx(g.x_max - 0.5 - x)
    assert r[1] == 0.0


def test_grid_ray_from_outside_the_map():
    g = room_grid()
    # from the left of the map, aimed at it: hits the outer face of the left wall
    r = cast_grid(g, g.x_min - 3.0, 4.0, np.array([0.0, math.pi, math.pi / 2]), 40.0)
    assert r[0] == pytest.approx(3.0)
    assert r[1] == 40.0 and r[2] == 40.0
    # oblique entry through a corner region
    a = math.atan2(1.0, 1.0)
    r = cast_grid(g, g.x_min - 1.0, g.y_min - 1.0, np.array([a]), 40.0)
    assert r[0] == pytest.approx(math.sqrt(2.0))


def test_grid_ray_through_cell_corner_does_not_leak_through_diagonal_wall():
    # a staircase of cells touching only at corners, crossed exactly at a corner
    p = np.ones((8, 8), dtype=np.float32)
    for k in range(8):
        p[k, 7 - k] = 0.0
    g = GridMap(p, 0.0, 0.0, 1.0)
    r = cast_grid(g, 0.5, 0.5, np.array([math.pi / 4]), 30.0)
    assert r[0] < 30.0
    # the point (4, 4) is the corner shared by cells (row 3, col 4) and (row 4, col 3)
    assert r[0] == pytest.approx(math.sqrt(2) * 3.5)


def test_several_grids_take_the_nearest_hit():
    near = np.ones((10, 10), dtype=np.float32)
    near[:, 6] = 0.0  # a wall at x in [6, 7)
    far = np.ones((10, 30), dtype=np.float32)
    far[:, 20] = 0.0  # a wall at x in [20, 21), and unknown cells to the left
    far[:, 2] = 0.5
    g_near = GridMap(near, 0.0, 0.0, 1.0)
    g_far = GridMap(far, 0.0, 0.0, 1.0)
    scene = StaticScene([g_far, g_near])
    r = scene.cast(0.5, 5.5, np.array([0.0]), 50.0)
    assert r[0] == pytest.approx(5.5)
    # the far grid alone reads no-hit (its unknown column), the near one sees its wall
    assert cast_grid(g_far, 0.5, 5.5, np.array([0.0]), 50.0)[0] == 50.0
    # beyond the near grid's extent only the far grid can answer
    far2 = np.ones((10, 30), dtype=np.float32)
    far2[:, 20] = 0.0
    scene = StaticScene([g_near, GridMap(far2, 0.0, 0.0, 1.0)])
    assert scene.cast(7.5, 5.5, np.array([0.0]), 50.0)[0] == pytest.approx(12.5)


def test_demo_world1_matches_fine_sampling():
    grid = load_png_grid(DEMO_WORLD1, 0.25)
    assert (grid.width, grid.height) == (320, 200)
    assert grid.x_max == pytest.approx(80.25) and grid.y_max == pytest.approx(50.25)
    angles = np.linspace(-math.pi, math.pi, 181)
    x, y = 22.0, 22.0  # mvsim_slam's robot
    exact = cast_grid(grid, x, y, angles, 30.0)
    step = 0.25 / 64
    ref = sampled_grid_ranges(grid, x, y, angles, 30.0, step)
    hits = ref < 30.0
    assert hits.sum() > 100  # the robot is indoors: most rays hit
    # the first sample inside a wall is at most one step past the exact face
    assert np.all(exact[hits] <= ref[hits] + 1e-9)
    assert np.all(ref[hits] - exact[hits] <= step + 1e-9)
    # misses agree except for rays whose exact hit is within a step of max_range
    assert np.all((exact[~hits] == 30.0) | (exact[~hits] > 30.0 - step))


def test_demo_world1_from_many_poses_matches_fine_sampling():
    # also exercises the free-space jumps: open areas, cell-aligned origins, axis-aligned rays
    grid = load_png_grid(DEMO_WORLD1, 0.25)
    scene = StaticScene([grid])
    rng = np.random.default_rng(11)
    step = 0.25 / 32
    poses = [(22.0, 22.0), (40.25, 30.0), (10.0, 10.125)]
    poses += [tuple(p) for p in rng.uniform([0.3, 0.3], [80.2, 50.2], (6, 2))]
    angles = np.r_[np.linspace(-math.pi, math.pi, 9), rng.uniform(-4.0, 4.0, 40)]
    for x, y in poses:
        exact = scene.cast(x, y, angles, 30.0)
        ref = sampled_grid_ranges(grid, x, y, angles, 30.0, step)
        hits = (ref < 30.0) & (ref > 0.0)
        assert np.all(exact[hits] <= ref[hits] + 1e-9)
        assert np.all(ref[hits] - exact[hits] <= step + 1e-9)
        assert np.all((exact[ref == 30.0] == 30.0) | (exact[ref == 30.0] > 30.0 - step))


def test_non_finite_inputs_give_nan_not_a_hang():
    scene = StaticScene([room_grid()])
    r = scene.cast(1.0, 4.0, np.array([0.0, np.nan, np.inf]), 30.0)
    assert r[0] < 30.0 and np.isnan(r[1]) and np.isnan(r[2])
    assert np.all(np.isnan(scene.cast(np.nan, 4.0, np.array([0.0, 1.0]), 30.0)))


# ---------------------------------------------------------------------------------------------
# segments
# ---------------------------------------------------------------------------------------------
def test_single_segment_at_known_distance():
    seg = np.array([[2.0, -1.0, 2.0, 1.0]])
    a = np.array([0.0, math.atan2(0.5, 2.0), math.atan2(1.0, 2.0), math.atan2(1.01, 2.0),
                  math.pi, 0.5 * math.pi])
    r = cast_segments(seg, 0.0, 0.0, a, 10.0)
    assert r[0] == 2.0
    assert r[1] == pytest.approx(math.hypot(2.0, 0.5), abs=1e-12)
    assert r[2] == pytest.approx(math.hypot(2.0, 1.0), abs=1e-12)  # through its end point
    assert r[3] == 10.0  # just past the end point
    assert r[4] == 10.0  # behind
    assert r[5] == 10.0  # parallel, not collinear


def test_ray_collinear_with_segment_hits_its_nearest_point():
    seg = np.array([[3.0, 1.0, 5.0, 1.0]])
    r = cast_segments(seg, 0.0, 1.0, np.array([0.0, math.pi]), 10.0)
    assert r[0] == pytest.approx(3.0)
    assert r[1] == 10.0
    r = cast_segments(seg, 4.0, 1.0, np.array([0.0, math.pi]), 10.0)
    assert np.all(r == 0.0)  # starting on the segment, along it


def test_ray_starting_on_segment_reads_zero():
    seg = np.array([[0.0, -1.0, 0.0, 1.0]])
    r = cast_segments(seg, 0.0, 0.3, np.array([0.0, 2.0, math.pi]), 10.0)
    assert np.all(r == 0.0)


def test_grazing_ray_through_polygon_vertex_is_a_hit():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    ss = SegmentSet.from_polygons([square])
    # aimed exactly at the corner (0, 0) from outside, along the diagonal
    r = cast_segments(ss, -1.0, -1.0, np.array([math.pi / 4]), 10.0)
    assert r[0] == pytest.approx(math.sqrt(2.0))
    # grazing along the bottom edge: hits the corner (0, 0) first
    r = cast_segments(ss, -2.0, 0.0, np.array([0.0]), 10.0)
    assert r[0] == pytest.approx(2.0)
    # tangent to the top-right corner only
    r = cast_segments(ss, 2.0, 0.0, np.array([math.pi * 3 / 4]), 10.0)
    assert r[0] == pytest.approx(math.sqrt(2.0))


def test_regular_polygon_seen_from_its_centre_and_from_outside():
    n, radius = 64, 2.0
    phi = 2 * math.pi * np.arange(n) / n
    pts = np.c_[radius * np.cos(phi), radius * np.sin(phi)] + [5.0, -1.0]
    ss = SegmentSet.from_polygons([pts])
    # from the centre: exactly R at vertices, R cos(pi/n) at edge midpoints
    r = cast_segments(ss, 5.0, -1.0, phi, 10.0)
    np.testing.assert_allclose(r, radius, atol=1e-12)
    r = cast_segments(ss, 5.0, -1.0, phi + math.pi / n, 10.0)
    np.testing.assert_allclose(r, radius * math.cos(math.pi / n), atol=1e-12)
    # from outside along +x, straight at the vertex (3, -1)
    r = cast_segments(ss, 0.0, -1.0, np.array([0.0]), 10.0)
    assert r[0] == pytest.approx(5.0 - radius, abs=1e-12)


def test_culling_never_changes_the_answer():
    rng = np.random.default_rng(3)
    polys = []
    for _ in range(150):
        cx, cy = rng.uniform(-10, 10, 2)
        k = int(rng.integers(3, 9))
        ang = np.sort(rng.uniform(0, 2 * math.pi, k))
        rad = rng.uniform(0.1, 0.8, k)
        polys.append(np.c_[cx + rad * np.cos(ang), cy + rad * np.sin(ang)])
    ss = SegmentSet.from_polygons(polys)
    angles = rng.uniform(-3 * math.pi, 3 * math.pi, 2000)  # any real angle, not only [-pi, pi)
    centre = ss.bounds[0, :2]  # inside the first polygon's bounding circle
    for (x, y) in [(0.0, 0.0), (-11.0, 3.0), (4.2, -7.7), tuple(centre)]:
        for max_range in (25.0, 3.0):
            got = StaticScene(segments=ss).cast(x, y, angles, max_range)
            want = brute_segments(x, y, angles, ss.segments, max_range)
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
            dyn = StaticScene().cast(x, y, angles, max_range, dynamic_segments=ss)
            np.testing.assert_array_equal(dyn, got)


def test_grid_and_segments_agree_on_the_same_geometry():
    res = 0.5
    p = np.ones((30, 40), dtype=np.float32)
    p[10:14, 8:20] = 0.0  # block: x in [4, 10), y in [5, 7)
    p[20:28, 30:32] = 0.0  # block: x in [15, 16), y in [10, 14)
    grid = GridMap(p, 0.0, 0.0, res)
    rects = [(4.0, 10.0, 5.0, 7.0), (15.0, 16.0, 10.0, 14.0), (0.0, 20.0, 0.0, 15.0)]
    polys = [np.array([[a, c], [b, c], [b, d], [a, d]]) for a, b, c, d in rects]
    ss = SegmentSet.from_polygons(polys)  # the last one is the map border (rays leaving = miss)
    angles = np.linspace(-math.pi, math.pi, 360, endpoint=False) + 0.0123
    rng = np.random.default_rng(0)
    for _ in range(20):
        x, y = rng.uniform(0.2, 19.8), rng.uniform(0.2, 14.8)
        if grid_cell_states(grid)[int(y / res), int(x / res)] != CELL_FREE:
            continue
        g = cast_grid(grid, x, y, angles, 100.0)
        s = cast_segments(ss, x, y, angles, 100.0)
        inside_map = g < 100.0  # the grid reads no-hit where the segment set hits the border
        np.testing.assert_allclose(g[inside_map], s[inside_map], rtol=0, atol=1e-9)
        border = box_distance(x, y, angles, 0.0, 20.0, 0.0, 15.0)
        np.testing.assert_allclose(s[~inside_map], border[~inside_map], atol=1e-9)


def test_thick_wall_rectangle_and_its_edges():
    rect = thick_segment_polygon(0.0, 0.0, 4.0, 0.0, 0.2)
    np.testing.assert_allclose(rect, [[0, -0.1], [4, -0.1], [4, 0.1], [0, 0.1]], atol=1e-15)
    edges = polygon_edges(rect)
    assert edges.shape == (4, 4)
    np.testing.assert_allclose(edges[-1], [0, 0.1, 0, -0.1], atol=1e-15)
    # counter-clockwise: positive signed area
    x, y = rect[:, 0], rect[:, 1]
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) == pytest.approx(0.8)
    r = cast_segments(edges, 2.0, 3.0, np.array([-math.pi / 2]), 10.0)
    assert r[0] == pytest.approx(2.9)
    diag = thick_segment_polygon(0.0, 0.0, 3.0, 4.0, 1.0)
    assert np.linalg.norm(diag[1] - diag[0]) == pytest.approx(5.0)
    assert np.linalg.norm(diag[3] - diag[0]) == pytest.approx(1.0)


def test_dynamic_segments_array_and_segment_set():
    scene = StaticScene([room_grid()])
    a = np.array([0.0])
    base = scene.cast(1.0, 4.0, a, 40.0)[0]
    r = scene.cast(1.0, 4.0, a, 40.0, dynamic_segments=np.array([[3.0, 3.0, 3.0, 5.0]]))
    assert r[0] == pytest.approx(2.0)
    box = SegmentSet.from_polygons([[[2.0, 3.5], [2.5, 3.5], [2.5, 4.5], [2.0, 4.5]]])
    assert scene.cast(1.0, 4.0, a, 40.0, dynamic_segments=box)[0] == pytest.approx(1.0)
    box.segments[:, [0, 2]] += 1.0  # moved in place
    box.refresh()
    assert scene.cast(1.0, 4.0, a, 40.0, dynamic_segments=box)[0] == pytest.approx(2.0)
    # the static scene is untouched by dynamic obstacles
    assert scene.cast(1.0, 4.0, a, 40.0)[0] == base


def test_cast_writes_into_out_and_accepts_lists():
    scene = StaticScene(segments=[polygon_edges([[1, -1], [2, -1], [2, 1], [1, 1]])])
    out = np.zeros(3)
    r = scene.cast(0, 0, [0.0, 0.0, math.pi], 5.0, out=out)
    assert r is out
    assert out.tolist() == [1.0, 1.0, 5.0]


def test_empty_scene_reads_max_range():
    r = StaticScene().cast(0.0, 0.0, np.linspace(0, 1, 5), 7.5)
    assert r.dtype == np.float64 and np.all(r == 7.5)


def test_static_scene_from_world_uses_walls_and_static_blocks():
    world = WorldSpec(path=None)
    world.walls.append(WallSegment(5.0, -5.0, 5.0, 5.0, thickness=0.2))
    world.blocks.append(BlockSpec("b1", Pose2D(0.0, 3.0, math.pi / 2),
                                  [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)],
                                  static=True))
    world.blocks.append(BlockSpec("b2", Pose2D(0.0, -3.0, 0.0),
                                  [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)],
                                  static=False))
    scene = StaticScene.from_world(world)
    r = scene.cast(0.0, 0.0, np.array([0.0, math.pi / 2, -math.pi / 2]), 20.0)
    assert r[0] == pytest.approx(4.9)
    assert r[1] == pytest.approx(2.5)
    assert r[2] == 20.0  # movable blocks are dynamic


def test_transform_points():
    pts = transform_points([[1.0, 0.0], [0.0, 2.0]], 1.0, 2.0, math.pi / 2)
    np.testing.assert_allclose(pts, [[1.0, 3.0], [-1.0, 2.0]], atol=1e-15)


def test_segment_set_rejects_bad_starts():
    with pytest.raises(ValueError, match="starts"):
        SegmentSet(np.zeros((2, 4)), np.array([0, 1]))

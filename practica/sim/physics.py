"""The pymunk world: static geometry, pushable blocks, lazy occupancy-grid colliders, contacts.

MVSim runs Box2D with gravity off (a top view) and models everything vertical by hand: wheel
loads and ground friction are forces computed per step (see :mod:`practica.sim.vehicles`),
blocks drag on the ground through friction joints, and occupancy grids only become solid near
the objects that could touch them. This module does the same with pymunk (Chipmunk2D):

* ``WallSegment`` -> a static box ``thickness`` wide centred on the segment.
* static ``BlockSpec`` -> static polygons (convex pieces of the footprint).
* dynamic ``BlockSpec`` -> a body whose ground friction is a pivot joint and a gear joint with no
  position correction (``max_bias = 0``) and forces capped at ``mu*m*g`` (``mu*m*g*r`` for the
  torque), pymunk's top-down friction idiom; MVSim uses two Box2D friction joints at ±r for it.
* occupancy grids -> static rectangles built **lazily** in a square window around each moving
  object, from runs of occupied cells merged into rectangles, rebuilt only when the object moved
  more than a margin. MVSim instead casts a 50-ray scan around each object every step and puts a
  0.8-cell box at each hit; merged rectangles leave no gaps between cells and cost nothing per step.
* contacts: every vehicle shape has a *proximity twin*, the same polygon inflated by
  :data:`CONTACT_CLEARANCE` and marked as a pymunk sensor. The twin's ``begin`` / ``separate``
  callbacks count the vehicle's touching pairs, so "collision" means "touching or closer than
  3 cm", as MVSim's node publishes it, and costs nothing per step while nothing touches.

Units: metres, kilograms, seconds, radians, newtons.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pymunk
from pymunk import autogeometry

from .spec import BlockSpec, GridMap, WallSegment, WorldSpec

CONTACT_CLEARANCE = 0.03
"""Distance (m) below which a vehicle counts as colliding, as MVSim's ``collision`` topic."""

COLLISION_SLOP = 0.002
"""Overlap (m) pymunk tolerates before pushing shapes apart (its default, 0.1, suits pixels)."""

# Collision types (pymunk ``Shape.collision_type``); proximity twins get PROXIMITY_BASE + index.
CT_STATIC = 1
CT_BLOCK = 2
CT_VEHICLE = 3
CT_PROXIMITY_BASE = 1000

# Shape-filter categories: proximity twins must not touch each other (that would report 6 cm).
CAT_SOLID = 0b01
CAT_PROXIMITY = 0b10
SOLID_FILTER = pymunk.ShapeFilter(categories=CAT_SOLID, mask=CAT_SOLID | CAT_PROXIMITY)


def vehicle_filters(group: int) -> tuple[pymunk.ShapeFilter, pymunk.ShapeFilter]:
    """(solid, proximity) filters for the shapes of one vehicle; ``group`` > 0 keeps a vehicle's
    own shapes from colliding with each other."""
    solid = pymunk.ShapeFilter(group=group, categories=CAT_SOLID, mask=CAT_SOLID | CAT_PROXIMITY)
    prox = pymunk.ShapeFilter(group=group, categories=CAT_PROXIMITY, mask=CAT_SOLID)
    return solid, prox


# ---------------------------------------------------------------------------------------------
# Pure geometry helpers
# ---------------------------------------------------------------------------------------------


def polygon_area(points: Sequence[tuple[float, float]]) -> float:
    """Signed area (m^2), positive for counter-clockwise polygons."""
    p = np.asarray(points, dtype=float)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def polygon_mass_properties(
    points: Sequence[tuple[float, float]], mass: float
) -> tuple[tuple[float, float], float]:
    """Centroid (m) and moment of inertia about the centroid (kg m^2) of a uniform polygon.

    Degenerate polygons (zero area) fall back to the vertex mean and a point-cloud moment, so
    odd footprints never produce NaN inertia.
    """
    p = np.asarray(points, dtype=float)
    x0, y0 = p[:, 0], p[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    cross = x0 * y1 - x1 * y0
    a2 = float(cross.sum())  # twice the signed area
    if abs(a2) < 1e-12:
        c = p.mean(axis=0)
        d2 = ((p - c) ** 2).sum(axis=1).mean()
        return (float(c[0]), float(c[1])), mass * float(d2) + 1e-9
    cx = float(((x0 + x1) * cross).sum() / (3.0 * a2))
    cy = float(((y0 + y1) * cross).sum() / (3.0 * a2))
    # Second moment about the origin, then parallel-axis shift to the centroid.
    j0 = float(((x0 * x0 + x0 * x1 + x1 * x1 + y0 * y0 + y0 * y1 + y1 * y1) * cross).sum() / 12.0)
    j_origin = mass * j0 / (0.5 * a2)
    return (cx, cy), j_origin - mass * (cx * cx + cy * cy)


def is_convex(points: Sequence[tuple[float, float]]) -> bool:
    """True when the polygon turns the same way at every vertex (collinear vertices allowed)."""
    p = np.asarray(points, dtype=float)
    if len(p) < 4:
        return True
    d = np.roll(p, -1, axis=0) - p
    cr = d[:, 0] * np.roll(d[:, 1], -1) - d[:, 1] * np.roll(d[:, 0], -1)
    return bool(np.all(cr >= -1e-12) or np.all(cr <= 1e-12))


def convex_parts(points: Sequence[tuple[float, float]]) -> list[list[tuple[float, float]]]:
    """Split a simple polygon into convex pieces (pymunk polygons are convex hulls)."""
    pts = [(float(x), float(y)) for x, y in points]
    if is_convex(pts):
        return [pts]
    if polygon_area(pts) < 0:
        pts = pts[::-1]
    try:
        parts = autogeometry.convex_decomposition([*pts, pts[0]], 1e-4)
    except Exception:  # pragma: no cover - pymunk refuses self-intersecting input
        return [pts]
    out = []
    for part in parts:
        verts = [(float(v.x), float(v.y)) for v in part]
        if len(verts) > 1 and verts[0] == verts[-1]:
            verts = verts[:-1]
        if len(verts) >= 3:
            out.append(verts)
    return out or [pts]


def wall_box(wall: WallSegment) -> list[tuple[float, float]]:
    """The four corners (CCW, world frame) of a wall segment's box."""
    dx, dy = wall.x1 - wall.x0, wall.y1 - wall.y0
    length = math.hypot(dx, dy)
    h = 0.5 * max(wall.thickness, 1e-3)
    if length < 1e-12:
        ny, ux = h, h
        return [(wall.x0 - ux, wall.y0 - ny), (wall.x0 + ux, wall.y0 - ny),
                (wall.x0 + ux, wall.y0 + ny), (wall.x0 - ux, wall.y0 + ny)]
    nx, ny = -dy / length * h, dx / length * h
    return [(wall.x0 - nx, wall.y0 - ny), (wall.x1 - nx, wall.y1 - ny),
            (wall.x1 + nx, wall.y1 + ny), (wall.x0 + nx, wall.y0 + ny)]


def transform_points(points: Sequence[tuple[float, float]], x: float, y: float,
                     yaw: float) -> list[tuple[float, float]]:
    """Local points -> world frame for a pose (x, y, yaw)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return [(x + c * px - s * py, y + s * px + c * py) for px, py in points]


def polygon_edges_array(points: Sequence[tuple[float, float]]) -> np.ndarray:
    """(N, 4) float64 closed-polygon edges x0, y0, x1, y1 (for the laser's segment list)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    return np.hstack([p, np.roll(p, -1, axis=0)])


def merge_cells_to_rectangles(mask: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Cover the True cells of a 2-D mask with disjoint rectangles.

    Returns (row0, col0, row1, col1) with exclusive ends. Each row is split into runs of True
    cells; a run extends the rectangle above it when that rectangle has exactly the same columns.
    This is greedy, not minimal, but walls (long straight runs) come out as one or two boxes.
    """
    rects: list[tuple[int, int, int, int]] = []
    open_: dict[tuple[int, int], int] = {}  # (col0, col1) -> row0 of an open rectangle
    h = mask.shape[0]
    for r in range(h + 1):
        runs: set[tuple[int, int]] = set()
        if r < h:
            row = mask[r]
            if row.any():
                padded = np.concatenate(([False], row, [False]))
                edges = np.flatnonzero(padded[1:] != padded[:-1])
                runs = {(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)}
        for key in [k for k in open_ if k not in runs]:
            rects.append((open_.pop(key), key[0], r, key[1]))
        for key in runs:
            if key not in open_:
                open_[key] = r
    return rects


# ---------------------------------------------------------------------------------------------
# Lazy occupancy-grid colliders
# ---------------------------------------------------------------------------------------------


class _GridWindow:
    """The static rectangles currently built around one moving object."""

    __slots__ = ("cx", "cy", "half", "margin", "shapes")

    def __init__(self, half: float, margin: float) -> None:
        self.cx = math.inf
        self.cy = math.inf
        self.half = half
        self.margin = margin
        self.shapes: list[pymunk.Shape] = []


class GridColliders:
    """Occupied cells of the occupancy grids, solid only near the objects that could hit them.

    ``track(radius, reach_per_step)`` registers an object (vehicle or dynamic block) of bounding
    radius ``radius`` (m) that moves at most ``reach_per_step`` (m) per physics step. ``update(i,
    x, y)`` rebuilds its window when it has moved more than the margin since the last build.
    uma_campus (1888 x 2738 cells) never builds more than the cells around each robot.
    """

    def __init__(self, space: pymunk.Space, grids: Sequence[GridMap],
                 occupied_masks: Sequence[np.ndarray] | None = None) -> None:
        self.space = space
        self.grids = list(grids)
        self.masks = (list(occupied_masks) if occupied_masks is not None
                      else [g.occupied() for g in self.grids])
        self.windows: list[_GridWindow] = []
        self.rebuilds = 0

    def track(self, radius: float, reach_per_step: float) -> int:
        """Register an object; returns its index for :meth:`update`."""
        res = max((g.resolution for g in self.grids), default=0.1)
        margin = max(0.5, 4.0 * res, 4.0 * reach_per_step)
        half = radius + CONTACT_CLEARANCE + margin + reach_per_step + res
        self.windows.append(_GridWindow(half, margin))
        return len(self.windows) - 1

    def window(self, index: int) -> tuple[float, float, float]:
        """(centre x, centre y, margin) in m of object ``index``'s window; an infinite margin
        when there are no grids (nothing ever needs rebuilding)."""
        w = self.windows[index]
        if not self.grids:
            return (0.0, 0.0, math.inf)
        return (w.cx, w.cy, w.margin)

    def update(self, index: int, x: float, y: float) -> None:
        """Rebuild object ``index``'s window if it moved more than the margin (cheap otherwise)."""
        w = self.windows[index]
        if abs(x - w.cx) <= w.margin and abs(y - w.cy) <= w.margin:
            return
        if not self.grids:
            return
        self._rebuild(w, x, y)

    def _rebuild(self, w: _GridWindow, x: float, y: float) -> None:
        self.rebuilds += 1
        if w.shapes:
            self.space.remove(*w.shapes)
            w.shapes = []
        w.cx, w.cy = x, y
        body = self.space.static_body
        for g, mask in zip(self.grids, self.masks, strict=True):
            res = g.resolution
            c0 = max(0, int(math.floor((x - w.half - g.x_min) / res)))
            c1 = min(g.width, int(math.ceil((x + w.half - g.x_min) / res)))
            r0 = max(0, int(math.floor((y - w.half - g.y_min) / res)))
            r1 = min(g.height, int(math.ceil((y + w.half - g.y_min) / res)))
            if c1 <= c0 or r1 <= r0:
                continue
            sub = mask[r0:r1, c0:c1]
            if not sub.any():
                continue
            for ra, ca, rb, cb in merge_cells_to_rectangles(sub):
                left = g.x_min + (c0 + ca) * res
                right = g.x_min + (c0 + cb) * res
                bottom = g.y_min + (r0 + ra) * res
                top = g.y_min + (r0 + rb) * res
                shape = pymunk.Poly(body, [(left, bottom), (right, bottom), (right, top),
                                           (left, top)])
                shape.friction = 0.5
                shape.elasticity = 0.0
                shape.collision_type = CT_STATIC
                shape.filter = SOLID_FILTER
                w.shapes.append(shape)
        if w.shapes:
            self.space.add(*w.shapes)

    def shape_count(self) -> int:
        """Number of grid rectangles currently in the space (for tests and benchmarks)."""
        return sum(len(w.shapes) for w in self.windows)


# ---------------------------------------------------------------------------------------------
# Blocks
# ---------------------------------------------------------------------------------------------


@dataclass(slots=True)
class DynamicBlock:
    """A pushable block: its body, its footprint (block frame) and its bounding radius (m)."""

    spec: BlockSpec
    body: pymunk.Body
    footprint: list[tuple[float, float]]
    radius: float
    grid_index: int = -1

    def footprint_world(self) -> np.ndarray:
        """(K, 2) footprint polygon in the world frame at the block's current pose."""
        x, y = self.body.position
        return np.asarray(transform_points(self.footprint, x, y, self.body.angle))


def _block_shapes(body: pymunk.Body, footprint: Sequence[tuple[float, float]], block: BlockSpec,
                  collision_type: int) -> list[pymunk.Shape]:
    shapes: list[pymunk.Shape] = []
    for part in convex_parts(footprint):
        shape = pymunk.Poly(body, part)
        shape.friction = float(block.lateral_friction)
        shape.elasticity = float(min(max(block.restitution, 0.0), 1.0))
        shape.collision_type = collision_type
        shape.filter = SOLID_FILTER
        shapes.append(shape)
    return shapes


def block_footprint(block: BlockSpec) -> list[tuple[float, float]]:
    """The block's collision polygon in its own frame (MVSim's default 1 m square if empty)."""
    if len(block.footprint) >= 3:
        return [(float(x), float(y)) for x, y in block.footprint]
    return [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)]


# ---------------------------------------------------------------------------------------------
# The world
# ---------------------------------------------------------------------------------------------


class PhysicsWorld:
    """A pymunk space holding a world's static geometry, dynamic blocks and grid colliders.

    Vehicles add their own bodies (see :class:`practica.sim.vehicles.Vehicle`); the world only
    provides the space, the contact callbacks and the static segments the lasers see.
    """

    def __init__(self, world: WorldSpec, dt: float,
                 occupied_masks: Sequence[np.ndarray] | None = None) -> None:
        self.dt = float(dt)
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)  # top view: gravity only enters through wheel loads
        space.iterations = 10
        space.collision_slop = COLLISION_SLOP
        space.sleep_time_threshold = math.inf
        self.space = space
        self.gravity = float(world.gravity)
        static = space.static_body

        self.static_segments: list[np.ndarray] = []  # laser segments of walls + static blocks
        statics: list[pymunk.Shape] = []
        for wall in world.walls:
            box = wall_box(wall)
            shape = pymunk.Poly(static, box)
            shape.friction = 0.5
            shape.collision_type = CT_STATIC
            shape.filter = SOLID_FILTER
            statics.append(shape)
            self.static_segments.append(polygon_edges_array(box))

        self.blocks: list[DynamicBlock] = []
        for block in world.blocks:
            fp = block_footprint(block)
            p = block.pose
            if block.static:
                world_fp = transform_points(fp, p.x, p.y, p.yaw)
                statics.extend(_block_shapes(static, world_fp, block, CT_STATIC))
                self.static_segments.append(polygon_edges_array(world_fp))
                continue
            self.blocks.append(self._add_dynamic_block(block, fp))
        if statics:
            space.add(*statics)

        self.grids = GridColliders(space, world.grids, occupied_masks)
        for b in self.blocks:
            b.grid_index = self.grids.track(b.radius, 0.05)

    def _add_dynamic_block(self, block: BlockSpec, fp: list[tuple[float, float]]) -> DynamicBlock:
        mass = max(float(block.mass), 1e-3)
        (cx, cy), moment = polygon_mass_properties(fp, mass)
        body = pymunk.Body(mass, max(moment, 1e-6))
        body.center_of_gravity = (cx, cy)
        body.angle = block.pose.yaw  # angle first: Chipmunk rotates about the centre of gravity
        body.position = (block.pose.x, block.pose.y)
        shapes = _block_shapes(body, fp, block, CT_BLOCK)
        radius = max(math.hypot(x, y) for x, y in fp)
        # Ground friction (Coulomb, no stiction spring): velocity-only joints, capped forces.
        fmax = max(float(block.ground_friction), 0.0) * mass * self.gravity
        pivot = pymunk.PivotJoint(self.space.static_body, body, (0.0, 0.0), (cx, cy))
        pivot.max_bias = 0.0
        pivot.max_force = fmax
        gear = pymunk.GearJoint(self.space.static_body, body, 0.0, 1.0)
        gear.max_bias = 0.0
        gear.max_force = fmax * max(radius, 1e-3)
        self.space.add(body, *shapes, pivot, gear)
        return DynamicBlock(block, body, fp, radius)

    def on_touch(self, collision_type: int, begin: Callable, separate: Callable) -> None:
        """Call ``begin`` when a proximity twin of this type starts touching something and
        ``separate`` when that pair parts (also when a grid collider under it is removed), so
        contacts cost Python time only when they start or end."""
        self.space.on_collision(collision_type, None, begin=begin, separate=separate)

    def static_segment_array(self) -> np.ndarray:
        """(N, 4) float64 segments of walls and static blocks for the laser scene."""
        if not self.static_segments:
            return np.zeros((0, 4), dtype=np.float64)
        return np.ascontiguousarray(np.vstack(self.static_segments), dtype=np.float64)

    def update_blocks_grid(self) -> None:
        """Keep grid colliders around dynamic blocks (they can be pushed into grid walls)."""
        for b in self.blocks:
            x, y = b.body.position
            self.grids.update(b.grid_index, x, y)

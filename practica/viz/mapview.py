"""Top-down pictures of a world: occupancy grid, walls, blocks, vehicles, laser points, trails.

Everything draws onto a given matplotlib Axes so notebooks, the CLI demo and GIF export share one
renderer. Grids are drawn with ``imshow`` in world coordinates (origin="lower"), so the picture's
axes are metres in the world frame, like RViz's top view.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Polygon as PolygonPatch

from practica.sim.spec import Pose2D, WorldSpec

FREE, OCCUPIED, UNKNOWN = 1.0, 0.15, 0.6


def _transform(points: Sequence[tuple[float, float]], pose: Pose2D) -> np.ndarray:
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    return np.column_stack((pose.x + c * pts[:, 0] - s * pts[:, 1], pose.y + s * pts[:, 0] + c * pts[:, 1]))


def footprint_patch(footprint: Sequence[tuple[float, float]], pose: Pose2D, **style) -> PolygonPatch:
    """A patch of a polygon given in a body frame, placed at ``pose``."""
    style = {"facecolor": "tab:blue", "edgecolor": "k", "alpha": 0.8, "zorder": 5, **style}
    return PolygonPatch(_transform(footprint, pose), closed=True, **style)


def draw_world(ax: Axes, world: WorldSpec, *, vehicles: bool = True, max_cells: int = 1_500_000) -> None:
    """Grid(s), walls and blocks; vehicles at their initial poses when ``vehicles``.

    Grids larger than ``max_cells`` are subsampled for display only.
    """
    for grid in world.grids:
        img = np.full(grid.p_free.shape, FREE, dtype=np.float32)
        img[grid.occupied()] = OCCUPIED
        img[grid.unknown()] = UNKNOWN
        step = max(1, int(math.ceil(math.sqrt(img.size / max_cells))))
        ax.imshow(img[::step, ::step], cmap="gray", vmin=0, vmax=1, origin="lower", interpolation="nearest",
                  extent=(grid.x_min, grid.x_max, grid.y_min, grid.y_max), zorder=0)
    for w in world.walls:
        ax.plot([w.x0, w.x1], [w.y0, w.y1], color="0.2", linewidth=max(1.0, w.thickness * 20), zorder=2,
                solid_capstyle="butt")
    for b in world.blocks:
        ax.add_patch(footprint_patch(b.footprint, b.pose, facecolor="tab:brown" if not b.static else "0.35",
                                     alpha=0.9, zorder=3))
    if vehicles:
        for v in world.vehicles:
            ax.add_patch(footprint_patch(v.dynamics.chassis.footprint, v.init_pose, alpha=0.4))
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    bounds = world_bounds(world)
    if bounds is not None:
        ax.set_xlim(bounds[0], bounds[1])
        ax.set_ylim(bounds[2], bounds[3])


def world_bounds(world: WorldSpec, margin: float = 1.0) -> tuple[float, float, float, float] | None:
    """Extent of everything in the world: grids, walls, blocks and vehicles."""
    xs: list[float] = []
    ys: list[float] = []
    b = world.map_bounds()
    if b is not None:
        xs += [b[0], b[1]]
        ys += [b[2], b[3]]
    for w in world.walls:
        xs += [w.x0, w.x1]
        ys += [w.y0, w.y1]
    for blk in world.blocks:
        xs.append(blk.pose.x)
        ys.append(blk.pose.y)
    for v in world.vehicles:
        xs.append(v.init_pose.x)
        ys.append(v.init_pose.y)
    if not xs:
        return None
    return (min(xs) - margin, max(xs) + margin, min(ys) - margin, max(ys) + margin)


def draw_run(ax: Axes, world: WorldSpec, trails: dict[str, np.ndarray], *,
             final_poses: dict[str, Pose2D] | None = None,
             scan_points: dict[str, np.ndarray] | None = None,
             collided: dict[str, bool] | None = None,
             goal: tuple[float, float] | None = None) -> None:
    """A run: the world, each vehicle's trail (N,2), its final footprint and last laser points."""
    draw_world(ax, world, vehicles=False)
    footprints = {v.name: v.dynamics.chassis.footprint for v in world.vehicles}
    for name, trail in trails.items():
        trail = np.asarray(trail, dtype=float).reshape(-1, 2)
        if len(trail):
            ax.plot(trail[:, 0], trail[:, 1], "-", linewidth=1.5, zorder=4, label=f"{name} trail")
            ax.plot(trail[0, 0], trail[0, 1], "o", color="tab:green", zorder=6)
        if final_poses and name in final_poses:
            hit = bool(collided and collided.get(name))
            ax.add_patch(footprint_patch(footprints[name], final_poses[name],
                                         facecolor="tab:red" if hit else "tab:blue"))
        if scan_points and name in scan_points and len(scan_points[name]):
            pts = scan_points[name]
            ax.plot(pts[:, 0], pts[:, 1], ".", color="tab:red", markersize=2, zorder=6)
    if goal is not None:
        ax.plot(goal[0], goal[1], "*", color="gold", markersize=16, markeredgecolor="k", zorder=7)


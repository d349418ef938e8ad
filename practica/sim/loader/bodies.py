"""Static and movable bodies: ``<block>``, ``<walls>`` and ``<element class="vertical_plane">``.

Semantics from ``Block.cpp``, ``World_walls.cpp`` and ``WorldElements/VerticalPlane.cpp``:

* A block's footprint is its ``<shape>`` (3..8 points; Box2D's limit); else a ``<geometry>`` is
  only visual, unless ``<shape_from_visual/>`` asks for its bounding box (a cylinder collides as
  its square, MVSim's box geometry spans [0, lx] x [0, ly]); else the 1 m square. A visual mesh
  (``<visual><model_uri>``) is never loaded: its footprint falls back to the block's own shape.
* Scalar parameters are read from the instance and *then* from its class, so the class wins (this
  is what MVSim does); elements (shape, geometry, init_pose) are looked up instance first.
* ``<walls>``: ``<shape>`` points taken in pairs, one static box per pair, ``wallThickness`` wide
  and ``wallHeight`` tall; an end that touches an earlier wall is pushed out by half a thickness.
* ``vertical_plane``: one wall from (x0, y0) to (x1, y1), ``thickness`` wide, split by its doors
  (windows still collide).
"""

from __future__ import annotations

import math

import numpy as np

from ..spec import BlockSpec, Point2, Pose2D, WallSegment
from .context import LoadContext
from .limits import BLOCKS, ELEMENTS
from .xml_tree import Node

MAX_POLYGON_VERTICES = 8  # Box2D's b2_maxPolygonVertices, asserted by MVSim
DEFAULT_BLOCK_SHAPE: list[Point2] = [(-0.5, -0.5), (-0.5, 0.5), (0.5, 0.5), (0.5, -0.5)]


def parse_shape(node: Node) -> list[Point2]:
    """``<shape><pt>x y</pt>...</shape>``: at least 3 points. ``<pt>`` text is not substituted."""
    pts: list[Point2] = []
    for pt in node.findall("pt"):
        tokens = pt.text.split()
        try:
            if len(tokens) < 2:
                raise ValueError
            pts.append((float(tokens[0]), float(tokens[1])))
        except ValueError:
            raise pt.error(f"expected '<pt>X Y</pt>', got '{pt.text.strip()}'") from None
    if len(pts) < 3:
        raise node.error(f"<shape> needs 3 or more <pt>X Y</pt> entries, got {len(pts)}")
    return pts


def check_polygon(node: Node, pts: list[Point2]) -> list[Point2]:
    if len(pts) > MAX_POLYGON_VERTICES:
        raise node.error(
            f"a collision polygon may have at most {MAX_POLYGON_VERTICES} vertices "
            f"(Box2D limit, as in MVSim), got {len(pts)}"
        )
    return pts


def box(xmin: float, xmax: float, ymin: float, ymax: float) -> list[Point2]:
    return [(xmin, ymin), (xmin, ymax), (xmax, ymax), (xmax, ymin)]


def geometry_bounds(node: Node, ctx: LoadContext) -> tuple[list[Point2], float, float]:
    """(footprint, zmin, zmax) of a ``<geometry type=...>`` visual's bounding box."""
    kind = ctx.parse(node, node.attrib.get("type", ""), what="type").strip()
    if not kind:
        raise node.error("geometry type attribute is missing, i.e. <geometry type='...'/>")

    def positive(name: str) -> float:
        v = ctx.attr_number(node, name, 0.0)
        if not v > 0:
            raise node.error(f"missing or non-positive '{name}' attribute for {kind} geometry")
        return v

    if kind == "cylinder":
        r, length = positive("radius"), positive("length")
        return box(-r, r, -r, r), 0.0, length
    if kind == "sphere":
        r = positive("radius")
        return box(-r, r, -r, r), -r, r
    if kind == "box":
        lx, ly, lz = positive("lx"), positive("ly"), positive("lz")
        return box(0.0, lx, 0.0, ly), 0.0, lz
    if kind == "ramp":
        lx, ly, lz = positive("lx"), positive("ly"), positive("lz")
        return box(0.0, lx, -0.5 * ly, 0.5 * ly), 0.0, lz
    if kind == "semi_cylinder_bump":
        lx, ly, lz = positive("lx"), positive("ly"), positive("lz")
        return box(-0.5 * lx, 0.5 * lx, -0.5 * ly, 0.5 * ly), 0.0, lz
    raise node.error(f"unknown type in <geometry type='{kind}'>")


def first(nodes: list[Node], tag: str) -> Node | None:
    """MVSim's JointXMLnode::first_node: the first ``tag`` child across the merged sources."""
    for n in nodes:
        found = n.find(tag)
        if found is not None:
            return found
    return None


def read_init_pose(ctx: LoadContext, node: Node, sources: list[Node]) -> Pose2D:
    """The mandatory ``<init_pose>x y yaw_deg</init_pose>`` of a block or vehicle, or its
    ``<init_pose3d>x y z yaw pitch roll</init_pose3d>`` form (degrees; only x, y, yaw are kept)."""
    pose_node = first(sources, "init_pose")
    if pose_node is not None:
        return ctx.pose(pose_node, "init_pose")
    pose3 = first(sources, "init_pose3d")
    if pose3 is not None:
        x, y, _z, yaw, _p, _r = ctx.numbers(pose3, pose3.text, "init_pose3d", (6,))
        return Pose2D(x, y, math.radians(yaw))
    raise node.error("missing required XML node <init_pose>x y phi</init_pose>")


_BLOCK_PARAMS = ("mass", "zmin", "zmax", "ground_friction", "lateral_friction", "restitution")


def build_block(node: Node, ctx: LoadContext) -> BlockSpec | None:
    """A BlockSpec from a ``<block>`` (merged with its ``block:class``); None if intangible."""
    ctx.charge(node, BLOCKS)
    sources = [node]
    class_name = ""
    if "class" in node.attrib:
        class_name = ctx.parse(node, node.attrib["class"], what="class").strip()
        class_node = ctx.block_classes.get(class_name)
        if class_node is None:
            known = ", ".join(sorted(ctx.block_classes)) or "none"
            raise node.error(f"block class '{class_name}' is undefined (defined: {known})")
        sources.append(class_node)
        ctx.charge(node, ELEMENTS, class_node.count())  # the instance was counted by the walk

    if "name" in node.attrib and node.attrib["name"].strip():
        name = ctx.parse(node, node.attrib["name"], what="name").strip()
    else:
        ctx.block_counter += 1
        name = f"block{ctx.block_counter:03d}"

    values: dict[str, float] = {}
    static = intangible = False
    for src in sources:  # instance first, then class: the class overrides (as in MVSim)
        for child in src.children:
            if child.tag in _BLOCK_PARAMS:
                values[child.tag] = ctx.number(child, child.text, child.tag)
            elif child.tag == "static":
                static = ctx.boolean(child, child.text, "static")
            elif child.tag == "intangible":
                intangible = ctx.boolean(child, child.text, "intangible")

    footprint = list(DEFAULT_BLOCK_SHAPE)
    geom_z: tuple[float, float] | None = None
    shape_node = first(sources, "shape")
    geom_node = first(sources, "geometry")
    if shape_node is not None:
        footprint = parse_shape(shape_node)
    elif geom_node is not None:
        geom_fp, gz0, gz1 = geometry_bounds(geom_node, ctx)
        if first(sources, "shape_from_visual") is not None:
            footprint, geom_z = geom_fp, (gz0, gz1)
    sfv = first(sources, "shape_from_visual")
    if sfv is not None and geom_z is None:
        visual = first(sources, "visual")
        if visual is None and geom_node is None:
            raise sfv.error(
                "<shape_from_visual/> found but neither <visual> nor <geometry> entries"
            )
        ctx.warn(
            "shape_from_visual:mesh",
            f"{sfv.file}:{sfv.line}: practica does not load 3D meshes; <shape_from_visual/> of a "
            "<visual> model falls back to the block's box footprint",
        )
    check_polygon(shape_node or node, footprint)

    if geom_z is not None:
        zmin, zmax = geom_z
    elif "zmin" in values and "zmax" in values:
        zmin, zmax = values["zmin"], values["zmax"]
    else:
        zmin, zmax = 0.0, 1.0  # MVSim resets both when either is missing

    pose = read_init_pose(ctx, node, sources)

    if intangible:
        # MVSim gives intangible blocks no collision body; they only carry poses/sensors.
        ctx.warn(
            "block:intangible",
            f"{node.file}:{node.line}: intangible blocks (no collision, pose publishing only) "
            "are not simulated; skipped",
        )
        return None
    mass = values.get("mass", 30.0)
    if not mass > 0 and not static:
        raise node.error(f"block mass must be positive, got {mass}")
    return BlockSpec(
        name=name,
        pose=pose,
        footprint=footprint,
        static=static,
        mass=mass,
        zmin=zmin,
        zmax=zmax,
        ground_friction=values.get("ground_friction", 0.5),
        lateral_friction=values.get("lateral_friction", 0.5),
        restitution=values.get("restitution", 0.01),
        class_name=class_name,
        source_line=node.line,
    )


# --------------------------------------------------------------------------- walls


def _parse_matlab_matrix(text: str) -> np.ndarray:
    rows = [r for r in text.strip().strip("[]").split(";") if r.strip()]
    mat = np.array([[float(v) for v in r.replace(",", " ").split()] for r in rows], dtype=float)
    if mat.shape != (4, 4):
        raise ValueError(f"expected a 4x4 matrix, got shape {mat.shape}")
    return mat


def build_walls(node: Node, ctx: LoadContext) -> list[WallSegment]:
    """Wall segments of a ``<walls>`` element (``<shape>`` points in pairs)."""
    thickness, height = 0.10, 2.0
    transform = np.eye(4)
    model_uri: Node | None = None
    for child in node.children:
        if child.tag == "wallThickness":
            thickness = ctx.number(child, child.text, child.tag)
        elif child.tag == "wallHeight":
            height = ctx.number(child, child.text, child.tag)
        elif child.tag == "transformation":
            try:
                transform = _parse_matlab_matrix(ctx.text_of(child))
            except ValueError as exc:
                raise child.error(f"cannot parse the transformation matrix: {exc}") from None
        elif child.tag == "model_uri":
            model_uri = child
    if not thickness > 0:
        raise node.error(f"wallThickness must be positive, got {thickness}")
    shape = node.find("shape")
    if shape is None:
        if model_uri is None:
            raise node.error("<walls> needs a <shape> (or a <model_uri>)")
        ctx.warn(
            "walls:model_uri",
            f"{model_uri.file}:{model_uri.line}: walls from a 3D model "
            f"('{model_uri.text.strip()}') are not supported by practica; skipped",
        )
        return []
    pts = parse_shape(shape)
    if len(pts) % 2:
        raise shape.error(f"<walls> points come in pairs (one segment each), got {len(pts)}")
    tf = [
        (
            float(transform[0, 0] * x + transform[0, 1] * y + transform[0, 3]),
            float(transform[1, 0] * x + transform[1, 1] * y + transform[1, 3]),
        )
        for x, y in pts
    ]
    segments: list[WallSegment] = []
    seen = _PointsNear(1.01 * thickness)
    half = 0.5 * thickness
    for i in range(0, len(tf), 2):
        (x0, y0), (x1, y1) = tf[i], tf[i + 1]
        length = math.hypot(x1 - x0, y1 - y0)
        if length == 0:
            raise shape.error(f"wall segment {i // 2 + 1} has zero length")
        if not math.isfinite(length):
            raise shape.error(f"wall segment {i // 2 + 1} has a non-finite end point")
        ux, uy = (x1 - x0) / length, (y1 - y0) / length
        e0 = (x0 - ux * half, y0 - uy * half) if seen.near(x0, y0) else (x0, y0)
        e1 = (x1 + ux * half, y1 + uy * half) if seen.near(x1, y1) else (x1, y1)
        seen.add(x0, y0)
        seen.add(x1, y1)
        segments.append(WallSegment(e0[0], e0[1], e1[0], e1[1], thickness, 0.0, height))
    return segments


class _PointsNear:
    """Points binned in square cells of side ``radius``: "is any point closer than radius?" looks
    at the 3 x 3 cells around, so a wall of n points costs O(n), not O(n^2)."""

    def __init__(self, radius: float):
        self.radius = radius
        self.r2 = radius * radius
        self.cells: dict[tuple[int, int], list[Point2]] = {}

    def _cell(self, x: float, y: float) -> tuple[int, int]:
        # Clamped so that absurd coordinates or radii never overflow; clamping keeps neighbours
        # in neighbouring (or the same) cells, so the answer stays exact.
        r = self.radius
        return (
            math.floor(min(1e18, max(-1e18, x / r))),
            math.floor(min(1e18, max(-1e18, y / r))),
        )

    def add(self, x: float, y: float) -> None:
        self.cells.setdefault(self._cell(x, y), []).append((x, y))

    def near(self, x: float, y: float) -> bool:
        cx, cy = self._cell(x, y)
        cells, r2 = self.cells, self.r2
        for i in (cx - 1, cx, cx + 1):
            for j in (cy - 1, cy, cy + 1):
                for qx, qy in cells.get((i, j), ()):
                    if (x - qx) ** 2 + (y - qy) ** 2 < r2:
                        return True
        return False


def build_vertical_plane(node: Node, ctx: LoadContext) -> list[WallSegment]:
    """Wall segments of one ``vertical_plane`` element (split at doors)."""
    vals = {
        "x0": -10.0,
        "x1": -10.0,
        "y0": -10.0,
        "y1": 10.0,
        "z": 0.0,
        "height": 3.0,
        "thickness": 0.02,
    }
    for child in node.children:
        if child.tag in vals:
            vals[child.tag] = ctx.number(child, child.text, child.tag)
    x0, y0, x1, y1 = vals["x0"], vals["y0"], vals["x1"], vals["y1"]
    length = math.hypot(x1 - x0, y1 - y0)
    if length == 0:
        raise node.error("vertical_plane needs two different end points (x0 y0) and (x1 y1)")
    if not vals["thickness"] > 0:
        raise node.error(f"thickness must be positive, got {vals['thickness']}")
    doors: list[tuple[float, float]] = []
    for child in node.children:
        if child.tag != "door":
            continue
        position, width = 0.5, 1.0
        for key, value in child.attrib.items():
            if key == "position":
                position = ctx.number(child, value, "position")
            elif key == "width":
                width = ctx.number(child, value, "width")
        for sub in child.children:
            if sub.tag == "position":
                position = ctx.number(sub, sub.text, "position")
            elif sub.tag == "width":
                width = ctx.number(sub, sub.text, "width")
        if width <= 0:
            continue
        position = min(1.0, max(0.0, position))
        doors.append((position * length - 0.5 * width, position * length + 0.5 * width))
    doors.sort()
    merged: list[list[float]] = []
    for a, b in doors:
        if not merged or merged[-1][1] < a:
            merged.append([a, b])
        else:
            merged[-1][1] = max(merged[-1][1], b)
    ux, uy = (x1 - x0) / length, (y1 - y0) / length
    z0 = vals["z"]
    z1 = z0 + vals["height"]
    out: list[WallSegment] = []
    pos = 0.0
    spans: list[tuple[float, float]] = []
    for a, b in merged:
        if pos < a:
            spans.append((pos, min(a, length)))
        pos = b
    if pos < length:
        spans.append((pos, length))
    for a, b in spans:
        out.append(
            WallSegment(
                x0 + ux * a, y0 + uy * a, x0 + ux * b, y0 + uy * b, vals["thickness"], z0, z1
            )
        )
    return out

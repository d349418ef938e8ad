"""``<vehicle>`` elements -> VehicleSpec, following ``VehicleBase.cpp`` and the dynamics classes.

How MVSim merges sources (``JointXMLnode``): an element (``dynamics``, ``friction``,
``odometry``, ``init_pose``...) is taken from the first of [files included by the instance, the
instance, its ``vehicle:class``] that has it, so an instance's ``<dynamics>`` replaces the class's
whole; sensors are collected from all three, in that order. Unnamed vehicles are ``veh1``,
``veh2``... in order of creation.

Defaults (``VehicleDifferential.h/.cpp``, ``VehicleAckermann*.cpp``, ``Wheel.h``):
differential chassis 15 kg, z 0.05..0.6, the 6-point default polygon; Ackermann 500 kg,
z 0.2..1.4; wheels 2 kg, 0.2 m wide, 0.4 m diameter; front Ackermann wheels always at
(f_wheels_x, +-f_wheels_d/2) (1.3, 2.0); max steering 30 deg; controller ``raw`` when none.
"""

from __future__ import annotations

import math

from ..spec import (
    ChassisSpec,
    ControllerSpec,
    DynamicsSpec,
    FrictionSpec,
    OdometryNoiseSpec,
    Point2,
    SensorSpec,
    VehicleSpec,
    WheelSpec,
)
from .bodies import check_polygon, first, parse_shape, read_init_pose
from .context import LoadContext
from .includes import RETAIN_FOR_VEHICLES, include_path, including, read_include
from .limits import ELEMENTS, VEHICLES
from .sensors import parse_sensor
from .xml_tree import Node

DIFFERENTIAL_WHEELS: dict[str, list[tuple[str, float, float]]] = {
    "differential": [("l_wheel", 0.0, 0.5), ("r_wheel", 0.0, -0.5)],
    "differential_3_wheels": [
        ("l_wheel", 0.0, 0.5),
        ("r_wheel", 0.0, -0.5),
        ("caster_wheel", 0.5, 0.0),
    ],
    # MVSim's index order: LR, RR, LF, RF
    "differential_4_wheels": [
        ("lr_wheel", 0.0, 0.5),
        ("rr_wheel", 0.0, -0.5),
        ("lf_wheel", 0.5, 0.5),
        ("rf_wheel", 0.5, -0.5),
    ],
}
ACKERMANN_WHEELS = [
    ("rl_wheel", 0.0, 0.9),
    ("rr_wheel", 0.0, -0.9),
    ("fl_wheel", 1.3, 0.9),
    ("fr_wheel", 1.3, -0.9),
]

DIFFERENTIAL_CHASSIS: list[Point2] = [
    (-0.4, -0.5),
    (-0.4, 0.5),
    (0.4, 0.5),
    (0.6, 0.3),
    (0.6, -0.3),
    (0.4, -0.5),
]
ACKERMANN_CHASSIS: list[Point2] = [
    (-0.8, -1.0),
    (-0.8, 1.0),
    (1.5, 0.9),
    (1.8, 0.8),
    (1.8, -0.8),
    (1.5, -0.9),
]

CONTROLLERS = {
    "differential": ("raw", "twist_pid", "twist_ideal"),
    "ackermann": ("raw", "twist_front_steer_pid", "front_steer_pid", "twist_ideal"),
    "ackermann_drivetrain": ("raw", "twist_front_steer_pid", "front_steer_pid"),
}
# Controller parameters MVSim reads in degrees; stored here in radians (SI) under the same name.
DEGREE_PARAMS = frozenset({"W", "STEER_ANG", "steer_ang_deg"})
DRIVETRAIN_PARAMS = (
    "front_rear_split",
    "front_rear_bias",
    "front_left_right_split",
    "front_left_right_bias",
    "rear_left_right_split",
    "rear_left_right_bias",
)
DRIVETRAIN_TYPES = (
    "open_front",
    "open_rear",
    "open_4wd",
    "torsen_front",
    "torsen_rear",
    "torsen_4wd",
)


def _wheel(node: Node | None, ctx: LoadContext, default_x: float, default_y: float) -> WheelSpec:
    """A wheel from ``<xx_wheel pos="x y [yaw_deg]" mass width diameter>``.

    Quirk kept from MVSim: a wheel element *without* ``pos`` gets Wheel's own default (0, -0.5),
    not the per-layout default, which only applies when the element is absent.
    """
    if node is None:
        return WheelSpec(default_x, default_y)
    w = WheelSpec(0.0, -0.5)
    if "pos" in node.attrib:
        vals = ctx.numbers(node, node.attrib["pos"], "attribute pos", (2, 3))
        w.x, w.y = vals[0], vals[1]
        w.yaw = math.radians(vals[2]) if len(vals) > 2 else 0.0
    w.mass = ctx.attr_number(node, "mass", w.mass)
    w.width = ctx.attr_number(node, "width", w.width)
    w.diameter = ctx.attr_number(node, "diameter", w.diameter)
    if not (w.diameter > 0 and w.width > 0 and w.mass > 0):
        raise node.error("wheel mass, width and diameter must be positive")
    return w


def _controller(dyn: Node, ctx: LoadContext, family: str) -> ControllerSpec:
    node = dyn.find("controller")
    if node is None:
        return ControllerSpec(kind="raw")
    kind = ctx.parse(node, node.attrib.get("class", ""), what="class").strip()
    if not kind:
        raise node.error("missing 'class' attribute in <controller>")
    if kind not in CONTROLLERS[family]:
        raise node.error(
            f"unknown controller class '{kind}' for {family} dynamics "
            f"(one of: {', '.join(CONTROLLERS[family])})"
        )
    params: dict[str, float] = {}
    for child in node.children:
        text = ctx.text_of(child)
        low = text.lower()
        if low in ("true", "false"):
            params[child.tag] = 1.0 if low == "true" else 0.0
            continue
        value = ctx.number(child, child.text, child.tag)
        params[child.tag] = math.radians(value) if child.tag in DEGREE_PARAMS else value
    return ControllerSpec(kind=kind, params=params)


def _wheels_box(wheels: list[WheelSpec]) -> list[Point2]:
    """Fallback footprint when the chassis shape would come from a mesh: a box around the wheels,
    at least as long as it is wide (small robots' wheels sit near the centre of the body)."""
    xs0 = min(w.x - 0.5 * w.diameter for w in wheels)
    xs1 = max(w.x + 0.5 * w.diameter for w in wheels)
    ys0 = min(w.y - 0.5 * w.width for w in wheels)
    ys1 = max(w.y + 0.5 * w.width for w in wheels)
    cx, cy = 0.5 * (xs0 + xs1), 0.5 * (ys0 + ys1)
    hy = 0.5 * (ys1 - ys0)
    hx = max(0.5 * (xs1 - xs0), hy)
    return [(cx - hx, cy - hy), (cx - hx, cy + hy), (cx + hx, cy + hy), (cx + hx, cy - hy)]


def _dynamics(
    dyn: Node, kind: str, sources: list[Node], ctx: LoadContext, vehicle_name: str
) -> DynamicsSpec:
    family = "differential" if kind.startswith("differential") else kind
    params: dict[str, float] = {}
    max_steer: float | None = None
    if family == "differential":
        chassis = ChassisSpec(15.0, 0.05, 0.6, list(DIFFERENTIAL_CHASSIS))
        wheels = [_wheel(dyn.find(n), ctx, x, y) for n, x, y in DIFFERENTIAL_WHEELS[kind]]
    else:
        chassis = ChassisSpec(500.0, 0.20, 1.40, list(ACKERMANN_CHASSIS))
        wheels = [_wheel(dyn.find(n), ctx, x, y) for n, x, y in ACKERMANN_WHEELS]
        front_x, front_d, steer_deg = 1.3, 2.0, 30.0
        for child in dyn.children:
            if child.tag == "f_wheels_x":
                front_x = ctx.number(child, child.text, child.tag)
            elif child.tag == "f_wheels_d":
                front_d = ctx.number(child, child.text, child.tag)
            elif child.tag == "max_steer_ang_deg":
                steer_deg = ctx.number(child, child.text, child.tag)
        wheels[2].x, wheels[2].y = front_x, 0.5 * front_d
        wheels[3].x, wheels[3].y = front_x, -0.5 * front_d
        max_steer = math.radians(steer_deg)
        params.update(f_wheels_x=front_x, f_wheels_d=front_d)
        drive = dyn.find("drivetrain") if kind == "ackermann_drivetrain" else None
        if drive is not None:
            dtype = ctx.parse(drive, drive.attrib.get("type", ""), what="type").strip()
            if dtype:
                if dtype not in DRIVETRAIN_TYPES:
                    raise drive.error(
                        f"unknown drivetrain type '{dtype}' (one of: {', '.join(DRIVETRAIN_TYPES)})"
                    )
                params["drivetrain_type"] = float(DRIVETRAIN_TYPES.index(dtype))
            for child in drive.children:
                if child.tag in DRIVETRAIN_PARAMS:
                    params[child.tag] = ctx.number(child, child.text, child.tag)

    chassis_node = dyn.find("chassis")
    if chassis_node is not None:
        extra = {"NAME": vehicle_name}
        for key in ("mass", "zmin", "zmax", "linear_damping", "angular_damping"):
            if key in chassis_node.attrib:
                value = ctx.number(
                    chassis_node, chassis_node.attrib[key], f"attribute {key}", extra
                )
                if key == "mass":
                    chassis.mass = value
                elif key == "zmin":
                    chassis.zmin = value
                elif key == "zmax":
                    chassis.zmax = value
                else:
                    params[key] = value
        shape = chassis_node.find("shape")
        if shape is not None:
            chassis.footprint = parse_shape(shape)
        sfv = chassis_node.find("shape_from_visual")
        if sfv is not None:
            visual = first(sources, "visual")
            if visual is None:
                raise sfv.error(
                    "<shape_from_visual/> found but no <visual> entry in this <vehicle>"
                )
            uri = visual.find("model_uri")
            model = uri.text.strip() if uri is not None else "?"
            chassis.footprint = _wheels_box(wheels)
            ctx.warn(
                "chassis:shape_from_visual",
                f"{sfv.file}:{sfv.line}: practica does not load 3D meshes ('{model}'); the "
                "chassis footprint of <shape_from_visual/> is approximated by a box around the "
                "wheels",
            )
        check_polygon(shape or chassis_node, chassis.footprint)
    if not chassis.mass > 0:
        raise (chassis_node or dyn).error(f"chassis mass must be positive, got {chassis.mass}")

    return DynamicsSpec(
        kind=kind,
        wheels=wheels,
        chassis=chassis,
        controller=_controller(dyn, ctx, family),
        max_steer_angle=max_steer,
        params=params,
    )


def _friction(node: Node | None, ctx: LoadContext) -> FrictionSpec:
    out = FrictionSpec(mu=0.8, C_damping=0.01, C_rr=0.0)  # DefaultFriction.h
    if node is None:
        return out
    kind = ctx.parse(node, node.attrib.get("class", ""), what="class").strip()
    if not kind:
        raise node.error("missing 'class' attribute in <friction>")
    if kind not in ("default", "wardiagnemma", "ellipse"):
        raise node.error(f"unknown friction class '{kind}'")
    if kind != "default":
        ctx.warn(
            f"friction:{kind}",
            f"{node.file}:{node.line}: friction model '{kind}' is simulated with the default "
            "(Coulomb) model",
        )
    for child in node.children:
        if child.tag == "mu":
            out.mu = ctx.number(child, child.text, child.tag)
        elif child.tag == "C_damping":
            out.C_damping = ctx.number(child, child.text, child.tag)
        elif child.tag == "C_rr":
            out.C_rr = ctx.number(child, child.text, child.tag)
    return out


def build_vehicle(node: Node, ctx: LoadContext) -> VehicleSpec:
    """A VehicleSpec from ``<vehicle>`` merged with its files and class, as MVSim does."""
    ctx.charge(node, VEHICLES)
    sources: list[Node] = []
    for child in node.findall("include"):
        path = include_path(child, ctx)
        with including(child, ctx, path):
            sources.append(read_include(child, ctx, path, RETAIN_FOR_VEHICLES))
    sources.append(node)
    class_name = ""
    if "class" in node.attrib:
        class_name = ctx.parse(node, node.attrib["class"], what="class").strip()
        class_node = ctx.vehicle_classes.get(class_name)
        if class_node is None:
            known = ", ".join(sorted(ctx.vehicle_classes)) or "none"
            raise node.error(f"vehicle class '{class_name}' is undefined (defined: {known})")
        sources.append(class_node)
    # The instance itself was counted by the walk; its included files and class are read now.
    ctx.charge(node, ELEMENTS, sum(s.count() for s in sources if s is not node))

    dyn = first(sources, "dynamics")
    if dyn is None:
        raise node.error("missing XML node <dynamics>")
    kind = ctx.parse(dyn, dyn.attrib.get("class", ""), what="class").strip()
    if not kind:
        raise dyn.error("missing mandatory attribute 'class' in <dynamics>")
    if kind not in (*DIFFERENTIAL_WHEELS, "ackermann", "ackermann_drivetrain"):
        raise dyn.error(f"unknown vehicle dynamics class '{kind}'")

    if node.attrib.get("name", "").strip():
        name = ctx.parse(node, node.attrib["name"], what="name").strip()
    else:
        ctx.vehicle_counter += 1
        name = f"veh{ctx.vehicle_counter}"
    if name in ctx.vehicle_names:
        raise node.error(f"duplicated vehicle name '{name}'")
    ctx.vehicle_names.add(name)

    dynamics = _dynamics(dyn, kind, sources, ctx, name)

    # MVSim draws every multiplier from N(1, 0.02) and <odometry> overrides the ones it gives.
    # Without <odometry> the simulator does the drawing (random_std); with it, missing
    # attributes are drawn here from the load's seeded generator.
    odometry = OdometryNoiseSpec(random_std=0.02)
    odo = first(sources, "odometry")
    if odo is not None:
        odometry.random_std = 0.0
        for key in ("x_multiplier", "y_multiplier", "yaw_multiplier"):
            default = float(ctx.rng.normal(1.0, 0.02)) if key not in odo.attrib else 1.0
            setattr(odometry, key, ctx.attr_number(odo, key, default))

    init_pose = read_init_pose(ctx, node, sources)
    init_vel = (0.0, 0.0, 0.0)
    vel_node = first(sources, "init_vel")
    if vel_node is not None:
        vx, vy, w = ctx.numbers(vel_node, vel_node.text, "init_vel", (3,))
        init_vel = (vx, vy, math.radians(w))

    friction = _friction(first(sources, "friction"), ctx)

    sensors: list[SensorSpec] = []
    sensor_names: set[str] = set()  # a set: thousands of sensors must not cost n^2 comparisons
    n_sensors = 0
    for src in sources:
        for child in src.children:
            if child.tag != "sensor":
                continue
            sensor = parse_sensor(child, ctx, name, n_sensors)
            n_sensors += 1
            if sensor is not None:
                if sensor.name in sensor_names:
                    raise child.error(f"duplicated sensor name '{sensor.name}' in vehicle {name}")
                sensor_names.add(sensor.name)
                sensors.append(sensor)

    return VehicleSpec(
        name=name,
        init_pose=init_pose,
        dynamics=dynamics,
        init_vel=init_vel,
        friction=friction,
        odometry=odometry,
        sensors=sensors,
        class_name=class_name,
        source_line=node.line,
    )

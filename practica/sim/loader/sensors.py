"""``<sensor>`` elements: one parser per simulated sensor kind, chosen by the ``class`` attribute.

Follows ``Sensors/SensorBase.cpp``: the name comes from the ``name`` attribute or becomes
``<class><N>`` (N = number of sensors of the vehicle so far + 1); ``pose`` "x y yaw_deg" or
``pose_3d`` "x y z yaw pitch roll" (degrees); ``sensor_period`` in seconds. What each kind adds
follows ``Sensors/LaserScanner.cpp`` (laser) and ``Sensors/IMU.cpp`` (imu, with MVSim's noise
parameter names). Classes MVSim knows but practica does not simulate are warned and skipped.

Adding a kind: a ``SensorSpec`` subclass in ``spec.py``, a ``_parse_<kind>`` here registered in
``SENSOR_PARSERS``, a model in the simulator (``practica.sim.sensors``) and a publisher in
``practica.sim.node``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from ..spec import ImuSpec, LaserSpec, Pose2D, SensorSpec
from .context import LoadContext
from .limits import LASER_RAYS, MAX_LASER_RAYS, MIN_TIMESTEP_S
from .xml_tree import Node

KNOWN_UNSUPPORTED = ("camera", "rgbd_camera", "lidar3d", "gnss")


def parse_sensor(
    node: Node, ctx: LoadContext, vehicle_name: str, sensors_so_far: int
) -> SensorSpec | None:
    """The spec of a ``<sensor>`` of a simulated class; None (with a warning) for other classes."""
    kind = node.attrib.get("class", "").strip()
    if not kind:
        raise node.error("missing mandatory attribute 'class' in <sensor>")
    parser = SENSOR_PARSERS.get(kind)
    if parser is None:
        if kind in KNOWN_UNSUPPORTED:
            ctx.warn(
                f"sensor:{kind}",
                f"{node.file}:{node.line}: sensor class '{kind}' is not simulated by practica; "
                "skipped",
            )
            return None
        raise node.error(f"unknown sensor type '{kind}'")

    name = ctx.parse(node, node.attrib.get("name", ""), what="name").strip()
    if not name:
        name = f"{kind}{sensors_so_far + 1}"
    extra = {"NAME": name, "PARENT_NAME": vehicle_name}
    spec = parser(node, ctx, name, extra)
    if spec.period < 0:
        raise node.error(f"sensor_period must not be negative, got {spec.period}")
    if 0 < spec.period < MIN_TIMESTEP_S:
        raise node.error(
            f"sensor_period={spec.period:g} s is below the limit of {MIN_TIMESTEP_S:g} s "
            "(it sets the physics step)"
        )
    return spec


def _common(spec: SensorSpec, child: Node, ctx: LoadContext, extra: dict[str, str]) -> bool:
    """The ``SensorBase`` children every kind has (pose, pose_3d, sensor_period); True if
    ``child`` was one of them. The pose is stored on ``spec.pose`` / ``spec.z``."""
    tag, t = child.tag, child.text
    if tag == "pose":
        x, y, yaw_deg = ctx.numbers(child, t, tag, (3,), extra)
        spec.pose = Pose2D(x, y, math.radians(yaw_deg))
        spec.z = 0.0  # a 2D pose means z = 0 (MVSim: CPose3D from CPose2D)
    elif tag == "pose_3d":
        x, y, z, yaw_deg, _pitch, _roll = ctx.numbers(child, t, tag, (6,), extra)
        spec.pose = Pose2D(x, y, math.radians(yaw_deg))
        spec.z = z
    elif tag == "sensor_period":
        spec.period = ctx.number(child, t, tag, extra)
    else:
        return False
    return True


def _parse_laser(node: Node, ctx: LoadContext, name: str, extra: dict[str, str]) -> LaserSpec:
    laser = LaserSpec(name=name, z=0.05)
    fov_deg = 180.0
    for child in node.children:
        if _common(laser, child, ctx, extra):
            continue
        tag, t = child.tag, child.text
        if tag == "fov_degrees":
            fov_deg = ctx.number(child, t, tag, extra)
        elif tag == "nrays":
            laser.nrays = ctx.integer(child, t, tag, extra)
            if laser.nrays > MAX_LASER_RAYS:
                raise child.error(
                    f"nrays={laser.nrays} exceeds the limit of {MAX_LASER_RAYS} rays per laser"
                )
            if laser.nrays >= 1:
                ctx.charge(child, LASER_RAYS, laser.nrays)
        elif tag == "height":
            laser.z = ctx.number(child, t, tag, extra)
        elif tag == "range_std_noise":
            laser.range_std_noise = ctx.number(child, t, tag, extra)
        elif tag == "max_range":
            laser.max_range = ctx.number(child, t, tag, extra)
        elif tag == "angle_std_noise_deg":
            laser.angle_std_noise = math.radians(ctx.number(child, t, tag, extra))
        elif tag == "raytrace_3d":
            laser.raytrace_3d = ctx.boolean(child, t, tag, extra)
    if laser.nrays < 1:
        raise node.error(f"nrays must be at least 1, got {laser.nrays}")
    if not laser.max_range > 0:
        raise node.error(f"max_range must be positive, got {laser.max_range}")
    laser.fov = math.radians(fov_deg)
    return laser


#: MVSim's IMU noise parameters, each with the legacy name ``IMU.cpp`` still accepts for it.
_IMU_NOISE = {
    "angular_velocity_white_noise_std_noise": "angular_velocity_white_noise_std_noise",
    "angular_velocity_std_noise": "angular_velocity_white_noise_std_noise",
    "linear_acceleration_white_noise_std_noise": "linear_acceleration_white_noise_std_noise",
    "linear_acceleration_std_noise": "linear_acceleration_white_noise_std_noise",
    "angular_velocity_random_walk_std_noise": "angular_velocity_random_walk_std_noise",
    "linear_acceleration_random_walk_std_noise": "linear_acceleration_random_walk_std_noise",
    "orientation_std_noise": "orientation_std_noise",
}


def _parse_imu(node: Node, ctx: LoadContext, name: str, extra: dict[str, str]) -> ImuSpec:
    imu = ImuSpec(name=name)
    for child in node.children:
        if _common(imu, child, ctx, extra):
            continue
        tag, t = child.tag, child.text
        attr = _IMU_NOISE.get(tag)
        if attr is not None:
            value = ctx.number(child, t, tag, extra)
            if not (value >= 0 and math.isfinite(value)):
                raise child.error(f"{tag} must be a non-negative standard deviation, got {value}")
            setattr(imu, attr, value)
        elif tag == "measure_orientation":
            imu.measure_orientation = ctx.boolean(child, t, tag, extra)
    return imu


#: MVSim ``class`` attribute -> parser of that sensor kind.
SENSOR_PARSERS: dict[str, Callable[[Node, LoadContext, str, dict[str, str]], SensorSpec]] = {
    LaserSpec.kind: _parse_laser,
    ImuSpec.kind: _parse_imu,
}

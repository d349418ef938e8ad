"""``<sensor>`` elements: 2D lasers become LaserSpec; other sensor classes are warned and skipped.

Follows ``Sensors/SensorBase.cpp`` and ``Sensors/LaserScanner.cpp``: the name comes from the
``name`` attribute or becomes ``laser<N>`` (N = number of sensors of the vehicle so far + 1);
``pose`` "x y yaw_deg" or ``pose_3d`` "x y z yaw pitch roll" (degrees), height 0.05 m unless given.
"""

from __future__ import annotations

import math

from ..spec import LaserSpec, Pose2D
from .context import LoadContext
from .limits import LASER_RAYS, MAX_LASER_RAYS, MIN_TIMESTEP_S
from .xml_tree import Node

KNOWN_UNSUPPORTED = ("camera", "rgbd_camera", "lidar3d", "imu", "gnss")


def parse_sensor(
    node: Node, ctx: LoadContext, vehicle_name: str, sensors_so_far: int
) -> LaserSpec | None:
    """A LaserSpec for ``<sensor class="laser">``; None (with a warning) for other classes."""
    kind = node.attrib.get("class", "").strip()
    if not kind:
        raise node.error("missing mandatory attribute 'class' in <sensor>")
    if kind != "laser":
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
        name = f"laser{sensors_so_far + 1}"
    extra = {"NAME": name, "PARENT_NAME": vehicle_name}

    laser = LaserSpec(name=name, z=0.05)
    fov_deg = 180.0
    x = y = yaw = 0.0
    for child in node.children:
        tag = child.tag
        t = child.text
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
        elif tag == "pose":
            x, y, yaw_deg = ctx.numbers(child, t, tag, (3,), extra)
            yaw = math.radians(yaw_deg)
            laser.z = 0.0  # a 2D pose means z = 0 (MVSim: CPose3D from CPose2D)
        elif tag == "pose_3d":
            x, y, z, yaw_deg, _pitch, _roll = ctx.numbers(child, t, tag, (6,), extra)
            yaw = math.radians(yaw_deg)
            laser.z = z
        elif tag == "height":
            laser.z = ctx.number(child, t, tag, extra)
        elif tag == "range_std_noise":
            laser.range_std_noise = ctx.number(child, t, tag, extra)
        elif tag == "max_range":
            laser.max_range = ctx.number(child, t, tag, extra)
        elif tag == "angle_std_noise_deg":
            laser.angle_std_noise = math.radians(ctx.number(child, t, tag, extra))
        elif tag == "sensor_period":
            laser.period = ctx.number(child, t, tag, extra)
        elif tag == "raytrace_3d":
            laser.raytrace_3d = ctx.boolean(child, t, tag, extra)
    if laser.nrays < 1:
        raise node.error(f"nrays must be at least 1, got {laser.nrays}")
    if not laser.max_range > 0:
        raise node.error(f"max_range must be positive, got {laser.max_range}")
    if laser.period < 0:
        raise node.error(f"sensor_period must not be negative, got {laser.period}")
    if 0 < laser.period < MIN_TIMESTEP_S:
        raise node.error(
            f"sensor_period={laser.period:g} s is below the limit of {MIN_TIMESTEP_S:g} s "
            "(it sets the physics step)"
        )
    laser.fov = math.radians(fov_deg)
    laser.pose = Pose2D(x, y, yaw)
    return laser

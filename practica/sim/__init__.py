"""practica's built-in MVSim-compatible simulator."""

from .loader import load_world
from .spec import (
    BlockSpec,
    ChassisSpec,
    ControllerSpec,
    DynamicsSpec,
    FrictionSpec,
    GridMap,
    ImuSpec,
    LaserSpec,
    OdometryNoiseSpec,
    Pose2D,
    SensorSpec,
    VehicleSpec,
    WallSegment,
    WheelSpec,
    WorldFileError,
    WorldSpec,
    WorldWarning,
)

__all__ = [
    "BlockSpec",
    "ChassisSpec",
    "ControllerSpec",
    "DynamicsSpec",
    "FrictionSpec",
    "GridMap",
    "ImuSpec",
    "LaserSpec",
    "OdometryNoiseSpec",
    "Pose2D",
    "SensorSpec",
    "VehicleSpec",
    "WallSegment",
    "WheelSpec",
    "WorldFileError",
    "WorldSpec",
    "WorldWarning",
    "load_world",
]
from .simulator import ScanEvent, Simulator  # noqa: E402, F401  (appended by the physics core)

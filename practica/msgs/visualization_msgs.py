"""visualization_msgs: Marker and MarkerArray (what MVSim publishes as chassis_markers)."""

from __future__ import annotations

from typing import ClassVar

from ._base import Message, message, seq, sub
from .builtin_interfaces import Duration
from .geometry_msgs import Pose, Vector3
from .std_msgs import ColorRGBA, Header


@message("visualization_msgs/msg/Marker")
class Marker(Message):
    ARROW: ClassVar[int] = 0
    CUBE: ClassVar[int] = 1
    SPHERE: ClassVar[int] = 2
    CYLINDER: ClassVar[int] = 3
    LINE_STRIP: ClassVar[int] = 4
    LINE_LIST: ClassVar[int] = 5
    POINTS: ClassVar[int] = 8
    ADD: ClassVar[int] = 0
    DELETE: ClassVar[int] = 2
    DELETEALL: ClassVar[int] = 3

    header: Header = sub(Header)
    ns: str = ""
    id: int = 0
    type: int = 0
    action: int = 0
    pose: Pose = sub(Pose)
    scale: Vector3 = sub(Vector3)
    color: ColorRGBA = sub(ColorRGBA)
    lifetime: Duration = sub(Duration)
    frame_locked: bool = False
    points: list = seq()
    colors: list = seq()
    text: str = ""
    mesh_resource: str = ""
    mesh_use_embedded_materials: bool = False


@message("visualization_msgs/msg/MarkerArray")
class MarkerArray(Message):
    markers: list[Marker] = seq()

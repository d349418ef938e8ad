"""std_msgs: Header, Bool, ColorRGBA, and the scalar wrappers students reach for first."""

from __future__ import annotations

from ._base import Message, message, sub
from .builtin_interfaces import Time


@message("std_msgs/msg/Header")
class Header(Message):
    stamp: Time = sub(Time)
    frame_id: str = ""


@message("std_msgs/msg/Bool")
class Bool(Message):
    data: bool = False


@message("std_msgs/msg/Float64")
class Float64(Message):
    data: float = 0.0


@message("std_msgs/msg/String")
class String(Message):
    data: str = ""


@message("std_msgs/msg/ColorRGBA")
class ColorRGBA(Message):
    r: float = 0.0
    g: float = 0.0
    b: float = 0.0
    a: float = 0.0

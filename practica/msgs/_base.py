"""The base of every practica message: ROS field names, ROS defaults, cheap to build.

Messages are slotted dataclasses so that building one per simulation tick costs microseconds,
and so that a typo such as ``twist.linear.X = 1`` fails loudly instead of creating a new
attribute that no backend would ever send.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numpy as np


class Message:
    """Mixin giving messages ROS-like type names, value equality and a dict view."""

    __slots__ = ()
    _type: ClassVar[str] = ""  # ROS 2 interface name, e.g. "geometry_msgs/msg/Twist"

    @classmethod
    def ros2_type(cls) -> str:
        """The ROS 2 name, as `ros2 topic list -t` prints it."""
        return cls._type

    @classmethod
    def ros1_type(cls) -> str:
        """The ROS 1 name, as `rostopic type` prints it (``geometry_msgs/Twist``)."""
        return cls._type.replace("/msg/", "/")

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
                if not np.array_equal(np.asarray(a), np.asarray(b)):
                    return False
            elif a != b:
                return False
        return True

    __hash__ = None  # type: ignore[assignment]  # mutable, like ROS messages

    def to_dict(self) -> dict[str, Any]:
        """Nested plain-Python view (lists for arrays), handy for JSON and `topic echo`.

        The grader's lockstep channel encodes every message a student's node receives this way
        (tens of thousands per grade), so the field names come from a per-class cache instead of
        ``dataclasses.fields`` on every call."""
        return {name: _plain(getattr(self, name)) for name in field_names(type(self))}


#: message class -> its field names in declaration order (see :func:`field_names`)
_FIELD_NAMES: dict[type, tuple[str, ...]] = {}


def field_names(cls: type) -> tuple[str, ...]:
    """The dataclass field names of message class ``cls``, computed once per class."""
    names = _FIELD_NAMES.get(cls)
    if names is None:
        names = _FIELD_NAMES[cls] = tuple(f.name for f in dataclasses.fields(cls))
    return names


def _plain(value: Any) -> Any:
    if isinstance(value, (bool, int, float, str)) or value is None:
        return value
    if isinstance(value, Message):
        return value.to_dict()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def message(type_name: str):
    """Class decorator: a slotted dataclass registered under its ROS 2 interface name."""

    def wrap(cls):
        cls = dataclasses.dataclass(slots=True, eq=False)(cls)
        cls._type = type_name
        REGISTRY[type_name] = cls
        return cls

    return wrap


REGISTRY: dict[str, type] = {}


def float_array(n: int):
    """A dataclass field holding a fixed-size float64 array (covariances), like rclpy does."""
    return dataclasses.field(default_factory=lambda: np.zeros(n, dtype=np.float64))


def float32_seq():
    return dataclasses.field(default_factory=lambda: np.zeros(0, dtype=np.float32))


def int8_seq():
    return dataclasses.field(default_factory=lambda: np.zeros(0, dtype=np.int8))


def seq():
    return dataclasses.field(default_factory=list)


def sub(cls):
    """A nested message field defaulting to a fresh instance."""
    return dataclasses.field(default_factory=cls)

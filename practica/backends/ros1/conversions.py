"""practica messages <-> rospy (genpy) messages: the ROS 1 edge, in one place.

The vocabulary is the ROS 2 module's (``practica.backends.ros2.conversions``), name for name:
``message_to_ros`` / ``message_from_ros``, ``converter(T).to_ros`` / ``.from_ros``,
``ros_message_class``, ``time_to_ros`` / ``time_from_ros``, ``duration_to_ros`` /
``duration_from_ros``, ``qos_to_ros`` (rospy's ``queue_size`` and ``latch``), ``supported_types``
and ``MissingRosType``; "ros" is rospy here. One name more, for ROS 1 only: ``ros_wire_class``.

Conversion is driven by the ROS 1 class's own ``__slots__`` / ``_slot_types`` matched by name
against the practica dataclass fields, and compiled once per type into a list of small per-field
functions; so every practica type with a Debian message package converts, and a field that
exists on one side only is an error when the plan is built, not a silently dropped value.

ROS 1 differences handled here:

- ``std_msgs/Header`` has ``seq``: sent as 0 (rospy's publisher numbers messages itself) and
  dropped on receipt. ``time``/``duration`` are ``rospy.Time(secs, nsecs)``: practica's
  ``nanosec`` <-> ``nsecs``.
- ``builtin_interfaces`` (Time, Duration) has no ROS 1 message package: they exist only as the
  ``time``/``duration`` field types, never as topic types.

Big arrays (``LaserScan.ranges``, ``OccupancyGrid.data``) never go through a Python loop.
Types whose top level holds a variable-length numeric array travel as ``rospy.numpy_msg``
classes: genpy then (de)serialises the array with one ``tobytes``/``frombuffer``. That is 5-10x
faster than ``ndarray.tolist()`` plus ``struct.pack(*list)`` at 1440 rays, and it is what keeps a
5-million-cell map from taking seconds (``bench/ros1_latency.py`` prints the figures). genpy's
numpy serialiser calls ``ndarray.tostring()``, which NumPy 2 removed, so arrays are handed to it
as a zero-copy view subclass that has it back. Arrays received are copied, so student code may
modify ``msg.ranges`` in place as it can on the other backends.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Callable
from operator import attrgetter
from typing import Any, NamedTuple

import genpy
import numpy as np
from rospy.numpy_msg import numpy_msg

from practica.msgs import REGISTRY, Message, message_type
from practica.msgs.builtin_interfaces import Duration as PDuration
from practica.msgs.builtin_interfaces import Time as PTime
from practica.node.errors import BackendUnavailableError
from practica.node.qos import DurabilityPolicy, HistoryPolicy, QoSProfile

_NUMERIC: dict[str, type] = {
    "float32": np.float32, "float64": np.float64,
    "int8": np.int8, "uint8": np.uint8, "int16": np.int16, "uint16": np.uint16,
    "int32": np.int32, "uint32": np.uint32, "int64": np.int64, "uint64": np.uint64,
}
_PRIMITIVE = {*_NUMERIC, "bool", "string", "byte", "char"}


class _NumpyView(np.ndarray):
    """A zero-copy view that still has ``tostring()``, which genpy's numpy serialiser calls."""

    def tostring(self) -> bytes:  # type: ignore[override]
        return self.tobytes()


# --- ROS 1 classes ---------------------------------------------------------------------------
_ros_classes: dict[type, type] = {}
_wire_classes: dict[type, type] = {}


def _debian_package(pkg: str) -> str:
    return "python3-" + pkg.replace("_", "-")


class MissingRosType(LookupError):
    """No ROS 1 message class for a practica type: its Debian package is not installed, or ROS 1
    has no such message (``builtin_interfaces``)."""


def ros_message_class(msg_type: type) -> type:
    """The plain genpy class for a practica message class (``Twist`` -> ``geometry_msgs.msg.Twist``)."""
    cls = _ros_classes.get(msg_type)
    if cls is not None:
        return cls
    if not (isinstance(msg_type, type) and issubclass(msg_type, Message)):
        raise TypeError(f"expected a practica message class, got {msg_type!r}")
    if msg_type in (PTime, PDuration):
        raise MissingRosType(
            f"{msg_type.ros2_type()} has no ROS 1 message: ROS 1 has time/duration as field types "
            "only. Publish a message that contains one (e.g. a Header stamp) instead."
        )
    pkg, name = msg_type.ros1_type().split("/")
    try:
        module = importlib.import_module(f"{pkg}.msg")
        cls = getattr(module, name)
    except (ImportError, AttributeError) as exc:
        raise MissingRosType(
            f"no ROS 1 message {msg_type.ros1_type()} is installed: "
            f"apt-get install {_debian_package(pkg)} (or run scripts/setup_ros1.sh)"
        ) from exc
    if not hasattr(cls, "_md5sum"):
        raise BackendUnavailableError(
            f"{pkg}.msg.{name} is a ROS 2 message class, not a ROS 1 one: this interpreter has ROS 2's "
            f"{pkg} on its path. ROS 1 and ROS 2 cannot share an interpreter: use .venv-ros1."
        )
    _ros_classes[msg_type] = cls
    return cls


def _has_numeric_sequence(ros_cls: type) -> bool:
    return any(t.endswith("[]") and t[:-2] in _NUMERIC for t in ros_cls._slot_types)


def ros_wire_class(msg_type: type) -> type:
    """The class the ROS 1 backend puts on the wire for ``msg_type``: the genpy class, or its
    ``numpy_msg`` variant when it carries a variable-length numeric array (same type and md5,
    so peers cannot tell)."""
    cls = _wire_classes.get(msg_type)
    if cls is None:
        plain = ros_message_class(msg_type)
        cls = numpy_msg(plain) if _has_numeric_sequence(plain) else plain
        _wire_classes[msg_type] = cls
    return cls


def supported_types() -> dict[str, bool]:
    """Every practica message type -> whether it converts here (False: no ROS 1 class for it)."""
    out = {}
    for name, cls in sorted(REGISTRY.items()):
        try:
            ros_message_class(cls)
            out[name] = True
        except MissingRosType:
            out[name] = False
    return out


# --- conversion plans --------------------------------------------------------------------------
_Fn = Callable[[Any], Any]
_to_plans: dict[tuple[type, bool], _Fn] = {}
_from_plans: dict[type, _Fn] = {}


def time_to_ros(t: PTime) -> genpy.Time:
    """practica ``builtin_interfaces/Time`` -> ROS 1 ``time`` (``nanosec`` -> ``nsecs``)."""
    return genpy.Time(t.sec, t.nanosec)


def duration_to_ros(d: PDuration) -> genpy.Duration:
    return genpy.Duration(d.sec, d.nanosec)


def time_from_ros(t: Any) -> PTime:
    return PTime(t.secs, t.nsecs)


def duration_from_ros(d: Any) -> PDuration:
    return PDuration(d.secs, d.nsecs)


def qos_to_ros(qos: QoSProfile) -> dict[str, Any]:
    """practica QoS -> rospy's ``Publisher``/``Subscriber`` options: ``queue_size`` (the depth;
    KEEP_ALL: 0, unbounded) and ``latch`` (transient-local; rospy latches the last message)."""
    queue = 0 if qos.history == HistoryPolicy.KEEP_ALL else max(qos.depth, 1)
    return {"queue_size": queue, "latch": qos.durability == DurabilityPolicy.TRANSIENT_LOCAL}


def _to_array_list(v: Any) -> list:
    return v.tolist() if isinstance(v, np.ndarray) else list(v)


def _array_base(slot_type: str) -> str | None:
    """``float32[]`` / ``float64[36]`` -> the element type; None when not an array."""
    if not slot_type.endswith("]"):
        return None
    return slot_type[: slot_type.index("[")]


def _practica_class_for(ros_type: str) -> type:
    return message_type(ros_type)


def _field_to_ros(name: str, slot_type: str, numpy_mode: bool) -> _Fn:
    get = attrgetter(name)
    if slot_type in ("time", "duration"):
        conv = time_to_ros if slot_type == "time" else duration_to_ros
        return lambda m: conv(get(m))
    if slot_type in _PRIMITIVE:
        return get
    base = _array_base(slot_type)
    if base is not None and base in _NUMERIC:
        if numpy_mode:
            dtype = np.dtype(_NUMERIC[base])
            return lambda m: np.ascontiguousarray(get(m), dtype=dtype).view(_NumpyView)
        return lambda m: _to_array_list(get(m))
    if base is not None:  # array of messages
        if base in _PRIMITIVE or base in ("time", "duration"):
            raise TypeError(f"unsupported ROS 1 field type {slot_type}")
        elem = _to_plan(_practica_class_for(base), numpy_mode)
        return lambda m: [elem(x) for x in get(m)]
    nested = _to_plan(_practica_class_for(slot_type), numpy_mode)
    return lambda m: nested(get(m))


def _to_plan(msg_type: type, numpy_mode: bool) -> _Fn:
    key = (msg_type, numpy_mode)
    plan = _to_plans.get(key)
    if plan is not None:
        return plan
    ros_cls = ros_message_class(msg_type)
    fields = {f.name for f in dataclasses.fields(msg_type)}
    extra = fields - set(ros_cls.__slots__)
    if extra:
        raise TypeError(f"{msg_type.__name__} fields {sorted(extra)} have no ROS 1 counterpart")
    defaults = ros_cls()
    steps: list[tuple[str, _Fn]] = []
    for slot, slot_type in zip(ros_cls.__slots__, ros_cls._slot_types, strict=True):
        if slot in fields:
            steps.append((slot, _field_to_ros(slot, slot_type, numpy_mode)))
        else:  # ROS 1 only (Header.seq): its default, which must be immutable
            value = getattr(defaults, slot)
            steps.append((slot, lambda _m, v=value: v))
    wire_cls = numpy_msg(ros_cls) if numpy_mode and _has_numeric_sequence(ros_cls) else ros_cls
    new = wire_cls.__new__

    def to_ros(m: Any) -> Any:
        # __new__ + slot assignment: genpy's __init__ would first build every default value.
        r = new(wire_cls)
        for slot, fn in steps:
            setattr(r, slot, fn(m))
        return r

    _to_plans[key] = to_ros
    return to_ros


def _field_from_ros(name: str, slot_type: str) -> _Fn:
    get = attrgetter(name)
    if slot_type in ("time", "duration"):
        conv = time_from_ros if slot_type == "time" else duration_from_ros
        return lambda r: conv(get(r))
    if slot_type in _PRIMITIVE:
        return get
    base = _array_base(slot_type)
    if base is not None and base in _NUMERIC:
        dtype = np.dtype(_NUMERIC[base])
        return lambda r: np.array(get(r), dtype=dtype)  # a copy: writable, owns its memory
    if base is not None:
        elem = _from_plan(_practica_class_for(base))
        return lambda r: [elem(x) for x in get(r)]
    nested = _from_plan(_practica_class_for(slot_type))
    return lambda r: nested(get(r))


def _from_plan(msg_type: type) -> _Fn:
    plan = _from_plans.get(msg_type)
    if plan is not None:
        return plan
    ros_cls = ros_message_class(msg_type)
    slot_types = dict(zip(ros_cls.__slots__, ros_cls._slot_types, strict=True))
    getters: list[_Fn] = []
    for f in dataclasses.fields(msg_type):
        if f.name not in slot_types:
            raise TypeError(f"{msg_type.__name__}.{f.name} has no ROS 1 counterpart")
        getters.append(_field_from_ros(f.name, slot_types[f.name]))

    def from_ros(r: Any) -> Any:
        return msg_type(*[g(r) for g in getters])

    _from_plans[msg_type] = from_ros
    return from_ros


# --- public entry points -----------------------------------------------------------------------
class Converter(NamedTuple):
    """Both directions for one type: ``to_ros(practica) -> wire message``, ``from_ros(rospy) ->
    practica``, compiled once."""

    to_ros: _Fn
    from_ros: _Fn


_converters: dict[type, Converter] = {}


def converter(msg_type: type) -> Converter:
    """The (cached) converter for a practica message class; ``MissingRosType`` if none."""
    conv = _converters.get(msg_type)
    if conv is None:
        numpy_mode = ros_wire_class(msg_type) is not ros_message_class(msg_type)
        conv = _converters[msg_type] = Converter(_to_plan(msg_type, numpy_mode), _from_plan(msg_type))
    return conv


def message_to_ros(msg: Any) -> Any:
    """A practica message as the rospy message the ROS 1 backend publishes (``ros_wire_class``)."""
    return converter(type(msg)).to_ros(msg)


def message_from_ros(ros_msg: Any, msg_type: type | None = None) -> Any:
    """A rospy message as a practica message (``msg_type`` defaults to the one named by ``_type``)."""
    return converter(msg_type or message_type(ros_msg._type)).from_ros(ros_msg)


__all__ = ["Converter", "MissingRosType", "converter", "duration_from_ros", "duration_to_ros",
           "message_from_ros", "message_to_ros", "qos_to_ros", "ros_message_class", "ros_wire_class",
           "supported_types", "time_from_ros", "time_to_ros"]

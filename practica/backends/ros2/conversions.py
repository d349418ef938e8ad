"""practica messages <-> rclpy messages: the whole ROS 2 message edge in one file.

The vocabulary is the ROS 1 module's (``practica.backends.ros1.conversions``), name for name:
``message_to_ros`` / ``message_from_ros``, ``converter(T).to_ros`` / ``.from_ros``,
``ros_message_class``, ``time_to_ros`` / ``time_from_ros``, ``duration_to_ros`` /
``duration_from_ros``, ``qos_to_ros`` / ``qos_from_ros``, ``supported_types`` and
``MissingRosType``; "ros" is rclpy here and rospy there.

Every practica message type maps to the rclpy class of the same ROS 2 name
(``geometry_msgs/msg/Twist`` -> ``geometry_msgs.msg.Twist``). Converters are generated once per
type by walking the practica dataclass fields next to the rclpy field types, and compiled to
straight-line Python (one attribute copy per field, no per-field dispatch at run time), because
they run on every message in the scan -> command loop.

Fast paths, measured with Jazzy's rclpy (numbers in bench/ros_latency.py):

- primitive sequences (``LaserScan.ranges``, ``OccupancyGrid.data``): outbound, the practica
  numpy array (made contiguous with the exact dtype) goes straight into the rclpy message's slot;
  rclpy's C converter reads it through the buffer protocol with one memcpy. Going through the
  public setter instead costs a Python-level ``array.array(value)`` copy: for a 2000x2000 grid
  that is ~1.2 ms against ~17 us. Inbound, rclpy hands out ``array.array``; ``np.frombuffer``
  wraps it without copying (the message is private to this subscriber, as in ROS).
- fixed arrays (covariances) are numpy float64 on both sides: shared, not copied.
- messages are created with ``cls.__new__`` and their slots filled directly, skipping
  constructors that build default sub-messages only to have them overwritten.

Writing to rclpy's private ``_field`` slots relies on the layout rosidl_generator_py has used
since ROS 2 Dashing; it is checked when a converter is built, and a type whose layout differs
falls back to the public attributes (slower, still correct).

Types whose ROS package has no Python module here (``tf2_msgs``: there is no PyPI wheel) have
no converter: ``ros_message_class`` raises ``MissingRosType`` and the backend skips those
endpoints with one warning.

Precision: ROS ``float`` fields (LaserScan angles and ranges) are float32 on the wire. The
conversion itself keeps whatever Python float it is given; serialization rounds to float32.
"""

from __future__ import annotations

import dataclasses
import importlib
import threading
from collections.abc import Callable
from typing import Any

import numpy as np

from practica.msgs import REGISTRY, Message
from practica.msgs.builtin_interfaces import Duration as PDuration
from practica.msgs.builtin_interfaces import Time as PTime
from practica.node.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = [
    "Converter",
    "MissingRosType",
    "converter",
    "duration_from_ros",
    "duration_to_ros",
    "message_from_ros",
    "message_to_ros",
    "qos_from_ros",
    "qos_to_ros",
    "ros_message_class",
    "supported_types",
    "time_from_ros",
    "time_to_ros",
]

#: ROS primitive type name -> numpy dtype of its sequences and fixed arrays.
_PRIMITIVE_DTYPES: dict[str, str] = {
    "float": "float32",
    "double": "float64",
    "int8": "int8",
    "uint8": "uint8",
    "int16": "int16",
    "uint16": "uint16",
    "int32": "int32",
    "uint32": "uint32",
    "int64": "int64",
    "uint64": "uint64",
    "octet": "uint8",
}
_SCALAR_CAST = {
    "float": "float", "double": "float",
    "int8": "int", "uint8": "int", "int16": "int", "uint16": "int", "int32": "int", "uint32": "int",
    "int64": "int", "uint64": "int", "octet": "int", "char": "int",
    "boolean": "bool", "string": "str", "wstring": "str",
}


class MissingRosType(LookupError):
    """The ROS 2 Python package for a message type is not installed (e.g. tf2_msgs from PyPI)."""


_ros_classes: dict[type, type | None] = {}
_converters: dict[type, Converter] = {}
_lock = threading.RLock()


def _find_ros_class(practica_cls: type) -> type | None:
    try:
        return _ros_classes[practica_cls]
    except KeyError:
        pass
    pkg, _msg, name = practica_cls._type.split("/")
    try:
        cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
    except (ImportError, AttributeError):
        cls = None
    _ros_classes[practica_cls] = cls
    return cls


def ros_message_class(msg_type: type) -> type:
    """The rclpy message class for a practica message class (``Twist`` ->
    ``geometry_msgs.msg.Twist``); ``MissingRosType`` if its package is not installed."""
    cls = _find_ros_class(msg_type)
    if cls is None:
        pkg = msg_type._type.split("/")[0]
        raise MissingRosType(
            f"{msg_type._type}: its ROS 2 Python package ({pkg}) is not installed. tf2_msgs has no "
            "PyPI wheel; `source /opt/ros/<distro>/setup.bash` provides it."
        )
    return cls


def _practica_class(ros_type: str) -> type:
    """``geometry_msgs/Point`` (rclpy's spelling in field types) -> practica class."""
    pkg, name = ros_type.split("/")[0], ros_type.split("/")[-1]
    key = f"{pkg}/msg/{name}"
    if key not in REGISTRY:
        raise MissingRosType(f"practica has no message type {key}")
    return REGISTRY[key]


def _split_type(ros_type: str) -> tuple[str, str, int | None]:
    """Classify an rclpy field type: (kind, element type, fixed size).

    kind is "scalar", "msg", "prim_seq" (sequence or array of primitives) or "msg_seq".
    """
    bounded = None
    t = ros_type
    if t.startswith("sequence<"):
        inner = t[len("sequence<"):-1].split(",")[0].strip()
        return ("msg_seq" if "/" in inner else "prim_seq"), inner, None
    if t.endswith("]"):
        inner, size = t[:-1].split("[")
        bounded = int(size) if size else None
        return ("msg_seq" if "/" in inner else "prim_seq"), inner, bounded
    if "/" in t:
        return "msg", t, None
    base = t.split("<")[0]  # bounded strings: string<=10
    return "scalar", base, None


class Converter:
    """Both directions for one type, as compiled functions ``to_ros(m)`` and ``from_ros(r)``."""

    __slots__ = ("practica_cls", "ros_cls", "to_ros", "from_ros", "source")

    def __init__(self, practica_cls: type, ros_cls: type, to_ros: Callable, from_ros: Callable, source: str):
        self.practica_cls = practica_cls
        self.ros_cls = ros_cls
        self.to_ros = to_ros
        self.from_ros = from_ros
        self.source = source


def _build(practica_cls: type) -> Converter:
    ros_cls = ros_message_class(practica_cls)
    ros_fields: dict[str, str] = ros_cls.get_fields_and_field_types()
    slots = set(getattr(ros_cls, "__slots__", ()))
    p_fields = [f.name for f in dataclasses.fields(practica_cls)]
    missing = [f for f in p_fields if f not in ros_fields]
    if missing:
        raise TypeError(f"{practica_cls._type}: fields {missing} do not exist in the ROS 2 message")
    # Slot writes need the usual "_<name>" layout, else the public attributes are used. ROS
    # fields practica leaves out (Marker's textures and mesh files) get the values of one
    # default-constructed prototype, shared: these rclpy messages only ever go to publish().
    direct = all("_" + f in slots for f in ros_fields)
    skip_init = direct
    extra = [f for f in ros_fields if f not in p_fields]
    ns: dict[str, Any] = {"np": np, "R": ros_cls, "P": practica_cls, "ascontig": np.ascontiguousarray,
                          "frombuffer": np.frombuffer, "asarray": np.asarray}
    out_lines = ["def to_ros(m):"]
    if skip_init:
        out_lines.append("    r = R.__new__(R)")
        if "_check_fields" in slots:
            out_lines.append("    r._check_fields = False")
        proto = ros_cls()
        for j, name in enumerate(extra):
            ns[f"default{j}"] = getattr(proto, "_" + name)
            out_lines.append(f"    r._{name} = default{j}")
    else:
        out_lines.append("    r = R()")
    in_lines = ["def from_ros(r):", "    m = P.__new__(P)"]
    prefix = "_" if direct else ""
    for i, name in enumerate(p_fields):
        kind, elem, size = _split_type(ros_fields[name])
        dst = f"r.{prefix}{name}"
        src_in = f"r._{name}" if "_" + name in slots else f"r.{name}"
        if kind == "scalar":
            cast = _SCALAR_CAST.get(elem, "")
            out_lines.append(f"    {dst} = {cast}(m.{name})")
            in_lines.append(f"    m.{name} = {src_in}")
        elif kind == "msg":
            sub = converter(_practica_class(elem))
            ns[f"to{i}"], ns[f"fr{i}"] = sub.to_ros, sub.from_ros
            out_lines.append(f"    {dst} = to{i}(m.{name})")
            in_lines.append(f"    m.{name} = fr{i}({src_in})")
        elif kind == "msg_seq":
            sub = converter(_practica_class(elem))
            ns[f"to{i}"], ns[f"fr{i}"] = sub.to_ros, sub.from_ros
            out_lines.append(f"    {dst} = [to{i}(x) for x in m.{name}]")
            in_lines.append(f"    m.{name} = [fr{i}(x) for x in {src_in}]")
        else:  # prim_seq: numpy on the practica side
            dtype = _PRIMITIVE_DTYPES.get(elem)
            if dtype is None:
                raise TypeError(f"{practica_cls._type}.{name}: unsupported element type {elem}")
            ns[f"dt{i}"] = np.dtype(dtype)
            if size is not None:  # fixed array: numpy on both sides in rclpy
                out_lines.append(f"    {dst} = asarray(m.{name}, dt{i})")
                in_lines.append(f"    m.{name} = {src_in}")
            elif direct:  # buffer protocol straight into rclpy's C converter
                out_lines.append(f"    {dst} = ascontig(m.{name}, dt{i})")
                in_lines.append(f"    m.{name} = frombuffer({src_in}, dt{i})")
            else:
                ns["array"] = __import__("array").array
                code = {"float32": "f", "float64": "d", "int8": "b", "uint8": "B", "int16": "h",
                        "uint16": "H", "int32": "i", "uint32": "I", "int64": "q", "uint64": "Q"}[dtype]
                out_lines.append(
                    f"    {dst} = array('{code}', ascontig(m.{name}, dt{i}).tobytes())")
                in_lines.append(f"    m.{name} = frombuffer({src_in}, dt{i})")
    out_lines.append("    return r")
    in_lines.append("    return m")
    source = "\n".join(out_lines) + "\n\n" + "\n".join(in_lines) + "\n"
    exec(compile(source, f"<practica ros2 converter {practica_cls._type}>", "exec"), ns)  # noqa: S102
    return Converter(practica_cls, ros_cls, ns["to_ros"], ns["from_ros"], source)


def converter(practica_cls: type) -> Converter:
    """The (cached) converter for a practica message class; MissingRosType if it has no rclpy twin."""
    try:
        return _converters[practica_cls]
    except KeyError:
        pass
    with _lock:
        conv = _converters.get(practica_cls)
        if conv is None:
            conv = _converters[practica_cls] = _build(practica_cls)
        return conv


def message_to_ros(msg: Message) -> Any:
    """A practica message as a new rclpy message (numpy arrays are shared, not copied)."""
    return converter(type(msg)).to_ros(msg)


def message_from_ros(ros_msg: Any, msg_type: type | None = None) -> Message:
    """An rclpy message as a practica message (of ``msg_type``, else looked up by ROS name)."""
    if msg_type is None:
        t = type(ros_msg)
        pkg = t.__module__.split(".")[0]
        msg_type = REGISTRY[f"{pkg}/msg/{t.__name__}"]
    return converter(msg_type).from_ros(ros_msg)


def time_to_ros(t: PTime) -> Any:
    """practica ``builtin_interfaces/Time`` -> rclpy's."""
    return converter(PTime).to_ros(t)


def time_from_ros(t: Any) -> PTime:
    return converter(PTime).from_ros(t)


def duration_to_ros(d: PDuration) -> Any:
    return converter(PDuration).to_ros(d)


def duration_from_ros(d: Any) -> PDuration:
    return converter(PDuration).from_ros(d)


def qos_to_ros(qos: QoSProfile) -> Any:
    """practica QoS -> rclpy QoS (same four policies, mapped by name; KEEP_LAST depth >= 1)."""
    import rclpy.qos as rqos  # optional: this module loads (supported_types) without rclpy

    history = rqos.HistoryPolicy[qos.history.name]
    depth = max(int(qos.depth), 1) if history == rqos.HistoryPolicy.KEEP_LAST else int(qos.depth)
    return rqos.QoSProfile(
        history=history,
        depth=depth,
        reliability=rqos.ReliabilityPolicy[qos.reliability.name],
        durability=rqos.DurabilityPolicy[qos.durability.name],
    )


def qos_from_ros(qos: Any) -> QoSProfile | None:
    """rclpy QoS (as the graph reports it) -> practica QoS; policies practica lacks -> SYSTEM_DEFAULT."""
    if qos is None:
        return None

    def pick(enum_cls, value):
        name = getattr(value, "name", str(value)).upper()
        return enum_cls[name] if name in enum_cls.__members__ else enum_cls.SYSTEM_DEFAULT

    return QoSProfile(
        depth=int(qos.depth),
        history=pick(HistoryPolicy, qos.history),
        reliability=pick(ReliabilityPolicy, qos.reliability),
        durability=pick(DurabilityPolicy, qos.durability),
    )


def supported_types() -> dict[str, bool]:
    """Every practica message type -> whether it converts here (False: its ROS package is missing)."""
    out = {}
    for name, cls in sorted(REGISTRY.items()):
        try:
            converter(cls)
            out[name] = True
        except MissingRosType:
            out[name] = False
    return out

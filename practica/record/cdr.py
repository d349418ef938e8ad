"""ROS 2 CDR and ``ros2msg`` schemas for practica messages: the one conversion path that both
the rosbag2 MCAP recorder (``rosbag2_mcap``) and the Foxglove live view (``practica.viewer``)
use, so a message looks the same in a bag and on a Foxglove socket.

``rosbags`` supplies the ROS 2 Jazzy message definitions and the CDR (de)serialiser, with no
ROS install. practica messages are ROS-shaped, so rosbags serialises them as they are; for the
few fields practica leaves out (Marker's textures and meshes) the ROS default is written, and
on the way in (a message a Foxglove client publishes) fields practica does not have are dropped.
"""

from __future__ import annotations

import math
from dataclasses import fields as dataclass_fields
from typing import Any

import numpy as np

from practica.msgs import REGISTRY, Message

__all__ = ["INSTALL_HINT", "CdrCodec", "CdrDecodeError"]

INSTALL_HINT = ("recording and the Foxglove view need the rosbags package: pip install -e "
                "'.[record]' (or '.[viewer]')")


class CdrDecodeError(ValueError):
    """Bytes that are not a CDR message of the expected type (or carry NaN / infinity)."""


def _typestore():
    try:
        from rosbags.typesys import Stores, get_typestore
    except ImportError as exc:
        raise ImportError(f"{INSTALL_HINT} ({exc})") from exc
    return get_typestore(Stores.ROS2_JAZZY)


class _Filled:
    """A read-only view of a practica message that answers the ROS fields it lacks with their
    ROS defaults (and wraps nested messages that need the same), for rosbags' serialiser."""

    __slots__ = ("_msg", "_plan")

    def __init__(self, msg: Any, plan: dict[str, Any]):
        self._msg, self._plan = msg, plan

    def __getattr__(self, name: str) -> Any:
        how = self._plan.get(name)
        if how is None:
            return getattr(self._msg, name)
        kind, arg = how
        if kind == "default":
            return arg
        value = getattr(self._msg, name)
        if kind == "nested":
            return _Filled(value, arg)
        return [_Filled(v, arg) for v in value]  # "seq"


class CdrCodec:
    """Schemas, CDR bytes and decoding for practica messages, one typestore per codec."""

    def __init__(self):
        self.store = _typestore()
        self._plans: dict[str, dict[str, Any] | None] = {}
        self._readers: dict[str, Any] = {}

    # --- schemas -----------------------------------------------------------------------------
    def msgdef(self, ros_type: str) -> str:
        """The ``ros2msg`` schema of ``ros_type``: its .msg text with every nested definition."""
        if ros_type not in self.store.fielddefs:
            raise KeyError(f"{ros_type} is not a ROS 2 Jazzy message type known to rosbags")
        return self.store.generate_msgdef(ros_type, ros_version=2)[0]

    # --- practica -> CDR -----------------------------------------------------------------------
    def serialize(self, msg: Message, ros_type: str | None = None) -> bytes:
        """``msg`` as ROS 2 CDR (little endian, with its 4-byte encapsulation header)."""
        ros_type = ros_type or msg._type
        plan = self.plan(ros_type, type(msg))
        return bytes(self.store.serialize_cdr(msg if plan is None else _Filled(msg, plan), ros_type))

    def default(self, desc: tuple) -> Any:
        from rosbags.interfaces import Nodetype

        kind, arg = desc
        if kind == Nodetype.BASE:
            name = arg[0]
            return "" if name == "string" else False if name == "bool" else 0.0 if "float" in name else 0
        if kind == Nodetype.NAME:
            cls = self.store.types[arg]
            _consts, fields = self.store.fielddefs[arg]
            return cls(**{n: self.default(d) for n, d in fields})
        sub, count = arg
        if sub[0] == Nodetype.BASE and sub[1][0] not in ("string", "bool"):
            dtype = {"float32": np.float32, "float64": np.float64}.get(sub[1][0], sub[1][0])
            return np.zeros(count if kind == Nodetype.ARRAY else 0, dtype=dtype)
        return [self.default(sub) for _ in range(count)] if kind == Nodetype.ARRAY else []

    def plan(self, ros_type: str, cls: type) -> dict[str, Any] | None:
        """How to view ``cls`` as ``ros_type``: None when it has every field (the fast path)."""
        if ros_type in self._plans:
            return self._plans[ros_type]
        from rosbags.interfaces import Nodetype

        self._plans[ros_type] = None  # recursion guard
        have = {f.name for f in dataclass_fields(cls)}
        plan: dict[str, Any] = {}
        for name, desc in self.store.fielddefs[ros_type][1]:
            if name not in have:
                plan[name] = ("default", self.default(desc))
                continue
            kind, arg = desc
            sub_type = arg if kind == Nodetype.NAME else (
                arg[0][1] if kind in (Nodetype.SEQUENCE, Nodetype.ARRAY) and arg[0][0] == Nodetype.NAME
                else None)
            if sub_type is None or sub_type not in REGISTRY:
                continue
            sub_plan = self.plan(sub_type, REGISTRY[sub_type])
            if sub_plan is not None:
                plan[name] = ("nested" if kind == Nodetype.NAME else "seq", sub_plan)
        self._plans[ros_type] = plan or None
        return self._plans[ros_type]

    # --- CDR -> practica -----------------------------------------------------------------------
    def deserialize(self, data: bytes, msg_type: type[Message]) -> Message:
        """A practica ``msg_type`` from CDR bytes.

        :raises CdrDecodeError: when the bytes are not a ``msg_type`` (too short, a bad
            encapsulation header, bytes left over) or a float in it is NaN or infinite: a
            command nobody can act on is refused here rather than inside the simulator.
        """
        ros_type = msg_type._type
        try:
            raw = self.store.deserialize_cdr(bytes(data), ros_type)
        except Exception as exc:  # noqa: BLE001 - rosbags raises several kinds on bad bytes
            raise CdrDecodeError(f"not a CDR {ros_type} ({len(data)} bytes): {exc}") from None
        return self._to_practica(raw, msg_type)

    def _to_practica(self, raw: Any, cls: type) -> Any:
        from rosbags.interfaces import Nodetype

        ros_type = cls._type
        values: dict[str, Any] = {}
        have = {f.name for f in dataclass_fields(cls)}
        for name, (kind, arg) in self.store.fielddefs[ros_type][1]:
            if name not in have:
                continue
            value = getattr(raw, name)
            if kind == Nodetype.NAME and arg in REGISTRY:
                value = self._to_practica(value, REGISTRY[arg])
            elif (kind in (Nodetype.SEQUENCE, Nodetype.ARRAY) and arg[0][0] == Nodetype.NAME
                  and arg[0][1] in REGISTRY):
                sub_cls = REGISTRY[arg[0][1]]
                value = [self._to_practica(v, sub_cls) for v in value]
            elif isinstance(value, float) and not math.isfinite(value):
                raise CdrDecodeError(f"{ros_type}.{name} is {value}")
            elif isinstance(value, np.ndarray) and value.dtype.kind == "f" and not np.isfinite(value).all():
                if name not in ("ranges", "intensities"):  # a LaserScan's inf = nothing in range
                    raise CdrDecodeError(f"{ros_type}.{name} holds NaN or infinity")
            values[name] = value
        return cls(**values)

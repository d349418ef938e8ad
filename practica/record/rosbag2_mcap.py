"""Writing practica messages as a rosbag2 MCAP file, with no ROS install.

The file is what ``ros2 bag record -s mcap`` writes: MCAP profile ``ros2``, one schema per type
in ``ros2msg`` encoding (the ``.msg`` text with every nested definition, so Foxglove and
``ros2 bag`` decode it with nothing else installed), one channel per topic with
``message_encoding`` ``cdr`` and its ``offered_qos_profiles``, messages in ROS 2 CDR, and the
``rosbag2`` metadata record (the ``metadata.yaml`` content) that ``ros2 bag info`` reads.

Libraries, both pure Python and maintained for exactly this: ``mcap`` (Foxglove's reference
writer) lays out the file; ``rosbags`` supplies the ROS 2 Jazzy message definitions and the CDR
serialiser. practica messages are ROS-shaped, so rosbags serialises them as they are; for the
few fields practica leaves out (Marker's textures and meshes) the ROS default is written.
"""

from __future__ import annotations

import threading
from dataclasses import fields as dataclass_fields
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from practica.msgs import REGISTRY, Message
from practica.node.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["INSTALL_HINT", "Rosbag2McapWriter", "offered_qos_yaml"]

INSTALL_HINT = ("recording needs the `record` extra: pip install -e '.[record]' "
                "(the rosbags and mcap packages)")

ROS_DISTRO = "jazzy"


def _typestore():
    try:
        from rosbags.typesys import Stores, get_typestore
    except ImportError as exc:
        raise ImportError(f"{INSTALL_HINT} ({exc})") from exc
    return get_typestore(Stores.ROS2_JAZZY)


def offered_qos_yaml(qos: QoSProfile) -> str:
    """rosbag2 (v9) ``offered_qos_profiles``: a YAML list with one profile (the publisher's)."""
    def policy(p: Any) -> str:
        return p.name.lower() if p.name != "SYSTEM_DEFAULT" else "system_default"

    infinite = {"sec": 0, "nsec": 0}  # rmw's "default" duration: no deadline, lifespan, lease
    profile = {
        "history": policy(qos.history if isinstance(qos.history, HistoryPolicy) else HistoryPolicy.KEEP_LAST),
        "depth": int(qos.depth),
        "reliability": policy(qos.reliability if isinstance(qos.reliability, ReliabilityPolicy)
                              else ReliabilityPolicy.RELIABLE),
        "durability": policy(qos.durability if isinstance(qos.durability, DurabilityPolicy)
                             else DurabilityPolicy.VOLATILE),
        "deadline": dict(infinite), "lifespan": dict(infinite), "liveliness": "automatic",
        "liveliness_lease_duration": dict(infinite), "avoid_ros_namespace_conventions": False,
    }
    return yaml.safe_dump([profile], sort_keys=False).strip()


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


class _Types:
    """Definitions, defaults and fill plans for the ROS 2 types of one writer."""

    def __init__(self):
        self.store = _typestore()
        self._plans: dict[str, dict[str, Any] | None] = {}

    def msgdef(self, ros_type: str) -> str:
        if ros_type not in self.store.fielddefs:
            raise KeyError(f"{ros_type} is not a ROS 2 Jazzy message type known to rosbags")
        return self.store.generate_msgdef(ros_type, ros_version=2)[0]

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
        from rosbags.interfaces import Nodetype  # the record extra: imported when recording

        self._plans[ros_type] = None  # recursion guard
        have = {f.name: f for f in dataclass_fields(cls)}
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


class Rosbag2McapWriter:
    """``add_topic`` each topic, ``write`` messages (practica messages, times in ns), ``close``."""

    def __init__(self, path: str | Path):
        try:
            from mcap.writer import CompressionType, Writer
        except ImportError as exc:
            raise ImportError(f"{INSTALL_HINT} ({exc})") from exc
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._types = _Types()
        self._file = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._mcap = Writer(self._file, compression=CompressionType.ZSTD)
        self._mcap.start(profile="ros2", library="practica")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str, Any, str]] = {}  # topic -> id, type, plan, qos
        self._counts: dict[str, int] = {}
        self._first_ns: int | None = None
        self._last_ns = 0
        self._lock = threading.Lock()
        self.closed = False

    def add_topic(self, topic: str, msg_type: type, qos: QoSProfile) -> None:
        ros_type = msg_type._type
        with self._lock:
            if topic in self._channels:
                return
            if ros_type not in self._schemas:
                self._schemas[ros_type] = self._mcap.register_schema(
                    name=ros_type, encoding="ros2msg", data=self._types.msgdef(ros_type).encode())
            qos_text = offered_qos_yaml(qos)
            channel = self._mcap.register_channel(topic=topic, message_encoding="cdr",
                                                  schema_id=self._schemas[ros_type],
                                                  metadata={"offered_qos_profiles": qos_text})
            self._channels[topic] = (channel, ros_type, self._types.plan(ros_type, msg_type), qos_text)
            self._counts[topic] = 0

    def write(self, topic: str, msg: Message, log_time_ns: int) -> None:
        channel, ros_type, plan, _qos = self._channels[topic]
        data = self._types.store.serialize_cdr(msg if plan is None else _Filled(msg, plan), ros_type)
        with self._lock:
            if self.closed:
                return
            self._mcap.add_message(channel_id=channel, log_time=log_time_ns, publish_time=log_time_ns,
                                   data=bytes(data), sequence=self._counts[topic])
            self._counts[topic] += 1
            if self._first_ns is None:
                self._first_ns = log_time_ns
            self._first_ns = min(self._first_ns, log_time_ns)
            self._last_ns = max(self._last_ns, log_time_ns)

    @property
    def message_counts(self) -> dict[str, int]:
        return dict(self._counts)

    def _bag_information(self) -> dict[str, Any]:
        start = self._first_ns or 0
        duration = max(0, self._last_ns - start)
        total = sum(self._counts.values())
        return {"rosbag2_bagfile_information": {
            "version": 9, "storage_identifier": "mcap", "relative_file_paths": [self.path.name],
            "duration": {"nanoseconds": duration}, "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": total,
            "topics_with_message_count": [
                {"topic_metadata": {"name": topic, "type": ros_type, "serialization_format": "cdr",
                                    "offered_qos_profiles": qos, "type_description_hash": ""},
                 "message_count": self._counts[topic]}
                for topic, (_c, ros_type, _p, qos) in self._channels.items()],
            "compression_format": "", "compression_mode": "",
            "files": [{"path": self.path.name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": total}],
            "custom_data": {}, "ros_distro": ROS_DISTRO,
        }}

    def close(self) -> None:
        with self._lock:
            if self.closed:
                return
            self.closed = True
            self._mcap.add_metadata("rosbag2", {
                "serialized_metadata": yaml.safe_dump(self._bag_information(), sort_keys=False),
                "ROS_DISTRO": ROS_DISTRO,
            })
            self._mcap.finish()
            self._file.close()

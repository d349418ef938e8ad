"""Writing practica messages as a rosbag2 MCAP file, with no ROS install.

The file is what ``ros2 bag record -s mcap`` writes: MCAP profile ``ros2``, one schema per type
in ``ros2msg`` encoding (the ``.msg`` text with every nested definition, so Foxglove and
``ros2 bag`` decode it with nothing else installed), one channel per topic with
``message_encoding`` ``cdr`` and its ``offered_qos_profiles``, messages in ROS 2 CDR, and the
``rosbag2`` metadata record (the ``metadata.yaml`` content) that ``ros2 bag info`` reads.

Libraries, both pure Python and maintained for exactly this: ``mcap`` (Foxglove's reference
writer) lays out the file; schemas and CDR come from ``practica.record.cdr`` (``rosbags``), the
same conversion the Foxglove live view uses.
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import yaml

from practica.msgs import Message
from practica.node.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .cdr import CdrCodec

__all__ = ["INSTALL_HINT", "Rosbag2McapWriter", "offered_qos_yaml"]

INSTALL_HINT = ("recording needs the `record` extra: pip install -e '.[record]' "
                "(the rosbags and mcap packages)")

ROS_DISTRO = "jazzy"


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


class Rosbag2McapWriter:
    """``add_topic`` each topic, ``write`` messages (practica messages, times in ns), ``close``."""

    def __init__(self, path: str | Path):
        try:
            from mcap.writer import CompressionType, Writer
        except ImportError as exc:
            raise ImportError(f"{INSTALL_HINT} ({exc})") from exc
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._codec = CdrCodec()
        except ImportError as exc:
            raise ImportError(f"{INSTALL_HINT} ({exc})") from exc
        self._file = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._mcap = Writer(self._file, compression=CompressionType.ZSTD)
        self._mcap.start(profile="ros2", library="practica")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str, str]] = {}  # topic -> id, type, qos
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
                    name=ros_type, encoding="ros2msg", data=self._codec.msgdef(ros_type).encode())
            qos_text = offered_qos_yaml(qos)
            channel = self._mcap.register_channel(topic=topic, message_encoding="cdr",
                                                  schema_id=self._schemas[ros_type],
                                                  metadata={"offered_qos_profiles": qos_text})
            self._channels[topic] = (channel, ros_type, qos_text)
            self._counts[topic] = 0

    def write(self, topic: str, msg: Message, log_time_ns: int) -> None:
        channel, ros_type, _qos = self._channels[topic]
        data = self._codec.serialize(msg, ros_type)
        with self._lock:
            if self.closed:
                return
            self._mcap.add_message(channel_id=channel, log_time=log_time_ns, publish_time=log_time_ns,
                                   data=data, sequence=self._counts[topic])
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
                for topic, (_c, ros_type, qos) in self._channels.items()],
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

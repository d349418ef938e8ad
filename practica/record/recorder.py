"""``Recorder``: ``ros2 bag record`` on a practica context, on every backend.

A hidden node subscribes to the chosen topics with the publishers' QoS (latched maps included)
and writes each message as it arrives, stamped with the context's clock (simulated time on
``sim``, the ROS clock on ROS), to a rosbag2 MCAP file (``rosbag2_mcap``). Messages arrive
through the same executor as every other callback, so recording needs no thread of its own and
a ``sim`` run stays deterministic.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from practica.msgs import message_type
from practica.node.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from .rosbag2_mcap import Rosbag2McapWriter

if TYPE_CHECKING:
    from practica.node.context import Context

__all__ = ["Recorder", "subscription_qos"]

RECORDER_NODE = "_practica_recorder"  # "_": hidden, like the other helper nodes


def subscription_qos(offered: list[QoSProfile | None], depth: int = 100) -> QoSProfile:
    """A QoS that connects to every publisher and receives their latched messages: transient-
    local if any publisher is, best-effort if any publisher is (the Foxglove bridge's too)."""
    known = [q for q in offered if q is not None]
    latched = any(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in known)
    best_effort = any(q.reliability == ReliabilityPolicy.BEST_EFFORT for q in known)
    return QoSProfile(depth=depth,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
                      reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE)


class Recorder:
    """Records ``topics`` of ``ctx`` into ``path`` until ``stop()`` (or the context shuts down).

    ``topics``: names (their types are looked up in the graph, waiting up to ``discovery_sec``
    for ROS discovery), or ``{name: MessageClass}``. Use it as a context manager, or call
    ``stop()``; ``message_counts`` says what was written so far. ``clock_ns``: where log
    times come from (default the context's clock; ``practica sim`` passes the simulator's, so
    a bag of a ROS run is in simulated time like its /clock and stamps).
    """

    def __init__(self, ctx: Context, path: str | Path, topics: Iterable[str] | Mapping[str, type],
                 *, discovery_sec: float = 5.0, clock_ns: Callable[[], int] | None = None):
        self.ctx = ctx
        self._clock_ns = clock_ns or ctx.backend.now_ns  # log times; the simulator passes its own
        self.path = Path(path)
        typed = self._resolve(topics, discovery_sec)
        self._writer = Rosbag2McapWriter(self.path)
        self._node = ctx.create_node(RECORDER_NODE)
        for topic, msg_type in typed.items():
            offered = [ep.qos_profile for ep in ctx.backend.get_endpoints_info_by_topic(topic, "PUBLISHER")]
            sub_qos = subscription_qos(offered)
            self._writer.add_topic(topic, msg_type, next((q for q in offered if q is not None), sub_qos))
            self._node.create_subscription(msg_type, topic, self._on_message(topic), sub_qos)
        self._stopped = False
        ctx.add_on_shutdown(self.stop)

    def _resolve(self, topics: Iterable[str] | Mapping[str, type], discovery_sec: float) -> dict[str, type]:
        if isinstance(topics, Mapping):
            return {self._absolute(t): cls for t, cls in topics.items()}
        names = [self._absolute(t) for t in topics]
        if not names:
            raise ValueError("record: name the topics to record, e.g. topics=['/odom', '/laser1']")
        found: dict[str, type] = {}

        def known() -> bool:
            graph = self.ctx.graph()
            for t in names:
                info = graph.topics.get(t)
                if info is not None and info.types and t not in found:
                    try:
                        found[t] = message_type(info.types[0])
                    except KeyError as exc:
                        raise ValueError(f"record: {t} carries {info.types[0]}, which practica "
                                         "has no message class for") from exc
            return len(found) == len(names)

        if not self.ctx.spin_until(known, discovery_sec if self.ctx.backend_name != "sim" else 0.0):
            missing = sorted(set(names) - set(found))
            raise ValueError(f"record: no publisher or subscriber of {missing} in the graph, so their "
                             "types are unknown; pass topics={name: MessageClass} to record them anyway")
        return {t: found[t] for t in names}

    @staticmethod
    def _absolute(topic: str) -> str:
        return topic if topic.startswith("/") else "/" + topic

    def _on_message(self, topic: str):
        writer, now_ns = self._writer, self._clock_ns

        def write(msg: Any) -> None:
            writer.write(topic, msg, now_ns())

        return write

    @property
    def message_counts(self) -> dict[str, int]:
        return self._writer.message_counts

    def stop(self) -> Path:
        """Stop recording and finish the file (idempotent); returns its path."""
        if not self._stopped:
            self._stopped = True
            if self.ctx.ok():
                self._node.destroy_node()
            self._writer.close()
        return self.path

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.stop()

    def __repr__(self) -> str:
        state = "stopped" if self._stopped else "recording"
        return f"<Recorder {self.path} {state} {self.message_counts}>"

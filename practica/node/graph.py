"""Graph introspection in one structure for every backend: what ``ros2 node info`` and
``ros2 topic info -v`` print, as data.

Type names are normalised to the ROS 2 spelling (``geometry_msgs/msg/Twist``) on every backend,
so an Assignment 1 answer checked against the built-in simulator also checks against real
MVSim on ROS 2 or ROS 1.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .qos import QoSProfile


def ros2_type_name(type_name: str) -> str:
    """``geometry_msgs/Twist`` -> ``geometry_msgs/msg/Twist``; ROS 2 names pass through."""
    parts = type_name.split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return type_name


@dataclass(frozen=True, slots=True)
class TopicEndpointInfo:
    """One publisher or subscription, as rclpy's ``get_publishers_info_by_topic`` returns it."""

    node_name: str
    node_namespace: str
    topic_type: str
    endpoint_type: str  # "PUBLISHER" or "SUBSCRIPTION"
    qos_profile: QoSProfile | None = None

    @property
    def node_fqn(self) -> str:
        ns = self.node_namespace.rstrip("/")
        return f"{ns}/{self.node_name}"


@dataclass(slots=True)
class NodeInfo:
    name: str  # fully qualified, e.g. "/mvsim"
    publishers: dict[str, list[str]] = field(default_factory=dict)  # topic -> types
    subscribers: dict[str, list[str]] = field(default_factory=dict)

    def describe(self) -> str:
        """The text ``ros2 node info`` prints (topics only)."""
        lines = [self.name, "  Subscribers:"]
        lines += [f"    {t}: {', '.join(ts)}" for t, ts in sorted(self.subscribers.items())]
        lines.append("  Publishers:")
        lines += [f"    {t}: {', '.join(ts)}" for t, ts in sorted(self.publishers.items())]
        return "\n".join(lines)


@dataclass(slots=True)
class TopicInfo:
    name: str
    types: list[str] = field(default_factory=list)
    publishers: list[str] = field(default_factory=list)  # fully qualified node names
    subscribers: list[str] = field(default_factory=list)

    def describe(self) -> str:
        """The gist of ``ros2 topic info -v``."""
        lines = [
            f"Type: {', '.join(self.types)}",
            f"Publisher count: {len(self.publishers)}",
            *[f"  Node name: {n}" for n in self.publishers],
            f"Subscription count: {len(self.subscribers)}",
            *[f"  Node name: {n}" for n in self.subscribers],
        ]
        return "\n".join(lines)


@dataclass(slots=True)
class GraphSnapshot:
    """The whole graph at one instant: nodes with what they publish/subscribe, topics with who."""

    nodes: dict[str, NodeInfo] = field(default_factory=dict)
    topics: dict[str, TopicInfo] = field(default_factory=dict)

    def node(self, name: str) -> NodeInfo:
        key = name if name.startswith("/") else "/" + name
        try:
            return self.nodes[key]
        except KeyError:
            raise KeyError(f"no node {key!r} in the graph; nodes: {sorted(self.nodes)}") from None

    def topic(self, name: str) -> TopicInfo:
        key = name if name.startswith("/") else "/" + name
        try:
            return self.topics[key]
        except KeyError:
            raise KeyError(f"no topic {key!r} in the graph; topics: {sorted(self.topics)}") from None

    def to_dict(self) -> dict:
        return {
            "nodes": {
                n: {"publishers": dict(i.publishers), "subscribers": dict(i.subscribers)}
                for n, i in sorted(self.nodes.items())
            },
            "topics": {
                t: {"types": list(i.types), "publishers": list(i.publishers), "subscribers": list(i.subscribers)}
                for t, i in sorted(self.topics.items())
            },
        }

    @classmethod
    def build(
        cls,
        node_names: list[tuple[str, str]],
        topics: list[tuple[str, list[str]]],
        endpoints: list[tuple[str, TopicEndpointInfo]],
        hidden_prefixes: tuple[str, ...] = ("_",),
    ) -> GraphSnapshot:
        """Assemble from raw queries: (name, namespace) pairs, (topic, types), (topic, endpoint).

        Nodes whose name starts with one of ``hidden_prefixes`` (ROS's hidden-node rule, used by
        tools such as ros2cli's daemon) are left out, as ``ros2 node list`` does by default.
        """
        snap = cls()
        for name, ns in node_names:
            if name.startswith(hidden_prefixes):
                continue
            fqn = ("" if ns in ("", "/") else ns.rstrip("/")) + "/" + name
            snap.nodes[fqn] = NodeInfo(fqn)
        for topic, types in topics:
            snap.topics[topic] = TopicInfo(topic, sorted({ros2_type_name(t) for t in types}))
        for topic, ep in endpoints:
            if ep.node_name.startswith(hidden_prefixes):
                continue
            fqn = ep.node_fqn
            info = snap.nodes.setdefault(fqn, NodeInfo(fqn))
            tinfo = snap.topics.setdefault(topic, TopicInfo(topic))
            tname = ros2_type_name(ep.topic_type)
            if tname not in tinfo.types:
                tinfo.types.append(tname)
            side, names = (
                (info.publishers, tinfo.publishers)
                if ep.endpoint_type == "PUBLISHER"
                else (info.subscribers, tinfo.subscribers)
            )
            types = side.setdefault(topic, [])
            if tname not in types:
                types.append(tname)
            if fqn not in names:
                names.append(fqn)
        for t in snap.topics.values():
            t.publishers.sort()
            t.subscribers.sort()
        return snap

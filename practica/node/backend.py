"""The seam under the Node API: what a backend (in-process simulator bus, rclpy, rospy) provides.

A backend owns the transport, the clock and the executor. ``Node`` only validates names, keeps
track of what it created and forwards here, so adding a backend never touches student-facing
code.
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from typing import Any

from .graph import GraphSnapshot, TopicEndpointInfo
from .parameters import ParameterStore, overrides_from_args
from .qos import QoSProfile


class PublisherImpl(abc.ABC):
    @abc.abstractmethod
    def publish(self, msg: Any) -> None: ...

    @abc.abstractmethod
    def get_subscription_count(self) -> int: ...

    @abc.abstractmethod
    def destroy(self) -> None: ...


class SubscriptionImpl(abc.ABC):
    @abc.abstractmethod
    def destroy(self) -> None: ...


class TimerImpl(abc.ABC):
    @abc.abstractmethod
    def cancel(self) -> None: ...

    @abc.abstractmethod
    def reset(self) -> None: ...

    @abc.abstractmethod
    def is_canceled(self) -> bool: ...

    @abc.abstractmethod
    def destroy(self) -> None: ...


class Backend(abc.ABC):
    """One connection to one graph (a bus, a ROS 2 domain, a ROS 1 master)."""

    name: str = "?"

    # --- entities -------------------------------------------------------------------------
    @abc.abstractmethod
    def add_node(self, node: Any) -> None:
        """Register ``node`` (a practica Node) on the graph."""

    @abc.abstractmethod
    def remove_node(self, node: Any) -> None: ...

    @abc.abstractmethod
    def create_publisher(self, node: Any, msg_type: type, topic: str, qos: QoSProfile) -> PublisherImpl: ...

    @abc.abstractmethod
    def create_subscription(
        self, node: Any, msg_type: type, topic: str, callback: Callable[[Any], None], qos: QoSProfile
    ) -> SubscriptionImpl: ...

    @abc.abstractmethod
    def create_timer(self, node: Any, period_ns: int, callback: Callable[[], None]) -> TimerImpl: ...

    def create_parameters(self, node: Any, overrides: dict[str, Any]) -> ParameterStore:
        """The node's parameters (after ``add_node``): kept in this process unless the backend
        has a parameter service of its own. ``overrides`` are ``parameter_overrides=``; the
        command line's ``--ros-args -p`` apply under them. Like rclpy, every node has
        ``use_sim_time``."""
        store = ParameterStore(node.get_fully_qualified_name(), {**overrides_from_args(), **overrides})
        store.declare("use_sim_time", False)
        return store

    def log_forwarder(self, node: Any) -> Callable[[int, str], None] | None:
        """Where a node's log lines go besides Python logging (ROS 2: rcutils and /rosout);
        None: printed by practica's own handler."""
        return None

    # --- time and execution ----------------------------------------------------------------
    @abc.abstractmethod
    def now_ns(self) -> int: ...

    @abc.abstractmethod
    def spin_once(self, timeout_sec: float | None = None) -> bool:
        """Run at most one ready callback, waiting up to ``timeout_sec``; True if one ran."""

    @abc.abstractmethod
    def spin_until(self, predicate: Callable[[], bool], timeout_sec: float | None) -> bool:
        """Run callbacks until ``predicate()`` is true (returns True) or the timeout (False)."""

    @abc.abstractmethod
    def start_background(self, **options: Any) -> None:
        """Spin on one background thread (idempotent: a second call never adds a second one)."""

    @abc.abstractmethod
    def stop_background(self) -> None: ...

    @property
    @abc.abstractmethod
    def spinning_in_background(self) -> bool: ...

    @abc.abstractmethod
    def shutdown(self) -> None: ...

    # --- graph -----------------------------------------------------------------------------
    @abc.abstractmethod
    def get_node_names_and_namespaces(self) -> list[tuple[str, str]]: ...

    @abc.abstractmethod
    def get_topic_names_and_types(self) -> list[tuple[str, list[str]]]: ...

    @abc.abstractmethod
    def get_endpoints_info_by_topic(self, topic: str, endpoint_type: str) -> list[TopicEndpointInfo]:
        """``endpoint_type`` is "PUBLISHER" or "SUBSCRIPTION"."""

    def graph(self) -> GraphSnapshot:
        topics = self.get_topic_names_and_types()
        endpoints: list[tuple[str, TopicEndpointInfo]] = []
        for topic, _types in topics:
            for kind in ("PUBLISHER", "SUBSCRIPTION"):
                endpoints += [(topic, ep) for ep in self.get_endpoints_info_by_topic(topic, kind)]
        return GraphSnapshot.build(self.get_node_names_and_namespaces(), topics, endpoints)

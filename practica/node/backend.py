"""The seam under the Node API: what a backend (in-process simulator bus, rclpy, rospy) provides.

A backend owns the transport, the clock and the executor. ``Node`` only validates names, keeps
track of what it created and forwards here, so adding a backend never touches student-facing
code.

The layers point one way: backends (``practica.backends``) and the simulator (``practica.sim``)
import this package, never the reverse. Backends *register* themselves here
(:func:`register_backend`, done by ``practica.backends`` when ``practica`` is imported) with a
loader that imports their libraries only when a context asks for them, so ``import practica``
never needs rclpy or rospy, and ``Context`` finds backends (and the built-in simulator behind
``world=``) by name.
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .graph import GraphSnapshot, TopicEndpointInfo
from .options import keyword_names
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

    def graph_version(self) -> int | None:
        """A number that changes whenever a publisher or subscription comes or goes, or None
        when the backend cannot tell (ROS: discovery is asynchronous). Lets a publisher of many
        topics (the simulator) skip asking each of them for its subscription count when nothing
        has changed."""
        return None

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

    def node_is_alive(self, fully_qualified_name: str) -> bool:
        """False when the graph lists a node whose process is gone. A ROS 1 master keeps a killed
        node's registration until a node of the same name replaces it; the other graphs list
        live nodes only (DDS drops a dead participant), so the default is True."""
        return True

    def graph(self) -> GraphSnapshot:
        topics = self.get_topic_names_and_types()
        endpoints: list[tuple[str, TopicEndpointInfo]] = []
        for topic, _types in topics:
            for kind in ("PUBLISHER", "SUBSCRIPTION"):
                endpoints += [(topic, ep) for ep in self.get_endpoints_info_by_topic(topic, kind)]
        return GraphSnapshot.build(self.get_node_names_and_namespaces(), topics, endpoints)


# --- the registry -----------------------------------------------------------------------------
@dataclass(frozen=True)
class BackendEntry:
    """One registered backend.

    ``load`` returns the Backend class, importing its libraries (it raises
    ``BackendUnavailableError`` with install instructions when they are missing); its keyword
    parameters are the backend's options. ``load_world``, when given, returns the class that runs
    a world on this backend for ``Context(world=...)`` (``SimNode`` on ``sim``): called as
    ``cls(world, context=ctx, seed=seed, **world_options)``.
    """

    name: str
    load: Callable[[], type[Backend]]
    description: str = ""
    load_world: Callable[[], type] | None = None

    def options(self) -> tuple[str, ...]:
        """The backend's option names (from its class's keyword parameters)."""
        return keyword_names(self.load().__init__)

    def world_options(self) -> tuple[str, ...]:
        """The option names the world runner takes besides the world, context and seed."""
        if self.load_world is None:
            return ()
        return keyword_names(self.load_world().__init__, exclude=("world", "context", "seed"))


_registry: dict[str, BackendEntry] = {}


def register_backend(name: str, load: Callable[[], type[Backend]], *, description: str = "",
                     load_world: Callable[[], type] | None = None) -> None:
    """Make ``connect(name)`` / ``Context(name)`` / ``PRACTICA_BACKEND=name`` available.

    :param name: the backend's name, lower case (``"sim"``, ``"ros2"``, ``"ros1"``).
    :param load: returns the Backend class; imports the backend's libraries lazily.
    :param description: one line for error messages and listings.
    :param load_world: returns the class that runs ``world=`` on this backend, if any.
    :raises ValueError: if ``name`` is empty or not lower case.
    """
    if not name or name != name.strip().lower():
        raise ValueError(f"backend names are lower case words, got {name!r}")
    _registry[name] = BackendEntry(name, load, description, load_world)


def registered_backends() -> tuple[str, ...]:
    """Names of the registered backends, in registration order."""
    return tuple(_registry)


def backend_entry(name: str) -> BackendEntry:
    """The registered backend called ``name``.

    :raises ValueError: if no backend of that name is registered (the message lists them).
    """
    try:
        return _registry[name]
    except KeyError:
        raise ValueError(f"unknown backend {name!r}: choose one of "
                         f"{', '.join(_registry) or '(none registered: import practica)'}") from None

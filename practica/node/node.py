"""``Node``, ``Publisher``, ``Subscription`` and ``Timer`` with rclpy's method names.

A student who has written::

    node = create_node("potential_fields_nav")
    pub = node.create_publisher(Twist, "cmd_vel", 10)
    node.create_subscription(LaserScan, "laser1", on_scan, 10)
    node.create_timer(0.1, on_timer)

has written rclpy code; it runs unchanged on the simulator, ROS 2 and ROS 1 backends.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from practica.msgs import Message

from .backend import PublisherImpl, SubscriptionImpl, TimerImpl
from .clock import Clock
from .graph import TopicEndpointInfo
from .logging import NodeLogger
from .names import fully_qualified, normalize_namespace, resolve_topic_name, validate_node_name
from .parameters import NodeParameters, Parameter, overrides_dict
from .qos import QoSProfile, as_qos

if TYPE_CHECKING:
    from .context import Context


def _check_msg_type(msg_type: Any) -> type:
    if not (isinstance(msg_type, type) and issubclass(msg_type, Message)):
        raise TypeError(
            f"expected a practica message class such as practica.msgs.Twist, got {msg_type!r}. "
            "Import messages from practica.msgs (the backends convert to and from real ROS types)."
        )
    return msg_type


class Publisher:
    """Sends messages of one type on one topic; made by :meth:`Node.create_publisher`.

    :ivar topic_name: the fully qualified topic name.
    :ivar msg_type: the practica message class it publishes.
    :ivar qos_profile: the QoS it offers.
    """

    def __init__(self, node: Node, msg_type: type, topic: str, qos: QoSProfile, impl: PublisherImpl):
        self.node = node
        self.msg_type = msg_type
        self.topic_name = topic
        self.qos_profile = qos
        self._impl = impl
        self._destroyed = False

    @property
    def topic(self) -> str:
        """The fully qualified topic name (as rclpy's ``Publisher.topic``)."""
        return self.topic_name

    def publish(self, msg: Any) -> None:
        """Send a message to every matched subscription.

        :param msg: an instance of exactly this publisher's message class.
        :raises TypeError: if ``msg`` is of another type.
        :raises RuntimeError: if the publisher has been destroyed.
        """
        if type(msg) is not self.msg_type:
            raise TypeError(
                f"publisher on {self.topic_name} publishes {self.msg_type.__name__}, "
                f"got {type(msg).__name__}"
            )
        if self._destroyed:
            raise RuntimeError(f"publisher on {self.topic_name} has been destroyed")
        self._impl.publish(msg)

    def get_subscription_count(self) -> int:
        """How many subscriptions are matched with this publisher right now."""
        return self._impl.get_subscription_count()

    def destroy(self) -> None:
        """Stop publishing and leave the graph (idempotent); prefer ``Node.destroy_publisher``."""
        if not self._destroyed:
            self._destroyed = True
            self._impl.destroy()


class Subscription:
    """Receives messages on one topic and calls its callback with each, from the executor;
    made by :meth:`Node.create_subscription`.

    :ivar topic_name: the fully qualified topic name.
    :ivar msg_type: the practica message class the callback receives.
    :ivar qos_profile: the QoS it requests.
    """

    def __init__(self, node: Node, msg_type: type, topic: str, callback: Callable, qos: QoSProfile,
                 impl: SubscriptionImpl):
        self.node = node
        self.msg_type = msg_type
        self.topic_name = topic
        self.callback = callback
        self.qos_profile = qos
        self._impl = impl
        self._destroyed = False

    @property
    def topic(self) -> str:
        """The fully qualified topic name (as rclpy's ``Subscription.topic``)."""
        return self.topic_name

    def destroy(self) -> None:
        """Stop receiving and leave the graph (idempotent); prefer ``Node.destroy_subscription``."""
        if not self._destroyed:
            self._destroyed = True
            self._impl.destroy()


class Timer:
    """Calls its callback every ``timer_period_ns`` of the node's clock (simulated time on
    ``sim``, ROS time on ROS), from the executor; made by :meth:`Node.create_timer`."""

    def __init__(self, node: Node, period_ns: int, callback: Callable, impl: TimerImpl):
        self.node = node
        self.timer_period_ns = period_ns
        self.callback = callback
        self._impl = impl

    @property
    def timer_period_sec(self) -> float:
        """The period in seconds."""
        return self.timer_period_ns * 1e-9

    def cancel(self) -> None:
        """Stop calling the callback until :meth:`reset`."""
        self._impl.cancel()

    def reset(self) -> None:
        """Restart the period from now (and un-cancel)."""
        self._impl.reset()

    def is_canceled(self) -> bool:
        """True after :meth:`cancel` (and before :meth:`reset`)."""
        return self._impl.is_canceled()

    def destroy(self) -> None:
        """Remove the timer for good; prefer ``Node.destroy_timer``."""
        self._impl.destroy()


class Node(NodeParameters):
    """A participant in the graph. Create it with ``create_node`` or ``context.create_node``.

    The node lives until :meth:`destroy_node` or its context's ``shutdown()`` (as in rclpy, a
    node nobody keeps in a variable goes on working). Parameters follow rclpy's API; see
    ``practica.node.parameters``.
    """

    def __init__(self, node_name: str, *, namespace: str | None = None, context: Context | None = None,
                 parameter_overrides: list[Parameter] | dict[str, Any] | None = None):
        """
        :param node_name: the node's name, without namespace (letters, digits, underscores).
        :param namespace: the namespace (``"robot1"`` or ``"/robot1"``); default ``/``.
        :param context: the context (connection) to join; default: ``practica``'s default one.
        :param parameter_overrides: Parameters (or a dict) that replace the defaults its
            ``declare_parameter`` calls give, as rclpy's.
        :raises ValueError: if the name or namespace is not a valid ROS name.
        :raises ShutdownError: if the context has been shut down.
        """
        from .context import default_context  # context.py imports this module: a cycle

        self._name = validate_node_name(node_name)
        self._namespace = normalize_namespace(namespace)
        self.context = context if context is not None else default_context()
        self._backend = self.context.backend
        self._clock = Clock(self._backend.now_ns)
        self.publishers: list[Publisher] = []
        self.subscriptions: list[Subscription] = []
        self.timers: list[Timer] = []
        self._destroyed = False
        self._parameter_overrides = overrides_dict(parameter_overrides)
        self._backend.add_node(self)
        self._parameters = self._backend.create_parameters(self, self._parameter_overrides)
        self._logger = NodeLogger(self.get_fully_qualified_name(), lambda: self._backend.now_ns() * 1e-9,
                                  self._backend.log_forwarder(self))
        self.context._track(self)

    # --- identity ------------------------------------------------------------------------
    def get_name(self) -> str:
        """The node's name without namespace."""
        return self._name

    def get_namespace(self) -> str:
        """The node's namespace (``/`` by default)."""
        return self._namespace

    def get_fully_qualified_name(self) -> str:
        """Namespace and name: ``/robot1/driver``."""
        return fully_qualified(self._name, self._namespace)

    def resolve_topic_name(self, topic: str) -> str:
        """The fully qualified name of ``topic`` for this node (relative names join the
        namespace, ``~`` the node's name).

        :raises ValueError: if ``topic`` is not a valid ROS name.
        """
        return resolve_topic_name(topic, self._namespace, self._name)

    def get_logger(self) -> NodeLogger:
        """The node's logger (``.info()``, ``.warning()``... as rclpy's)."""
        return self._logger

    def get_clock(self) -> Clock:
        """The node's clock: simulated time on ``sim``, ROS time on ROS backends."""
        return self._clock

    # --- entities --------------------------------------------------------------------------
    def _alive(self) -> None:
        if self._destroyed:
            raise RuntimeError(f"node {self.get_fully_qualified_name()} has been destroyed")

    def create_publisher(self, msg_type: type, topic: str, qos_profile: QoSProfile | int) -> Publisher:
        """Create a publisher (rclpy's signature: the QoS is required).

        :param msg_type: a message class from ``practica.msgs`` (``Twist``...).
        :param topic: the topic name, relative (``cmd_vel``: joins the namespace) or absolute.
        :param qos_profile: a :class:`QoSProfile`, or an int: the history depth with defaults.
        :return: the new :class:`Publisher`.
        :raises TypeError: if ``msg_type`` is not a practica message class or the QoS is neither
            a profile nor an int.
        :raises ValueError: if the topic name is invalid or the depth negative.
        :raises RuntimeError: if the node has been destroyed.
        """
        self._alive()
        msg_type = _check_msg_type(msg_type)
        name = self.resolve_topic_name(topic)
        qos = as_qos(qos_profile)
        pub = Publisher(self, msg_type, name, qos, self._backend.create_publisher(self, msg_type, name, qos))
        self.publishers.append(pub)
        return pub

    def create_subscription(self, msg_type: type, topic: str, callback: Callable[[Any], None],
                            qos_profile: QoSProfile | int) -> Subscription:
        """Create a subscription (rclpy's signature: the QoS is required).

        The callback runs in the executor (``spin*`` calls, or the background spinner), one
        callback at a time, with each message as a practica message.

        :param msg_type: a message class from ``practica.msgs``.
        :param topic: the topic name, relative or absolute.
        :param callback: called with each message.
        :param qos_profile: a :class:`QoSProfile`, or an int: the history depth with defaults.
            A RELIABLE subscription never matches a BEST_EFFORT publisher (``qos_profile_sensor_data``
            matches both).
        :return: the new :class:`Subscription`.
        :raises TypeError: if ``msg_type`` is not a practica message class, ``callback`` is not
            callable or the QoS is neither a profile nor an int.
        :raises ValueError: if the topic name is invalid or the depth negative.
        :raises RuntimeError: if the node has been destroyed.
        """
        self._alive()
        msg_type = _check_msg_type(msg_type)
        if not callable(callback):
            raise TypeError(f"subscription callback for {topic!r} must be callable, got {callback!r}")
        name = self.resolve_topic_name(topic)
        qos = as_qos(qos_profile)
        impl = self._backend.create_subscription(self, msg_type, name, callback, qos)
        sub = Subscription(self, msg_type, name, callback, qos, impl)
        self.subscriptions.append(sub)
        return sub

    def create_timer(self, timer_period_sec: float, callback: Callable[[], None]) -> Timer:
        """Call ``callback`` every ``timer_period_sec`` seconds of the node's clock.

        :param timer_period_sec: the period in seconds (> 0).
        :param callback: called without arguments, from the executor.
        :return: the new :class:`Timer`.
        :raises TypeError: if ``callback`` is not callable.
        :raises ValueError: if the period is not a positive finite number.
        :raises RuntimeError: if the node has been destroyed.
        """
        self._alive()
        if not callable(callback):
            raise TypeError(f"timer callback must be callable, got {callback!r}")
        period = float(timer_period_sec)
        if not period > 0 or period != period or period == float("inf"):
            raise ValueError(f"timer period must be a positive number of seconds, got {timer_period_sec!r}")
        period_ns = int(round(period * 1e9))
        timer = Timer(self, period_ns, callback, self._backend.create_timer(self, period_ns, callback))
        self.timers.append(timer)
        return timer

    def destroy_publisher(self, pub: Publisher) -> None:
        """Destroy one of this node's publishers (idempotent)."""
        pub.destroy()
        if pub in self.publishers:
            self.publishers.remove(pub)

    def destroy_subscription(self, sub: Subscription) -> None:
        """Destroy one of this node's subscriptions (idempotent)."""
        sub.destroy()
        if sub in self.subscriptions:
            self.subscriptions.remove(sub)

    def destroy_timer(self, timer: Timer) -> None:
        """Destroy one of this node's timers (idempotent)."""
        timer.destroy()
        if timer in self.timers:
            self.timers.remove(timer)

    def destroy_node(self) -> None:
        """Destroy every timer, subscription and publisher, and leave the graph (idempotent)."""
        if self._destroyed:
            return
        for t in list(self.timers):
            self.destroy_timer(t)
        for s in list(self.subscriptions):
            self.destroy_subscription(s)
        for p in list(self.publishers):
            self.destroy_publisher(p)
        self._destroyed = True
        self._backend.remove_node(self)
        self.context._untrack(self)

    # --- graph -----------------------------------------------------------------------------
    def get_node_names(self) -> list[str]:
        """Names (without namespace) of every node in the graph."""
        return [n for n, _ in self._backend.get_node_names_and_namespaces()]

    def get_node_names_and_namespaces(self) -> list[tuple[str, str]]:
        """``(name, namespace)`` of every node in the graph."""
        return self._backend.get_node_names_and_namespaces()

    def get_fully_qualified_node_names(self) -> list[str]:
        """``/namespace/name`` of every node in the graph."""
        return [fully_qualified(n, ns) for n, ns in self._backend.get_node_names_and_namespaces()]

    def wait_for_node(self, fully_qualified_node_name: str, timeout: float) -> bool:
        """Wait until a node of that name is in the graph (rclpy's ``Node.wait_for_node``).

        Discovery is not instantaneous on ROS 2 (a second or more on a loaded machine): wait for
        the node a program needs instead of sleeping a fixed time. Polls the graph in wall time
        without running callbacks, as rclpy does.

        :param fully_qualified_node_name: e.g. ``/mvsim`` (a leading ``/`` is added if missing).
        :param timeout: wall-clock seconds to wait at most.
        :return: True if the node appeared in time, False otherwise.
        """
        name = fully_qualified_node_name if fully_qualified_node_name.startswith("/") \
            else "/" + fully_qualified_node_name
        deadline = time.monotonic() + float(timeout)
        while self.context.ok() and not self._destroyed:
            if name in self.get_fully_qualified_node_names():
                return True
            if time.monotonic() >= deadline:
                return False
            time.sleep(min(0.05, max(0.0, deadline - time.monotonic())))
        return False

    def get_topic_names_and_types(self) -> list[tuple[str, list[str]]]:
        """``(topic, [type, ...])`` of every topic in the graph (types as ``pkg/msg/Name``)."""
        return self._backend.get_topic_names_and_types()

    def get_publishers_info_by_topic(self, topic_name: str) -> list[TopicEndpointInfo]:
        """Node, type and QoS of every publisher on ``topic_name`` (resolved for this node)."""
        return self._backend.get_endpoints_info_by_topic(self.resolve_topic_name(topic_name), "PUBLISHER")

    def get_subscriptions_info_by_topic(self, topic_name: str) -> list[TopicEndpointInfo]:
        """Node, type and QoS of every subscription on ``topic_name`` (resolved for this node)."""
        return self._backend.get_endpoints_info_by_topic(self.resolve_topic_name(topic_name), "SUBSCRIPTION")

    def count_publishers(self, topic_name: str) -> int:
        """How many publishers ``topic_name`` has in the graph."""
        return len(self.get_publishers_info_by_topic(topic_name))

    def count_subscribers(self, topic_name: str) -> int:
        """How many subscriptions ``topic_name`` has in the graph."""
        return len(self.get_subscriptions_info_by_topic(topic_name))

    def _names_and_types_by_node(self, node_name: str, node_namespace: str, side: str):
        fqn = fully_qualified(node_name, node_namespace)
        info = self._backend.graph().nodes.get(fqn)
        if info is None:
            raise KeyError(f"node {fqn!r} is not in the graph")
        table = info.publishers if side == "pub" else info.subscribers
        return sorted((t, list(ts)) for t, ts in table.items())

    def get_publisher_names_and_types_by_node(self, node_name: str, node_namespace: str = "/"):
        """``(topic, [types])`` that one node publishes.

        :raises KeyError: if that node is not in the graph.
        """
        return self._names_and_types_by_node(node_name, node_namespace, "pub")

    def get_subscriber_names_and_types_by_node(self, node_name: str, node_namespace: str = "/"):
        """``(topic, [types])`` that one node subscribes to.

        :raises KeyError: if that node is not in the graph.
        """
        return self._names_and_types_by_node(node_name, node_namespace, "sub")

    def __repr__(self) -> str:
        return f"<Node {self.get_fully_qualified_name()} on {self._backend.name}>"

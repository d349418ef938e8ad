"""``FoxgloveBridge``: one more edge of the bus, serving it to Foxglove over foxglove.websocket.v1.

It is an ordinary (hidden) node of the context, ``_foxglove_bridge``: it subscribes to a topic
only while a Foxglove client is subscribed to its channel, and publishes what clients send
(the 3D panel's pose tool on ``/goal_pose``, the Teleop panel on ``/cmd_vel``) through the
backend like any other publisher, so the simulator and the student's node receive them exactly
as they would a ROS publisher's. On ``ros2`` / ``ros1`` contexts that means it bridges the live
ROS topics; it never keeps a copy of the simulator's state.

Channels carry ROS 2 CDR with ``ros2msg`` schemas from ``practica.record.cdr``, the recorder's
conversion. Everything the Foxglove SDK's threads report (subscriptions, client channels, client
messages) is queued and handled by a timer of the bridge's node, on the thread that spins the
context: a client can never run code concurrently with the simulator, and bad input (CDR that
does not match its schema, an unknown type, a non-``cdr`` encoding) costs one log line.

Server capabilities: Time (the simulated clock, so the time follows ``--realtime-factor``),
ClientPublish, Parameters (``/mvsim``'s, see ``parameters``) and ConnectionGraph (the graph the
backend reports: Foxglove's Topic Graph panel, the ``rqt_graph`` of Assignment 1).
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from practica.msgs import Clock, message_type
from practica.msgs.builtin_interfaces import Time as TimeMsg
from practica.node.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from practica.record.cdr import CdrCodec, CdrDecodeError
from practica.record.recorder import subscription_qos

from .parameters import MvsimParameters
from .subprotocol import SubprotocolFront

if TYPE_CHECKING:
    from practica.node.context import Context

__all__ = ["BRIDGE_NODE", "DEFAULT_PORT", "FoxgloveBridge", "INSTALL_HINT"]

log = logging.getLogger("practica.viewer")

INSTALL_HINT = ("the Foxglove view needs the `viewer` extra: pip install -e '.[viewer]' "
                "(foxglove-sdk and rosbags)")
DEFAULT_PORT = 8765
BRIDGE_NODE = "_foxglove_bridge"  # hidden: not part of the lab's graph (Assignment 1's table)
TICK_SEC = 0.02                   # the bridge's timer (bus time): client messages wait at most this
GRAPH_EVERY_SEC = 0.5             # wall seconds between looks at the graph (new topics, Topic Graph)
TIME_EVERY_SEC = 0.02             # wall seconds between Time messages
MAX_EVENTS = 10_000               # queued SDK events; a flood drops the oldest, never grows memory
BURST = 10                        # messages a topic may send at once (latched ones on subscribing)
QOS_CLOCK = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)


@dataclass
class _Topic:
    """One bus topic served as a Foxglove channel."""

    name: str
    msg_type: type
    channel: Any
    latched: bool
    qos: QoSProfile
    clients: set[int] = field(default_factory=set)
    subscription: Any = None


@dataclass
class _ClientChannel:
    topic: str
    msg_type: type
    publisher: Any
    rejected: int = 0


class _Listener:
    """The SDK's ServerListener: queues what clients do (runs on the SDK's threads)."""

    def __init__(self, bridge: FoxgloveBridge):
        self._bridge = bridge
        self._events = bridge._events

    def on_subscribe(self, client, channel) -> None:
        self._events.append(("subscribe", client.id, channel.topic))

    def on_unsubscribe(self, client, channel) -> None:
        self._events.append(("unsubscribe", client.id, channel.topic))

    def on_client_advertise(self, client, channel) -> None:
        self._events.append(("advertise", client.id, channel.id, channel.topic, channel.encoding,
                             channel.schema_name))

    def on_client_unadvertise(self, client, client_channel_id: int) -> None:
        self._events.append(("unadvertise", client.id, client_channel_id))

    def on_message_data(self, client, client_channel_id: int, data: bytes) -> None:
        self._events.append(("data", client.id, client_channel_id, bytes(data)))

    def on_get_parameters(self, client, param_names: list[str], request_id: str | None = None) -> list:
        try:
            return self._bridge.parameters.get(param_names)
        except Exception as exc:  # noqa: BLE001 - never let an exception cross into the SDK
            log.warning("foxglove: getParameters from client %s failed: %s", client.id, exc)
            return []

    def on_set_parameters(self, client, parameters: list, request_id: str | None = None) -> list:
        try:
            return self._bridge.parameters.set(parameters)
        except Exception as exc:  # noqa: BLE001
            log.warning("foxglove: setParameters from client %s failed: %s", client.id, exc)
            return []

    def on_connection_graph_subscribe(self) -> None:
        self._bridge._graph_wanted = True

    def on_connection_graph_unsubscribe(self) -> None:
        self._bridge._graph_wanted = False


class FoxgloveBridge:
    """Serve ``ctx``'s topics on ``ws://host:port`` until ``stop()`` or the context's shutdown.

    :param port: the TCP port (0: any free one; ``bridge.port`` says which).
    :param host: the address to listen on; the default, loopback, keeps the robot to this
        machine (``0.0.0.0`` to let other machines connect).
    :param sim: the ``SimNode`` whose clock and parameters to serve (default ``ctx.sim``).
    :param max_rate_hz: at most this many messages per wall second per topic go to Foxglove
        (with bursts of up to ``BURST``: a subscription's latched messages all arrive). A view is for watching: at real time every message of the
        simulator (50 Hz state, 20 Hz laser) passes; a simulator running at 50x real time would
        otherwise send 2500 odometry messages a second that no screen shows. None: no limit.
    :param clock_ns: where Time comes from (default: the simulator's clock; on a ROS context
        without a simulator in this process, the latest ``/clock``, else the ROS clock).
    :raises ImportError: without the ``viewer`` extra (the message says how to install it).
    :raises OSError: when the port is taken.
    """

    def __init__(self, ctx: Context, port: int = DEFAULT_PORT, *, host: str = "127.0.0.1", sim: Any = None,
                 clock_ns: Callable[[], int] | None = None, name: str = "practica",
                 max_rate_hz: float | None = 100.0):
        try:
            import foxglove
            from foxglove.websocket import Capability
        except ImportError as exc:
            raise ImportError(f"{INSTALL_HINT} ({exc})") from exc
        self.ctx = ctx
        self.max_rate_hz = max_rate_hz
        self._fg = foxglove
        self.codec = CdrCodec()
        self._events: deque = deque(maxlen=MAX_EVENTS)
        self._topics: dict[str, _Topic] = {}
        self._client_channels: dict[tuple[int, int], _ClientChannel] = {}
        self._publishers: dict[tuple[str, type], Any] = {}
        self._unknown_types: set[str] = set()
        self._graph_wanted = False
        self._graph_key: Any = None
        self._next_graph = 0.0
        self._next_time = 0.0
        self._lock = threading.Lock()
        self._stopped = False
        sim = sim if sim is not None else getattr(ctx, "sim", None)
        self._clock_channel = None  # /clock made from the bus clock (the sim bus has no /clock topic)
        self._last_clock_ns: int | None = None
        self._node = ctx.create_node(BRIDGE_NODE)
        if clock_ns is not None:
            self.clock_ns = clock_ns
        elif sim is not None:
            self.clock_ns = sim.sim_time_ns
        elif ctx.backend_name == "sim":
            self.clock_ns = ctx.backend.now_ns
        else:
            self.clock_ns = self._ros_clock_ns
            self._node.create_subscription(Clock, "/clock", self._on_clock, QOS_CLOCK)
        self.parameters = MvsimParameters(ctx, sim, foxglove)
        self._fg_context = foxglove.Context()
        # the SDK's server on a private loopback port, behind a front on host:port that also lets
        # in viewers that still name the protocol foxglove.websocket.v1 (.subprotocol)
        self.server = foxglove.start_server(
            name=name, host="127.0.0.1", port=0, context=self._fg_context,
            capabilities=[Capability.ClientPublish, Capability.ConnectionGraph, Capability.Parameters,
                          Capability.Time],
            supported_encodings=["cdr"], server_listener=_Listener(self))
        try:
            self._front = SubprotocolFront(host, port, self.server.port)
        except OSError:
            self.server.stop()
            self._node.destroy_node()
            raise
        self.host = host
        self.port = self._front.port
        if ctx.backend_name == "sim":
            self._clock_channel = self._channel("/clock", Clock)
        self._refresh_graph(force=True)
        self._timer = self._node.create_timer(TICK_SEC, self._tick)
        ctx.add_on_shutdown(self.stop)

    # --- the URL -----------------------------------------------------------------------------
    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def __repr__(self) -> str:
        state = "stopped" if self._stopped else f"{len(self._topics)} channels"
        return f"<FoxgloveBridge {self.url} {state}>"

    # --- time --------------------------------------------------------------------------------
    def _on_clock(self, msg: Clock) -> None:
        self._last_clock_ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec

    def _ros_clock_ns(self) -> int:
        return self._last_clock_ns if self._last_clock_ns is not None else self.ctx.backend.now_ns()

    # --- channels ----------------------------------------------------------------------------
    def _channel(self, topic: str, msg_type: type):
        ros_type = msg_type._type
        schema = self._fg.Schema(name=ros_type, encoding="ros2msg",
                                 data=self.codec.msgdef(ros_type).encode())
        return self._fg.Channel(topic, schema=schema, message_encoding="cdr", context=self._fg_context)

    def _refresh_graph(self, force: bool = False) -> None:
        """Advertise new topics, drop vanished ones, and publish the connection graph."""
        now = time.monotonic()
        if not force and now < self._next_graph:
            return
        self._next_graph = now + GRAPH_EVERY_SEC
        graph = self.ctx.graph()
        for name, info in graph.topics.items():
            if name in self._topics or not info.types or (name == "/clock" and self._clock_channel):
                continue
            try:
                msg_type = message_type(info.types[0])
                channel = self._channel(name, msg_type)
            except KeyError:
                if info.types[0] not in self._unknown_types:
                    self._unknown_types.add(info.types[0])
                    log.info("foxglove: %s (%s) not served: practica has no message class for it",
                             name, info.types[0])
                continue
            offered = [ep.qos_profile for ep in self.ctx.backend.get_endpoints_info_by_topic(name, "PUBLISHER")]
            qos = subscription_qos(offered, depth=10)
            self._topics[name] = _Topic(name, msg_type, channel,
                                        qos.durability == DurabilityPolicy.TRANSIENT_LOCAL, qos)
        for name in [t for t in self._topics if t not in graph.topics]:
            gone = self._topics.pop(name)
            self._unsubscribe_bus(gone)
            gone.channel.close()
        key = tuple(sorted((t, tuple(i.publishers), tuple(i.subscribers)) for t, i in graph.topics.items()))
        if key != self._graph_key:
            self._graph_key = key
            cg = self._fg.ConnectionGraph()
            for t, info in graph.topics.items():
                if info.publishers:
                    cg.set_published_topic(t, list(info.publishers))
                if info.subscribers:
                    cg.set_subscribed_topic(t, list(info.subscribers))
            self.server.publish_connection_graph(cg)

    # --- bus side ----------------------------------------------------------------------------
    def _subscribe_bus(self, topic: _Topic) -> None:
        codec, channel, clock, monotonic = self.codec, topic.channel, self.clock_ns, time.monotonic
        rate = self.max_rate_hz
        bucket = [float(BURST), monotonic()]  # tokens, when last refilled
        latched, last = topic.latched, [None, b""]

        def forward(msg: Any) -> None:
            if rate:
                now = monotonic()
                tokens = min(float(BURST), bucket[0] + (now - bucket[1]) * rate)
                bucket[1] = now
                if tokens < 1.0:
                    bucket[0] = tokens
                    return  # faster than anyone can watch (a sim far above real time): skipped
                bucket[0] = tokens - 1.0
            if latched:
                # A latched message is kept by reference (the bus hands that object to every late
                # subscriber, so it never changes after publishing): the simulator re-publishing
                # the same MarkerArray 50 times a second is serialised once.
                if msg is not last[0]:
                    last[:] = [msg, codec.serialize(msg)]
                data = last[1]
            else:
                data = codec.serialize(msg)
            channel.log(data, log_time=clock())

        topic.subscription = self._node.create_subscription(topic.msg_type, topic.name, forward, topic.qos)

    def _unsubscribe_bus(self, topic: _Topic) -> None:
        if topic.subscription is not None:
            self._node.destroy_subscription(topic.subscription)
            topic.subscription = None

    def _publisher(self, topic: str, msg_type: type):
        key = (topic, msg_type)
        if key not in self._publishers:
            self._publishers[key] = self._node.create_publisher(msg_type, topic, 10)
        return self._publishers[key]

    # --- the timer: everything clients did, on the spinning thread ------------------------------
    def _tick(self) -> None:
        events = self._events
        for _ in range(len(events)):
            try:
                event = events.popleft()
            except IndexError:
                break
            try:
                getattr(self, "_on_" + event[0])(*event[1:])
            except Exception as exc:  # noqa: BLE001 - one bad request must not stop the bridge
                log.warning("foxglove: %s from client %s failed: %s", event[0], event[1], exc)
        now = time.monotonic()
        if now >= self._next_time:
            self._next_time = now + TIME_EVERY_SEC
            stamp = self.clock_ns()
            self.server.broadcast_time(stamp)
            if self._clock_channel is not None and self._clock_channel.has_sinks():
                self._clock_channel.log(self.codec.serialize(Clock(clock=TimeMsg.from_nanoseconds(stamp))),
                                        log_time=stamp)
        self._refresh_graph()

    def _on_subscribe(self, client: int, topic: str) -> None:
        t = self._topics.get(topic)
        if t is None:
            return
        t.clients.add(client)
        if t.latched and t.subscription is not None:
            self._unsubscribe_bus(t)  # a new subscription is handed the latched messages again
        if t.subscription is None:
            self._subscribe_bus(t)

    def _on_unsubscribe(self, client: int, topic: str) -> None:
        t = self._topics.get(topic)
        if t is None:
            return
        t.clients.discard(client)
        if not t.clients:
            self._unsubscribe_bus(t)

    def _on_advertise(self, client: int, channel: int, topic: str, encoding: str, schema_name: str) -> None:
        if encoding != "cdr":
            log.warning("foxglove: client %s advertised %s in %r: only cdr is accepted; ignored",
                        client, topic, encoding)
            return
        try:
            msg_type = message_type(schema_name)
        except KeyError:
            log.warning("foxglove: client %s advertised %s as %r, a type practica does not know; ignored",
                        client, topic, schema_name)
            return
        self._client_channels[(client, channel)] = _ClientChannel(topic, msg_type, self._publisher(topic, msg_type))

    def _on_unadvertise(self, client: int, channel: int) -> None:
        self._client_channels.pop((client, channel), None)

    def _on_data(self, client: int, channel: int, data: bytes) -> None:
        ch = self._client_channels.get((client, channel))
        if ch is None:
            log.warning("foxglove: client %s sent data on channel %s, which it never advertised "
                        "(or advertised with a type or encoding that was refused); dropped", client, channel)
            return
        try:
            msg = self.codec.deserialize(data, ch.msg_type)
        except CdrDecodeError as exc:
            ch.rejected += 1
            if ch.rejected == 1:  # one line per client channel, not one per message
                log.warning("foxglove: client %s on %s: %s; dropped (further bad messages on this "
                            "channel are dropped silently)", client, ch.topic, exc)
            return
        ch.publisher.publish(msg)

    # --- lifetime ----------------------------------------------------------------------------
    def stop(self) -> None:
        """Close the server and the node (idempotent)."""
        with self._lock:
            if self._stopped:
                return
            self._stopped = True
        try:
            self._front.stop()
            self.server.stop()
        finally:
            if self.ctx.ok():
                self._node.destroy_node()

    def __enter__(self) -> FoxgloveBridge:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.stop()

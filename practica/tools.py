"""The ``ros2 topic ...`` / ``ros2 node ...`` command-line tools as Python functions.

The lab asks students to explore a running system with ``ros2 topic list``, ``ros2 node info
/mvsim``, ``ros2 topic echo`` and ``ros2 topic hz``. These functions do the same through the
practica API, so they work unchanged on the built-in simulator, on ROS 2 and on ROS 1, and they
return data (for asserts and checkers) whose ``str()`` looks like what the real tool prints.

Every call is time-bounded twice: by ``timeout`` seconds of the context's clock (simulated
seconds on ``sim``, so a measurement over 2 s of simulation takes a fraction of that on a fast
machine) and by a wall-clock guard, so a cell never hangs when nothing is publishing.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from itertools import count
from typing import Any

import numpy as np

from practica.msgs import Message, message_type
from practica.node.context import Context
from practica.node.graph import NodeInfo, TopicInfo
from practica.node.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

#: Topics every ROS 2 node creates by itself; hidden from listings unless asked for.
INFRASTRUCTURE_TOPICS = frozenset({"/parameter_events", "/rosout", "/rosout_agg"})

_ids = count()


def _abs(name: str) -> str:
    return name if name.startswith("/") else "/" + name


class TopicList(list):
    """``[(topic, [types...]), ...]`` sorted by name; ``str()`` is ``ros2 topic list -t``."""

    def names(self) -> list[str]:
        return [t for t, _ in self]

    def types(self) -> dict[str, list[str]]:
        return {t: list(ts) for t, ts in self}

    def __str__(self) -> str:
        return "\n".join(f"{t} [{', '.join(ts)}]" for t, ts in self)


def topic_list(ctx: Context, *, include_infrastructure: bool = False) -> TopicList:
    """Every topic in the graph with its type(s): ``ros2 topic list -t``.

    ``/parameter_events`` and ``/rosout`` (created by every ROS 2 node, not by the lab's
    programs) are left out unless ``include_infrastructure``.
    """
    graph = ctx.graph()
    rows = [
        (name, list(info.types))
        for name, info in sorted(graph.topics.items())
        if include_infrastructure or name not in INFRASTRUCTURE_TOPICS
    ]
    return TopicList(rows)


def node_list(ctx: Context) -> list[str]:
    """Fully qualified names of the visible nodes: ``ros2 node list``."""
    return sorted(ctx.graph().nodes)


def node_info(ctx: Context, node: str) -> NodeInfo:
    """What one node publishes and subscribes: ``ros2 node info NODE``.

    ``print(node_info(ctx, "/mvsim").describe())`` prints the lab's listing.
    """
    return ctx.graph().node(node)


def topic_info(ctx: Context, topic: str) -> TopicInfo:
    """Type, publishers and subscribers of one topic: ``ros2 topic info -v TOPIC``."""
    return ctx.graph().topic(topic)


def _wait_for_graph(ctx: Context, missing_in, timeout: float, hint: str):
    """Poll the graph (wall time) until ``missing_in(graph)`` lists nothing; else TimeoutError."""
    deadline = time.monotonic() + timeout
    while True:
        graph = ctx.graph()
        missing = missing_in(graph)
        if not missing:
            return graph
        if ctx.backend_name == "sim":  # in-process: the graph is complete, waiting cannot help
            raise TimeoutError(f"no {', '.join(missing)} in this context" + (f": {hint}" if hint else ""))
        if time.monotonic() >= deadline:
            raise TimeoutError(f"no {', '.join(missing)} after {timeout:g} s" + (f": {hint}" if hint else ""))
        time.sleep(0.05)


def wait_for_node(ctx: Context, node: str, *, publishes: tuple[str, ...] | list[str] = (),
                  subscribes: tuple[str, ...] | list[str] = (), timeout: float = 10.0,
                  hint: str = "") -> NodeInfo:
    """Wait until ``node`` is in the graph with the given endpoints; return its ``NodeInfo``.

    On ROS 2 a node appears a moment after its process starts (discovery), and its topics a
    moment after that: a program that needs ``/mvsim`` waits for it rather than sleeping a fixed
    time. Polls the graph in wall-clock time, at most ``timeout`` seconds.

    :raises TimeoutError: naming what is still missing, followed by ``hint`` (how to start it).
    """
    name = _abs(node)
    pubs, subs = sorted({_abs(t) for t in publishes}), sorted({_abs(t) for t in subscribes})

    def missing_in(graph) -> list[str]:
        info = graph.nodes.get(name)
        if info is None:
            return [name]
        return ([f"{name} publishing {t}" for t in pubs if t not in info.publishers]
                + [f"{name} subscribed to {t}" for t in subs if t not in info.subscribers])

    return _wait_for_graph(ctx, missing_in, timeout, hint).nodes[name]


def wait_for_simulator(ctx: Context, world: str = "demo_1robot", *, timeout: float = 10.0) -> NodeInfo:
    """Wait for MVSim (or ``practica sim WORLD --ros2|--ros1``): node ``/mvsim`` subscribed to a
    vehicle's ``cmd_vel`` and publishing its ``odom`` and ``base_pose_ground_truth`` (prefixed
    by the vehicle's name in worlds with several). ``world`` only goes into the message.

    On ``sim`` the simulator runs in this process (``connect("sim", world=...)``): it is there
    or it is not, no waiting.

    :raises TimeoutError: e.g. "no /mvsim after 10 s: start `practica sim demo_1robot --ros2`
        or MVSim (`ros2 launch mvsim demo_1robot.launch.py`)".
    """
    backend = ctx.backend_name
    if backend == "ros2":
        hint = f"start `practica sim {world} --ros2` or MVSim (`ros2 launch mvsim {world}.launch.py`)"
    elif backend == "ros1":
        hint = (f"start `practica sim {world} --ros1 --start-master` or MVSim "
                f"(`roslaunch mvsim {world}.launch`)")
    else:
        hint = f"practica.connect('sim', world={world!r}) runs the built-in simulator"

    def missing_in(graph) -> list[str]:
        info = graph.nodes.get("/mvsim")
        if info is None:
            return ["/mvsim"]
        wanted = [("subscribed to", info.subscribers, "cmd_vel"), ("publishing", info.publishers, "odom"),
                  ("publishing", info.publishers, "base_pose_ground_truth")]
        return [f"/mvsim {what} {leaf}" for what, table, leaf in wanted
                if not any(t.rsplit("/", 1)[-1] == leaf for t in table)]

    return _wait_for_graph(ctx, missing_in, timeout, hint).nodes["/mvsim"]


# --- echo -------------------------------------------------------------------------------------
def _matching_qos(ctx: Context, topic: str, depth: int) -> QoSProfile:
    """A subscription QoS every publisher of ``topic`` is compatible with (what ros2cli does):
    best-effort if any publisher is best-effort, transient-local only if all are (so latched
    topics such as ``/simul_map`` deliver their last message to a late subscriber)."""
    probe = ctx.create_node(f"_practica_qos_probe_{next(_ids)}")
    try:
        infos = probe.get_publishers_info_by_topic(topic)
    finally:
        probe.destroy_node()
    profiles = [i.qos_profile for i in infos if i.qos_profile is not None]
    reliability = ReliabilityPolicy.RELIABLE
    durability = DurabilityPolicy.VOLATILE
    if profiles:
        if any(p.reliability == ReliabilityPolicy.BEST_EFFORT for p in profiles):
            reliability = ReliabilityPolicy.BEST_EFFORT
        if all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles):
            durability = DurabilityPolicy.TRANSIENT_LOCAL
    return QoSProfile(depth=max(depth, 1), reliability=reliability, durability=durability)


def _resolve_type(ctx: Context, topic: str, msg_type: type | str | None, wall_timeout: float = 0.0) -> type:
    """The topic's message class: ``msg_type``, else its type in the graph, waiting up to
    ``wall_timeout`` s for the topic to be discovered (on ROS 2 a topic appears a moment after
    its publisher's node does)."""
    if isinstance(msg_type, type):
        return msg_type
    if isinstance(msg_type, str):
        return message_type(msg_type)
    deadline = time.monotonic() + wall_timeout
    while True:
        graph = ctx.graph()
        info = graph.topics.get(topic)
        if (info is not None and info.types) or ctx.backend_name == "sim" or time.monotonic() >= deadline:
            break
        time.sleep(0.05)
    if info is None or not info.types:
        raise LookupError(
            f"topic {topic} is not in the graph (yet), so its type is unknown. Topics now: "
            f"{', '.join(sorted(graph.topics)) or 'none'}. Is the simulator (or MVSim) running? "
            f"Or pass msg_type=... explicitly."
        )
    if len(info.types) > 1:
        raise LookupError(f"topic {topic} has several types {info.types}; pass msg_type=...")
    return message_type(info.types[0])


def _wait(ctx: Context, done, timeout: float, wall_timeout: float) -> None:
    """Spin (or, when a background spinner runs, watch) until ``done()`` or a time bound."""
    wall_deadline = time.monotonic() + wall_timeout
    ctx.spin_until(lambda: done() or time.monotonic() > wall_deadline, timeout)


def topic_echo(ctx: Context, topic: str, count: int = 1, *, timeout: float = 5.0,
               msg_type: type | str | None = None, wall_timeout: float | None = None) -> list[Message]:
    """The next ``count`` messages on ``topic``: ``ros2 topic echo TOPIC --once`` (count=1).

    Waits at most ``timeout`` seconds of the context's clock (simulated seconds on ``sim``) and
    at most ``wall_timeout`` wall seconds (default ``max(2 * timeout, 10)``). Returns what
    arrived (possibly fewer than ``count``); raises ``TimeoutError`` when nothing did, with the
    topic's publishers in the message so the cause is easy to find.
    """
    topic = _abs(topic)
    cls = _resolve_type(ctx, topic, msg_type, min(timeout, 10.0))
    qos = _matching_qos(ctx, topic, count)
    received: list[Message] = []
    lock = threading.Lock()

    def on_msg(msg: Message) -> None:
        with lock:
            if len(received) < count:
                received.append(msg)

    node = ctx.create_node(f"_practica_echo_{next(_ids)}")
    try:
        node.create_subscription(cls, topic, on_msg, qos)
        _wait(ctx, lambda: len(received) >= count, timeout,
              wall_timeout if wall_timeout is not None else max(2.0 * timeout, 10.0))
    finally:
        node.destroy_node()
    if not received:
        pubs = ctx.graph().topics.get(topic)
        who = ", ".join(pubs.publishers) if pubs and pubs.publishers else "no publisher"
        raise TimeoutError(f"no message on {topic} within {timeout:g} s ({who}). On the simulator, "
                           f"is the world loaded (connect(..., world=...))?")
    return received


def format_message(msg: Any, *, max_items: int = 8, indent: int = 0) -> str:
    """A message as ``ros2 topic echo`` prints it (YAML-like), long arrays shortened."""
    pad = "  " * indent
    d = msg.to_dict() if isinstance(msg, Message) else msg
    lines: list[str] = []
    for key, value in d.items():
        if isinstance(value, dict):
            lines.append(f"{pad}{key}:")
            lines.append(format_message(value, max_items=max_items, indent=indent + 1))
        elif isinstance(value, list) and value and isinstance(value[0], dict):
            lines.append(f"{pad}{key}:")
            for item in value[:max_items]:
                sub = format_message(item, max_items=max_items, indent=indent + 2).lstrip()
                lines.append(f"{pad}- {sub}")
            if len(value) > max_items:
                lines.append(f"{pad}- '... ({len(value) - max_items} more)'")
        elif isinstance(value, list):
            shown = ", ".join(_fmt(v) for v in value[:max_items])
            more = f", '... ({len(value)} values)'" if len(value) > max_items else ""
            lines.append(f"{pad}{key}: [{shown}{more}]")
        else:
            lines.append(f"{pad}{key}: {_fmt(value)}")
    return "\n".join(lines)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        text = f"{v:.6g}"
        return text if any(c in text for c in ".en") else text + ".0"
    if isinstance(v, str):
        return f"'{v}'"
    return str(v)


# --- hz ---------------------------------------------------------------------------------------
@dataclass(slots=True)
class HzResult:
    """What ``ros2 topic hz`` prints: the average rate and the spread of the periods."""

    topic: str
    count: int
    duration: float  # seconds of the context's clock measured over
    rate: float  # Hz (0 when fewer than two messages arrived)
    min_period: float = math.nan
    max_period: float = math.nan
    std_period: float = math.nan
    stamps: list[float] = field(default_factory=list, repr=False)

    def __str__(self) -> str:
        if self.count < 2:
            return f"{self.topic}: {self.count} message(s) in {self.duration:.2f} s, no rate"
        return (f"{self.topic}: average rate: {self.rate:.3f}\n"
                f"\tmin: {self.min_period:.3f}s max: {self.max_period:.3f}s "
                f"std dev: {self.std_period:.5f}s window: {self.count}")


def topic_hz(ctx: Context, topic: str, *, duration: float = 2.0, window: int = 10_000,
             msg_type: type | str | None = None, wall_timeout: float | None = None) -> HzResult:
    """Measure the publishing rate of ``topic`` over ``duration`` seconds: ``ros2 topic hz``.

    Receive times come from the context's clock (simulated time on ``sim``, which is what the
    rate means there: a 20 Hz laser is 20 Hz of simulated time however fast the CPU runs it).
    Only the last ``window`` periods are kept, as ``ros2 topic hz --window`` does.
    """
    topic = _abs(topic)
    cls = _resolve_type(ctx, topic, msg_type, min(duration, 10.0))
    qos = _matching_qos(ctx, topic, 10)
    qos = QoSProfile(depth=qos.depth, reliability=qos.reliability)  # never count latched replays
    stamps: list[float] = []
    lock = threading.Lock()

    def on_msg(_msg: Message) -> None:
        with lock:
            stamps.append(ctx.now())
            if len(stamps) > window + 1:
                del stamps[0]

    node = ctx.create_node(f"_practica_hz_{next(_ids)}")
    t0 = ctx.now()
    try:
        node.create_subscription(cls, topic, on_msg, qos)
        _wait(ctx, lambda: False, duration,
              wall_timeout if wall_timeout is not None else max(3.0 * duration, 10.0))
    finally:
        node.destroy_node()
    elapsed = ctx.now() - t0
    with lock:
        s = np.asarray(stamps, dtype=float)
    if s.size < 2:
        return HzResult(topic, int(s.size), elapsed, 0.0, stamps=s.tolist())
    periods = np.diff(s)
    mean = float(periods.mean())
    return HzResult(topic, int(s.size), elapsed, 1.0 / mean if mean > 0 else math.inf,
                    float(periods.min()), float(periods.max()), float(periods.std()), s.tolist())


__all__ = ["INFRASTRUCTURE_TOPICS", "HzResult", "TopicList", "format_message", "node_info", "node_list",
           "topic_echo", "topic_hz", "topic_info", "topic_list", "wait_for_node", "wait_for_simulator"]

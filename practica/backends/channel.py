"""The ``channel`` backend: a node whose world lives in another process, reached in lockstep.

Why: the grader must never run a student's node in its own process (the node could patch the
checks), yet the node has to see exactly what a ROS node sees. So the node runs in a sandboxed
child on this backend, and the simulator, its clock, collisions and metrics stay in the grader
(:class:`practica.grading.sandbox.bridge.NodeBridge`). The two talk over one socket, in the frames of
:mod:`practica.backends.wire` (the one module both sides share):

- the grader sends ``{"op": "step", "id": ID, "t": NS, "topics": [[topic, type], ...]}`` with the
  messages its subscriptions receive as binary records (:func:`~practica.backends.wire.encode_record`):
  the time up to which the child may run and what arrived until then;
- the child runs its callbacks and timers up to ``t`` (simulated time: it never runs ahead of
  the grader) and answers ``{"op": "done", "id": ID, "t": NS, "msgs": [...], "next_due": NS,
  ...}``: what its publishers sent and when its next timer is due (the grader may skip idle
  steps), plus what changed since its last answer: ``subs`` and ``pubs``, the topics it
  subscribes to and publishes (so the grader forwards only those), ``logs``, its WARN/ERROR log
  lines, and ``state``, the controller's public state. What did not change is left out.

Every answer echoes the id of the request it answers (a fresh random one per request), so frames a
child queued before it was asked are refused. The child answers in JSON only (never pickle, never
binary: the grader decodes nothing but plain data, and :func:`~practica.backends.wire.decode_msg` with ``strict=True``
rebuilds only known message types with finite numbers of the right kinds and bounded sizes).
Time is simulated and every step is driven by the grader, so a run is deterministic.

The child side is :class:`ChannelBackend`, an :class:`~practica.backends.inprocess.InProcessBackend`
(the same executor, so callbacks and timers behave exactly as on ``sim``) that, whenever its next
event lies beyond the time the grader granted, reports and waits for the next step.
"""

from __future__ import annotations

import logging
import socket
from collections.abc import Callable
from typing import Any

from practica.backends.inprocess import InProcessBackend, _Publisher
from practica.backends.wire import (
    MAX_STEP_ENTRIES,
    MAX_STEP_MSGS,
    OP_DONE,
    OP_STEP,
    ChannelError,
    decode_records,
    encode_msg,
    recv_frame,
    send_frame,
)
from practica.msgs import REGISTRY
from practica.node.qos import QoSProfile


class ChannelClosed(BaseException):
    """Raised in the child when the grader ends the run (a BaseException: a student's
    ``except Exception`` must not swallow the end of the run)."""


# ----------------------------------------------------------------------------------- child side
class _LogTap(logging.Handler):
    """Keeps the node loggers' WARN/ERROR lines to report them to the grader with each step."""

    def __init__(self) -> None:
        super().__init__(level=logging.WARNING)
        self.lines: list[list[Any]] = []

    def emit(self, record: logging.LogRecord) -> None:
        if len(self.lines) < MAX_STEP_ENTRIES:
            try:
                text = record.getMessage()[:500]
            except Exception:  # noqa: BLE001 - a broken format string is still a line
                text = str(record.msg)[:500]
            self.lines.append([record.levelno, getattr(record, "ros_node", record.name)[:200], text])


class _Peer:
    """Stands for the grader's side in the child's graph (its messages come from ``/mvsim``)."""

    def get_name(self) -> str:
        return "mvsim"

    def get_namespace(self) -> str:
        return "/"

    def get_fully_qualified_name(self) -> str:
        return "/mvsim"


class _TappedPublisher(_Publisher):
    """A local publisher that also queues each message (as plain data) for the grader."""

    __slots__ = ("outbox",)

    def publish(self, msg: Any) -> None:
        super().publish(msg)
        if len(self.outbox) < MAX_STEP_MSGS:
            self.outbox.append([self.topic.name, self.msg_type.ros2_type(), encode_msg(msg)])


class ChannelBackend(InProcessBackend):
    """The child's executor: :class:`InProcessBackend`, paced by the grader's steps.

    Messages the student's node publishes are delivered locally as on ``sim`` and all of them are
    reported to the grader, which keeps only the topics it expects (``cmd_vel``). ``state_of`` (set by the child's runner)
    returns the controller's public state to report with each step.
    """

    name = "channel"

    def __init__(self, sock: socket.socket, *, reply_id: Any = None):
        super().__init__()
        self._sock = sock
        #: the id of the grader's latest step (echoed in the answer; see grading.sandbox.process.Child)
        self.reply_id = reply_id
        self._granted_ns = 0
        self._outbox: list[list[Any]] = []  # shared with every tapped publisher, cleared in place
        self._inject: dict[tuple[str, str], Any] = {}
        self._pubs: dict[str, str] = {}
        self._subs: dict[str, str] = {}
        self._peer = _Peer()
        self._closed = False
        #: what the last answer said (only changes are sent again)
        self._sent_graph = -1
        self._sent_state: Any = None
        self.state_of: Callable[[], dict[str, Any]] = dict
        self._log_tap = _LogTap()
        logging.getLogger("practica.node").addHandler(self._log_tap)

    # --- entities: remember what the node talks on -----------------------------------------
    def create_publisher(self, node, msg_type, topic, qos):
        with self._lock:
            pub = _TappedPublisher(self, node, msg_type, self._topic(topic), qos)
            pub.outbox = self._outbox
            pub.topic.publishers.append(pub)
            pub.topic.rewire()
            self._pubs[topic] = msg_type.ros2_type()
            return pub

    def create_subscription(self, node, msg_type, topic, callback, qos):
        sub = super().create_subscription(node, msg_type, topic, callback, qos)
        self._subs[topic] = msg_type.ros2_type()
        return sub

    def _endpoints(self) -> tuple[list[list[str]], list[list[str]]]:
        with self._lock:
            subs = sorted([t, ty] for t, ty in self._subs.items()
                          if any(not s.destroyed for s in self._topics[t].subscriptions))
            pubs = sorted([t, ty] for t, ty in self._pubs.items())
        return subs, pubs

    # --- lockstep ------------------------------------------------------------------------------
    def _deliver(self, topics: list[Any], records: bytes) -> None:
        """Publish the grader's messages on the local bus (a hidden publisher per topic)."""
        for topic, type_name, msg in decode_records(records, topics):
            pub = self._inject.get((topic, type_name))
            if pub is None:
                # the most permissive QoS: reaches reliable, best-effort and transient-local readers
                qos = QoSProfile(depth=10)
                pub = self._inject[(topic, type_name)] = InProcessBackend.create_publisher(
                    self, self._peer, REGISTRY[type_name], topic, qos)
            pub.publish(msg)

    def _report(self) -> dict[str, Any]:
        """The answer to the latest step: what the node published, when its next timer is due,
        and what changed since the last answer (its endpoints, log lines, state)."""
        nxt = self._next_timer()
        report: dict[str, Any] = {"op": OP_DONE, "id": self.reply_id, "t": self._now_ns, "msgs": list(self._outbox),
                                  "next_due": nxt.due_ns if nxt is not None else None}
        if self._graph_version != self._sent_graph:
            self._sent_graph = self._graph_version
            report["subs"], report["pubs"] = self._endpoints()
        if self._log_tap.lines:
            report["logs"] = self._log_tap.lines
        try:
            state = self.state_of()
        except Exception as exc:  # noqa: BLE001 - a controller property that raises
            state = {"_error": f"{type(exc).__name__}: {exc}"[:300]}
        if state != self._sent_state or self._sent_state is None:
            self._sent_state = state
            report["state"] = state
        return report

    def _sync(self) -> None:
        """Report everything up to the granted time and wait for the next step."""
        if self._closed:
            raise ChannelClosed()
        report = self._report()
        self._outbox.clear()
        self._log_tap.lines = []
        try:
            send_frame(self._sock, report)
            step, records = recv_frame(self._sock, records=True)
        except ChannelError:
            self._closed = True
            raise ChannelClosed() from None
        if not isinstance(step, dict) or step.get("op") != OP_STEP:
            self._closed = True
            raise ChannelClosed()
        self.reply_id = step.get("id")
        self._granted_ns = max(self._granted_ns, int(step["t"]))
        self._deliver(step.get("topics") or [], records)

    def _step(self, deadline_ns: int | None) -> bool | None:
        with self._lock:
            if self._ready:
                return super()._step(deadline_ns)
            timer = self._next_timer()
            due = timer.due_ns if timer is not None else None
            want = min(x for x in (due, deadline_ns, 2**62) if x is not None)
            if want <= self._granted_ns:
                return super()._step(deadline_ns)
            self._now_ns = max(self._now_ns, self._granted_ns)
        self._sync()
        return True

    def start_background(self, **options: Any) -> None:
        raise RuntimeError("a node graded over the channel spins in its own thread: use ctx.spin(), "
                           "not ctx.start()")

    def shutdown(self) -> None:
        super().shutdown()


__all__ = ["ChannelBackend", "ChannelClosed"]

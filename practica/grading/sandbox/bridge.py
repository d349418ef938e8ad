"""The student's node run in lockstep: the grader's side of the channel to a node in a sandboxed child.

:meth:`.remote.RemoteModule.create_controller` and ``start_main`` start the student's node in a
fresh child and return a :class:`RemoteController` over a :class:`NodeBridge`: the grader's
simulator steps it every ``STEP_S`` simulated seconds, forwards its topics both ways, and reads
back exactly the state its :class:`~practica.course.registry.NodeSpec` names, validated here
(:func:`validated_state`). Clock, collisions, metrics and points never leave the grader.
"""

from __future__ import annotations

import logging
import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from practica.backends.wire import (
    MAX_STEP_ENTRIES,
    MAX_STEP_MSGS,
    MAX_SUBSCRIPTIONS,
    OP_DONE,
    OP_ENDED,
    OP_ERROR,
    OP_NODE,
    OP_STEP,
    ChannelError,
    decode_msg,
    encode_record,
)
from practica.msgs import REGISTRY
from practica.node.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from .process import error_text, printable
from .remote import (
    MAX_BATCH_NS,
    STARTUP_BUDGET_S,
    STEP_S,
    StudentCodeError,
    _first_opaque,
    decode_value,
    encode_arg,
)

if TYPE_CHECKING:
    from .remote import RemoteModule


def _is_cmd_topic(topic: str, cmd_topic: str | None) -> bool:
    base = topic.strip("/")
    return base == cmd_topic.strip("/") if cmd_topic else base.rsplit("/", 1)[-1] == "cmd_vel"


class NodeBridge:
    """The grader's side of the lockstep channel to a student's node in a sandboxed child.

    Every ``STEP_S`` simulated seconds (a timer in the grader's context) it sends the child the
    time and the messages the child's subscriptions received, and waits at most ``step_timeout``
    wall seconds for the child's answer; only ``Twist`` messages on the command topic are
    published back into the grader's simulator, validated (finite numbers). ``failure`` says,
    in a student's words, why the node stopped (exception, no answer in time, exit).
    """

    OUTPUT_TYPE = "geometry_msgs/msg/Twist"

    def __init__(self, module: RemoteModule, node: Any, mode: str, kwargs: dict[str, Any]):
        self.node, self.mode = node, mode
        #: the node's public attributes the grader asked for, and the kind each is validated as
        self.state_kinds = dict(module.node.state)
        self.module = module
        slow = module.too_slow()
        if slow:
            raise StudentCodeError(slow, "Timeout")
        self.cmd_topic = kwargs.get("cmd_topic", "cmd_vel") if mode == "controller" else None
        self.step_timeout, self.run_timeout = module.step_timeout, module.run_timeout
        self.failure: str | None = None
        self.not_implemented: str | None = None
        self.ended: str | None = None
        self.state: dict[str, Any] = {}
        #: the last (v, omega) the node actually published into the simulator (what metrics use)
        self.commanded: tuple[float, float] | None = None
        self.rejected: list[str] = []
        self.wall = 0.0
        #: the messages for the child's next step, as binary records (:func:`~practica.backends.wire.encode_record`)
        self._inbound: list[bytes] = []
        #: [topic, type] of every mirrored topic, in the order mirrored: the steps' topic table
        self._topics: list[list[str]] = []
        self._subs: dict[str, Any] = {}
        self._pubs: dict[str, Any] = {}
        self._next_due: int | None = None
        self._granted = 0
        self._log = logging.getLogger("practica.node")
        self.child, _ = module.spawn()
        self.isolation = self.child.isolation
        self._timer = None
        try:
            self.child.send({"op": OP_NODE, "mode": mode, "node_name": node.get_name(),
                             "factory": module.node.factory, "state": sorted(self.state_kinds),
                             "kwargs": {k: encode_arg(v) for k, v in kwargs.items()}})
            self._handle(self._receive(STARTUP_BUDGET_S, startup=True))
        except BaseException:
            self.close()
            raise
        if self.failure is not None:
            self.close()
            if self.not_implemented is not None:
                raise NotImplementedError(self.not_implemented)
            raise StudentCodeError(self.failure, self._failure_type)
        self._granted = self.node.context.backend.now_ns()
        self._timer = node.create_timer(STEP_S, self._tick)

    # --- receiving ------------------------------------------------------------------------------
    def _receive(self, timeout: float, startup: bool = False) -> Any:
        t0 = time.monotonic()
        try:
            return self.child.recv(timeout)
        except ChannelError:
            time.sleep(0.05)
            why = self.child.exit_reason()
            t = self.node.context.backend.now_ns() * 1e-9
            if not why:
                why = (f"your node did not finish {'starting' if startup else 'its callbacks'} within "
                       f"{timeout:g} s of wall time (at t = {t:.2f} s of simulated time): an endless loop or a "
                       "blocking call (time.sleep, input, a busy wait) in a callback? It was stopped")
            self._fail(why, "Timeout")
            return None
        finally:
            self.wall += time.monotonic() - t0

    def _fail(self, text: str, typ: str = "Exception") -> None:
        if self.failure is None:
            self.failure, self._failure_type = text, typ
        if self._timer is not None:
            self._timer.cancel()
        self.child.close()

    def _handle(self, reply: Any) -> None:
        if reply is None:
            return
        if not isinstance(reply, dict):
            self._fail("your node's process sent something that is not a step answer", "ProtocolError")
            return
        op = reply.get("op")
        if op == OP_ERROR:
            err = reply.get("error") if isinstance(reply.get("error"), dict) else {}
            nie = err.get("not_implemented")
            if isinstance(nie, str):
                self.not_implemented = nie[:300] or "not implemented yet"
            self._fail(error_text(err), str(err.get("type"))[:100])
            return
        if op == OP_ENDED:
            # the node returned on its own (main() after its own spin_until): not a failure; it
            # just publishes nothing more, as a ROS node that exited (the run judges where it is)
            why = reply.get("why") if isinstance(reply.get("why"), str) else "it ended"
            self.ended = printable(why[:200])
            if self._timer is not None:
                self._timer.cancel()
            self.child.close()
            return
        if op != OP_DONE:
            self._fail("your node's process broke the step protocol", "ProtocolError")
            return
        try:
            self._take(reply)
        except (ChannelError, TypeError, ValueError, KeyError, ArithmeticError) as exc:  # int(inf), float(10**400)
            self._fail(f"your node's process sent malformed data ({str(exc)[:200]})", "ProtocolError")

    def _take(self, reply: dict[str, Any]) -> None:
        nd = reply.get("next_due")
        self._next_due = int(nd) if isinstance(nd, int) and not isinstance(nd, bool) else None
        for entry in (reply.get("subs") or [])[:MAX_STEP_ENTRIES]:
            topic, type_name = str(entry[0])[:200], str(entry[1])[:200]
            if topic not in self._subs and type_name in REGISTRY and len(self._subs) < MAX_SUBSCRIPTIONS:
                self._mirror(topic, type_name)
        for entry in (reply.get("pubs") or [])[:MAX_STEP_ENTRIES]:
            topic, type_name = str(entry[0])[:200], str(entry[1])[:200]
            if topic not in self._pubs and type_name == self.OUTPUT_TYPE and _is_cmd_topic(topic, self.cmd_topic):
                self._pubs[topic] = self.node.create_publisher(REGISTRY[type_name], topic, 10)
        msgs = reply.get("msgs") or []
        if not isinstance(msgs, list) or len(msgs) > MAX_STEP_MSGS:
            raise ChannelError("too many messages in one step")
        for entry in msgs:
            topic, type_name, fields = entry
            pub = self._pubs.get(topic)
            if pub is None or type_name != self.OUTPUT_TYPE:
                continue  # the node may publish anything locally; only its commands reach the simulator
            try:
                msg = decode_msg(type_name, fields, strict=True, where=topic)
            except ChannelError as exc:
                if len(self.rejected) < 20:
                    self.rejected.append(str(exc))
                continue
            pub.publish(msg)
            self.commanded = (float(msg.linear.x), float(msg.angular.z))
        for line in (reply.get("logs") or [])[:MAX_STEP_ENTRIES]:
            level, name, text = int(line[0]), printable(str(line[1])[:200]), printable(str(line[2])[:500])
            self._log.getChild("student").log(max(logging.DEBUG, min(level, logging.CRITICAL)), "%s", text,
                                             extra={"ros_node": name, "ros_time": self.node.context.now()})
        state = reply.get("state")
        if isinstance(state, dict):
            self.state = validated_state(state, self.state_kinds)

    def _mirror(self, topic: str, type_name: str) -> None:
        """Forward what the grader's graph carries on ``topic`` to the child (latched topics too)."""
        backend = self.node.context.backend
        latched = any(ep.qos_profile is not None and ep.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                      for ep in backend.get_endpoints_info_by_topic(topic, "PUBLISHER"))
        qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
        inbound = self._inbound
        index = len(self._topics)  # its entry in the steps' topic table: each record names it by index
        self._topics.append([topic, type_name])

        def forward(msg: Any) -> None:
            if len(inbound) < 5000:
                inbound.append(encode_record(index, msg))

        self._subs[topic] = self.node.create_subscription(REGISTRY[type_name], topic, forward, qos)

    # --- lockstep --------------------------------------------------------------------------------
    def _tick(self) -> None:
        if self.failure is not None or self.ended is not None:
            return
        now = self.node.context.backend.now_ns()
        due = self._next_due
        if due is not None and now < due and now - self._granted < MAX_BATCH_NS and len(self._inbound) < 500:
            # nothing the child could act on before its next timer: its messages wait for that step
            # (delivered in order, just before the timer fires), which saves most round trips
            return
        if self.module.wall_used + self.wall > self.module.total_timeout:
            self._fail(self.module.too_slow_message(), "Timeout")
            return
        if self.wall > self.run_timeout:
            self._fail(f"your node used more than {self.run_timeout:g} s of wall time for this run (far too slow "
                       "per step); it was stopped", "Timeout")
            return
        records = b"".join(self._inbound)
        self._inbound.clear()
        self._granted = now
        try:
            self.child.send({"op": OP_STEP, "t": now, "topics": self._topics}, records)
        except ChannelError:
            self._fail(self.child.exit_reason() or "your node's process went away", "Exit")
            return
        self._handle(self._receive(self.step_timeout))

    def close(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
        self.child.close()
        self.module.wall_used += self.wall  # once: the run's wall time joins the submission's total
        self.wall = 0.0


def _number(v: Any) -> float | None:
    if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v)):
        return float(v)
    return None


def _numbers(v: Any, n_max: int = 8) -> tuple[float, ...] | None:
    """A short sequence of finite numbers (a list, tuple or array from the child) as a tuple."""
    if isinstance(v, np.ndarray):
        v = v.ravel().tolist()
    if not isinstance(v, (list, tuple)) or len(v) > n_max:
        return None
    out = tuple(_number(x) for x in v)
    return None if any(x is None for x in out) else out  # type: ignore[return-value]


def _pair(v: Any) -> tuple[float, float] | None:
    nums = _numbers(v, n_max=1_000)
    return (nums[0], nums[1]) if nums is not None and len(nums) >= 2 else None


def _vectors(v: Any) -> dict[str, tuple[float, ...]] | None:
    if not isinstance(v, dict):
        return None
    out = {}
    for k, x in list(v.items())[:32]:
        nums = _numbers(x)
        if nums is not None:
            out[str(k)[:100]] = nums
    return out


def _bool(v: Any) -> bool | None:
    return v if isinstance(v, bool) else None


def _data(v: Any) -> Any:
    return None if _first_opaque(v) is not None else v


#: how a declared state attribute is validated (NodeSpec.state kinds); anything else is None
STATE_KINDS: dict[str, Any] = {"pair": _pair, "number": _number, "bool": _bool, "vectors": _vectors, "data": _data}


def validated_state(state: dict[str, Any], kinds: dict[str, str]) -> dict[str, Any]:
    """The declared attributes of a step's ``state``, each as its kind or None (never a value the
    grader did not ask for, nor one of another shape). A value that is not even plain data (an
    integer beyond 64 bits, a malformed array: what the child never sends) is a forged answer:
    :class:`ChannelError`, and the node's run ends as "malformed data"."""
    out: dict[str, Any] = {}
    for name, kind in kinds.items():
        value = decode_value(state.get(name))
        out[name] = None if value is None else STATE_KINDS.get(kind, _data)(value)
    return out


class RemoteController:
    """What the checks and views read from a student's controller running in a child: the
    attributes the assignment's NodeSpec declares (``ctrl.goal``...), validated, and
    ``last_cmd``."""

    def __init__(self, bridge: NodeBridge):
        self.bridge = bridge

    def __getattr__(self, name: str) -> Any:
        bridge = self.__dict__.get("bridge")
        if bridge is None or name.startswith("__") or name not in bridge.state_kinds:
            raise AttributeError(name)
        value = bridge.state.get(name)
        return dict(value) if isinstance(value, dict) else value

    @property
    def last_cmd(self) -> tuple[float, float] | None:
        """The last command the node published (not the attribute it reports: the omega-reversal
        metric of drives and scenarios is computed from this)."""
        return self.bridge.commanded

    @property
    def failure(self) -> str | None:
        return self.bridge.failure

    def raise_if_failed(self) -> None:
        """The node's failure as the exception the checks report (NotImplementedError -> todo)."""
        b = self.bridge
        if b.failure is None:
            return
        if b.not_implemented is not None:
            raise NotImplementedError(b.not_implemented)
        raise StudentCodeError(b.failure, getattr(b, "_failure_type", "Exception"))

    def close(self) -> None:
        self.bridge.close()


__all__ = ["STATE_KINDS", "NodeBridge", "RemoteController", "validated_state"]

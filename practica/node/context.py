"""Choosing a backend and spinning: ``connect``, ``create_node``, ``spin``, ``spin_until``.

``connect(backend=...)`` (or the ``PRACTICA_BACKEND`` environment variable) picks where messages
go; the default is the built-in simulator. The choice is never guessed from what happens to be
installed: a missing ROS install is an error that says how to install it.
"""

from __future__ import annotations

import logging
import os
import threading
from collections.abc import Callable
from typing import Any

from .backend import Backend
from .errors import BackendUnavailableError, ShutdownError
from .graph import GraphSnapshot

BACKENDS = ("sim", "ros2", "ros1")
_default: Context | None = None
_default_lock = threading.RLock()
#: set only inside a grading sandbox child: every Context then runs on this backend (the node's
#: world is the grader's simulator, reached over a channel), whatever backend or world it asks for
_forced_backend: Backend | None = None


def force_backend(backend: Backend | None) -> None:
    """Make every new Context use ``backend`` (the grading child's channel); None undoes it."""
    global _forced_backend
    _forced_backend = backend


def _make_backend(name: str, options: dict[str, Any]) -> Backend:
    if name == "sim":
        from practica.backends.inprocess import InProcessBackend

        return InProcessBackend(realtime_factor=options.pop("realtime_factor", None))
    if name == "ros2":
        from practica.backends.ros2 import Ros2Backend  # raises BackendUnavailableError

        return Ros2Backend(**options)
    if name == "ros1":
        from practica.backends.ros1 import Ros1Backend  # raises BackendUnavailableError

        return Ros1Backend(**options)
    raise ValueError(f"unknown backend {name!r}: choose one of {', '.join(BACKENDS)}")


class Context:
    """One connection to one graph, with its nodes and (on ``sim``) the simulator.

    Use it as a context manager, or call ``shutdown()``; ``connect()`` replaces a previous
    default context cleanly, so re-running a notebook cell never leaks nodes or spinners.
    """

    def __init__(self, backend: str | None = None, *, world: Any = None, seed: int | None = None,
                 **options: Any):
        name = (backend or os.environ.get("PRACTICA_BACKEND") or "sim").strip().lower()
        if _forced_backend is not None:  # a grading child: the world is the grader's, not ours
            name, world = _forced_backend.name, None
            options = {}
        elif name not in BACKENDS:
            raise ValueError(f"unknown backend {name!r} (from {'argument' if backend else 'PRACTICA_BACKEND'}):"
                             f" choose one of {', '.join(BACKENDS)}")
        self.backend_name = name
        sim_options = {k: options.pop(k) for k in ("variables", "headless", "publish_tf") if k in options}
        self.backend: Backend = _forced_backend if _forced_backend is not None else _make_backend(name, options)
        # Nodes live until destroy_node() or shutdown(), as in rclpy: a node created and not kept
        # in a variable (``create_controller(ctx.create_node('nav'))``) must keep working.
        self._nodes: list = []
        self._on_shutdown: list[Callable[[], Any]] = []
        self._closed = False
        self.sim = None
        if world is not None:
            if name != "sim":
                raise ValueError(
                    f"world= runs the built-in simulator, which needs backend='sim'. To drive it over "
                    f"{name}, start `practica sim WORLD --{name}` in a terminal and connect without world=."
                )
            from practica.sim.node import SimNode

            self.sim = SimNode(world, context=self, seed=seed, **sim_options)

    # --- nodes -----------------------------------------------------------------------------
    def create_node(self, node_name: str, *, namespace: str | None = None,
                    parameter_overrides: Any = None):
        from .node import Node

        self._check_open()
        return Node(node_name, namespace=namespace, context=self, parameter_overrides=parameter_overrides)

    def _track(self, node) -> None:
        self._nodes.append(node)

    def _untrack(self, node) -> None:
        if node in self._nodes:
            self._nodes.remove(node)

    @property
    def nodes(self) -> list:
        return list(self._nodes)

    # --- spinning --------------------------------------------------------------------------
    def _check_open(self) -> None:
        if self._closed:
            raise ShutdownError("this practica context was shut down; call practica.connect() again")

    def spin_once(self, timeout_sec: float | None = None) -> bool:
        self._check_open()
        return self.backend.spin_once(timeout_sec)

    def spin_until(self, predicate: Callable[[], bool], timeout_sec: float | None = None) -> bool:
        """Spin until ``predicate()`` holds (True) or ``timeout_sec`` passes (False).

        On the simulator backend the timeout is *simulated* seconds, so a test asking for 30 s of
        driving takes as long as the CPU needs, not 30 s.
        """
        self._check_open()
        return self.backend.spin_until(predicate, timeout_sec)

    def spin_for(self, seconds: float) -> None:
        """Let ``seconds`` of (simulated or ROS) time pass while callbacks run."""
        self.spin_until(lambda: False, seconds)

    def spin(self) -> None:
        """Spin until shutdown or Ctrl-C (KeyboardInterrupt stops it cleanly)."""
        try:
            while not self._closed:
                self.backend.spin_until(lambda: self._closed, 1.0)
        except KeyboardInterrupt:
            pass

    def start(self, **options: Any) -> None:
        """Spin on a background thread (notebooks): idempotent, stop() and start() again freely."""
        self._check_open()
        self.backend.start_background(**options)

    def stop(self) -> None:
        self.backend.stop_background()

    @property
    def spinning(self) -> bool:
        return self.backend.spinning_in_background

    # --- time and graph ---------------------------------------------------------------------
    def now(self) -> float:
        """Current time in seconds (simulated on ``sim``)."""
        return self.backend.now_ns() * 1e-9

    def graph(self) -> GraphSnapshot:
        return self.backend.graph()

    # --- recording ---------------------------------------------------------------------------
    def record(self, path: Any, topics: Any, **options: Any):
        """Record ``topics`` into the rosbag2 MCAP file ``path`` until the returned Recorder's
        ``stop()`` or this context's shutdown (see ``practica.record``; needs the ``record``
        extra)."""
        from practica.record import Recorder

        self._check_open()
        return Recorder(self, path, topics, **options)

    def add_on_shutdown(self, callback: Callable[[], Any]) -> None:
        """Run ``callback()`` at ``shutdown()``, before the nodes are destroyed (a recorder
        finishing its file, say)."""
        self._on_shutdown.append(callback)

    # --- lifetime ----------------------------------------------------------------------------
    def shutdown(self) -> None:
        global _default
        if self._closed:
            return
        self.backend.stop_background()
        for callback in reversed(self._on_shutdown):
            try:
                callback()
            except Exception:  # noqa: BLE001 - one failing callback must not leak the nodes
                logging.getLogger("practica.node").exception("on-shutdown callback %r failed", callback)
        self._on_shutdown.clear()
        for node in list(self._nodes):
            node.destroy_node()
        self.backend.shutdown()
        self._closed = True
        with _default_lock:
            if _default is self:
                _default = None

    def ok(self) -> bool:
        return not self._closed

    def __enter__(self) -> Context:
        return self

    def __exit__(self, *exc) -> None:
        self.shutdown()

    def __repr__(self) -> str:
        state = "closed" if self._closed else f"{len(self._nodes)} nodes"
        return f"<practica.Context backend={self.backend_name} {state}>"


def connect(backend: str | None = None, **options: Any) -> Context:
    """Open a context and make it the default one (shutting down the previous default).

    ``backend``: "sim" (default; built-in simulator, pass ``world=`` to load one), "ros2" or
    "ros1"; ``PRACTICA_BACKEND`` supplies it when the argument is omitted.
    """
    global _default
    with _default_lock:
        if _default is not None:
            _default.shutdown()
        _default = Context(backend, **options)
        return _default


init = connect


def default_context() -> Context:
    """The context ``connect`` made last, creating a ``sim`` (or PRACTICA_BACKEND) one if none."""
    global _default
    with _default_lock:
        if _default is None or not _default.ok():
            _default = Context()
        return _default


def create_node(node_name: str, *, namespace: str | None = None, context: Context | None = None,
                parameter_overrides: Any = None):
    return (context or default_context()).create_node(node_name, namespace=namespace,
                                                      parameter_overrides=parameter_overrides)


def _ctx_of(node) -> Context:
    return node.context if node is not None else default_context()


def spin(node=None) -> None:
    _ctx_of(node).spin()


def spin_once(node=None, *, timeout_sec: float | None = None) -> bool:
    return _ctx_of(node).spin_once(timeout_sec)


def spin_until(predicate: Callable[[], bool], timeout_sec: float | None = None, node=None) -> bool:
    return _ctx_of(node).spin_until(predicate, timeout_sec)


def shutdown() -> None:
    with _default_lock:
        if _default is not None:
            _default.shutdown()


def ok() -> bool:
    return _default is not None and _default.ok()


__all__ = ["BACKENDS", "BackendUnavailableError", "Context", "connect", "create_node", "default_context",
           "init", "ok", "shutdown", "spin", "spin_once", "spin_until"]

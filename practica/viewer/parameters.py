"""``/mvsim``'s parameters for Foxglove's Parameters panel, named as ROS 2's foxglove_bridge names
them (``/mvsim.realtime_factor``).

When the simulator runs in this process (``practica sim --foxglove``, a notebook's ``world=``) its
node's parameters are read and set directly: setting ``realtime_factor`` runs the simulator's own
on-set check, exactly as ``ros2 param set /mvsim realtime_factor 2.0`` would. When it runs in
another process, ROS 2 asks its parameter services (rclpy's ``AsyncParameterClient``) and ROS 1
the parameter server (ROS 1 has no on-set callback: a change is seen at the node's next read).
"""

from __future__ import annotations

import logging
import time
from typing import Any

log = logging.getLogger("practica.viewer")

NODE = "/mvsim"
REMOTE_TIMEOUT_SEC = 2.0


class MvsimParameters:
    """get/set for the SDK's listener (called on the SDK's thread)."""

    def __init__(self, ctx: Any, sim: Any, foxglove: Any):
        self.ctx, self._fg = ctx, foxglove
        self._local = sim.node if sim is not None else next(
            (n for n in ctx.nodes if n.get_fully_qualified_name() == NODE), None)
        self._ros2_client = None

    # --- names -------------------------------------------------------------------------------
    @staticmethod
    def _split(full: str) -> str | None:
        prefix = NODE + "."
        return full[len(prefix):] if full.startswith(prefix) else None

    def _out(self, values: dict[str, Any]) -> list:
        return [self._fg.Parameter(f"{NODE}.{k}", value=v) for k, v in sorted(values.items())
                if isinstance(v, (bool, int, float, str, list))]

    # --- get / set ---------------------------------------------------------------------------
    def get(self, names: list[str]) -> list:
        wanted = [n for n in (self._split(x) for x in names) if n] if names else None
        values = self._read(wanted)
        return self._out(values)

    def set(self, parameters: list) -> list:
        changes = {}
        for p in parameters:
            name = self._split(p.name)
            if name is None:
                log.warning("foxglove: setParameters %s: only %s's parameters are served", p.name, NODE)
                continue
            changes[name] = p.get_value()
        current = self._read(list(changes))
        for name, value in changes.items():
            if isinstance(current.get(name), float) and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)  # a JSON 2 for a double parameter
            reason = self._write(name, value)
            if reason:
                log.warning("foxglove: setting %s.%s to %r refused: %s", NODE, name, value, reason)
        return self._out(self._read(list(changes)))

    # --- where they live ---------------------------------------------------------------------
    def _read(self, names: list[str] | None) -> dict[str, Any]:
        if self._local is not None:
            names = self._local.list_parameter_names() if names is None else names
            return {p.name: p.value for p in self._local.get_parameters(
                [n for n in names if self._local.has_parameter(n)])}
        if self.ctx.backend_name == "ros1":
            import rospy

            tree = rospy.get_param(NODE, {}) if rospy.has_param(NODE) else {}
            flat = {k: v for k, v in tree.items() if not isinstance(v, dict)}
            return flat if names is None else {k: flat[k] for k in names if k in flat}
        if self.ctx.backend_name == "ros2":
            return self._ros2_read(names)
        return {}

    def _write(self, name: str, value: Any) -> str | None:
        """None on success, else why not."""
        if self._local is not None:
            from practica.node.parameters import Parameter

            try:
                result = self._local.set_parameters([Parameter(name, value=value)])[0]
            except Exception as exc:  # noqa: BLE001 - wrong type, undeclared, read-only
                return str(exc)
            return None if result.successful else result.reason
        if self.ctx.backend_name == "ros1":
            import rospy

            rospy.set_param(f"{NODE}/{name}", value)
            return None
        if self.ctx.backend_name == "ros2":
            return self._ros2_write(name, value)
        return "no /mvsim here"

    # --- ROS 2 parameter services -------------------------------------------------------------
    def _ros2(self):
        if self._ros2_client is None:
            from rclpy.parameter_client import AsyncParameterClient

            helper = self.ctx.backend.rclpy_node(next(n for n in self.ctx.nodes
                                                      if n.get_name() == "_foxglove_bridge"))
            self._ros2_client = AsyncParameterClient(helper, NODE)
        return self._ros2_client

    @staticmethod
    def _wait(future) -> Any:
        deadline = time.monotonic() + REMOTE_TIMEOUT_SEC  # the context's spinner completes it
        while not future.done():
            if time.monotonic() > deadline:
                raise TimeoutError(f"{NODE} did not answer within {REMOTE_TIMEOUT_SEC:g} s "
                                   "(is the context spinning? ctx.start())")
            time.sleep(0.01)
        return future.result()

    def _ros2_read(self, names: list[str] | None) -> dict[str, Any]:
        from rclpy.parameter import parameter_value_to_python

        client = self._ros2()
        if names is None:
            names = list(self._wait(client.list_parameters()).result.names)
        if not names:
            return {}
        values = self._wait(client.get_parameters(names)).values
        return {n: parameter_value_to_python(v) for n, v in zip(names, values, strict=False)}

    def _ros2_write(self, name: str, value: Any) -> str | None:
        from rclpy.parameter import Parameter as RosParameter

        result = self._wait(self._ros2().set_parameters([RosParameter(name, value=value)])).results[0]
        return None if result.successful else result.reason

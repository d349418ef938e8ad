"""A practica node's parameters on ROS 1 live on the parameter server, as the node's private
parameters: ``declare_parameter("world_file", ...)`` on node ``/mvsim`` is ``/mvsim/world_file``
(``rosparam get /mvsim/world_file``, ``rospy.get_param("~world_file")`` inside the node). Names
with dots map to sub-namespaces (``a.b`` is ``~a/b``).

Precedence at declaration, highest first: ``parameter_overrides=``, ``--ros-args -p``, a value
already on the server (a launch file's ``<param>``, ``rosparam set``, rospy's ``_name:=value``),
the default. The declared value is written back, so ``rosparam`` shows every parameter.
``get_parameter`` reads the server again (ROS 1 has no change notification): a ``rosparam set``
of the right type is seen at the next read; the type rules and on-set callbacks apply to
``set_parameters`` as on the other backends.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import rospy

from practica.node.parameters import (
    Parameter,
    ParameterDescriptor,
    ParameterStore,
    SetParametersResult,
    overrides_from_args,
)

__all__ = ["ParamServerParameters"]


class ParamServerParameters(ParameterStore):
    """``ParameterStore`` whose values are mirrored on the ROS 1 parameter server."""

    def __init__(self, node_fqn: str, overrides: dict[str, Any]):
        super().__init__(node_fqn, {**overrides_from_args(), **overrides})
        self._explicit = set(self._overrides)

    def _key(self, name: str) -> str:
        return self.node_name.rstrip("/") + "/" + name.replace(".", "/")

    def declare(self, name: str, value: Any = None, descriptor: ParameterDescriptor | None = None,
                ignore_override: bool = False) -> Parameter:
        key = self._key(name)
        if not ignore_override and name not in self._explicit and rospy.has_param(key):
            self._overrides[name] = rospy.get_param(key)
        param = super().declare(name, value, descriptor, ignore_override)
        if param.value is not None:
            rospy.set_param(key, param.value)
        return param

    def undeclare(self, name: str) -> None:
        super().undeclare(name)
        key = self._key(name)
        if rospy.has_param(key):
            rospy.delete_param(key)

    def get(self, name: str) -> Parameter:
        param = super().get(name)
        key = self._key(name)
        if rospy.has_param(key):
            value = rospy.get_param(key)
            if value != param.value and param.type_.check(value):
                param = Parameter(name, param.type_, value)
                self._values[name] = param
        return param

    def set(self, parameters: Iterable[Parameter]) -> list[SetParametersResult]:
        parameters = list(parameters)
        results = super().set(parameters)
        for p, result in zip(parameters, results, strict=True):
            if result.successful and p.value is not None:
                rospy.set_param(self._key(p.name), p.value)
        return results

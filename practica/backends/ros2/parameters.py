"""A practica node's parameters on ROS 2 are its rclpy node's: rclpy declares, stores, type-checks
and serves them (``~/list_parameters``, ``~/get_parameters``, ``~/set_parameters``... and
``/parameter_events``), so ``ros2 param`` and any rcl_interfaces client see what the student's
code sees. This adapter only translates between practica's and rclpy's Parameter classes and
exceptions, so student code catches the same exceptions on every backend.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import rclpy.exceptions as rex
from rcl_interfaces.msg import ParameterDescriptor as RosDescriptor
from rcl_interfaces.msg import SetParametersResult as RosSetResult
from rclpy.node import Node as RclpyNode
from rclpy.parameter import Parameter as RosParameter

from practica.node.parameters import (
    InvalidParameterTypeException,
    Parameter,
    ParameterAlreadyDeclaredException,
    ParameterDescriptor,
    ParameterNotDeclaredException,
    SetCallback,
    SetParametersResult,
)

__all__ = ["RclpyParameters", "parameter_from_ros", "parameter_to_ros"]


def parameter_to_ros(p: Parameter) -> RosParameter:
    return RosParameter(p.name, RosParameter.Type(p.type_.value), p.value)


def parameter_from_ros(p: RosParameter) -> Parameter:
    value = p.value
    if hasattr(value, "tolist"):  # rclpy hands out array.array for numeric arrays
        value = value.tolist()
    return Parameter(p.name, Parameter.Type(p.type_.value), list(value) if isinstance(value, tuple) else value)


def descriptor_to_ros(d: ParameterDescriptor) -> RosDescriptor:
    return RosDescriptor(description=d.description, read_only=d.read_only,
                         dynamic_typing=d.dynamic_typing, additional_constraints=d.additional_constraints)


def descriptor_from_ros(d: RosDescriptor) -> ParameterDescriptor:
    return ParameterDescriptor(description=d.description, read_only=d.read_only,
                               dynamic_typing=d.dynamic_typing,
                               additional_constraints=d.additional_constraints)


def _translated(fn):
    """Run ``fn`` raising practica's parameter exceptions instead of rclpy's."""

    def call(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except rex.ParameterAlreadyDeclaredException as exc:
            raise ParameterAlreadyDeclaredException(str(exc)) from None
        except rex.ParameterNotDeclaredException as exc:
            raise ParameterNotDeclaredException(str(exc)) from None
        except rex.InvalidParameterTypeException as exc:
            raise InvalidParameterTypeException(str(exc)) from None

    return call


class RclpyParameters:
    """The ``ParameterStore`` interface on an rclpy node's own parameters."""

    def __init__(self, rnode: RclpyNode):
        self._rnode = rnode
        self._wrappers: dict[SetCallback, Any] = {}

    @_translated
    def declare(self, name: str, value: Any = None, descriptor: ParameterDescriptor | None = None,
                ignore_override: bool = False) -> Parameter:
        if isinstance(value, Parameter.Type):
            value = RosParameter.Type(int(value))
        else:
            Parameter.Type.from_parameter_value(value)  # practica's message for a bad value
        rp = self._rnode.declare_parameter(name, value, descriptor_to_ros(descriptor or ParameterDescriptor()),
                                           ignore_override)
        return parameter_from_ros(rp)

    @_translated
    def undeclare(self, name: str) -> None:
        self._rnode.undeclare_parameter(name)

    def has(self, name: str) -> bool:
        return self._rnode.has_parameter(name)

    @_translated
    def get(self, name: str) -> Parameter:
        return parameter_from_ros(self._rnode.get_parameter(name))

    def names(self) -> list[str]:
        return sorted(self._rnode.list_parameters([], 0).names)

    @_translated
    def describe(self, name: str) -> ParameterDescriptor:
        return descriptor_from_ros(self._rnode.describe_parameter(name))

    @_translated
    def set(self, parameters: Iterable[Parameter]) -> list[SetParametersResult]:
        results = self._rnode.set_parameters([parameter_to_ros(p) for p in parameters])
        return [SetParametersResult(r.successful, r.reason) for r in results]

    def add_on_set_parameters_callback(self, callback: SetCallback) -> None:
        def wrapper(params: list[RosParameter]) -> RosSetResult:
            result = callback([parameter_from_ros(p) for p in params])
            return RosSetResult(successful=bool(result.successful), reason=str(result.reason))

        self._wrappers[callback] = wrapper
        self._rnode.add_on_set_parameters_callback(wrapper)

    def remove_on_set_parameters_callback(self, callback: SetCallback) -> None:
        self._rnode.remove_on_set_parameters_callback(self._wrappers.pop(callback))

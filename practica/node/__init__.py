"""The rclpy-shaped Node API that student code is written against (see ``practica.node.node``)."""

from .backend import register_backend, registered_backends
from .clock import Clock, Duration, Time
from .context import (
    Context,
    connect,
    create_node,
    default_context,
    init,
    ok,
    shutdown,
    spin,
    spin_once,
    spin_until,
)
from .errors import BackendUnavailableError, CallbackError, ShutdownError
from .graph import GraphSnapshot, NodeInfo, TopicEndpointInfo, TopicInfo
from .node import Node, Publisher, Subscription, Timer
from .parameters import (
    Parameter,
    ParameterAlreadyDeclaredException,
    ParameterDescriptor,
    ParameterNotDeclaredException,
    SetParametersResult,
)
from .qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_latched,
    qos_profile_sensor_data,
    qos_profile_system_default,
)

__all__ = [
    "BACKENDS", "BackendUnavailableError", "CallbackError", "Clock", "Context", "DurabilityPolicy",
    "Duration", "GraphSnapshot", "HistoryPolicy", "Node", "NodeInfo", "Parameter",
    "ParameterAlreadyDeclaredException", "ParameterDescriptor", "ParameterNotDeclaredException",
    "Publisher", "QoSProfile", "SetParametersResult",
    "ReliabilityPolicy", "ShutdownError", "Subscription", "Time", "Timer", "TopicEndpointInfo",
    "TopicInfo", "connect", "create_node", "default_context", "init", "ok", "qos_profile_latched",
    "qos_profile_sensor_data", "qos_profile_system_default", "register_backend", "registered_backends",
    "shutdown", "spin", "spin_once", "spin_until",
]

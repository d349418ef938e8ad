"""A plain rclpy client (no practica imports) of /mvsim's parameter services, as `ros2 param`
is: list, get, set a writable one, try a read-only one, and watch /rosout for the node's reply.

Prints one JSON line with what it saw.
"""

import json
import sys
import time

import rclpy
from rcl_interfaces.msg import Log, Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy


def call(node, client, request):
    if not client.wait_for_service(timeout_sec=20.0):
        raise SystemExit(f"no service {client.srv_name}")
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=20.0)
    return future.result()


def plain(value: ParameterValue):
    return {ParameterType.PARAMETER_BOOL: value.bool_value, ParameterType.PARAMETER_INTEGER: value.integer_value,
            ParameterType.PARAMETER_DOUBLE: value.double_value,
            ParameterType.PARAMETER_STRING: value.string_value}.get(value.type)


def main() -> None:
    target = sys.argv[1]  # "/mvsim"
    rclpy.init()
    node = Node("param_client")
    logs: list[str] = []
    rosout_qos = QoSProfile(depth=1000, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                            reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(Log, "/rosout", lambda m: logs.append(f"{m.name}: {m.msg}"), rosout_qos)
    names = call(node, node.create_client(ListParameters, f"{target}/list_parameters"),
                 ListParameters.Request()).result.names
    get = node.create_client(GetParameters, f"{target}/get_parameters")
    values = call(node, get, GetParameters.Request(names=list(names))).values
    before = {n: plain(v) for n, v in zip(names, values, strict=True)}
    setter = node.create_client(SetParameters, f"{target}/set_parameters")

    def set_one(name, value):
        v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value) if isinstance(value, float) \
            else ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
        r = call(node, setter, SetParameters.Request(parameters=[Parameter(name=name, value=v)])).results[0]
        return [r.successful, r.reason]

    set_rtf = set_one("realtime_factor", 2.0)
    set_world = set_one("world_file", "elsewhere.world.xml")
    set_bad = set_one("realtime_factor", -1.0)
    after = plain(call(node, get, GetParameters.Request(names=["realtime_factor"])).values[0])
    deadline = time.monotonic() + 15.0
    while time.monotonic() < deadline and not any("realtime_factor set to 2" in line for line in logs):
        rclpy.spin_once(node, timeout_sec=0.1)
    print(json.dumps({"names": sorted(names), "before": before, "set_rtf": set_rtf,
                      "set_world": set_world, "set_bad": set_bad, "rtf_after": after,
                      "rosout": logs}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()

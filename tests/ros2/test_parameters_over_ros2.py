"""Parameters on ROS 2: /mvsim (``practica sim --ros2``) has rclpy's parameter services with
mvsim_node's parameters, takes ``--ros-args -p`` overrides, and a plain rclpy client lists, gets
and sets them (as ``ros2 param`` does); the node's log reaches /rosout. Also the practica API on
the ros2 backend against rclpy's own semantics."""

from __future__ import annotations

import json
import sys

import pytest

from .conftest import HERE

pytestmark = [pytest.mark.ros2]

MVSIM_PARAMETERS = {"world_file", "headless", "do_fake_localization", "realtime_factor", "simul_rate",
                    "period_ms_publish_tf", "publisher_history_len", "use_sim_time"}


@pytest.mark.slow
def test_a_plain_rclpy_client_lists_gets_and_sets_mvsim_parameters(spawn):
    sim = spawn(argv=[sys.executable, "-m", "practica.cli", "sim", "demo_1robot", "--ros2",
                      "--ros-args", "-p", "realtime_factor:=1.5", "-p", "publisher_history_len:=7"])
    sim.wait_for_line(lambda line: "simulating demo_1robot" in line, timeout=30)
    client = spawn(argv=[sys.executable, str(HERE / "rclpy_param_client.py"), "/mvsim"])
    out = json.loads(client.wait_for_line(lambda line: line.startswith("{"), timeout=90))
    assert MVSIM_PARAMETERS <= set(out["names"]), out["names"]
    before = out["before"]
    assert before["world_file"].endswith("demo_1robot.world.xml")
    assert before["realtime_factor"] == 1.5 and before["publisher_history_len"] == 7  # overrides
    assert before["do_fake_localization"] is True and before["use_sim_time"] is False
    assert before["simul_rate"] == 100.0 and before["period_ms_publish_tf"] == 20
    assert out["set_rtf"] == [True, ""]
    assert out["set_world"][0] is False and "read-only" in out["set_world"][1]
    assert out["set_bad"][0] is False and "realtime_factor" in out["set_bad"][1]
    assert out["rtf_after"] == 2.0
    assert any(line.startswith("mvsim: realtime_factor set to 2") for line in out["rosout"]), out["rosout"]


def test_practica_node_parameters_follow_rclpy(ros2_context):
    from practica import Parameter
    from practica.node import ParameterAlreadyDeclaredException, ParameterNotDeclaredException

    node = ros2_context.create_node("tuned", parameter_overrides=[Parameter("gain", value=3.0)])
    assert node.declare_parameter("gain", 1.0).value == 3.0  # the override wins
    assert node.declare_parameter("mode", "auto").value == "auto"
    assert node.has_parameter("use_sim_time") and not node.has_parameter("nope")
    with pytest.raises(ParameterAlreadyDeclaredException):
        node.declare_parameter("gain", 2.0)
    with pytest.raises(ParameterNotDeclaredException):
        node.get_parameter("nope")
    bad, good = node.set_parameters([Parameter("gain", value="high"), Parameter("gain", value=0.5)])
    assert not bad.successful and good.successful
    assert [p.value for p in node.get_parameters(["gain", "mode"])] == [0.5, "auto"]
    seen = []

    def refuse_negative(params):
        from practica import SetParametersResult

        seen.extend(p.value for p in params)
        return SetParametersResult(successful=all(p.value >= 0 for p in params), reason="gain >= 0")

    node.add_on_set_parameters_callback(refuse_negative)
    (r,) = node.set_parameters([Parameter("gain", value=-1.0)])
    assert not r.successful and node.get_parameter("gain").value == 0.5 and seen == [-1.0]

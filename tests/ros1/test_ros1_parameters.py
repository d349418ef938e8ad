"""Parameters on ROS 1: a practica node's parameters are its private parameters on the parameter
server. ``practica sim --ros1``'s /mvsim publishes mvsim_node's there for a plain rospy client,
and the practica API follows ROS 1's precedence (a launch file's value beats the default)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import xmlrpc.client

import pytest

from practica.node.errors import BackendUnavailableError

try:
    import practica.backends.ros1  # noqa: F401
except BackendUnavailableError as exc:  # e.g. collected by the main .venv, which has rclpy
    pytest.skip(str(exc), allow_module_level=True)

pytestmark = [pytest.mark.ros1]

READER = """
import json, sys, rospy
rospy.init_node("param_reader")
names = sorted(n for n in rospy.get_param_names() if n.startswith("/mvsim/"))
print(json.dumps({n: rospy.get_param(n) for n in names}), flush=True)
"""


@pytest.mark.slow
def test_a_rospy_client_reads_mvsim_private_parameters(ros_master):
    # the session's master keeps the parameters of every simulator an earlier test started
    # (another world's /mvsim/world_file among them): read only what this test's simulator sets
    master = xmlrpc.client.ServerProxy(ros_master)
    if master.hasParam("/test_ros1_parameters", "/mvsim")[2]:
        master.deleteParam("/test_ros1_parameters", "/mvsim")
    env = dict(os.environ)
    sim = subprocess.Popen([sys.executable, "-m", "practica.cli", "sim", "demo_1robot", "--ros1",
                            "--realtime-factor", "1.5"], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)
    try:
        line = sim.stdout.readline()
        assert "simulating demo_1robot as node /mvsim on ros1" in line, sim.stderr.read()[-3000:]
        reader = subprocess.run([sys.executable, "-c", READER], capture_output=True, text=True,
                                timeout=60, env=env)
        assert reader.returncode == 0, reader.stderr[-3000:]
        params = json.loads(reader.stdout.strip().splitlines()[-1])
    finally:
        os.killpg(sim.pid, signal.SIGINT)
        try:
            sim.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(sim.pid, signal.SIGKILL)
            sim.wait(5)
    assert params["/mvsim/world_file"].endswith("demo_1robot.world.xml")
    assert params["/mvsim/realtime_factor"] == 1.5
    assert params["/mvsim/do_fake_localization"] is True and params["/mvsim/headless"] is True
    assert params["/mvsim/simul_rate"] == 100.0 and params["/mvsim/period_ms_publish_tf"] == 20
    assert params["/mvsim/publisher_history_len"] == 50 and params["/mvsim/use_sim_time"] is False


def test_practica_parameters_live_on_the_parameter_server(ros1_context):
    import rospy

    from practica import Parameter

    rospy.set_param("/tuned/gain", 4.0)  # as a launch file's <param> would
    node = ros1_context.create_node("tuned", parameter_overrides=[Parameter("mode", value="manual")])
    assert node.declare_parameter("gain", 1.0).value == 4.0  # the server's value wins over the default
    assert node.declare_parameter("mode", "auto").value == "manual"  # an explicit override wins
    assert node.declare_parameter("pid.kp", 0.5).value == 0.5
    assert rospy.get_param("/tuned/pid/kp") == 0.5 and rospy.get_param("/tuned/mode") == "manual"
    assert node.set_parameters([Parameter("gain", value=2.0)])[0].successful
    assert rospy.get_param("/tuned/gain") == 2.0
    assert not node.set_parameters([Parameter("gain", value="x")])[0].successful
    rospy.set_param("/tuned/gain", 3.0)  # rosparam set from outside: seen at the next read
    assert node.get_parameter("gain").value == 3.0
    for name in ("gain", "mode", "pid"):
        rospy.delete_param(f"/tuned/{name}")

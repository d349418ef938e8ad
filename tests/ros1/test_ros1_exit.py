"""A ROS 1 program that spins in the background and exits without shutdown() exits cleanly, and
leaves the master as rospy does (no stale registration behind a clean exit)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from practica.node.errors import BackendUnavailableError

try:
    import practica.backends.ros1  # noqa: F401
except BackendUnavailableError as exc:  # e.g. collected by the main .venv, which has rclpy
    pytest.skip(str(exc), allow_module_level=True)

pytestmark = pytest.mark.ros1


def test_background_spinner_without_shutdown_exits_cleanly_and_unregisters(ros_master):
    import rosgraph

    code = textwrap.dedent("""
        import practica
        from practica.msgs import Twist
        ctx = practica.connect('ros1', node_name='exits_without_shutdown')
        node = ctx.create_node('exits_without_shutdown')
        pub = node.create_publisher(Twist, '/exit_test', 10)
        node.create_timer(0.01, lambda: pub.publish(Twist()))
        ctx.start()
        ctx.spin_for(0.3)
        print('leaving', flush=True)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                         env=dict(os.environ))
    assert "leaving" in out.stdout and out.returncode == 0, out.stderr[-3000:]
    assert "Traceback" not in out.stderr, out.stderr[-3000:]
    pubs, _subs, _srvs = rosgraph.Master("/test", master_uri=ros_master).getSystemState()
    assert not [names for topic, names in pubs if topic == "/exit_test"]

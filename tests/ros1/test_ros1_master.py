"""Connecting without a master, waiting for one, starting one, and the missing-install message.

Each case runs in a fresh interpreter: rospy binds a process to one master for its lifetime.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

from practica.node.errors import BackendUnavailableError

try:
    import practica.backends.ros1  # noqa: F401
except BackendUnavailableError as exc:  # e.g. collected by the main .venv, which has rclpy
    pytest.skip(str(exc), allow_module_level=True)

from .conftest import Master, free_port, master_answers

pytestmark = pytest.mark.ros1


def run_python(code: str, env_extra: dict[str, str], timeout: float = 60) -> subprocess.CompletedProcess:
    env = {**os.environ, "ROS_IP": "127.0.0.1", **env_extra}
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=timeout)


def test_connect_without_a_master_fails_fast_with_a_clear_message(ros_home):
    port = free_port()
    code = (
        "import time, practica\n"
        "from practica.backends.ros1 import MasterUnreachableError\n"
        "t0 = time.monotonic()\n"
        "try:\n"
        "    practica.connect('ros1', master_timeout=1.0)\n"
        "except MasterUnreachableError as exc:\n"
        "    print(f'{time.monotonic() - t0:.2f}'); print(exc)\n"
    )
    out = run_python(code, {"ROS_MASTER_URI": f"http://127.0.0.1:{port}", "ROS_HOME": ros_home})
    assert out.returncode == 0, out.stderr
    elapsed, message = out.stdout.split("\n", 1)
    assert 0.9 <= float(elapsed) < 4.0
    assert f"no ROS master answers at http://127.0.0.1:{port}" in message
    assert f"rosmaster --core -p {port}" in message and "master_timeout=None" in message


def test_connect_waits_for_a_master_that_starts_later(ros_home):
    port = free_port()
    code = (
        "import practica\n"
        "from practica.msgs import String\n"
        "ctx = practica.connect('ros1', master_timeout=30)\n"
        "node = ctx.create_node('early_bird')\n"
        "print('connected', ctx.graph().node('early_bird').name, flush=True)\n"
        "ctx.shutdown()\n"
    )
    env = {**os.environ, "ROS_IP": "127.0.0.1", "ROS_MASTER_URI": f"http://127.0.0.1:{port}",
           "ROS_HOME": ros_home}
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    master = None
    try:
        time.sleep(1.5)
        assert proc.poll() is None  # still waiting, not failed
        master = Master(port, ros_home=ros_home).wait_up()
        out, err = proc.communicate(timeout=30)
        assert proc.returncode == 0, err
        assert "connected /early_bird" in out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)
        if master is not None:
            master.stop()


def test_start_master_option_starts_and_stops_a_private_master(ros_home):
    port = free_port()
    uri = f"http://127.0.0.1:{port}"
    code = (
        "import practica\n"
        f"ctx = practica.connect('ros1', master_uri='{uri}', start_master=True)\n"
        "ctx.create_node('owner')\n"
        "print('nodes', sorted(ctx.graph().nodes), flush=True)\n"
        "ctx.shutdown()\n"
    )
    out = run_python(code, {"ROS_HOME": ros_home})
    assert out.returncode == 0, out.stderr
    assert "nodes ['/owner']" in out.stdout
    assert not master_answers(uri)  # stopped with the context


def test_missing_rospy_gives_the_install_hint():
    code = (
        "import sys\n"
        "sys.modules['rospy'] = None  # as on an interpreter without Debian's rospy\n"
        "import practica\n"
        "from practica.node.errors import BackendUnavailableError\n"
        "try:\n"
        "    practica.connect('ros1')\n"
        "except BackendUnavailableError as exc:\n"
        "    print(exc)\n"
    )
    out = run_python(code, {})
    assert out.returncode == 0, out.stderr
    for part in ("apt-get install python3-rospy", "scripts/setup_ros1.sh", "/usr/bin/python3",
                 "Noetic", "rclpy"):
        assert part in out.stdout

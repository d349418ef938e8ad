"""``practica sim mvsim_slam --ros1`` driven by a plain rospy node in another process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

from practica.node.errors import BackendUnavailableError

try:
    import practica.backends.ros1  # noqa: F401
except BackendUnavailableError as exc:  # e.g. collected by the main .venv, which has rclpy
    pytest.skip(str(exc), allow_module_level=True)

pytest.importorskip("practica.sim.node", reason="SimNode has not landed")

pytestmark = [pytest.mark.ros1, pytest.mark.slow]


@pytest.fixture
def sim_process(ros_master):
    proc = subprocess.Popen([sys.executable, "-m", "practica.cli", "sim", "mvsim_slam", "--ros1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ), start_new_session=True)
    try:
        line = proc.stdout.readline()
        assert "simulating mvsim_slam as node /mvsim on ros1" in line, proc.stderr.read()[-3000:]
        yield proc
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the CLI shuts down cleanly
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(5)


def test_rospy_node_drives_the_simulated_robot_and_the_watchdog_stops_it(sim_process, peer):
    p = peer("drive", "2.0", "0.3")  # 0.3 m/s forward for 2 s, then silence
    start = p.wait_for("start", 30)
    assert start is not None, "no /laser1 or /base_pose_ground_truth from practica sim --ros1"
    _, x0, y0, nrays = start.split()
    assert int(nrays) == 181  # mvsim_slam's lidar
    commanded = p.wait_for("commanded", 15).split()
    stopped = p.wait_for("after_watchdog", 15).split()
    later = p.wait_for("later", 15).split()
    moved = float(commanded[1]) - float(x0)
    assert moved > 0.2, f"the ground truth moved {moved:.3f} m under 0.3 m/s for 2 s"
    assert abs(float(commanded[2]) - float(y0)) < 0.05  # straight ahead (the robot faces +x)
    drift = abs(float(later[1]) - float(stopped[1]))
    assert drift < 0.02, f"still moving {drift:.3f} m/s after the commands stopped: no watchdog?"


def test_a_second_simulator_on_the_same_master_is_detected_and_refused(sim_process):
    second = subprocess.run([sys.executable, "-m", "practica.cli", "sim", "mvsim_slam", "--ros1"],
                            capture_output=True, text=True, timeout=60, env=dict(os.environ))
    assert second.returncode == 2, second.stderr[-2000:]
    assert "already running" in second.stderr and "/mvsim" in second.stderr
    assert "ROS_MASTER_URI" in second.stderr and "Traceback" not in second.stderr
    assert sim_process.poll() is None  # ROS 1 would have kicked the first /mvsim off the master


def test_start_master_brings_its_own_rosmaster_and_stops_it(ros_home):
    from .conftest import free_port, master_answers

    uri = f"http://127.0.0.1:{free_port()}"
    assert not master_answers(uri)
    env = dict(os.environ, ROS_MASTER_URI=uri, ROS_HOME=ros_home)
    without = subprocess.run([sys.executable, "-m", "practica.cli", "sim", "mvsim_slam", "--ros1", "--duration", "1"],
                             capture_output=True, text=True, timeout=60, env=env)
    assert without.returncode == 2 and "rosmaster" in without.stderr and "Traceback" not in without.stderr
    run = subprocess.run([sys.executable, "-m", "practica.cli", "sim", "mvsim_slam", "--ros1", "--start-master",
                          "--duration", "2"], capture_output=True, text=True, timeout=90, env=env)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "simulating mvsim_slam as node /mvsim on ros1" in run.stdout
    assert not master_answers(uri)  # the private master went away with the simulator

"""ROS 1 as a user breaks it: ``kill -9`` of the simulator, stale registrations, ROS_HOSTNAME.

Every case runs real processes: ``practica sim --ros1`` (the CLI), real ``rosmaster``\\ s, and
practica or rospy clients in fresh interpreters (rospy binds a process to one master).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import xmlrpc.client

import pytest

from practica.node.errors import BackendUnavailableError

try:
    import practica.backends.ros1  # noqa: F401
except BackendUnavailableError as exc:  # e.g. collected by the main .venv, which has rclpy
    pytest.skip(str(exc), allow_module_level=True)

from .conftest import Master, free_port, master_answers

pytestmark = [pytest.mark.ros1, pytest.mark.slow]

SIM = [sys.executable, "-m", "practica.cli", "sim", "demo_1robot", "--ros1"]


def _env(uri: str, ros_home: str, **extra: str) -> dict[str, str]:
    env = {**os.environ, "ROS_MASTER_URI": uri, "ROS_HOME": ros_home, "PYTHONUNBUFFERED": "1", **extra}
    if "ROS_HOSTNAME" not in extra:
        env.pop("ROS_HOSTNAME", None)
        env.setdefault("ROS_IP", "127.0.0.1")
    return env


class Sim:
    """``practica sim demo_1robot --ros1 [...]`` in its own session, waited for until it simulates."""

    def __init__(self, env: dict[str, str], *extra: str):
        self.proc = subprocess.Popen([*SIM, *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, env=env, start_new_session=True)
        line = self.proc.stdout.readline()
        if "simulating demo_1robot as node /mvsim on ros1" not in line:
            if self.proc.poll() is None:
                os.kill(self.proc.pid, signal.SIGKILL)
            raise AssertionError(f"practica sim did not start: {line!r} {self.proc.stderr.read()[-3000:]}")

    def kill(self, sig: int = signal.SIGKILL) -> None:
        if self.proc.poll() is None:
            os.kill(self.proc.pid, sig)  # the simulator only: its master is not in its group
        self.proc.wait(15)
        for stream in (self.proc.stdout, self.proc.stderr):
            stream.close()


def _master_pid(uri: str) -> int:
    code, _msg, pid = xmlrpc.client.ServerProxy(uri).getPid("/test")
    assert code == 1
    return pid


def _pid_gone(pid: int, timeout: float = 15.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        if _is_zombie(pid):
            return True
        time.sleep(0.05)
    return False


def _is_zombie(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


def _mvsim_uri(uri: str) -> str | None:
    code, _msg, node_uri = xmlrpc.client.ServerProxy(uri).lookupNode("/test", "/mvsim")
    return node_uri if code == 1 else None


DRIVE = """
import sys, practica
from practica import tools
from practica.msgs import Twist
ctx = practica.connect("ros1")
ctx.start()
tools.wait_for_simulator(ctx, timeout=20)
x0 = tools.topic_echo(ctx, "/base_pose_ground_truth", timeout=10)[0].pose.pose.position.x
node = ctx.create_node("driver")
pub = node.create_publisher(Twist, "/cmd_vel", 10)
cmd = Twist()
cmd.linear.x = 1.0
node.create_timer(0.1, lambda: pub.publish(cmd))
moved = ctx.spin_until(lambda: tools.topic_echo(ctx, "/base_pose_ground_truth", timeout=10)[0]
                       .pose.pose.position.x > x0 + 0.3, timeout_sec=20)
print("moved", moved, flush=True)
ctx.shutdown()
"""


def test_private_master_dies_with_a_sigkilled_simulator_and_the_next_start_is_clean(ros_home):
    uri = f"http://127.0.0.1:{free_port()}"
    env = _env(uri, ros_home)
    first = Sim(env, "--start-master")
    master = _master_pid(uri)
    first.kill(signal.SIGKILL)  # no atexit, no finally: only the kernel can tell the master
    if not _pid_gone(master):
        os.kill(master, signal.SIGTERM)  # do not leave it running for the next test
        pytest.fail("the private rosmaster outlived its SIGKILLed simulator")
    assert not master_answers(uri)
    second = Sim(env, "--start-master")  # a fresh master, no stale /mvsim to refuse over
    try:
        assert _master_pid(uri) != master
        drive = subprocess.run([sys.executable, "-c", DRIVE], env=env, capture_output=True, text=True,
                               timeout=120)
        assert "moved True" in drive.stdout, drive.stderr[-3000:]
    finally:
        second.kill(signal.SIGTERM)  # a clean exit takes its master along too
    assert second.proc.returncode == 128 + signal.SIGTERM
    assert not master_answers(uri)


def test_a_stale_mvsim_registration_is_replaced_by_the_next_simulator(ros_home):
    master = Master(ros_home=ros_home).wait_up()
    try:
        env = _env(master.uri, ros_home)
        crashed = Sim(env)
        stale = _mvsim_uri(master.uri)
        crashed.kill(signal.SIGKILL)
        assert _mvsim_uri(master.uri) == stale  # the master still lists the dead /mvsim
        replacement = Sim(env)  # ...which must not count as "a simulator already running"
        try:
            assert _mvsim_uri(master.uri) not in (None, stale)
            drive = subprocess.run([sys.executable, "-c", DRIVE], env=env, capture_output=True,
                                   text=True, timeout=120)
            assert "moved True" in drive.stdout, drive.stderr[-3000:]
            # and a live one is still refused
            third = subprocess.run(SIM, env=env, capture_output=True, text=True, timeout=60)
            assert third.returncode == 2 and "already running" in third.stderr
        finally:
            replacement.kill(signal.SIGINT)
    finally:
        master.stop()


def test_ros_hostname_localhost_connects_and_drives(ros_home):
    """rospy resolves ROS_HOSTNAME with netifaces (scripts/setup_ros1.sh installs it)."""
    uri = f"http://localhost:{free_port()}"
    env = _env(uri, ros_home, ROS_HOSTNAME="localhost")
    env.pop("ROS_IP", None)
    sim = Sim(env, "--start-master")
    try:
        drive = subprocess.run([sys.executable, "-c", DRIVE], env=env, capture_output=True, text=True,
                               timeout=120)
        assert "moved True" in drive.stdout, drive.stderr[-3000:]
        assert "netifaces" not in drive.stderr
    finally:
        sim.kill(signal.SIGINT)


def test_two_programs_whose_first_node_is_a_practica_helper_do_not_evict_each_other(ros_home):
    """``tools.topic_echo`` first in two notebooks: the helper node names must not collide on
    the master (ROS 1 shuts down the older node of a name)."""
    master = Master(ros_home=ros_home).wait_up()
    env = _env(master.uri, ros_home)
    code = ("import sys, time, practica\nfrom practica import tools\n"
            "ctx = practica.connect('ros1')\n"
            "tools.topic_echo(ctx, '/base_pose_ground_truth', timeout=10)\n"
            "print('first', flush=True)\n"
            "sys.stdin.readline()\n"
            "tools.topic_echo(ctx, '/base_pose_ground_truth', timeout=10)\n"
            "print('second', flush=True)\n")
    sim = Sim(env)
    procs = []
    try:
        for _ in range(2):
            p = subprocess.Popen([sys.executable, "-c", code], env=env, stdin=subprocess.PIPE,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            procs.append(p)
            assert p.stdout.readline().strip() == "first", p.stderr.read()[-3000:]
        for p in procs:
            p.stdin.write("\n")
            p.stdin.flush()
            assert p.stdout.readline().strip() == "second", p.stderr.read()[-3000:]
            p.wait(30)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait(5)
        sim.kill(signal.SIGINT)
        master.stop()

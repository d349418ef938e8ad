"""The tiers hold: a test that starts a sandbox, a browser or a ROS graph without its marker fails.

The watchdog lives in tests/conftest.py. Here it runs on small test files in a separate pytest
(the real conftest copied beside them), with real processes: a child whose command line is the
grader's sandboxed child, a grandchild called ``rosmaster`` that only /proc can see, a real
ROS 2 context, and a module fixture that starts a sandbox for every test that uses it.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from .conftest import TESTS_DIR, classify_command


def test_command_lines_are_classified_by_what_they_start():
    assert classify_command(["/usr/bin/bwrap", "--ro-bind", "/", "/", "--", sys.executable, "-m",
                             "practica.grading.sandbox._child", "5"]) == {"sandbox"}
    assert classify_command([sys.executable, "-m", "practica.grading.sandbox._child", "--zygote", "7"]) \
        == {"sandbox"}
    assert classify_command(["/usr/bin/bwrap", "--ro-bind", "/", "/", "true"]) == set()  # probe
    assert classify_command(["/usr/lib/chromium/chromium", "--headless"]) == {"browser"}
    assert classify_command([sys.executable, "-m", "practica.cli", "sim", "w", "--ros2"]) == {"ros2"}
    assert classify_command([sys.executable, "tests/ros2/rclpy_peer.py", "talk"]) == {"ros2"}
    assert classify_command(["rosmaster", "--core", "-p", "11411"]) == {"ros1"}
    assert classify_command([sys.executable, "-m", "practica.cli", "sim", "w", "--ros1"]) == {"ros1"}
    assert classify_command([sys.executable, "-m", "practica.cli", "worlds"]) == set()
    assert classify_command("jupyter nbconvert --execute x.ipynb") == set()


def _run(tmp_path, source: str) -> subprocess.CompletedProcess:
    (tmp_path / "conftest.py").write_text((TESTS_DIR / "conftest.py").read_text())
    (tmp_path / "test_probe.py").write_text(textwrap.dedent(source))
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTEST_", "PRACTICA_MARKER"))}
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           "-p", "no:xdist", "-W", "ignore::pytest.PytestUnknownMarkWarning",
                           str(tmp_path)], cwd=tmp_path, capture_output=True, text=True,
                          timeout=300, env=env)


SANDBOX_CHILD = """
import subprocess, sys
import pytest

def start_sandbox_child():
    # a command line like the grader's: the watchdog sees it through subprocess.Popen
    subprocess.run([sys.executable, "-c", "pass", "practica.grading.sandbox._child"], check=True)

def test_unmarked():
    start_sandbox_child()

@pytest.mark.sandbox
def test_marked():
    start_sandbox_child()

def test_starts_nothing():
    subprocess.run([sys.executable, "-c", "pass"], check=True)
"""


@pytest.mark.sandbox  # its inner run starts (stand-ins for) sandboxed children: the outer watchdog sees them
def test_an_unmarked_test_starting_a_sandbox_fails_and_says_which_marker(tmp_path):
    out = _run(tmp_path, SANDBOX_CHILD)
    assert "1 failed, 2 passed" in out.stdout, out.stdout + out.stderr
    assert "test_unmarked starts machinery without its marker: add @pytest.mark.sandbox" in out.stdout


GRANDCHILD = """
import os, subprocess, sys
import pytest

def start_grandchild(tmp_path):
    # `sh` starts it: only the /proc sampler sees a process named rosmaster
    exe = tmp_path / "rosmaster"
    exe.symlink_to("/bin/sleep")
    subprocess.run(["sh", "-c", f"'{exe}' 0.5; true"], check=True)

def test_unmarked(tmp_path):
    start_grandchild(tmp_path)

@pytest.mark.ros1
def test_marked(tmp_path):
    start_grandchild(tmp_path)
"""


@pytest.mark.ros1  # a process named rosmaster, as far as any watchdog can tell
def test_a_grandchild_is_seen_through_proc(tmp_path):
    out = _run(tmp_path, GRANDCHILD)
    assert "1 failed, 1 passed" in out.stdout, out.stdout + out.stderr
    assert "add @pytest.mark.ros1" in out.stdout


MODULE_FIXTURE = """
import subprocess, sys
import pytest

@pytest.fixture(scope="module")
def graded():
    subprocess.run([sys.executable, "-c", "pass", "practica.grading.sandbox._child"], check=True)
    return 42

def test_first(graded):
    assert graded == 42

def test_second(graded):  # the fixture is set up already: its sandbox still counts
    assert graded == 42

def test_without_it():
    pass
"""


@pytest.mark.sandbox
def test_a_module_fixture_that_starts_a_sandbox_counts_for_every_test_using_it(tmp_path):
    out = _run(tmp_path, MODULE_FIXTURE)
    assert "1 passed, 2 errors" in out.stdout, out.stdout + out.stderr  # errors: at set-up
    assert "test_first starts machinery" in out.stdout and "test_second starts machinery" in out.stdout


SAME_NAME_ELSEWHERE = """
import pytest

@pytest.fixture(scope="module")
def graded():  # the same name as test_probe.py's fixture, which starts a sandbox: this one does not
    return 42

def test_uses_its_own_fixture(graded):
    assert graded == 42
"""


@pytest.mark.sandbox
def test_a_fixture_of_the_same_name_in_another_module_does_not_inherit_its_sandbox(tmp_path):
    (tmp_path / "test_zz_same_name.py").write_text(textwrap.dedent(SAME_NAME_ELSEWHERE))
    out = _run(tmp_path, MODULE_FIXTURE)  # test_probe.py runs first, then test_zz_same_name.py
    assert "test_uses_its_own_fixture starts machinery" not in out.stdout, out.stdout
    assert "2 passed, 2 errors" in out.stdout, out.stdout + out.stderr


ROS2_CONTEXT = """
import practica
import pytest

def test_unmarked():
    practica.Context("ros2").shutdown()

@pytest.mark.ros2
def test_marked():
    practica.Context("ros2").shutdown()
"""


@pytest.mark.ros2
def test_an_unmarked_ros2_context_fails(tmp_path):
    pytest.importorskip("rclpy", reason="needs the ros2 extra")
    out = _run(tmp_path, ROS2_CONTEXT)
    assert "1 failed, 1 passed" in out.stdout, out.stdout + out.stderr
    assert "test_unmarked starts machinery without its marker: add @pytest.mark.ros2" in out.stdout

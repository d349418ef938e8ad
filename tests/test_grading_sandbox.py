"""The grading sandbox: every way student code can misbehave becomes a reported failure of that
item, and the grader (this test process) carries on."""

from __future__ import annotations

import os
import sys
import textwrap

import pytest

from practica.grading.sandbox import run_in_sandbox, target_of

STUDENT = textwrap.dedent('''
    import ctypes
    import os
    import sys
    import time


    def ok(x, scale=1):
        print("hello from the child")
        return {"x": x * scale}


    def boom():
        raise ValueError("k_rep must be positive")


    def forever():
        while True:
            pass


    def sleeps():
        time.sleep(3600)


    def exits():
        sys.exit(3)


    def hard_exit():
        os._exit(7)


    def hog():
        return len(bytearray(64 * 1024 ** 3))


    def segfault():
        ctypes.string_at(0)


    def not_json():
        return object()
''')


@pytest.fixture
def student(tmp_path):
    path = tmp_path / "student.py"
    path.write_text(STUDENT)
    return lambda name: f"{path}:{name}"


@pytest.mark.sandbox
def test_a_normal_call_returns_its_json_value_and_its_output(student):
    res = run_in_sandbox(student("ok"), 2, scale=3, timeout=30)
    assert res.ok and res.kind == "ok" and res.value == {"x": 6}
    assert "hello from the child" in res.stdout


@pytest.mark.sandbox
def test_an_exception_is_reported_with_its_type_message_and_the_students_line(student):
    res = run_in_sandbox(student("boom"), timeout=30)
    assert not res.ok and res.kind == "exception"
    assert "ValueError: k_rep must be positive" in res.error
    assert "student.py:" in res.error and "in boom" in res.error
    assert "Traceback" in res.traceback


@pytest.mark.sandbox
@pytest.mark.parametrize("name", ["forever", "sleeps"])
def test_an_infinite_loop_or_a_hang_is_stopped_at_the_time_limit(student, name):
    res = run_in_sandbox(student(name), timeout=2)
    assert not res.ok and res.kind == "timeout"
    assert "2 s" in res.error and "stopped" in res.error
    assert res.wall_time < 10


@pytest.mark.sandbox
def test_sys_exit_is_reported_not_obeyed(student):
    res = run_in_sandbox(student("exits"), timeout=30)
    assert not res.ok and res.kind == "exit"
    assert "sys.exit(3)" in res.error


@pytest.mark.sandbox
def test_os_exit_is_reported_as_ending_without_a_result(student):
    res = run_in_sandbox(student("hard_exit"), timeout=30)
    assert not res.ok and res.kind == "exit"
    assert "exit status 7" in res.error


@pytest.mark.sandbox
def test_a_huge_allocation_hits_the_memory_limit(student):
    res = run_in_sandbox(student("hog"), timeout=30, memory_mb=1024)
    assert not res.ok and res.kind == "memory"
    assert "1024 MB" in res.error


@pytest.mark.sandbox
@pytest.mark.skipif(sys.platform != "linux", reason="segfault by ctypes: Linux")
def test_a_segfault_is_reported_as_a_crash(student):
    res = run_in_sandbox(student("segfault"), timeout=30)
    assert not res.ok and res.kind == "crash"
    assert "SIGSEGV" in res.error


@pytest.mark.sandbox
def test_a_result_that_is_not_json_is_a_failure(student):
    res = run_in_sandbox(student("not_json"), timeout=30)
    assert not res.ok and res.kind == "bad-result"


@pytest.mark.sandbox
def test_the_grader_process_survives_all_of_them(student):
    pid = os.getpid()
    kinds = [run_in_sandbox(student(n), *args, timeout=3, memory_mb=1024).kind
             for n, args in (("boom", ()), ("forever", ()), ("exits", ()), ("hard_exit", ()), ("hog", ()),
                             ("not_json", ()), ("ok", (1,)))]
    assert os.getpid() == pid
    assert kinds[-1] == "ok" and "ok" not in kinds[:-1]


def test_targets_name_module_level_functions():
    assert target_of(run_in_sandbox) == "practica.grading.sandbox:run_in_sandbox"
    with pytest.raises(ValueError):
        target_of(lambda: 0)

"""The practica command as a user runs it: in a subprocess, reading stdout/stderr/exit codes."""

import json
import math
import subprocess
import sys

import pytest


def practica(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "practica.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


def test_worlds_lists_the_bundled_mvsim_worlds():
    out = practica("worlds")
    assert out.returncode == 0
    names = out.stdout.split()
    for w in ("mvsim_slam", "demo_1robot", "demo_many_robots", "demo_jackal", "demo_turtlebot_world",
              "demo_walls", "demo_2robots", "demo_friction_zones"):
        assert w in names


def test_sim_json_has_the_documented_shape():
    out = practica("sim", "mvsim_slam", "--headless", "--duration", "3", "--cmd-vel", "0.5", "0.1",
                   "--seed", "1", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert {"sim_time", "wall_time", "realtime_factor", "map", "vehicles"} <= set(data)
    assert math.isclose(data["sim_time"], 3.0)
    assert data["map"] == {"x_min": 0.25, "x_max": 80.25, "y_min": 0.25, "y_max": 50.25, "resolution": 0.25}
    r1 = data["vehicles"]["r1"]
    x, y, yaw = r1["pose"]
    assert 22.5 < x < 24.0 and y > 22.0 and 0.1 < yaw < 0.5
    assert r1["collided"] is False
    scan = r1["scans"]["laser1"]
    assert len(scan["ranges"]) == 181 and scan["range_max"] == 30.0
    assert math.isclose(scan["angle_min"], -math.pi / 2)
    assert all(0.0 < r <= 30.0 for r in scan["ranges"])


def test_sim_json_is_deterministic_for_a_seed():
    args = ("sim", "demo_many_robots", "--duration", "1", "--cmd-vel", "1", "0.5", "--seed", "7", "--json")
    a, b = json.loads(practica(*args).stdout), json.loads(practica(*args).stdout)
    assert len(a["vehicles"]) == 25
    assert {k: v["pose"] for k, v in a["vehicles"].items()} == {k: v["pose"] for k, v in b["vehicles"].items()}


def test_world_without_map_reports_null_map():
    data = json.loads(practica("sim", "demo_walls", "--duration", "0.5", "--json").stdout)
    assert data["map"] is None


@pytest.mark.parametrize("content,needle", [
    ("<mvsim_world version='1.0'><vehicle name='r'>", "line"),
    ("<mvsim_world version='1.0'><vehicle name='r' class='nope'><init_pose>0 0 0</init_pose></vehicle></mvsim_world>", "nope"),
    ("<mvsim_world version='1.0'><variable name='a' value='$(shell echo hi)'/></mvsim_world>", "shell"),
])
def test_bad_world_prints_one_line_and_exits_2(tmp_path, content, needle):
    f = tmp_path / "bad.world.xml"
    f.write_text(content)
    out = practica("sim", str(f), "--duration", "1")
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    assert "bad.world.xml" in out.stderr and needle in out.stderr.lower()


def test_unknown_world_name_lists_the_alternatives():
    out = practica("sim", "no_such_world", "--duration", "1")
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "mvsim_slam" in out.stderr


def test_demo_writes_a_picture(tmp_path):
    out = practica("demo", "--duration", "10", "--output", str(tmp_path))
    assert out.returncode == 0, out.stderr
    png = tmp_path / "demo.png"
    assert png.exists() and png.stat().st_size > 10_000
    assert str(png) in out.stdout

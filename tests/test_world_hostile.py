"""Untrusted world files stay harmless: every hostile or absurd world ends in one clear error.

The cases (tests/hostile_world_cases.py) are what a shared or downloaded world can do to a loader:
XML entity bombs and external entities, sizes that allocate gigabytes (laser rays, grid cells),
includes, loops and substitutions that multiply work, expressions that compute forever, and bad
values deep in included files. Each must raise WorldFileError naming file, line and element (and
the include chain), on one line, without a traceback, a hang or a MemoryError. How long each
takes is measured by bench/hostile_worlds.py, not here (no wall-clock thresholds in tests); the
timeout below only turns a regression into a hang into a failure instead of a stuck run.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tracemalloc
import warnings
from pathlib import Path

import pytest

from practica.sim import WorldFileError, WorldWarning, load_world
from practica.sim.loader.includes import condition_is_true
from practica.sim.loader.limits import LOAD_LIMITS, MAX_LASER_RAYS, MAX_WARNINGS, Budget
from practica.sim.loader.substitution import expand_variables
from practica.worlds import list_worlds

from .hostile_world_cases import ANY_LINE, CASES, LIDAR, HostileCase

PEAK_MEMORY_BYTES = 64 * 1024 * 1024  # hostile cases peak at about 15 MB (bench/hostile_worlds.py)


def write_world(folder: Path, body: str, prolog: str = "") -> Path:
    path = folder / "w.world.xml"
    path.write_text(f'{prolog}<mvsim_world version="1.0">\n{body}\n</mvsim_world>\n')
    return path


def load_quiet(path: Path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", WorldWarning)
        return load_world(path)


@pytest.mark.timeout(120)
@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_hostile_world_ends_in_one_clear_error(case: HostileCase, tmp_path: Path) -> None:
    path = case.build(tmp_path)
    tracemalloc.start()
    try:
        with pytest.raises(WorldFileError) as err:
            load_quiet(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    e = err.value
    text = str(e)
    assert Path(e.file).name == case.file, text
    if case.line != ANY_LINE:
        assert e.line == case.line, text
    assert re.search(case.message, text), text
    assert "\n" not in text and len(text) < 2000
    assert "root:" not in text  # nothing of /etc/passwd leaks into the message
    assert peak < PEAK_MEMORY_BYTES, f"{case.name}: {peak / 1e6:.0f} MB traced"


def test_every_bundled_world_still_loads() -> None:
    for name in list_worlds():
        spec = load_quiet(name)
        assert spec.vehicles or spec.blocks or spec.walls, name


def test_sizes_at_the_limits_still_load(tmp_path: Path) -> None:
    path = write_world(
        tmp_path,
        '<!-- a DOCTYPE that declares nothing is harmless (rapidxml ignores it) -->\n'
        '<vehicle:class name="bot"><dynamics class="differential"/></vehicle:class>\n'
        '<vehicle name="r1" class="bot"><init_pose>0 0 0</init_pose>\n'
        f'<include file="{LIDAR}" sensor_nrays="{MAX_LASER_RAYS}"/></vehicle>\n'
        '<for var="i" from="1" to="10000"><if condition="$f{i == 10000}">'
        "<simul_timestep>0.01</simul_timestep></if></for>",
        prolog="<!DOCTYPE mvsim_world>\n",
    )
    spec = load_quiet(path)
    assert spec.vehicles[0].lasers[0].nrays == MAX_LASER_RAYS
    assert spec.simul_timestep == 0.01


def test_included_file_with_comments_before_its_elements_is_not_taken_for_a_doctype(
    tmp_path: Path,
) -> None:
    (tmp_path / "inc.xml").write_text(
        '<?xml version="1.0"?>\n<!-- <!DOCTYPE in a comment -->\n<gravity>3</gravity>\n'
    )
    spec = load_quiet(write_world(tmp_path, '<include file="inc.xml"/>'))
    assert spec.gravity == 3.0


@pytest.mark.timeout(60)
def test_many_comments_and_blanks_before_an_included_element_cost_linear_time(
    tmp_path: Path,
) -> None:
    # A backtracking DOCTYPE check once took seconds on 200 comments; this is 20 000 of them.
    (tmp_path / "inc.xml").write_text(
        " " * 500_000 + "<!-- a - b -->\n" * 20_000 + "<?pi x?>" + "<gravity>3</gravity>"
    )
    assert load_quiet(write_world(tmp_path, '<include file="inc.xml"/>')).gravity == 3.0


def test_error_in_a_class_names_the_instance_being_built(tmp_path: Path) -> None:
    path = write_world(
        tmp_path,
        '<vehicle:class name="bot"><dynamics class="differential"/>\n'
        '  <friction class="default"><mu>${MU}</mu></friction>\n'
        "</vehicle:class>\n"
        '<variable name="MU" value="0.5"/>\n'
        '<for var="i" from="1" to="2"><if condition="true">\n'
        '  <if condition="$f{i == 2}"><variable name="MU" value="slippery"/></if>\n'
        '  <vehicle name="r${i}" class="bot"><init_pose>${i} 0 0</init_pose></vehicle>\n'
        "</if></for>",
    )
    with pytest.raises(WorldFileError) as err:
        load_quiet(path)
    assert (err.value.line, err.value.element) == (3, "mu")  # where the bad value is written
    assert "got 'slippery'" in str(err.value)
    assert str(err.value).endswith("building vehicle 'r2' (w.world.xml:8)")  # and for whom


def test_warnings_are_capped(tmp_path: Path) -> None:
    spec = load_quiet(write_world(tmp_path, "".join(f"<tag{i}/>" for i in range(1000))))
    assert len(spec.warnings) == MAX_WARNINGS + 1
    assert "not shown" in spec.warnings[-1]


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
@pytest.mark.timeout(60)
def test_fifo_map_or_include_is_refused_without_blocking(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "map.png")
    os.mkfifo(tmp_path / "inc.xml")
    path = write_world(tmp_path, '<element class="occupancy_grid"><file>map.png</file></element>')
    with pytest.raises(WorldFileError, match="not a regular file"):
        load_quiet(path)
    path = write_world(tmp_path, '<include file="inc.xml"/>')
    with pytest.raises(WorldFileError, match="inc.xml"):
        load_quiet(path)


def test_if_condition_truth_needs_no_big_integers() -> None:
    assert condition_is_true("7" * 100_000)
    assert not condition_is_true("0" * 100_000)
    assert condition_is_true("0x" + "0" * 5000 + "1")
    assert not condition_is_true("08")  # strtoll reads the octal "0"
    assert condition_is_true("yes") and not condition_is_true("maybe")


def test_substitution_work_is_counted_in_one_budget_across_calls() -> None:
    budget = Budget()
    value = "x" * 1_000_000
    limit = LOAD_LIMITS["substitution work"][0]
    with pytest.raises(ValueError, match="substitution"):
        for _ in range(limit // len(value) + 2):
            expand_variables("${a}", {"a": value}, budget=budget)
    assert budget.used["substitution work"] > limit


def practica(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "practica.cli", *args],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


@pytest.mark.parametrize("name", ["billion_laughs", "huge_nrays", "nested_for"])
def test_cli_prints_the_error_in_one_line_and_exits_2(name: str, tmp_path: Path) -> None:
    (case,) = [c for c in CASES if c.name == name]
    out = practica("sim", str(case.build(tmp_path)), "--duration", "1")
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), out.stderr
    assert re.search(case.message, lines[0]) and "Traceback" not in out.stderr


def test_cli_demo_on_a_hostile_world_prints_one_line_and_exits_2(tmp_path: Path) -> None:
    (case,) = [c for c in CASES if c.name == "bad_value_two_includes_deep"]
    world = case.build(tmp_path)
    out = practica("demo", "--world", str(world), "--output", str(tmp_path / "out"))
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and re.search(case.message, lines[0]), out.stderr

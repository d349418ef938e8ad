"""``practica demo`` on mvsim_slam in the instructor's edition: the improved reference controller
(practica_instructor.improved) tours every waypoint. The student release has no reference; its
demo drives the student's own pieces once they work, else the scripted wanderer."""

from __future__ import annotations

import subprocess
import sys

import pytest

pytest.importorskip("practica_instructor")


def test_demo_tours_mvsim_slam_with_the_potential_fields_controller(tmp_path):
    out = subprocess.run([sys.executable, "-m", "practica.cli", "demo", "--output", str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "demo.png").exists()
    assert out.stderr.count("goal reached") == 6  # every waypoint of the tour, no crash on the way

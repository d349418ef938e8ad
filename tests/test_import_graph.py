"""What loads what: ``practica worlds`` loads no simulator, and WorldFileError lives in a leaf."""

from __future__ import annotations

import ast
import json
import subprocess
import sys

from practica.sim import spec
from practica.worlds import errors

from .conftest import PACKAGE_DIR

PROBE = """
import json, sys
from practica.cli import main
code = main(["worlds"])
print(json.dumps({"code": code, "modules": sorted(sys.modules)}))
"""


def test_practica_worlds_loads_neither_numba_nor_pymunk_nor_the_simulator():
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    report = json.loads(lines[-1])
    assert report["code"] == 0 and "mvsim_slam" in lines
    roots = {m.split(".")[0] for m in report["modules"]}
    assert not roots & {"numba", "pymunk", "matplotlib", "rclpy", "rospy"}, roots
    assert not [m for m in report["modules"] if m.startswith("practica.sim")]


def test_world_file_error_is_defined_once_in_a_module_that_imports_no_practica():
    assert spec.WorldFileError is errors.WorldFileError
    assert spec.WorldWarning is errors.WorldWarning
    tree = ast.parse((PACKAGE_DIR / "worlds" / "errors.py").read_text())
    imported = [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    imported += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    assert not [m for m in imported if m.startswith("practica") or m.startswith(".")], imported

"""Check cells read the student's file as it is now (practica.checks.student_module): every load
executes the file afresh; a syntax or import error is one short block (file, line, the offending
line, what to fix, no importlib frames); after a failed load nothing stale stays importable and
the checks grade nothing."""

from __future__ import annotations

import sys
import textwrap

import pytest

from practica.checks import assignment3 as checks
from practica.checks import student_module
from practica.checks.student_module import StudentFileError

GOOD = textwrap.dedent("""
    import numpy as np

    def attractive_force(position, goal, k_att, d_star):
        e = np.asarray(goal, float) - np.asarray(position, float)
        d = float(np.hypot(*e))
        if d <= d_star:
            return k_att * e
        return k_att * d_star * e / d
""")
TODO = textwrap.dedent("""
    def attractive_force(position, goal, k_att, d_star):
        raise NotImplementedError("attractive_force")
""")


def test_each_load_reads_the_file_as_it_is_now(tmp_path):
    f = tmp_path / "potential_fields_nav.py"
    f.write_text(TODO)
    first = checks.run_piece(f, "attractive_force")
    assert [r.status for r in first] == ["todo"]
    f.write_text(GOOD)                       # the student implements it and saves
    second = checks.run_piece(f, "attractive_force")
    assert [r.status for r in second] == ["pass"], [str(r) for r in second]
    assert student_module.load(f) is not student_module.load(f), "every load is a fresh module"


def test_a_syntax_error_is_one_short_block_and_nothing_stale_stays(tmp_path):
    f = tmp_path / "potential_fields_nav.py"
    f.write_text(GOOD)
    good = student_module.load(f)
    name = good.__name__
    assert sys.modules[name] is good
    f.write_text(GOOD.replace("if d <= d_star:", "if d <= d_star"))
    with pytest.raises(StudentFileError) as err:
        checks.run_piece(f, "attractive_force")   # the check grades nothing from the old version
    text = str(err.value)
    assert name not in sys.modules, "a failed load must not leave the previous module importable"
    assert f"{f}, line 7" in text
    assert "if d <= d_star" in text and "expected ':'" in text
    assert "end the line with ':'" in text
    assert "importlib" not in text and "Traceback" not in text
    assert len(text.splitlines()) <= 5
    assert err.value._render_traceback_() and len(err.value._render_traceback_()) == 1
    assert err.value.__cause__ is None and err.value.__suppress_context__


def test_an_import_error_names_the_line_and_the_module(tmp_path):
    f = tmp_path / "potential_fields_nav.py"
    f.write_text("import numpy as np\nimport not_a_module_anywhere\n" + TODO)
    with pytest.raises(StudentFileError) as err:
        student_module.load(f)
    text = str(err.value)
    assert "line 2" in text and "import not_a_module_anywhere" in text
    assert "ModuleNotFoundError" in text and "'not_a_module_anywhere' is not installed" in text


def test_a_missing_file_says_so(tmp_path):
    with pytest.raises(StudentFileError, match="there is no such file"):
        student_module.load(tmp_path / "nope.py")

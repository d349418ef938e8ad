"""instructor/README.md's points scheme is the rubric's: generated from the registry and
``rubric.yaml`` (``scripts/points_table.py``), and kept equal by this test. Editing one without
the other (a new weight in the rubric, a hand-typed number in the README) fails here."""

from __future__ import annotations

import copy
import re

import pytest

from practica.grading.rubric import (
    TABLE_BEGIN,
    TABLE_END,
    default_rubric,
    points_table,
    with_points_table,
)

from .conftest import REPO_ROOT

README = REPO_ROOT / "instructor" / "README.md"


def _readme_table() -> str:
    text = README.read_text(encoding="utf-8")
    assert TABLE_BEGIN in text and TABLE_END in text, "instructor/README.md lost its POINTS TABLE markers"
    return text.split(TABLE_BEGIN, 1)[1].split(TABLE_END, 1)[0].strip()


def test_the_readme_points_table_is_the_one_the_rubric_makes():
    assert _readme_table() == points_table(), "run: python scripts/points_table.py"


def test_the_table_adds_up_to_the_graders_maximum():
    from practica.course import registry
    from practica.grading.items import max_points

    rubric = default_rubric()
    expected = sum(max_points(a, rubric) for a in registry.assignments())
    total = re.search(r"\| \*\*total\*\* \|[^|]*\| \*\*([\d.]+)\*\* \|", _readme_table())
    assert total and float(total.group(1)) == pytest.approx(expected)


def test_a_rubric_change_or_a_readme_edit_breaks_the_equality():
    rubric = copy.deepcopy(default_rubric())
    rubric["assignment3"]["checks"]["points_each"] = 6  # the old README's "6 points per bug check"
    assert points_table(rubric) != _readme_table()
    edited = README.read_text(encoding="utf-8").replace("13 x 2 = 26", "13 x 6 = 78")
    assert edited != README.read_text(encoding="utf-8")
    assert with_points_table(edited, points_table()) != edited  # the generator puts the rubric's back


def test_the_old_hand_written_scheme_is_gone():
    text = README.read_text(encoding="utf-8")
    assert "6 points per bug check" not in text and "10 per drive" not in text

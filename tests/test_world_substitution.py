"""MVSim text substitution: ${var}, ${var|default}, $env{}, $f{}, and the refused $(shell)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from practica.sim.loader.substitution import SubstitutionError, expand_variables, parse_value


def test_variables_and_defaults_are_substituted() -> None:
    assert expand_variables("a=${A} b=${B|7}", {"A": "1"}) == "a=1 b=7"
    assert expand_variables("${B|7}", {"B": "2"}) == "2"


def test_defaults_and_values_may_nest() -> None:
    assert expand_variables("${X|${Y|deep}}", {}) == "deep"
    assert expand_variables("${X|${Y}}", {"Y": "y"}) == "y"
    assert expand_variables("${OUTER}", {"OUTER": "${INNER}", "INNER": "ok"}) == "ok"


def test_unknown_variable_without_default_is_an_error_naming_it() -> None:
    with pytest.raises(SubstitutionError, match=r"\$\{sensor_name\}"):
        expand_variables("<sensor name='${sensor_name}'/>", {}, env_fallback=False)


def test_retained_variables_are_left_for_later() -> None:
    text = "/${PARENT_NAME}/${NAME} ${x}"
    assert expand_variables(text, {"x": "1"}, retain={"NAME", "PARENT_NAME"}) == (
        "/${PARENT_NAME}/${NAME} 1"
    )


def test_a_dollar_before_a_value_starting_with_a_brace_still_forms_a_reference() -> None:
    # The scan resumes just before the replaced value, not at the text's start: same result.
    assert expand_variables("$${X}", {"X": "{Y}", "Y": "ok"}) == "ok"
    text = "${NAME} " * 1000 + "${x}"
    assert expand_variables(text, {"x": "${y}", "y": "2"}, retain={"NAME"}).endswith(" 2")


def test_unclosed_reference_is_refused_within_a_bounded_look_ahead() -> None:
    with pytest.raises(SubstitutionError, match="within 10000 characters"):
        expand_variables("${" + "{" * 20_000, {})
    with pytest.raises(SubstitutionError, match="cannot find"):
        expand_variables("${A" + "{}" * 100, {})


def test_self_referencing_variable_does_not_hang() -> None:
    with pytest.raises(SubstitutionError):
        expand_variables("${A}", {"A": "${A}"})


def test_environment_variables(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PRACTICA_TEST_ENV", "42")
    assert parse_value("v=$env{PRACTICA_TEST_ENV}", {}) == "v=42"
    assert expand_variables("${PRACTICA_TEST_ENV}", {}) == "42"  # included files fall back to env
    monkeypatch.delenv("PRACTICA_TEST_ENV")
    with pytest.raises(SubstitutionError, match="PRACTICA_TEST_ENV"):
        parse_value("$env{PRACTICA_TEST_ENV}", {})


def test_math_uses_variables_and_prints_like_percent_g() -> None:
    assert parse_value("$f{-11+X/4} $f{1/3}", {"X": "10.0"}) == "-8.5 0.333333"
    assert parse_value("$f{${N}*2}", {"N": "21"}) == "42"


def test_math_is_deterministic_for_a_seeded_generator() -> None:
    a = parse_value("$f{rand()}", {}, rng=np.random.default_rng(3))
    b = parse_value("$f{rand()}", {}, rng=np.random.default_rng(3))
    assert a == b


def test_shell_substitution_is_refused_by_default() -> None:
    with pytest.raises(SubstitutionError, match="allow_shell"):
        parse_value("$(echo hacked)", {})


def test_shell_substitution_runs_without_a_shell_when_allowed() -> None:
    echo, false = shutil.which("echo"), shutil.which("false")
    if echo is None or false is None:
        pytest.skip("needs echo and false")
    # No shell: ";" is just an argument of echo, not a command separator.
    assert parse_value("x=$(echo 42; false)", {}, allow_shell=True) == "x=42; false"
    with pytest.raises(SubstitutionError, match="exit code"):
        parse_value("$(false)", {}, allow_shell=True)


def test_unbalanced_braces_are_errors() -> None:
    with pytest.raises(SubstitutionError):
        parse_value("${oops", {})
    with pytest.raises(SubstitutionError):
        parse_value("$f{1+", {})


def test_text_without_dollar_is_untouched() -> None:
    assert parse_value("plain 1 2 3", {}) == "plain 1 2 3"

"""Which tests get a second run when they fail (tests/conftest.py, RERUN_MARKERS)."""

from __future__ import annotations

import pytest

from .conftest import RERUNS


@pytest.mark.browser
def test_a_test_of_real_processes_gets_one_rerun(request):
    flaky = request.node.get_closest_marker("flaky")
    assert RERUNS >= 1 and flaky is not None and flaky.kwargs["reruns"] == RERUNS


def test_a_test_of_pure_code_is_never_rerun(request):
    assert request.node.get_closest_marker("flaky") is None

"""Fixtures shared by the report tests (test_report.py, test_browser.py): the tiny cached
sweep is simulated once a session and its report built once (twice, for determinism)."""

from __future__ import annotations

from pathlib import Path

import pytest

from sphval.report import build_report
from test_report import EXPERIMENT, make_tiny_cache, solver_forbidden


@pytest.fixture(scope="session")
def tiny_cache(tmp_path_factory) -> Path:
    return make_tiny_cache(tmp_path_factory.mktemp("report_cache"))


@pytest.fixture(scope="session")
def report(tiny_cache, tmp_path_factory):
    """(index.html, its text from a first and from a second build) of the tiny sweep."""
    with solver_forbidden():
        out = tmp_path_factory.mktemp("reports")
        first = build_report(EXPERIMENT, results_dir=tiny_cache, out_dir=out)
        text1 = first.read_text(encoding="utf-8")
        second = build_report(EXPERIMENT, results_dir=tiny_cache, out_dir=out)
        text2 = second.read_text(encoding="utf-8")
    return first, text1, text2

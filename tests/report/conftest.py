"""Fixtures shared by the report tests: the tiny cached sweep is simulated once a session."""

from __future__ import annotations

from pathlib import Path

import pytest

from test_report import make_tiny_cache


@pytest.fixture(scope="session")
def tiny_cache(tmp_path_factory) -> Path:
    return make_tiny_cache(tmp_path_factory.mktemp("report_cache"))

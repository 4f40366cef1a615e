"""The run-directory module: strict readers name the problem, tolerant ones return None."""

import json

import pandas as pd
import pytest

from sphval.io import rundir as R


def _run(tmp_path, ts=None):
    d = tmp_path / "run"
    d.mkdir()
    (d / R.CONFIG).write_text(json.dumps({"case": "dry-bed-1", "dx": 0.01}))
    pd.DataFrame(ts if ts is not None else {"t_s": [0.0, 0.1], "x_front_m": [0.1, 0.2],
                                            "x_front_max_m": [0.1, 0.25]}).to_csv(d / R.TIMESERIES, index=False)
    return d


def test_reads_a_run(tmp_path):
    d = _run(tmp_path)
    assert R.read_config(d)["dx"] == 0.01
    assert R.read_meta(d) == {}
    ts = R.read_timeseries(d)
    assert R.front_columns(ts) == {"max": "x_front_max_m"}
    assert R.front_column("max") == "x_front_max_m"
    assert R.marker_status(d) is None
    (d / R.MARKER).write_text("failed\n")
    assert R.marker_status(d) == R.FAILED


@pytest.mark.parametrize("damage, message", [
    (lambda d: (d / R.CONFIG).unlink(), "missing config.json"),
    (lambda d: (d / R.CONFIG).write_text("{not json"), "invalid JSON"),
    (lambda d: (d / R.CONFIG).write_text("[1, 2]"), "expected a JSON object"),
    (lambda d: (d / R.TIMESERIES).write_text(""), "unreadable CSV"),
    (lambda d: (d / R.TIMESERIES).write_text("a,b\n1,2\n"), "no 't_s' column"),
    (lambda d: (d / R.TIMESERIES).write_text("t_s,x_front_m\n"), "no samples"),
])
def test_damaged_runs_are_refused_with_the_reason(tmp_path, damage, message):
    d = _run(tmp_path)
    damage(d)
    with pytest.raises(R.RunDirError, match=message):
        R.read_config(d)
        R.read_timeseries(d)


def test_missing_directory_and_tolerant_reader(tmp_path):
    with pytest.raises(R.RunDirError, match="run directory not found"):
        R.read_config(tmp_path / "nope")
    assert R.load_json(tmp_path / "nope.json") is None
    (tmp_path / "bad.json").write_bytes(b"\xff\xfe")
    assert R.load_json(tmp_path / "bad.json") is None


@pytest.mark.parametrize("value", [True, "abc", None, float("nan")])
def test_require_float_names_the_key(value):
    with pytest.raises(R.RunDirError, match="'dx'"):
        R.require_float({"dx": value}, "dx", "config.json")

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
    (d / R.MARKER).write_text("failed\n")  # text that vouches for nothing
    assert R.marker_status(d) == R.CORRUPT
    R.write_marker(d, "k", R.FAILED)
    assert R.marker_status(d) == R.FAILED and R.marker_status(d, "k") == R.FAILED
    assert R.marker_status(d, "other") == R.CORRUPT


@pytest.mark.parametrize("damage, reason", [
    (lambda d: (d / R.CONFIG).write_text(json.dumps({"case": "dry-bed-1", "dx": 0.02})), "sha256"),
    (lambda d: (d / R.TIMESERIES).write_text("t_s\n0\n"), "bytes"),
    (lambda d: (d / R.TIMESERIES).unlink(), "missing"),
    (lambda d: (d / "extra.npz").write_bytes(b"x"), "not part of the run"),
    (lambda d: (d / R.MARKER).write_text("completed\n"), "not a sphval marker"),
    (lambda d: (d / R.MARKER).write_bytes(b"\xff\xfe"), "not a sphval marker"),
    (lambda d: (d / R.MARKER).write_text('{"format": "sphval-complete/1"}'), "not a sphval marker"),
])
def test_marker_vouches_for_every_file(tmp_path, damage, reason):
    d = _run(tmp_path)
    R.write_marker(d, "k", R.COMPLETED)
    assert R.verify_marker(d, "k") == R.COMPLETED
    damage(d)
    with pytest.raises(R.CorruptRunError, match=reason):
        R.verify_marker(d, "k")
    assert R.marker_status(d, "k") == R.CORRUPT


def test_update_marker_revouches_only_the_named_files(tmp_path):
    d = _run(tmp_path)
    R.write_marker(d, "k", R.COMPLETED)
    (d / R.METRICS).write_text("{}")
    R.update_marker(d, [R.METRICS])  # the analysis stage wrote metrics.json
    assert R.verify_marker(d, "k") == R.COMPLETED
    (d / R.CONFIG).write_text("{}")
    R.update_marker(d, [R.METRICS])  # does not bless an edited config.json
    assert R.marker_status(d, "k") == R.CORRUPT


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

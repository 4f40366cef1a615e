"""Verification on read (sphval.io.verify.verify_run) on hand-made run folders: a folder
that is what it claims reads back as written, and each kind of damage is refused with a
RunDirError naming the file and the reason. No simulation runs here."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from sphval.io import rundir
from sphval.io import verify as V
from sphval.io.rundir import CorruptRunError, RunDirError
from sphval.solver.setup import resolve

CFG = resolve("dry-bed-1", {"dx": 0.02, "t_end": 0.005})
KEY = "0123456789abcdef"


def _snapshot_bytes(n=4, dim=2, dx=0.02, t=0.0, **override) -> bytes:
    arrays = dict(t=t, step=0, position=np.zeros((dim, n)), velocity=np.zeros((dim, n)),
                  density=np.full(n, 1000.0), pressure=np.zeros(n),
                  kind=np.zeros(n, dtype=np.int8), dx=dx, dim=dim)
    arrays.update(override)
    arrays = {k: v for k, v in arrays.items() if v is not None}
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def make_run(d: Path, status="completed", metrics=True, probes=False, snapshot=True) -> Path:
    """A run folder as ``sphval run`` writes it, by hand: config, meta, time series,
    metrics, one snapshot (and probes)."""
    d.mkdir(parents=True)
    (d / rundir.CONFIG).write_text(CFG.to_json() + "\n")
    meta = {"status": status, "reason": None if status == "completed" else "density error",
            "case": CFG.case, "n_fluid": 4, "n_wall": 10, "n_steps": 3, "wall_time_s": 0.1,
            "sanity": {"passed": status == "completed", "failure": None}}
    (d / rundir.META).write_text(json.dumps(meta))
    (d / rundir.TIMESERIES).write_text("t_s,step,dt_limit,x_front_m\n0,0,acoustic,0.1\n"
                                       "0.0025,1,acoustic,0.11\n0.005,2,output,\n")
    if probes:
        (d / rundir.PROBES).write_text("t_s,p_a_Pa,level_1_m\n0,,0.1\n0.001,12.5,0.1\n")
    if metrics:
        (d / rundir.METRICS).write_text(json.dumps({
            "analysis_version": "0.1.0+abc", "case": CFG.case, "dx_m": CFG.dx,
            "status": status, "summary": {"front_rms_Z": 0.1, "reference": "martin-moyce-table2"}}))
    if snapshot:
        (d / "snapshots").mkdir()
        (d / "snapshots" / "snapshot_0000.npz").write_bytes(_snapshot_bytes())
    return d


def make_cache_run(d: Path, status="completed", key=KEY) -> Path:
    make_run(d, status=status)
    (d / rundir.RUN_INFO).write_text(json.dumps({"key": key, "label": "x", "status": status,
                                                 "experiments": ["e"]}))
    rundir.write_marker(d, key, status)
    return d


def _edit_json(path: Path, **changes):
    data = json.loads(path.read_text())
    for k, v in changes.items():
        if v is KeyError:
            data.pop(k)
        else:
            data[k] = v
    path.write_text(json.dumps(data))


def test_a_folder_that_is_what_it_claims_reads_back(tmp_path):
    d = make_run(tmp_path / "run", probes=True)
    v = V.verify_run(d)
    assert v.status == "completed" and v.config == json.loads((d / "config.json").read_text())
    assert list(v.timeseries["dt_limit"]) == ["acoustic", "acoustic", "output"]
    assert v.timeseries["x_front_m"].isna().tolist() == [False, False, True]
    assert v.probes["p_a_Pa"].isna().tolist() == [True, False]
    assert v.metrics["summary"]["front_rms_Z"] == 0.1
    assert [p.name for p in v.snapshots] == ["snapshot_0000.npz"] and not v.cached


def test_an_older_config_without_newer_fields_still_reads(tmp_path):
    d = make_run(tmp_path / "run")
    _edit_json(d / "config.json", pressure_sensor_size=KeyError, probe_min_fill=KeyError)
    assert V.verify_run(d).config["dx"] == 0.02


CONFIG_DAMAGE = [
    ({"dx": "abc"}, "key 'dx' is not a number: 'abc'"),
    ({"dx": "0.02"}, "key 'dx' is not a number"),  # text, even if it reads as a number
    ({"dx": True}, "key 'dx' is not a number"),
    ({"dx": -1.0}, "dx=-1.0 is out of range"),
    ({"wall_layers": 2.5}, "key 'wall_layers' is not an integer"),
    ({"kernel": 3}, "key 'kernel' is not a name"),
    ({"kernel": "no-such-kernel"}, "kernel='no-such-kernel' is not known"),
    ({"snapshot_times": "0.1"}, "key 'snapshot_times' is not a list"),
    ({"no_such_key": 1}, "unknown key 'no_such_key'"),
    ({"case": "no-such-case"}, "unknown case 'no-such-case'"),
    ({"case": "dry-bed-2"}, "the run was of case 'dry-bed-1', config.json says 'dry-bed-2'"),
    ({"dx": KeyError}, "missing key 'dx'"),
]


@pytest.mark.parametrize("change,message", CONFIG_DAMAGE, ids=[m for _, m in CONFIG_DAMAGE])
def test_a_config_that_breaks_the_schema_is_refused(tmp_path, change, message):
    d = make_run(tmp_path / "run")
    _edit_json(d / "config.json", **change)
    with pytest.raises(RunDirError, match="config.json|meta.json") as info:
        V.verify_run(d)
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_a_non_finite_number_in_config_is_refused(tmp_path):
    d = make_run(tmp_path / "run")
    (d / "config.json").write_text((d / "config.json").read_text().replace('"cs": 0.12', '"cs": NaN'))
    with pytest.raises(RunDirError, match="'cs' is not finite"):
        V.verify_run(d)


META_DAMAGE = [
    (None, "missing meta.json"),
    ({"status": "unknown"}, "status 'unknown' is not one of completed, failed"),
    ({"status": KeyError}, "status None is not one of"),
    ({"sanity": {"passed": False, "failure": "sanity: energy"}}, "the sanity gate failed"),
    ({"n_steps": "many"}, "n_steps is not a number"),
    ({"n_fluid": -3}, "n_fluid is not a count"),
    ({"reason": 5}, "reason is not text"),
]


@pytest.mark.parametrize("change,message", META_DAMAGE, ids=[m for _, m in META_DAMAGE])
def test_meta_json_must_be_there_with_a_known_status(tmp_path, change, message):
    d = make_run(tmp_path / "run")
    if change is None:
        (d / "meta.json").unlink()
    else:
        _edit_json(d / "meta.json", **change)
    with pytest.raises(RunDirError, match="meta.json") as info:
        V.verify_run(d)
    assert message in str(info.value)


@pytest.mark.parametrize("text,message", [
    ("{not json", "invalid JSON"),
    ("[1, 2]", "expected a JSON object"),
    ('{"summary": {}}', "not a sphval metrics file (no analysis_version)"),
    ('{"analysis_version": "x", "case": "dry-bed-1", "dx_m": 0.02}', "no summary"),
    ('{"analysis_version": "x", "case": "wet-bed", "dx_m": 0.02, "summary": {}}',
     "computed for case 'wet-bed'"),
    ('{"analysis_version": "x", "case": "dry-bed-1", "dx_m": 0.01, "summary": {}}',
     "computed for dx=0.01"),
    ('{"analysis_version": "x", "case": "dry-bed-1", "dx_m": 0.02, "status": "failed", '
     '"summary": {}}', "computed for a 'failed' run"),
    ('{"analysis_version": "x", "case": "dry-bed-1", "dx_m": 0.02, '
     '"summary": {"front_rms_Z": "low"}}', "summary value 'front_rms_Z' is not a number"),
])
def test_garbage_metrics_is_an_error_not_not_compared_yet(tmp_path, text, message):
    d = make_run(tmp_path / "run")
    (d / "metrics.json").write_text(text)
    with pytest.raises(RunDirError, match="metrics.json") as info:
        V.verify_run(d)
    assert message in str(info.value)


def test_no_metrics_is_not_compared_yet(tmp_path):
    assert V.verify_run(make_run(tmp_path / "run", metrics=False)).metrics is None


@pytest.mark.parametrize("text,message", [
    ("t_s,x_front_m\n0,0.1\n0.1,abc\n", "column 'x_front_m', row 3: 'abc' is not a number"),
    ("x_front_m\n0.1\n", "no 't_s' column"),
    ("t_s,x_front_m\n0.1,0.1\n0.0,0.1\n", "t_s goes backwards"),
    ("t_s,x_front_m\n0,0.1\n,0.1\n", "missing or infinite time"),
    ("t_s,x_front_m\n", "no samples"),
    ("", "unreadable CSV"),
])
def test_a_time_series_must_be_numeric(tmp_path, text, message):
    d = make_run(tmp_path / "run")
    (d / "timeseries.csv").write_text(text)
    with pytest.raises(RunDirError, match="timeseries.csv") as info:
        V.verify_run(d)
    assert message in str(info.value)


def test_probes_must_be_numeric(tmp_path):
    d = make_run(tmp_path / "run", probes=True)
    (d / "probes.csv").write_text("t_s,p_a_Pa\n0,1.0\n0.001,high\n")
    with pytest.raises(RunDirError, match=r"probes.csv: column 'p_a_Pa', row 3: 'high'"):
        V.verify_run(d)
    (d / "probes.csv").write_text("p_a_Pa\n1.0\n")
    with pytest.raises(RunDirError, match=r"probes.csv: no 't_s' column"):
        V.verify_run(d)


def _npz_without(name: str) -> bytes:
    return _snapshot_bytes(**{name: None})


@pytest.mark.parametrize("data,message", [
    (b"not a zip file", "not a sphval snapshot"),
    (b"", "not a sphval snapshot"),
    (_npz_without("pressure"), "no 'pressure' array"),
    (_snapshot_bytes(position=np.zeros((3, 4)), velocity=np.zeros((3, 4))),
     "position has shape (3, 4), expected (2, N)"),
    (_snapshot_bytes(density=np.zeros(5)), "density has shape (5,), expected (4,)"),
    (_snapshot_bytes(dx=0.01), "a snapshot of a run with dim=2, dx=0.01"),
    (_snapshot_bytes(pressure=np.array(["a", "b", "c", "d"])), "pressure is not numeric"),
    (_snapshot_bytes(t=np.nan), "is not finite"),
])
def test_a_snapshot_file_must_be_a_snapshot(tmp_path, data, message):
    d = make_run(tmp_path / "run")
    (d / "snapshots" / "snapshot_0001.npz").write_bytes(data)
    with pytest.raises(RunDirError, match="snapshot_0001.npz") as info:
        V.verify_run(d)
    assert message in str(info.value)


def test_reading_a_junk_snapshot_is_a_run_dir_error_not_a_numpy_error(tmp_path):
    p = tmp_path / "snapshot_0000.npz"
    p.write_bytes(b"junk")
    with pytest.raises(RunDirError, match="snapshot_0000.npz: not a sphval snapshot"):
        rundir.load_snapshot(p)
    with pytest.raises(RunDirError, match="snapshot_0000.npz: not a sphval snapshot"):
        rundir.snapshot_time(p)
    data = _snapshot_bytes()
    assert zipfile.ZipFile(io.BytesIO(data)).namelist()  # whole, it is an archive
    truncated = tmp_path / "snapshot_0001.npz"  # the archive's directory cut off
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(RunDirError, match="snapshot_0001.npz"):
        rundir.load_snapshot(truncated)


# ----------------------------------------------------------------------------- cache runs
def test_a_cache_run_verifies_against_its_marker(tmp_path):
    v = V.verify_run(make_cache_run(tmp_path / KEY), KEY)
    assert v.cached and v.info["key"] == KEY and v.status == "completed"


def test_a_cache_run_without_its_marker_is_not_completed(tmp_path):
    d = make_cache_run(tmp_path / KEY)
    (d / rundir.MARKER).unlink()
    with pytest.raises(RunDirError, match="no COMPLETE marker.*never finished"):
        V.verify_run(d)


def test_a_cache_run_edited_after_its_marker_is_corrupt(tmp_path):
    d = make_cache_run(tmp_path / KEY)
    text = (d / "config.json").read_text()  # a schema-valid edit of the same size
    (d / "config.json").write_text(text.replace('"dx": 0.02', '"dx": 0.03'))
    with pytest.raises(CorruptRunError, match="config.json was modified after the run"):
        V.verify_run(d)


def test_marker_run_json_and_meta_must_agree(tmp_path):
    d = make_cache_run(tmp_path / KEY)
    rundir.write_marker(d, KEY, "failed")  # re-vouches for the files with another status
    with pytest.raises(RunDirError, match="run.json: status 'completed', the marker says 'failed'"):
        V.verify_run(d)
    d = make_cache_run(tmp_path / "other", key="fedcba9876543210")
    _edit_json(d / "run.json", key=KEY)
    rundir.write_marker(d, "fedcba9876543210", "completed")
    with pytest.raises(RunDirError, match=f"run.json: key '{KEY}', the marker says"):
        V.verify_run(d)
    with pytest.raises(CorruptRunError, match="names key"):
        V.verify_run(d, KEY)
    d = make_cache_run(tmp_path / "third")
    _edit_json(d / "meta.json", status="failed", reason="x")
    _edit_json(d / "metrics.json", status="failed")
    rundir.write_marker(d, KEY, "completed")
    with pytest.raises(RunDirError, match="meta.json: status 'failed', the marker says 'completed'"):
        V.verify_run(d)


def test_a_run_that_raised_before_writing_is_named_as_such(tmp_path):
    d = tmp_path / KEY
    d.mkdir()
    (d / rundir.ERROR).write_text("Traceback ...\nMemoryError\n")
    (d / rundir.RUN_INFO).write_text(json.dumps({"key": KEY, "status": "failed",
                                                 "reason": "MemoryError: "}))
    rundir.write_marker(d, KEY, "failed")
    assert V.crashed_before_files(d)
    with pytest.raises(RunDirError, match="failed before it wrote its files"):
        V.verify_run(d)
    assert not V.crashed_before_files(make_cache_run(tmp_path / "ok"))

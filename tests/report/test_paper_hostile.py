"""Hostile inputs to ``sphval report paper`` (issue 29), walked through the command line.

The committed gallery (``docs/paper/runs/KEY/``) is what a later session rebuilds the page
from without rerunning anything, so every compact run in it is read as untrusted input:
each case below damages one (a stray, missing, linked or nested entry; a ``compact.json``
that is not JSON, not an object, of another format or naming another key; a ``frames.npz``
of the wrong arrays, shapes, dtypes or times; a ``config.json``, ``meta.json``,
``metrics.json`` or ``timeseries.csv`` that is not a run's), most of them *consistently*,
with ``compact.json``'s sha256 recomputed, so that only the content checks stand between the
damage and the page. Each must be refused in one line naming the file (``sphval: error:``,
exit status 2), with no traceback, and the gallery left byte for byte. The output and cache
cases check that a foreign ``OUT/paper/`` is refused rather than deleted, that a build
failing halfway keeps the previous gallery, that damaged and failed cache runs are listed
as missing with their reason, and that rebuilds are byte-identical.

``sphval report`` takes only a shipped experiment's name, so the cases run ``report paper``
with the harness's experiment loader pointed at a two-run copy of the paper experiment
(dry bed I at dx = 0.02 m in both schemes, swept once per module, ~5 s).
"""

from __future__ import annotations

import errno
import hashlib
import io
import json
import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import sphval.harness.reports as reports
from cli_harness import Result, assert_refused, cli, tree
from sphval.io import rundir

TOML = """
name = "paper-hostile"
[base]
dx = 0.02
t_end = 0.04
[[groups]]
label = "paper-scheme"
base = { scheme = "paper", snapshot_times = [0, 0.02, 0.04] }
product = { case = ["dry-bed-1"] }
[[groups]]
label = "default-scheme"
base = { snapshot_times = [0, 0.02, 0.04] }
product = { case = ["dry-bed-1"] }
"""


# ----------------------------------------------------------------------------- harness
@dataclass
class Shared:
    toml: Path
    results: Path
    gallery: Path  # a reports folder holding paper/, built from results
    keys: list[str]
    results_tree: dict
    gallery_tree: dict


@pytest.fixture(scope="module")
def shared(tmp_path_factory) -> Shared:
    root = tmp_path_factory.mktemp("paper-hostile")
    toml = root / "paper-hostile.toml"
    toml.write_text(TOML)
    results = root / "results"
    r = cli("sweep", toml, "--results", results, "--no-report", "--jobs", "1", "--threads", "1")
    assert r.rc == 0, r.err
    reports.paper_report(results, root / "out", experiment=str(toml))
    keys = [r.key for r in reports.load_experiment(str(toml)).runs]
    return Shared(toml, results, root / "out", keys, tree(results), tree(root / "out"))


class Env:
    """A case's own folder, with ``report paper`` pointed at the module's experiment."""

    def __init__(self, tmp: Path, shared: Shared):
        self.tmp = tmp
        self.shared = shared
        self.keys = shared.keys

    def gallery_copy(self, name: str = "docs") -> Path:
        """A copy of the module's gallery: ``NAME/paper/...``."""
        dst = self.tmp / name
        shutil.copytree(self.shared.gallery, dst, symlinks=True)
        return dst

    def results_copy(self, name: str = "res") -> Path:
        dst = self.tmp / name
        shutil.copytree(self.shared.results, dst, symlinks=True)
        return dst

    def run_dir(self, docs: Path, i: int = 0) -> Path:
        return docs / "paper" / "runs" / self.keys[i]

    def report(self, docs: Path, results: Path | None = None, *extra) -> Result:
        """``sphval report paper --out DOCS`` from ``results`` (default: no cache at all)."""
        return cli("report", "paper", "--results", results or self.tmp / "no-cache",
                   "--out", docs, *extra)


@pytest.fixture
def env(tmp_path, shared, monkeypatch):
    real = reports.load_experiment
    monkeypatch.setattr(reports, "load_experiment",
                        lambda name, *a: real(str(shared.toml) if name == "paper" else name, *a))
    monkeypatch.chdir(tmp_path)
    yield Env(tmp_path, shared)
    assert tree(shared.results) == shared.results_tree
    assert tree(shared.gallery) == shared.gallery_tree


def rehash(run: Path) -> None:
    """Make ``compact.json`` vouch for the folder's files as they now are (a consistent
    edit: only the content checks can catch it)."""
    mpath = run / "compact.json"
    manifest = json.loads(mpath.read_text())
    manifest["files"] = {p.name: {"size": p.stat().st_size,
                                  "sha256": hashlib.sha256(p.read_bytes()).hexdigest()}
                         for p in sorted(run.iterdir())
                         if p.name != "compact.json" and p.is_file()}
    mpath.write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")


def edit_manifest(run: Path, **changes) -> None:
    mpath = run / "compact.json"
    manifest = json.loads(mpath.read_text())
    manifest.update(changes)
    mpath.write_text(json.dumps(manifest))


def load_frames(run: Path) -> dict[str, np.ndarray]:
    with np.load(run / "frames.npz") as z:
        return {n: z[n] for n in z.files}


def save_frames(run: Path, arrays: dict[str, np.ndarray], allow_pickle: bool = False) -> None:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    (run / "frames.npz").write_bytes(buf.getvalue())
    rehash(run)


def refused_and_kept(env: Env, docs: Path, *names) -> Result:
    """``report paper`` from the gallery alone: refused naming ``names``, ``docs`` kept."""
    before = tree(docs)
    r = env.report(docs)
    assert_refused(r, *names)
    assert tree(docs) == before
    assert not (env.tmp / "no-cache").exists()
    assert sorted(p.name for p in docs.iterdir()) == ["paper"]  # no building leftovers
    return r


# ----------------------------------------------------------------------------- pA: the folder
def test_pA_extra_file_in_a_compact_run(env):
    docs = env.gallery_copy()
    (env.run_dir(docs) / "notes.txt").write_text("mine\n")
    refused_and_kept(env, docs, env.run_dir(docs), "notes.txt")


def test_pA_extra_file_vouched_for_by_compact_json(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    (run / "notes.txt").write_text("mine\n")
    rehash(run)
    refused_and_kept(env, docs, run / "notes.txt", "not part of a paper gallery")


def test_pA_missing_vouched_file(env):
    docs = env.gallery_copy()
    (env.run_dir(docs) / "metrics.json").unlink()
    refused_and_kept(env, docs, env.run_dir(docs), "metrics.json")


def test_pA_missing_required_file_not_vouched(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    (run / "timeseries.csv").unlink()
    rehash(run)
    refused_and_kept(env, docs, run, "timeseries.csv")


def test_pA_missing_compact_json_in_a_present_run_folder(env):
    docs = env.gallery_copy()
    (env.run_dir(docs) / "compact.json").unlink()
    refused_and_kept(env, docs, env.run_dir(docs), "compact.json")


def test_pA_compact_json_is_a_folder(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    (run / "compact.json").unlink()
    (run / "compact.json").mkdir()
    refused_and_kept(env, docs, run, "compact.json")


def test_pA_symlink_with_the_vouched_bytes(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    elsewhere = env.tmp / "meta-elsewhere.json"
    shutil.copy(run / "meta.json", elsewhere)
    (run / "meta.json").unlink()
    (run / "meta.json").symlink_to(elsewhere)
    refused_and_kept(env, docs, run / "meta.json", "symlink")


def test_pA_subfolder_in_a_compact_run(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    (run / "snapshots").mkdir()
    (run / "snapshots" / "x.npz").write_bytes(b"\0")
    refused_and_kept(env, docs, run / "snapshots", "folder")


def test_pA_run_folder_is_a_symlink_to_a_valid_run(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    real = env.tmp / "real-run"
    shutil.move(run, real)
    run.symlink_to(real, target_is_directory=True)
    refused_and_kept(env, docs, run, "symlink")


@pytest.mark.parametrize("text, why", [
    ("{not json", "unreadable"),
    ("[1, 2, 3]", "not a compact run of format 1"),
    (b"\xff\xfe\x00garbage", "unreadable"),
])
def test_pA_compact_json_not_json_or_not_an_object(env, text, why):
    docs = env.gallery_copy()
    m = env.run_dir(docs) / "compact.json"
    m.write_bytes(text) if isinstance(text, bytes) else m.write_text(text)
    refused_and_kept(env, docs, m, why)


def test_pA_compact_json_of_another_format(env):
    docs = env.gallery_copy()
    edit_manifest(env.run_dir(docs), format=2)
    refused_and_kept(env, docs, env.run_dir(docs) / "compact.json", "format 1")


def test_pA_compact_json_naming_another_key(env):
    docs = env.gallery_copy()
    edit_manifest(env.run_dir(docs, 0), key=env.keys[1])
    refused_and_kept(env, docs, env.run_dir(docs) / "compact.json", env.keys[1], env.keys[0])


def test_pA_another_runs_compact_folder_under_this_key(env):
    """A run's whole compact folder copied under another declared key: its key says so."""
    docs = env.gallery_copy()
    a, b = env.run_dir(docs, 0), env.run_dir(docs, 1)
    shutil.rmtree(a)
    shutil.copytree(b, a)
    refused_and_kept(env, docs, a / "compact.json", env.keys[1])


@pytest.mark.parametrize("field, value", [
    ("files", ["config.json"]),
    ("files", {"config.json": "0" * 64}),
    ("files", {"config.json": {"size": "1591", "sha256": "x"}}),
    ("frame_times", "0, 0.02"),
    ("frame_times", [0.0, "nan"]),
    ("raster_shape", "5x5"),
    ("label", 7),
])
def test_pA_compact_json_with_fields_of_the_wrong_type(env, field, value):
    docs = env.gallery_copy()
    edit_manifest(env.run_dir(docs), **{field: value})
    refused_and_kept(env, docs, env.run_dir(docs) / "compact.json")


def test_pA_compact_json_vouching_for_a_path_outside_the_folder(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    manifest = json.loads((run / "compact.json").read_text())
    manifest["files"]["../../README.md"] = manifest["files"]["meta.json"]
    (run / "compact.json").write_text(json.dumps(manifest))
    refused_and_kept(env, docs, run, "README.md")


def _symlinked(run: Path) -> str:
    (run.parent / "meta-elsewhere.json").write_bytes((run / "meta.json").read_bytes())
    (run / "meta.json").unlink()
    (run / "meta.json").symlink_to(run.parent / "meta-elsewhere.json")
    return "meta.json: a symlink"


def _nested(run: Path) -> str:
    (run / "snapshots").mkdir()
    return "snapshots: a folder"


def _vouched_extra(run: Path) -> str:
    (run / "notes.txt").write_text("mine\n")
    rehash(run)
    return "notes.txt: not a file of a compact run"


def _unvouched_extra(run: Path) -> str:
    (run / "notes.txt").write_text("mine\n")
    return "files differ from compact.json (extra ['notes.txt']"


@pytest.mark.parametrize("damage", [_symlinked, _nested, _vouched_extra, _unvouched_extra])
def test_pA_read_compact_refuses_the_folder_by_itself(env, damage):
    """The API's reader (what the committed-gallery test and the build call) refuses the
    damaged folder on its own, with the file named, as the gallery check does before it."""
    from sphval.io.compact import read_compact
    from sphval.io.rundir import RunDirError

    docs = env.gallery_copy()
    run = env.run_dir(docs)
    why = damage(run)
    with pytest.raises(RunDirError, match="^" + re.escape(str(run))) as err:
        read_compact(run, env.keys[0])
    assert why in str(err.value) and "\n" not in str(err.value)


def test_pA_the_api_refuses_in_one_line_too(env):
    import sphval

    docs = env.gallery_copy()
    run = env.run_dir(docs)
    _edit_json(run / "config.json", dx=-0.02)
    before = tree(docs)
    with pytest.raises(sphval.SphvalError, match="config.json") as err:
        sphval.report("paper", results=env.tmp / "no-cache", out=docs)
    assert "\n" not in str(err.value)
    assert tree(docs) == before


# ----------------------------------------------------------------------------- pB: frames.npz
def test_pB_frames_not_an_archive(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    (run / "frames.npz").write_bytes(b"PK\x03\x04 not really a zip")
    rehash(run)
    refused_and_kept(env, docs, run / "frames.npz")


def test_pB_frames_a_bare_npy_not_an_npz(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    buf = io.BytesIO()
    np.save(buf, np.zeros(3))
    (run / "frames.npz").write_bytes(buf.getvalue())
    rehash(run)
    refused_and_kept(env, docs, run / "frames.npz")


def test_pB_frames_with_a_pickled_array(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    arrays = load_frames(run)
    arrays["outside"] = np.array([{"evil": 1}] * len(arrays["t"]), dtype=object)
    save_frames(run, arrays)
    refused_and_kept(env, docs, run / "frames.npz")


def test_pB_frames_missing_an_array(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    arrays = load_frames(run)
    del arrays["outside"]
    save_frames(run, arrays)
    refused_and_kept(env, docs, run / "frames.npz", "outside")


def test_pB_frames_with_an_extra_array(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    arrays = load_frames(run)
    arrays["payload"] = np.zeros(4)
    save_frames(run, arrays)
    refused_and_kept(env, docs, run / "frames.npz", "payload")


def test_pB_wet_bits_of_the_wrong_dtype(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    arrays = load_frames(run)
    arrays["wet_bits"] = arrays["wet_bits"].astype(np.float64)
    save_frames(run, arrays)
    refused_and_kept(env, docs, run / "frames.npz", "wet_bits")


def test_pB_wet_bits_row_too_short(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    arrays = load_frames(run)
    arrays["wet_bits"] = arrays["wet_bits"][:, :-2]
    save_frames(run, arrays)
    refused_and_kept(env, docs, run / "frames.npz", "wet_bits")


def test_pB_wet_bits_fewer_rows_than_frames(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    arrays = load_frames(run)
    arrays["wet_bits"] = arrays["wet_bits"][:-1]
    save_frames(run, arrays)
    refused_and_kept(env, docs, run / "frames.npz", "wet_bits")


def test_pB_speed_of_the_wrong_shape(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    arrays = load_frames(run)
    arrays["speed_q"] = arrays["speed_q"][:, :, :-1]
    save_frames(run, arrays)
    refused_and_kept(env, docs, run / "frames.npz", "speed_q")


def test_pB_a_3d_raster_in_a_2d_run(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    arrays = load_frames(run)
    nx, nz = (int(v) for v in arrays["shape"])
    arrays["shape"] = np.array([nx, 1, nz], dtype=np.int64)
    arrays["speed_q"] = arrays["speed_q"][:, :, None, :]
    save_frames(run, arrays)
    edit_manifest(run, raster_shape=[nx, 1, nz])
    rehash(run)
    refused_and_kept(env, docs, run / "frames.npz", "3D raster in a 2D run")


def test_pB_a_raster_not_of_the_runs_tank(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    arrays = load_frames(run)
    nx, nz = (int(v) for v in arrays["shape"])
    arrays["shape"] = np.array([nz, nx], dtype=np.int64)  # same cells, transposed
    arrays["speed_q"] = np.swapaxes(arrays["speed_q"], 1, 2)
    save_frames(run, arrays)
    edit_manifest(run, raster_shape=[nz, nx])
    rehash(run)
    refused_and_kept(env, docs, run / "frames.npz", "raster")


def test_pB_a_cell_other_than_the_runs_dx(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    arrays = load_frames(run)
    arrays["cell"] = np.array(0.01)
    save_frames(run, arrays)
    refused_and_kept(env, docs, run / "frames.npz", "cell")


@pytest.mark.parametrize("bad", [np.nan, np.inf, -1.0])
def test_pB_a_frame_time_that_is_not_a_time(env, bad):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    arrays = load_frames(run)
    arrays["t"] = arrays["t"].copy()
    arrays["t"][1] = bad
    save_frames(run, arrays)
    refused_and_kept(env, docs, run / "frames.npz", "time")


def test_pB_frame_times_other_than_compact_json_says(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    arrays = load_frames(run)
    arrays["t"] = arrays["t"] + 0.005
    save_frames(run, arrays)
    refused_and_kept(env, docs, run / "frames.npz", "frame_times")


def test_pB_frames_absent_though_compact_json_lists_frame_times(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    (run / "frames.npz").unlink()
    rehash(run)
    refused_and_kept(env, docs, run / "frames.npz")


def test_pB_negative_outside_count(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    arrays = load_frames(run)
    arrays["outside"] = -np.ones_like(arrays["outside"])
    save_frames(run, arrays)
    refused_and_kept(env, docs, run / "frames.npz", "outside")


def test_pB_speed_scale_not_finite(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    arrays = load_frames(run)
    arrays["speed_scale"] = np.full_like(arrays["speed_scale"], np.nan)
    save_frames(run, arrays)
    refused_and_kept(env, docs, run / "frames.npz", "speed_scale")


# ----------------------------------------------------------------------------- pC: the run's files
def _edit_json(path: Path, **changes) -> None:
    data = json.loads(path.read_text())
    data.update(changes)
    path.write_text(json.dumps(data, indent=1))
    rehash(path.parent)


def test_pC_config_failing_the_schema(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    _edit_json(run / "config.json", dx=-0.02)
    refused_and_kept(env, docs, run / "config.json", "dx")


def test_pC_config_with_an_unknown_key(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    _edit_json(run / "config.json", warp_drive=1)
    refused_and_kept(env, docs, run / "config.json", "warp_drive")


@pytest.mark.parametrize("name", ["config.json", "meta.json", "metrics.json"])
@pytest.mark.parametrize("text", ["{truncated", "[1, 2]", "null"])
def test_pC_json_file_not_json_or_not_an_object(env, name, text):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    (run / name).write_text(text)
    rehash(run)
    refused_and_kept(env, docs, run / name)


def test_pC_meta_of_a_failed_run(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    _edit_json(run / "meta.json", status="failed", reason="blew up")
    refused_and_kept(env, docs, run / "meta.json", "failed")


def test_pC_meta_with_a_number_that_is_text(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    _edit_json(run / "meta.json", wall_time_s="fast")
    refused_and_kept(env, docs, run / "meta.json", "wall_time_s")


def test_pC_meta_with_an_execution_that_is_not_an_object(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    _edit_json(run / "meta.json", execution=[1])
    refused_and_kept(env, docs, run / "meta.json", "execution")


def test_pC_metrics_of_another_case(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    _edit_json(run / "metrics.json", case="wet-bed")
    refused_and_kept(env, docs, run / "metrics.json", "wet-bed")


def test_pC_timeseries_not_numeric(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    lines = (run / "timeseries.csv").read_text().splitlines()
    head = lines[0].split(",")
    row = lines[2].split(",")
    row[head.index("x_front_m")] = "far"
    lines[2] = ",".join(row)
    (run / "timeseries.csv").write_text("\n".join(lines) + "\n")
    rehash(run)
    refused_and_kept(env, docs, run / "timeseries.csv", "x_front_m")


def test_pC_timeseries_going_backwards(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    lines = (run / "timeseries.csv").read_text().splitlines()
    lines[1], lines[3] = lines[3], lines[1]
    (run / "timeseries.csv").write_text("\n".join(lines) + "\n")
    rehash(run)
    refused_and_kept(env, docs, run / "timeseries.csv", "backwards")


def test_pC_timeseries_without_the_front_the_page_draws(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    lines = (run / "timeseries.csv").read_text().splitlines()
    lines[0] = lines[0].replace("x_front_m,", "x_front_renamed,", 1)
    (run / "timeseries.csv").write_text("\n".join(lines) + "\n")
    rehash(run)
    refused_and_kept(env, docs, run / "timeseries.csv", "x_front_m")


def test_pC_timeseries_binary(env):
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    (run / "timeseries.csv").write_bytes(b"\x00\xff" * 100)
    rehash(run)
    refused_and_kept(env, docs, run / "timeseries.csv")


# ----------------------------------------------------------------------------- pD: the output
def test_pD_out_is_a_file(env):
    out = env.tmp / "out.txt"
    out.write_text("mine\n")
    r = env.report(out, env.shared.results)
    assert_refused(r, "--out", out)
    assert out.read_text() == "mine\n"


def test_pD_out_is_not_writable(env, monkeypatch):
    docs = env.gallery_copy()
    before = tree(docs)
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, m, **k: False if str(p).startswith(str(env.tmp))
                        else real(p, m, **k))
    r = env.report(docs, env.shared.results)
    assert_refused(r, "--out", "not writable")
    assert tree(docs) == before


def test_pD_out_paper_is_a_file(env):
    docs = env.tmp / "docs"
    docs.mkdir()
    (docs / "paper").write_text("mine\n")
    r = env.report(docs, env.shared.results)
    assert_refused(r, docs / "paper")
    assert (docs / "paper").read_text() == "mine\n"
    assert sorted(p.name for p in docs.iterdir()) == ["paper"]


@pytest.mark.parametrize("foreign, named", [
    ("notes.txt", "notes.txt"), ("figures/notes.txt", "figures/notes.txt"),
    ("runs/notes.txt", "runs/notes.txt"),
    ("runs/0123456789abcdef/notes.txt", "runs/0123456789abcdef/notes.txt"),
    ("figures/sub/a.png", "figures/sub")])
def test_pD_foreign_files_in_the_gallery_are_refused_not_deleted(env, foreign, named):
    """Anything a build does not write, at any depth (an undeclared run folder of compact
    files is a build's: an older declaration's, dropped by the rebuild)."""
    docs = env.gallery_copy()
    p = docs / "paper" / foreign
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text("mine\n")
    before = tree(docs)
    r = env.report(docs, env.shared.results)
    assert_refused(r, f"{docs / 'paper' / named}: ", "not replaced")
    assert tree(docs) == before


def test_pD_an_undeclared_run_of_an_older_declaration_is_dropped(env):
    docs = env.gallery_copy()
    old = docs / "paper" / "runs" / "0123456789abcdef"
    shutil.copytree(env.run_dir(docs), old)
    r = env.report(docs)
    assert r.rc == 0, r.err
    assert tree(docs) == tree(env.shared.gallery)


def test_pD_a_folder_that_is_not_a_gallery_is_not_replaced(env):
    """OUT/paper holding only a README.md of its own (no gallery.json): not sphval's."""
    docs = env.tmp / "docs"
    (docs / "paper").mkdir(parents=True)
    (docs / "paper" / "README.md").write_text("# my own page\n")
    r = env.report(docs, env.shared.results)
    assert_refused(r, docs / "paper", "gallery.json")
    assert (docs / "paper" / "README.md").read_text() == "# my own page\n"
    assert sorted(p.name for p in docs.iterdir()) == ["paper"]


def test_pD_a_symlink_in_the_gallery_is_refused_not_followed(env):
    docs = env.gallery_copy()
    target = env.tmp / "precious"
    target.mkdir()
    (target / "keep.txt").write_text("mine\n")
    (docs / "paper" / "figures" / "link.png").symlink_to(target / "keep.txt")
    before = tree(docs)
    r = env.report(docs, env.shared.results)
    assert_refused(r, "link.png")
    assert tree(docs) == before and (target / "keep.txt").read_text() == "mine\n"


def test_pD_a_build_failing_halfway_keeps_the_previous_gallery(env):
    """The first declared run is copied into the new gallery, the second is refused: the
    previous gallery stays byte for byte and no building folder is left."""
    docs = env.gallery_copy()
    run = env.run_dir(docs, 1)
    _edit_json(run / "config.json", dx="0.02")
    refused_and_kept(env, docs, run / "config.json")


def test_pD_a_full_disk_while_drawing_keeps_the_previous_gallery(env, monkeypatch):
    """The disk fills while the figures are drawn, after every run was written into the
    new gallery: the previous one stays byte for byte, no building folder is left."""
    docs = env.gallery_copy()
    before = tree(docs)
    from sphval.report.paper import figures

    def full(fig, path):
        assert (path.parent.parent / "runs").is_dir()  # halfway: the runs are in
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(figures, "save_figure", full)
    r = env.report(docs, env.shared.results)
    assert_refused(r, "No space left")
    assert tree(docs) == before
    assert sorted(p.name for p in docs.iterdir()) == ["paper"]


def test_pD_a_failed_build_into_a_new_out_creates_nothing(env, monkeypatch):
    from sphval.report.paper import figures

    def full(fig, path):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(figures, "save_figure", full)
    out = env.tmp / "new" / "docs"
    r = env.report(out, env.shared.results)
    assert_refused(r, "No space left")
    assert not (env.tmp / "new").exists()


# ----------------------------------------------------------------------------- pE: the cache
def test_pE_results_is_a_file(env):
    res = env.tmp / "results.txt"
    res.write_text("mine\n")
    r = env.report(env.tmp / "docs", res)
    assert_refused(r, "--results", res)
    assert not (env.tmp / "docs").exists()


def _missing_listed(r: Result, key: str, why: str) -> None:
    assert "Traceback" not in r.err and r.rc == 2, r.err
    assert r.err_lines[-1].startswith("sphval: error: report paper: 1 of 2 declared runs are "
                                      "missing; nothing written"), r.err
    listed = [ln for ln in r.err_lines if key in ln]
    assert len(listed) == 1 and why in listed[0], r.err


def _corrupt(results: Path, key: str) -> None:
    ts = results / "runs" / key / "timeseries.csv"
    ts.write_text(ts.read_text().replace("0.1,", "0.2,", 1))


def _failed(results: Path, key: str) -> None:
    d = results / "runs" / key
    info = json.loads((d / "run.json").read_text())
    info.update(status="failed", reason="the sanity gate: energy grew by 9 %")
    (d / "run.json").write_text(json.dumps(info))
    meta = json.loads((d / "meta.json").read_text())
    meta.update(status="failed", reason="the sanity gate: energy grew by 9 %")
    (d / "meta.json").write_text(json.dumps(meta))
    rundir.write_marker(d, key, rundir.FAILED)


@pytest.mark.parametrize("damage, why", [(_corrupt, "corrupt in the cache"),
                                         (_failed, "failed in the cache: the sanity gate")])
def test_pE_a_damaged_or_failed_cache_run_is_missing_with_its_reason(env, damage, why):
    res = env.results_copy()
    damage(res, env.keys[0])
    out = env.tmp / "out"
    r = env.report(out, res)
    _missing_listed(r, env.keys[0], why)
    assert not out.exists()


@pytest.mark.parametrize("damage, why", [(_corrupt, "corrupt in the cache"),
                                         (_failed, "failed in the cache")])
def test_pE_allow_missing_draws_without_the_damaged_run(env, damage, why):
    res = env.results_copy()
    damage(res, env.keys[0])
    out = env.tmp / "out"
    r = env.report(out, res, "--allow-missing")
    assert r.rc == 0, r.err
    gallery = out / "paper"
    assert not (gallery / "runs" / env.keys[0]).exists()
    assert (gallery / "runs" / env.keys[1] / "compact.json").is_file()
    manifest = json.loads((gallery / "gallery.json").read_text())
    assert manifest["runs"][env.keys[0]]["present"] is False
    assert manifest["runs"][env.keys[1]]["present"] is True
    text = (gallery / "README.md").read_text()
    assert "Incomplete: 1 of 2" in text
    assert f"missing: {why}" in text and f"[{env.keys[0]}](runs/" not in text


def test_pE_a_damaged_cache_run_is_taken_from_the_gallery(env):
    """The cache's copy is damaged, the committed gallery holds the run: the gallery's
    verified compact run is drawn and the page is the same as before."""
    res = env.results_copy()
    _corrupt(res, env.keys[0])
    docs = env.gallery_copy()
    r = env.report(docs, res)
    assert r.rc == 0, r.err
    assert tree(docs) == tree(env.shared.gallery)


# ----------------------------------------------------------------------------- pF: rebuilds
def test_pF_twice_from_the_cache_is_byte_identical(env):
    out = env.tmp / "out"
    assert env.report(out, env.shared.results).rc == 0
    first = tree(out)
    assert env.report(out, env.shared.results).rc == 0
    assert tree(out) == first == tree(env.shared.gallery)


def test_pF_from_the_gallery_alone_is_identical(env):
    docs = env.gallery_copy()
    r = env.report(docs)
    assert r.rc == 0, r.err
    assert tree(docs) == tree(env.shared.gallery)
    assert not (env.tmp / "no-cache").exists()


def test_pF_the_cache_wins_over_the_gallery(env):
    """A run in the cache and in the old gallery: the cache's (the full run the compact
    form is made from) is drawn, and replaces a gallery copy that differs (here: a valid,
    consistently edited wall time)."""
    docs = env.gallery_copy()
    run = env.run_dir(docs)
    _edit_json(run / "meta.json", wall_time_s=12345.0)
    r = env.report(docs)  # the edited copy is a valid compact run: drawn from the gallery
    assert r.rc == 0, r.err
    assert "3.43 h" in (docs / "paper" / "README.md").read_text()
    r = env.report(docs, env.shared.results)
    assert r.rc == 0, r.err
    assert tree(docs) == tree(env.shared.gallery)

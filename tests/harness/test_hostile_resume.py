"""Hostile cases of checkpoint and resume (issue 30, item 7), through the command line.

Case ids ``cR-...``. A refused input asserts, as tests/harness/test_hostile.py does: exit
status 2, one line on stderr naming the problem, no traceback, and nothing written or
destroyed in the case's folder (the checkpoint included). The refusals run no simulation:
one interrupted run is made per module (checkpoint at every step, Ctrl-C right after the
third) and copied where a case changes it. The legitimate resumes (after Ctrl-C, after a
real kill -9, a sweep after an interrupt) assert the uninterrupted run's files, byte for
byte.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
from test_hostile import _leftovers, assert_refused, cli, tree

from sphval import api
from sphval.solver import checkpoint as ck
from sphval.solver.checkpoint import Checkpoints

RUN = ["dry-bed-1", "--dx", "0.02", "--t-end", "0.02"]
SWEEP = 'name = "tiny"\n[base]\ncase = "dry-bed-1"\ndx = 0.02\nt_end = 0.005\n'
SAME = ["config.json", "timeseries.csv", "snapshots/snapshot_0000.npz",
        "snapshots/snapshot_0000.vtu", "snapshots/snapshots.pvd"]


def _interrupt_after(n: int):
    """A Checkpoints.save that raises KeyboardInterrupt (Ctrl-C) once ``n`` are on disk."""
    save = Checkpoints.save

    def interrupting(self, loop):
        save(self, loop)
        if self.written >= n:
            raise KeyboardInterrupt

    return interrupting


@dataclass
class Material:
    ref: Path  # the uninterrupted run
    cut: Path  # a folder holding the interrupted run's checkpoint (.run.checkpoint)


@pytest.fixture(scope="module")
def material(tmp_path_factory) -> Material:
    root = tmp_path_factory.mktemp("resume-material")
    r = cli("run", *RUN, "--out", root / "ref", "--checkpoint-s", "0")
    assert r.rc == 0, r.err
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SPHVAL_CHECKPOINT_S", "1e-9")  # a checkpoint at every step:
        mp.setattr(ck, "COST_FACTOR", 0.0)  # ... not held back by the last one's write time
        mp.setattr(Checkpoints, "save", _interrupt_after(3))
        r = cli("run", *RUN, "--out", root / "cut" / "run")
    assert r.rc == 130 and "--resume" in r.err, r.err
    assert sorted(p.name for p in (root / "cut").iterdir()) == [".run.checkpoint"]
    return Material(root / "ref", root / "cut")


@pytest.fixture
def case(tmp_path, material, monkeypatch):
    """A copy of the interrupted run's folder; returns (folder, out)."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("SPHVAL_CHECKPOINT_S", raising=False)
    folder = tmp_path / "cut"
    shutil.copytree(material.cut, folder)
    return folder, folder / "run"


def _file(folder: Path) -> Path:
    return folder / ".run.checkpoint" / "loop.ckpt"


def _same_as_ref(material: Material, out: Path) -> None:
    for name in SAME:
        assert (out / name).read_bytes() == (material.ref / name).read_bytes(), name
    meta = json.loads((out / "meta.json").read_text())
    ref = json.loads((material.ref / "meta.json").read_text())
    for key in ("n_steps", "t_reached_s", "n_pair_builds", "dt_limit_counts", "sanity", "status"):
        assert meta[key] == ref[key], key


def _refused(folder: Path, argv, *names) -> None:
    before = tree(folder)
    assert_refused(cli(*argv), *names)
    assert tree(folder) == before


# ----------------------------------------------------------------------------- resumes
def test_cR_resume_after_interrupt_gives_the_uninterrupted_files(material, case):
    folder, out = case
    r = cli("run", *RUN, "--out", out, "--resume")
    assert r.rc == 0, r.err
    assert "resumed at step 3" in r.out
    _same_as_ref(material, out)
    meta = json.loads((out / "meta.json").read_text())
    assert meta["execution"]["checkpoints"]["resumed_from_step"] == [3]
    assert sorted(p.name for p in folder.iterdir()) == ["run"]  # the checkpoint is spent
    assert _leftovers(folder) == []


def test_cR_kill_9_mid_run_then_resume(tmp_path):
    """A real kill -9 of a run that has written a checkpoint; --resume then writes the
    uninterrupted run's files and removes the orphaned building folder."""
    longer = [*RUN[:-1], "0.06"]  # ~360 steps: the kill lands well inside the loop
    ref = tmp_path / "ref"
    assert cli("run", *longer, "--out", ref, "--checkpoint-s", "0").rc == 0
    folder = tmp_path / "cut"
    folder.mkdir()
    out = folder / "run"
    env = {**os.environ, "SPHVAL_CHECKPOINT_S": "1e-9", "NUMBA_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "sphval", "run", *longer, "--out", str(out)],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while not _file(folder).is_file() and proc.poll() is None:
            assert time.monotonic() < deadline, "no checkpoint within 120 s"
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    if proc.returncode != -signal.SIGKILL or out.exists() or not _file(folder).is_file():
        pytest.skip("the run ended before it could be killed (a loaded machine)")
    assert [p.name for p in folder.iterdir() if ".building-" in p.name]  # orphaned by the kill
    r = cli("run", *longer, "--out", out, "--resume")
    assert r.rc == 0, r.err
    _same_as_ref(Material(ref, folder), out)
    assert _leftovers(folder) == [] and sorted(p.name for p in folder.iterdir()) == ["run"]


def test_cR_sweep_after_interrupt_continues_from_the_checkpoint(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    toml = tmp_path / "tiny.toml"
    toml.write_text(SWEEP)
    r = cli("sweep", toml, "--results", tmp_path / "ref", "--jobs", "1", "--no-report")
    assert r.rc == 0, r.err
    monkeypatch.setenv("SPHVAL_CHECKPOINT_S", "1e-9")  # a checkpoint at every step
    monkeypatch.setattr(ck, "COST_FACTOR", 0.0)
    with monkeypatch.context() as mp:
        mp.setattr(Checkpoints, "save", _interrupt_after(4))
        r = cli("sweep", toml, "--results", tmp_path / "res", "--jobs", "1", "--no-report")
    assert r.rc == 130, r.err
    [kept] = (tmp_path / "res" / "runs").glob("*.checkpoint")
    key = kept.name.split(".")[0]
    r = cli("sweep", toml, "--results", tmp_path / "res", "--jobs", "1", "--no-report")
    assert r.rc == 0, r.err
    run, ref = tmp_path / "res" / "runs" / key, tmp_path / "ref" / "runs" / key
    for name in ("config.json", "timeseries.csv", "snapshots/snapshot_0000.npz"):
        assert (run / name).read_bytes() == (ref / name).read_bytes(), name
    meta = json.loads((run / "meta.json").read_text())
    assert meta["execution"]["checkpoints"]["resumed_from_step"] == [4]
    assert not kept.exists() and _leftovers(tmp_path / "res") == []


def test_cR_sweep_with_a_damaged_checkpoint_starts_over(tmp_path, monkeypatch):
    """The sweep's resume is automatic: a checkpoint it cannot use is named on one line,
    removed, and the run starts from t = 0."""
    monkeypatch.chdir(tmp_path)
    toml = tmp_path / "tiny.toml"
    toml.write_text(SWEEP)
    r = cli("sweep", toml, "--dry-run", "--results", tmp_path / "res")
    key = next(w for w in r.out.split() if len(w) == 16 and all(c in "0123456789abcdef" for c in w))
    bad = tmp_path / "res" / "runs" / f"{key}.checkpoint" / "loop.ckpt"
    bad.parent.mkdir(parents=True)
    bad.write_bytes(b"garbage" * 100)
    r = cli("sweep", toml, "--results", tmp_path / "res", "--jobs", "1", "--no-report")
    assert r.rc == 0, r.err
    [line] = [ln for ln in r.err.splitlines() if "checkpoint" in ln]
    assert "not a sphval checkpoint" in line and "from the start" in line
    assert not bad.parent.exists()
    meta = json.loads((tmp_path / "res" / "runs" / key / "meta.json").read_text())
    assert meta["status"] == "completed" and meta["execution"]["checkpoints"]["resumed_from_step"] == []


# ----------------------------------------------------------------------------- refusals
def test_cR_resume_without_a_checkpoint(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _refused(tmp_path, ["run", *RUN, "--out", tmp_path / "new", "--resume"], "no checkpoint",
             "--out")
    assert list(tmp_path.iterdir()) == []


def test_cR_resume_of_a_completed_run(material, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(material.ref, out)
    _refused(tmp_path, ["run", *RUN, "--out", out, "--resume", "--replace"], "no checkpoint")
    _refused(tmp_path, ["run", *RUN, "--out", out, "--resume"], "not empty")


@pytest.mark.parametrize("damage, words", [
    ("truncated", "truncated or damaged"),
    ("flipped", "truncated or damaged"),
    ("garbage", "not a sphval checkpoint"),
    ("empty", "not a sphval checkpoint"),
    ("header", "header does not parse"),
    ("format", "format 999"),
    ("directory", "is a directory"),
])
def test_cR_damaged_checkpoint(case, damage, words):
    folder, out = case
    f = _file(folder)
    data = f.read_bytes()
    if damage == "truncated":
        f.write_bytes(data[: len(data) // 2])
    elif damage == "flipped":
        f.write_bytes(data[:-20] + bytes([data[-20] ^ 0x40]) + data[-19:])
    elif damage == "garbage":
        f.write_bytes(os.urandom(4096))
    elif damage == "empty":
        f.write_bytes(b"")
    elif damage == "header":
        f.write_bytes(ck.MAGIC + b"{oops\n" + data[len(ck.MAGIC):])
    elif damage == "format":
        f.write_bytes(data.replace(f'"format": {ck.FORMAT}'.encode(), b'"format": 999', 1))
    else:
        f.unlink()
        f.mkdir()
    _refused(folder, ["run", *RUN, "--out", out, "--resume"], words)


@pytest.mark.parametrize("change, named", [
    (["--dx", "0.025"], "dx"),
    (["--t-end", "0.03"], "t_end"),
    (["--set", "cs=0.2"], "cs"),
    (["--scheme", "paper"], "another configuration"),
])
def test_cR_checkpoint_of_another_configuration(case, change, named):
    folder, out = case
    argv = ["run", "dry-bed-1", "--dx", "0.02", "--t-end", "0.02", *change]
    _refused(folder, argv + ["--out", out, "--resume"], "another configuration", named)


def test_cR_checkpoint_of_another_backend(case):
    folder, out = case
    _refused(folder, ["run", *RUN, "--out", out, "--resume", "--backend", "numpy"],
             "numba backend", "--backend numba")


def test_cR_checkpoint_of_another_code_version(case, monkeypatch):
    folder, out = case
    monkeypatch.setattr(ck, "solver_sha256", lambda: "0" * 64)
    _refused(folder, ["run", *RUN, "--out", out, "--resume"], "another version")


def test_cR_checkpoint_with_a_changed_snapshot(case):
    folder, out = case
    snap = folder / ".run.checkpoint" / "snapshots" / "snapshot_0000.npz"
    snap.write_bytes(snap.read_bytes()[:-1])
    _refused(folder, ["run", *RUN, "--out", out, "--resume"], "snapshot_0000.npz")
    snap.unlink()
    _refused(folder, ["run", *RUN, "--out", out, "--resume"], "snapshot_0000.npz")


def test_cR_checkpoint_still_being_written(case):
    """A checkpoint whose writer is a live process on this host is not resumed."""
    folder, out = case
    f = _file(folder)
    live = subprocess.Popen(["sleep", "60"])
    try:
        header = ck.read_header(f)
        data = f.read_bytes()
        f.write_bytes(data.replace(f'"pid": {header["pid"]}'.encode(), f'"pid": {live.pid}'.encode(), 1))
        _refused(folder, ["run", *RUN, "--out", out, "--resume"], "still running", str(live.pid))
    finally:
        live.kill()
        live.wait()


def test_cR_fresh_run_over_a_checkpoint_is_refused(case):
    folder, out = case
    _refused(folder, ["run", *RUN, "--out", out], "has a checkpoint", "--resume")
    _refused(folder, ["run", *RUN, "--out", out, "--replace"], "has a checkpoint")


def test_cR_checkpoint_folder_that_is_a_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / ".run.checkpoint").write_text("mine\n")
    for extra in ([], ["--resume"]):
        _refused(tmp_path, ["run", *RUN, "--out", tmp_path / "run", *extra],
                 "not a checkpoint folder")


@pytest.mark.parametrize("value", ["-1", "nan", "inf", "1e999"])
def test_cR_bad_checkpoint_interval(tmp_path, monkeypatch, value):
    monkeypatch.chdir(tmp_path)
    _refused(tmp_path, ["run", *RUN, "--out", tmp_path / "run", "--checkpoint-s", value],
             "checkpoint interval")
    monkeypatch.setenv("SPHVAL_CHECKPOINT_S", value)
    _refused(tmp_path, ["run", *RUN, "--out", tmp_path / "run"], "checkpoint interval")
    monkeypatch.setenv("SPHVAL_CHECKPOINT_S", "soon")
    _refused(tmp_path, ["run", *RUN, "--out", tmp_path / "run"], "SPHVAL_CHECKPOINT_S")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kwargs, words", [
    ({"resume": True}, "needs --out"),
    ({"resume": "yes", "out": "x"}, "resume"),
    ({"checkpoint_s": -5.0, "out": "x"}, "checkpoint interval"),
])
def test_cR_api_refuses_as_the_command_line(tmp_path, monkeypatch, kwargs, words):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))  # out=None would make its folder here
    with pytest.raises(api.SphvalError, match=words) as info:
        api.run("dry-bed-1", dx=0.02, t_end=0.02, **kwargs)
    assert "\n" not in str(info.value)
    assert list(tmp_path.iterdir()) == []

"""A corpus of hostile inputs and faults (issue 11), walked through the command line.

Every case is one class of the issue (c1 destructive paths ... c9 numerical warnings) and
asserts, for refused input: exit status 2, exactly one line on stderr that names the bad
value, no traceback, nothing written in the case's folder, the shared results and an
unrelated file intact. Legitimate inputs assert correct handling instead. Most cases are
in-process calls of ``sphval.cli.main`` on tiny configurations or ``--dry-run``; the
concurrency and kill cases start real processes. One tiny swept experiment and one
``run --out`` directory are made once per module and copied where a case changes them.

The module runs against older code too (``PYTHONPATH=/path/to/old/checkout``): each case
then passes or fails on its own, which is how the before/after counts were taken.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from cli_harness import Result, assert_refused, cli, tree

REPO = Path(__file__).resolve().parents[2]
SPHVAL_ROOT = Path(__import__("sphval").__file__).resolve().parents[1]

TINY = """
name = "tiny"
description = "one tiny dry-bed run"
[base]
case = "dry-bed-1"
dx = 0.02
t_end = 0.005
"""


def tiny_toml(name="tiny", extra="", base="case = \"dry-bed-1\"\ndx = 0.02\nt_end = 0.005"):
    return f'name = "{name}"\n{extra}\n[base]\n{base}\n'


# ----------------------------------------------------------------------------- harness
def assert_no_traceback(r: Result) -> None:
    assert "Traceback" not in r.err and r.rc != "raised", r.err


class Env:
    """A case's own folder (checked for 'nothing written') beside the shared material."""

    def __init__(self, tmp: Path, shared: "Shared"):
        self.tmp = tmp
        self.shared = shared
        self.unrelated = tmp / "unrelated.txt"
        self.unrelated.write_text("not sphval's\n")
        self.before = None

    def file(self, name: str, text: str | bytes) -> Path:
        p = self.tmp / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(text) if isinstance(text, bytes) else p.write_text(text)
        return p

    def freeze(self) -> None:
        self.before = tree(self.tmp)

    def unchanged(self) -> None:
        assert tree(self.tmp) == self.before
        assert self.unrelated.read_text() == "not sphval's\n"

    def results_copy(self, name="res") -> Path:
        dst = self.tmp / name
        shutil.copytree(self.shared.results, dst, symlinks=True)
        return dst

    def run_copy(self, name="run") -> Path:
        dst = self.tmp / name
        shutil.copytree(self.shared.run, dst)
        return dst


@dataclass
class Shared:
    root: Path
    toml: Path
    results: Path
    run: Path
    results_tree: dict
    run_tree: dict

    def intact(self) -> None:
        assert tree(self.results) == self.results_tree
        assert tree(self.run) == self.run_tree


@pytest.fixture(scope="module")
def shared(tmp_path_factory) -> Shared:
    root = tmp_path_factory.mktemp("hostile-shared")
    toml = root / "tiny.toml"
    toml.write_text(TINY)
    r = cli("sweep", toml, "--results", root / "results", "--jobs", "1", "--no-report")
    assert r.rc == 0, r.err
    r = cli("run", "dry-bed-1", "--dx", "0.02", "--t-end", "0.005", "--out", root / "run")
    assert r.rc == 0, r.err
    return Shared(root, toml, root / "results", root / "run", tree(root / "results"),
                  tree(root / "run"))


@pytest.fixture
def env(tmp_path, shared, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("SPHVAL_MAX_PARTICLES", raising=False)
    e = Env(tmp_path, shared)
    yield e
    shared.intact()


def _key_dirs(results: Path) -> list[Path]:
    runs = results / "runs"
    return sorted(p for p in runs.iterdir() if p.is_dir() and "." not in p.name) if runs.is_dir() else []


def _leftovers(root: Path) -> list[str]:
    """Temporary or lock files sphval must not leave behind."""
    bad = []
    for p in root.rglob("*"):
        n = p.name
        if ".partial" in n or n.endswith(".lock") or ".building-" in n or ".old-" in n or n.endswith(".tmp"):
            bad.append(p.relative_to(root).as_posix())
    return bad


# ----------------------------------------------------------------------------- the corpus
CASES: list[tuple[str, object]] = []


def case(name: str):
    def register(fn):
        CASES.append((name, fn))
        return fn
    return register


def refused(name: str, argv, *names, files: dict | None = None):
    """A case: ``argv`` (may use {tmp}, {toml}, {results}, {run}) is refused naming ``names``."""
    def fn(env: Env):
        for fname, text in (files or {}).items():
            env.file(fname, text)
        env.freeze()
        args = [str(a).format(tmp=env.tmp, toml=env.shared.toml, results=env.shared.results,
                              run=env.shared.run) for a in argv]
        r = cli(*args)
        assert_refused(r, *[n.format(tmp=env.tmp) for n in names])
        env.unchanged()
    CASES.append((name, fn))


# ---- class 1: destructive path use (names are slugs; deletes stay inside the owned folder)
# names as written in TOML (so "a\\nb" is a name with a newline)
for i, bad in enumerate(["/tmp/hostile-victim", "../escape", "a/b", "my exp", ".", "..",
                         "a\\nb", "naïve", "-rf", "x" * 65]):
    refused(f"c1-experiment-name-{i}", ["sweep", "{tmp}/e.toml", "--results", "{tmp}/res", "--no-report"],
            "name", files={"e.toml": tiny_toml(name=bad)})
refused("c1-experiment-name-empty", ["sweep", "{tmp}/e.toml", "--dry-run"], "name",
        files={"e.toml": tiny_toml(name="")})
refused("c1-file-stem-not-a-slug", ["sweep", "{tmp}/bad name.toml", "--dry-run"], "bad name",
        files={"bad name.toml": '[base]\ncase = "dry-bed-1"\ndx = 0.02\nt_end = 0.005\n'})
for i, bad in enumerate(["{tmp}/victim", "../victim", "..", "a/b", ""]):
    refused(f"c1-report-name-{i}", ["report", bad, "--results", "{results}", "--out", "{tmp}/rep"],
            "report")


@case("c1-absolute-name-leaves-victim-folder-alone")
def _(env):
    victim = env.tmp / "victim"
    (victim / "figures").mkdir(parents=True)
    (victim / "figures" / "keep.png").write_bytes(b"precious")
    (victim / "index.html").write_text("mine")
    env.file("e.toml", tiny_toml(name=str(victim)))
    env.freeze()
    assert_refused(cli("sweep", env.tmp / "e.toml", "--results", env.tmp / "res"), "name")
    assert_refused(cli("report", victim, "--results", env.shared.results, "--out", env.tmp), "report")
    env.unchanged()


@case("c1-replace-refuses-a-folder-that-is-not-a-run")
def _(env):
    d = env.tmp / "mydata"
    d.mkdir()
    (d / "config.json").write_text("{}")
    (d / "thesis.tex").write_text("years of work")
    env.freeze()
    r = cli("run", "dry-bed-1", "--dx", "0.02", "--t-end", "0.005", "--out", d, "--replace")
    assert_refused(r, str(d.name))
    env.unchanged()


@case("c1-report-refuses-to-replace-a-folder-that-is-not-a-report")
def _(env):
    out = env.tmp / "rep"
    (out / "tiny").mkdir(parents=True)
    (out / "tiny" / "notes.txt").write_text("mine")
    env.freeze()
    r = cli("report", "tiny", "--results", env.shared.results, "--out", out)
    assert r.rc == 2 and "Traceback" not in r.err and len(r.err_lines) == 1, r.err
    assert "tiny" in r.err
    env.unchanged()


# ---- class 2: a failed rebuild keeps the last good report
def _good_report(env) -> Path:
    out = env.tmp / "rep"
    r = cli("report", "tiny", "--results", env.shared.results, "--out", out)
    assert r.rc == 0, r.err
    assert (out / "tiny" / "index.html").is_file()
    return out


def _failing_build(env, monkeypatch, exc):
    out = _good_report(env)
    import sphval.report.figures as F

    class Boom:
        def __init__(self, *a, **k):
            raise exc

    monkeypatch.setattr(F, "FigureWriter", Boom)
    env.freeze()
    return out


@case("c2-build-error-keeps-last-report")
def _(env, monkeypatch):
    _failing_build(env, monkeypatch, ValueError("unreadable snapshot"))
    r = cli("report", "tiny", "--results", env.shared.results, "--out", env.tmp / "rep")
    assert_no_traceback(r)
    assert r.rc != 0 and len(r.err_lines) == 1, r.err
    env.unchanged()


@case("c2-disk-full-during-build-keeps-last-report")
def _(env, monkeypatch):
    _failing_build(env, monkeypatch, OSError(errno.ENOSPC, "No space left on device"))
    r = cli("report", "tiny", "--results", env.shared.results, "--out", env.tmp / "rep")
    assert_refused(r, "No space left")
    env.unchanged()


@case("c2-interrupted-build-keeps-last-report")
def _(env, monkeypatch):
    _failing_build(env, monkeypatch, KeyboardInterrupt())
    r = cli("report", "tiny", "--results", env.shared.results, "--out", env.tmp / "rep")
    assert r.rc == 130 and "Traceback" not in r.err, r.err
    env.unchanged()


@case("c2-rebuild-replaces-the-whole-report")
def _(env):
    out = _good_report(env)
    stale = out / "tiny" / "figures" / "stale-from-last-time.png"
    stale.write_bytes(b"old")
    r = cli("report", "tiny", "--results", env.shared.results, "--out", out)
    assert r.rc == 0, r.err
    assert not stale.exists() and (out / "tiny" / "index.html").is_file()
    assert _leftovers(out) == []


# ---- class 3: a run is written into a fresh folder and appears only when complete
RUN = ["run", "dry-bed-1", "--dx", "0.02", "--t-end", "0.005"]


@case("c3-non-empty-out-is-refused")
def _(env):
    d = env.run_copy()
    env.freeze()
    assert_refused(cli(*RUN, "--out", d), "--out", "--replace")
    env.unchanged()


@case("c3-replace-leaves-no-old-files")
def _(env):
    d = env.run_copy()
    (d / "snapshots" / "snapshot_0099.npz").write_bytes(b"old snapshot")
    r = cli(*RUN, "--set", "cs=0.1", "--out", d, "--replace")
    assert r.rc == 0, r.err
    assert not (d / "snapshots" / "snapshot_0099.npz").exists()
    assert json.loads((d / "config.json").read_text())["cs"] == 0.1
    assert _leftovers(env.tmp) == []


@case("c3-out-is-a-file")
def _(env):
    env.file("out", "a file")
    env.freeze()
    assert_refused(cli(*RUN, "--out", env.tmp / "out"), "out", "not a directory")
    env.unchanged()


def _crashing_simulate(monkeypatch, exc):
    import sphval.io.runner as runner

    real = runner.simulate

    def crash(cfg, on_snapshot=None, progress=None, **kw):
        real(cfg, on_snapshot=on_snapshot, progress=progress, max_steps=3)  # writes snapshot 0
        raise exc

    monkeypatch.setattr(runner, "simulate", crash)


@case("c3-crash-mid-run-leaves-nothing")
def _(env, monkeypatch):
    _crashing_simulate(monkeypatch, OSError(errno.ENOSPC, "No space left on device"))
    env.freeze()
    r = cli(*RUN, "--out", env.tmp / "new")
    assert_refused(r, "No space left")
    env.unchanged()


@case("c3-crash-during-replace-keeps-old-run")
def _(env, monkeypatch):
    d = env.run_copy()
    _crashing_simulate(monkeypatch, OSError(errno.ENOSPC, "No space left on device"))
    env.freeze()
    assert_refused(cli(*RUN, "--out", d, "--replace"), "No space left")
    env.unchanged()


@case("c3-interrupt-mid-run-leaves-nothing")
def _(env, monkeypatch):
    _crashing_simulate(monkeypatch, KeyboardInterrupt())
    env.freeze()
    r = cli(*RUN, "--out", env.tmp / "new")
    assert r.rc == 130 and "Traceback" not in r.err, r.err
    env.unchanged()


@case("c3-empty-out-and-new-nested-out-are-used")
def _(env):
    (env.tmp / "empty").mkdir()
    for out in (env.tmp / "empty", env.tmp / "a" / "b" / "c"):
        r = cli(*RUN, "--out", out)
        assert r.rc == 0, r.err
        assert {p.name for p in out.iterdir()} >= {"config.json", "meta.json", "timeseries.csv"}
    assert _leftovers(env.tmp) == []


@case("c3-out-parent-unwritable")
def _(env, monkeypatch):
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, m, **k: False if str(p).startswith(str(env.tmp)) else real(p, m, **k))
    env.freeze()
    assert_refused(cli(*RUN, "--out", env.tmp / "new"), "not writable")
    env.unchanged()


# ---- class 4: the cache verifies what its marker vouches for
def _the_run(results: Path) -> Path:
    (d,) = _key_dirs(results)
    return d


def _corrupt_and_redo(damage, check=None):
    def fn(env):
        res = env.results_copy()
        d = _the_run(res)
        original = tree(d)
        damage(d)
        r = cli("sweep", env.shared.toml, "--results", res, "--dry-run")
        assert r.rc == 0 and "corrupt" in r.out, (r.out, r.err)
        r = cli("sweep", env.shared.toml, "--results", res, "--jobs", "1", "--no-report")
        assert r.rc == 0, r.err
        assert "1 completed" in r.out, r.out
        assert [ln for ln in r.err_lines if "corrupt" in ln and d.name in ln], r.err
        redone = tree(d)
        for name in ("config.json", "timeseries.csv"):  # the solver is deterministic
            assert redone[name] == original[name]
        assert _leftovers(res) == []
        if check:
            check(d)
    return fn


def _edit_config(d):
    cfg = json.loads((d / "config.json").read_text())
    cfg["dx"] = 0.0123
    (d / "config.json").write_text(json.dumps(cfg))


def _truncate(d):
    p = d / "timeseries.csv"
    p.write_bytes(p.read_bytes()[:40])


CORRUPTIONS = {
    "edited-config": _edit_config,
    "truncated-timeseries": _truncate,
    "emptied-timeseries": lambda d: (d / "timeseries.csv").write_text(""),
    "garbage-marker": lambda d: (d / "COMPLETE").write_text("completed yes really\n"),
    "plain-text-marker": lambda d: (d / "COMPLETE").write_text("completed\n"),
    "binary-marker": lambda d: (d / "COMPLETE").write_bytes(b"\x00\xff\xfe"),
    "empty-marker": lambda d: (d / "COMPLETE").write_text(""),
    "corrupt-run-json": lambda d: (d / "run.json").write_text("{not json"),
    "deleted-snapshot": lambda d: next((d / "snapshots").glob("*.npz")).unlink(),
    "planted-snapshot": lambda d: (d / "snapshots" / "snapshot_0042.npz").write_bytes(b"old"),
    "edited-meta": lambda d: (d / "meta.json").write_text("{}"),
}
for _name, _damage in CORRUPTIONS.items():
    CASES.append((f"c4-{_name}-is-corrupt-and-redone", _corrupt_and_redo(_damage)))


@case("c4-marker-of-another-key")
def _(env):
    res = env.results_copy()
    d = _the_run(res)
    other = d.with_name("0" * 16)
    shutil.copytree(d, other)
    from sphval.harness.cache import ResultStore

    assert ResultStore(res).status(other.name) == "corrupt"
    assert other.name not in ResultStore(res).finished_keys()


@case("c4-retry-failed-does-not-skip-a-truncated-run")
def _(env):
    res = env.results_copy()
    _truncate(_the_run(res))
    r = cli("sweep", env.shared.toml, "--results", res, "--jobs", "1", "--no-report", "--retry-failed")
    assert r.rc == 0 and "1 completed" in r.out, (r.out, r.err)


@case("c4-report-lists-a-corrupt-run-instead-of-its-edited-values")
def _(env):
    res = env.results_copy()
    d = _the_run(res)
    _edit_config(d)
    (d / "run.json").write_text("{not json")
    r = cli("report", "tiny", "--results", res, "--out", env.tmp / "rep")
    assert r.rc == 0, r.err
    html = (env.tmp / "rep" / "tiny" / "index.html").read_text()
    assert "corrupt" in html and d.name in html  # listed, not vanished
    assert "0.0123" not in html  # the edited value is not shown as a result


@case("c4-compare-refuses-a-corrupt-cached-run")
def _(env):
    res = env.results_copy()
    d = _the_run(res)
    _edit_config(d)
    env.freeze()
    r = cli("compare", d)
    assert r.rc == 2 and len(r.err_lines) == 1 and "config.json" in r.err, r.err
    env.unchanged()  # no metrics computed from the edited file


@case("c4-check-redoes-a-corrupt-run")
def _(env):
    exp = env.file("c.toml", tiny_toml(name="c", extra="product = { dx = [0.02, 0.0167, 0.0143] }"
                                       "\n[check]\nmax_escaped = 0",
                                       base='case = "dry-bed-1"\nt_end = 0.005'))
    res = env.tmp / "res"
    r = cli("sweep", exp, "--results", res, "--jobs", "1", "--no-report")
    assert r.rc == 0, r.err
    for d in _key_dirs(res):
        (d / "timeseries.csv").write_text("")
    r = cli("check", exp, "--results", res, "--jobs", "1")
    assert_no_traceback(r)
    assert r.rc in (0, 1) and "run corrupt" not in r.out, r.out
    assert "no front curve" not in r.out


# ---- class 5: resource bound before anything is allocated
def _no_lattice(monkeypatch):
    import sphval.solver.geometry as G

    def boom(*a, **k):
        raise AssertionError("the lattice was allocated")

    monkeypatch.setattr(G, "lattice", boom)
    monkeypatch.setattr(G, "initial_state", boom)


@case("c5-run-tiny-dx")
def _(env, monkeypatch):
    _no_lattice(monkeypatch)
    env.freeze()
    assert_refused(cli("run", "dry-bed-1", "--dx", "1e-9", "--out", env.tmp / "o"), "dx=1e-09", "particles")
    env.unchanged()


for _i, (_toml, _argv) in enumerate([
        (tiny_toml(base='case = "dry-bed-1"\ndx = 1e-7\nt_end = 0.005'), ["--dry-run"]),
        (tiny_toml(base='case = "dry-bed-1"\ndx = 1e-6\nt_end = 0.005'), ["--results", "res", "--no-report"]),
        (tiny_toml(base='case = "column-3d"\ndx = 0.002\nt_end = 0.005'), ["--dry-run"]),
        (tiny_toml(base='case = "dry-bed-1"\nt_end = 0.005', extra="product = { dx = [0.02, 1e-8] }"),
         ["--results", "res"])]):
    def _fn(env, monkeypatch, _toml=_toml, _argv=_argv):
        _no_lattice(monkeypatch)
        p = env.file("big.toml", _toml)
        env.freeze()
        assert_refused(cli("sweep", p, *_argv), "particles", "limit")
        env.unchanged()
    CASES.append((f"c5-sweep-too-big-{_i}", _fn))


@case("c5-dry-run-never-allocates")
def _(env, monkeypatch):
    _no_lattice(monkeypatch)
    r = cli("sweep", env.shared.toml, "--dry-run", "--results", env.shared.results)
    assert r.rc == 0 and "tiny" in r.out, r.err


refused("c5-bench-tiny-dx", ["bench", "--dx", "1e-9", "--steps", "1"], "particles")
refused("c5-max-particles-flag", RUN + ["--max-particles", "10", "--out", "{tmp}/o"], "limit of 10")
refused("c5-max-particles-zero", RUN + ["--max-particles", "0", "--out", "{tmp}/o"], "max-particles")
refused("c5-check-too-big", ["check", "{tmp}/c.toml", "--results", "{tmp}/res"], "particles",
        files={"c.toml": tiny_toml(extra="[check]\nmax_escaped = 0",
                                   base='case = "dry-bed-1"\ndx = 1e-7\nt_end = 0.005')})


@case("c5-env-limit")
def _(env, monkeypatch):
    env.freeze()
    monkeypatch.setenv("SPHVAL_MAX_PARTICLES", "100")
    assert_refused(cli(*RUN, "--out", env.tmp / "o"), "limit of 100")
    monkeypatch.setenv("SPHVAL_MAX_PARTICLES", "lots")
    assert_refused(cli(*RUN, "--out", env.tmp / "o"), "SPHVAL_MAX_PARTICLES")
    env.unchanged()


# ---- class 6: concurrent sweeps share the work; kills leave nothing that blocks
FOUR = tiny_toml(name="four", extra="product = { cs = [0.0, 0.05, 0.1, 0.15] }",
                 base='case = "dry-bed-1"\ndx = 0.02\nt_end = 0.02')


def _sphval(*argv, **kw):
    envvars = dict(os.environ, PYTHONPATH=str(SPHVAL_ROOT))
    return subprocess.Popen([sys.executable, "-m", "sphval", *map(str, argv)], env=envvars,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


@case("c6-two-concurrent-sweeps-share-the-work")
def _(env):
    exp = env.file("four.toml", FOUR)
    res = env.tmp / "res"
    procs = [_sphval("sweep", exp, "--results", res, "--jobs", "1", "--no-report") for _ in range(2)]
    outs = [p.communicate(timeout=240) for p in procs]
    for p, (out, err) in zip(procs, outs):
        assert p.returncode == 0, err
        assert "Traceback" not in err, err
    ran = sum(int(out.split(" completed")[0].rsplit(", ", 1)[-1]) for out, _ in outs)
    assert ran == 4, outs  # every run done exactly once between the two
    assert len(_key_dirs(res)) == 4 and _leftovers(res) == []
    import pandas as pd

    assert len(pd.read_csv(res / "index.csv")) == 4


@case("c6-stale-lock-of-a-dead-process-is-taken-over")
def _(env):
    res = env.tmp / "res"
    from sphval.harness.cache import ResultStore
    from sphval.harness.experiments import load_experiment

    key = load_experiment(env.shared.toml).runs[0].key
    (res / "runs").mkdir(parents=True)
    (res / "runs" / f"{key}.lock").write_text(json.dumps(
        {"pid": 2**22 + 12345, "host": socket.gethostname(), "time": 0}))
    (res / "runs" / f"{key}.partial-{socket.gethostname()}-{2**22 + 12345}").mkdir()
    r = cli("sweep", env.shared.toml, "--results", res, "--jobs", "1", "--no-report")
    assert r.rc == 0 and "1 completed" in r.out, r.err
    assert ResultStore(res).status(key) == "completed" and _leftovers(res) == []


@case("c6-live-lock-is-waited-for")
def _(env):
    res = env.tmp / "res"
    from sphval.harness.cache import ResultStore, release_lock, try_lock
    from sphval.harness.experiments import load_experiment

    key = load_experiment(env.shared.toml).runs[0].key
    store = ResultStore(res)
    store.runs_dir.mkdir(parents=True)
    assert try_lock(store.lock_path(key))  # held by this (live) process
    timer = threading.Timer(1.0, release_lock, args=(store.lock_path(key),))
    timer.start()
    t0 = time.monotonic()
    r = cli("sweep", env.shared.toml, "--results", res, "--jobs", "1", "--no-report")
    timer.join()
    assert r.rc == 0 and time.monotonic() - t0 >= 1.0, r.err
    assert store.status(key) == "completed" and _leftovers(res) == []


@case("c6-kill-9-mid-sweep-then-rerun")
def _(env):
    exp = env.file("slow.toml", tiny_toml(name="slow", base='case = "dry-bed-1"\ndx = 0.01\nt_end = 0.1'))
    res = env.tmp / "res"
    p = _sphval("sweep", exp, "--results", res, "--jobs", "1", "--no-report")
    deadline = time.monotonic() + 60
    while not (res / "runs").is_dir() or not list((res / "runs").glob("*.lock")):
        assert time.monotonic() < deadline and p.poll() is None, p.communicate()
        time.sleep(0.05)
    time.sleep(0.3)  # inside the simulation
    p.send_signal(signal.SIGKILL)
    p.communicate(timeout=30)
    assert _key_dirs(res) == []  # nothing half-written counts as a run
    q = _sphval("sweep", exp, "--results", res, "--jobs", "1", "--no-report")
    out, err = q.communicate(timeout=240)
    assert q.returncode == 0 and "1 completed" in out, err  # the dead sweep's lock is stale
    assert _leftovers(res) == []


# ---- class 7: one line instead of a traceback
refused("c7-results-is-a-file-sweep", ["sweep", "{toml}", "--results", "{tmp}/f", "--no-report"],
        "--results", "not a directory", files={"f": "x"})
refused("c7-results-is-a-file-dry-run", ["sweep", "{toml}", "--results", "{tmp}/f", "--dry-run"],
        "--results", files={"f": "x"})
refused("c7-results-is-a-file-report", ["report", "tiny", "--results", "{tmp}/f"], "--results",
        files={"f": "x"})
refused("c7-results-is-a-file-check", ["check", "{tmp}/c.toml", "--results", "{tmp}/f"], "--results",
        files={"f": "x", "c.toml": tiny_toml(name="c", extra="[check]\nmax_escaped = 0")})
refused("c7-report-out-is-a-file", ["report", "tiny", "--results", "{results}", "--out", "{tmp}/f"],
        "--out", files={"f": "x"})
refused("c7-results-under-a-file", ["sweep", "{toml}", "--results", "{tmp}/f/res", "--no-report"],
        "f", files={"f": "x"})
refused("c7-binary-toml", ["sweep", "{tmp}/b.toml", "--dry-run"], "b.toml", files={"b.toml": b"\x00\x01\xff\xfe"})
refused("c7-latin1-toml", ["sweep", "{tmp}/l.toml", "--dry-run"], "not UTF-8",
        files={"l.toml": 'name = "x"\ndescription = "caf\xe9"\n'.encode("latin-1")})
refused("c7-toml-syntax", ["sweep", "{tmp}/s.toml", "--dry-run"], "invalid TOML", files={"s.toml": "[base\n"})
refused("c7-toml-is-a-directory", ["sweep", "{tmp}/d.toml", "--dry-run"], "d.toml", files={"d.toml/x": "x"})
refused("c7-experiment-missing", ["sweep", "{tmp}/missing.toml", "--dry-run"], "missing.toml")
refused("c7-experiment-unknown-name", ["sweep", "no-such-experiment", "--dry-run"], "no-such-experiment")
for _k, _v in [("t_max_T", "-1.0"), ("t_max_T", "nan"), ("n_grid", "1"), ("max_escaped", "-1"),
               ("max_front_rms_Z_shifted", "inf"), ("require_decreasing", '"yes"'), ("nope", "1")]:
    refused(f"c7-check-{_k}-{_v.strip(chr(34))}", ["check", "{tmp}/c.toml", "--results", "{tmp}/res"],
            _k, files={"c.toml": tiny_toml(name="c", extra="") + f"[check]\n{_k} = {_v}\n"})
refused("c7-scheduler-not-a-url", ["sweep", "{toml}", "--results", "{tmp}/res", "--scheduler", "notaurl://x"],
        "notaurl://x")
refused("c7-scheduler-garbage", ["sweep", "{toml}", "--results", "{tmp}/res", "--scheduler", "tcp://:::"],
        "tcp://:::")
refused("c7-scheduler-bad-port", ["sweep", "{toml}", "--results", "{tmp}/res", "--scheduler", "tcp://localhost:99999"],
        "99999")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


refused("c7-scheduler-refused-connection",
        ["sweep", "{toml}", "--results", "{tmp}/res", "--scheduler", f"tcp://127.0.0.1:{_free_port()}"],
        "cannot connect")


def _server(reply: bytes | None):
    """A TCP server on localhost that sends ``reply`` on accept (None: says nothing)."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)
    conns = []

    def serve():
        while True:
            try:
                c, _ = srv.accept()
            except OSError:
                return
            conns.append(c)
            if reply:
                c.sendall(reply)

    threading.Thread(target=serve, daemon=True).start()
    return srv, conns


for _label, _reply in [("http-server", b"HTTP/1.1 400 Bad Request\r\n\r\n"), ("silent-server", None)]:
    def _fn(env, monkeypatch, _reply=_reply):
        import sphval.harness.sweep as S

        monkeypatch.setattr(S, "SCHEDULER_TIMEOUT_S", 0.5)
        srv, conns = _server(_reply)
        try:
            env.freeze()
            addr = f"tcp://127.0.0.1:{srv.getsockname()[1]}"
            t0 = time.monotonic()
            assert_refused(cli("sweep", env.shared.toml, "--results", env.tmp / "res", "--scheduler", addr),
                           addr, "not a Dask scheduler")
            assert time.monotonic() - t0 < 10
            env.unchanged()
        finally:
            srv.close()
            for c in conns:
                c.close()
    CASES.append((f"c7-scheduler-{_label}", _fn))


@case("c7-scheduler-real-tcp-scheduler-passes-the-probe")
def _(env):
    import logging

    from dask.distributed import LocalCluster
    from sphval.harness.sweep import check_scheduler

    logging.getLogger("distributed").setLevel(logging.WARNING)
    with LocalCluster(n_workers=0, processes=False, protocol="tcp", dashboard_address=None) as c:
        assert c.scheduler_address.startswith("tcp://")
        check_scheduler(c.scheduler_address, 2.0)  # a Dask scheduler is not refused


def _disk_full_after(monkeypatch, n_ok: int) -> dict:
    """Every bulk write after the first ``n_ok`` fails with ENOSPC (until ``state['off']``)."""
    import sphval.harness.cache as C
    import sphval.io.atomic as A

    real = A.write_bytes
    state = {"n": 0, "off": False}

    def write(path, data):
        state["n"] += 1
        if state["n"] > n_ok and not state["off"]:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real(path, data)

    monkeypatch.setattr(A, "write_bytes", write)
    monkeypatch.setattr(C, "write_bytes", write, raising=False)
    return state


@case("c7-disk-full-during-sweep")
def _(env, monkeypatch):
    exp = env.file("two.toml", tiny_toml(name="two", extra="product = { cs = [0.0, 0.1] }"))
    res = env.tmp / "res"
    state = _disk_full_after(monkeypatch, 7)  # the first run's 5 files fit, the second's not
    r = cli("sweep", exp, "--results", res, "--jobs", "1", "--no-report")
    assert_refused(r, "No space left")
    assert _leftovers(res) == []
    from sphval.harness.cache import ResultStore

    store = ResultStore(res)
    assert [store.status(d.name) for d in _key_dirs(res)] == ["completed"]
    state["off"] = True  # space again: the sweep finishes what is left
    r = cli("sweep", exp, "--results", res, "--jobs", "1", "--no-report")
    assert r.rc == 0 and "1 cached, 1 completed" in r.out, r.err


@case("c7-read-only-results")
def _(env, monkeypatch):
    res = env.results_copy()
    before = tree(res)
    import sphval.io.atomic as A

    def deny(path, data):
        raise PermissionError(errno.EACCES, "Permission denied", str(path))

    monkeypatch.setattr(A, "write_bytes", deny)
    import sphval.harness.cache as C

    monkeypatch.setattr(C, "write_bytes", deny, raising=False)
    r = cli("sweep", env.shared.toml, "--results", res, "--jobs", "1", "--no-report", "--force")
    assert_refused(r, "Permission denied")
    assert tree(res) == before  # the cached run is still there, nothing half-written


@case("c7-results-not-writable")
def _(env, monkeypatch):
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, m, **k: False if str(p).startswith(str(env.tmp)) else real(p, m, **k))
    (env.tmp / "res").mkdir()
    env.freeze()
    assert_refused(cli("sweep", env.shared.toml, "--results", env.tmp / "res", "--no-report"), "not writable")
    env.unchanged()


def _compare_case(name, mutate, *names):
    def fn(env):
        d = env.run_copy()
        mutate(d)
        env.freeze()
        r = cli("compare", d)
        assert "Traceback" not in r.err, r.err
        assert r.rc == 2 and len(r.err_lines) == 1, r.err
        for n in names:
            assert n in r.err
        env.unchanged()
    CASES.append((name, fn))


def _set_cfg(key, raw):
    def mutate(d):
        text = (d / "config.json").read_text()
        cfg = json.loads(text)
        cfg[key] = "@@"
        (d / "config.json").write_text(json.dumps(cfg).replace('"@@"', raw))
    return mutate


for _key, _raw in [("column_width", '"wide"'), ("column_height", "NaN"), ("gravity", "Infinity"),
                   ("column_width", "null"), ("downstream_depth", '"deep"'), ("column_height", "[1]"),
                   ("gravity", "true"), ("case", "42")]:
    _compare_case(f"c7-compare-config-{_key}-{_raw.strip(chr(34))}", _set_cfg(_key, _raw), _key if _key != "case" else "case")
_compare_case("c7-compare-empty-timeseries", lambda d: (d / "timeseries.csv").write_text(""), "timeseries.csv")
_compare_case("c7-compare-binary-config", lambda d: (d / "config.json").write_bytes(b"\xff\x00"), "config.json")
_compare_case("c7-compare-no-samples", lambda d: (d / "timeseries.csv").write_text("t_s,x_front_m\n"), "timeseries.csv")
refused("c7-compare-missing-dir", ["compare", "{tmp}/nothing"], "nothing")

for _i, (_argv, _names) in enumerate([
        (RUN + ["--set", "dx=abc", "--out", "{tmp}/o"], ["dx", "abc"]),
        (RUN + ["--set", "nokey=1", "--out", "{tmp}/o"], ["nokey"]),
        (RUN + ["--set", "dx", "--out", "{tmp}/o"], ["dx"]),
        (RUN + ["--set", "h_over_dx=nan", "--out", "{tmp}/o"], ["h_over_dx"]),
        (RUN + ["--set", "cs=inf", "--out", "{tmp}/o"], ["cs"]),
        (RUN + ["--set", "wall_layers=2.5", "--out", "{tmp}/o"], ["wall_layers"]),
        (RUN + ["--set", "wall_layers=1e400", "--out", "{tmp}/o"], ["wall_layers"]),
        (RUN + ["--set", "dim=4", "--out", "{tmp}/o"], ["dim"]),
        (RUN + ["--set", "probe_y=nan", "--out", "{tmp}/o"], ["probe_y"]),
        (RUN + ["--set", "snapshot_times=0.001,abc", "--out", "{tmp}/o"], ["snapshot_times"]),
        (RUN + ["--set", "kernel=nope", "--out", "{tmp}/o"], ["kernel", "nope"]),
        (["run", "no-such-case", "--out", "{tmp}/o"], ["no-such-case"]),
        (["run", "dry-bed-1", "--dx", "-1", "--out", "{tmp}/o"], ["dx"]),
        (["run", "dry-bed-1", "--dx", "0", "--out", "{tmp}/o"], ["dx"]),
        (["run", "dry-bed-1", "--t-end", "0", "--out", "{tmp}/o"], ["t_end"]),
        (["run", "dry-bed-1", "--dx", "abc", "--out", "{tmp}/o"], ["--dx", "abc"]),
        (["sweep", "{toml}", "--jobs", "0", "--dry-run"], ["--jobs"]),
        (["sweep", "{toml}", "--jobs", "many", "--dry-run"], ["--jobs", "many"]),
        (["sweep", "{toml}", "--force", "--retry-failed", "--results", "{tmp}/res"], ["--force"]),
        (["frobnicate"], ["frobnicate"])]):
    refused(f"c7-cli-{_i}", _argv, *_names)


# ---- class 8: silently wrong or surprising results
refused("c8-report-of-unknown-experiment", ["report", "never-swept", "--results", "{results}", "--out", "{tmp}/rep"],
        "never-swept")
refused("c8-report-of-empty-results", ["report", "tiny", "--results", "{tmp}/nothing", "--out", "{tmp}/rep"], "tiny")
refused("c8-set-case-relabels", RUN + ["--set", "case=wet-bed", "--out", "{tmp}/o"], "case", "wet-bed")
def _base_with(key, value) -> str:
    values = {"case": '"dry-bed-1"', "dx": "0.02", "t_end": "0.005", key: value}
    return "\n".join(f"{k} = {v}" for k, v in values.items())


for _k, _v in [("h_over_dx", "true"), ("cs", "false"), ("kernel", "3"), ("snapshot_times", "[true]"),
               ("wall_layers", "2.5"), ("t_end", "nan")]:
    refused(f"c8-toml-{_k}-{_v}", ["sweep", "{tmp}/t.toml", "--dry-run"], _k,
            files={"t.toml": tiny_toml(base=_base_with(_k, _v))})
refused("c8-description-only-experiment", ["sweep", "{tmp}/d.toml", "--dry-run"], "default preset",
        files={"d.toml": 'description = "only words"\n'})
refused("c8-bench-steps-zero", ["bench", "--steps", "0"], "--steps")
refused("c8-bench-steps-huge", ["bench", "--steps", "100000000000000000000"], "--steps")
refused("c8-bench-steps-float", ["bench", "--steps", "1e20"], "--steps", "1e20")
refused("c8-bench-unknown-case", ["bench", "--case", "nope", "--steps", "1"], "nope")


@case("c8-set-case-equal-to-the-preset-is-fine")
def _(env):
    r = cli(*RUN, "--set", "case=dry-bed-1", "--out", env.tmp / "o")
    assert r.rc == 0, r.err


@case("c8-wet-bed-is-not-scored-against-dry-bed-data")
def _(env):
    out = env.tmp / "o"
    r = cli("run", "dry-bed-1", "--dx", "0.02", "--t-end", "0.005", "--set", "downstream_depth=0.08",
            "--out", out)
    assert r.rc == 0, r.err
    metrics = json.loads((out / "metrics.json").read_text())
    assert not metrics["front"] and not metrics["height"]
    r = cli("compare", out, "--reference", "martin-moyce-table2")
    assert r.rc == 2 and "dry-bed" in r.err and len(r.err_lines) == 1, r.err


@case("c8-report-drops-runs-the-experiment-no-longer-has")
def _(env):
    exp = env.file("e.toml", tiny_toml(name="shrink", extra="product = { cs = [0.0, 0.1] }"))
    res = env.tmp / "res"
    assert cli("sweep", exp, "--results", res, "--jobs", "1", "--no-report").rc == 0
    from sphval.harness.experiments import load_experiment

    gone = load_experiment(exp).runs[1].key
    exp.write_text(tiny_toml(name="shrink", extra="product = { cs = [0.0] }"))
    assert cli("sweep", exp, "--results", res, "--jobs", "1", "--no-report").rc == 0
    r = cli("report", "shrink", "--results", res, "--out", env.tmp / "rep")
    assert r.rc == 0, r.err
    html = (env.tmp / "rep" / "shrink" / "index.html").read_text()
    assert gone not in html and "1 completed" in html


@case("c8-bench-case-is-the-case-benchmarked")
def _(env, monkeypatch):
    import sphval.cli as C

    seen = []
    row = {"n_particles": 1, "n_fluid": 1, "steps": 1, "pair_builds": 1, "repeat": 1,
           "backend": "numpy", "threads": 1, "step_time_ms": 1.0, "particle_steps_per_s": 1.0,
           "ratio_vs_numpy": 1.0, "ratio_vs_1_thread": None, "cpu_time_ms_per_step": 1.0,
           "particle_steps_per_cpu_s": 1.0, "peak_rss_mb": 1.0, "jit_s": 0.0}
    monkeypatch.setattr(C, "bench_compare", lambda case, dx, **k: seen.append((case, dx)) or [
        dict(row, case=case, dx=dx)])
    r = cli("bench", "--case", "hydrostatic-tank", "--steps", "1")
    assert r.rc == 0 and seen == [("hydrostatic-tank", 0.005)], (seen, r.err)


# ---- class 9: numerical warnings are captured and named once
def _warning_simulate(monkeypatch, status):
    import dataclasses
    import warnings

    import numpy as np
    import sphval.io.runner as runner

    real = runner.simulate

    def sim(cfg, **kw):
        result = real(cfg, **kw)
        for _ in range(50):  # a blow-up warns on every step
            np.float64(1e308) * np.float64(10.0)
            warnings.warn("invalid value encountered in divide", RuntimeWarning)
        if status == "failed":
            result = dataclasses.replace(result, status="failed", reason="density error 3.2")
        return result

    monkeypatch.setattr(runner, "simulate", sim)


@case("c9-failed-run-names-its-warnings-once")
def _(env, monkeypatch):
    _warning_simulate(monkeypatch, "failed")
    r = cli(*RUN, "--out", env.tmp / "o")
    assert_no_traceback(r)
    assert "RuntimeWarning" not in r.err and "Warning:" not in r.err, r.err
    meta = json.loads((env.tmp / "o" / "meta.json").read_text())
    assert meta["reason"].count("numerical warnings") == 1
    assert "overflow encountered" in meta["reason"] and "x50" in meta["reason"]
    assert r.err.count("numerical warnings") == 1, r.err


@case("c9-sweep-failed-run-reason")
def _(env, monkeypatch):
    _warning_simulate(monkeypatch, "failed")
    res = env.tmp / "res"
    r = cli("sweep", env.shared.toml, "--results", res, "--jobs", "1", "--no-report")
    assert r.rc == 1 and "RuntimeWarning" not in r.err, r.err
    (d,) = _key_dirs(res)
    info = json.loads((d / "run.json").read_text())
    assert info["reason"].count("numerical warnings") == 1


@case("c9-completed-run-records-but-does-not-print")
def _(env, monkeypatch):
    _warning_simulate(monkeypatch, "completed")
    r = cli(*RUN, "--out", env.tmp / "o")
    assert r.rc == 0 and "RuntimeWarning" not in r.err, r.err
    assert json.loads((env.tmp / "o" / "meta.json").read_text())["warnings"]


@case("c9-blown-up-run-prints-no-warnings")
def _(env):
    # a real process: pytest would otherwise collect the warnings before they reach stderr.
    # c = 1 m/s blows the run up; the Mach bound refuses it before the run
    # (sphval.solver.setup.check_flow_mach), so this process switches that check off
    argv = ["run", "dry-bed-1", "--dx", "0.02", "--t-end", "0.05", "--set", "sound_speed=1",
            "--set", "density_error_limit=10", "--out", str(env.tmp / "o")]
    code = ("import sys, sphval.solver.setup as S; S.check_flow_mach = lambda cfg: None; "
            "from sphval.cli import main; sys.exit(main(sys.argv[1:]))")
    p = subprocess.Popen([sys.executable, "-c", code, *argv],
                         env=dict(os.environ, PYTHONPATH=str(SPHVAL_ROOT)),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out, err = p.communicate(timeout=120)
    assert "Traceback" not in err and "RuntimeWarning" not in err, err
    assert p.returncode in (0, 1) and len([ln for ln in err.splitlines() if ln.strip()]) <= 2, err


# ---- class cA (issue 23): a physically absurd run is failed, never completed
refused("cA-sound-speed-breaks-the-mach-bound", RUN + ["--set", "sound_speed=2", "--out", "{tmp}/o"],
        "sound_speed=2", "Mach bound")
refused("cA-flow-factor-breaks-the-mach-bound",
        RUN + ["--set", "sound_speed_model=flow", "--set", "sound_speed_flow_factor=3",
               "--out", "{tmp}/o"], "sound_speed_flow_factor=3", "Mach bound")
refused("cA-sound-speed-beside-the-flow-model",
        RUN + ["--set", "sound_speed_model=flow", "--set", "sound_speed=40", "--out", "{tmp}/o"],
        "sound_speed_model=flow", "not both")
refused("cA-fixed-dt-above-the-stability-limit", RUN + ["--scheme", "paper", "--set", "dt=0.5",
                                                        "--out", "{tmp}/o"], "dt=0.5", "stability limit")


def _tight_sanity(monkeypatch, **bounds):
    import dataclasses

    from sphval.solver.cases import CASES as PRESETS

    c = PRESETS["dry-bed-1"]
    monkeypatch.setitem(PRESETS, "dry-bed-1", dataclasses.replace(
        c, sanity=dataclasses.replace(c.sanity, **bounds)))


@case("cA-meta-records-the-sanity-gate")
def _(env):
    meta = json.loads((env.shared.run / "meta.json").read_text())
    s = meta["sanity"]
    assert meta["status"] == "completed" and s["passed"] and s["failure"] is None
    assert s["bounds"]["energy_reason"] and s["bounds"]["speed_reason"]
    assert 0.0 <= s["energy_excess_max"] < s["bounds"]["energy_gain"]
    assert 0.0 < s["speed_over_bound"] < 1.0


@case("cA-run-failing-the-gate-is-failed-with-no-results")
def _(env, monkeypatch):
    _tight_sanity(monkeypatch, speed_factor=0.01)  # any motion breaks it
    r = cli(*RUN, "--out", env.tmp / "o")
    assert_no_traceback(r)
    assert r.rc == 1 and "largest speed" in r.err, r.err
    meta = json.loads((env.tmp / "o" / "meta.json").read_text())
    assert meta["status"] == "failed" and meta["reason"].startswith("sanity:")
    assert meta["sanity"]["passed"] is False
    assert "RMS" not in r.out and not (env.tmp / "o" / "metrics.json").exists()


@case("cA-sweep-and-report-count-a-gate-failure-as-failed")
def _(env, monkeypatch):
    _tight_sanity(monkeypatch, speed_factor=0.01)
    res = env.tmp / "res"
    r = cli("sweep", env.shared.toml, "--results", res, "--jobs", "1", "--no-report")
    assert r.rc == 1 and "1 failed" in r.out, (r.out, r.err)
    (d,) = _key_dirs(res)
    assert json.loads((d / "run.json").read_text())["status"] == "failed"
    r = cli("report", "tiny", "--results", res, "--out", env.tmp / "rep")
    assert r.rc == 0, r.err
    html = (env.tmp / "rep" / "tiny" / "index.html").read_text()
    assert "0 completed" in html and "1 failed" in html and "largest speed" in html


# ---- class cB (issue 23): every position checked against the whole geometry
refused("cB-polynomial-gate-below-the-bed",
        RUN + ["--set", "gate=polynomial", "--set", "gate_coefficients=-5", "--out", "{tmp}/o"],
        "gate_coefficients", "below the bed")
refused("cB-gate-in-the-end-wall",
        RUN + ["--set", "gate=constant-speed", "--set", "column_width=1.0", "--out", "{tmp}/o"],
        "end wall")
refused("cB-hydrostatic-tank-with-a-gate",
        ["run", "hydrostatic-tank", "--dx", "0.02", "--t-end", "0.005", "--set", "gate=constant-speed",
         "--out", "{tmp}/o"], "end wall")
refused("cB-pressure-probe-inside-an-obstacle",
        ["run", "hydrostatic-tank-3d", "--dx", "0.02", "--t-end", "0.005", "--set",
         "obstacle_x0=0.05", "--set", "obstacle_x1=0.15", "--set", "obstacle_y0=0.05", "--set",
         "obstacle_y1=0.15", "--set", "pressure_probes=p:0.1:0.1:0.05", "--out", "{tmp}/o"],
        "pressure probe p", "inside the obstacle")
refused("cB-sensor-face-into-the-floor",
        ["run", "lobovsky-2d", "--t-end", "0.005", "--set", "pressure_sensor_size=0.01",
         "--out", "{tmp}/o"], "pressure sensor sensor1", "past its wall face")
refused("cB-level-gauge-on-the-column",
        ["run", "column-3d", "--t-end", "0.005", "--set", "level_probes=0.96:0.3", "--out", "{tmp}/o"],
        "level probe 1", "obstacle")
refused("cB-obstacle-outside-the-tank",
        ["run", "column-3d", "--t-end", "0.005", "--set", "obstacle_x1=1.7", "--out", "{tmp}/o"],
        "not inside the tank")
refused("cB-obstacle-in-2d", RUN + ["--set", "obstacle_x0=0.5", "--set", "obstacle_x1=0.6",
                                    "--out", "{tmp}/o"], "3D only")
refused("cB-experiment-with-a-gate-below-the-bed", ["sweep", "{tmp}/g.toml", "--dry-run"],
        "below the bed", files={"g.toml": tiny_toml(
            name="g", base='case = "dry-bed-1"\ndx = 0.02\nt_end = 0.25\ngate = "polynomial"\n'
                           'gate_coefficients = [1.0, -10.0]')})


# ---- class cC (issue 23): environment variables honoured or refused, clamps said
@case("cC-sweep-honours-SPHVAL_THREADS")
def _(env, monkeypatch):
    import sphval.solver.execution as E
    from sphval.harness.sweep import job_execution

    monkeypatch.setattr(E, "thread_limit", lambda: 64)  # as on a 64-core machine
    monkeypatch.setenv("SPHVAL_THREADS", "1")
    assert job_execution(1, cores=16).threads == 1  # not cores // jobs
    monkeypatch.delenv("SPHVAL_THREADS")
    assert job_execution(2, cores=16).threads == 8
    assert job_execution(2, threads=3, cores=16).threads == 3


@case("cC-bench-honours-SPHVAL_THREADS-and-SPHVAL_BACKEND")
def _(env, monkeypatch):
    from sphval.harness.bench import combinations

    monkeypatch.setenv("SPHVAL_THREADS", "1")
    assert [(e.backend, e.threads) for e in combinations()] == [("numpy", 1), ("numba", 1)]
    monkeypatch.setenv("SPHVAL_BACKEND", "numba")
    assert [(e.backend, e.threads) for e in combinations()] == [("numba", 1)]
    monkeypatch.setenv("SPHVAL_BACKEND", "fortran")
    with pytest.raises(Exception, match="fortran"):
        combinations()


@case("cC-threads-above-the-limit-are-clamped-with-a-warning")
def _(env):
    from sphval.solver.execution import thread_limit

    r = cli(*RUN, "--threads", "10000", "--out", env.tmp / "o")
    assert r.rc == 0, r.err
    assert "warning" in r.err and "--threads=10000" in r.err and "using" in r.err, r.err
    meta = json.loads((env.tmp / "o" / "meta.json").read_text())
    assert meta["execution"]["threads"] <= thread_limit()


@case("cC-bad-SPHVAL_THREADS-is-refused")
def _(env, monkeypatch):
    env.freeze()
    for bad in ("two", "-1"):
        monkeypatch.setenv("SPHVAL_THREADS", bad)
        assert_refused(cli(*RUN, "--out", env.tmp / "o"), "SPHVAL_THREADS")
        assert_refused(cli("sweep", env.shared.toml, "--dry-run"), "SPHVAL_THREADS")
    env.unchanged()


# ---- class cD (issue 23): no internal error on what a user can put on disk
@case("cD-probes-csv-with-a-word-under-compare")
def _(env):
    d = env.tmp / "lob"
    r = cli("run", "lobovsky-2d", "--dx", "0.05", "--t-end", "0.01", "--out", d)
    assert r.rc == 0, r.err
    p = d / "probes.csv"
    lines = p.read_text().splitlines()
    cells = lines[2].split(",")
    cells[1] = "abc"
    lines[2] = ",".join(cells)
    p.write_text("\n".join(lines) + "\n")
    r = cli("compare", d)
    assert r.rc == 2 and len(r.err_lines) == 1 and "Traceback" not in r.err, r.err
    assert "probes.csv" in r.err and "'abc'" in r.err and "row 3" in r.err, r.err


# ---- class cE (issue 23): bounds before work
def _million_runs() -> str:
    axis = "[" + ", ".join(f"{0.001 * k:.3f}" for k in range(100)) + "]"
    return tiny_toml(name="big", extra=f"product = {{ cs = {axis}, delta = {axis}, av_alpha = {axis} }}")


@case("cE-dry-run-of-a-million-runs-answers-at-once")
def _(env):
    p = env.file("big.toml", _million_runs())
    env.freeze()
    t0 = time.perf_counter()
    r = cli("sweep", p, "--dry-run")
    assert time.perf_counter() - t0 < 5.0
    assert_refused(r, "1,000,000 runs", "limit of 1,000", "--max-runs")
    env.unchanged()


@case("cE-max-runs-flag-and-environment")
def _(env, monkeypatch):
    p = env.file("four.toml", FOUR)
    env.freeze()
    assert_refused(cli("sweep", p, "--dry-run", "--max-runs", "3"), "4 runs", "limit of 3")
    monkeypatch.setenv("SPHVAL_MAX_RUNS", "3")
    assert_refused(cli("sweep", p, "--dry-run"), "limit of 3")
    r = cli("sweep", p, "--dry-run", "--max-runs", "4")  # the flag raises it
    assert r.rc == 0, r.err
    monkeypatch.setenv("SPHVAL_MAX_RUNS", "many")
    assert_refused(cli("sweep", p, "--dry-run"), "SPHVAL_MAX_RUNS")
    env.unchanged()


refused("cE-probe-samples-too-many", ["run", "lobovsky-2d", "--dx", "0.05", "--t-end", "1000",
                                      "--set", "probe_rate=1e7", "--out", "{tmp}/o"],
        "probe_rate", "lower probe_rate")


# ---- class cF (issue 23): the smaller items
@case("cF-repeated-group-is-warned")
def _(env):
    p = env.file("rep.toml", 'name = "rep"\n[base]\ncase = "dry-bed-1"\ndx = 0.02\nt_end = 0.005\n'
                 '[[groups]]\nlabel = "a"\nproduct = { cs = [0.0, 0.12] }\n'
                 '[[groups]]\nlabel = "b"\nproduct = { cs = [0.12] }\n')
    r = cli("sweep", p, "--dry-run")
    assert r.rc == 0, r.err
    assert "warning" in r.err and "group 'b'" in r.err and "group 'a'" in r.err, r.err


refused("cF-check-without-a-check-table", ["check", "{toml}", "--results", "{tmp}/res"],
        "no [check] table")
refused("cF-analyse-of-a-missing-results-folder",
        ["analyse", "{toml}", "--results", "{tmp}/nothing"], "does not exist")
refused("cF-digit-grouping-is-not-a-number", RUN + ["--set", "cs=0_1", "--out", "{tmp}/o"], "0_1")


@case("cF-interrupted-report-says-the-last-report-is-kept")
def _(env, monkeypatch):
    _failing_build(env, monkeypatch, KeyboardInterrupt())
    r = cli("report", "tiny", "--results", env.shared.results, "--out", env.tmp / "rep")
    assert r.rc == 130 and "last complete report is kept" in r.err and "pending" not in r.err, r.err
    env.unchanged()


@case("cF-analyse-recomputes-a-deleted-metrics-json")
def _(env):
    res = env.results_copy()
    d = _the_run(res)
    (d / "metrics.json").unlink()
    r = cli("analyse", env.shared.toml, "--results", res)
    assert r.rc == 0 and "1 recomputed" in r.out and "0 not in the cache" in r.out, (r.out, r.err)
    assert (d / "metrics.json").is_file()
    from sphval.io.rundir import verify_marker

    assert verify_marker(d) == "completed"


# ---- class cG (issue 23): real faults, not patched writers
_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0


def _err_lines(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if ln.strip()]


def _closed_to_others(*paths: Path) -> Path | None:
    """The first folder on the way to any of ``paths`` that other users cannot enter (no
    o+x), or None: uid 65534 can run sphval only from a tree it can reach."""
    for path in paths:
        for folder in [*reversed(Path(path).resolve().parents), Path(path).resolve()]:
            if folder.is_dir() and not os.stat(folder).st_mode & 0o001:
                return folder
    return None


@case("cG-unprivileged-user-without-home")
def _(env):
    if not _ROOT or shutil.which("setpriv") is None:
        pytest.skip("needs root and setpriv to switch to uid 65534")
    closed = _closed_to_others(SPHVAL_ROOT, Path(sys.executable).parent)
    if closed is not None:  # e.g. a clone inside a mktemp -d folder (mode 0700)
        pytest.skip(f"uid 65534 cannot enter {closed} (mode "
                    f"{oct(os.stat(closed).st_mode & 0o777)}), where the source tree or the "
                    "interpreter lies")
    import tempfile

    top = Path(tempfile.mkdtemp(prefix="sphval-nobody-", dir="/tmp"))  # pytest's tmp is 0700
    os.chmod(top, 0o755)
    work = top / "work"
    work.mkdir()
    os.chmod(work, 0o777)
    ro = top / "ro-results"  # root's folder: read-only for uid 65534
    ro.mkdir()
    try:
        _as_nobody_checks(env, work, ro)
    finally:
        shutil.rmtree(top)


def _as_nobody_checks(env, work: Path, ro: Path) -> None:
    base = {k: v for k, v in os.environ.items() if k != "HOME"}
    base.update(PYTHONPATH=str(SPHVAL_ROOT), TMPDIR=str(work))

    def as_nobody(*argv):
        cmd = ["setpriv", "--reuid", "65534", "--regid", "65534", "--clear-groups",
               sys.executable, "-m", "sphval", *map(str, argv)]
        return subprocess.run(cmd, capture_output=True, text=True, env=base, cwd=work, timeout=120)

    r = as_nobody("run", "dry-bed-1", "--dx", "0.02", "--t-end", "0.005", "--backend", "numpy",
                  "--out", work / "o")
    assert r.returncode == 0 and "internal error" not in r.stderr, r.stderr
    assert json.loads((work / "o" / "meta.json").read_text())["status"] == "completed"
    toml = work / "tiny.toml"
    toml.write_text(TINY)
    r = as_nobody("sweep", toml, "--results", ro / "res", "--no-report", "--backend", "numpy")
    lines = [ln for ln in _err_lines(r.stderr) if "warning" not in ln]
    assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert "ro-results" in lines[0] and "not writable" in lines[0], lines
    assert list(ro.iterdir()) == []


def _sweep_keys(res: Path) -> dict:
    return {d.name: (d / "timeseries.csv").read_bytes() for d in _key_dirs(res)}


@case("cG-repeated-kill-9-of-a-jobs-2-sweep")
def _(env):
    exp = env.file("four.toml", FOUR)
    calm = env.tmp / "calm"
    r = cli("sweep", exp, "--results", calm, "--jobs", "1", "--no-report")
    assert r.rc == 0, r.err
    res = env.tmp / "res"
    for _ in range(2):
        p = _sphval("sweep", exp, "--results", res, "--jobs", "2", "--no-report")
        deadline = time.monotonic() + 60
        while not (res / "runs").is_dir() or not list((res / "runs").glob("*.lock")):
            if p.poll() is not None:
                break
            assert time.monotonic() < deadline, "no run started"
            time.sleep(0.05)
        time.sleep(0.3)
        p.send_signal(signal.SIGKILL)
        p.communicate(timeout=30)
    time.sleep(1.5)  # the orphaned pool workers notice (parent watch) and exit
    q = _sphval("sweep", exp, "--results", res, "--jobs", "2", "--no-report")
    out, err = q.communicate(timeout=240)
    assert q.returncode == 0 and "0 failed" in out, (out, err)
    assert _leftovers(res) == []
    assert _sweep_keys(res) == _sweep_keys(calm)  # byte-identical to the undisturbed sweep


def _sigterm_when(argv, ready, attempts=2):
    """Start ``sphval ARGV``, SIGTERM it as soon as ``ready()`` is true (polled every few
    ms: the command is at work), ``attempts`` times; yields (returncode, stderr)."""
    for _ in range(attempts):
        p = _sphval(*argv)
        deadline = time.monotonic() + 60
        while not ready() and p.poll() is None:
            assert time.monotonic() < deadline, "the command never started its work"
            time.sleep(0.002)
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=120)
        yield p.returncode, err


@case("cG-sigterm-during-report-keeps-the-last-report")
def _(env):
    out = _good_report(env)
    before = tree(out)
    hit = 0
    building = lambda: any(".building-" in q.name for q in out.iterdir())  # noqa: E731
    for rc, err in _sigterm_when(["report", "tiny", "--results", env.shared.results, "--out", out],
                                 building):
        assert "Traceback" not in err and rc in (0, 130), (rc, err)
        if rc == 130:
            hit += 1
            assert _err_lines(err) == ["sphval: interrupted; the last complete report is kept"], err
            assert tree(out) == before  # the last complete report, byte for byte
        assert _leftovers(env.tmp) == []
    assert hit, "no attempt was interrupted"


@case("cG-sigterm-during-analyse-then-rerun")
def _(env):
    res = env.results_copy()
    d = _the_run(res)
    metrics = (d / "metrics.json").read_bytes()
    hit = 0
    locked = lambda: any((res / "runs").glob("*.lock"))  # noqa: E731
    for rc, err in _sigterm_when(["analyse", env.shared.toml, "--results", res, "--force"], locked):
        assert "Traceback" not in err and rc in (0, 130), (rc, err)
        hit += rc == 130
        if rc == 130:
            assert len(_err_lines(err)) == 1 and "analyse again" in err, err
        assert _leftovers(res) == []
    assert hit, "no attempt was interrupted"
    r = cli("analyse", env.shared.toml, "--results", res)
    assert r.rc == 0 and "0 failed" in r.out and "0 not in the cache" in r.out, (r.out, r.err)
    from sphval.io.rundir import verify_marker

    assert verify_marker(d) == "completed" and (d / "metrics.json").read_bytes() == metrics


@case("cG-full-tmpfs-then-freed-and-resumed")
def _(env):
    if not _ROOT or sys.platform != "linux":
        pytest.skip("mounting a tmpfs needs root on Linux")
    exp = env.file("four.toml", FOUR)
    calm = env.tmp / "calm"
    assert cli("sweep", exp, "--results", calm, "--jobs", "1", "--no-report").rc == 0
    size = sum(p.stat().st_size for p in calm.rglob("*") if p.is_file())
    mnt = env.tmp / "small"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size // 2}", "tmpfs", str(mnt)],
                      capture_output=True).returncode != 0:
        pytest.skip("mount -t tmpfs is not permitted here")
    try:
        filler = mnt / "filler"
        filler.write_bytes(b"\0" * (size // 4))
        r = cli("sweep", exp, "--results", mnt / "res", "--jobs", "1", "--no-report")
        assert_no_traceback(r)
        assert r.rc == 2 and len(r.err_lines) == 1 and "No space left" in r.err, r.err
        assert _leftovers(mnt) == []
        subprocess.run(["mount", "-o", f"remount,size={4 * size}", str(mnt)], check=True)
        filler.unlink()
        r = cli("sweep", exp, "--results", mnt / "res", "--jobs", "1", "--no-report")
        assert r.rc == 0, r.err
        assert _sweep_keys(mnt / "res") == _sweep_keys(calm)
        assert _leftovers(mnt) == []
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)


# ----------------------------------------------------------------------------- the walk
@pytest.mark.parametrize("fn", [fn for _, fn in CASES], ids=[name for name, _ in CASES])
def test_hostile(fn, env, request):
    import inspect

    if "monkeypatch" in inspect.signature(fn).parameters:
        fn(env, request.getfixturevalue("monkeypatch"))
    else:
        fn(env)


def test_corpus_size():
    by_class = {}
    for name, _ in CASES:
        by_class[name[:2]] = by_class.get(name[:2], 0) + 1
    assert len(CASES) >= 80 and len(by_class) == 16, by_class

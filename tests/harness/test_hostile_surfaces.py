"""Hostile inputs for the surfaces beside the command line's own (issue 30, items 1-2 and
their API and examples parts): the Python API, run folders read back, the cache's index and
manifests, ``compare`` on failed runs, ``run --replace`` whose new run fails, and the
examples.

Each case asserts what a refusal must be: exactly one line (``sphval: error: ...`` or
``sphval compare: ...``), its exit status (2 for input that is refused or a run that does
not verify, 1 for a failed run), no traceback, nothing written where the case looked
(``Env.unchanged``), an earlier run byte for byte; the API's SphvalError carries the
command line's message. Run folders are made by hand (no simulation); the replace cases
run one tiny simulation each, which fails at its first step (``density_error_limit``).
Classes: s1 replace, s2 failed runs, s3 verification on read, s4 the cache's index and
manifests, s5 API parity, s6 examples.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import json
import runpy
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from sphval import api
from cli_harness import Result, cli, one_line, tree
from sphval.io import rundir

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location(
    "verify_run_folders", ROOT / "tests" / "io" / "test_verify_on_read.py")
folders = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(folders)  # make_run, make_cache_run: hand-made run folders
make_run, make_cache_run = folders.make_run, folders.make_cache_run

# a tiny dry bed that fails at its first step: the density-error limit is below any error
FAILING = ["run", "dry-bed-1", "--dx", "0.02", "--t-end", "0.005", "--backend", "numpy",
           "--set", "density_error_limit=1e-9"]
FAILING_API = dict(dx=0.02, t_end=0.005, backend="numpy", density_error_limit=1e-9,
                   progress=False)
KEY1, KEY2 = "00112233445566aa", "00112233445566bb"
pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")


# ----------------------------------------------------------------------------- harness
def api_error(call, cls=api.SphvalError) -> str:
    """The message of the :class:`SphvalError` (or ``cls``) that ``call()`` raises."""
    with pytest.raises(cls) as info:
        call()
    message = str(info.value)
    assert "\n" not in message and message
    return message


class Env:
    """A case's own folder (checked for 'nothing written') with an unrelated file in it."""

    def __init__(self, tmp: Path):
        self.tmp = tmp
        (tmp / "unrelated.txt").write_text("not sphval's\n")
        self.before: dict | None = None

    def freeze(self) -> None:
        self.before = tree(self.tmp)

    def unchanged(self) -> None:
        assert tree(self.tmp) == self.before
        assert (self.tmp / "unrelated.txt").read_text() == "not sphval's\n"


def leftovers(root: Path) -> list[str]:
    """Temporary folders and files sphval must not leave behind."""
    return [p.relative_to(root).as_posix() for p in root.rglob("*")
            if any(t in p.name for t in (".building-", ".old-", ".partial", ".tmp", ".checkpoint"))]


CASES: list[tuple[str, object]] = []


def case(name: str):
    def register(fn):
        CASES.append((name, fn))
        return fn
    return register


# ---- s1: a rerun with --replace whose new run fails keeps the old run byte for byte
@case("s1-cli-replace-with-a-failing-run-keeps-the-old-run")
def _(env):
    old = make_run(env.tmp / "run")
    env.freeze()
    r = cli(*FAILING, "--out", old, "--replace")
    line = one_line(r, 1, "run failed", "density error", "kept unchanged")
    assert str(old) in line
    env.unchanged()  # the old run byte for byte, and nothing of the failed one kept
    assert leftovers(env.tmp) == []


@case("s1-api-replace-with-a-failing-run-keeps-the-old-run")
def _(env):
    old = make_run(env.tmp / "run")
    env.freeze()
    with pytest.raises(api.FailedRunError) as info:
        api.run("dry-bed-1", out=old, replace=True, **FAILING_API)
    assert "density error" in info.value.reason and info.value.path == old
    assert isinstance(info.value, api.SphvalError)
    env.unchanged()
    assert api.load_run(old).completed  # still the earlier, completed run


@case("s1-a-failing-run-into-a-new-folder-is-kept-as-failed")
def _(env):
    r = cli(*FAILING, "--out", env.tmp / "new")
    one_line(r, 1, "run failed", "density error")
    assert json.loads((env.tmp / "new" / "meta.json").read_text())["status"] == "failed"
    assert not (env.tmp / "new" / "metrics.json").exists()  # a failed run is not compared
    assert leftovers(env.tmp) == []


@case("s1-a-run-with-probes-can-be-replaced")
def _(env):
    old = make_run(env.tmp / "run", probes=True)  # probes.csv is a run file
    env.freeze()
    one_line(cli(*FAILING, "--out", old, "--replace"), 1, "kept unchanged")
    env.unchanged()


# ---- s2: compare on a failed run says so first and exits 1
@case("s2-compare-a-failed-run-says-so-and-exits-1")
def _(env):
    d = make_run(env.tmp / "run", status="failed")
    env.freeze()
    r = cli("compare", d)
    line = one_line(r, 1, "the run failed", "density error", "--show-failed")
    assert r.out == ""  # no table
    env.unchanged()  # and no metrics.json written
    assert line == "sphval compare: " + api_error(lambda: api.compare(d), api.FailedRunError)
    env.unchanged()


@case("s2-compare-a-sanity-gate-failure")
def _(env):
    d = make_run(env.tmp / "run", status="failed", metrics=False)
    folders._edit_json(d / "meta.json", reason="sanity: energy grew by 12 % (bound 5 %)",
                       sanity={"passed": False, "failure": "sanity: energy grew by 12 %"})
    env.freeze()
    one_line(cli("compare", d), 1, "the run failed", "sanity: energy")
    env.unchanged()


@case("s2-show-failed-heads-the-table-with-the-failure")
def _(env):
    d = make_run(env.tmp / "run", status="failed", metrics=False)
    r = cli("compare", d, "--show-failed")
    assert r.rc == 1 and "Traceback" not in r.err, r.err
    assert r.out.splitlines()[0].startswith("FAILED RUN: density error")
    metrics = api.compare(d, show_failed=True)
    assert metrics["status"] == "failed" and metrics["reason"] == "density error"


@case("s2-a-completed-status-with-a-failed-sanity-gate-does-not-verify")
def _(env):
    d = make_run(env.tmp / "run", metrics=False)
    folders._edit_json(d / "meta.json", sanity={"passed": False, "failure": "sanity: speed"})
    env.freeze()
    one_line(cli("compare", d), 2, "meta.json", "sanity gate failed")
    env.unchanged()


# ---- s3: what is read is verified: compare and load_run refuse it alike
def _damage_config(**change):
    return lambda d: folders._edit_json(d / "config.json", **change)


def _write(name: str, data: str | bytes):
    def damage(d):
        p = d / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data) if isinstance(data, bytes) else p.write_text(data)
    return damage


DAMAGE = [
    ("non-numeric-dx", _damage_config(dx="abc"), "config.json", "'dx' is not a number"),
    ("changed-case", _damage_config(case="dry-bed-2"), "meta.json", "case 'dry-bed-1'"),
    ("unknown-key", _damage_config(dxx=0.02), "config.json", "unknown key 'dxx'"),
    ("garbage-metrics", _write("metrics.json", "garbage{"), "metrics.json", "invalid JSON"),
    ("foreign-metrics", _write("metrics.json", json.dumps(
        {"analysis_version": "x", "case": "wet-bed", "dx_m": 0.02, "summary": {}})),
     "metrics.json", "computed for case 'wet-bed'"),
    ("missing-meta", lambda d: (d / "meta.json").unlink(), "meta.json", "missing"),
    ("unknown-status", lambda d: folders._edit_json(d / "meta.json", status="running"),
     "meta.json", "status 'running'"),
    ("non-numeric-probes", _write("probes.csv", "t_s,p_a_Pa\n0,x\n"), "probes.csv", "'x'"),
    ("non-numeric-timeseries", _write("timeseries.csv", "t_s,x_front_m\n0,zero\n"),
     "timeseries.csv", "'zero'"),
    ("junk-snapshot", _write("snapshots/snapshot_0007.npz", b"\x00junk"),
     "snapshot_0007.npz", "not a sphval snapshot"),
    ("pickled-snapshot", _write("snapshots/snapshot_0007.npz", b"\x80\x04K\x01."),
     "snapshot_0007.npz", "not a sphval snapshot"),
]


def _refused_alike(name, damage, file, reason):
    def fn(env):
        d = make_run(env.tmp / "run")
        damage(d)
        env.freeze()
        line = one_line(cli("compare", d), 2, file, reason)
        assert line.startswith("sphval compare: error: ")
        env.unchanged()
        assert api_error(lambda: api.load_run(d)) == line[len("sphval compare: error: "):]
        assert api_error(lambda: api.compare(d)) == line[len("sphval compare: error: "):]
        env.unchanged()
    CASES.append((f"s3-{name}-is-refused-by-compare-and-load-run", fn))


for _name, _damage, _file, _reason in DAMAGE:
    _refused_alike(_name, _damage, _file, _reason)


@case("s3-a-cache-run-without-its-marker-is-not-completed")
def _(env):
    d = make_cache_run(env.tmp / KEY1, key=KEY1)
    (d / rundir.MARKER).unlink()
    env.freeze()
    one_line(cli("compare", d), 2, "no COMPLETE marker", "not completed")
    assert "no COMPLETE marker" in api_error(lambda: api.load_run(d))
    env.unchanged()


@case("s3-a-cache-run-whose-marker-disagrees-is-refused")
def _(env):
    d = make_cache_run(env.tmp / KEY1, key=KEY1)
    rundir.write_marker(d, KEY1, "failed")  # vouches for the files, with another status
    env.freeze()
    one_line(cli("compare", d), 2, "run.json", "the marker says 'failed'")
    env.unchanged()


@case("s3-a-snapshot-damaged-after-loading-is-one-error")
def _(env):
    d = make_run(env.tmp / "run")
    run = api.load_run(d)
    (d / "snapshots" / "snapshot_0000.npz").write_bytes(b"truncated")
    assert "not a sphval snapshot" in api_error(lambda: run.snapshots[0].position)
    assert "not a sphval snapshot" in api_error(lambda: run.snapshots[0].t)


# ---- s4: Results serves what the runs are, not a stale index or a broken manifest
def _cache(env, keys=(KEY1, KEY2), name="e") -> Path:
    res = env.tmp / "res"
    for key in keys:
        make_cache_run(res / "runs" / key, key=key)
        folders._edit_json(res / "runs" / key / "run.json", experiments=[name])
        rundir.write_marker(res / "runs" / key, key, "completed")
    (res / "experiments").mkdir()
    (res / "experiments" / f"{name}.json").write_text(json.dumps(
        {"name": name, "runs": [{"key": k, "label": k} for k in keys]}))
    return res


@case("s4-a-stale-index-with-fake-rows-is-not-served")
def _(env):
    res = _cache(env)
    (res / "index.csv").write_text("key,label,experiment,status,dx,front_rms_Z\n"
                                   "ffffffffffffffff,fake,e,completed,0.5,0.0001\n")
    env.freeze()
    table = api.Results(res).table()
    assert sorted(table["key"]) == [KEY1, KEY2] and "fake" not in set(table["label"])
    assert list(api.Results(res).table("e")["key"]) == [KEY1, KEY2]
    env.unchanged()  # read only: index.csv is left as it was


@case("s4-a-foreign-index-in-an-empty-folder-is-no-runs")
def _(env):
    res = env.tmp / "res"
    res.mkdir()
    (res / "index.csv").write_text("key,label,experiment,status\nffffffffffffffff,fake,e,completed\n")
    assert api.Results(res).table().empty and api.Results(res).runs() == []


@case("s4-a-broken-manifest-is-an-error-not-an-empty-experiment")
def _(env):
    res = _cache(env)
    for text, reason in (("{broken", "invalid JSON"), ('{"name": "e"}', "no list of runs"),
                         ('{"name": "other", "runs": []}', "names experiment 'other'"),
                         ('{"name": "e", "runs": [{"key": "../../x"}]}', "has no run key")):
        (res / "experiments" / "e.json").write_text(text)
        message = api_error(lambda: api.Results(res).experiment("e"))
        assert "e.json" in message and reason in message, message


@case("s4-report-of-a-broken-manifest-is-refused")
def _(env):
    res = _cache(env)
    (res / "experiments" / "e.json").write_text('{"name": "e", "runs": "all of them"}')
    env.freeze()
    r = cli("report", "e", "--results", res, "--out", env.tmp / "rep")
    one_line(r, 2, "e.json", "no list of runs", "sweep 'e' again")
    env.unchanged()  # no report folder


@case("s4-a-corrupt-run-is-named-not-dropped")
def _(env):
    res = _cache(env)
    p = res / "runs" / KEY2 / "timeseries.csv"
    p.write_text(p.read_text().replace("0.11", "0.12"))
    for call in (lambda: api.Results(res).table(), lambda: api.Results(res).runs(),
                 lambda: api.Results(res).experiment("e")):
        message = api_error(call)
        assert KEY2 in message and "timeseries.csv" in message and "corrupt" in message


@case("s4-an-unfinished-run-is-left-out-and-a-finished-one-is-read")
def _(env):
    res = _cache(env)
    (res / "runs" / KEY2 / rundir.MARKER).unlink()
    results = api.Results(res)
    assert list(results.table()["key"]) == [KEY1]
    assert [r.key for r in results.experiment("e")] == [KEY1]
    assert [r.key for r in results.runs(status="completed")] == [KEY1]


# ---- s5: the API refuses as the command line does, and leaves nothing behind
@case("s5-max-particles-that-is-not-an-integer")
def _(env):
    for bad in ("abc", float("nan"), 5.5, True, 0):
        env.freeze()
        message = api_error(lambda bad=bad: api.run("dry-bed-1", out=env.tmp / "out",
                                                     max_particles=bad))
        line = one_line(cli("run", "dry-bed-1", "--out", env.tmp / "out", "--max-particles",
                            str(bad)), 2, "--max-particles")
        assert line.endswith(message), (line, message)
        assert "integer" in message
        env.unchanged()
        message = api_error(lambda bad=bad: api.sweep("ci", results=env.tmp / "res",
                                                       max_particles=bad))
        assert "--max-particles" in message
        env.unchanged()


@case("s5-an-out-path-under-proc")
def _(env):
    out = "/proc/sphval-hostile/run"
    message = api_error(lambda: api.run("dry-bed-1", out=out, dx=0.02, t_end=0.005))
    line = one_line(cli("run", "dry-bed-1", "--dx", "0.02", "--t-end", "0.005", "--out", out),
                    2)
    assert line == f"sphval: error: {message}"
    assert not Path(out).exists()


@case("s5-a-refused-run-leaves-no-temporary-folder")
def _(env, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(env.tmp))
    env.freeze()
    for kw in ({"threads": -1}, {"backend": "fortran"}, {"max_particles": 10}, {"cs": 5.0}):
        api_error(lambda kw=kw: api.run("dry-bed-1", dx=0.02, t_end=0.005, **kw))
        env.unchanged()


@case("s5-a-refused-sweep-writes-no-manifest")
def _(env):
    env.freeze()
    for kw in ({"backend": "fortran"}, {"threads": -1}, {"max_particles": "abc"},
               {"progress": "yes"}, {"force": 1}):
        api_error(lambda kw=kw: api.sweep("ci", results=env.tmp / "res", jobs=1, **kw))
        env.unchanged()  # no results folder, no experiments/ci.json


@case("s5-plots-take-a-generator-as-a-list")
def _(env):
    runs = [api.load_run(make_run(env.tmp / n)) for n in ("a", "b")]
    as_list = api.plot_front(runs)
    as_gen = api.plot_front(r for r in runs)
    a, b = as_list.axes[0].lines, as_gen.axes[0].lines
    assert [ln.get_label() for ln in a] == [ln.get_label() for ln in b]
    assert sum(ln.get_label().startswith("dry-bed-1") for ln in b) == 2  # both runs drawn
    assert all(np.array_equal(x.get_ydata(), y.get_ydata(), equal_nan=True) 
               for x, y in zip(a, b, strict=True))
    # the probe check sees every run of a generator (it used to see none)
    assert "no probe column 'p_sensor2_Pa'" in api_error(lambda: api.plot_sensor(r for r in runs))


@case("s5-an-empty-selection-is-a-clear-error")
def _(env):
    run = api.load_run(make_run(env.tmp / "a"))
    for call in (lambda: api.plot_front([]), lambda: api.plot_front(iter([])),
                 lambda: api.plot_sensor([]), lambda: api.plot_snapshot(run, [])):
        assert "empty" in api_error(call)
    assert "expected a Run" in api_error(lambda: api.plot_front("runs/a"))
    assert api.plot_snapshot(run, iter([0])) is not None


# ---- s6: the examples end in one line on an empty results folder or an out that is a file
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))


@case("s6-examples-refuse-an-out-that-is-a-file")
def _(env, monkeypatch):
    a_file = env.tmp / "out"
    a_file.write_text("mine")
    env.freeze()
    monkeypatch.setattr(sys, "excepthook", sys.excepthook)  # the scripts install their own
    for script in EXAMPLES:
        monkeypatch.setattr(sys, "argv", [str(script), "--tiny", "--out", str(a_file)])
        err = io.StringIO()
        with contextlib.redirect_stderr(err), pytest.raises(SystemExit) as info:
            runpy.run_path(str(script), run_name="__main__")
        assert info.value.code == 2, script.name
        assert err.getvalue().count("\n") == 1 and "is not a directory" in err.getvalue()
        env.unchanged()


@case("s6-an-example-on-an-empty-results-folder")
def _(env, monkeypatch):
    """In this process: the script raises sphval's one-line error, and the hook it installs
    (what the interpreter calls for an uncaught exception) prints one line and exits 2."""
    (env.tmp / "empty").mkdir()
    script = ROOT / "examples" / "sweep_error_vs_dx.py"
    monkeypatch.setenv("SPHVAL_EXAMPLE_RESULTS", str(env.tmp / "empty"))
    monkeypatch.setattr(sys, "argv", [str(script), "--out", str(env.tmp / "o")])
    monkeypatch.setattr(sys, "excepthook", sys.excepthook)
    with pytest.raises(api.SphvalError) as info:
        runpy.run_path(str(script), run_name="__main__")
    err = io.StringIO()
    with contextlib.redirect_stderr(err), pytest.raises(SystemExit) as done:
        sys.excepthook(info.type, info.value, info.tb)
    r = Result(done.value.code, "", err.getvalue())
    one_line(r, 2, "sweep_error_vs_dx.py: error:", "no experiment 'ci'", "empty")
    assert list((env.tmp / "empty").iterdir()) == []


# ----------------------------------------------------------------------------- the walk
@pytest.mark.parametrize("fn", [fn for _, fn in CASES], ids=[name for name, _ in CASES])
def test_hostile_surface(fn, tmp_path, monkeypatch):
    import inspect

    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("SPHVAL_MAX_PARTICLES", raising=False)
    env = Env(tmp_path)
    if "monkeypatch" in inspect.signature(fn).parameters:
        fn(env, monkeypatch)
    else:
        fn(env)


def test_every_class_has_cases():
    by_class: dict[str, int] = {}
    for name, _ in CASES:
        by_class[name[:2]] = by_class.get(name[:2], 0) + 1
    assert set(by_class) == {"s1", "s2", "s3", "s4", "s5", "s6"}, by_class
    assert len({name for name, _ in CASES}) == len(CASES)

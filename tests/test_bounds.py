"""The bounds table (issue 30, item 4): every number a user can type has a finite range and a
reason; the command line and the API refuse the same values through the same function;
bench's repeat is bounded and its thread count is clamped with run's warning; the page
docs/bounds.md lists the table."""

from __future__ import annotations

import argparse
import io
import math
from contextlib import redirect_stderr
from pathlib import Path

import pytest

from sphval import api
from sphval.cli import main
from sphval.harness import bench
from sphval.solver import bounds as B
from sphval.solver import execution as E
from sphval.solver.config import FIELDS, ConfigError
from sphval.solver.setup import resolve

REPO = Path(__file__).resolve().parents[1]


def test_every_number_has_a_finite_range_and_a_reason():
    rows = B.table()
    names = [b.name for b in rows]
    assert len(names) == len(set(names))
    numeric = [n for n, f in FIELDS.items() if not isinstance(f.default, (bool, str))]
    assert set(numeric) <= set(names)  # every number field is a row
    for b in rows:
        assert b.kind in (int, float) and b.finite, b
        assert math.isfinite(b.lo) and math.isfinite(b.hi) and b.lo < b.hi, b
        assert b.why.strip(), f"{b.name}: no reason (sphval.solver.bounds.FIELD_REASONS)"
    for name in ("max_particles", "max_runs", "jobs", "threads", "steps", "repeat",
                 "front_min_neighbours", "threshold", "relative_to"):
        assert name in names


def test_docs_list_the_table():
    page = (REPO / "docs" / "bounds.md").read_text()
    assert page == B.markdown(), ("docs/bounds.md is stale: python -m sphval.solver.bounds > "
                                  "docs/bounds.md")
    for b in B.table():
        assert f"| `{b.name}` | {b.kind.__name__} | {b.interval()} |" in page


@pytest.mark.parametrize("name, value, ok", [
    ("repeat", 1, 1), ("repeat", 100, 100), ("repeat", "7", 7), ("repeat", 101, None),
    ("repeat", 0, None), ("repeat", True, None), ("repeat", 3.0, None), ("repeat", "3.0", None),
    ("repeat", "1_0", None), ("repeat", "abc", None), ("repeat", None, None),
    ("max_particles", float("nan"), None), ("max_particles", "abc", None),
    ("max_particles", 10**12, 10**12), ("max_particles", 10**12 + 1, None),
    ("threads", 0, 0), ("threads", -1, None), ("threads", 65536, 65536),
    ("threshold", 0.0, None), ("threshold", 1e-9, 1e-9), ("threshold", float("inf"), None),
    ("relative_to", float("-inf"), None), ("relative_to", -2, -2.0), ("relative_to", "1.5", 1.5),
    ("dx", 1.0, 1.0), ("dx", 0.0, None), ("dx", float("nan"), None),
])
def test_check(name, value, ok):
    if ok is None:
        with pytest.raises(ConfigError) as info:
            B.check(name, value)
        assert name in str(info.value) and "\n" not in str(info.value)
    else:
        got = B.check(name, value)
        assert got == ok and type(got) is B.bound(name).kind


def test_argtype_refuses_with_the_allowed_range():
    parse = B.argtype("repeat")
    assert parse("5") == 5
    with pytest.raises(argparse.ArgumentTypeError, match=r"expected an integer in \[1, 100\], "
                                                         r"got '1000'"):
        parse("1000")


@pytest.mark.parametrize("value", ["0", "1", "1024", "1025", "abc", "nan", "1.5", "-1", "1_0"])
def test_cli_and_api_refuse_the_same_jobs(value, tmp_path, capsys):
    toml = tmp_path / "e.toml"
    toml.write_text('name = "e"\n[base]\ncase = "dry-bed-1"\ndx = 0.02\nt_end = 0.005\n')
    try:
        rc = main(["sweep", str(toml), "--results", str(tmp_path / "r"), "--dry-run", "--jobs",
                   value])
    except SystemExit as exc:  # argparse's one line
        rc = exc.code
    err = capsys.readouterr().err
    try:
        api.sweep(toml, results=tmp_path / "r", dry_run=True,
                  jobs=int(value) if value.lstrip("-").isdigit() else value)
        api_ok = True
    except api.SphvalError as exc:
        api_ok = False
        assert "jobs" in str(exc)
    assert (rc == 0) == api_ok, (value, err)
    assert rc in (0, 2) and not (tmp_path / "r").exists()


@pytest.mark.parametrize("kw, word", [
    # max_particles is read as --max-particles reads it (the flag's argparse type)
    (dict(max_particles="abc"), "'abc'"),
    (dict(max_particles=float("nan")), "nan"),
    (dict(max_particles=0), "0"),
    (dict(threads=-1), "threads=-1"),
    (dict(threads=10**6), "threads=1000000"),
    (dict(threads="many"), "threads='many'"),
])
def test_api_run_refuses_in_one_line_and_leaves_no_folder(kw, word, tmp_path, monkeypatch):
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # where out=None would make its folder
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)
    with pytest.raises(api.SphvalError) as info:
        api.run("dry-bed-1", dx=0.02, t_end=0.002, **kw)
    message = str(info.value)
    assert word in message and "\n" not in message
    assert "max_particles" in message or "max-particles" in message or "threads" in message
    assert list(tmp_path.iterdir()) == []


def test_api_sweep_refuses_bad_threads_before_writing(tmp_path):
    toml = tmp_path / "e.toml"
    toml.write_text('name = "e"\n[base]\ncase = "dry-bed-1"\ndx = 0.02\nt_end = 0.005\n')
    for kw in (dict(threads=-1), dict(threads=10**6), dict(max_particles="x"),
               dict(backend="f"), dict(jobs=5000)):
        with pytest.raises(api.SphvalError):
            api.sweep(toml, results=tmp_path / "r", **kw)  # not a dry run: would write
        assert not (tmp_path / "r").exists(), kw


def test_front_min_neighbours_is_bounded_by_the_kernel_support():
    # Wendland C2, h/dx = 1.5 in 2D: pi (3)^2 = 28.3 lattice sites inside the support
    assert resolve("dry-bed-1", {"front_min_neighbours": 28}).front_min_neighbours == 28
    with pytest.raises(ConfigError, match=r"front_min_neighbours=29 .* allowed <= 28"):
        resolve("dry-bed-1", {"front_min_neighbours": 29})
    # a wider support holds more: the Gaussian cut at 3 h, h/dx = 2 -> pi 6^2 = 113
    wide = resolve("dry-bed-1", {"front_min_neighbours": 113, "kernel": "gaussian",
                                 "h_over_dx": 2.0})
    assert wide.front_min_neighbours == 113
    with pytest.raises(ConfigError, match="front_min_neighbours=1000000"):
        resolve("dry-bed-1", {"front_min_neighbours": 10**6})


def test_bench_repeat_and_steps_are_bounded_before_anything_runs(monkeypatch):
    monkeypatch.setattr(bench, "bench_case", lambda *a, **k: pytest.fail("ran"))
    for kw in (dict(repeat=10**6), dict(repeat=0), dict(steps=10**9), dict(steps="x")):
        with pytest.raises(ConfigError):
            bench.bench_compare("dry-bed-1", 0.02, **kw)


def _stderr(fn):
    buf = io.StringIO()
    with redirect_stderr(buf):
        value = fn()
    return value, buf.getvalue()


def test_bench_threads_above_the_limit_warn_as_run_does(monkeypatch):
    monkeypatch.setattr(E, "thread_limit", lambda: 2)
    monkeypatch.delenv("SPHVAL_THREADS", raising=False)
    ex_run, warned_run = _stderr(lambda: E.Execution.from_env("numba", 999))  # run's path
    exs, warned_bench = _stderr(lambda: bench.bench_executions(["numba"], 999))
    assert warned_run and warned_bench == warned_run
    assert "--threads=999" in warned_run and "using 2" in warned_run
    assert exs == [ex_run] and ex_run.threads == 2
    # SPHVAL_THREADS is named as such; a count within the limit says nothing
    monkeypatch.setenv("SPHVAL_THREADS", "50")
    _, warned = _stderr(lambda: bench.bench_executions(["numba"], None))
    assert "SPHVAL_THREADS=50" in warned
    monkeypatch.setenv("SPHVAL_THREADS", "1")
    exs, warned = _stderr(lambda: bench.bench_executions(None, None))
    assert warned == "" and [(e.backend, e.threads) for e in exs] == [("numpy", 1), ("numba", 1)]


def test_bench_command_clamps_with_the_warning(monkeypatch, capsys):
    import sphval.cli as C

    monkeypatch.setattr(E, "thread_limit", lambda: 2)
    monkeypatch.delenv("SPHVAL_THREADS", raising=False)
    seen = []

    def fake(case, dx, **kw):
        seen.append(kw["executions"])
        raise KeyboardInterrupt  # stop here: nothing is timed

    monkeypatch.setattr(C, "bench_compare", fake)
    assert main(["bench", "--dx", "0.02", "--steps", "1", "--backend", "numba",
                 "--threads", "999"]) == 130
    err = capsys.readouterr().err
    assert "sphval: warning: --threads=999 is more threads than numba can start here" in err
    assert [(e.backend, e.threads) for e in seen[0]] == [("numba", 2)]

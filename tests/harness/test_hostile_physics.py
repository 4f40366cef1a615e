"""Hostile cases for issue 30's physics classes (items 5, 6, 8 and 9), through the command
line where a user meets them:

* p - probes against the geometry at every dx: a gauge on the end wall or within h of a
  wall, a probe or velocity probe inside a thin obstacle at a coarse dx (one line, exit 2,
  nothing written), and a sensor that never had a sample (no band fraction, peak or
  impulse, "no samples" in the compare table);
* m - the sanity gate's Mach bound and density error: a run faster than its Mach bound
  fails (exit 1, no comparison, meta.json says why), a completed run records both margins,
  a sound speed below the flow speed never completes;
* k - the compiled cache follows the source: a term edited in a copy of the package is
  compiled again, not loaded from the cache;
* w - warnings recorded, not sprayed: sweeps and runs print no raw RuntimeWarning.

Each refusal asserts exactly one line on stderr naming the bad value, exit status 2, no
traceback, nothing written in the case's folder. Simulations are tiny (NumPy backend,
dx = 0.02-0.024 m, a few hundredths of a second) except where a real process is the point.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import sphval
from cli_harness import assert_refused, cli

SPHVAL_ROOT = Path(sphval.__file__).resolve().parents[1]
NUMPY = ["--backend", "numpy"]


# ----------------------------------------------------------------------------- harness
def sphval_process(*argv, cwd=None, timeout=300) -> subprocess.CompletedProcess:
    """``python -m sphval ARGV`` in its own process: what a user's terminal shows (pytest
    would otherwise collect the warnings before they reach stderr)."""
    env = dict(os.environ, PYTHONPATH=str(SPHVAL_ROOT), NUMBA_NUM_THREADS="1")
    return subprocess.run([sys.executable, "-m", "sphval", *map(str, argv)], env=env, cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


def listing(root: Path) -> list[str]:
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*"))


CASES: list[tuple[str, object]] = []


def case(name: str):
    def register(fn):
        CASES.append((name, fn))
        return fn
    return register


def refused(name: str, argv, *names):
    """A case: ``sphval ARGV --out TMP/o`` is refused naming ``names``, nothing written."""
    def fn(tmp: Path):
        before = listing(tmp)
        assert_refused(cli(*argv, "--out", tmp / "o"), *names)
        assert listing(tmp) == before
    CASES.append((name, fn))


# ---- class p: probes against the geometry at every dx
for dx in ("0.024", "0.012"):
    refused(f"p-gauge-on-the-end-wall-dx-{dx}",
            ["run", "lobovsky-2d", "--dx", dx, "--t-end", "0.005", "--set", "level_probes=1.61"],
            "level probe 1", "0 m from the wall x = 1.61", "at least h")
refused("p-gauge-within-h-of-the-back-wall",
        ["run", "dry-bed-1", "--dx", "0.02", "--t-end", "0.005", "--set", "level_probes=0.029"],
        "level probe 1", "from the wall x = 0", "h = 0.03 m")
refused("p-gauge-beside-the-column",
        ["run", "column-3d", "--t-end", "0.005", "--set", "level_probes=0.89:0.3"],
        "level probe 1", "from the obstacle x 0.9..1.02")
refused("p-gauge-outside-the-tank",
        ["run", "dry-bed-1", "--dx", "0.02", "--t-end", "0.005", "--set", "level_probes=1.2"],
        "level probe 1", "outside the tank")
THIN = ["--set", "obstacle_x0=0.9", "--set", "obstacle_x1=0.91"]  # a 1 cm plate, dx = 4 cm
refused("p-probe-inside-a-thin-obstacle-at-coarse-dx",
        ["run", "column-3d", "--t-end", "0.005", *THIN, "--set", "pressure_probes=p:0.905:0.3:0.1"],
        "pressure probe p", "inside the obstacle x 0.9..0.91")
refused("p-velocity-probe-inside-a-thin-obstacle-at-coarse-dx",
        ["run", "column-3d", "--t-end", "0.005", *THIN, "--set", "probe_x=0.905",
         "--set", "probe_y=0.3", "--set", "probe_z=0.1"], "velocity probe", "inside the obstacle")
refused("p-probe-inside-the-spheric-box-near-its-face",
        ["run", "spheric-test2-3d", "--t-end", "0.005",
         "--set", "pressure_probes=p:2.40:0.4965:0.021"], "pressure probe p", "inside the obstacle")


@case("p-a-sensor-that-never-had-water-has-no-metrics")
def _(tmp):
    """Lobovsky's sensors at the end wall before the water arrives (t < 0.05 s): every
    sample is missing. The band fraction used to be computed from zeros (1.0 inside a band
    around 0); now each metric is None and the table says why."""
    r = cli("run", "lobovsky-2d", "--dx", "0.024", "--t-end", "0.05", *NUMPY, "--out", tmp / "o")
    assert r.rc == 0 and "Traceback" not in r.err, r.err
    block = json.loads((tmp / "o" / "metrics.json").read_text())["pressure"]
    s2 = block["sensors"]["sensor2"]
    assert s2["missing_fraction"] == 1.0
    for kind in ("raw", "filtered", "wall", "wall_fixed"):
        assert s2[kind]["band"]["fraction"] is None and s2[kind]["peak"] is None, kind
        assert s2[kind]["impulse"] is None and s2[kind]["reason"].startswith("no samples")
    for name in ("sensor1", "sensor3", "sensor4"):
        assert block["sensors"][name]["raw"]["peak"] is None
    assert "no samples" in r.out and "missing (dry) samples: 100.0%" in r.out


# ---- class m: the sanity gate's Mach bound and density error
def _bounds(monkeypatch, case_name, **bounds):
    from sphval.solver.cases import CASES as PRESETS

    c = PRESETS[case_name]
    monkeypatch.setitem(PRESETS, case_name, dataclasses.replace(
        c, sanity=dataclasses.replace(c.sanity, **bounds)))


@case("m-a-run-past-its-mach-bound-fails-without-a-comparison")
def _(tmp, monkeypatch):
    _bounds(monkeypatch, "dry-bed-1", mach_limit=0.01)  # dry bed I reaches Ma 0.05 at c = 35
    r = cli("run", "dry-bed-1", "--dx", "0.02", "--t-end", "0.05", *NUMPY, "--out", tmp / "o")
    assert "Traceback" not in r.err and r.rc == 1, (r.rc, r.err)
    assert "Mach number" in r.err and "allowed sound_speed >=" in r.err
    meta = json.loads((tmp / "o" / "meta.json").read_text())
    assert meta["status"] == "failed" and meta["reason"].startswith("sanity: ")
    assert meta["sanity"]["passed"] is False and meta["sanity"]["mach_over_limit"] > 1.0
    assert not (tmp / "o" / "metrics.json").exists() and "RMS" not in r.out


@case("m-a-completed-run-records-its-mach-and-density-margins")
def _(tmp):
    r = cli("run", "dry-bed-1", "--dx", "0.02", "--t-end", "0.05", *NUMPY, "--out", tmp / "o")
    assert r.rc == 0, r.err
    s = json.loads((tmp / "o" / "meta.json").read_text())["sanity"]
    assert s["passed"] and 0.0 < s["mach_max"] < s["bounds"]["mach_limit"]
    assert 0.0 < s["mach_over_limit"] < 1.0 and s["bounds"]["mach_reason"]
    assert 0.0 < s["density_error_max"] < s["density_error_limit"] == 0.1
    assert 0.0 < s["density_error_over_limit"] < 1.0 and s["bounds"]["density_reason"]


@case("m-sound-speed-below-the-flow-speed-never-completes")
def _(tmp):
    """The issue's run (c = 2 m/s, front 2.8 m/s, density error 63 % with the stop raised):
    refused before it runs, or failed by the gate; never completed, never compared."""
    r = cli("run", "dry-bed-1", "--dx", "0.02", "--t-end", "0.25", *NUMPY, "--set",
            "sound_speed=2", "--set", "density_error_limit=10", "--out", tmp / "o")
    assert "Traceback" not in r.err and r.rc in (1, 2), (r.rc, r.err)
    assert not (tmp / "o" / "metrics.json").exists() and "RMS" not in r.out
    if r.rc == 1:
        meta = json.loads((tmp / "o" / "meta.json").read_text())
        assert meta["status"] == "failed" and "Mach number" in meta["reason"]
    else:
        assert len(r.err_lines) == 1 and "sound_speed" in r.err_lines[0], r.err


@case("m-a-sweep-counts-a-mach-failure-as-failed")
def _(tmp, monkeypatch):
    _bounds(monkeypatch, "dry-bed-1", mach_limit=0.01)
    toml = tmp / "m.toml"
    toml.write_text('name = "m"\n[base]\ncase = "dry-bed-1"\ndx = 0.02\nt_end = 0.05\n')
    r = cli("sweep", toml, "--results", tmp / "res", "--jobs", "1", "--no-report", *NUMPY)
    assert "Traceback" not in r.err and r.rc == 1 and "1 failed" in r.out, (r.out, r.err)
    (run,) = [p for p in (tmp / "res" / "runs").iterdir() if p.is_dir() and "." not in p.name]
    info = json.loads((run / "run.json").read_text())
    assert info["status"] == "failed" and "Mach number" in info["reason"]


# ---- class k: the compiled cache follows the source
@case("k-an-edited-term-is-compiled-again-not-loaded")
def _(tmp):
    """A copy of the package whose compiled function (in a file that never changes) inlines
    eq. (11)'s pressure term: after the term is edited the next process compiles it again
    and computes the edited term, where Numba alone loaded the cached old one."""
    pkg = tmp / "src" / "sphval"
    shutil.copytree(SPHVAL_ROOT / "sphval", pkg, ignore=shutil.ignore_patterns("__pycache__"))
    (pkg / "solver" / "fast" / "probe_term.py").write_text(
        "from numba import njit\n\nfrom .terms import pressure_pair\n\n\n"
        "@njit(cache=True)\ndef f(a, b, F):\n    return pressure_pair(a, b, F)\n")
    code = ("import json; from sphval.solver.fast import probe_term as P; v = P.f(1.0, 2.0, 0.5); "
            "print(json.dumps([v, sum(P.f.stats.cache_hits.values())]))")
    env = dict(os.environ, PYTHONPATH=str(pkg.parent), NUMBA_CACHE_DIR=str(tmp / "cache"))

    def value():
        done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, timeout=300)
        assert done.returncode == 0, done.stderr[-2000:]
        return json.loads(done.stdout.strip().splitlines()[-1])

    assert value() == [-1.5, 0] and value() == [-1.5, 1]  # compiled, then loaded
    eq = pkg / "solver" / "equations.py"
    term = "    return -(p_over_rho2_a + p_over_rho2_b) * F\n"
    assert eq.read_text().count(term) == 1
    eq.write_text(eq.read_text().replace(term, "    return -4.0 * (p_over_rho2_a + p_over_rho2_b) * F\n"))
    assert value() == [-6.0, 0]  # compiled again from the edited term


# ---- class w: warnings recorded, not sprayed
def _no_raw_warnings(err: str) -> None:
    for word in ("RuntimeWarning", "Warning:", "warnings.warn", "Traceback"):
        assert word not in err, err[-3000:]


@case("w-a-sweep-with-probes-prints-no-raw-warning")
def _(tmp):
    """A real sweep and its report (the analysis reads probes.csv with dry sensors, filters
    and integrates them): nothing but sphval's own lines on stderr."""
    toml = tmp / "w.toml"
    toml.write_text('name = "w"\n[base]\ncase = "lobovsky-2d"\ndx = 0.024\nt_end = 0.05\n'
                    '[[groups]]\nlabel = "lob"\n[[groups]]\nlabel = "rest"\n'
                    'base = { case = "hydrostatic-tank", dx = 0.02, t_end = 0.02 }\n'
                    # dry bed I to T = 0.7: Martin & Moyce's points are covered for some time
                    # shifts only (the best-shift search met inf - inf: a RuntimeWarning)
                    '[[groups]]\nlabel = "db1"\n'
                    'base = { case = "dry-bed-1", dx = 0.02, t_end = 0.05 }\n'
                    'product = { density_error_limit = [1e-9, 0.1] }\n')
    done = sphval_process("sweep", toml, "--results", tmp / "res", "--jobs", "2", *NUMPY,
                          cwd=tmp)
    assert done.returncode == 1 and "1 failed" in done.stdout, done.stderr[-3000:]
    _no_raw_warnings(done.stderr)
    assert all(ln.startswith("sphval") for ln in done.stderr.splitlines() if ln.strip()), done.stderr


@case("w-the-best-time-shift-near-the-edge-of-coverage-warns-nothing")
def _(tmp):
    """A simulation covering the reference for some shifts only: the bounded search used to
    compare infinite RMS values (inf - inf, "invalid value encountered in scalar
    subtract"); it now finds the covered optimum without a warning."""
    import warnings

    import numpy as np

    from sphval.validation.metrics import best_time_shift

    Tr = np.array([0.4, 0.8, 1.2, 1.6, 2.0, 2.4, 2.8])
    for t_end, want in ((0.9, 0.3), (1.1, 0.1)):
        Ts = np.linspace(0.0, t_end, 20)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            r = best_time_shift(Ts, 1.0 + Ts, Tr, 1.0 + Tr)
        # min_points = 3 reference points need a shift of at least 1.2 - t_end; Z = 1 + T
        # then misses by exactly that shift
        assert r["shift"] == pytest.approx(want, abs=1e-6) and r["n_used"] == 3
        assert r["rms_shifted"] == pytest.approx(want, abs=1e-6)


@case("w-a-report-whose-sensors-have-no-value-draws-no-empty-legend")
def _(tmp):
    """Every run's sensor-2 metrics None (sensors without samples): the effects figure is
    left out instead of drawn empty (matplotlib warned "No artists with labels found")."""
    import warnings
    from types import SimpleNamespace

    from sphval.report.figures.common import FigureWriter
    from sphval.report.sections.pressure import _effects_figure

    runs = [SimpleNamespace(completed=True, dx=dx, config={"dx": dx}, key=f"k{dx}",
                            label=f"run {dx}", metrics={"summary": {"p2_peak": None}})
            for dx in (0.012, 0.006)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = _effects_figure(FigureWriter(tmp / "rep"), runs, [("p2_peak", None, "peak")],
                              "effects", "caption")
    assert fig is None and list((tmp / "rep" / "figures").iterdir()) == []
    runs[0].metrics["summary"]["p2_peak"] = 1.5  # one value: drawn, with its legend
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = _effects_figure(FigureWriter(tmp / "rep"), runs, [("p2_peak", None, "peak")],
                              "effects", "caption")
    assert fig is not None and (tmp / "rep" / fig.png).is_file()


# ----------------------------------------------------------------------------- the walk
@pytest.mark.parametrize("fn", [fn for _, fn in CASES], ids=[name for name, _ in CASES])
def test_hostile_physics(fn, tmp_path, monkeypatch, request):
    import inspect

    monkeypatch.chdir(tmp_path)
    if "monkeypatch" in inspect.signature(fn).parameters:
        fn(tmp_path, monkeypatch)
    else:
        fn(tmp_path)


def test_corpus_covers_every_class():
    classes = {name.split("-")[0] for name, _ in CASES}
    assert classes == {"p", "m", "k", "w"} and len(CASES) >= 16, classes


def test_sweep_analysis_counts_warnings_instead_of_printing_them(tmp_path, capsys):
    """A numeric edge in a sweep's analysis (here: a RuntimeWarning raised by a stand-in
    analysis) reaches stderr as one sphval line, not as Python's warning text."""
    import warnings

    from sphval.harness.sweep import _quietly

    def analysis(run_dir):
        warnings.warn("invalid value encountered in scalar subtract", RuntimeWarning,
                      stacklevel=1)
        return "done"

    assert _quietly(analysis, tmp_path / "runs" / "abc") == "done"
    err = capsys.readouterr().err
    assert err.startswith("sphval: analysis of abc: numerical warnings: invalid value")
    assert "RuntimeWarning" not in err and len(err.strip().splitlines()) == 1

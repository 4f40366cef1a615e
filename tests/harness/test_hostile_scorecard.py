"""Hostile scorecard declarations and numbers (issue 30, items 3 and 4), walked through the
command line in the style of tests/harness/test_hostile.py.

Each refused case writes its scorecard file (or names a flag) in the case's own folder and
asserts exit status 2, exactly one line on stderr naming the bad value, no traceback,
nothing written in the folder (no results, no report) and nothing run: the sweep is
replaced by a function that fails the case if it is ever called. The classes:

* sA: a row sets what a target fixes (case, dx, t_end, a key of its ``set`` table);
* sB: a row contradicts itself (settings against its name, settings on default/paper, an
  unknown model, a polynomial gate without coefficients, c beside the ratio model, a value
  that changes nothing);
* sC: a target no row can run, a [check] row with no runnable cell;
* sD: thresholds, references and the file's other numbers not finite or out of range;
* sE: ``--against`` that is not this scorecard's results (a system file, binary, another
  card's CSV, the same targets at other resolutions, a damaged CSV), refused before any run;
* sF: ``--max-runs`` and ``SPHVAL_MAX_RUNS``, as in ``sweep``;
* sG: numbers on the command line bounded by the one table (``bench --repeat``, ``--steps``,
  ``--threads``, ``--jobs``, ``--max-runs``, configuration keys such as
  ``front_min_neighbours``);
* sH: legitimate inputs handled (a gate row's n/a cells, ``--against`` the card's own CSV).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from cli_harness import Result, assert_refused, tree
from cli_harness import cli as _cli

CALL_LIMIT_S = 60  # a declaration check takes well under a second; a hang fails the case


def cli(*argv):
    return _cli(*argv, limit_s=CALL_LIMIT_S)

FRONT = """
[[targets]]
name = "front"
case = "dry-bed-1"
metric = "summary.front_rms_Z_shifted"
resolutions = [0.02, 0.0125]
t_end = 0.1
threshold = 0.04
source = "Table 2 reading grid"
"""
REST = """
[[targets]]
name = "rest"
case = "hydrostatic-tank"
metric = "derived.at_rest_speed_ratio"
resolutions = [0.025, 0.02]
t_end = 0.04
threshold = 1.0
source = "2 % of sqrt(g H)"
"""
WET = """
[[targets]]
name = "stoker"
case = "wet-bed"
metric = "analytical.by_estimator.@default.speed_ratio"
relative_to = 1.0
resolutions = [0.02, 0.015]
t_end = 0.05
set = { downstream_depth = 0.08 }
threshold = 0.1
source = "a declared tolerance"
"""


def card(rows='["default", "cs=0"]', targets=FRONT + REST, head="", settings=""):
    return (f'name = "h"\n{head}\n[variants]\nrows = {rows}\n'
            + (f"[variants.settings]\n{settings}\n" if settings else "") + targets)


# ----------------------------------------------------------------------------- harness
class Env:
    def __init__(self, tmp: Path):
        self.tmp = tmp

    def file(self, name: str, text: str | bytes) -> Path:
        p = self.tmp / name
        p.write_bytes(text) if isinstance(text, bytes) else p.write_text(text)
        return p

    def scorecard(self, *extra, text: str | None = None) -> Result:
        """``sphval scorecard`` on ``text`` (written as h.toml) into the case's folder,
        checked to write nothing there."""
        toml = self.file("h.toml", text) if text is not None else None
        before = tree(self.tmp)
        args = ["scorecard"] + ([toml] if toml else []) + ["--results", self.tmp / "res",
                                                           "--out", self.tmp / "rep", *extra]
        r = cli(*args)
        if r.rc == 2:
            assert tree(self.tmp) == before, "a refused scorecard wrote something"
        return r


@pytest.fixture
def env(tmp_path, monkeypatch):
    import sphval.harness.sweep as sweep

    def never(*a, **k):
        raise AssertionError("a run was started")

    monkeypatch.setattr(sweep, "run_sweep", never)
    monkeypatch.setattr(sweep, "simulate_run", never)
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("SPHVAL_MAX_RUNS", raising=False)
    monkeypatch.delenv("SPHVAL_THREADS", raising=False)
    return Env(tmp_path)


CASES: list[tuple[str, object]] = []


def case(name: str):
    def register(fn):
        CASES.append((name, fn))
        return fn
    return register


def refused(name: str, text: str, *words, extra=()):
    """A case: the scorecard ``text`` is refused naming ``words``, nothing written or run."""
    def fn(env: Env):
        assert_refused(env.scorecard(*extra, text=text), *words)
    CASES.append((name, fn))


def refused_cli(name: str, argv, *words):
    """A case: ``sphval ARGV`` (may use {tmp}) is refused naming ``words``."""
    def fn(env: Env):
        before = tree(env.tmp)
        assert_refused(cli(*[str(a).format(tmp=env.tmp) for a in argv]), *words)
        assert tree(env.tmp) == before
    CASES.append((name, fn))


# ---- sA: a row may not set what a target fixes
refused("sA-row-sets-dx", card('["default", "dx=0.01"]'), "row 'dx=0.01' sets dx",
        "target 'front'", "its resolutions dx = 0.02, 0.0125")
refused("sA-row-sets-t_end", card('["default", "t_end=1.0"]'), "row 't_end=1.0' sets t_end",
        "target 'front'", "t_end = 0.1 s")
refused("sA-row-sets-case", card('["default", "case=wet-bed"]'), "row 'case=wet-bed' sets case",
        "target 'front'", "its case 'dry-bed-1'")
refused("sA-combined-row-sets-dx", card('["default", "cs=0+dx=0.005"]'), "sets dx",
        "target 'front'")
refused("sA-settings-set-t_end", card(settings='"cs=0" = { t_end = 2.0 }'),
        "row 'cs=0' sets t_end", "target 'front'")
refused("sA-row-sets-a-targets-set-key", card('["default", "downstream_depth=0.02"]',
                                              targets=FRONT + WET),
        "row 'downstream_depth=0.02' sets downstream_depth", "target 'stoker'",
        "in its set table")

# ---- sB: rows that contradict themselves are refused, saying why (not n/a cells)
refused("sB-settings-undo-the-rows-change", card('["default", "kernel=gaussian"]',
                                                 settings='"kernel=gaussian" = { kernel = "wendland-c2" }'),
        "row 'kernel=gaussian'", "settings set kernel", "cannot both hold")
refused("sB-settings-on-default", card(settings='default = { cs = 0.3 }'), "row 'default'",
        "takes no settings")
refused("sB-settings-on-paper", card('["default", "paper"]', settings='paper = { h_over_dx = 2.0 }'),
        "row 'paper'", "takes no settings")
refused("sB-unknown-model-in-settings", card(settings='"cs=0" = { wall_model = "magic" }'),
        "row 'cs=0'", "wall_model has no entry 'magic'")
refused("sB-unknown-model-in-name", card('["default", "turbulence=k-epsilon"]'),
        "turbulence has no entry 'k-epsilon'")
refused("sB-polynomial-gate-without-coefficients", card('["default", "gate=polynomial"]'),
        "row 'gate=polynomial' contradicts itself", "gate_coefficients is empty")
refused("sB-sound-speed-beside-the-ratio-model",
        card('["default", "sound_speed_model=ratio"]',
             settings='"sound_speed_model=ratio" = { sound_speed = 60.0 }'),
        "contradicts itself", "give one of them")
refused("sB-dt-without-a-fixed-step", card('["default", "dt=1e-5"]'), "contradicts itself",
        "dt=1e-05 has no effect", "timestep=fixed")
refused("sB-delta-without-density-diffusion", card('["default", "density_diffusion=none+delta=0.3"]'),
        "delta=0.3 has no effect")
refused("sB-out-of-range-setting", card(settings='"cs=0" = { h_over_dx = 9.0 }'),
        "row 'cs=0'", "h_over_dx=9.0")
refused("sB-sound-speed-factor-nan", card('["default", "sound_speed_factor=nan"]'),
        "sound_speed_factor='nan'")

# ---- sC: a [check] or a target that could run nothing
refused("sC-target-no-row-can-run", card('["gate=constant-speed"]', targets=FRONT + REST,
                                         head='[check]\nvariant = "gate=constant-speed"'),
        "target 'rest': no row can run it")
refused("sC-check-row-with-no-runnable-cell",
        card('["default", "gate=constant-speed"]', targets=REST,
             head='[check]\nvariant = "gate=constant-speed"'),
        "row 'gate=constant-speed' has no runnable cell", "nothing run")

# ---- sD: thresholds, references and the file's other numbers
for i, (old, new, word) in enumerate([
        ("threshold = 0.04", "threshold = inf", "threshold=inf"),
        ("threshold = 0.04", "threshold = nan", "threshold=nan"),
        ("threshold = 0.04", "threshold = 0.0", "threshold=0.0"),
        ("threshold = 0.04", "threshold = -1.0", "threshold=-1.0"),
        ("threshold = 0.04", "threshold = 0.04\nrelative_to = inf", "relative_to=inf"),
        ("threshold = 0.04", "threshold = 0.04\nrelative_to = -inf", "relative_to=-inf"),
        ("threshold = 0.04", "threshold = 0.04\nrelative_to = nan", "relative_to=nan"),
        ("threshold = 0.04", "threshold = 0.04\nrelative_to = 0.0", "relative_to=0.0"),
        ("[0.02, 0.0125]", "[0.02, nan]", "resolutions=nan"),
        ("t_end = 0.1", "t_end = inf", "t_end=inf")]):
    refused(f"sD-target-number-{i}", card(targets=FRONT.replace(old, new) + REST), word)
refused("sD-near-factor-inf", card(head="near_factor = inf"), "near_factor=inf")
refused("sD-near-factor-below-1", card(head="near_factor = 0.5"), "near_factor=0.5")
refused("sD-budget-nan", card(head="budget_cpu_s = nan"), "budget_cpu_s=nan")


# ---- sE: --against must be this scorecard's results, checked before any run
def _own_csv(env: Env, text: str, name: str = "own.csv") -> Path:
    """The scorecard's CSV from an empty cache (every cell 'missing'), as a real one reads."""
    from sphval.harness import scorecard as S

    toml = env.file("own.toml", text)
    sc = S.load_scorecard(toml)
    cells, _ = S.evaluate(sc, env.tmp / "no-cache")
    return env.file(name, S.csv_text(sc, cells))


def _against(name: str, make, *words):
    def fn(env: Env):
        other = make(env)
        assert_refused(env.scorecard("--against", other, text=card()), "--against", *words)
    CASES.append((name, fn))


_against("sE-against-etc-passwd", lambda env: env.file("passwd", "root:x:0:0:root:/root:/bin/bash\n"
                                                                 "daemon:x:1:1::/:/bin/false\n"),
         "not a scorecard's CSV")
_against("sE-against-system-file", lambda env: Path("/etc/hostname") if Path("/etc/hostname").is_file()
         else env.file("hostname", "box\n"), "not a scorecard's CSV")
_against("sE-against-empty-file", lambda env: env.file("empty.csv", ""), "not a scorecard's CSV")
_against("sE-against-binary", lambda env: env.file("b.csv", b"\x00\xff\xfe garbage"), "cannot read")
_against("sE-against-a-folder-without-a-scorecard", lambda env: env.tmp, "no scorecard")
_against("sE-against-another-cards-csv",
         lambda env: _own_csv(env, card(targets=FRONT + WET), "other.csv"), "other targets")
_against("sE-against-same-targets-other-resolutions",
         lambda env: _own_csv(env, card(targets=FRONT.replace("[0.02, 0.0125]", "[0.02, 0.01]")
                                        + REST), "res.csv"), "target 'front' there was run at")
_against("sE-against-same-targets-other-threshold",
         lambda env: _own_csv(env, card(targets=FRONT.replace("0.04", "0.05") + REST), "thr.csv"),
         "there has threshold")
_against("sE-against-a-damaged-csv",
         lambda env: env.file("bad.csv", _own_csv(env, card()).read_text().replace(",missing,",
                                                                                  ",superb,")),
         "verdict 'superb'")
_against("sE-against-header-only", lambda env: env.file("h.csv", _own_csv(env, card()).read_text()
                                                        .splitlines()[0] + "\n"), "no cells")


# ---- sF: --max-runs and SPHVAL_MAX_RUNS, as in sweep (2 rows x 4 resolutions = 8 runs)
refused("sF-max-runs-flag", card(), "declares 8 runs", "limit of 7", "--max-runs",
        extra=("--max-runs", "7"))


@case("sF-max-runs-environment-and-flag")
def _(env, monkeypatch):
    monkeypatch.setenv("SPHVAL_MAX_RUNS", "7")
    assert_refused(env.scorecard(text=card()), "declares 8 runs", "limit of 7")
    r = env.scorecard("--max-runs", "8", "--dry-run", text=card())  # the flag raises it
    assert r.rc == 0 and "8 distinct runs" in r.out, r.err
    monkeypatch.setenv("SPHVAL_MAX_RUNS", "many")
    assert_refused(env.scorecard(text=card()), "SPHVAL_MAX_RUNS='many'")
    monkeypatch.setenv("SPHVAL_MAX_RUNS", "0")
    assert_refused(env.scorecard(text=card()), "SPHVAL_MAX_RUNS=0", "out of range")


refused("sF-max-runs-zero", card(), "--max-runs", "expected an integer in [1, 100000]",
        extra=("--max-runs", "0"))

# ---- sG: numbers on the command line, through the one bounds table
refused_cli("sG-bench-repeat-huge", ["bench", "--repeat", "1000000000"], "--repeat",
            "[1, 100]")
refused_cli("sG-bench-repeat-zero", ["bench", "--repeat", "0"], "--repeat")
refused_cli("sG-bench-repeat-float", ["bench", "--repeat", "2.5"], "--repeat", "2.5")
refused_cli("sG-bench-threads-huge", ["bench", "--threads", "10000000"], "--threads")
refused_cli("sG-bench-threads-negative", ["bench", "--threads", "-2"], "--threads")
refused_cli("sG-bench-steps-huge", ["bench", "--steps", "1000001"], "--steps")
refused_cli("sG-scorecard-jobs-huge", ["scorecard", "quick", "--jobs", "100000"], "--jobs")
refused_cli("sG-sweep-jobs-nan", ["sweep", "ci", "--jobs", "nan", "--dry-run"], "--jobs", "nan")
refused_cli("sG-sweep-max-runs-huge", ["sweep", "ci", "--max-runs", "10000000000", "--dry-run"],
            "--max-runs")
refused_cli("sG-run-front-min-neighbours-unmeetable",
            ["run", "dry-bed-1", "--dx", "0.02", "--set", "front_min_neighbours=500",
             "--out", "{tmp}/o"], "front_min_neighbours=500", "allowed <= 28")
refused_cli("sG-run-front-min-neighbours-absurd",
            ["run", "dry-bed-1", "--dx", "0.02", "--set", "front_min_neighbours=1000000000",
             "--out", "{tmp}/o"], "front_min_neighbours=1000000000")
refused_cli("sG-run-probe-position-absurd",
            ["run", "dry-bed-1", "--dx", "0.02", "--set", "probe_y=1e30", "--out", "{tmp}/o"],
            "probe_y=1e+30")
refused_cli("sG-run-obstacle-negative",
            ["run", "column-3d", "--set", "obstacle_x0=-5", "--out", "{tmp}/o"], "obstacle_x0=-5")
refused_cli("sG-run-snapshot-time-nan",
            ["run", "dry-bed-1", "--dx", "0.02", "--set", "snapshot_times=0,nan", "--out",
             "{tmp}/o"], "snapshot_times")


@case("sG-bench-threads-999-warns-as-run-does")
def _(env, monkeypatch):
    import sphval.cli as C
    import sphval.solver.execution as E

    monkeypatch.setattr(E, "thread_limit", lambda: 2)
    timed = []
    monkeypatch.setattr(C, "bench_compare", lambda case, dx, **kw: timed.append(kw) or
                        (_ for _ in ()).throw(KeyboardInterrupt))
    r = cli("bench", "--dx", "0.02", "--steps", "1", "--backend", "numba", "--threads", "999")
    warn = [ln for ln in r.err_lines if "warning" in ln]
    assert warn == ["sphval: warning: --threads=999 is more threads than numba can start here "
                    "(NUMBA_NUM_THREADS = 2); using 2"], r.err
    assert [e.threads for e in timed[0]["executions"]] == [2]


# ---- sH: legitimate inputs are handled
@case("sH-gate-row-keeps-its-na-cells")
def _(env):
    r = env.scorecard("--dry-run", text=card('["default", "gate=constant-speed"]',
                                             targets=FRONT + REST))
    assert r.rc == 0 and "(1 cells n/a)" in r.out, (r.rc, r.err)
    assert not (env.tmp / "res").exists()


@case("sH-against-its-own-csv-is-read-before-the-dry-run")
def _(env):
    own = _own_csv(env, card())
    r = env.scorecard("--against", own, "--dry-run", text=card())
    assert r.rc == 0, r.err
    results = env.tmp / "res2" / "scorecards"
    results.mkdir(parents=True)
    (results / "scorecard-h.csv").write_bytes(own.read_bytes())
    r = env.scorecard("--against", env.tmp / "res2", "--dry-run", text=card())
    assert r.rc == 0, r.err


# ----------------------------------------------------------------------------- the walk
@pytest.mark.parametrize("fn", [fn for _, fn in CASES], ids=[name for name, _ in CASES])
def test_hostile_scorecard(fn, env, request):
    import inspect

    if "monkeypatch" in inspect.signature(fn).parameters:
        fn(env, request.getfixturevalue("monkeypatch"))
    else:
        fn(env)


def test_corpus_covers_every_class():
    classes = {name[:2] for name, _ in CASES}
    assert classes == {"sA", "sB", "sC", "sD", "sE", "sF", "sG", "sH"}, classes
    assert len(CASES) >= 60, len(CASES)

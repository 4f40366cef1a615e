"""Session-sized batches (issue 29, "Practicalities"): the planner
:mod:`sphval.harness.batches` on hand-made estimates, and ``sphval sweep --dry-run``,
``--batch K`` and ``--session-hours H`` on small experiments written in tmp_path.

Nothing simulates: the command-line cases are dry runs, except one whose worker is
replaced by a recorder (it checks which runs a batch starts, and in which order). Bad input
is one line, exit status 2, and nothing written, as in tests/harness/test_hostile.py.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import math
import random
import re
from collections import Counter
from pathlib import Path
from types import SimpleNamespace

import pytest

from sphval import api
from sphval.cli import main
from sphval.harness import sweep as sweep_module
from sphval.harness.batches import (
    MAX_SESSIONS,
    SESSION_MARGIN,
    PlanError,
    Work,
    format_batches,
    plan_batches,
    remaining_seconds,
    short_labels,
)
from sphval.harness.cache import COMPLETED, PENDING, ResultStore
from sphval.harness.cli import sweep_experiment
from sphval.harness.experiments import load_experiment
from sphval.harness.sweep import checkpoint_folder, checkpoint_identity, job_execution
from sphval.io.resume import CHECKPOINT_FILE
from sphval.solver.checkpoint import identity, write_checkpoint

H = 3600.0
KEY = re.compile(r"\b[0-9a-f]{16}\b")

# four dry-bed runs of very different cost (the finest longer than a 0.25 h session)
FOUR = """
name = "four"
[base]
case = "dry-bed-1"
t_end = 0.25
[[groups]]
label = "res"
product = { dx = [0.0008, 0.0015, 0.002, 0.003] }
"""
# three runs for the recorded sweep (dx 0.001, 0.002, 0.003 to t = 0.5 s)
THREE = FOUR.replace("name = \"four\"", "name = \"three\"").replace(
    "0.0008, 0.0015, 0.002, 0.003", "0.001, 0.002, 0.003").replace("0.25", "0.5")
TINY = 'name = "tiny"\n[base]\ncase = "dry-bed-1"\ndx = 0.02\nt_end = 0.005\n'
EXECUTION = ["--jobs", "2", "--threads", "1", "--backend", "numba"]


@pytest.fixture(autouse=True)
def _env(monkeypatch):
    for name in ("SPHVAL_THREADS", "SPHVAL_BACKEND", "SPHVAL_CHECKPOINT_S",
                 "SPHVAL_MAX_PARTICLES", "SPHVAL_MAX_RUNS"):
        monkeypatch.delenv(name, raising=False)


def cli(*argv) -> tuple[object, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main([str(a) for a in argv])
        except SystemExit as exc:  # argparse's one line
            rc = exc.code
    return rc, out.getvalue(), err.getvalue()


def tree(root: Path) -> dict:
    return {p.relative_to(root).as_posix(): (hashlib.sha256(p.read_bytes()).hexdigest()
                                             if p.is_file() else "dir")
            for p in sorted(root.rglob("*"))}


def work(**hours) -> list[Work]:
    return [Work(k, f"label {k}", h * H) for k, h in hours.items()]


def lanes_of(batch) -> list[list[tuple[str, float, float]]]:
    return [[(s.key, round(s.seconds, 6), round(s.left_s, 6)) for s in lane]
            for lane in batch.lanes]


# ----------------------------------------------------------------------------- the planner
MIXED = work(a=2.2, b=2.0, c=1.8, d=1.6, e=1.6, f=0.44, g=0.36, h=0.26, i=0.21, j=0.01,
             k=0.0, m=1.0, n=0.5, p=4.6, q=4.3)


def test_every_lane_fits_its_session_and_every_run_is_placed_once():
    plan = plan_batches(MIXED, 3.0, 2, lost_s=300.0)
    assert plan.budget_s == pytest.approx(3 * H * (1 - SESSION_MARGIN))
    finished: Counter = Counter()
    done = {w.key: 0.0 for w in MIXED}
    for b in plan.batches:
        assert len(b.lanes) == 2
        for i in range(2):
            assert b.lane_seconds(i) <= plan.budget_s + 1e-9
        keys = [s.key for s in b.slots]
        assert len(keys) == len(set(keys)) and sorted(b.order) == sorted(keys)
        for s in b.slots:
            finished[s.key] += s.finishes
            done[s.key] += s.left_s if s.finishes else plan.advance_s
    assert finished == {w.key: 1 for w in MIXED}  # each run ends exactly once
    for w in MIXED:  # ... after exactly its estimate of work
        assert done[w.key] == pytest.approx(w.seconds), w.key
    # the first run of a batch's order is the longest left, and it starts in lane 1
    for b in plan.batches:
        assert b.lanes[0][0].key == b.order[0]


def test_longest_first_into_the_lane_with_the_most_room():
    # budget 2.55 h: a (2.0) -> lane 1; b (1.5) -> lane 2; c (1.0) -> lane 2, the most room
    # (1.05 h); d (0.4) -> lane 1 (0.55 h); e (0.9) fits nowhere now: the next session
    plan = plan_batches(work(a=2.0, b=1.5, c=1.0, d=0.4, e=0.9), 3.0, 2)
    assert [[s.key for s in lane] for lane in plan.batch(1).lanes] == [["a", "d"], ["b", "c"]]
    assert plan.batch(1).order == ("a", "b", "c", "d")
    assert [[s.key for s in lane] for lane in plan.batch(2).lanes] == [["e"], []]
    # equal estimates: by key
    tied = plan_batches(work(z=1.0, y=1.0, x=1.0), 3.0, 2)
    assert tied.batch(1).order == ("x", "y", "z")
    assert [[s.key for s in lane] for lane in tied.batch(1).lanes] == [["x", "z"], ["y"]]


def test_a_run_longer_than_a_session_has_a_lane_of_its_own_and_is_marked():
    plan = plan_batches(work(long=6.0, a=2.0, b=0.3), 3.0, 2, lost_s=300.0)
    assert plan.advance_s == pytest.approx(plan.budget_s - 300.0)
    first = plan.batch(1)
    (lane,) = [lane for lane in first.lanes if any(s.key == "long" for s in lane)]
    assert len(lane) == 1  # alone in its lane
    s = lane[0]
    expected_parts = math.ceil(6.0 * H / plan.advance_s)
    assert (s.seconds, s.part, s.parts) == (plan.budget_s, 1, expected_parts)
    assert not s.finishes and first.continuing == [s]
    mine = [(b.number, sl) for b in plan.batches for sl in b.slots if sl.key == "long"]
    assert [n for n, _ in mine] == list(range(1, expected_parts + 1))  # session after session
    assert [sl.part for _, sl in mine] == list(range(1, expected_parts + 1))
    last = mine[-1][1]
    assert last.finishes
    assert last.left_s == pytest.approx(6.0 * H - (expected_parts - 1) * plan.advance_s)
    text = format_batches(plan, lambda k: f"run batch {k}", 1)
    assert f"spans {expected_parts} sessions: continues from its checkpoint" in text
    assert "run batch 1" in text and f"run batch {len(plan.batches)}" in text
    assert "stop it (Ctrl-C) at the session's end: 1 run continues" in text


def _reference_sessions(items, session_hours, jobs, lost_s):
    """The rule of sphval.harness.batches written as plainly as it reads: per session the
    runs longest first (ties by key), each into the lane with the most room if it fits;
    longer than the budget: an empty lane of its own. [[(key, seconds, left_s)] per lane]."""
    budget = session_hours * H * (1 - SESSION_MARGIN)
    advance = budget - lost_s
    left = {w.key: w.seconds for w in items}
    sessions = []
    while left:
        loads, lanes = [0.0] * jobs, [[] for _ in range(jobs)]
        for key in sorted(left, key=lambda k: (-left[k], k)):
            t = left[key]
            i = min(range(jobs), key=lambda j: (loads[j], j))
            if t <= budget and t <= budget - loads[i]:
                lanes[i].append((key, round(t, 6), round(t, 6)))
                loads[i] += t
                del left[key]
            elif t > budget and loads[i] == 0.0:
                lanes[i].append((key, round(budget, 6), round(t, 6)))
                loads[i] = budget
                left[key] = t - advance
        sessions.append(lanes)
    return sessions


@pytest.mark.parametrize("seed", range(6))
def test_the_planner_follows_its_rule_on_random_estimates(seed):
    rng = random.Random(seed)
    jobs = rng.choice([1, 2, 3, 5])
    items = [Work(f"r{i:03d}", "", rng.choice([rng.uniform(0, 3.0), rng.uniform(0, 0.3),
                                               rng.uniform(2.5, 9.0), 1.0]) * H)
             for i in range(rng.randint(1, 40))]
    plan = plan_batches(items, 3.0, jobs, lost_s=300.0)
    assert [lanes_of(b) for b in plan.batches] == _reference_sessions(items, 3.0, jobs, 300.0)


def test_the_plan_is_deterministic_whatever_the_input_order():
    one = plan_batches(MIXED, 3.0, 2, lost_s=300.0)
    for seed in range(3):
        shuffled = list(MIXED)
        random.Random(seed).shuffle(shuffled)
        assert plan_batches(shuffled, 3.0, 2, lost_s=300.0) == one
    assert plan_batches(list(reversed(MIXED)), 3.0, 2, lost_s=300.0) == one


def test_the_plan_made_after_a_session_is_the_rest_of_the_plan():
    """Memoryless: what is left after batch 1, planned again, gives batches 2.. (so
    `--batch 1` is the next session's work in every session)."""
    plan = plan_batches(MIXED, 3.0, 2, lost_s=300.0)
    assert len(plan.batches) >= 3
    first = plan.batch(1)
    left = {w.key: w.seconds for w in MIXED}
    for s in first.slots:
        if s.finishes:
            del left[s.key]
        else:
            left[s.key] = s.left_s - plan.advance_s
    again = plan_batches([Work(k, f"label {k}", t) for k, t in left.items()], 3.0, 2,
                         lost_s=300.0)
    assert len(again.batches) == len(plan.batches) - 1
    for b, later in zip(again.batches, plan.batches[1:], strict=True):
        assert lanes_of(b) == lanes_of(later) and b.order == later.order


def test_without_checkpoints_a_long_run_is_marked_and_the_plan_ends():
    plan = plan_batches(work(long=5.0, a=1.0), 3.0, 1, lost_s=math.inf)
    slots = [s for b in plan.batches for s in b.slots if s.key == "long"]
    assert len(slots) == 1 and slots[0].stuck and not slots[0].finishes
    assert "cannot continue in the next" in format_batches(plan, str, 1)


@pytest.mark.parametrize("bad", [
    [Work("a", "a", 1.0), Work("a", "a", 2.0)], [Work("a", "a", -1.0)],
    [Work("a", "a", math.nan)], [Work("a", "a", math.inf)]])
def test_the_planner_refuses_bad_estimates(bad):
    with pytest.raises(ValueError):
        plan_batches(bad, 3.0, 2)


def test_a_plan_beyond_the_session_limit_is_refused():
    with pytest.raises(PlanError, match=f"more than {MAX_SESSIONS} sessions"):
        plan_batches([Work("huge", "huge", 1e7 * H)], 0.25, 1)


def test_short_labels_tell_the_runs_apart():
    runs = load_experiment("paper").runs
    labels = short_labels(runs)
    assert len(set(labels.values())) == len(runs)
    for r in runs:
        assert labels[r.key].startswith(r.cfg.case) and len(labels[r.key]) < 60


def test_remaining_seconds_scales_with_the_simulated_time_left():
    assert remaining_seconds(100.0, None, 0.5) == 100.0
    assert remaining_seconds(100.0, 0.1, 0.5) == pytest.approx(80.0)
    assert remaining_seconds(100.0, 0.7, 0.5) == 0.0


# ----------------------------------------------------------------------------- the command
def _session_args(toml, res, hours="0.25"):
    return [toml, "--results", res, *EXECUTION, "--session-hours", hours]


def _api_plan(toml, res, hours=0.25, jobs=2):
    return sweep_experiment(toml, res, jobs=jobs, threads=1, backend="numba", dry_run=True,
                            session_hours=hours)


def test_dry_run_prints_the_batch_plan(tmp_path):
    toml = tmp_path / "four.toml"
    toml.write_text(FOUR)
    res = tmp_path / "res"
    rc, out, err = cli("sweep", *_session_args(toml, res), "--dry-run")
    assert rc == 0, err
    assert not res.exists()  # a dry run writes nothing
    done = _api_plan(toml, res)
    plan = done.batches
    # the planner on the sweep's own estimates (nothing has a checkpoint)
    expected = plan_batches(
        [Work(p.run.key, short_labels(r.run for r in done.planned)[p.run.key], p.est.seconds)
         for p in done.planned if p.todo], 0.25, 2, lost_s=300.0)
    assert plan == expected
    longest = max(p.est.seconds for p in done.planned)
    assert longest > plan.budget_s  # the finest run spans sessions here
    assert len(plan.batches) >= 2
    section = out[out.index("session plan:"):]
    assert f"session plan: {len(plan.batches)} batches (sessions of 0.25 h, 2 lanes" in section
    for b in plan.batches:
        command = (f"sphval sweep {toml} --batch {b.number} --jobs 2 --session-hours 0.25 "
                   f"--results {res} --backend numba --threads 1")
        assert f"batch {b.number} of {len(plan.batches)}: " in section
        assert command in section
    assert set(KEY.findall(section)) == {p.run.key for p in done.planned}
    long = [s for s in plan.batch(1).slots if s.parts > 1]
    assert long and all(f"{s.key}  {s.label}  (" in section for s in long)
    assert f"spans {long[0].parts} sessions: continues from its checkpoint" in section


def test_batch_k_selects_exactly_that_batch(tmp_path):
    toml = tmp_path / "four.toml"
    toml.write_text(FOUR)
    res = tmp_path / "res"
    plan = _api_plan(toml, res).batches
    for b in plan.batches:
        rc, out, err = cli("sweep", *_session_args(toml, res), "--dry-run", "--batch", b.number)
        assert rc == 0, err
        table, section = out.split("session plan:")
        rows = [ln for ln in table.splitlines() if KEY.search(ln)]
        assert {KEY.search(ln).group(0) for ln in rows} == b.keys
        assert f"batch {b.number} of {len(plan.batches)}" in section
        assert re.findall(r"^batch (\d+) of", section, re.M) == [str(b.number)]
        assert set(KEY.findall(section)) == b.keys
    assert not res.exists()


def test_a_batch_sweep_starts_only_its_runs_in_the_planned_order(tmp_path, monkeypatch):
    toml = tmp_path / "three.toml"
    toml.write_text(THREE)
    res = tmp_path / "res"
    # a session that holds the longest and the shortest run but not the middle one
    est = sorted(p.est.seconds for p in _api_plan(toml, res, jobs=1).planned)
    budget = est[2] + (est[0] + est[1]) / 2
    hours = f"{budget / (1 - SESSION_MARGIN) / H:.6f}"
    plan = sweep_experiment(toml, res, jobs=1, threads=1, backend="numba", dry_run=True,
                            session_hours=float(hours)).batches
    assert len(plan.batches) == 2 and not plan.batch(1).continuing
    by_label = {r.label: r.key for r in load_experiment(toml).runs}
    started = []

    def recorder(cfg_dict, label, *rest):  # the worker, minus the simulation
        started.append(by_label[label])
        return {"status": COMPLETED, "files": {"config.json": b"{}"}, "reason": None}

    monkeypatch.setattr(sweep_module, "simulate_run", recorder)
    rc, out, err = cli("sweep", toml, "--results", res, "--jobs", "1", "--threads", "1",
                       "--backend", "numba", "--session-hours", hours, "--batch", "1")
    assert rc == 0, err
    assert tuple(started) == plan.batch(1).order
    assert "1 not in this batch" in out and "report: not built" in out
    store = ResultStore(res)
    for key in plan.batch(2).keys:
        assert store.status(key) == PENDING
    # the next session: the plan made now is the old plan less its first batch
    rc, out, _ = cli("sweep", toml, "--results", res, "--jobs", "1", "--threads", "1",
                     "--backend", "numba", "--session-hours", hours, "--dry-run")
    assert rc == 0
    section = out[out.index("session plan:"):]
    assert "session plan: 1 batch " in section and set(KEY.findall(section)) == plan.batch(2).keys


def test_a_checkpoint_shortens_its_run_in_the_plan(tmp_path):
    toml = tmp_path / "four.toml"
    toml.write_text(FOUR)
    res = tmp_path / "res"
    before = _api_plan(toml, res)
    run = max(before.planned, key=lambda p: p.est.seconds).run
    store = ResultStore(res)
    folder = checkpoint_folder(store, run.key)
    loop = SimpleNamespace(state=SimpleNamespace(step=1000, t=0.1))  # only the header is read
    ex = job_execution(2, "numba", 1)
    write_checkpoint(folder / CHECKPOINT_FILE, loop, identity(run.cfg, ex, **checkpoint_identity()))
    after = _api_plan(toml, res)
    first = [s for b in after.batches.batches for s in b.slots if s.key == run.key][0]
    est = next(p.est.seconds for p in before.planned if p.run.key == run.key)
    assert first.left_s == pytest.approx(est * (1 - 0.1 / run.cfg.t_end))
    assert "from its checkpoint at t = 0.1 of 0.25 s" in after.plan_text
    # a checkpoint the sweep would not continue from (another configuration) counts for nothing
    write_checkpoint(folder / CHECKPOINT_FILE, loop,
                     {**identity(run.cfg, ex, **checkpoint_identity()), "config_sha256": "0" * 64})
    again = _api_plan(toml, res)
    first = [s for b in again.batches.batches for s in b.slots if s.key == run.key][0]
    assert first.left_s == pytest.approx(est)


def test_checkpoints_off_mark_the_long_run(tmp_path, monkeypatch):
    toml = tmp_path / "four.toml"
    toml.write_text(FOUR)
    monkeypatch.setenv("SPHVAL_CHECKPOINT_S", "0")
    rc, out, err = cli("sweep", *_session_args(toml, tmp_path / "res"), "--dry-run")
    assert rc == 0, err
    assert "cannot continue in the next" in out and "spans" not in out


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("extra, names", [
    (["--batch", "2"], ["--batch 2", "has 1 batch"]),  # beyond the plan (one tiny run)
    (["--batch", "0"], ["--batch", "'0'"]),
    (["--batch", "-1"], ["--batch", "'-1'"]),
    (["--batch", "1.5"], ["--batch", "'1.5'"]),
    (["--batch", "x"], ["--batch", "'x'"]),
    (["--batch", "1001"], ["--batch", "'1001'"]),
    (["--session-hours", "0"], ["--session-hours", "'0'"]),
    (["--session-hours", "-3"], ["--session-hours", "'-3'"]),
    (["--session-hours", "0.1"], ["--session-hours", "'0.1'"]),
    (["--session-hours", "1e9"], ["--session-hours", "'1e9'"]),
    (["--session-hours", "nan"], ["--session-hours", "'nan'"]),
    (["--session-hours", "inf"], ["--session-hours", "'inf'"]),
    (["--batch", "1", "--force"], ["--batch", "--force"]),
    (["--batch", "1", "--scheduler", "tcp://127.0.0.1:9"], ["--batch", "--scheduler"]),
])
@pytest.mark.parametrize("dry", [False, True])
def test_bad_batch_options_are_one_line_and_write_nothing(tmp_path, extra, names, dry):
    toml = tmp_path / "tiny.toml"
    toml.write_text(TINY)
    before = tree(tmp_path)
    rc, out, err = cli("sweep", toml, "--results", tmp_path / "res", "--jobs", "1",
                       "--no-report", *extra, *(["--dry-run"] if dry else []))
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("sphval: error: ")
    for n in names:
        assert n in lines[0], (n, lines[0])
    assert tree(tmp_path) == before


@pytest.mark.parametrize("how", ["cached", "claimed"])
def test_batch_with_nothing_to_run_is_refused(tmp_path, how):
    toml = tmp_path / "four.toml"
    toml.write_text(FOUR)
    res = tmp_path / "res"
    store = ResultStore(res)
    for run in load_experiment(toml).runs:
        if how == "cached":  # stored as done, without simulating
            store.store(run.key, {"config.json": b"{}"}, {"status": COMPLETED})
        else:  # held by a live sweep (this process)
            assert store.claim(run.key)
    before = tree(tmp_path)
    for dry in ([], ["--dry-run"]):
        rc, out, err = cli("sweep", *_session_args(toml, res), "--batch", "1", *dry)
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert rc == 2 and len(lines) == 1, err
        assert "--batch 1: nothing to run" in lines[0]
        assert ("another sweep" if how == "claimed" else "every run is done") in lines[0]
        assert tree(tmp_path) == before
    rc, out, _ = cli("sweep", *_session_args(toml, res), "--dry-run")  # the plain dry run
    assert rc == 0 and "session plan: nothing to run" in out


@pytest.mark.parametrize("kw, word", [
    (dict(session_hours=0), "session_hours=0"), (dict(session_hours=-1.0), "session_hours"),
    (dict(session_hours=float("nan")), "session_hours"), (dict(session_hours="3h"), "3h"),
    (dict(batch=0), "batch=0"), (dict(batch=True), "batch=True"), (dict(batch=2.0), "batch"),
    (dict(batch=5), "--batch 5"),
])
def test_the_api_refuses_the_same_values(tmp_path, kw, word):
    toml = tmp_path / "tiny.toml"
    toml.write_text(TINY)
    with pytest.raises(api.SphvalError) as info:
        api.sweep(toml, results=tmp_path / "res", jobs=1, **kw)  # not a dry run: would write
    assert word in str(info.value) and "\n" not in str(info.value)
    assert not (tmp_path / "res").exists()

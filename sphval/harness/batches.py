"""Session-sized batches: how an experiment's pending runs split into working sessions.

A working session has a fixed length (``sphval sweep --session-hours H``, default 3 h) and
runs ``jobs`` runs side by side, one per *lane* (``--jobs``). :func:`plan_batches` splits
the pending runs into an ordered list of batches, one per session, by one rule:

* a lane holds at most the session less :data:`SESSION_MARGIN` (15 %: the setup, the
  report and committing), its *budget*;
* each session takes the runs still to do longest first (ties by key) and puts each into
  the lane with the most room (ties: the first lane) if it fits there (its estimate at most
  the budget less the lane's load); a run that fits in no lane waits for a later session,
  and shorter runs after it may still fill the room;
* a run longer than a whole budget starts only in an empty lane and fills it; the session
  ends it, and it continues from its checkpoint (``runs/KEY.checkpoint/``) in a later one.
  One session advances it by the budget less ``lost_s`` (the work since its last
  checkpoint, lost when the session stops it). It is marked "spans N sessions".
* the next session applies the same rule to what is left; so does the next, until every
  run is placed.

The rule is memoryless: the plan made after session 1 (from the work then left) is the
plan made before it, less its first batch. That is what lets ``--batch 1`` be "the next
session's work" in every session, the plan recomputed each time from the runs pending then
(:func:`remaining_seconds` reads how far a run's checkpoint has got).

The planner (:func:`plan_batches`, :func:`short_labels`) is pure and deterministic: the
same input gives the same plan. Within a batch the runs start in the order they were placed
(:attr:`Batch.order`); a sweep that starts the next run whenever a lane frees then fills the
lanes as planned, when the estimates hold.

``--session-hours`` and ``--batch`` are rows of the bounds table
(:mod:`sphval.solver.bounds`, docs/bounds.md), like every number a user types.
"""

from __future__ import annotations

import bisect
import heapq
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from ..solver.bounds import bound
from ..solver.config import ConfigError

SESSION_MARGIN = 0.15  # of each session, left for the setup, the report and committing
DEFAULT_SESSION_HOURS = 3.0  # a working session here (issue 29, "Practicalities")

MAX_SESSIONS = bound("batch").hi  # a plan longer than this is refused (sessions too short)


class PlanError(ConfigError):
    """A plan that cannot be made (more than :data:`MAX_SESSIONS` sessions)."""


# ----------------------------------------------------------------------------- the plan
@dataclass(frozen=True)
class Work:
    """A pending run as the planner sees it: its estimated wall seconds still to run on
    one lane (the sweep's estimate, less what its checkpoint has done)."""

    key: str
    label: str
    seconds: float
    note: str = ""  # shown beside it (e.g. "from its checkpoint at 40 %")


@dataclass(frozen=True)
class Slot:
    """A run's place in one batch. ``seconds``: the lane time it takes in this session (a
    run that spans sessions takes the whole budget); ``left_s``: what it had left to run
    when the session starts; ``part`` of ``parts``: which of its sessions this is;
    ``stuck``: longer than a session and unable to continue in the next (its checkpoints
    are off, or as far apart as the session)."""

    key: str
    label: str
    seconds: float
    left_s: float
    part: int
    parts: int
    stuck: bool = False
    note: str = ""

    @property
    def finishes(self) -> bool:
        """The run ends in this session."""
        return self.part == self.parts and not self.stuck


@dataclass(frozen=True)
class Batch:
    """One session's work: ``lanes[i]`` the runs of lane i, in their start order;
    ``order``: every run's key in the order the sweep starts them."""

    number: int
    lanes: tuple[tuple[Slot, ...], ...]
    order: tuple[str, ...]

    @property
    def slots(self) -> list[Slot]:
        return [s for lane in self.lanes for s in lane]

    @property
    def keys(self) -> set[str]:
        return set(self.order)

    def lane_seconds(self, i: int) -> float:
        return sum(s.seconds for s in self.lanes[i])

    @property
    def wall_s(self) -> float:
        """The session's estimated working time: its longest lane."""
        return max((self.lane_seconds(i) for i in range(len(self.lanes))), default=0.0)

    @property
    def continuing(self) -> list[Slot]:
        """The runs this session stops, to continue in a later one."""
        return [s for s in self.slots if not s.finishes and not s.stuck]


@dataclass(frozen=True)
class BatchPlan:
    session_s: float  # the session's length
    budget_s: float  # what a lane may hold: the session less the margin
    advance_s: float  # how far one session takes a run longer than the budget
    jobs: int  # lanes
    margin: float
    batches: tuple[Batch, ...]

    def batch(self, k: int) -> Batch:
        """Batch ``k`` (1-based)."""
        return self.batches[k - 1]


@dataclass
class _Piece:
    key: str
    seconds: float
    left_s: float
    stuck: bool
    seq: int


def plan_batches(work: Iterable[Work], session_hours: float, jobs: int,
                 margin: float = SESSION_MARGIN, lost_s: float = 0.0) -> BatchPlan:
    """Split ``work`` into session-sized batches by the rule of the module docstring.

    ``session_hours``: a session's length; ``jobs``: its lanes (runs side by side);
    ``margin``: the fraction of a session no lane may use; ``lost_s``: the seconds a run
    that a session stops loses since its last checkpoint (a run longer than the budget then
    advances ``budget - lost_s`` a session; when that is not positive it cannot continue
    across sessions and is marked ``stuck``; ``inf``: checkpoints are off). Raises ValueError for a run listed twice or a
    negative or non-finite estimate, PlanError beyond :data:`MAX_SESSIONS` sessions."""
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs={jobs!r}: expected a positive integer")
    if not (math.isfinite(session_hours) and session_hours > 0 and 0 <= margin < 1
            and lost_s >= 0):  # lost_s = inf: no checkpoints (NaN fails the test)
        raise ValueError(f"session_hours={session_hours!r}, margin={margin!r}, "
                         f"lost_s={lost_s!r}: out of range")
    session_s = session_hours * 3600.0
    budget = session_s * (1.0 - margin)
    advance = budget - lost_s
    left: dict[str, float] = {}
    info: dict[str, Work] = {}
    for w in work:
        if w.key in left:
            raise ValueError(f"run {w.key} is listed twice")
        if not (math.isfinite(w.seconds) and w.seconds >= 0):
            raise ValueError(f"run {w.key}: estimate {w.seconds!r} s is not a duration")
        left[w.key], info[w.key] = float(w.seconds), w

    if math.ceil(sum(left.values()) / (jobs * budget)) > MAX_SESSIONS:  # a lower bound
        raise PlanError(f"the runs need more than {MAX_SESSIONS} sessions of "
                        f"{session_hours:g} h; give longer sessions (--session-hours)")
    # the runs to do as (-seconds, key): sorted, longest first and ties by key; each
    # session scans them in that order, jumping (bisect) to the next run that fits the lane
    # with the most room (a heap of (load, lane)): the room only shrinks as runs are placed,
    # so the runs jumped over fit no lane for the rest of the session
    pending = sorted((-t, k) for k, t in left.items())
    sessions: list[list[list[_Piece]]] = []
    seq = 0
    while pending:
        if len(sessions) >= MAX_SESSIONS:
            raise PlanError(f"the runs need more than {MAX_SESSIONS} sessions of "
                            f"{session_hours:g} h; give longer sessions (--session-hours)")
        heap = [(0.0, i) for i in range(jobs)]  # (load, lane): the most room first
        lanes: list[list[_Piece]] = [[] for _ in range(jobs)]
        carried = []
        # runs longer than the budget come first: each into an empty lane while one is left
        while pending and -pending[0][0] > budget and heap[0][0] == 0.0:
            neg, key = pending.pop(0)
            _, i = heapq.heappop(heap)
            stuck = advance <= 0.0
            lanes[i].append(_Piece(key, budget, -neg, stuck, seq))
            heapq.heappush(heap, (budget, i))
            seq += 1
            if not stuck:
                carried.append((neg + advance, key))  # what is left of it: the next session
        pos = bisect.bisect_left(pending, (-budget, ""))  # the first that fits a session
        while pos < len(pending):
            load, i = heap[0]
            pos = bisect.bisect_left(pending, (-(budget - load), ""), lo=pos)  # t <= room
            if pos == len(pending):
                break  # nothing left fits this session
            neg, key = pending.pop(pos)
            heapq.heapreplace(heap, (load - neg, i))
            lanes[i].append(_Piece(key, -neg, -neg, False, seq))
            seq += 1
        for item in carried:
            bisect.insort(pending, item)
        sessions.append(lanes)

    parts: dict[str, int] = {}
    for lanes in sessions:
        for lane in lanes:
            for p in lane:
                parts[p.key] = parts.get(p.key, 0) + 1
    seen: dict[str, int] = {}
    batches = []
    for n, lanes in enumerate(sessions, start=1):
        out_lanes = []
        for lane in lanes:
            slots = []
            for p in lane:
                seen[p.key] = seen.get(p.key, 0) + 1
                w = info[p.key]
                slots.append(Slot(p.key, w.label, p.seconds, p.left_s, seen[p.key],
                                  parts[p.key], p.stuck, w.note))
            out_lanes.append(tuple(slots))
        order = tuple(p.key for p in sorted((p for lane in lanes for p in lane),
                                            key=lambda p: p.seq))
        batches.append(Batch(n, tuple(out_lanes), order))
    return BatchPlan(session_s, budget, advance, jobs, margin, tuple(batches))


def short_labels(runs) -> dict[str, str]:
    """key -> a short label of each run (RunSpecs): its case, its group in brackets (when
    the group is not named after the case) and then, in the label's order, only the swept
    values that tell it from the other runs of the same case and group: a value is named
    when it splits the runs that agree with this one on the values named before it."""
    from .experiments import _fmt_value

    groups: dict[tuple[str, str], list] = {}
    for r in runs:
        groups.setdefault((r.cfg.case, r.group), []).append(r)
    out: dict[str, str] = {}
    for (case, group), members in groups.items():
        words = {r.key: [case + (f" [{group}]" if group and group != case else "")]
                 for r in members}
        names = list(dict.fromkeys(k for r in members for k in r.params if k != "case"))
        classes = [members] if len(members) > 1 else []
        for name in names:
            split = []
            for c in classes:
                parts: dict[str, list] = {}
                for r in c:
                    value = repr(r.params[name]) if name in r.params else "(not swept)"
                    parts.setdefault(value, []).append(r)
                if len(parts) > 1:
                    for r in c:
                        if name in r.params:
                            words[r.key].append(f"{name}={_fmt_value(r.params[name])}")
                split += [part for part in parts.values() if len(part) > 1] \
                    if len(parts) > 1 else [c]
            classes = split
            if not classes:
                break
        out.update({key: " ".join(w) for key, w in words.items()})
    return out


# ----------------------------------------------------------------------------- reading
def remaining_seconds(est_s: float, t_reached: float | None, t_end: float) -> float:
    """What is left of a run estimated at ``est_s`` whose checkpoint reached ``t_reached``
    of ``t_end`` (None: no usable checkpoint): the estimate scaled by the simulated time
    still to go (steps are uniform in time for a fixed dt, nearly so for an adaptive one)."""
    if t_reached is None or not t_end > 0:
        return est_s
    return est_s * min(max(1.0 - t_reached / t_end, 0.0), 1.0)


def checkpoint_time(folder, cfg, execution, extra: dict) -> float | None:
    """The simulated time a sweep's checkpoint folder (``runs/KEY.checkpoint/``) has
    reached, if the sweep would continue from it: its header (nothing unpickled) matches
    this configuration, code, libraries and backend (``extra``: the cache's identity
    fields); None otherwise (the run would start again)."""
    from pathlib import Path

    from ..io.resume import CHECKPOINT_FILE
    from ..solver.checkpoint import CheckpointError, identity, mismatch, read_header

    path = Path(folder) / CHECKPOINT_FILE
    if not path.is_file():
        return None
    try:
        header = read_header(path)
    except (CheckpointError, OSError):
        return None
    if mismatch(header, identity(cfg, execution, **extra)) is not None:
        return None
    t = header.get("t")
    return float(t) if isinstance(t, (int, float)) and math.isfinite(t) else None


def pending_work(planned, store, execution) -> tuple[list[Work], list[tuple[str, str]]]:
    """The planner's input from a sweep's plan (:func:`sphval.harness.sweep.plan`): each
    run to do, with its estimate (``Planned.est.seconds``: wall seconds on one lane at the
    sweep's execution) less what its checkpoint has done, a short label, and a note when it
    continues from a checkpoint; and apart, as (key, short label), the runs to do that
    another live sweep holds now (they are that sweep's work, not this plan's)."""
    from .sweep import checkpoint_folder, checkpoint_identity

    labels = short_labels(p.run for p in planned)
    work, elsewhere = [], []
    for p in planned:
        if not p.todo:
            continue
        key, cfg = p.run.key, p.run.cfg
        if store.claimed_by_other(key):
            elsewhere.append((key, labels[key]))
            continue
        t = checkpoint_time(checkpoint_folder(store, key), cfg, execution,
                            checkpoint_identity())
        note = "" if t is None else f"from its checkpoint at t = {t:.4g} of {cfg.t_end:g} s"
        work.append(Work(key, labels[key], remaining_seconds(p.est.seconds, t, cfg.t_end),
                         note))
    return work, elsewhere


# ----------------------------------------------------------------------------- printing
def fmt_hm(seconds: float) -> str:
    """A duration for a session plan: '2 h 33 min', '26 min', '20 s'."""
    if not math.isfinite(seconds):
        return "?"
    if seconds < 90:
        return f"{seconds:.0f} s"
    minutes = int(round(seconds / 60))
    if minutes < 60:
        return f"{minutes} min"
    return f"{minutes // 60} h {minutes % 60:02d} min"


def _slot_text(s: Slot, plan: BatchPlan) -> str:
    what = f"{s.key}  {s.label}"
    note = f"; {s.note}" if s.note else ""
    if s.stuck:
        return (f"{what}  ({fmt_hm(s.left_s)}: longer than a session, and it cannot "
                f"continue in the next: its checkpoints are off or as far apart as the session"
                f"{note})")
    if s.parts == 1:
        return f"{what}  ({fmt_hm(s.seconds)}{note})"
    if s.part == 1:
        return (f"{what}  ({fmt_hm(s.left_s)}: spans {s.parts} sessions: continues "
                f"from its checkpoint{note})")
    tail = "ends here" if s.finishes else "continues from its checkpoint"
    return (f"{what}  ({fmt_hm(s.left_s)} left: session {s.part} of {s.parts}, "
            f"resumed from its checkpoint; {tail}{note})")


def format_batches(plan: BatchPlan, command: Callable[[int], str], threads: int,
                   only: int | None = None, elsewhere: Iterable[tuple[str, str]] = ()) -> str:
    """The plan as ``sweep --dry-run`` prints it: the rule in two lines, then per batch
    its command and, per lane, its estimated wall time and its runs; ``only``: batch
    ``only`` alone. ``command(k)``: the command line that runs batch k; ``elsewhere``:
    (key, label) of the runs another sweep is running now, listed after the plan."""
    n = len(plan.batches)
    budget = fmt_hm(plan.budget_s)
    busy = [f"{key}  {label}" for key, label in elsewhere]
    busy_text = f"not planned, another sweep is running them now: {'; '.join(busy)}"
    if n == 0:
        return "session plan: nothing to run" + (f"; {busy_text}" if busy else "")
    lines = [
        f"session plan: {n} batch{'es' if n != 1 else ''} (sessions of "
        f"{plan.session_s / 3600:g} h, {plan.jobs} lane{'s' if plan.jobs != 1 else ''} = "
        f"--jobs {plan.jobs}, {threads} thread{'s' if threads != 1 else ''} per run); a lane "
        f"holds at most {budget} ({plan.margin:.0%} of a session is kept for the setup, the "
        "report and committing)",
        "rule: each session takes the runs still to do longest first (ties by key) into the "
        f"lane with the most room, where they fit; a run longer than {budget} fills an empty "
        + (f"lane and continues from its checkpoint next session (~{fmt_hm(plan.advance_s)} "
           "of it a session)" if plan.advance_s > 0 else
           "lane, but cannot continue next session: checkpoints are off or as far apart as "
           "the session (SPHVAL_CHECKPOINT_S)")]
    for b in plan.batches:
        if only is not None and b.number != only:
            continue
        cont = b.continuing
        ends = (f"stop it (Ctrl-C) at the session's end: {len(cont)} "
                f"{'runs continue' if len(cont) != 1 else 'run continues'} next session"
                if cont else "ends on its own")
        lines.append(f"batch {b.number} of {n}: {len(b.order)} run"
                     f"{'s' if len(b.order) != 1 else ''}, ~{fmt_hm(b.wall_s)} ({ends}): "
                     f"{command(b.number)}")
        for i, lane in enumerate(b.lanes):
            if not lane:
                continue
            head = f"  lane {i + 1}  ~{fmt_hm(b.lane_seconds(i)):<11} "
            for j, s in enumerate(lane):
                lines.append((head if j == 0 else " " * len(head)) + _slot_text(s, plan))
    if busy:
        lines.append(busy_text)
    if only is None and n > 1:
        lines.append(f"each session runs `{command(1)}`: the plan is made again from the runs "
                     "pending then, so batch 2 above is then batch 1; a run that continues "
                     "needs its runs/KEY.checkpoint/ folder in that session's --results")
    return "\n".join(lines)

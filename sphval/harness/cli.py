"""The harness commands of the CLI: ``sweep``, ``analyse``, ``check``, ``report`` and
``scorecard``.

``sphval.cli`` calls :func:`add_commands`. Every command function returns an exit status; a
:class:`~sphval.solver.config.ConfigError` or :class:`UsageError` raised before anything
runs becomes a one-line error and exit status 2 in ``sphval.cli.main``.
"""

from __future__ import annotations

import math
import os
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path

from ..io.atomic import OutputError, check_slug, prepare_dir
from ..io.resume import checkpoint_interval
from ..io.rundir import RunDirError
from ..solver.bounds import argtype, check, check_optional
from ..solver.config import ConfigError
from ..solver.execution import check_execution
from .batches import (
    DEFAULT_SESSION_HOURS,
    BatchPlan,
    format_batches,
    pending_work,
    plan_batches,
)
from .cache import ResultStore
from .check import report_verdict, run_check
from .experiments import Experiment, load_experiment
from .layouts import DEFAULT_LAYOUT, layout_builder
from .sweep import (
    analyse_runs,
    check_scheduler,
    format_plan,
    job_execution,
    plan,
    run_sweep,
)

DEFAULT_RESULTS = "results"
DEFAULT_REPORTS = "reports"


class UsageError(Exception):
    """Bad command-line input: reported in one line with exit status 2."""


def _report_out(out) -> Path:
    """The reports folder; build_report writes OUT/NAME/index.html."""
    return Path(out) if out else Path(DEFAULT_REPORTS)


def _results_dir(path, create: bool) -> Path:
    """``--results``: a folder (created when ``create``); one-line error otherwise."""
    p = Path(path)
    if not create:
        if p.exists() and not p.is_dir():
            raise OutputError(f"--results {str(p)!r} exists and is not a directory")
        return p
    return prepare_dir(p, "--results")


def _build_report(experiment_name: str, results, out_dir, verdict=None):
    """The experiment's report in its declared layout (``report = ...`` in its TOML,
    :mod:`sphval.harness.layouts`; :func:`sphval.report.build_report` for the standard one),
    imported here because the report stage (matplotlib) takes a second to import and only
    the commands that build a report need it. ``verdict``: the experiment's [check] gate
    (:func:`~sphval.harness.check.report_verdict`)."""
    layout = _layout_of(experiment_name)
    if layout != DEFAULT_LAYOUT:
        return layout_builder(layout)(results, out_dir, experiment=experiment_name)
    return layout_builder(DEFAULT_LAYOUT)(experiment_name, results, out_dir, verdict=verdict)


def _layout_of(name: str) -> str:
    """The report layout a shipped experiment declares; the standard one for an experiment
    that is only in the cache (no file of that name)."""
    try:
        return load_experiment(name).report
    except ConfigError:
        return DEFAULT_LAYOUT


@dataclass
class SweepDone:
    """What :func:`sweep_experiment` did: the experiment, each run's plan (cached state,
    estimate, whether it was to run), the plan as ``--dry-run`` prints it, the counts of
    outcomes (None for a dry run) and the session plan (:mod:`sphval.harness.batches`;
    None when a sweep without ``--batch`` ran)."""

    experiment: Experiment
    planned: list
    plan_text: str
    counts: dict | None
    batches: BatchPlan | None = None


def _warn_repeated(exp) -> None:
    """One warning line per group whose runs repeat an earlier group's runs."""
    for group, n, first in exp.repeated:
        print(f"sphval: warning: {exp.name}: {n} run(s) of group {group!r} repeat runs of group "
              f"{first!r}; they are run once and listed under {first!r}", file=sys.stderr)


def _batch_command(name_or_path, results, jobs: int, session_hours: float, backend,
                   threads, retry_failed: bool, max_particles, max_runs):
    """k -> the command line that runs batch k of this plan (the options that shape it)."""
    words = ["sphval", "sweep", str(name_or_path)]
    tail = ["--jobs", str(jobs)]
    if session_hours != DEFAULT_SESSION_HOURS:
        tail += ["--session-hours", f"{session_hours:g}"]
    if Path(results) != Path(DEFAULT_RESULTS):
        tail += ["--results", str(results)]
    for flag, value in (("--backend", backend), ("--threads", threads),
                        ("--max-particles", max_particles), ("--max-runs", max_runs)):
        if value is not None:
            tail += [flag, str(value)]
    if retry_failed:
        tail.append("--retry-failed")
    return lambda k: shlex.join(words + ["--batch", str(k)] + tail)


def _session_plan(exp, results, jobs: int, session_hours: float, force: bool,
                  retry_failed: bool, max_particles, backend, threads):
    """(planned runs with the estimates of the execution the sweep gives each job, the
    session plan over the runs to do, the runs to do another sweep holds now, threads per
    run). Writes nothing."""
    store = ResultStore(results)
    planned = plan(exp, store, force=force, retry_failed=retry_failed,
                   max_particles=max_particles)
    n_todo = max(sum(p.todo for p in planned), 1)
    execution = job_execution(min(jobs, n_todo), backend, threads)  # what each job gets
    planned = plan(exp, store, force=force, retry_failed=retry_failed,
                   max_particles=max_particles, execution=execution)
    interval = checkpoint_interval()  # SPHVAL_CHECKPOINT_S or 300 s; 0: never
    work, elsewhere = pending_work(planned, store, execution)
    batches = plan_batches(work, session_hours, jobs,
                           lost_s=interval if interval > 0 else math.inf)
    return planned, batches, elsewhere, execution.n_threads


def sweep_experiment(name_or_path, results=DEFAULT_RESULTS, jobs: int | None = None,
                     scheduler: str | None = None, dry_run: bool = False, force: bool = False,
                     retry_failed: bool = False, max_particles: int | None = None,
                     backend: str | None = None, threads: int | None = None,
                     progress: bool | None = None, max_runs: int | None = None,
                     session_hours: float | None = None,
                     batch: int | None = None) -> SweepDone:
    """``sphval sweep`` without its printing and its report (``sphval.sweep`` calls it too).
    ``session_hours``/``batch``: the session plan's session length and the one batch of it
    to run (:mod:`sphval.harness.batches`). Raises ConfigError, UsageError or OutputError
    before anything is written."""
    # the numbers first, through the bounds table (sphval.solver.bounds), as the flags are
    jobs = check_optional("jobs", jobs)
    max_particles = check_optional("max_particles", max_particles)
    session_hours = DEFAULT_SESSION_HOURS if session_hours is None else \
        check("session_hours", session_hours)
    batch = None if batch is None else int(check("batch", batch))
    check_execution(backend, threads)
    exp = load_experiment(name_or_path, max_runs)  # ConfigError -> exit 2, nothing written
    _warn_repeated(exp)
    if force and retry_failed:
        raise UsageError("--force already reruns failed runs; give one of --force, --retry-failed")
    if batch is not None and force:
        raise UsageError("--batch runs a session's share of the runs still to do; with --force "
                         "every run is to do in every session, so give one of --batch, --force")
    if batch is not None and scheduler:
        raise UsageError("--batch plans local sessions of --jobs lanes; a Dask cluster "
                         "(--scheduler) runs every run at once: give one of them")
    sessions = None
    if dry_run or batch is not None:
        _results_dir(results, create=False)
        jobs = jobs or os.cpu_count() or 1
        planned, sessions, elsewhere, n_threads = _session_plan(
            exp, results, jobs, session_hours, force, retry_failed, max_particles, backend,
            threads)
        command = _batch_command(name_or_path, results, jobs, session_hours, backend, threads,
                                 retry_failed, max_particles, max_runs)
        n = len(sessions.batches)
        if batch is not None and n == 0:
            why = (f"{len(elsewhere)} run(s) to do are another sweep's now" if elsewhere
                   else f"every run is done in {str(results)!r}")
            raise UsageError(f"--batch {batch}: nothing to run in experiment {exp.name!r} "
                             f"({why})")
        if batch is not None and batch > n:
            raise UsageError(f"--batch {batch}: the session plan of experiment {exp.name!r} "
                             f"has {n} batch{'es' if n != 1 else ''} (sessions of "
                             f"{session_hours:g} h, --jobs {jobs})")
        n_todo = max(sum(p.todo for p in planned), 1)
        if dry_run and batch is None:  # the jobs the sweep would start, then the sessions
            text = format_plan(exp, planned, min(jobs, n_todo)) + "\n" + \
                format_batches(sessions, command, n_threads, elsewhere=elsewhere)
            return SweepDone(exp, planned, text, None, sessions)
        if dry_run:
            keys = sessions.batch(batch).keys
            rows = [p for p in planned if p.run.key in keys]
            heading = (f"experiment {exp.name}, batch {batch} of {n}: {len(rows)} of "
                       f"{len(planned)} runs")
            text = format_plan(exp, rows, min(jobs, len(rows)), heading) + "\n" + \
                format_batches(sessions, command, n_threads, only=batch, elsewhere=elsewhere)
            return SweepDone(exp, rows, text, None, sessions)
    if scheduler:
        try:  # fail before anything is written if the optional dask extra is missing
            import dask.distributed  # noqa: F401
        except ImportError:
            raise ConfigError("--scheduler needs dask.distributed: pip install 'sphval[dask]'") from None
        check_scheduler(scheduler)  # a bad address or no scheduler: nothing written
    # the particle limit and the results folder are checked before anything is written
    planned = plan(exp, ResultStore(results), force=force, retry_failed=retry_failed,
                   max_particles=max_particles)
    _results_dir(results, create=True)
    keys = None if sessions is None or batch is None else list(sessions.batch(batch).order)
    counts = run_sweep(exp, results, jobs=jobs, scheduler=scheduler, force=force,
                       retry_failed=retry_failed, max_particles=max_particles,
                       backend=backend, threads=threads, progress=progress, keys=keys)
    return SweepDone(exp, planned, format_plan(exp, planned, jobs or os.cpu_count() or 1), counts,
                     sessions)


def cmd_sweep(args) -> int:
    done = sweep_experiment(args.experiment, args.results, jobs=args.jobs,
                            scheduler=args.scheduler, dry_run=args.dry_run, force=args.force,
                            retry_failed=args.retry_failed, max_particles=args.max_particles,
                            backend=args.backend, threads=args.threads,
                            max_runs=args.max_runs, session_hours=args.session_hours,
                            batch=args.batch)
    if args.dry_run:
        print(done.plan_text)
        return 0
    exp, counts = done.experiment, done.counts
    extra = "".join(f", {counts[k]} {what}" for k, what in
                    (("corrupt", "corrupt (redone)"), ("elsewhere", "by another sweep"),
                     ("later", "not in this batch")) if counts.get(k))
    print(f"sweep {exp.name}: {len(exp.runs)} runs - {counts['cached']} cached, "
          f"{counts['completed']} completed, {counts['failed']} failed{extra} -> "
          f"{Path(args.results) / 'index.csv'}")
    if counts.get("later"):
        print(f"report: not built, {counts['later']} run(s) to do are not in this batch (the "
              f"next session's: sphval sweep {args.experiment} --batch 1 ...)")
    elif not args.no_report:
        try:
            path = _build_report(exp.name, args.results, _report_out(None),
                                 verdict=report_verdict(exp, args.results))
        except Exception as exc:  # the results are cached; a report problem is reported
            print(f"report: {type(exc).__name__}: {exc}".splitlines()[0], file=sys.stderr)
            return 1
        if path is not None:
            print(f"report: {path}")
    return 1 if counts["failed"] else 0


def cmd_analyse(args) -> int:
    exp = load_experiment(args.experiment, args.max_runs)
    if not Path(args.results).is_dir():  # as report: a missing cache is an error, not 0 runs
        _results_dir(args.results, create=False)  # a file: its own message
        raise OutputError(f"--results {args.results!r} does not exist; run `sphval sweep "
                          f"{args.experiment} --results {args.results}` first")
    counts = analyse_runs(ResultStore(args.results), exp, force=args.force)
    print(f"analyse {exp.name}: {len(exp.runs)} runs - {counts['recomputed']} recomputed, "
          f"{counts['current']} already current, {counts['failed']} failed, "
          f"{counts['missing']} not in the cache")
    return 1 if counts["failed"] else 0


def cmd_check(args) -> int:
    return run_check(args.experiment, args.results, jobs=args.jobs,
                     max_particles=args.max_particles, backend=args.backend,
                     threads=args.threads, max_runs=args.max_runs)


def check_swept(results, name: str) -> Path:
    """The results folder, after checking that experiment ``name`` was swept into it (its
    manifest ``experiments/NAME.json`` is there); OutputError naming what was swept there,
    or naming the manifest when it is broken (:meth:`ResultStore.manifest`: not an empty
    experiment)."""
    check_slug("report", name)
    results = _results_dir(results, create=False)
    manifest = results / "experiments" / f"{name}.json"
    if not manifest.is_file():  # an experiment never swept into RESULTS: not an empty report
        swept = sorted(p.stem for p in (results / "experiments").glob("*.json")) \
            if (results / "experiments").is_dir() else []
        raise OutputError(f"no experiment {name!r} in {str(results)!r} (swept there: "
                          f"{', '.join(swept) or 'none'}); run `sphval sweep {name}` first")
    try:
        ResultStore(results).manifest(name)
    except RunDirError as exc:
        raise OutputError(f"{exc}; sweep {name!r} again to rewrite it") from None
    return results


def report_experiment(name: str, results=DEFAULT_RESULTS, out=None,
                      allow_missing: bool = False) -> Path:
    """``sphval report`` without its printing (``sphval.report`` calls it too): builds
    OUT/NAME/index.html and returns its path; for an experiment with its own layout (the
    ``paper``: OUT/paper/README.md, :mod:`sphval.report.paper`) that layout, which may be
    built without a cache (from its own committed runs) and, with ``allow_missing``, with
    declared runs missing."""
    check_slug("report", name)
    layout = _layout_of(name)
    if layout != DEFAULT_LAYOUT:
        results = _results_dir(results, create=False)
        out = prepare_dir(_report_out(out), "--out", create=False)
        try:
            return layout_builder(layout)(results if results.is_dir() else None, out,
                                          experiment=name, allow_missing=allow_missing)
        except RunDirError as exc:  # a run or a committed compact run is not what it claims
            raise OutputError(f"report {name}: {exc}") from None
    if allow_missing:
        raise UsageError(f"--allow-missing: experiment {name!r} has the standard report, "
                         "which already shows its missing runs")
    results = check_swept(results, name)
    out = prepare_dir(_report_out(out), "--out")
    return _build_report(name, results, out, verdict=_verdict_of(name, results))


def cmd_report(args) -> int:
    try:
        path = report_experiment(args.experiment, args.results, args.out, args.allow_missing)
    except OutputError as exc:  # a layout that lists what is missing says it first
        for line in getattr(exc, "lines", ()):
            print(line, file=sys.stderr)
        raise
    print(path)
    return 0


def cmd_scorecard(args) -> int:
    from .scorecard import run_scorecard

    return run_scorecard(args.scorecard, args.results, _report_out(args.out), jobs=args.jobs,
                         scheduler=args.scheduler, dry_run=args.dry_run, against=args.against,
                         check=args.check, max_particles=args.max_particles,
                         backend=args.backend, threads=args.threads, max_runs=args.max_runs)


def _verdict_of(name: str, results):
    """The [check] gate of a shipped experiment for the report; None for an experiment
    without a [check] table or one that is only in the cache (no file of that name)."""
    try:
        exp = load_experiment(name)
    except ConfigError:
        return None
    return report_verdict(exp, results)


def add_execution_options(parser) -> None:
    """--backend and --threads: how runs execute (not physics: not in the cache key)."""
    parser.add_argument("--backend", choices=("numba", "numpy"), default=None,
                        help="numba (compiled, parallel; default) or numpy (the readable "
                             "reference); default: $SPHVAL_BACKEND or numba")
    parser.add_argument("--threads", type=argtype("threads"), default=None,
                        help="threads per run (numba; 0 = all cores); default: $SPHVAL_THREADS, "
                             "or the cores divided among the sweep's jobs")


def add_max_particles(parser) -> None:
    parser.add_argument("--max-particles", type=argtype("max_particles"), default=None, metavar="N",
                        help="refuse runs above N particles (fluid + wall), estimated from the "
                             "geometry before anything is allocated (default: "
                             "$SPHVAL_MAX_PARTICLES or 4000000)")


def add_max_runs(parser) -> None:
    parser.add_argument("--max-runs", type=argtype("max_runs"), default=None, metavar="N",
                        help="refuse an experiment that declares more than N runs, counted "
                             "from its axes before any is built (default: $SPHVAL_MAX_RUNS "
                             "or 1000)")


def add_commands(subparsers) -> None:
    s = subparsers.add_parser("sweep", help="run an experiment's runs into the result cache")
    s.add_argument("experiment", metavar="NAME_OR_PATH",
                   help="experiments/NAME.toml or a path to an experiment file")
    s.add_argument("--results", default=DEFAULT_RESULTS, help="results folder (default: results)")
    s.add_argument("--jobs", type=argtype("jobs"), default=None,
                   help="local worker processes (default: the number of CPUs)")
    s.add_argument("--scheduler", metavar="ADDR",
                   help="run on a Dask cluster (e.g. tcp://host:8786); needs sphval[dask]")
    s.add_argument("--dry-run", action="store_true",
                   help="list every run with its label, key, state and estimated cost, then "
                        "how the runs to do split into session-sized batches")
    s.add_argument("--session-hours", type=argtype("session_hours"), default=None,
                   metavar="H", help="length of a working session for the batch plan "
                                     f"(default: {DEFAULT_SESSION_HOURS:g})")
    s.add_argument("--batch", type=argtype("batch"), default=None, metavar="K",
                   help="run only batch K of the session plan made from the runs to do now "
                        "(1 = the next session's work); with --dry-run, show it")
    s.add_argument("--force", action="store_true", help="rerun every run, cached or not")
    s.add_argument("--retry-failed", action="store_true", help="rerun the runs that failed")
    s.add_argument("--no-report", action="store_true", help="do not build the report at the end")
    add_execution_options(s)
    add_max_particles(s)
    add_max_runs(s)
    s.set_defaults(func=cmd_sweep)

    a = subparsers.add_parser(
        "analyse", help="recompute the metrics of an experiment's cached runs whose analysis "
                        "code changed (never simulates)")
    a.add_argument("experiment", metavar="NAME_OR_PATH")
    a.add_argument("--results", default=DEFAULT_RESULTS)
    a.add_argument("--force", action="store_true", help="recompute every run's metrics")
    add_max_runs(a)
    a.set_defaults(func=cmd_analyse)

    c = subparsers.add_parser("check", help="run (or reuse) an experiment and apply its pass/fail gate")
    c.add_argument("experiment", metavar="NAME", help="experiment with a [check] table, e.g. ci")
    c.add_argument("--results", default=DEFAULT_RESULTS)
    c.add_argument("--jobs", type=argtype("jobs"), default=None)
    add_execution_options(c)
    add_max_particles(c)
    add_max_runs(c)
    c.set_defaults(func=cmd_check)

    r = subparsers.add_parser("report", help="build the report of a swept experiment")
    r.add_argument("experiment", metavar="NAME")
    r.add_argument("--results", default=DEFAULT_RESULTS)
    r.add_argument("--out", help="reports folder: writes OUT/NAME/index.html (default: reports); "
                              "the paper's layout writes OUT/paper/README.md (--out docs: the "
                              "committed gallery docs/paper/)")
    r.add_argument("--allow-missing", action="store_true",
                   help="paper layout: build the page with declared runs missing, saying "
                        "which at its top (default: list them, exit 2, write nothing)")
    r.set_defaults(func=cmd_report)

    sc = subparsers.add_parser("scorecard", help="every scheme variant against every validation "
                                                 "target: run (or reuse) and report the matrix")
    sc.add_argument("scorecard", metavar="NAME", nargs="?", default=None,
                    help="scorecards/[scorecard-]NAME.toml or a path (default: scorecard)")
    sc.add_argument("--results", default=DEFAULT_RESULTS)
    sc.add_argument("--out", help="reports folder: writes OUT/scorecard-NAME/ (default: reports)")
    sc.add_argument("--jobs", type=argtype("jobs"), default=None)
    sc.add_argument("--scheduler", metavar="ADDR", help="run on a Dask cluster")
    sc.add_argument("--dry-run", action="store_true", help="list the runs and the estimated cost")
    sc.add_argument("--against", metavar="OTHER",
                    help="compare cell by cell with another scorecard: a results folder, a "
                         "report folder or a scorecard.csv of the same declared targets "
                         "(checked before any run)")
    sc.add_argument("--check", action="store_true",
                    help="exit 1 when the [check] row (default: 'default') has a failing verdict")
    add_execution_options(sc)
    add_max_particles(sc)
    add_max_runs(sc)
    sc.set_defaults(func=cmd_scorecard)

"""``sphval scorecard``: validate everything, size the runs, run what is missing through the
sweep machinery, score the matrix and write its report."""

from __future__ import annotations

import os
from pathlib import Path

from ...solver.bounds import check_optional
from ...solver.config import ConfigError
from ...solver.execution import check_execution
from ..cache import ResultStore
from .declarations import VERDICTS, Scorecard, load_scorecard
from .scoring import check_row, compare_cells, csv_text, evaluate, load_against, write_csv


def format_dry_run(sc: Scorecard, planned, jobs: int) -> str:
    """The sweep's plan of the matrix's runs, then the matrix's size and cost."""
    from ..sweep import format_plan

    todo = [p for p in planned if p.todo]
    cpu = sum(p.est.seconds * p.est.threads for p in todo)
    n_na = sum(1 for c in sc.cells.values() if c.na_reason is not None)
    lines = [format_plan(sc.experiment, planned, jobs), "",
             f"scorecard {sc.name}: {len(sc.variants)} variants x {len(sc.targets)} targets "
             f"({n_na} cells n/a), {len(planned)} distinct runs, {len(todo)} to run, "
             f"~{cpu:.0f} CPU-s estimated"
             + (f" (budget {sc.budget_cpu_s:g} CPU-s{': OVER BUDGET' if cpu > sc.budget_cpu_s else ''})"
                if sc.budget_cpu_s is not None else "")]
    return "\n".join(lines)


def report_dir(sc: Scorecard, out) -> Path:
    return Path(out) / sc.name


def run_scorecard(name, results="results", out="reports", jobs: int | None = None,
                  scheduler: str | None = None, dry_run: bool = False, against=None,
                  check: bool = False, max_particles: int | None = None,
                  backend: str | None = None, threads: int | None = None,
                  progress: bool | None = None, max_runs: int | None = None) -> int:
    """``sphval scorecard``: validate, size, run what is missing, evaluate, write the report.
    Returns the exit status (with ``check``: 1 when the [check] row fails).

    Everything a user gives is checked before anything runs or is written: the numbers
    (through the bounds table, :mod:`sphval.solver.bounds`), the scorecard's declarations
    (:func:`~.declarations.load_scorecard`, with ``max_runs`` as ``sweep --max-runs``), the
    results folder, the ``--against`` file (:func:`~.scoring.load_against`), the particle
    limit, the budget and the scheduler."""
    from ...io.atomic import OutputError, prepare_dir
    from ..sweep import check_scheduler, job_execution, plan, run_sweep

    jobs = check_optional("jobs", jobs)
    max_particles = check_optional("max_particles", max_particles)
    check_execution(backend, threads)
    sc = load_scorecard(name, max_runs)  # bad input: ConfigError before anything runs
    exp = sc.experiment
    results = Path(results)
    if results.exists() and not results.is_dir():
        raise OutputError(f"--results {str(results)!r} exists and is not a directory")
    other = load_against(against, sc) if against is not None else None  # before any run
    store = ResultStore(results)
    jobs = jobs or os.cpu_count() or 1
    planned = plan(exp, store, max_particles=max_particles)  # particle limit: ConfigError
    n_todo = max(sum(p.todo for p in planned), 1)
    planned = plan(exp, store, max_particles=max_particles,
                   execution=job_execution(min(jobs, n_todo), backend, threads))
    if dry_run:
        print(format_dry_run(sc, planned, min(jobs, n_todo)))
        return 0
    cpu = sum(p.est.seconds * p.est.threads for p in planned if p.todo)
    if sc.budget_cpu_s is not None and cpu > sc.budget_cpu_s:
        raise ConfigError(f"scorecard {sc.name}: its runs to do need ~{cpu:.0f} CPU-s, more than "
                          f"its budget_cpu_s = {sc.budget_cpu_s:g}; see --dry-run")
    if scheduler:
        check_scheduler(scheduler)
    prepare_dir(results, "--results")
    out_dir = prepare_dir(report_dir(sc, out), "--out")
    counts = run_sweep(exp, results, jobs=jobs, scheduler=scheduler, max_particles=max_particles,
                       backend=backend, threads=threads, progress=progress)
    cells, rows = evaluate(sc, results)
    text = csv_text(sc, cells)
    write_csv(results / "scorecards" / f"{sc.name}.csv", text)
    compared = compare_cells(cells, other[1]) if other is not None else None
    from ...report.scorecard import render_scorecard

    page = render_scorecard(sc, cells, rows, out_dir, results, text, compared,
                            str(against) if against is not None else None)
    tally = {k: sum(1 for c in cells if c.verdict == k) for k in VERDICTS}
    print(f"scorecard {sc.name}: {len(sc.variants)} variants x {len(sc.targets)} targets - "
          + ", ".join(f"{n} {k}" for k, n in tally.items() if n)
          + f"; runs: {counts['cached']} cached, {counts['completed']} completed, "
          f"{counts['failed']} failed -> {page}")
    if compared is not None:
        moved = [k for k, d in compared.items() if d["moved"]]
        print(f"against {against}: {len(moved)} cell(s) moved: "
              + (", ".join(f"{v}/{t}" for v, t in moved) or "none"))
    if check:
        passed, bad = check_row(sc, cells)
        print(f"check {sc.check['variant']}: " + ("PASS" if passed else "FAIL"))
        for line in bad:
            print(f"  - {line}")
        return 0 if passed else 1
    return 0

"""Run an experiment's runs, locally in processes or on a Dask cluster, into the cache.

The worker, :func:`simulate_run`, simulates one configuration into a temporary folder
and returns the files' contents (bytes); the parent writes the cache (see
:mod:`sphval.harness.cache`). The same function is submitted to a
``concurrent.futures.ProcessPoolExecutor`` (``--jobs N``) or to a
``dask.distributed.Client`` (``--scheduler ADDRESS``), so Dask workers need no shared
filesystem, and both give bit-identical results (the solver is deterministic).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

from ..io.rundir import TIMESERIES
from ..solver.config import ConfigError
from ..validation.compare import compare_run, ensure_metrics
from .cache import COMPLETED, FAILED, PENDING, ResultStore
from .cost import Estimate, estimate
from .experiments import Experiment, RunSpec
from .progress import SweepProgress, fmt_seconds as _fmt_seconds
from .workers import _exit_when_orphaned, _terminate_workers, simulate_run


# ----------------------------------------------------------------------------- planning
@dataclass
class Planned:
    run: RunSpec
    state: str  # cached state before the sweep: completed / failed / pending
    est: Estimate
    todo: bool


def plan(experiment: Experiment, store: ResultStore, force: bool = False,
         retry_failed: bool = False) -> list[Planned]:
    out = []
    for run in experiment.runs:
        state = store.status(run.key)
        todo = force or state == PENDING or (state == FAILED and retry_failed)
        out.append(Planned(run, state, estimate(run.cfg), todo))
    return out


def format_plan(experiment: Experiment, planned: list[Planned], jobs: int) -> str:
    lines = [f"experiment {experiment.name}: {len(planned)} runs"
             + (f" - {experiment.description.splitlines()[0]}" if experiment.description else "")]
    w = max([len(p.run.label) for p in planned] + [5])
    head = (f"{'label':<{w}}  {'key':<16}  {'state':<9}  {'todo':<4}  {'fluid':>7}  {'wall':>6}  "
            f"{'steps':>8}  {'M p-steps':>10}  {'M p-st/s':>8}  {'est':>8}")
    lines += [head, "-" * len(head)]
    for p in planned:
        lines.append(
            f"{p.run.label:<{w}}  {p.run.key:<16}  {p.state:<9}  {'yes' if p.todo else 'no':<4}  "
            f"{p.est.n_fluid:>7}  {p.est.n_wall:>6}  {p.est.steps:>8}  "
            f"{p.est.particle_steps / 1e6:>10.1f}  {p.est.rate / 1e6:>8.2f}  "
            f"{_fmt_seconds(p.est.seconds):>8}")
    todo = [p for p in planned if p.todo]
    total = sum(p.est.seconds for p in todo)
    longest = max((p.est.seconds for p in todo), default=0.0)
    wall = max(total / max(jobs, 1), longest)
    lines.append(f"to run: {len(todo)} of {len(planned)} "
                 f"({sum(p.est.particle_steps for p in todo) / 1e6:.1f} M particle-steps, "
                 f"~{_fmt_seconds(total)} of CPU at the measured throughput (sphval.harness.cost.MEASURED_RATES), "
                 f"~{_fmt_seconds(wall)} with {jobs} job{'s' if jobs != 1 else ''})")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- executors
def dask_client(address: str):
    try:  # optional dependency (extra 'dask')
        from dask.distributed import Client
    except ImportError:
        raise ConfigError("--scheduler needs dask.distributed: pip install 'sphval[dask]'") from None
    try:
        return Client(address, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise ConfigError(f"cannot connect to the Dask scheduler at {address!r}: {exc}") from None


def _finish(store: ResultStore, experiment: Experiment, p: Planned, result: dict) -> str:
    run = p.run
    old = store.run_info(run.key)  # a rerun keeps the run's other experiments
    names = [n for n in (old.get("experiments") or []) if n != experiment.name]
    by = {n: v for n, v in (old.get("by_experiment") or {}).items() if n in names}
    by[experiment.name] = {"label": run.label, "params": run.params, "group": run.group}
    info = {
        "label": run.label,
        "group": run.group,
        "experiments": names + [experiment.name],
        "params": run.params,
        "by_experiment": by,
        "status": result["status"],
        "reason": result["reason"],
        "host": result.get("host"),
        "worker_wall_s": result.get("worker_wall_s"),
    }
    files = result["files"]

    def after_move(run_dir):
        if TIMESERIES in files:
            compare_run(run_dir)

    store.store(run.key, files, info, after_move=after_move)
    store.write_index()
    return result["status"]


def run_sweep(experiment: Experiment, results="results", jobs: int | None = None,
              scheduler: str | None = None, force: bool = False, retry_failed: bool = False,
              progress: bool | None = None, log=None) -> dict:
    """Run every run of ``experiment`` that is not cached; returns counts per outcome."""
    store = ResultStore(results)
    jobs = jobs or os.cpu_count() or 1
    planned = plan(experiment, store, force=force, retry_failed=retry_failed)
    todo = sorted([p for p in planned if p.todo], key=lambda p: -p.est.particle_steps)
    client = pool = None
    if scheduler and todo:
        client = dask_client(scheduler)  # a bad address fails before anything is written
    store.root.mkdir(parents=True, exist_ok=True)
    store.write_manifest(experiment)
    for p in planned:
        if not p.todo:
            store.add_experiment(p.run.key, experiment.name, p.run.label, p.run.params,
                                 p.run.group)
    counts = {"cached": len(planned) - len(todo), COMPLETED: 0, FAILED: 0}
    if not todo:
        store.write_index()
        return counts

    prog = SweepProgress(experiment.name, todo, jobs if not scheduler else len(todo),
                         enabled=progress)
    try:
        if client is not None:
            results = _as_completed(todo, lambda p: client.submit(
                simulate_run, p.run.cfg.to_dict(), p.run.label,
                key=f"sphval-{p.run.key}-{os.getpid()}", pure=False))
        elif jobs > 1 and len(todo) > 1:
            pool = ProcessPoolExecutor(max_workers=min(jobs, len(todo)),
                                       mp_context=mp.get_context("spawn"),
                                       initializer=_exit_when_orphaned)
            results = _as_completed(todo, lambda p: pool.submit(
                simulate_run, p.run.cfg.to_dict(), p.run.label), prog.update)
        else:  # in-process, one at a time
            results = ((p, simulate_run(p.run.cfg.to_dict(), p.run.label)) for p in todo)
        for p, result in results:
            status = _finish(store, experiment, p, result)
            counts[status] += 1
            prog.finished(p, status)
            if log:
                log(f"{p.run.label}: {status}")
    except BaseException:  # Ctrl-C / SIGTERM: unfinished runs stay pending, workers stop now
        if pool is not None:
            _terminate_workers(pool)
            pool.shutdown(wait=False, cancel_futures=True)
            pool = None
        raise
    finally:
        prog.close()
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
        if client is not None:
            client.close()
    analyse_runs(store, experiment)
    store.write_index()
    return counts


def _as_completed(todo: list[Planned], submit, idle=None):
    """Submit every run, then yield (planned, result) as each finishes; a worker that died
    gives a failed result with the reason."""
    pending = {submit(p): p for p in todo}
    while pending:
        done = [f for f in pending if f.done()]
        if not done:
            if idle is not None:
                idle()
            time.sleep(0.1)
            continue
        for f in done:
            p = pending.pop(f)
            try:
                result = f.result()
            except Exception as exc:  # the worker process itself died
                result = {"status": FAILED, "files": {},
                          "reason": f"worker error: {type(exc).__name__}: {exc}".splitlines()[0]}
            yield p, result


def analyse_runs(store: ResultStore, experiment: Experiment, force: bool = False) -> dict:
    """The analysis stage: recompute metrics.json of the experiment's stored runs whose
    metrics were written by other analysis code (or are missing). Never simulates.
    Returns counts: ``current``, ``recomputed``, ``failed`` (analysis errors, each recorded
    in the run's compare_error.txt) and ``missing`` (runs not in the cache)."""
    counts = {"current": 0, "recomputed": 0, "failed": 0, "missing": 0}
    for run in experiment.runs:
        d = store.run_dir(run.key)
        if store.status(run.key) == PENDING or not (d / TIMESERIES).is_file():
            counts["missing"] += 1
            continue
        try:
            if force:
                compare_run(d)
                recomputed = True
            else:
                _, recomputed = ensure_metrics(d)
        except Exception as exc:  # an analysis problem is recorded, the run is kept
            store.record_analysis_error(run.key, exc)
            counts["failed"] += 1
            continue
        counts["recomputed" if recomputed else "current"] += 1
    return counts

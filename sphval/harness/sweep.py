"""Run an experiment's runs, locally in processes or on a Dask cluster, into the cache.

The worker, :func:`simulate_run`, simulates one configuration into a temporary folder
and returns the files' contents (bytes); the parent writes the cache (see
:mod:`sphval.harness.cache`). The same function is submitted to a
``concurrent.futures.ProcessPoolExecutor`` (``--jobs N``) or to a
``dask.distributed.Client`` (``--scheduler ADDRESS``), so Dask workers need no shared
filesystem, and both give bit-identical results (the solver is deterministic).
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .cache import COMPLETED, FAILED, PENDING, ResultStore
from ..solver.config import ConfigError, SimConfig, from_dict
from .experiments import Experiment, RunSpec

# Measured throughput, particle-steps per second on one core of the reference machine
# (2-core x86 VM, sphval 0.1.0, default scheme; whole runs with the other core busy, so
# pair rebuilds, sampling and output are included: ~20-30 % below `sphval bench`), as
# (particles, rate) per dimension. Throughput falls with size (cache misses; in 3D each
# particle has ~4x the neighbours of 2D). Estimates interpolate log-log, clamped at the ends.
MEASURED_RATES = {
    2: ((1.8e3, 1.0e6), (5.1e3, 0.83e6), (2.5e4, 0.5e6)),
    3: ((1.0e4, 0.42e6), (4.3e4, 0.18e6), (2.2e5, 0.06e6)),
}
MEASURED_REACH = 3.0  # kernel support over dx of the measured runs (Wendland C2: 2 x 1.5)


def nominal_rate(dim: int, n_particles: float) -> float:
    """Expected particle-steps/s for a run of ``n_particles`` in ``dim`` dimensions."""
    table = MEASURED_RATES[3 if dim == 3 else 2]
    n = np.log([p for p, _ in table])
    r = np.log([q for _, q in table])
    return float(np.exp(np.interp(np.log(max(n_particles, 1.0)), n, r)))


# ----------------------------------------------------------------------------- estimates
def estimate_steps(cfg: SimConfig) -> int:
    """Steps to t_end: fixed dt, or the acoustic limit with c + max|u| ~ 1.1 c."""
    if cfg.timestep == "fixed":
        return int(math.ceil(cfg.t_end / cfg.dt))
    dt = cfg.cfl * cfg.h / (cfg.sound_speed * 1.1)
    return int(math.ceil(cfg.t_end / dt))


def estimate_particles(cfg: SimConfig) -> tuple[int, int]:
    from ..solver.geometry import initial_state

    init = initial_state(cfg)
    n = init.position.shape[1]
    return init.n_fluid, n - init.n_fluid


@dataclass
class Estimate:
    n_fluid: int
    n_wall: int
    steps: int
    dim: int = 2
    reach: float = MEASURED_REACH  # kernel support radius over dx

    @property
    def particle_steps(self) -> float:
        return float(self.n_fluid + self.n_wall) * self.steps

    @property
    def seconds(self) -> float:
        return self.particle_steps / self.rate

    @property
    def rate(self) -> float:
        """Measured rate, scaled by the neighbour count (pairs per particle ~ reach^dim)."""
        return nominal_rate(self.dim, self.n_fluid + self.n_wall) * (MEASURED_REACH / self.reach) ** self.dim


def estimate(cfg: SimConfig) -> Estimate:
    from ..solver.simulation import kernel_for

    nf, nw = estimate_particles(cfg)
    reach = kernel_for(cfg).support * cfg.h_over_dx
    return Estimate(nf, nw, estimate_steps(cfg), cfg.dim, reach)


# ----------------------------------------------------------------------------- worker
_WATCHER = "sphval-parent-watch"  # name of the thread that watches a worker's parent


def _exit_when_orphaned(poll_s: float = 1.0) -> None:
    """In a worker process: exit as soon as the process that started it is gone (a sweep
    killed with kill -9 leaves no simulation running on).

    The reference is the parent recorded when the worker was spawned, not ``getppid()`` at
    the time of the call, so a sweep killed while its workers are still importing is
    noticed too. Idempotent: one watcher thread per process.
    """
    import multiprocessing
    import threading

    parent = multiprocessing.parent_process()
    if parent is None:
        return  # the sweep's own process (jobs = 1)
    if any(t.name == _WATCHER for t in threading.enumerate()):
        return

    def watch():
        while os.getppid() == parent.pid:
            time.sleep(poll_s)
        os._exit(1)

    threading.Thread(target=watch, name=_WATCHER, daemon=True).start()


def _terminate_workers(pool) -> None:
    """Stop a ProcessPoolExecutor's running workers now (on Ctrl-C or SIGTERM)."""
    if hasattr(pool, "terminate_workers"):  # Python >= 3.14
        pool.terminate_workers()
        return
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        proc.terminate()


def simulate_run(cfg_dict: dict, label: str) -> dict:
    """Simulate one configuration; return status and every file of its run directory.

    Never raises for a solver problem: an exception is returned as a failed run with its
    traceback in ``error.txt``.
    """
    _exit_when_orphaned()  # already running in a pool worker (its initializer); dask workers
    from ..io.runner import run_to_directory

    t0 = time.time()
    with tempfile.TemporaryDirectory(prefix="sphval-run-") as tmp:
        out = Path(tmp) / "run"
        status, reason, meta = FAILED, None, {}
        try:
            cfg = from_dict(cfg_dict)
            meta = run_to_directory(cfg, out, progress=False, label=label)
            status = COMPLETED if meta.get("status") == "completed" else FAILED
            reason = meta.get("reason")
            if status == FAILED and not reason:
                reason = f"solver status {meta.get('status')!r}"
        except Exception as exc:  # recorded as a failed run with its traceback
            reason = f"{type(exc).__name__}: {exc}".splitlines()[0]
            out.mkdir(parents=True, exist_ok=True)
            (out / "error.txt").write_text(traceback.format_exc())
        files = {}
        for p in sorted(out.rglob("*")):
            if p.is_file():
                files[p.relative_to(out).as_posix()] = p.read_bytes()
    return {"status": status, "reason": reason, "files": files,
            "worker_wall_s": time.time() - t0, "host": os.uname().nodename}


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


def _fmt_seconds(s: float) -> str:
    if not math.isfinite(s):
        return "?"
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.1f} h"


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
                 f"~{_fmt_seconds(total)} of CPU at the measured throughput (sphval.harness.sweep.MEASURED_RATES), "
                 f"~{_fmt_seconds(wall)} with {jobs} job{'s' if jobs != 1 else ''})")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- progress
class SweepProgress:
    """One status line on a terminal (stderr); silent otherwise."""

    def __init__(self, name: str, todo: list[Planned], jobs: int, enabled: bool | None = None):
        self.name = name
        self.total_cost = sum(p.est.seconds for p in todo) or 1e-9
        self.n = len(todo)
        self.jobs = max(jobs, 1)
        self.done = self.failed = 0
        self.cost_done = 0.0
        self.start = time.perf_counter()
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.last = 0.0

    def finished(self, p: Planned, status: str) -> None:
        self.done += 1
        self.failed += status == FAILED
        self.cost_done += p.est.seconds
        self.update(force=True)

    def update(self, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if not force and now - self.last < 1.0:
            return
        self.last = now
        elapsed = now - self.start
        remaining = self.total_cost - self.cost_done
        if self.cost_done > 0:
            eta = remaining * elapsed / self.cost_done
        else:
            eta = max(remaining / self.jobs - elapsed, 0.0)
        sys.stderr.write(
            f"\r{self.name}: {self.done - self.failed} done, {self.failed} failed, "
            f"{self.n - self.done} pending  elapsed {_fmt_seconds(elapsed)}  "
            f"ETA {_fmt_seconds(eta)}   ")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


# ----------------------------------------------------------------------------- executors
def dask_client(address: str):
    try:
        from dask.distributed import Client
    except ImportError:
        raise ConfigError("--scheduler needs dask.distributed: pip install 'sphval[dask]'") from None
    try:
        return Client(address, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise ConfigError(f"cannot connect to the Dask scheduler at {address!r}: {exc}") from None


class _Result:
    """A finished in-process call with the Future interface the loop uses."""

    def __init__(self, fn, *args):
        try:
            self._value, self._exc = fn(*args), None
        except BaseException as exc:  # noqa: BLE001 - re-raised by result()
            self._value, self._exc = None, exc

    def done(self):
        return True

    def result(self):
        if self._exc is not None:
            raise self._exc
        return self._value


def _finish(store: ResultStore, experiment: Experiment, p: Planned, result: dict) -> str:
    from ..validation.compare import compare_run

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
        if "timeseries.csv" in files:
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
            submit = lambda p: client.submit(simulate_run, p.run.cfg.to_dict(), p.run.label,  # noqa: E731
                                             key=f"sphval-{p.run.key}-{os.getpid()}", pure=False)
        elif jobs > 1 and len(todo) > 1:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            pool = ProcessPoolExecutor(max_workers=min(jobs, len(todo)),
                                       mp_context=mp.get_context("spawn"),
                                       initializer=_exit_when_orphaned)
            submit = lambda p: pool.submit(simulate_run, p.run.cfg.to_dict(), p.run.label)  # noqa: E731
        else:
            submit = None  # in-process, one at a time

        if submit is None:
            for p in todo:
                prog.update(force=True)
                status = _finish(store, experiment, p, simulate_run(p.run.cfg.to_dict(), p.run.label))
                counts[status] += 1
                prog.finished(p, status)
                if log:
                    log(f"{p.run.label}: {status}")
        else:
            pending = {submit(p): p for p in todo}
            while pending:
                done = [f for f in pending if f.done()]
                if not done:
                    prog.update()
                    time.sleep(0.1)
                    continue
                for f in done:
                    p = pending.pop(f)
                    try:
                        result = f.result()
                    except Exception as exc:  # the worker process itself died
                        result = {"status": FAILED, "files": {},
                                  "reason": f"worker error: {type(exc).__name__}: {exc}".splitlines()[0]}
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
    return counts


def build_report_if_available(experiment_name: str, results, out_dir=None, verdict=None):
    """Call sphval.report.build_report when the report module is installed (``verdict``:
    the experiment's [check] gate, :func:`sphval.harness.check.report_verdict`)."""
    try:
        from ..report import build_report
    except ImportError:
        return None
    return build_report(experiment_name, results, out_dir, verdict=verdict)

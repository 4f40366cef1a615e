"""Run an experiment's runs, locally in processes or on a Dask cluster, into the cache.

The worker, :func:`simulate_run`, simulates one configuration into a temporary folder
and returns the files' contents (bytes); the parent writes the cache (see
:mod:`sphval.harness.cache`). The same function is submitted to a
``concurrent.futures.ProcessPoolExecutor`` (``--jobs N``) or to a
``dask.distributed.Client`` (``--scheduler ADDRESS``), so Dask workers need no shared
filesystem, and both give bit-identical results (the solver is deterministic).

A local run checkpoints into ``runs/KEY.checkpoint/`` (:func:`checkpoint_folder`,
:mod:`sphval.io.resume`) at intervals of wall time; after a kill, the next sweep's run of
that key continues from its last checkpoint, to the files an uninterrupted run writes. The
folder is removed once the run is stored.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import re
import socket
import struct
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from .. import __version__
from ..io.atomic import safe_rmtree
from ..io.rundir import COMPARE_ERROR, METRICS, TIMESERIES, update_marker
from ..io.runner import collect_warnings, warnings_note
from ..solver.config import ConfigError
from ..solver.execution import Execution, available_cores, env_threads
from ..solver.geometry import ParticleLimitError, check_particle_limit
from ..validation.compare import compare_run, ensure_metrics
from .cache import (
    COMPLETED,
    CORRUPT,
    FAILED,
    LOCK_REFRESH_S,
    MARKER,
    PENDING,
    SOLVER_SCHEMA,
    ResultStore,
)
from .cost import Estimate, estimate, particle_limit
from .experiments import Experiment, RunSpec
from .progress import SweepProgress
from .progress import fmt_seconds as _fmt_seconds
from .workers import _exit_when_orphaned, _terminate_workers, simulate_run


# ----------------------------------------------------------------------------- planning
@dataclass
class Planned:
    run: RunSpec
    state: str  # cached state before the sweep: completed / failed / pending
    est: Estimate
    todo: bool


def plan(experiment: Experiment, store: ResultStore, force: bool = False,
         retry_failed: bool = False, max_particles: int | None = None,
         execution: Execution | None = None) -> list[Planned]:
    """Each run's cached state, estimate and whether it is to run. Raises ConfigError
    (before anything is allocated or written) if a run exceeds the particle limit."""
    limit = particle_limit(max_particles)
    out = []
    for run in experiment.runs:
        try:
            check_particle_limit(run.cfg, limit, what=f"run {run.label!r}")
        except ParticleLimitError as exc:
            raise ConfigError(str(exc)) from None
        state = store.status(run.key)
        todo = force or state in (PENDING, CORRUPT) or (state == FAILED and retry_failed)
        out.append(Planned(run, state, estimate(run.cfg, execution), todo))
    return out


def format_plan(experiment: Experiment, planned: list[Planned], jobs: int,
                heading: str | None = None) -> str:
    """The table of ``--dry-run``; ``heading``: its first line (default: the experiment's
    name, its number of runs and its description's first line)."""
    lines = [heading or f"experiment {experiment.name}: {len(planned)} runs"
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
                 f"~{_fmt_seconds(sum(p.est.seconds * p.est.threads for p in todo))} of CPU at the measured "
                 f"throughput (sphval.harness.cost.MEASURED_RATES, {todo[0].est.backend if todo else '-'} backend, "
                 f"{todo[0].est.threads if todo else 1} thread(s) per run), "
                 f"~{_fmt_seconds(wall)} with {jobs} job{'s' if jobs != 1 else ''})")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- executors
SCHEDULER_TIMEOUT_S = 5.0  # connect and handshake timeout of --scheduler
_ADDRESS = re.compile(r"(?:(?P<proto>tcp|tls)://)?(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+)"
                      r":(?P<port>[0-9]{1,5})")


def check_scheduler(address: str, timeout_s: float | None = None) -> None:
    """Refuse an address that is not ``[tcp://|tls://]HOST:PORT``, a host that does not
    answer within ``timeout_s``, and (tcp) a server that is not a Dask scheduler: a Dask
    scheduler greets a new connection with a length-prefixed handshake frame, so the first
    8 bytes must arrive promptly and hold a small length (a web server sends nothing, or
    text whose bytes read as an absurd length)."""
    timeout_s = SCHEDULER_TIMEOUT_S if timeout_s is None else timeout_s
    if address.startswith("inproc://") and len(address) > len("inproc://"):
        return  # a scheduler inside this process (tests, notebooks): nothing to probe
    m = _ADDRESS.fullmatch(address.strip())
    if not m or not 1 <= int(m["port"]) <= 65535:
        raise ConfigError(f"--scheduler {address!r} is not a Dask scheduler address; expected "
                          "tcp://HOST:PORT (or tls://HOST:PORT, inproc://...)")
    host = m["host"].strip("[]")
    try:
        sock = socket.create_connection((host, int(m["port"])), timeout=timeout_s)
    except OSError as exc:
        why = "timed out" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc))
        raise ConfigError(f"--scheduler {address!r}: cannot connect ({why})") from None
    try:
        if m["proto"] == "tls":
            return  # TLS speaks first from the client; dask checks the rest
        sock.settimeout(timeout_s)
        head = b""
        try:
            while len(head) < 8:
                chunk = sock.recv(8 - len(head))
                if not chunk:
                    break
                head += chunk
        except (TimeoutError, OSError):
            pass
        n = struct.unpack("<Q", head)[0] if len(head) == 8 else 0
        if not 0 < n < (1 << 24):
            raise ConfigError(f"--scheduler {address!r} is not a Dask scheduler (no Dask "
                              f"handshake within {timeout_s:g} s)")
    finally:
        sock.close()


def dask_client(address: str):
    try:
        from dask.distributed import Client
    except ImportError:
        raise ConfigError("--scheduler needs dask.distributed: pip install 'sphval[dask]'") from None
    check_scheduler(address)
    try:
        return Client(address, timeout=f"{SCHEDULER_TIMEOUT_S * 2:g}s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConfigError(f"--scheduler {address!r}: cannot connect ({exc})") from None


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


def _quietly(analysis, run_dir):
    """``analysis(run_dir)`` with its NumPy/SciPy RuntimeWarnings counted instead of printed
    (guarantee 6): one ``sphval:`` line names them, with the run's folder."""
    with collect_warnings() as caught:
        out = analysis(run_dir)
    if caught:
        sys.stderr.write(f"sphval: analysis of {Path(run_dir).name}: {warnings_note(caught)}\n")
    return out


def checkpoint_folder(store: ResultStore, key: str) -> Path:
    """Where the run ``key`` keeps its checkpoint while it runs (:mod:`sphval.io.resume`):
    ``runs/KEY.checkpoint/``. A sweep killed mid-run leaves it; the next sweep's run of that
    key continues from it (local jobs: a Dask worker's files may not be this machine's)."""
    return store.runs_dir / f"{store.run_dir(key).name}.checkpoint"


def checkpoint_identity() -> dict:
    """The cache's identity fields a sweep's checkpoint must match, besides the
    configuration and the solver's code (:func:`sphval.solver.checkpoint.identity`)."""
    return {"sphval_version": __version__, "solver_schema": SOLVER_SCHEMA}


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
            _quietly(compare_run, run_dir)

    store.store(run.key, files, info, after_move=after_move)
    safe_rmtree(checkpoint_folder(store, run.key), store.runs_dir)  # the run is stored
    store.write_index()
    return result["status"]


def job_execution(jobs: int, backend: str | None = None, threads: int | None = None,
                  cores: int | None = None) -> Execution:
    """The execution of each of ``jobs`` local jobs: ``threads`` if given, else
    ``SPHVAL_THREADS`` if set, else max(1, cores // jobs), so that jobs x threads never
    oversubscribes the machine."""
    cores = cores or available_cores()
    base = Execution.from_env(backend=backend, threads=threads)
    if threads is None and env_threads() is None:
        base = Execution(base.backend, max(1, cores // max(jobs, 1)))
    return base


def _heartbeat(store: ResultStore, held: set, stop) -> None:
    """Refresh the mtime of this sweep's locks so other sweeps see them as live."""
    while not stop.wait(LOCK_REFRESH_S):
        for key in list(held):
            try:
                os.utime(store.lock_path(key))
            except OSError:
                pass


def run_sweep(experiment: Experiment, results="results", jobs: int | None = None,
              scheduler: str | None = None, force: bool = False, retry_failed: bool = False,
              progress: bool | None = None, log=None, max_particles: int | None = None,
              backend: str | None = None, threads: int | None = None,
              keys: list[str] | None = None) -> dict:
    """Run every run of ``experiment`` that is not cached; returns counts per outcome.

    ``keys``: run only these of the runs to do, started in this order (a session's batch,
    :mod:`sphval.harness.batches`); the others to do are left pending and counted under
    ``later``. The manifest still lists every run of the experiment.

    ``backend``/``threads``: the execution of every run (default: the environment, and
    the cores divided among the local jobs; on a Dask cluster each worker's own cores).

    Each run is claimed with a lock file before it starts (:meth:`ResultStore.claim`), so
    sweeps running at the same time into one results folder share the work: a run another
    live sweep holds is waited for and counted under ``elsewhere`` once it is done.
    """
    store = ResultStore(results)
    jobs = jobs or os.cpu_count() or 1
    t_start = time.time()
    planned = plan(experiment, store, force=force, retry_failed=retry_failed,
                   max_particles=max_particles)
    todo = sorted([p for p in planned if p.todo], key=lambda p: -p.est.particle_steps)
    later = 0
    if keys is not None:
        by_key = {p.run.key: p for p in todo}
        chosen = [by_key[k] for k in dict.fromkeys(keys) if k in by_key]
        later, todo = len(todo) - len(chosen), chosen
    client = pool = None
    if scheduler and todo:
        client = dask_client(scheduler)  # a bad address fails before anything is written
    store.root.mkdir(parents=True, exist_ok=True)
    store.write_manifest(experiment)
    doing = {p.run.key for p in todo}
    for p in planned:
        if p.state == CORRUPT and p.run.key in doing:
            sys.stderr.write(f"sphval: redoing corrupt run {p.run.label} ({p.run.key}): "
                             f"{store.corrupt.get(p.run.key, 'files differ from its marker')}\n")
        if not p.todo:
            store.add_experiment(p.run.key, experiment.name, p.run.label, p.run.params,
                                 p.run.group)
    counts = {"cached": len(planned) - len(todo) - later, COMPLETED: 0, FAILED: 0,
              "corrupt": sum(p.state == CORRUPT and p.run.key in doing for p in planned),
              "elsewhere": 0}
    if keys is not None:
        counts["later"] = later
    if not todo:
        store.write_index()
        return counts

    prog = SweepProgress(experiment.name, todo, jobs if not scheduler else len(todo),
                         enabled=progress)
    if scheduler:
        ex = None if backend is None and threads is None else \
            {"backend": Execution.from_env(backend=backend).backend,
             "threads": threads if threads is not None else (env_threads() or 0)}
    else:
        ex = job_execution(min(jobs, len(todo)), backend, threads).to_dict()
    held: set[str] = set()
    stop = threading.Event()
    beat = threading.Thread(target=_heartbeat, args=(store, held, stop), daemon=True,
                            name="sphval-lock-heartbeat")
    beat.start()

    def done_elsewhere(p: Planned) -> str | None:
        """After claiming: the run's status if another sweep finished it during this one."""
        st = store.status(p.run.key)
        if st not in (COMPLETED, FAILED):
            return None
        try:
            newer = (store.run_dir(p.run.key) / MARKER).stat().st_mtime >= t_start
        except OSError:
            newer = False
        if newer or not (force or (st == FAILED and retry_failed)):
            return st
        return None

    def record(p: Planned, status: str) -> None:
        counts[status] += 1
        prog.finished(p, status)
        if log:
            log(f"{p.run.label}: {status}")

    try:
        if client is not None:
            limit = len(todo)
            submit = lambda p: client.submit(simulate_run, p.run.cfg.to_dict(), p.run.label, ex,  # noqa: E731
                                             key=f"sphval-{p.run.key}-{os.getpid()}", pure=False)
        elif jobs > 1 and len(todo) > 1:
            limit = min(jobs, len(todo))
            pool = ProcessPoolExecutor(max_workers=limit, mp_context=mp.get_context("spawn"),
                                       initializer=_exit_when_orphaned)
            submit = lambda p: pool.submit(simulate_run, p.run.cfg.to_dict(), p.run.label, ex,  # noqa: E731
                                           str(checkpoint_folder(store, p.run.key)),
                                           checkpoint_identity())
        else:
            limit = 1  # in-process, one at a time (the call runs inside submit)
            submit = lambda p: _Result(simulate_run, p.run.cfg.to_dict(), p.run.label, ex,  # noqa: E731
                                       str(checkpoint_folder(store, p.run.key)),
                                       checkpoint_identity())

        queue = list(todo)
        waiting: list[Planned] = []  # claimed by another live sweep
        in_flight: dict = {}
        last_wait_check = 0.0
        while queue or in_flight or waiting:
            busy = False
            while queue and len(in_flight) < limit:
                p = queue.pop(0)
                if not store.claim(p.run.key):
                    waiting.append(p)
                    continue
                held.add(p.run.key)
                st = done_elsewhere(p)
                if st is not None:
                    store.add_experiment(p.run.key, experiment.name, p.run.label,
                                         p.run.params, p.run.group)
                    store.release(p.run.key)
                    held.discard(p.run.key)
                    counts["elsewhere"] += 1
                    if st == FAILED:
                        counts[FAILED] += 1
                    continue
                prog.update(force=True)
                in_flight[submit(p)] = p
                busy = True
            for f in [f for f in in_flight if f.done()]:
                p = in_flight.pop(f)
                try:
                    result = f.result()
                except Exception as exc:  # the worker process itself died
                    result = {"status": FAILED, "files": {},
                              "reason": f"worker error: {type(exc).__name__}: {exc}".splitlines()[0]}
                status = _finish(store, experiment, p, result)
                store.release(p.run.key)
                held.discard(p.run.key)
                record(p, status)
                busy = True
            if waiting and time.monotonic() - last_wait_check > 0.5:
                last_wait_check = time.monotonic()
                free = [p for p in waiting if not store.claimed_by_other(p.run.key)]
                for p in free:
                    waiting.remove(p)
                queue = free + queue  # claimed again, and skipped if it is done
            if not busy:
                prog.update()
                time.sleep(0.1)
    except BaseException:  # Ctrl-C / SIGTERM / full disk: unfinished runs stay pending
        if pool is not None:
            _terminate_workers(pool)
            pool.shutdown(wait=False, cancel_futures=True)
            pool = None
        raise
    finally:
        stop.set()
        for key in list(held):
            store.release(key)
        prog.close()
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
        if client is not None:
            client.close()
    analyse_runs(store, experiment)
    store.write_index()
    return counts


def _lost_analysis_file(store: ResultStore, key: str) -> bool:
    """True when the only fault the marker found is a missing file the analysis writes."""
    why = store.corrupt.get(key, "")
    return why.endswith((f"{METRICS} is missing", f"{COMPARE_ERROR} is missing"))


def analyse_runs(store: ResultStore, experiment: Experiment, force: bool = False) -> dict:
    """The analysis stage: recompute metrics.json of the experiment's stored runs whose
    metrics were written by other analysis code (or are missing). Never simulates.
    Returns counts: ``current``, ``recomputed``, ``failed`` (analysis errors, each recorded
    in the run's compare_error.txt) and ``missing`` (runs not in the cache)."""
    counts = {"current": 0, "recomputed": 0, "failed": 0, "missing": 0}
    for run in experiment.runs:
        d = store.run_dir(run.key)
        if store.status(run.key) == CORRUPT and _lost_analysis_file(store, run.key):
            # a deleted metrics.json (compare_error.txt): this stage's own file, recomputed;
            # the marker stops listing it, and any other damage keeps the run corrupt
            update_marker(d, [METRICS, COMPARE_ERROR])
        # pending, corrupt (redone by the next sweep) or being run by another sweep: skipped
        if store.status(run.key) not in (COMPLETED, FAILED) or not (d / TIMESERIES).is_file():
            counts["missing"] += 1
            continue
        claimed = False
        try:  # the claim inside the try: an interrupt right after it still releases it
            claimed = store.claim(run.key)
            if not claimed:
                counts["missing"] += 1
                continue
            if force:
                _quietly(compare_run, d)
                recomputed = True
            else:
                _, recomputed = _quietly(ensure_metrics, d)
        except OSError:
            raise  # a full or read-only disk is the command's error, not the run's
        except Exception as exc:  # an analysis problem is recorded, the run is kept
            store.record_analysis_error(run.key, exc)
            counts["failed"] += 1
            continue
        finally:
            if claimed:
                store.release(run.key)
        counts["recomputed" if recomputed else "current"] += 1
    return counts

"""The worker side of a sweep: simulate one configuration in a worker process (local pool
or Dask) and hand back its files; never outlive the sweep that started it.
"""

from __future__ import annotations

import multiprocessing
import os
import tempfile
import threading
import time
import traceback
from pathlib import Path

from ..io.resume import RunCheckpoint
from ..io.rundir import COMPLETED, ERROR, FAILED
from ..io.runner import run_to_directory
from ..solver.setup import from_dict
from ..solver.execution import Execution

_WATCHER = "sphval-parent-watch"  # name of the thread that watches a worker's parent


def _exit_when_orphaned(poll_s: float = 1.0) -> None:
    """In a worker process: exit as soon as the process that started it is gone (a sweep
    killed with kill -9 leaves no simulation running on).

    The reference is the parent recorded when the worker was spawned, not ``getppid()`` at
    the time of the call, so a sweep killed while its workers are still importing is
    noticed too. Idempotent: one watcher thread per process.
    """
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


def simulate_run(cfg_dict: dict, label: str, execution: dict | None = None,
                 checkpoint_dir: str | None = None, identity: dict | None = None) -> dict:
    """Simulate one configuration; return status and every file of its run directory.

    ``execution``: backend and threads (:class:`~sphval.solver.execution.Execution` as a
    dict; None: the worker's environment). It is recorded in meta.json, not in the key.
    ``checkpoint_dir``: the run's checkpoint folder (:mod:`sphval.io.resume`; None: no
    checkpoints): the run continues from a checkpoint there that matches it (``identity``:
    the caller's identity fields), and checkpoints into it; the caller removes it once the
    run is stored.

    Never raises for a solver problem: an exception is returned as a failed run with its
    traceback in ``error.txt``.
    """
    _exit_when_orphaned()  # already running in a pool worker (its initializer); dask workers

    t0 = time.time()
    with tempfile.TemporaryDirectory(prefix="sphval-run-") as tmp:
        out = Path(tmp) / "run"
        status, reason, meta = FAILED, None, {}
        try:
            cfg = from_dict(cfg_dict)
            ex = Execution.from_dict(execution)
            checkpoint = None if checkpoint_dir is None else RunCheckpoint(
                checkpoint_dir, cfg, ex, resume="auto", extra=identity, keep=True,
                what=f"run {label}")
            meta = run_to_directory(cfg, out, progress=False, label=label, execution=ex,
                                    checkpoint=checkpoint)
            status = COMPLETED if meta.get("status") == "completed" else FAILED
            reason = meta.get("reason")
            if status == FAILED and not reason:
                reason = f"solver status {meta.get('status')!r}"
        except Exception as exc:  # recorded as a failed run with its traceback
            reason = f"{type(exc).__name__}: {exc}".splitlines()[0]
            out.mkdir(parents=True, exist_ok=True)
            (out / ERROR).write_text(traceback.format_exc())
        files = {}
        for p in sorted(out.rglob("*")):
            if p.is_file():
                files[p.relative_to(out).as_posix()] = p.read_bytes()
    return {"status": status, "reason": reason, "files": files,
            "worker_wall_s": time.time() - t0, "host": os.uname().nodename}

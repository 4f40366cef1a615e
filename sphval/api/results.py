"""The sweep cache: run an experiment into it (:func:`sweep`), read it back (:class:`Results`,
every run verified on read) and build its report (:func:`report`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from ..harness.cache import CORRUPT, FAILED, PENDING, ResultStore
from ..harness.cli import (
    DEFAULT_REPORTS,
    DEFAULT_RESULTS,
    _results_dir,
    check_swept,
    report_experiment,
    sweep_experiment,
)
from ..harness.experiments import Experiment
from ..io.verify import crashed_before_files
from ..solver.config import FIELDS
from .errors import (
    SphvalError,
    check_execution,
    check_flag,
    check_max_particles,
    input_errors,
)
from .runs import Run, from_verified, load_run


def _results_folder(path) -> Path:
    """``--results``: a folder or nothing yet (a file there is refused)."""
    with input_errors():
        return _results_dir(path, create=False)


RUN_FILTERS = ("key", "label", "status", "experiment")  # besides the configuration fields


class Results:
    """The sweep cache in the folder ``path`` (``results/`` by default): its index and its
    runs, read only (nothing here simulates or writes).

    Everything is read from the runs themselves and verified as :func:`load_run` verifies
    a run (each against its completion marker): a stale or foreign ``index.csv`` is never
    served, and a corrupt or unverifiable run raises :class:`SphvalError` naming it (the
    next ``sphval sweep`` redoes a corrupt run) instead of giving a partial table. Runs
    without a marker are not finished and are left out."""

    def __init__(self, path=DEFAULT_RESULTS):
        self.path = _results_folder(path)
        self._store = ResultStore(self.path)

    def __repr__(self) -> str:
        return f"Results({str(self.path)!r})"

    def table(self, experiment: str | None = None) -> pd.DataFrame:
        """The index as a DataFrame, rebuilt from the verified runs (the columns of
        index.csv): one row per finished run (key, label, experiment, status,
        configuration columns, headline metrics, cost); only ``experiment``'s runs when
        given. Empty when nothing has been swept into the folder."""
        with input_errors():
            return self._store.index_frame(experiment)

    def experiments(self) -> list[str]:
        """Names of the experiments swept into this folder."""
        d = self.path / "experiments"
        return sorted(p.stem for p in d.glob("*.json")) if d.is_dir() else []

    def runs(self, **filters: Any) -> list[Run]:
        """Every finished run (completed or failed) whose values equal ``filters``: any
        configuration field (``case="dry-bed-1"``, ``dx=0.01``), or ``key``, ``label``,
        ``status`` or ``experiment`` (the run belongs to it). Sorted by key. A failed run
        that raised before it wrote any file (only ``error.txt``) is a row of
        :meth:`table`, not a run here."""
        for k in filters:
            if k not in FIELDS and k not in RUN_FILTERS:
                raise SphvalError(f"unknown filter {k!r}; allowed: {', '.join(RUN_FILTERS)} "
                                  "or a configuration key (`sphval list`)")
        with input_errors():
            verified = self._store.verified_runs()
        out = []
        for key, v in verified.items():
            if v is None:
                continue
            values = {"key": key, "label": v.info.get("label"), "status": v.status}
            if all((val in (v.info.get("experiments") or [])) if k == "experiment"
                   else (values[k] if k in values else v.config.get(k)) == _plain(val)
                   for k, val in filters.items()):
                out.append(from_verified(v))
        return out

    def experiment(self, name: str) -> list[Run]:
        """The finished runs of experiment ``name``, in the order of its last sweep
        (``experiments/NAME.json``); runs not finished yet are left out, and so is a failed
        run that raised before it wrote any file. Raises :class:`SphvalError`, with
        ``sphval report``'s message, when ``name`` was never swept into this folder; and
        naming the file when its manifest is broken (not an empty experiment) or one of its
        runs is corrupt or does not verify."""
        with input_errors():
            check_swept(self.path, name)
            manifest = self._store.manifest(name)
        out = []
        for entry in manifest["runs"]:
            key = entry["key"]
            status = self._store.status(key)
            if status == PENDING:
                continue
            if status == CORRUPT:
                raise SphvalError(f"{self._store.corrupt[key]} (a corrupt run; the next sweep "
                                  "redoes it)")
            d = self._store.run_dir(key)
            if status == FAILED and crashed_before_files(d):
                continue
            out.append(load_run(d, key=key))
        return out


def _plain(v: Any) -> Any:
    """A filter value as config.json holds it (tuples as lists)."""
    return list(v) if isinstance(v, tuple) else v


@dataclass
class Sweep:
    """What :func:`sweep` did: the ``experiment`` (its runs, keys and labels), the ``plan``
    (one row per run: label, key, cached state, whether it was to run, estimated particles,
    steps and seconds), the same plan as ``sphval sweep --dry-run`` prints (``plan_text``),
    the ``counts`` of outcomes (``cached``, ``completed``, ``failed``, ``corrupt``,
    ``elsewhere``, and ``later`` for a ``batch``; None for a dry run) and the cache (``results``)."""

    experiment: Experiment
    plan: pd.DataFrame
    plan_text: str
    counts: dict | None
    results: Results

    def runs(self) -> list[Run]:
        """The experiment's finished runs, in file order (:meth:`Results.experiment`)."""
        return self.results.experiment(self.experiment.name)


def _plan_frame(planned) -> pd.DataFrame:
    return pd.DataFrame([{"label": p.run.label, "key": p.run.key, "state": p.state,
                          "todo": p.todo, "n_fluid": p.est.n_fluid, "n_wall": p.est.n_wall,
                          "steps": p.est.steps, "est_s": p.est.seconds} for p in planned],
                        columns=["label", "key", "state", "todo", "n_fluid", "n_wall", "steps",
                                 "est_s"])


def sweep(name_or_path, *, results=DEFAULT_RESULTS, jobs: int | None = None,
          scheduler: str | None = None, dry_run: bool = False, force: bool = False,
          retry_failed: bool = False, max_particles: int | None = None,
          backend: str | None = None, threads: int | None = None,
          progress: bool | None = None, session_hours: float | None = None,
          batch: int | None = None) -> Sweep:
    """Run the experiment ``name_or_path`` (a shipped name such as ``"ci"``, or a TOML file)
    into the result cache ``results``, as ``sphval sweep`` does (without building the
    report: call :func:`report`). Cached runs are reused; ``force`` reruns every run,
    ``retry_failed`` the failed ones. ``jobs`` local processes (default: the CPUs), or a
    Dask ``scheduler`` address. ``dry_run`` only plans: it writes nothing. ``progress``:
    the progress line on stderr (None: when stderr is a terminal). ``batch``: run only
    batch K of the session plan of sessions of ``session_hours`` (default 3) made from the
    runs to do now (:mod:`sphval.harness.batches`; ``sphval sweep --batch K``).

    Bad input (the experiment, the particle limit, the backend and threads, the results
    folder, the scheduler) raises :class:`SphvalError` before anything is written (no
    ``experiments/NAME.json`` either)."""
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise SphvalError(f"--jobs: expected a positive integer, got {jobs!r}")
    for flag, value in (("dry_run", dry_run), ("force", force), ("retry_failed", retry_failed)):
        check_flag(flag, value)
    check_flag("progress", progress, none_ok=True)
    limit = check_max_particles(max_particles)
    check_execution(backend, threads)
    with input_errors():
        done = sweep_experiment(name_or_path, results, jobs=jobs, scheduler=scheduler,
                                dry_run=dry_run, force=force, retry_failed=retry_failed,
                                max_particles=limit, backend=backend, threads=threads,
                                progress=progress, session_hours=session_hours, batch=batch)
    return Sweep(done.experiment, _plan_frame(done.planned), done.plan_text, done.counts,
                 Results(results))


def report(name: str, *, results=DEFAULT_RESULTS, out=DEFAULT_REPORTS,
           allow_missing: bool = False) -> Path:
    """Build the HTML report of the experiment ``name`` swept into ``results``, as
    ``sphval report NAME`` does: writes ``OUT/NAME/index.html`` (and its figures) and
    returns that path; for ``paper``, its figure-by-figure gallery ``OUT/paper/README.md``
    (``allow_missing``: with declared runs missing, said at its top). Never simulates.
    Raises :class:`SphvalError` when ``name`` was not swept into ``results``, declared runs
    are missing (the paper's layout) or ``out`` is unusable."""
    with input_errors():
        return report_experiment(name, results, out, allow_missing)


__all__ = ["Results", "Sweep", "sweep", "report", "RUN_FILTERS"]

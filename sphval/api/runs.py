"""Runs: simulate one (:func:`run`), load one (:func:`load_run`) and compare it with the
reference data (:func:`compare`). Every run read here is verified first
(:func:`sphval.io.verify.verify_run`)."""

from __future__ import annotations

import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..harness.cost import particle_limit
from ..harness.sweep import checkpoint_identity
from ..io import rundir
from ..io.atomic import prepare_dir, safe_rmtree
from ..io.resume import RunCheckpoint, checkpoint_dir, checkpoint_interval
from ..io.rundir import RunDirError
from ..io.runner import (
    ReplaceFailedError,
    collect_warnings,
    is_run_dir,
    run_to_directory,
    warnings_note,
)
from ..io.verify import VerifiedRun, verify_run
from ..solver.execution import Execution
from ..solver.geometry import check_particle_limit
from ..solver.setup import resolve
from ..validation.compare import compare_run
from .errors import (
    INPUT_ERRORS,
    FailedRunError,
    SphvalError,
    UsageError,
    check_execution,
    check_flag,
    check_max_particles,
    first_line,
    input_errors,
)


class Snapshot:
    """One particle snapshot of a run (``snapshots/snapshot_NNNN.npz``), read on first use.

    ``t`` [s] reads only the time; the arrays (``position`` and ``velocity`` (dim, N) [m],
    [m/s], ``density`` [kg/m³], ``pressure`` [Pa], ``kind`` (0 fluid, 1 tank wall,
    2 obstacle wall)) are read together on the first access to any of them and kept. A file
    that cannot be read raises :class:`SphvalError` naming it."""

    def __init__(self, path):
        self.path = Path(path)
        self._data: dict | None = None
        self._t: float | None = None

    def __repr__(self) -> str:
        return f"Snapshot({self.path.name}, t={self.t:.6g} s)"

    @property
    def index(self) -> int:
        """The snapshot's number NNNN (its position in ``snapshot_times``)."""
        return int(self.path.stem.rsplit("_", 1)[-1])

    @property
    def t(self) -> float:
        """Physical time of the snapshot [s]."""
        if self._t is None:
            if self._data is not None:
                self._t = float(self._data["t"])
            else:
                with input_errors():
                    self._t = rundir.snapshot_time(self.path)
        return self._t

    @property
    def data(self) -> dict:
        """Every array of the NPZ file, by name (``t``, ``step``, ``position``, ``velocity``,
        ``density``, ``pressure``, ``kind``, ``dx``, ``dim``)."""
        if self._data is None:
            with input_errors():
                self._data = rundir.load_snapshot(self.path)
        return self._data

    @property
    def position(self) -> np.ndarray:
        """Particle positions, shape (dim, N) [m] (2D: rows x and z)."""
        return self.data["position"]

    @property
    def velocity(self) -> np.ndarray:
        """Particle velocities, shape (dim, N) [m/s]."""
        return self.data["velocity"]

    @property
    def density(self) -> np.ndarray:
        """Particle densities [kg/m³]."""
        return self.data["density"]

    @property
    def pressure(self) -> np.ndarray:
        """Particle pressures [Pa]."""
        return self.data["pressure"]

    @property
    def kind(self) -> np.ndarray:
        """Particle kinds: 0 fluid, 1 tank wall, 2 obstacle wall."""
        return self.data["kind"]

    @property
    def fluid(self) -> np.ndarray:
        """Boolean mask of the fluid particles (``kind == 0``)."""
        return self.kind == 0


def _results_of(metrics: dict | None) -> dict | None:
    """metrics.json without ``run_dir`` (where the run was, not what it computed)."""
    return None if metrics is None else {k: v for k, v in metrics.items() if k != "run_dir"}


def _same_frame(a: pd.DataFrame | None, b: pd.DataFrame | None) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return a.equals(b)


def _same_snapshot(a: Snapshot, b: Snapshot) -> bool:
    da, db = a.data, b.data
    return set(da) == set(db) and all(np.array_equal(da[k], db[k]) for k in da)


@dataclass(eq=False)
class Run:
    """One run directory, loaded and verified (:func:`load_run`; :func:`run` returns one too).

    ``config`` (config.json: every resolved field, SI units), ``meta`` (meta.json:
    provenance, cost, status), ``metrics`` (metrics.json, or None before the comparison),
    ``timeseries`` (timeseries.csv) and ``probes`` (probes.csv, None without probes) are
    read when the run is loaded; ``timeseries`` and ``probes`` are DataFrames whose column
    names carry the units, as in the CSV files. ``snapshots`` are :class:`Snapshot` objects,
    each read on first use. ``info`` is run.json for a run of the sweep cache, else empty.

    Two runs are equal when they hold the same results: the same configuration, time series,
    probes, metrics (but for ``run_dir``, the folder they were computed in) and snapshot
    arrays; ``meta`` (wall time, machine, commit) and ``info``
    (labels, experiments) are provenance and are not compared."""

    path: Path
    config: dict
    meta: dict
    metrics: dict | None
    timeseries: pd.DataFrame
    probes: pd.DataFrame | None
    snapshots: list
    info: dict

    def __repr__(self) -> str:
        return (f"Run({self.label!r}, status={self.status!r}, {len(self.timeseries)} samples, "
                f"{len(self.snapshots)} snapshots, path={str(self.path)!r})")

    def __eq__(self, other) -> bool:
        if not isinstance(other, Run):
            return NotImplemented
        return (self.config == other.config
                and _results_of(self.metrics) == _results_of(other.metrics)
                and _same_frame(self.timeseries, other.timeseries)
                and _same_frame(self.probes, other.probes)
                and len(self.snapshots) == len(other.snapshots)
                and all(_same_snapshot(a, b) for a, b in zip(self.snapshots, other.snapshots, strict=True)))

    __hash__ = None  # type: ignore[assignment]  # mutable, compared by content

    @property
    def case(self) -> str:
        """The case preset the run was resolved from."""
        return str(self.config.get("case", "?"))

    @property
    def dx(self) -> float:
        """Particle spacing [m]."""
        return float(self.config["dx"])

    @property
    def key(self) -> str | None:
        """The cache key of a run of the sweep cache (run.json), else None."""
        return self.info.get("key")

    @property
    def label(self) -> str:
        """run.json's label in the cache; else the case and dx (``dry-bed-1 dx=0.02``)."""
        label = self.info.get("label")
        return str(label) if label else f"{self.case} dx={self.dx:g}"

    @property
    def status(self) -> str:
        """``"completed"`` or ``"failed"`` (meta.json, verified when the run was loaded; a
        failed run's ``reason`` says why)."""
        return str(self.meta.get("status") or self.info.get("status"))

    @property
    def completed(self) -> bool:
        """True when the run reached t_end."""
        return self.status == "completed"

    @property
    def reason(self) -> str | None:
        """Why a failed run stopped (None for a completed run)."""
        return self.meta.get("reason") or self.info.get("reason")

    @property
    def summary(self) -> dict:
        """metrics.json's ``summary``: the headline errors (``front_rms_Z``,
        ``front_rms_Z_shifted``, ``height_rms_H``, ...); empty before the comparison."""
        return dict((self.metrics or {}).get("summary") or {})


def from_verified(v: VerifiedRun) -> Run:
    """The :class:`Run` of a run directory :func:`~sphval.io.verify.verify_run` read."""
    return Run(path=v.path, config=v.config, meta=v.meta, metrics=v.metrics,
               timeseries=v.timeseries, probes=v.probes,
               snapshots=[Snapshot(p) for p in v.snapshots], info=v.info)


def load_run(path, *, key: str | None = None) -> Run:
    """Load the run directory ``path`` (written by :func:`run`, ``sphval run`` or a sweep),
    after verifying every file (``docs/guarantees.md``, section 3): config.json against the
    configuration's schema, meta.json's status, the CSV files numeric, metrics.json and the
    snapshots what they claim, and, for a run of the sweep cache, its completion marker
    (``key``: the key it must name). Raises :class:`SphvalError` naming the file and the
    reason for a missing, incomplete, corrupt or unverifiable run."""
    with input_errors():
        return from_verified(verify_run(Path(path), key))


def _check_out(out: Path, shown: str, replace: bool) -> None:
    """``sphval run --out``'s checks: a folder that is new, empty, or (with ``replace``)
    holds a sphval run, and whose parent is writable."""
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {shown} exists and is not a directory")
    if out.is_dir() and any(out.iterdir()):
        if not replace:
            raise UsageError(f"--out {shown} is not empty; give --replace to replace the "
                             "run in it, or choose a new folder")
        if not is_run_dir(out):
            raise UsageError(f"--out {shown} holds files that are not a sphval run; "
                             "refusing to replace it")
    prepare_dir(out.parent, "--out", create=False)  # writable: fail before simulating


def run(case: str, /, *, dx: float | None = None, out=None, scheme: str | None = None,
        replace: bool = False, backend: str | None = None, threads: int | None = None,
        max_particles: int | None = None, progress: bool | None = False,
        compare: bool = True, resume: bool = False, checkpoint_s: float | None = None,
        **settings: Any) -> Run:
    """Simulate the case preset ``case`` into the folder ``out`` and return the loaded run.

    ``dx`` [m] and ``settings`` (any configuration field: ``t_end=0.3``, ``cs=0.12``,
    ``kernel="gaussian"``; see ``sphval list``; ``case=`` only repeats ``case``) override
    the preset, after the named
    ``scheme`` (``"default"`` or ``"paper"``), as ``sphval run CASE --dx DX --set KEY=VALUE
    --scheme NAME`` does. ``out``: a new or empty folder, or one holding an earlier run
    with ``replace=True``; None makes a new temporary folder (``Run.path`` says where).
    ``backend`` (``"numba"`` or ``"numpy"``) and ``threads`` say how it runs (not what it
    computes); ``max_particles`` refuses larger runs before anything is allocated.
    ``compare=True`` writes metrics.json of a completed run, as ``sphval run`` does; a
    comparison that cannot be made is reported as a warning and leaves ``metrics`` None.

    A run that stops early (a blow-up, the sanity gate) is returned with
    ``status == "failed"`` and its ``reason``, and is not compared. With ``replace=True``
    the earlier run is swapped out only for a new run that completed: a new run that fails
    raises :class:`FailedRunError`, keeps the earlier run byte for byte and keeps nothing
    of the failed one. Bad input raises :class:`SphvalError` before anything is written.

    A run into ``out`` checkpoints every ``checkpoint_s`` seconds of wall time (default
    ``SPHVAL_CHECKPOINT_S``, else 300; 0: never) into ``out``'s hidden sibling
    ``.NAME.checkpoint/``; ``resume=True`` (``sphval run ... --resume``) continues the
    interrupted run of ``out`` from it, given the same case and settings, to the result an
    uninterrupted run gives (:mod:`sphval.io.resume`)."""
    check_flag("replace", replace)
    check_flag("resume", resume)
    check_flag("compare", compare)
    check_flag("progress", progress, none_ok=True)
    limit = check_max_particles(max_particles)
    overrides = dict(settings)
    if dx is not None:
        overrides["dx"] = dx
    made = None  # the temporary folder made here for out=None, removed if the run fails
    try:
        with input_errors():
            cfg = resolve(case, overrides, scheme=scheme)
            check_particle_limit(cfg, particle_limit(limit))  # before anything is allocated
            check_execution(backend, threads)
            execution = Execution.from_env(backend, threads)
            interval = checkpoint_interval(checkpoint_s)
            checkpoint = None
            if out is None:
                if resume:
                    raise UsageError("--resume (resume=True) needs --out (out): the folder of "
                                     "the interrupted run")
                target = made = Path(tempfile.mkdtemp(prefix=f"sphval-{cfg.case}-"))
            else:
                target = Path(out).absolute()
                _check_out(target, str(out), replace)
                checkpoint = RunCheckpoint(checkpoint_dir(target), cfg, execution,
                                           resume=resume, interval_s=interval,
                                           extra=checkpoint_identity(), what=f"--out {out}")
            try:
                run_to_directory(cfg, target, progress=progress, replace=replace,
                                 execution=execution, checkpoint=checkpoint)
            except ReplaceFailedError as exc:
                raise FailedRunError(first_line(exc), target, exc.meta.get("reason")) from None
    except BaseException:
        if made is not None:
            safe_rmtree(made, made.parent)  # our own temporary folder: nothing left
        raise
    if compare and rundir.read_meta(target).get("status") == "completed":
        try:
            with collect_warnings() as caught:
                compare_run(target)
        except INPUT_ERRORS as exc:
            warnings.warn(f"compare: {first_line(exc)}", stacklevel=2)
        else:
            if caught:
                warnings.warn(f"compare: {warnings_note(caught)}", RuntimeWarning, stacklevel=2)
    return load_run(target)


def failed_message(path, reason: str | None) -> str:
    """What :func:`compare` says of a failed run (the command line's line, after
    ``sphval compare:``)."""
    return (f"{path}: the run failed ({reason or 'meta.json status failed'}); its numbers are "
            "not results and it was not compared (give --show-failed, show_failed=True, to "
            "see them)")


def compare(run, reference: str | None = None, *, show_failed: bool = False) -> dict:
    """Compare a run (a :class:`Run` or its folder) with the reference data and write its
    metrics.json, as ``sphval compare RUN_DIR [--reference NAME]`` does; returns the metrics.

    The run is verified first (:func:`load_run`'s checks; a run of the sweep cache against
    its marker, which then vouches for the new metrics.json). ``reference=None``: every
    reference that applies to the run's case; a name: that series only. A failed run
    (status ``"failed"``) raises :class:`FailedRunError` saying why, unless
    ``show_failed=True`` asks for what it has anyway: its metrics then carry
    ``status == "failed"`` and its ``reason``, and the table (``sphval compare
    --show-failed``) is headed by the failure. A :class:`Run` passed in gets the new
    ``metrics``. Raises :class:`SphvalError` for a bad run or reference."""
    check_flag("show_failed", show_failed)
    path = run.path if isinstance(run, Run) else Path(run)
    with input_errors():
        v = verify_run(path)
        if v.status != "completed" and not show_failed:
            raise FailedRunError(failed_message(path, v.reason), path, v.reason)
        try:
            metrics = compare_run(path, reference)
        except FileNotFoundError as exc:
            raise RunDirError(first_line(exc)) from None
    if isinstance(run, Run):
        run.metrics = metrics
    return metrics


__all__ = ["Snapshot", "Run", "load_run", "run", "compare", "from_verified", "failed_message",
           "SphvalError", "FailedRunError"]

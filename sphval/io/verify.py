"""Verification on read: the one check every reader of a run directory goes through.

:func:`verify_run` reads a run directory (``docs/run-format.md``) and checks that every file
is what it claims to be before any of it is shown: ``sphval.load_run``, ``sphval compare``
(and ``sphval.compare``), ``sphval.Results`` and the report's reader call it. It checks

* ``config.json`` against the configuration schema (:class:`~sphval.solver.config.SimConfig`):
  every key known, every value of its field's type, finite and in its field's range, the
  model names known to their registries, and the case the one ``meta.json`` recorded;
* ``meta.json``: present, with a ``status`` among :data:`STATUSES`, a failed sanity gate
  only in a failed run, and numbers where it records numbers;
* ``timeseries.csv`` and ``probes.csv``: numeric in every column (``dt_limit`` names the
  limit), times finite and non-decreasing;
* ``metrics.json`` (when present): a JSON object written by the analysis stage for this run
  (its case, its dx, its status), not "not compared yet" when it is garbage;
* every ``snapshots/snapshot_NNNN.npz``: a NumPy archive holding the snapshot's arrays with
  consistent shapes, the run's dimension and spacing (read from the array headers; the
  arrays themselves are read on first use, :func:`sphval.io.rundir.load_snapshot`);
* a run of the sweep cache (it holds ``run.json`` or ``COMPLETE``): its completion marker
  must be there and vouch for every file (:func:`sphval.io.rundir.verify_marker`), and the
  marker, ``run.json`` and ``meta.json`` must agree on the key and the status.

A failure is a :class:`~sphval.io.rundir.RunDirError` naming the file and the reason (one
line; exit status 2 on the command line). Nothing here writes.
"""

from __future__ import annotations

import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..solver.cases import CASES
from ..solver.config import FIELDS, SimConfig, check_fields, check_finite
from ..solver.errors import ConfigError
from ..solver.fronts import FRONT_ESTIMATORS
from ..solver.limits import check_derived
from ..solver.models import REGISTRIES
from ..solver.setup import _legacy as legacy_config
from . import rundir
from .rundir import RunDirError

__all__ = ["STATUSES", "VerifiedRun", "verify_run", "verify_config", "verify_meta",
           "verify_metrics", "verify_snapshot", "is_cache_run", "crashed_before_files",
           "TEXT_COLUMNS", "HEADLINE_METRICS"]

STATUSES = (rundir.COMPLETED, rundir.FAILED)  # what meta.json's status may say
REQUIRED_CONFIG = ("case", "dx")  # a run without these cannot be interpreted at all
TEXT_COLUMNS = ("dt_limit",)  # timeseries.csv columns that hold names, not numbers
META_INTEGERS = ("n_fluid", "n_wall", "n_steps", "n_pair_builds", "max_escaped")
META_NUMBERS = ("t_reached_s", "wall_time_s", "cpu_time_s", "particle_steps_per_s")
# the headline errors of metrics.json's summary (numbers or null; index.csv's metric columns)
HEADLINE_METRICS = ("front_rms_Z", "front_max_abs_Z", "arrival_rms_T", "best_shift_T",
                    "best_shift_s", "front_rms_Z_shifted", "height_rms_H")
SNAPSHOT_ARRAYS = ("t", "position", "velocity", "density", "pressure", "kind", "dx", "dim")


@dataclass
class VerifiedRun:
    """A run directory that passed :func:`verify_run`: what it holds, read once."""

    path: Path
    config: dict
    meta: dict
    timeseries: pd.DataFrame
    probes: pd.DataFrame | None
    metrics: dict | None
    snapshots: list[Path]
    info: dict = field(default_factory=dict)  # run.json (cache runs), else empty
    cached: bool = False  # a run of the sweep cache, vouched for by its marker

    @property
    def status(self) -> str:
        """``"completed"`` or ``"failed"`` (meta.json)."""
        return str(self.meta["status"])

    @property
    def reason(self) -> str | None:
        """Why a failed run stopped (meta.json, else run.json)."""
        return self.meta.get("reason") or self.info.get("reason")


# ----------------------------------------------------------------------------- config
def _type_error(where, key, value, kind) -> RunDirError:
    return RunDirError(f"{where}: key {key!r} is not {kind}: {value!r}")


def _typed(where, key: str, value: Any) -> Any:
    """``value`` of config.json's ``key`` as its field's type, refusing any other type (a
    stored configuration is data written by sphval, not text typed by a user: ``"0.02"``
    for dx is refused, where ``--set dx=0.02`` is parsed)."""
    default = FIELDS[key].default
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise _type_error(where, key, value, "a name")
        return value
    if isinstance(default, bool):  # no such field today; kept strict should one appear
        if not isinstance(value, bool):
            raise _type_error(where, key, value, "true or false")
        return value
    if isinstance(default, int):
        if not number or (isinstance(value, float) and not value.is_integer()):
            raise _type_error(where, key, value, "an integer")
        return int(value)
    if isinstance(default, float):
        if not number:
            raise _type_error(where, key, value, "a number")
        if not math.isfinite(float(value)):
            raise RunDirError(f"{where}: key {key!r} is not finite: {value!r}")
        return float(value)
    if isinstance(default, tuple):
        if not isinstance(value, list) or any(
                isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                for v in value):
            raise _type_error(where, key, value, "a list of finite numbers")
        return tuple(float(v) for v in value)
    raise _type_error(where, key, value, type(default).__name__)  # pragma: no cover


def verify_config(cfg: dict, where) -> SimConfig:
    """config.json's content against the schema; the configuration it describes (fields it
    does not hold take their defaults: a run written before a field existed still reads).
    :class:`RunDirError` naming ``where`` and the first bad key."""
    cfg = legacy_config(dict(cfg))
    for key in REQUIRED_CONFIG:
        if key not in cfg:
            raise RunDirError(f"{where}: missing key {key!r}")
    unknown = [k for k in cfg if k not in FIELDS]
    if unknown:
        raise RunDirError(f"{where}: unknown key {unknown[0]!r} (not a configuration field)")
    values = {k: _typed(where, k, v) for k, v in cfg.items()}
    if values["case"] not in CASES:
        raise RunDirError(f"{where}: unknown case {values['case']!r}; known: {', '.join(CASES)}")
    config = SimConfig(**values)
    for selector, (_, registry) in REGISTRIES.items():  # names first: ranges may use them
        if getattr(config, selector) not in registry:
            raise RunDirError(f"{where}: {selector}={getattr(config, selector)!r} is not known; "
                              f"allowed: {', '.join(registry)}")
    if config.front_estimator not in FRONT_ESTIMATORS:
        raise RunDirError(f"{where}: front_estimator={config.front_estimator!r} is not known; "
                          f"allowed: {', '.join(FRONT_ESTIMATORS)}")
    try:
        check_finite(config)
        check_fields(config)
        check_derived(config)
    except ConfigError as exc:
        raise RunDirError(f"{where}: {exc}") from None
    return config


# ----------------------------------------------------------------------------- meta
def verify_meta(meta: dict, where, case: str | None = None) -> dict:
    """meta.json's content: a known status, a reason that is text, the numbers it records
    numbers, the sanity gate's verdict consistent with the status, and (when given) the
    ``case`` of config.json. Returns ``meta``."""
    status = meta.get("status")
    if status not in STATUSES:
        raise RunDirError(f"{where}: status {status!r} is not one of {', '.join(STATUSES)}")
    reason = meta.get("reason")
    if reason is not None and not isinstance(reason, str):
        raise RunDirError(f"{where}: reason is not text: {reason!r}")
    for key in META_INTEGERS + META_NUMBERS:
        v = meta.get(key)
        if v is None:
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise RunDirError(f"{where}: {key} is not a number: {v!r}")
        if key in META_INTEGERS and (v < 0 or float(v) != int(v)):
            raise RunDirError(f"{where}: {key} is not a count: {v!r}")
    sanity = meta.get("sanity")
    if sanity is not None and not isinstance(sanity, dict):
        raise RunDirError(f"{where}: sanity is not an object: {sanity!r}")
    if status == rundir.COMPLETED and sanity and sanity.get("passed") is False:
        raise RunDirError(f"{where}: status 'completed' but the sanity gate failed "
                          f"({sanity.get('failure')})")
    if case is not None and "case" in meta and meta["case"] != case:
        raise RunDirError(f"{where}: the run was of case {meta['case']!r}, config.json says "
                          f"{case!r}")
    return meta


# ----------------------------------------------------------------------------- CSV files
def _verify_times(frame: pd.DataFrame, where) -> None:
    t = frame[rundir.T_COLUMN].to_numpy(dtype=float)
    if not np.isfinite(t).all():
        raise RunDirError(f"{where}: {rundir.T_COLUMN} holds a missing or infinite time")
    if t.size > 1 and (np.diff(t) < 0).any():
        raise RunDirError(f"{where}: {rundir.T_COLUMN} goes backwards")


def _read_timeseries(path: Path) -> pd.DataFrame:
    ts = rundir.read_timeseries(path)
    ts = rundir.numeric_columns(ts, path / rundir.TIMESERIES, text=TEXT_COLUMNS)
    _verify_times(ts, path / rundir.TIMESERIES)
    return ts


def _read_probes(path: Path) -> pd.DataFrame | None:
    p = path / rundir.PROBES
    if not p.exists():
        return None
    frame = rundir.read_numeric_csv(p)
    if rundir.T_COLUMN not in frame.columns:
        raise RunDirError(f"{p}: no {rundir.T_COLUMN!r} column")
    _verify_times(frame, p)
    return frame


# ----------------------------------------------------------------------------- metrics
def verify_metrics(metrics: dict, where, config: SimConfig, status: str) -> dict:
    """metrics.json's content: written by the analysis stage (``analysis_version``, a
    ``summary`` of numbers) for this run (its case, dx and status). Returns ``metrics``."""
    if not isinstance(metrics.get("analysis_version"), str):
        raise RunDirError(f"{where}: not a sphval metrics file (no analysis_version)")
    summary = metrics.get("summary")
    if not isinstance(summary, dict):
        raise RunDirError(f"{where}: not a sphval metrics file (no summary)")
    for k, v in summary.items():
        scalar = v is None or isinstance(v, (str, bool)) or (
            isinstance(v, (int, float)) and math.isfinite(v))
        number = v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))
        if not scalar or (k in HEADLINE_METRICS and not number):
            raise RunDirError(f"{where}: summary value {k!r} is not a number: {v!r}")
    if metrics.get("case") != config.case:
        raise RunDirError(f"{where}: computed for case {metrics.get('case')!r}, not this "
                          f"run's {config.case!r}")
    if metrics.get("dx_m") != config.dx:
        raise RunDirError(f"{where}: computed for dx={metrics.get('dx_m')!r}, not this run's "
                          f"dx={config.dx!r}")
    if "status" in metrics and metrics["status"] != status:
        raise RunDirError(f"{where}: computed for a {metrics['status']!r} run, meta.json says "
                          f"{status!r}")
    return metrics


# ----------------------------------------------------------------------------- snapshots
def _header(archive: zipfile.ZipFile, name: str):
    """(shape, dtype) of the array ``name`` of an NPZ archive, from its header only."""
    with archive.open(f"{name}.npy") as fh:
        version = np.lib.format.read_magic(fh)
        read = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                else np.lib.format.read_array_header_2_0)
        shape, _, dtype = read(fh)
    return shape, dtype


def _scalar(archive: zipfile.ZipFile, name: str) -> float:
    with archive.open(f"{name}.npy") as fh:
        value = np.lib.format.read_array(fh, allow_pickle=False)
    if value.shape != () or value.dtype.kind not in "biuf":
        raise ValueError(f"{name} is not a number")
    return float(value)


def verify_snapshot(path, dim: int, dx: float) -> None:
    """One ``snapshot_NNNN.npz``: a NumPy archive with :data:`SNAPSHOT_ARRAYS`, numeric,
    ``position`` and ``velocity`` (dim, N), ``density``, ``pressure`` and ``kind`` (N,), and
    the run's ``dim`` and ``dx``. Reads the headers and the scalars, not the particle arrays."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as archive:
            names = {n[:-4] for n in archive.namelist() if n.endswith(".npy")}
            missing = [a for a in SNAPSHOT_ARRAYS if a not in names]
            if missing:
                raise ValueError(f"no {missing[0]!r} array")
            heads = {a: _header(archive, a) for a in ("position", "velocity", "density",
                                                       "pressure", "kind")}
            for a, (_, dtype) in heads.items():
                if dtype.kind not in "biuf":
                    raise ValueError(f"{a} is not numeric ({dtype})")
            pos = heads["position"][0]
            if len(pos) != 2 or pos[0] != dim:
                raise ValueError(f"position has shape {pos}, expected ({dim}, N)")
            n = pos[1]
            if heads["velocity"][0] != pos:
                raise ValueError(f"velocity has shape {heads['velocity'][0]}, position {pos}")
            for a in ("density", "pressure", "kind"):
                if heads[a][0] != (n,):
                    raise ValueError(f"{a} has shape {heads[a][0]}, expected ({n},)")
            t, sdim, sdx = _scalar(archive, "t"), _scalar(archive, "dim"), _scalar(archive, "dx")
    except FileNotFoundError:
        raise RunDirError(f"{path}: missing") from None
    except (zipfile.BadZipFile, OSError, ValueError, EOFError, KeyError) as exc:
        raise RunDirError(f"{path}: not a sphval snapshot ({rundir.first_line(exc)})") from None
    if not math.isfinite(t):
        raise RunDirError(f"{path}: time {t!r} is not finite")
    if sdim != dim or sdx != dx:
        raise RunDirError(f"{path}: a snapshot of a run with dim={sdim:g}, dx={sdx:g}, not this "
                          f"run's dim={dim}, dx={dx:g}")


# ----------------------------------------------------------------------------- the run
def is_cache_run(path) -> bool:
    """True for a run directory of the sweep cache (it holds run.json or a marker)."""
    path = Path(path)
    return (path / rundir.RUN_INFO).exists() or (path / rundir.MARKER).exists()


def crashed_before_files(path) -> bool:
    """True for a cache run recorded as failed because the run raised before it wrote any
    run file: its marker verifies, says failed, and the folder holds error.txt and no
    config.json (``sphval.Results.table`` lists it; it cannot be loaded as a run)."""
    path = Path(path)
    return (rundir.marker_status(path) == rundir.FAILED and (path / rundir.ERROR).is_file()
            and not (path / rundir.CONFIG).exists())


def _verify_marker(path: Path, key: str | None) -> tuple[str, dict]:
    """The marker's status and run.json, after checking the marker vouches for every file
    and that run.json names the same key and status."""
    if not (path / rundir.MARKER).exists():
        raise RunDirError(f"{path}: no {rundir.MARKER} marker: a run of the sweep cache that "
                          "never finished (not completed; the next sweep runs it)")
    status = rundir.verify_marker(path, key)
    marker_key = rundir.marker_key(path)
    info = rundir.read_json(path / rundir.RUN_INFO) if (path / rundir.RUN_INFO).exists() else {}
    where = path / rundir.RUN_INFO
    if info.get("key") is not None and info.get("key") != marker_key:
        raise RunDirError(f"{where}: key {info.get('key')!r}, the marker says {marker_key!r}")
    if info.get("status") is not None and info.get("status") != status:
        raise RunDirError(f"{where}: status {info.get('status')!r}, the marker says {status!r}")
    return status, info


def verify_run(path, key: str | None = None) -> VerifiedRun:
    """Read and verify the run directory ``path`` (the checks of this module's docstring);
    ``key``: the cache key the run must have (its marker's), when the caller knows it.
    Raises :class:`RunDirError` naming the first file that is not what it claims."""
    path = Path(path)
    if not path.is_dir():
        raise RunDirError(f"run directory not found: {path}")
    cached = is_cache_run(path)
    info: dict = {}
    marker = None
    if cached:
        marker, info = _verify_marker(path, key)
        if crashed_before_files(path):
            why = info.get("reason") or "see error.txt"
            raise RunDirError(f"{path}: the run failed before it wrote its files ({why})")
    raw = rundir.read_config(path)
    config = verify_config(raw, path / rundir.CONFIG)
    meta = verify_meta(rundir.read_meta(path, required=True), path / rundir.META, config.case)
    if marker is not None and meta["status"] != marker:
        raise RunDirError(f"{path / rundir.META}: status {meta['status']!r}, the marker says "
                          f"{marker!r}")
    ts = _read_timeseries(path)
    probes = _read_probes(path)
    metrics = None
    if (path / rundir.METRICS).exists():
        metrics = verify_metrics(rundir.read_json(path / rundir.METRICS), path / rundir.METRICS,
                                 config, meta["status"])
    snaps = rundir.snapshot_paths(path)
    for p in snaps:
        verify_snapshot(p, config.dim, config.dx)
    return VerifiedRun(path=path, config=raw, meta=meta, timeseries=ts, probes=probes,
                       metrics=metrics, snapshots=snaps, info=info, cached=cached)

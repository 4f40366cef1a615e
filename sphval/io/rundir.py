"""The run directory: one definition of its files, columns and how they are read.

Every reader of a run (``sphval compare``, the result cache, the report, ``sphval check``)
goes through this module; ``docs/run-format.md`` describes the same layout for people.
A run directory holds::

    config.json       the fully resolved configuration (SimConfig.to_dict())
    meta.json         provenance and cost (versions, machine, steps, status, reason)
    timeseries.csv    diagnostics sampled every sample_interval (columns below)
    snapshots/        snapshot_NNNN.npz (and .vtu + snapshots.pvd in 3D)
    metrics.json      written by the analysis stage (sphval compare / analyse)
    run.json          in the cache only: key, label, experiments, swept parameters
    COMPLETE          in the cache only: the completion marker, written last

Readers come in two strengths: ``read_*`` raise :class:`RunDirError` with a one-line reason
(for ``compare``, which must refuse a bad run), and ``load_json`` returns None for a missing or
unreadable file (for scans that report the problem and go on).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = [
    "CONFIG", "META", "TIMESERIES", "METRICS", "RUN_INFO", "MARKER", "SNAPSHOTS",
    "ERROR", "COMPARE_ERROR", "T_COLUMN", "FRONT_COLUMN", "HEIGHT_COLUMN", "SPEED_COLUMN",
    "FORCE_COLUMN", "PROBE_U_COLUMN", "COMPLETED", "FAILED", "RunDirError",
    "front_column", "front_columns", "load_json", "read_json", "read_config", "read_meta",
    "read_timeseries", "marker_status", "snapshot_paths", "load_snapshot", "require_float",
]

# ----------------------------------------------------------------------------- file names
CONFIG = "config.json"
META = "meta.json"
TIMESERIES = "timeseries.csv"
METRICS = "metrics.json"
RUN_INFO = "run.json"
MARKER = "COMPLETE"
SNAPSHOTS = "snapshots"
ERROR = "error.txt"  # traceback of a run that raised
COMPARE_ERROR = "compare_error.txt"  # the analysis stage failed on a stored run

# marker contents
COMPLETED = "completed"
FAILED = "failed"

# ----------------------------------------------------------------------------- columns
T_COLUMN = "t_s"
FRONT_COLUMN = "x_front_m"  # the default estimator's front
HEIGHT_COLUMN = "column_height_m"
SPEED_COLUMN = "max_speed_m_per_s"
FORCE_COLUMN = "obstacle_force_x_N"
PROBE_U_COLUMN = "probe_u_m_per_s"
_FRONT_RE = re.compile(r"^x_front_(?P<name>.+)_m$")


def front_column(estimator: str) -> str:
    """The time-series column of one front estimator: ``x_front_<name>_m``."""
    return f"x_front_{estimator}_m"


def front_columns(ts: pd.DataFrame) -> dict[str, str]:
    """Estimator name -> column, from the ``x_front_<name>_m`` columns."""
    out = {}
    for col in ts.columns:
        m = _FRONT_RE.match(str(col))
        if m:
            out[m.group("name")] = col
    return out


# ----------------------------------------------------------------------------- reading
class RunDirError(ValueError):
    """The run directory is missing, incomplete or unreadable (the message says which)."""


def load_json(path) -> dict | None:
    """A JSON object from ``path``, or None when it is missing, unreadable or not an object."""
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, json.JSONDecodeError, UnicodeDecodeError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def read_json(path) -> dict:
    """A JSON object from ``path``; :class:`RunDirError` when missing or malformed."""
    path = Path(path)
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except FileNotFoundError:
        raise RunDirError(f"{path.parent}: missing {path.name}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise RunDirError(f"{path}: unreadable ({exc})") from None
    except json.JSONDecodeError as exc:
        raise RunDirError(f"{path}: invalid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise RunDirError(f"{path}: expected a JSON object")
    return data


def _require_dir(run_dir) -> Path:
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise RunDirError(f"run directory not found: {run_dir}")
    return run_dir


def read_config(run_dir) -> dict:
    return read_json(_require_dir(run_dir) / CONFIG)


def read_meta(run_dir, required: bool = False) -> dict:
    """meta.json; an empty dict when it is absent and not ``required``."""
    path = _require_dir(run_dir) / META
    if not required and not path.exists():
        return {}
    return read_json(path)


def read_timeseries(run_dir) -> pd.DataFrame:
    """timeseries.csv with at least one row and a ``t_s`` column."""
    path = _require_dir(run_dir) / TIMESERIES
    if not path.is_file():
        raise RunDirError(f"{run_dir}: missing {TIMESERIES}")
    try:
        ts = pd.read_csv(path)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise RunDirError(f"{path}: unreadable CSV ({str(exc).splitlines()[0]})") from None
    if T_COLUMN not in ts.columns:
        raise RunDirError(f"{path}: no {T_COLUMN!r} column")
    if ts.empty:
        raise RunDirError(f"{path}: no samples")
    return ts


def require_float(cfg: dict, key: str, where) -> float:
    """``cfg[key]`` as a finite float; :class:`RunDirError` naming the key otherwise."""
    if key not in cfg:
        raise RunDirError(f"{where}: missing key {key!r}")
    value = cfg[key]
    if isinstance(value, bool):
        raise RunDirError(f"{where}: key {key!r} is not a number: {value!r}")
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise RunDirError(f"{where}: key {key!r} is not a number: {cfg[key]!r}") from None
    if not math.isfinite(value):
        raise RunDirError(f"{where}: key {key!r} is not finite")
    return value


def marker_status(run_dir) -> str | None:
    """'completed' or 'failed' from the completion marker; None without a readable marker."""
    try:
        text = (Path(run_dir) / MARKER).read_text(encoding="utf-8").strip()
    except (OSError, UnicodeDecodeError):
        return None
    return FAILED if text == FAILED else COMPLETED


def snapshot_paths(run_dir) -> list[Path]:
    d = Path(run_dir) / SNAPSHOTS
    return sorted(d.glob("snapshot_*.npz")) if d.is_dir() else []


def load_snapshot(path) -> dict:
    """One NPZ snapshot as a dict of arrays (``t``, ``position`` (dim, N), ``velocity``,
    ``density``, ``pressure``, ``kind``, ``dx``, ``dim``)."""
    with np.load(path) as data:
        return {k: data[k] for k in data.files}

"""The run directory: one definition of its files, columns and how they are read.

Every reader of a run (``sphval compare``, the result cache, the report, ``sphval check``)
goes through this module; ``docs/run-format.md`` describes the same layout for people.
A run directory holds::

    config.json       the fully resolved configuration (SimConfig.to_dict())
    meta.json         provenance and cost (versions, machine, steps, status, reason)
    timeseries.csv    diagnostics sampled every sample_interval (columns below)
    probes.csv        pressure probes and level gauges at probe_rate (only when declared)
    snapshots/        snapshot_NNNN.npz, the same as snapshot_NNNN.vtu, and snapshots.pvd
    metrics.json      written by the analysis stage (sphval compare / analyse)
    run.json          in the cache only: key, label, experiments, swept parameters
    COMPLETE          the completion marker, written last: the key, the status and the
                      size and sha256 of every other file (verify_marker)

Readers come in two strengths: ``read_*`` raise :class:`RunDirError` with a one-line reason
(for ``compare``, which must refuse a bad run), and ``load_json`` returns None for a missing or
unreadable file (for scans that report the problem and go on). Checking a whole run before it
is shown (the configuration against its schema, the status, every file parsing as what it
claims, the marker) is :func:`sphval.io.verify.verify_run`, built on these readers.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd

from .atomic import write_text_atomic

__all__ = [
    "CONFIG", "META", "TIMESERIES", "PROBES", "METRICS", "RUN_INFO", "MARKER", "SNAPSHOTS",
    "ERROR", "COMPARE_ERROR", "T_COLUMN", "FRONT_COLUMN", "HEIGHT_COLUMN", "SPEED_COLUMN",
    "FORCE_COLUMN", "PROBE_U_COLUMN", "COMPLETED", "FAILED", "RunDirError",
    "front_column", "front_columns", "load_json", "read_json", "read_config", "read_meta",
    "read_timeseries", "read_numeric_csv", "numeric_columns", "first_line", "marker_status",
    "marker_status_reason",
    "write_marker", "verify_marker", "marker_key", "update_marker", "CorruptRunError", "CORRUPT",
    "snapshot_paths", "load_snapshot", "snapshot_time", "require_float",
]

# ----------------------------------------------------------------------------- file names
CONFIG = "config.json"
META = "meta.json"
TIMESERIES = "timeseries.csv"
PROBES = "probes.csv"  # pressure probes and level gauges at probe_rate (when declared)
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
        raise RunDirError(f"{path}: unreadable CSV ({first_line(exc)})") from None
    if T_COLUMN not in ts.columns:
        raise RunDirError(f"{path}: no {T_COLUMN!r} column")
    if ts.empty:
        raise RunDirError(f"{path}: no samples")
    return ts


def first_line(exc: BaseException) -> str:
    """The first line of an exception's message (its type's name when it has none)."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def numeric_columns(frame: pd.DataFrame, path, text=()) -> pd.DataFrame:
    """``frame`` (read from ``path``) with every column but ``text`` numeric (empty fields
    are NaN); a :class:`RunDirError` naming the file, the column and the row of the first
    value that is not a number."""
    for col in frame.columns:
        if col in text or frame[col].dtype.kind in "biuf":
            continue
        values = pd.to_numeric(frame[col], errors="coerce")
        bad = values.isna() & frame[col].notna()
        if bad.any():
            row = int(bad.to_numpy().argmax())
            raise RunDirError(f"{path}: column {col!r}, row {row + 2}: "
                              f"{frame[col].iloc[row]!r} is not a number")
        frame[col] = values
    return frame


def read_numeric_csv(path) -> pd.DataFrame:
    """A CSV whose every column is numeric (empty fields are NaN), e.g. probes.csv; a
    :class:`RunDirError` naming the file, the column and the row of the first value that is
    not a number, or why the file cannot be read."""
    path = Path(path)
    try:
        frame = pd.read_csv(path)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise RunDirError(f"{path}: unreadable CSV ({first_line(exc)})") from None
    return numeric_columns(frame, path)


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


# ----------------------------------------------------------------------------- the marker
# The completion marker is written last and atomically. It vouches for the run: its key,
# its status, and the size and sha256 of every other file of the directory. A reader that
# finds a file missing, added, or different from what the marker records treats the run as
# corrupt (reported, and redone by the sweep), never as completed.
MARKER_FORMAT = "sphval-complete/1"
CORRUPT = "corrupt"


class CorruptRunError(RunDirError):
    """A run directory's files do not match what its completion marker vouches for."""


_DIGESTS: dict[tuple, str] = {}  # (path, size, mtime_ns) -> sha256, within one process


def _digest(path: Path, size: int, mtime_ns: int) -> str:
    memo = (str(path), size, mtime_ns)
    if memo not in _DIGESTS:
        h = hashlib.sha256()
        with open(path, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
        _DIGESTS[memo] = h.hexdigest()
    return _DIGESTS[memo]


def _run_files(run_dir: Path) -> dict[str, Path]:
    """Every file of a run directory except the marker, by POSIX relative path."""
    return {p.relative_to(run_dir).as_posix(): p for p in sorted(Path(run_dir).rglob("*"))
            if p.is_file() and p.name != MARKER}


def _entry(p: Path) -> dict:
    st = p.stat()
    return {"size": st.st_size, "sha256": _digest(p, st.st_size, st.st_mtime_ns)}


def _write_marker_data(run_dir: Path, data: dict) -> Path:
    return write_text_atomic(Path(run_dir) / MARKER, json.dumps(data, indent=1, sort_keys=True) + "\n")


def write_marker(run_dir, key: str, status: str) -> Path:
    """Write the completion marker (last, atomically): ``key``, ``status`` and the size and
    sha256 of every other file in ``run_dir``."""
    if status not in (COMPLETED, FAILED):
        raise ValueError(f"marker status must be {COMPLETED!r} or {FAILED!r}, got {status!r}")
    files = {rel: _entry(p) for rel, p in _run_files(run_dir).items()}
    return _write_marker_data(Path(run_dir), {"format": MARKER_FORMAT, "key": key,
                                              "status": status, "files": files})


def _read_marker(run_dir: Path) -> dict:
    path = Path(run_dir) / MARKER
    try:
        raw = path.read_bytes()
    except IsADirectoryError:
        raise CorruptRunError(f"{run_dir}: {MARKER} is not a file") from None
    try:
        data = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise CorruptRunError(f"{run_dir}: {MARKER} is not a sphval marker (unreadable)") from None
    if (not isinstance(data, dict) or data.get("format") != MARKER_FORMAT
            or data.get("status") not in (COMPLETED, FAILED)
            or not isinstance(data.get("files"), dict)):
        raise CorruptRunError(f"{run_dir}: {MARKER} is not a sphval marker")
    return data


PENDING = "pending"


def marker_status_reason(run_dir, key: str | None = None) -> tuple[str, str | None]:
    """(status, reason) of a run folder from its marker: 'completed' or 'failed' as
    :func:`verify_marker` finds them (reason None), 'pending' without a marker (or without
    the folder), 'corrupt' with the first mismatch or read error as the reason. Every reader
    of a run's status asks this (:func:`marker_status`, the cache's
    :meth:`~sphval.harness.cache.ResultStore.status`, the paper report)."""
    try:
        return verify_marker(run_dir, key), None
    except (FileNotFoundError, NotADirectoryError):
        return PENDING, None
    except CorruptRunError as exc:
        return CORRUPT, str(exc)
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        return CORRUPT, f"unreadable: {where}{exc.strerror}"


def verify_marker(run_dir, key: str | None = None) -> str:
    """The status the marker records ('completed' or 'failed'), after checking that the
    marker is well-formed, names ``key`` (when given), and that the directory holds exactly
    the files it lists, with their sizes and sha256. Raises :class:`CorruptRunError` naming
    the first mismatch, FileNotFoundError (or NotADirectoryError) without a marker."""
    run_dir = Path(run_dir)
    data = _read_marker(run_dir)
    if key is not None and data.get("key") != key:
        raise CorruptRunError(f"{run_dir}: {MARKER} names key {data.get('key')!r}, not {key!r}")
    listed = data["files"]
    present = _run_files(run_dir)
    for rel in listed:
        if rel not in present:
            raise CorruptRunError(f"{run_dir}: {rel} is missing")
    for rel, p in present.items():
        want = listed.get(rel)
        if not isinstance(want, dict):
            raise CorruptRunError(f"{run_dir}: {rel} is not part of the run")
        got = _entry(p)
        if got["size"] != want.get("size"):
            raise CorruptRunError(f"{run_dir}: {rel} has {got['size']} bytes, the run wrote "
                                  f"{want.get('size')}")
        if got["sha256"] != want.get("sha256"):
            raise CorruptRunError(f"{run_dir}: {rel} was modified after the run (sha256 differs)")
    return data["status"]


def marker_key(run_dir) -> str | None:
    """The key a well-formed marker records (check it first with :func:`verify_marker`)."""
    key = _read_marker(Path(run_dir)).get("key")
    return key if isinstance(key, str) else None


def update_marker(run_dir, names) -> None:
    """After the analysis stage (or the cache) rewrote the derived files ``names`` (e.g.
    metrics.json, run.json) of a marked run: record their new size and sha256. Only those
    entries change, so a run whose other files were corrupted stays corrupt. No marker: no-op."""
    run_dir = Path(run_dir)
    try:
        data = _read_marker(run_dir)
    except (FileNotFoundError, NotADirectoryError, CorruptRunError):
        return
    for name in names:
        p = run_dir / name
        if p.is_file():
            data["files"][name] = _entry(p)
        else:
            data["files"].pop(name, None)
    _write_marker_data(run_dir, data)


def marker_status(run_dir, key: str | None = None) -> str | None:
    """'completed' or 'failed' from a marker that verifies, :data:`CORRUPT` when the files
    do not match it, None without a marker (an unfinished run):
    :func:`marker_status_reason` without the reason."""
    status, _ = marker_status_reason(run_dir, key)
    return None if status == PENDING else status


def snapshot_paths(run_dir) -> list[Path]:
    d = Path(run_dir) / SNAPSHOTS
    return sorted(d.glob("snapshot_*.npz")) if d.is_dir() else []


def _snapshot_error(path, exc: BaseException) -> RunDirError:
    return RunDirError(f"{path}: not a sphval snapshot ({first_line(exc)})")


_NPZ_ERRORS = (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile)


def load_snapshot(path) -> dict:
    """One NPZ snapshot as a dict of arrays (``t``, ``position`` (dim, N), ``velocity``,
    ``density``, ``pressure``, ``kind``, ``dx``, ``dim``); :class:`RunDirError` naming the
    file when it is not a NumPy archive or cannot be read (never a raw NumPy error)."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except _NPZ_ERRORS as exc:
        raise _snapshot_error(path, exc) from None


def snapshot_time(path) -> float:
    """The time [s] of one NPZ snapshot, reading only its ``t`` array."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return float(data["t"])
    except (*_NPZ_ERRORS, TypeError) as exc:
        raise _snapshot_error(path, exc) from None

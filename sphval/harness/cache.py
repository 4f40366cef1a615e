"""The result cache: one directory per fully resolved configuration.

Layout under the results folder (``results/`` by default)::

    runs/<key>/              the run directory (docs/run-format.md) plus
        run.json             key, label, experiments, status, reason, swept params
        COMPLETE             completion marker, written last and atomically: JSON with
                             the key, "completed" or "failed", and the size and sha256
                             of every other file of the directory
    runs/<key>.lock          the claim of the process running it (pid, host; O_EXCL)
    runs/<key>.partial-<host>-<pid>  a run being written (never read)
    experiments/<name>.json  the keys and labels of an experiment's runs, in file order
    index.csv                every finished run: labels, parameters, metrics, cost
                             (written by sweeps for people; the readers, sphval.Results,
                             rebuild it from the verified runs: ResultStore.index_frame)

The key is the first 16 hex digits of sha256 over the canonical JSON of
``cfg.to_dict()`` (sorted keys), ``sphval.__version__`` and :data:`SOLVER_SCHEMA`.
A run directory is read only through its marker (:func:`verify_marker`): without one it
is pending; with files that differ from what the marker vouches for (edited, truncated,
added, removed) it is *corrupt*, reported and redone. Every delete is checked to lie
inside ``runs/`` (:func:`sphval.io.atomic.safe_rmtree`).
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import re
import socket
import time
from contextlib import contextmanager, nullcontext
from pathlib import Path
from typing import Any

import pandas as pd

from .. import __version__
from ..io.atomic import (OutputError, check_slug, ensure_inside, pid_alive, safe_rmtree,
                         write_atomic, write_bytes, write_text_atomic)
from ..io import rundir
from ..io.rundir import RunDirError
from ..io.verify import HEADLINE_METRICS, VerifiedRun, crashed_before_files, verify_run
from ..solver.config import SimConfig

SOLVER_SCHEMA = 2  # bump when the solver's results change (CHANGELOG.md says what moved)
MARKER = rundir.MARKER
COMPLETED = rundir.COMPLETED
FAILED = rundir.FAILED
PENDING = rundir.PENDING
CORRUPT = rundir.CORRUPT  # files that do not match the marker: reported and redone

# configuration columns always in the index (swept parameters are added)
INDEX_CONFIG_COLUMNS = ("case", "dx", "kernel", "cs", "turbulence", "density_diffusion",
                        "h_over_dx", "t_end")
COST_COLUMNS = ("n_fluid", "n_wall", "n_steps", "wall_time_s", "particle_steps_per_s")
METRIC_COLUMNS = HEADLINE_METRICS  # metrics.json's headline numbers (sphval.io.verify)


def canonical_json(cfg: SimConfig | dict) -> str:
    d = cfg.to_dict() if isinstance(cfg, SimConfig) else dict(cfg)
    return json.dumps(d, sort_keys=True, separators=(",", ":"))


def run_key(cfg: SimConfig | dict, version: str | None = None,
            schema: int | None = None) -> str:
    """First 16 hex digits of sha256(config JSON, version, schema)."""
    payload = json.dumps({
        "config": json.loads(canonical_json(cfg)),
        "sphval_version": __version__ if version is None else version,
        "solver_schema": SOLVER_SCHEMA if schema is None else schema,
    }, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(payload.encode("utf-8")).hexdigest()[:16]


KEY_RE = re.compile(r"[0-9a-f]{16}")
CorruptRunError = rundir.CorruptRunError
write_marker = rundir.write_marker
verify_marker = rundir.verify_marker


def _host() -> str:
    return socket.gethostname()


# ----------------------------------------------------------------------------- locks
LOCK_STALE_S = 600.0  # a lock not refreshed for this long is stale (holders refresh every 60 s)
LOCK_REFRESH_S = 60.0


def _lock_text() -> str:
    return json.dumps({"pid": os.getpid(), "host": _host(), "time": time.time()})


def _lock_stale(path: Path, text: str | None) -> bool:
    try:
        age = time.time() - path.stat().st_mtime
    except FileNotFoundError:
        return False
    if age > LOCK_STALE_S:
        return True
    try:
        info = json.loads(text or "")
    except json.JSONDecodeError:
        return age > 10.0  # being written (or garbage): stale once old
    if not isinstance(info, dict):
        return age > 10.0
    if info.get("host") == _host():
        try:
            return not pid_alive(int(info.get("pid")))
        except (TypeError, ValueError):
            return age > 10.0
    return False


def _read_text(path: Path) -> str | None:
    try:
        return path.read_text(encoding="utf-8", errors="replace")
    except (FileNotFoundError, IsADirectoryError):
        return None


def try_lock(path) -> bool:
    """Create the lock file ``path`` (O_EXCL) holding this process's pid and host; break a
    stale one (its holder's process is gone on this host, or it was not refreshed for
    :data:`LOCK_STALE_S`). Returns False when a live holder has it."""
    path = Path(path)
    for _ in range(3):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            text = _read_text(path)
            if not _lock_stale(path, text):
                return False
            # break it: move it to a unique name, then check we moved the one we judged
            aside = path.with_name(f"{path.name}.stale-{_host()}-{os.getpid()}")
            try:
                os.rename(path, aside)
            except FileNotFoundError:
                continue
            if _read_text(aside) != text:  # someone took it meanwhile: put theirs back
                try:
                    os.link(aside, path)
                except FileExistsError:
                    pass
            aside.unlink(missing_ok=True)
            continue
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(_lock_text())
        except BaseException:  # an interrupt between create and write: no half-made lock
            path.unlink(missing_ok=True)
            raise
        return True
    return False


def release_lock(path) -> None:
    """Remove ``path`` if this process holds it."""
    path = Path(path)
    text = _read_text(path)
    try:
        info = json.loads(text or "")
    except json.JSONDecodeError:
        return
    if isinstance(info, dict) and info.get("pid") == os.getpid() and info.get("host") == _host():
        path.unlink(missing_ok=True)


@contextmanager
def short_lock(path, timeout_s: float = 60.0):
    """Hold the lock ``path`` for a short critical section (waits for it)."""
    t0 = time.monotonic()
    while not try_lock(path):
        if time.monotonic() - t0 > timeout_s:
            raise OutputError(f"{str(path)!r} is held by another process for more than "
                              f"{timeout_s:.0f} s; remove it if no sphval is running")
        time.sleep(0.05)
    try:
        yield
    finally:
        release_lock(path)


class ResultStore:
    """Read and write the results folder."""

    def __init__(self, root="results"):
        self.root = Path(root)
        self.runs_dir = self.root / "runs"
        self.index_path = self.root / "index.csv"
        self.corrupt: dict[str, str] = {}  # key -> reason, found by status()

    # ----------------------------------------------------------------- reading
    def run_dir(self, key: str) -> Path:
        if not isinstance(key, str) or not KEY_RE.fullmatch(key):
            raise ValueError(f"not a run key: {key!r}")
        return self.runs_dir / key

    def lock_path(self, key: str) -> Path:
        return self.runs_dir / f"{self.run_dir(key).name}.lock"

    def status(self, key: str) -> str:
        """'completed', 'failed', 'pending' (missing or without the marker) or 'corrupt'
        (the files do not match the marker: the reason is kept in ``self.corrupt``)."""
        status, reason = rundir.marker_status_reason(self.run_dir(key), key)
        if status == CORRUPT:
            self.corrupt[key] = str(reason)
        else:
            self.corrupt.pop(key, None)
        return status

    def run_info(self, key: str) -> dict:
        return rundir.load_json(self.run_dir(key) / rundir.RUN_INFO) or {}

    def finished_keys(self) -> list[str]:
        """Keys of the runs whose marker verifies (completed or failed)."""
        if not self.runs_dir.is_dir():
            return []
        return sorted(p.name for p in self.runs_dir.iterdir()
                      if p.is_dir() and KEY_RE.fullmatch(p.name) and (p / MARKER).is_file()
                      and self.status(p.name) in (COMPLETED, FAILED))

    # ----------------------------------------------------------------- claims
    def claim(self, key: str) -> bool:
        """Claim the run ``key`` for this process (a lock file beside its directory)."""
        self.runs_dir.mkdir(parents=True, exist_ok=True)
        return try_lock(self.lock_path(key))

    def release(self, key: str) -> None:
        release_lock(self.lock_path(key))

    def claimed_by_other(self, key: str) -> bool:
        p = self.lock_path(key)
        text = _read_text(p)
        return text is not None and not _lock_stale(p, text)

    # ----------------------------------------------------------------- writing
    def clear(self, key: str) -> None:
        """Remove a run's directory and its partial directories (the caller holds the
        claim, so no other process is writing them)."""
        safe_rmtree(self.run_dir(key), self.runs_dir)
        if self.runs_dir.is_dir():
            for p in self.runs_dir.glob(f"{key}.partial-*"):
                safe_rmtree(p, self.runs_dir)

    def store(self, key: str, files: dict[str, bytes], info: dict,
              after_move=None) -> Path:
        """Write a finished (or failed) run: files, run.json, move into place, marker.

        ``files`` maps relative paths to contents; ``info`` goes into run.json and must
        hold ``status`` ('completed' or 'failed'). ``after_move(run_dir)`` runs after the
        directory is in place and before the marker (used for metrics.json). On any error
        (a full disk) the partial directory is removed and the run stays pending.
        """
        status = info.get("status")
        if status not in (COMPLETED, FAILED):
            raise ValueError(f"status must be {COMPLETED!r} or {FAILED!r}, got {status!r}")
        self.runs_dir.mkdir(parents=True, exist_ok=True)
        for p in self.runs_dir.glob(f"{key}.partial-*"):  # left by a killed sweep (we hold the claim)
            safe_rmtree(p, self.runs_dir)
        partial = self.runs_dir / f"{key}.partial-{_host()}-{os.getpid()}"
        final = self.run_dir(key)
        partial.mkdir()
        try:
            for rel, data in files.items():
                rel_path = Path(rel)
                if rel_path.is_absolute() or ".." in rel_path.parts or rel_path.name == MARKER:
                    raise ValueError(f"bad file name in run result: {rel}")
                target = partial / rel_path
                target.parent.mkdir(parents=True, exist_ok=True)
                write_bytes(target, data)
            write_bytes(partial / rundir.RUN_INFO, (json.dumps({"key": key, **info}, indent=2,
                                                               sort_keys=True) + "\n").encode())
            if final.exists():  # the earlier result goes only once the new one is written
                old = self.runs_dir / f"{key}.partial-{_host()}-{os.getpid()}-old"
                os.replace(final, old)
                os.replace(partial, final)
                safe_rmtree(old, self.runs_dir)
            else:
                os.replace(partial, final)
        except BaseException:
            safe_rmtree(partial, self.runs_dir)
            raise
        try:
            if after_move is not None:
                try:
                    after_move(final)
                except OSError:
                    raise
                except Exception as exc:  # a comparison problem does not lose the run
                    write_text_atomic(final / rundir.COMPARE_ERROR, f"{type(exc).__name__}: {exc}\n")
            write_marker(final, key, status)
        except BaseException:
            safe_rmtree(final, self.runs_dir)  # no marker: it would be redone anyway
            raise
        return final

    def record_analysis_error(self, key: str, exc: BaseException) -> None:
        """Keep why the analysis stage failed on a stored run (compare_error.txt)."""
        write_text_atomic(self.run_dir(key) / rundir.COMPARE_ERROR, f"{type(exc).__name__}: {exc}\n")
        rundir.update_marker(self.run_dir(key), [rundir.COMPARE_ERROR])

    def add_experiment(self, key: str, experiment: str, label: str | None = None,
                       params: dict | None = None, group: str | None = None) -> None:
        """Record that a finished run also belongs to ``experiment`` (in run.json).

        ``label``/``params``/``group`` stay those of the experiment that ran it; each
        experiment's own are kept under ``by_experiment``.
        """
        try:
            with short_lock(self.lock_path(key), 5.0) if not self._holds(key) else nullcontext():
                self._add_experiment(key, experiment, label, params, group)
        except OutputError:
            pass  # another sweep is redoing the run; the experiment's manifest still lists it

    def _holds(self, key: str) -> bool:
        try:
            info = json.loads(_read_text(self.lock_path(key)) or "")
        except json.JSONDecodeError:
            return False
        return isinstance(info, dict) and info.get("pid") == os.getpid() and info.get("host") == _host()

    def _add_experiment(self, key, experiment, label, params, group) -> None:
        status = self.status(key)
        if status not in (COMPLETED, FAILED):
            return  # gone or corrupt: it is redone
        info = self.run_info(key)
        if not info:
            return
        names = list(info.get("experiments") or [])
        by = dict(info.get("by_experiment") or {})
        entry = {"label": label, "params": params or {}, "group": group}
        if experiment not in names or (label is not None and by.get(experiment) != entry):
            if experiment not in names:
                names.append(experiment)
            info["experiments"] = names
            if label is not None:
                by[experiment] = entry
                info["by_experiment"] = by
            write_text_atomic(self.run_dir(key) / rundir.RUN_INFO,
                              json.dumps(info, indent=2, sort_keys=True) + "\n")
            rundir.update_marker(self.run_dir(key), [rundir.RUN_INFO])  # it vouches for run.json

    def write_manifest(self, experiment, statuses: dict | None = None) -> Path:
        """experiments/<name>.json: the experiment's runs (key, label, group, params)."""
        d = self.root / "experiments"
        d.mkdir(parents=True, exist_ok=True)
        path = ensure_inside(d / f"{check_slug('experiment name', experiment.name)}.json", d)
        data = {
            "name": experiment.name,
            "description": experiment.description,
            "path": str(experiment.path) if experiment.path else None,
            "swept": experiment.swept,
            "check": experiment.check,
            "runs": [{"key": r.key, "label": r.label, "group": r.group,
                      "params": r.params} for r in experiment.runs],
        }
        write_text_atomic(path, json.dumps(data, indent=2, default=str) + "\n")
        return path

    # ----------------------------------------------------------------- index
    def index_rows(self) -> list[dict[str, Any]]:
        rows = []
        swept: list[str] = []
        infos = {}
        for key in self.finished_keys():
            infos[key] = self.run_info(key)
            for k in (infos[key].get("params") or {}):
                if k not in swept and k not in INDEX_CONFIG_COLUMNS:
                    swept.append(k)
        for key, info in infos.items():
            d = self.run_dir(key)
            cfg = rundir.load_json(d / rundir.CONFIG) or {}
            meta = rundir.load_json(d / rundir.META) or {}
            metrics = rundir.load_json(d / rundir.METRICS) or {}
            summary = metrics.get("summary") or {}
            row: dict[str, Any] = {
                "key": key,
                "label": info.get("label"),
                "experiment": ";".join(info.get("experiments") or []),
                "group": info.get("group"),
                "status": self.status(key),
                "reason": info.get("reason"),
            }
            for k in list(INDEX_CONFIG_COLUMNS) + swept:
                v = cfg.get(k)
                row[k] = ",".join(map(str, v)) if isinstance(v, list) else v
            row["max_escaped"] = meta.get("max_escaped")
            for k in METRIC_COLUMNS:
                row[k] = summary.get(k)
            for k in COST_COLUMNS:
                row[k] = meta.get(k)
            row["sphval_version"] = meta.get("sphval_version")
            row["git_commit"] = meta.get("git_commit")
            rows.append(row)
        return rows

    def write_index(self) -> Path:
        """Rewrite index.csv (atomically) from every finished run (one writer at a time, so
        concurrent sweeps cannot drop each other's runs)."""
        self.root.mkdir(parents=True, exist_ok=True)
        with short_lock(self.root / ".index.lock"):
            return self._write_index()

    def _index_frame(self) -> pd.DataFrame:
        rows = self.index_rows()
        columns = (["key", "label", "experiment", "group", "status", "reason"]
                   + list(INDEX_CONFIG_COLUMNS) + ["max_escaped"] + list(METRIC_COLUMNS)
                   + list(COST_COLUMNS))
        frame = pd.DataFrame(rows)
        return pd.DataFrame(columns=columns) if frame.empty else frame

    def _write_index(self) -> Path:
        frame = self._index_frame()
        return write_atomic(self.index_path,
                            lambda tmp: frame.to_csv(tmp, index=False, float_format="%.9g"))

    # ----------------------------------------------------------------- verified reading
    def verified_runs(self) -> dict[str, VerifiedRun | None]:
        """Every finished run of the folder, verified (:func:`sphval.io.verify.verify_run`
        against its key): key -> the run as read, or None for a failed run that raised
        before it wrote any file (only error.txt; it has an index row, not a run). Runs
        without a marker are pending and left out. A corrupt run (files that differ from
        its marker) or one that does not verify raises :class:`RunDirError` naming it:
        what is read from the cache is what the marker and the schema vouch for, never a
        partial or a stale view (the next sweep redoes a corrupt run)."""
        out: dict[str, VerifiedRun | None] = {}
        if not self.runs_dir.is_dir():
            return out
        for p in sorted(self.runs_dir.iterdir()):
            if not (p.is_dir() and KEY_RE.fullmatch(p.name) and (p / MARKER).exists()):
                continue
            key = p.name
            if self.status(key) == CORRUPT:
                raise RunDirError(f"{self.corrupt[key]} (a corrupt run; the next sweep redoes it)")
            out[key] = None if crashed_before_files(p) else verify_run(p, key)
        return out

    def index_frame(self, experiment: str | None = None) -> pd.DataFrame:
        """index.csv's table rebuilt from the verified runs (:meth:`verified_runs`), never
        read from the file: a stale or foreign index.csv cannot show rows that are not
        runs. The same columns and values as the file a sweep writes (it is written and
        read back as CSV); only ``experiment``'s runs when given."""
        self.verified_runs()
        text = self._index_frame().to_csv(index=False, float_format="%.9g")
        frame = pd.read_csv(io.StringIO(text))
        if experiment is not None and not frame.empty:
            names = frame["experiment"].fillna("").astype(str).str.split(";")
            frame = frame[names.apply(lambda lst: experiment in lst)].reset_index(drop=True)
        return frame

    def manifest(self, name: str) -> dict:
        """``experiments/NAME.json``, checked: a JSON object naming experiment ``name`` whose
        ``runs`` is a list of objects with a run key each. :class:`RunDirError` naming the
        file otherwise (a broken manifest is an error, not an empty experiment);
        FileNotFoundError when the experiment was never swept here."""
        d = self.root / "experiments"
        path = ensure_inside(d / f"{check_slug('experiment name', name)}.json", d)
        if not path.exists():
            raise FileNotFoundError(path)
        data = rundir.read_json(path)
        if data.get("name") != name:
            raise RunDirError(f"{path}: names experiment {data.get('name')!r}, not {name!r}")
        runs = data.get("runs")
        if not isinstance(runs, list):
            raise RunDirError(f"{path}: no list of runs")
        for i, r in enumerate(runs):
            if not isinstance(r, dict) or not isinstance(r.get("key"), str) \
                    or not KEY_RE.fullmatch(r["key"]):
                raise RunDirError(f"{path}: run {i + 1} has no run key: {r!r}"[:200])
        return data


def load_index(results="results", experiment: str | None = None) -> pd.DataFrame:
    """The cache's index as a DataFrame, rebuilt from its verified runs
    (:meth:`ResultStore.index_frame`; a stale or foreign index.csv is not read); only
    ``experiment``'s runs when given. :class:`RunDirError` for a corrupt or unverifiable run."""
    return ResultStore(results).index_frame(experiment)

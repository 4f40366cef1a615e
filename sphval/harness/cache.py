"""The result cache: one directory per fully resolved configuration.

Layout under the results folder (``results/`` by default)::

    runs/<key>/              the run directory (docs/run-format.md) plus
        run.json             key, label, experiments, status, reason, swept params
        COMPLETE             completion marker, written last and atomically:
                             "completed" or "failed"
    runs/<key>.partial-<pid> a run being written (never read)
    experiments/<name>.json  the keys and labels of an experiment's runs, in file order
    index.csv                every finished run: labels, parameters, metrics, cost

The key is the first 16 hex digits of sha256 over the canonical JSON of
``cfg.to_dict()`` (sorted keys), ``sphval.__version__`` and :data:`SOLVER_SCHEMA`.
A run directory without the marker is never read as complete: it is deleted and redone.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path
from typing import Any

import pandas as pd

from .. import __version__
from ..io import rundir
from ..io.atomic import write_atomic, write_text_atomic
from ..solver.config import SimConfig

SOLVER_SCHEMA = 1  # bump when the solver's results change without a version bump
MARKER = rundir.MARKER
COMPLETED = rundir.COMPLETED
FAILED = rundir.FAILED
PENDING = "pending"

# configuration columns always in the index (swept parameters are added)
INDEX_CONFIG_COLUMNS = ("case", "dx", "kernel", "cs", "turbulence", "density_diffusion",
                        "h_over_dx", "t_end")
COST_COLUMNS = ("n_fluid", "n_wall", "n_steps", "wall_time_s", "particle_steps_per_s")
METRIC_COLUMNS = ("front_rms_Z", "front_max_abs_Z", "arrival_rms_T", "best_shift_T",
                  "best_shift_s", "front_rms_Z_shifted", "height_rms_H")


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


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class ResultStore:
    """Read and write the results folder."""

    def __init__(self, root="results"):
        self.root = Path(root)
        self.runs_dir = self.root / "runs"
        self.index_path = self.root / "index.csv"

    # ----------------------------------------------------------------- reading
    def run_dir(self, key: str) -> Path:
        return self.runs_dir / key

    def status(self, key: str) -> str:
        """'completed', 'failed' or 'pending' (missing or without the marker)."""
        return rundir.marker_status(self.run_dir(key)) or PENDING

    def run_info(self, key: str) -> dict:
        return rundir.load_json(self.run_dir(key) / rundir.RUN_INFO) or {}

    def finished_keys(self) -> list[str]:
        if not self.runs_dir.is_dir():
            return []
        return sorted(p.name for p in self.runs_dir.iterdir()
                      if p.is_dir() and "." not in p.name and (p / MARKER).is_file())

    # ----------------------------------------------------------------- writing
    def clear(self, key: str) -> None:
        """Remove a run's directory and any stale partial directories of it."""
        final = self.run_dir(key)
        if final.exists():
            shutil.rmtree(final)
        if self.runs_dir.is_dir():
            for p in self.runs_dir.glob(f"{key}.partial-*"):
                try:
                    pid = int(p.name.rsplit("-", 1)[1])
                except ValueError:
                    pid = -1
                if pid == os.getpid() or not _pid_alive(pid):
                    shutil.rmtree(p, ignore_errors=True)

    def store(self, key: str, files: dict[str, bytes], info: dict,
              after_move=None) -> Path:
        """Write a finished (or failed) run: files, run.json, move into place, marker.

        ``files`` maps relative paths to contents; ``info`` goes into run.json and must
        hold ``status`` ('completed' or 'failed'). ``after_move(run_dir)`` runs after the
        directory is in place and before the marker (used for metrics.json).
        """
        status = info.get("status")
        if status not in (COMPLETED, FAILED):
            raise ValueError(f"status must be {COMPLETED!r} or {FAILED!r}, got {status!r}")
        self.runs_dir.mkdir(parents=True, exist_ok=True)
        self.clear(key)
        partial = self.runs_dir / f"{key}.partial-{os.getpid()}"
        partial.mkdir()
        for rel, data in files.items():
            rel_path = Path(rel)
            if rel_path.is_absolute() or ".." in rel_path.parts:
                raise ValueError(f"bad file name in run result: {rel}")
            target = partial / rel_path
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
        (partial / rundir.RUN_INFO).write_text(json.dumps({"key": key, **info}, indent=2,
                                                     sort_keys=True) + "\n")
        final = self.run_dir(key)
        os.replace(partial, final)
        if after_move is not None:
            try:
                after_move(final)
            except Exception as exc:  # a comparison problem does not lose the run
                self.record_analysis_error(key, exc)
        write_text_atomic(final / MARKER, status + "\n")
        return final

    def record_analysis_error(self, key: str, exc: BaseException) -> None:
        """Keep why the analysis stage failed on a stored run (compare_error.txt)."""
        write_text_atomic(self.run_dir(key) / rundir.COMPARE_ERROR, f"{type(exc).__name__}: {exc}\n")

    def add_experiment(self, key: str, experiment: str, label: str | None = None,
                       params: dict | None = None, group: str | None = None) -> None:
        """Record that a finished run also belongs to ``experiment`` (in run.json).

        ``label``/``params``/``group`` stay those of the experiment that ran it; each
        experiment's own are kept under ``by_experiment``.
        """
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

    def write_manifest(self, experiment, statuses: dict | None = None) -> Path:
        """experiments/<name>.json: the experiment's runs (key, label, group, params)."""
        d = self.root / "experiments"
        d.mkdir(parents=True, exist_ok=True)
        path = d / f"{experiment.name}.json"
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
        """Rewrite index.csv (atomically) from every finished run."""
        self.root.mkdir(parents=True, exist_ok=True)
        rows = self.index_rows()
        columns = (["key", "label", "experiment", "group", "status", "reason"]
                   + list(INDEX_CONFIG_COLUMNS) + ["max_escaped"] + list(METRIC_COLUMNS)
                   + list(COST_COLUMNS))
        frame = pd.DataFrame(rows)
        if frame.empty:
            frame = pd.DataFrame(columns=columns)
        return write_atomic(self.index_path,
                            lambda tmp: frame.to_csv(tmp, index=False, float_format="%.9g"))


def load_index(results="results", experiment: str | None = None) -> pd.DataFrame:
    """index.csv as a DataFrame; only ``experiment``'s runs when given."""
    path = Path(results) / "index.csv"
    frame = pd.read_csv(path) if path.is_file() else pd.DataFrame()
    if experiment is not None and not frame.empty:
        names = frame["experiment"].fillna("").astype(str).str.split(";")
        frame = frame[names.apply(lambda lst: experiment in lst)].reset_index(drop=True)
    return frame

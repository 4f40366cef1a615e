"""Reading the sweep cache: which runs belong to an experiment, and their files.

The cache is ``RESULTS/runs/<key>/``; a run directory counts only once it holds the
marker file ``COMPLETE`` (content ``completed`` or ``failed``).  ``run.json`` names the
experiments a run belongs to, its label, status, failure reason and swept parameters.
Nothing here runs a simulation or writes into the cache.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..io import rundir
from ..io.rundir import RunDirError
from ..io.verify import verify_run
from ..solver.config import FIELDS
from ..solver.setup import PAPER_AS_WRITTEN, scheme_of
from ..validation.compare import ensure_metrics
from ..validation.curves import ColumnGeometry, front_curve, height_curve
from ..validation.nondim import G_DEFAULT, aspect_ratio_n2
from ..validation.reference import (
    PRIMARY_FRONT_REFERENCE,
    ReferenceMismatchError,
    UnknownReferenceError,
    check_conventions,
    load_reference,
)

__all__ = ["Run", "scan_runs", "sweep_axes", "sort_key", "fmt_value", "params_label",
           "short_labels"]


_read_json = rundir.load_json


def fmt_value(v: Any) -> str:
    """A parameter value as short, stable text (``0.01``, ``wendland-c2``)."""
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return format(v, ".4g")
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(fmt_value(x) for x in v) + "]"
    return str(v)


def _sortable(v: Any) -> tuple:
    if v is None:
        return (0, 0.0, "")
    if isinstance(v, bool):
        return (1, float(v), "")
    if isinstance(v, (int, float)):
        f = float(v)
        return (1, f if math.isfinite(f) else math.inf, "")
    return (2, 0.0, json.dumps(v, sort_keys=True, default=str))


def params_label(params: dict, axes: list[str] | None = None) -> str:
    keys = axes if axes is not None else sorted(params)
    return ", ".join(f"{k}={fmt_value(params.get(k))}" for k in keys if k in params)


@dataclass
class Run:
    """One cached run (completed or failed)."""

    key: str
    label: str  # short: the case and the values that set it apart (see short_labels)
    status: str
    reason: str | None
    params: dict
    experiments: list
    path: Path
    config: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)
    metrics: dict | None = None
    full_label: str = ""  # run.json's label: every swept value (kept for the provenance)
    _ts: pd.DataFrame | None = None
    _ts_error: str | None = None

    # -- basic properties ------------------------------------------------------------
    @property
    def completed(self) -> bool:
        return self.status == "completed"

    @property
    def case(self) -> str:
        return str(self.config.get("case") or self.meta.get("case") or self.params.get("case") or "?")

    def param(self, name: str) -> Any:
        if name in self.params:
            return self.params[name]
        return self.config.get(name)

    @property
    def a(self) -> float:
        return float(self.config["column_width"])

    @property
    def H0(self) -> float:
        return float(self.config["column_height"])

    @property
    def g(self) -> float:
        return float(self.config.get("gravity", G_DEFAULT))

    @property
    def h1(self) -> float:
        return float(self.config.get("downstream_depth", 0.0) or 0.0)

    @property
    def n2(self) -> float:
        return aspect_ratio_n2(self.H0, self.a)

    @property
    def dx(self) -> float | None:
        v = self.config.get("dx")
        return None if v is None else float(v)

    @property
    def dim(self) -> int:
        """Spatial dimension of the run (config ``dim``; 2 when absent or unreadable)."""
        try:
            return int(self.config.get("dim", 2) or 2)
        except (TypeError, ValueError):
            return 2

    @property
    def impact(self) -> dict | None:
        """``metrics.json``'s ``impact`` entry (force/velocity vs Yeh & Petroff), or None."""
        imp = (self.metrics or {}).get("impact")
        return imp if isinstance(imp, dict) else None

    @property
    def default_estimator(self) -> str:
        m = self.metrics or {}
        return str(m.get("default_estimator") or self.config.get("front_estimator")
                   or self.meta.get("front_estimator") or "main_body")

    def matches_martin_moyce(self) -> bool:
        """True when the run's n^2 matches the Martin & Moyce series (n^2 = 2)."""
        try:
            check_conventions(load_reference(PRIMARY_FRONT_REFERENCE), self.n2,
                              downstream_depth=self.h1)
        except (ReferenceMismatchError, KeyError, ValueError, FileNotFoundError):
            return False
        return True

    # -- time series -------------------------------------------------------------------
    def timeseries(self) -> pd.DataFrame | None:
        if self._ts is None and self._ts_error is None:
            try:
                self._ts = rundir.read_timeseries(self.path)
            except RunDirError as exc:
                self._ts_error = f"timeseries.csv unreadable: {exc}"
        return self._ts

    def column(self, name: str) -> np.ndarray | None:
        ts = self.timeseries()
        if ts is None or name not in ts.columns:
            return None
        return ts[name].to_numpy(dtype=float)

    def t(self) -> np.ndarray | None:
        return self.column(rundir.T_COLUMN)

    @property
    def geometry(self) -> ColumnGeometry:
        return ColumnGeometry(self.a, self.H0, self.g)

    def front_xz(self, estimator: str | None = None):
        """(T, Z) of the front by ``estimator`` (default: the run's default estimator)."""
        ts = self.timeseries()
        if ts is None:
            return None
        curve = front_curve(self.geometry, ts, estimator)
        if curve is None and estimator is None:
            curve = front_curve(self.geometry, ts, self.default_estimator)
        return curve

    def height_tau_h(self):
        ts = self.timeseries()
        return None if ts is None else height_curve(self.geometry, ts)

    def snapshot_paths(self) -> list[Path]:
        return rundir.snapshot_paths(self.path)


def declared_runs(results_dir, name: str) -> list[tuple[str, str]] | None:
    """(key, label) of every run experiment ``name`` declared at its last sweep
    (``experiments/NAME.json``); None when there is no readable manifest."""
    manifest = _read_json(Path(results_dir) / "experiments" / f"{name}.json")
    if manifest is None or not isinstance(manifest.get("runs"), list):
        return None
    return [(str(r.get("key")), str(r.get("label", r.get("key")))) for r in manifest["runs"]
            if isinstance(r, dict)]


def scan_runs(results_dir, name: str) -> tuple[list[Run], list[Run], int]:
    """(completed runs, failed runs, number of unfinished dirs) of experiment ``name``.

    A completed run whose files cannot be read is moved to the failed list with the reason.
    """
    runs_dir = Path(results_dir) / "runs"
    completed: list[Run] = []
    failed: list[Run] = []
    unfinished = 0
    if not runs_dir.is_dir():
        return completed, failed, unfinished
    # the experiment's runs as of its last sweep (experiments/NAME.json): a run the file no
    # longer contains is not shown, and a run whose run.json is unreadable is still found
    declared = declared_runs(results_dir, name)
    keys = None if declared is None else {key for key, _ in declared}
    for d in sorted(p for p in runs_dir.iterdir() if p.is_dir()):
        if keys is not None and d.name not in keys:
            continue
        mark, reason = rundir.marker_status_reason(d, d.name)
        rj = _read_json(d / rundir.RUN_INFO)
        member = keys is not None or (rj is not None and name in (rj.get("experiments") or []))
        if mark == rundir.CORRUPT and member:
            why = str(reason).split(": ", 1)[-1]
            failed.append(Run(key=d.name, label=d.name, status=rundir.FAILED,
                              reason=f"corrupt run (redone by the next sweep): {why}",
                              params={}, experiments=[name], path=d))
            continue
        if rj is None:
            continue
        exps = rj.get("experiments") or []
        if isinstance(exps, str):
            exps = [exps]
        if name not in exps and keys is None:
            continue
        if name not in exps:
            exps = list(exps) + [name]
        if mark is None:
            unfinished += 1
            continue
        status = str(rj.get("status") or mark)
        if mark == rundir.FAILED:
            status = rundir.FAILED
        params = rj.get("params") if isinstance(rj.get("params"), dict) else {}
        run = Run(
            key=str(rj.get("key") or d.name),
            label=str(rj.get("label") or params_label(params) or d.name),
            status=status,
            reason=rj.get("reason"),
            params=dict(params),
            experiments=list(exps),
            path=d,
            config=_read_json(d / rundir.CONFIG) or {},
            meta=_read_json(d / rundir.META) or {},
        )
        analysis_problem = None
        if (d / rundir.TIMESERIES).is_file():
            try:  # metrics from the current analysis code (recomputed when stale)
                run.metrics, _ = ensure_metrics(d)
            except (RunDirError, ReferenceMismatchError, UnknownReferenceError, ValueError) as exc:
                analysis_problem = f"analysis failed: {exc}"
        if run.reason is None and run.meta.get("reason"):
            run.reason = str(run.meta["reason"])
        if run.completed:
            problem = None
            if not run.config:
                problem = "config.json missing or unreadable"
            elif run.timeseries() is None:
                problem = run._ts_error or "timeseries.csv missing"
            else:
                try:
                    run.n2  # noqa: B018 - validates the geometry
                except (KeyError, ValueError, TypeError) as exc:
                    problem = f"bad geometry in config.json: {exc}"
            problem = problem or analysis_problem
            if problem is None:
                try:  # every file what it claims (sphval.io.verify), as load_run reads it
                    verify_run(d, d.name)
                except RunDirError as exc:
                    problem = f"it does not verify: {exc}"
            if problem:
                run.status = "failed"
                run.reason = f"cached as completed but {problem}"
        (completed if run.completed else failed).append(run)
    return completed, failed, unfinished


def sweep_axes(runs: list[Run]) -> list[str]:
    """Swept parameters that take more than one value among ``runs``.

    From ``run.json`` params; without params, the config fields that differ.  Order:
    ``case`` first, then alphabetical, ``dx`` last (it is the colour axis of the plots).
    """
    keys = sorted({k for r in runs for k in r.params})
    if not keys:
        keys = sorted({k for r in runs for k in r.config if k != "snapshot_times"})
    axes = []
    for k in keys:
        vals = {json.dumps(r.param(k), sort_keys=True, default=str) for r in runs}
        if len(vals) > 1:
            axes.append(k)
    axes.sort(key=lambda k: (k != "case", k == "dx", k))
    return axes


def _modal(values: list, default: Any = None) -> Any:
    """The most common of ``values``; a tie goes to ``default`` if it is among the tied,
    else to the first in sort order (deterministic)."""
    counts: dict[str, int] = {}
    first: dict[str, Any] = {}
    for v in values:
        k = json.dumps(v, sort_keys=True, default=str)
        counts[k] = counts.get(k, 0) + 1
        first.setdefault(k, v)
    top = max(counts.values())
    tied = [first[k] for k, n in counts.items() if n == top]
    if any(v == default for v in tied):
        return default
    return min(tied, key=_sortable)


SCHEME_SETTINGS = set(PAPER_AS_WRITTEN) | {"dt"}


def short_labels(runs: list[Run]) -> dict[str, str]:
    """Run key -> a short label: the case, then only the swept values in which the run
    differs from the most common value among the runs of its case (a tie goes to the
    configuration default): ``dry-bed-1 dx=0.01``, ``dry-bed-1 cs=0``; the case alone for
    that case's baseline run. A run whose scheme settings all take the paper's values says
    ``paper as written`` instead of listing them. Values that vary only between cases (e.g.
    each case's ``t_end``) never appear. Runs that would share a label get every value that
    varies within their case instead."""
    by_case: dict[str, list[Run]] = {}
    for r in runs:
        by_case.setdefault(r.case, []).append(r)
    out: dict[str, str] = {}
    for case, rs in by_case.items():
        axes = [a for a in sweep_axes(rs) if a != "case"]
        base = {a: _modal([r.param(a) for r in rs], FIELDS[a].default if a in FIELDS else None)
                for a in axes}
        labels = {}
        for r in rs:
            diff = [a for a in axes if json.dumps(r.param(a), sort_keys=True, default=str)
                    != json.dumps(base[a], sort_keys=True, default=str)]
            # the paper's scheme: its settings and the fixed dt that comes with them
            words = [f"{a}={fmt_value(r.param(a))}" for a in diff if a not in SCHEME_SETTINGS]
            scheme = [a for a in diff if a in SCHEME_SETTINGS]
            if scheme and scheme_of(r.config) == "paper as written":
                words.append("paper as written")
            else:
                words += [f"{a}={fmt_value(r.param(a))}" for a in scheme]
            labels[r.key] = " ".join([case] + words)
        seen: dict[str, int] = {}
        for lab in labels.values():
            seen[lab] = seen.get(lab, 0) + 1
        for r in rs:
            if seen[labels[r.key]] > 1:  # not unique: every varying value
                labels[r.key] = " ".join([case] + [f"{a}={fmt_value(r.param(a))}" for a in axes])
        out.update(labels)
    return out


def sort_key(run: Run, axes: list[str]) -> tuple:
    return (run.case, tuple(_sortable(run.param(a)) for a in axes), run.label, run.key)


def value_sort_key(v: Any) -> tuple:
    return _sortable(v)

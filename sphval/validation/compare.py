"""Compare a run directory with the reference data and the shallow-water limits.

:func:`compare_run` reads ``config.json`` and ``timeseries.csv`` of a run (see
``docs/run-format.md``), computes every applicable metric and writes ``metrics.json``
beside the run.  :func:`format_table` renders the result; :func:`main_compare` runs the
stage alone. ``sphval compare RUN_DIR`` verifies the run (:mod:`sphval.io.verify`) before it
calls :func:`compare_run` (:func:`sphval.api.compare`).

What is compared: every target of :data:`~sphval.validation.targets.TARGETS` that applies
to the run's case (its ``Comparisons``), one module each under
:mod:`sphval.validation.targets` (Martin & Moyce fronts and height, the shallow-water
fronts, Yeh & Petroff, Lobovsky, SPHERIC Test 2, water at rest); then the estimator
spread (max minus min Z among the estimators, RMS and max over time).

A reference whose n^2 differs from the run's is skipped (with the reason recorded) when
the default set is used, and is an error (:class:`ReferenceMismatchError`) when it was
requested by name.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .. import __version__
from ..io import rundir
from ..io.atomic import write_text_atomic
from ..io.rundir import RunDirError
from ..solver.cases import CASES, Case
from . import metrics as M
from .curves import column_geometry
from .nondim import front_position, martin_moyce_time
from .reference import ReferenceMismatchError, UnknownReferenceError
from .reference import data_dir as reference_data_dir
from .targets import PRESSURE_TARGETS, TARGETS, RunInput, slots
from .targets import sensors as _sensors
from .targets.table import fmt as _fmt

__all__ = [
    "analysis_version",
    "case_of",
    "ensure_metrics",
    "RunDirError",
    "compare_run",
    "format_table",
    "main_compare",
]


# ----------------------------------------------------------------------------- versions
_PACKAGE = Path(__file__).resolve().parents[1]  # the sphval package


def _module_file(name: str) -> Path | None:
    """The source file of sphval module ``name`` (a package's __init__.py), or None."""
    rel = _PACKAGE.parent.joinpath(*name.split("."))
    for path in (rel.with_suffix(".py"), rel / "__init__.py"):
        if path.is_file():
            return path
    return None


def _imported(path: Path) -> set[str]:
    """The sphval modules a source file imports anywhere in it (relative imports resolved;
    ``from pkg import name`` counts ``pkg.name`` when that is a module, else ``pkg``)."""
    package = list(path.relative_to(_PACKAGE.parent).with_suffix("").parts)[:-1]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            base = (package[: len(package) - node.level + 1] if node.level else [])
            mod = ".".join(base + ([node.module] if node.module else []))
            for alias in node.names:
                sub = f"{mod}.{alias.name}"
                out.add(sub if _module_file(sub) is not None else mod)
        elif isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
    return {m for m in out if m == "sphval" or m.startswith("sphval.")}


def analysis_sources() -> list[Path]:
    """Every sphval source file the analysis can read: this module and, transitively, each
    sphval module it imports (the targets, the case definitions, the probe parsers, the
    run-directory reader, ...), sorted by path."""
    seen: dict[str, Path] = {}
    todo = [__name__]
    while todo:
        name = todo.pop()
        path = _module_file(name)
        if name in seen or path is None:
            continue
        seen[name] = path
        todo += sorted(_imported(path) - set(seen))
    return sorted(set(seen.values()))


@functools.lru_cache(maxsize=1)
def analysis_version() -> str:
    """The version of the analysis that wrote a metrics.json: the sphval version plus a hash
    of every source file the analysis imports (:func:`analysis_sources`) and of the
    reference data files.

    Any change to how metrics are computed (code or data) gives a new version, so cached
    metrics are recomputed (:func:`ensure_metrics`) without re-simulating: the simulation
    cache key covers the physics only.
    """
    digest = hashlib.sha256()
    files = analysis_sources()
    files += sorted(p for p in reference_data_dir().rglob("*") if p.is_file())
    for path in files:
        digest.update(str(path.relative_to(_PACKAGE.parent) if path.is_relative_to(_PACKAGE.parent)
                          else path.name).encode())
        digest.update(path.read_bytes())
    return f"{__version__}+{digest.hexdigest()[:12]}"


def ensure_metrics(run_dir) -> tuple[dict, bool]:
    """A run's metrics from the current analysis: metrics.json when it was written by this
    :func:`analysis_version`, else recomputed (and rewritten). Returns (metrics, recomputed)."""
    current = rundir.load_json(Path(run_dir) / rundir.METRICS)
    if current is not None and current.get("analysis_version") == analysis_version():
        return current, False
    return compare_run(run_dir), True


def case_of(cfg: dict, where) -> Case:
    """The case preset a run's configuration names (its declared comparisons)."""
    name = cfg.get("case")
    if not isinstance(name, str) or name not in CASES:
        raise RunDirError(f"{where}: unknown case {name!r}; known: {', '.join(CASES)}")
    return CASES[name]


# ----------------------------------------------------------------------------- reading
def _read_run(run_dir: Path) -> tuple[dict, dict, pd.DataFrame]:
    return rundir.read_config(run_dir), rundir.read_meta(run_dir), rundir.read_timeseries(run_dir)


# ----------------------------------------------------------------------------- JSON
def jsonable(obj: Any) -> Any:
    """Recursively convert to JSON types; NaN/inf become None."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [jsonable(v) for v in obj.tolist()]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def _write_json_atomic(path: Path, data: dict) -> None:
    write_text_atomic(path, json.dumps(data, indent=2, sort_keys=False, allow_nan=False) + "\n")


# ----------------------------------------------------------------------------- compare
def compare_run(run_dir, reference: str | None = None) -> dict:
    """Compute every applicable metric for a run and write ``metrics.json`` beside it.

    ``reference=None`` compares with every target the run's case declares (each
    reference only where the run's n^2 matches); ``reference=NAME`` compares with that
    front or height series only and raises :class:`ReferenceMismatchError` if its
    conventions do not match. Raises :class:`RunDirError` for a bad run directory and
    :class:`UnknownReferenceError` for an unknown name.
    """
    run_dir = Path(run_dir)
    cfg, meta, ts = _read_run(run_dir)
    cfg_path = run_dir / rundir.CONFIG
    geom = column_geometry(cfg, cfg_path)
    a, H0, g, n2 = geom.a, geom.H0, geom.g, geom.n2
    case = case_of(cfg, cfg_path)
    h1 = rundir.require_float(cfg, "downstream_depth", cfg_path) if "downstream_depth" in cfg else 0.0

    t = ts["t_s"].to_numpy(dtype=float)
    cols = rundir.front_columns(ts)
    default = cfg.get("front_estimator") or meta.get("front_estimator")
    if not cols and "x_front_m" in ts.columns:
        cols = {str(default or "default"): "x_front_m"}
    fronts_x = {name: ts[col].to_numpy(dtype=float) for name, col in cols.items()}
    if default not in fronts_x and "x_front_m" in ts.columns:
        default = default or "default"
        fronts_x[str(default)] = ts["x_front_m"].to_numpy(dtype=float)

    T = martin_moyce_time(t, a, n2, g)
    fronts_Z = {name: front_position(x, a) for name, x in fronts_x.items()}
    run = RunInput(run_dir, cfg, meta, ts, case, a, H0, g, n2, h1, reference, t, fronts_x,
                   fronts_Z, T, default)

    result: dict[str, Any] = {
        "analysis_version": analysis_version(),
        "run_dir": str(run_dir.resolve()),
        "case": cfg.get("case"),
        "dx_m": cfg.get("dx"),
        "column_width_m": a,
        "column_height_m": H0,
        "downstream_depth_m": cfg.get("downstream_depth"),
        "gravity_m_per_s2": g,
        "n2": n2,
        "default_estimator": default,
        "estimators": list(fronts_Z),
        "reference_requested": reference,
        "status": meta.get("status"),
        "reason": meta.get("reason"),  # why a failed run stopped (format_table heads with it)
        "T_range": [float(np.nanmin(T)), float(np.nanmax(T))] if np.isfinite(T).any() else None,
        "conventions": {
            "T": "n t sqrt(g/a)", "Z": "x_front/a", "tau": "t sqrt(g/a)", "H": "eta/H0",
            "shift": "T_sim + shift; positive = simulation runs ahead of experiment",
            "differences": "simulation minus reference",
        },
        "front": {},
        "height": {},
        "skipped": run.skipped,
        "analytical": None,
        "estimator_spread": None,
        "summary": {},
    }
    for slot in slots():
        result.setdefault(slot, None)

    # every target the case declares; a slot no applying target wrote gets its absent value
    claimed: set[str] = set()
    for target in TARGETS.values():
        if target.applies(run):
            result.update(target.compare(run))
            claimed.update(target.slots)
    for target in TARGETS.values():
        for slot, value in target.absent(run).items():
            if slot not in claimed:
                result[slot] = value
    if "pressure" not in claimed:
        result["pressure"] = _sensors.unclaimed(run, PRESSURE_TARGETS)

    named = {k: v for k, v in fronts_Z.items() if k in cols}
    result["estimator_spread"] = M.estimator_spread(T, named)
    for target in TARGETS.values():
        result["summary"].update(target.summary(result))

    result = jsonable(result)
    _write_json_atomic(run_dir / rundir.METRICS, result)
    rundir.update_marker(run_dir, [rundir.METRICS])  # a marked run vouches for its metrics
    return result


# ----------------------------------------------------------------------------- table
def format_table(metrics: dict) -> str:
    """A readable fixed-width table of a :func:`compare_run` result: the run, each target's
    lines (in registry order), the estimator spread and what was skipped. The metrics of a
    failed run are headed by a ``FAILED RUN: reason`` line."""
    lines: list[str] = []
    if metrics.get("status") == "failed":  # shown only on request (--show-failed): said first
        lines.append(f"FAILED RUN: {metrics.get('reason') or 'meta.json status failed'} - "
                     "these numbers are not validation results")
    default = metrics.get("default_estimator")
    n2 = metrics.get("n2")
    lines.append(
        f"run: {metrics.get('run_dir')}  case: {metrics.get('case')}  "
        f"n^2 = {_fmt(n2, '.3g', 0).strip()}  default estimator: {default}"
    )
    pressure = metrics.get("pressure")
    for name, target in TARGETS.items():
        lines += target.lines(metrics)
        if name == PRESSURE_TARGETS[-1] and pressure and pressure.get("reason") and \
                _sensors.declared_pressure(metrics) not in PRESSURE_TARGETS:
            lines += _sensors.head_lines(pressure)  # probes.csv no target claims
    sp = metrics.get("estimator_spread")
    if sp:
        lines.append("")
        lines.append(
            f"Estimator spread (max-min Z): RMS {_fmt(sp['rms']).strip()}  "
            f"max {_fmt(sp['max']).strip()}"
            + (f"  ({sp['reason']})" if sp.get("reason") else "")
        )
    skipped = metrics.get("skipped") or {}
    if skipped:
        lines.append("")
        lines.append("Skipped:")
        for name, why in skipped.items():
            lines.append(f"  {name}: {why}")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- CLI
def main_compare(run_dir, reference: str | None = None) -> int:
    """The analysis stage alone on a run folder: compare, print the table; 0 on success, 2
    with a one-line error. ``sphval compare`` (:func:`sphval.cli.cmd_compare`) verifies the
    run first and refuses a failed run (:func:`sphval.api.compare`)."""
    try:
        if (Path(run_dir) / rundir.MARKER).exists():  # a cached run: only what its marker vouches for
            rundir.verify_marker(run_dir)
        result = compare_run(run_dir, reference)
    except (RunDirError, UnknownReferenceError, ReferenceMismatchError,
            FileNotFoundError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"sphval compare: error: {msg}", file=sys.stderr)
        return 2
    print(format_table(result))
    return 0

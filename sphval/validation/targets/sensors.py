"""What the pressure experiments (Lobovsky, SPHERIC) share: reading ``probes.csv``,
finding the run's probe at each of the experiment's sensors, the block conventions and the
head of their part of the compare table.

A run's probe is the experiment's sensor only when its whole position (every coordinate)
is the sensor's within :data:`~sphval.validation.targets.base.POSITION_TOL_M`; the sensors'
and gauges' positions are parsed from the declaring case's ``pressure_probes`` and
``level_probes`` with the solver's own parsers (:mod:`sphval.solver.probes`), so they are
written once, in :mod:`sphval.solver.cases`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from ...io import rundir
from ...solver.cases import CASES, Case
from ...solver.probes import (
    WALL_SENSOR_PREFIXES,
    ProbeError,
    parse_level_probes,
    parse_pressure_probes,
)
from ..pressure import LOWPASS_HZ, LOWPASS_ORDER
from .base import (
    RunInput,
    case_geometry,
    declaring_case,
    geometry_mismatch,
    same_position,
)

__all__ = ["conventions", "case_sensors", "case_levels", "compare_probes_of", "differences", "find_level",
           "find_sensor", "head_lines", "declared_pressure", "missing_fraction",
           "register_convention", "unclaimed"]

_COMMON_HEAD = {
    "missing": ("missing samples (dry sensor) count as gauge pressure 0; a signal with no "
                "sample at all (100 % missing) has no metrics (None, with the reason)"),
    "filter": (f"raw and low-pass side by side: 'filtered' is a zero-phase {LOWPASS_ORDER}th-order "
               f"Butterworth at {LOWPASS_HZ:g} Hz (scipy filtfilt); the experiment is never filtered"),
}
_COMMON_TAIL = {
    "times": "each run's own clock from the release; no time shift",
    "differences": "simulation minus experiment",
}
_EXPERIMENTS: dict[str, str] = {}  # convention key -> text, in the registry's order


def register_convention(key: str, text: str) -> None:
    """An experiment's own convention line (each pressure target registers one)."""
    _EXPERIMENTS[key] = text


def conventions() -> dict[str, str]:
    """The ``conventions`` of every pressure block: the shared lines and each experiment's."""
    return {**_COMMON_HEAD, **_EXPERIMENTS, **_COMMON_TAIL}


def case_sensors(case: Case) -> dict[str, tuple]:
    """The pressure sensors a case declares: name -> full position [m]."""
    return dict(parse_pressure_probes(str(case.defaults.get("pressure_probes", "")),
                                      int(case.defaults["dim"])))


def case_levels(case: Case, prefix: str = "H") -> dict[str, tuple]:
    """The level gauges a case declares, numbered in its order: ``H1``, ``H2``, ... ->
    horizontal position [m]."""
    found = parse_level_probes(str(case.defaults.get("level_probes", "")),
                               int(case.defaults["dim"]))
    return {f"{prefix}{k}": p for k, p in enumerate(found, start=1)}


def find_sensor(cfg: dict, frame: pd.DataFrame, name: str, want: tuple) -> tuple[str | None, str | None]:
    """(probes.csv column of the run's probe at the sensor's position, None) or
    (None, why): no probe there, or its column is absent."""
    try:
        points = dict(parse_pressure_probes(str(cfg.get("pressure_probes", "")), len(want)))
    except ProbeError as exc:
        return None, f"pressure_probes: {exc}"
    here = next((p for p, at in points.items() if same_position(at, want)), None)
    if here is None:
        if name in points:
            return None, f"probe {name} at {points[name]}, the experiment's sensor at {want}"
        return None, f"no pressure probe at the experiment's sensor {name} position {want}"
    col = f"p_{here}_Pa"
    return (col, None) if col in frame.columns else (None, f"no column {col}")


def find_level(cfg: dict, frame: pd.DataFrame, want: tuple) -> str | None:
    """The probes.csv column of the run's level gauge at the horizontal position ``want``,
    or None (no gauge there, or no column)."""
    try:
        gauges = parse_level_probes(str(cfg.get("level_probes", "")), len(want) + 1)
    except ProbeError:
        return None
    k = next((i for i, p in enumerate(gauges, start=1) if same_position(p, want)), None)
    col = f"level_{k}_m"
    return col if k is not None and col in frame.columns else None


def differences(sim: dict, exp: dict, keys) -> None:
    """Adds ``<key>_diff`` = simulation minus experiment to ``sim`` for each key (None
    where either is missing)."""
    for k in keys:
        a, b = sim.get(k), exp.get(k)
        sim[f"{k}_diff"] = None if a is None or b is None else float(a - b)


def _frame(run: RunInput) -> pd.DataFrame | None:
    path = Path(run.run_dir) / rundir.PROBES
    # RunDirError (one line) for a damaged file
    return rundir.read_numeric_csv(path) if path.is_file() else None


def compare_probes_of(run: RunInput, declared: str, attribute: str,
                      compare: Callable[[dict, pd.DataFrame], dict]) -> dict:
    """The ``pressure`` block for experiment ``declared``: None without probes.csv, a
    reason when probes.csv is unusable or the run's layout is not the declaring case's,
    else ``compare(cfg, frame)`` with the conventions."""
    frame = _frame(run)
    if frame is None:
        return {"pressure": None}
    if rundir.T_COLUMN not in frame.columns or len(frame) < 2:
        return {"pressure": {"reason": "probes.csv has no t_s column or fewer than 2 rows"}}
    why = geometry_mismatch(run.cfg, case_geometry(declaring_case(declared, attribute)))
    if why is not None:
        return {"pressure": {"reason": f"not compared with {declared}: {why}"}}
    res = compare(run.cfg, frame)
    res.update(reason=None, conventions=conventions())
    return {"pressure": res}


def unclaimed(run: RunInput, known) -> dict | None:
    """The ``pressure`` block when no pressure target applies: None without probes.csv (or
    for a run compared with one named reference), else why it is not compared."""
    if run.reference is not None or not (Path(run.run_dir) / rundir.PROBES).is_file():
        return None
    declared = run.case.compare.pressure
    if declared is None:
        return {"reason": "the case declares no pressure experiment; probes.csv not compared"}
    return {"reason": f"unknown pressure experiment {declared!r}; known: {', '.join(known)}"}


def head_lines(block: dict) -> list[str]:
    """The compare table's head of a pressure block (its reason, or its conventions)."""
    lines = ["", "Impact pressures and water levels"]
    if block.get("reason"):
        return lines + [f"  {block['reason']}"]
    conv = block.get("conventions", {})
    for key in ("missing", "filter", "times"):
        if key in conv:
            lines.append(f"  convention: {conv[key]}")
    return lines


def declared_pressure(metrics: dict) -> str | None:
    """The pressure experiment the case of a metrics.json declares (None if none/unknown)."""
    case = CASES.get(str(metrics.get("case")))
    return None if case is None else case.compare.pressure


def wall_sensor_column(point_column: str, estimator: str = "wall") -> str:
    """The probes.csv column of the wall-sensor reading of the point probe column
    ``p_NAME_Pa``: ``pwall_NAME_Pa`` (``estimator="wall"``) or ``pwallg_NAME_Pa``
    (``"wall_fixed"``) (:mod:`sphval.solver.probes`)."""
    return WALL_SENSOR_PREFIXES[estimator] + point_column[len("p_"):]


def wall_signal(frame: pd.DataFrame, point_column: str, block: dict, estimator: str = "wall"):
    """The wall-sensor reading (``estimator``: see :data:`WALL_SENSOR_PREFIXES`) of the probe in
    ``point_column`` [Pa], missing samples NaN (the metrics of :mod:`sphval.validation.pressure`
    count them as gauge pressure 0, and give None for a signal with none at all), its missing
    fraction recorded in ``block``; None where the run has no such column."""
    col = wall_sensor_column(point_column, estimator)
    if col not in frame.columns:
        return None
    wall = frame[col].to_numpy(dtype=float)
    block["wall_missing_fraction"] = missing_fraction(wall)
    return wall


def missing_fraction(values) -> float | None:
    """The fraction of missing (NaN) samples of a probe's column; None for a column without
    rows (no fraction of nothing)."""
    values = np.asarray(values, dtype=float)
    return float(np.mean(~np.isfinite(values))) if values.size else None


def wall_signals(frame: pd.DataFrame, point_column: str, block: dict) -> dict:
    """Every wall-sensor estimator's reading of the probe in ``point_column`` that the run
    wrote, by signal name (:func:`wall_signal`; both estimators are missing together)."""
    out = {}
    for estimator in WALL_SENSOR_PREFIXES:
        signal = wall_signal(frame, point_column, block, estimator)
        if signal is not None:
            out[estimator] = signal
    return out


def depth_column(level_column: str) -> str:
    """The probes.csv column of the integrated depth (``depth_N_m``) under the gauge whose
    highest-crossing level is ``level_N_m`` (:mod:`sphval.solver.probes`)."""
    return "depth_" + level_column[len("level_"):]

"""Compare a run directory with the reference data and the shallow-water limits.

:func:`compare_run` reads ``config.json`` and ``timeseries.csv`` of a run (see
``docs/run-format.md``), computes every applicable metric and writes ``metrics.json``
beside the run.  :func:`format_table` renders the result; :func:`main_compare` is the
CLI entry (``python -m sphval compare RUN_DIR [--reference NAME]``).

What is compared:

* **fronts** -- every front-estimator column (``x_front_<name>_m``) against every
  applicable Martin & Moyce front series (or only ``reference``).  Axes:
  Z = x_front/a (:func:`~sphval.validation.nondim.front_position`) and
  T = n t sqrt(g/a) (:func:`~sphval.validation.nondim.martin_moyce_time`).  Metrics: front error,
  arrival-time error, best single time shift (positive = simulation ahead).
* **residual height** -- ``column_height_m`` against Table 6 on τ = t sqrt(g/a), H = η/H0.
* **analytical** -- for wet-bed runs (downstream_depth > 0) or the cases ``dry-bed-2`` /
  ``wet-bed``: the front against Stoker's bore (h1 > 0) or Ritter's front (h1 = 0),
  gate at x0 = a, while the exact front is inside the tank.
* **estimator spread** -- max minus min Z among the estimators, RMS and max over time.
* **impact pressures and levels** -- ``probes.csv`` against Lobovsky et al. (2014) or
  SPHERIC Test 2, when the run's geometry is the experiment's (:mod:`.pressure`).

A reference whose n^2 differs from the run's is skipped (with the reason recorded) when
the default set is used, and is an error (:class:`ReferenceMismatchError`) when it was
requested by name.
"""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import impact
from . import pressure
from ..io.atomic import write_text_atomic
from . import metrics as M
from .analytical import ritter_front_position, stoker_front_position, stoker_state
from .nondim import (
    G_DEFAULT,
    aspect_ratio_n2,
    front_position,
    height_time,
    martin_moyce_time,
    martin_moyce_time_to_seconds,
    residual_height,
)
from .reference import (
    FRONT_REFERENCES,
    HEIGHT_REFERENCE,
    PRIMARY_FRONT_REFERENCE,
    ReferenceMismatchError,
    UnknownReferenceError,
    check_conventions,
    load_reference,
)

__all__ = [
    "ANALYTICAL_CASES",
    "RunDirError",
    "compare_run",
    "format_table",
    "main_compare",
]

ANALYTICAL_CASES = ("dry-bed-2", "wet-bed")
_FRONT_COL = re.compile(r"^x_front_(?P<name>.+)_m$")


class RunDirError(ValueError):
    """The run directory is missing, incomplete or unreadable."""


# ----------------------------------------------------------------------------- reading
def _read_json(path: Path) -> dict:
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except json.JSONDecodeError as exc:
        raise RunDirError(f"{path}: invalid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise RunDirError(f"{path}: expected a JSON object")
    return data


def _require_float(cfg: dict, key: str, path: Path) -> float:
    if key not in cfg:
        raise RunDirError(f"{path}: missing key {key!r}")
    try:
        value = float(cfg[key])
    except (TypeError, ValueError):
        raise RunDirError(f"{path}: key {key!r} is not a number: {cfg[key]!r}") from None
    if not math.isfinite(value):
        raise RunDirError(f"{path}: key {key!r} is not finite")
    return value


def _read_run(run_dir: Path) -> tuple[dict, dict, pd.DataFrame]:
    if not run_dir.is_dir():
        raise RunDirError(f"run directory not found: {run_dir}")
    cfg_path = run_dir / "config.json"
    ts_path = run_dir / "timeseries.csv"
    for p in (cfg_path, ts_path):
        if not p.is_file():
            raise RunDirError(f"{run_dir}: missing {p.name}")
    cfg = _read_json(cfg_path)
    meta_path = run_dir / "meta.json"
    meta = _read_json(meta_path) if meta_path.is_file() else {}
    try:
        ts = pd.read_csv(ts_path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise RunDirError(f"{ts_path}: unreadable CSV ({exc})") from None
    if "t_s" not in ts.columns:
        raise RunDirError(f"{ts_path}: no 't_s' column")
    return cfg, meta, ts


def _front_columns(ts: pd.DataFrame) -> dict[str, str]:
    """Estimator name -> column, from the ``x_front_<name>_m`` columns."""
    cols = {}
    for col in ts.columns:
        m = _FRONT_COL.match(col)
        if m:
            cols[m.group("name")] = col
    return cols


# ----------------------------------------------------------------------------- JSON
def _jsonable(obj: Any) -> Any:
    """Recursively convert to JSON types; NaN/inf become None."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [_jsonable(v) for v in obj.tolist()]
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
def _front_metrics(T, Z, ref, a, n2, g) -> dict:
    res = {
        "front_error": M.front_error(T, Z, ref.x, ref.y),
        "arrival_time_error": M.arrival_time_error(T, Z, ref.x, ref.y),
        "best_time_shift": M.best_time_shift(T, Z, ref.x, ref.y),
    }
    shift = res["best_time_shift"]["shift"]
    res["best_time_shift"]["shift_s"] = (
        None if shift is None else float(martin_moyce_time_to_seconds(shift, a, n2, g))
    )
    return res


def _analytical(cfg: dict, t, fronts: dict[str, np.ndarray], a, H0, g) -> dict | None:
    case = str(cfg.get("case", ""))
    h1 = float(cfg.get("downstream_depth", 0.0) or 0.0)
    if not (h1 > 0 or case in ANALYTICAL_CASES):
        return None
    out: dict[str, Any] = {"h0_m": H0, "h1_m": h1, "x0_m": a, "by_estimator": {}}
    if h1 >= H0:
        out.update(model=None, reason=f"downstream depth {h1} >= column height {H0}")
        return out
    if h1 > 0:
        st = stoker_state(H0, h1, g)
        speed = st.S
        out.update(model="stoker", h2_m=st.h2, u2_m_per_s=st.u2)
    else:
        speed = 2.0 * math.sqrt(g * H0)
        out.update(model="ritter")
    out["front_speed_exact_m_per_s"] = speed
    t = np.asarray(t, dtype=float)
    if h1 > 0:
        x_exact = np.asarray(stoker_front_position(t, H0, h1, a, g), dtype=float)
    else:
        x_exact = np.asarray(ritter_front_position(t, H0, a, g), dtype=float)
    valid = np.isfinite(t)
    tank = cfg.get("tank_length")
    if tank is not None and float(tank) > a:
        valid &= x_exact <= float(tank)
        out["tank_length_m"] = float(tank)
    out["t_range_s"] = [float(t[valid].min()), float(t[valid].max())] if valid.any() else None
    for name, x in fronts.items():
        err = M.curve_error(t[valid], x[valid], t[valid], x_exact[valid], axis="t")
        ok = valid & np.isfinite(x)
        if ok.sum() >= 2 and np.ptp(t[ok]) > 0:
            slope = float(np.polyfit(t[ok], x[ok], 1)[0])
        else:
            slope = None
        out["by_estimator"][name] = {
            "x_rms_m": err["rms"],
            "x_max_abs_m": err["max_abs"],
            "x_bias_m": err["bias"],
            "Z_rms": None if err["rms"] is None else err["rms"] / a,
            "n_used": err["n_used"],
            "front_speed_fit_m_per_s": slope,
            "speed_ratio": None if slope is None else slope / speed,
            "reason": err["reason"],
        }
    return out


def _impact(cfg: dict, ts: pd.DataFrame) -> dict | None:
    """Force on the column and probe velocity against Yeh & Petroff (3D runs with a column
    or a probe); None when the run has neither record."""
    has_force = "obstacle_force_x_N" in ts.columns
    has_probe = "probe_u_m_per_s" in ts.columns
    if not (has_force or has_probe):
        return None
    why = impact.geometry_mismatch(cfg)
    if why is not None:
        return {"reason": f"not compared with Yeh & Petroff: {why}"}
    t = ts["t_s"].to_numpy(dtype=float)
    out: dict[str, Any] = {"reason": None}
    if has_force:
        ref = load_reference("yeh-petroff-force")
        out["force"] = {"reference": "yeh-petroff-force", "citation": ref.source,
                        **impact.force_metrics(t, ts["obstacle_force_x_N"].to_numpy(dtype=float),
                                               ref.x, ref.y)}
    if has_probe:
        ref = load_reference("yeh-petroff-velocity")
        out["velocity"] = {"reference": "yeh-petroff-velocity", "citation": ref.source,
                           **impact.velocity_metrics(t, ts["probe_u_m_per_s"].to_numpy(dtype=float),
                                                     ref.x, ref.y)}
    return out


def compare_run(run_dir, reference: str | None = None) -> dict:
    """Compute every applicable metric for a run and write ``metrics.json`` beside it.

    ``reference=None`` compares with the four Martin & Moyce front series and Table 6
    (each only where the run's n^2 matches); ``reference=NAME`` compares with that series
    only and raises :class:`ReferenceMismatchError` if its conventions do not match.
    Raises :class:`RunDirError` for a bad run directory and
    :class:`UnknownReferenceError` for an unknown name.
    """
    run_dir = Path(run_dir)
    cfg, meta, ts = _read_run(run_dir)
    cfg_path = run_dir / "config.json"
    a = _require_float(cfg, "column_width", cfg_path)
    H0 = _require_float(cfg, "column_height", cfg_path)
    g = float(cfg.get("gravity", G_DEFAULT))
    if a <= 0 or H0 <= 0 or g <= 0:
        raise RunDirError(f"{cfg_path}: column_width, column_height and gravity must be > 0")
    n2 = aspect_ratio_n2(H0, a)

    # which references
    if reference is None:
        front_names = list(FRONT_REFERENCES)
        height_names = [HEIGHT_REFERENCE]
        strict = False
    else:
        ref = load_reference(reference)  # UnknownReferenceError for a bad name
        if ref.quantity == "front":
            front_names, height_names = [reference], []
        elif ref.quantity == "height":
            front_names, height_names = [], [reference]
        else:
            raise ReferenceMismatchError(
                f"reference {reference!r} is a {ref.quantity} record; a run's "
                "timeseries.csv can be compared with front or height series only"
            )
        strict = True

    t = ts["t_s"].to_numpy(dtype=float)
    cols = _front_columns(ts)
    default = cfg.get("front_estimator") or meta.get("front_estimator")
    if not cols and "x_front_m" in ts.columns:
        cols = {str(default or "default"): "x_front_m"}
    fronts_x = {name: ts[col].to_numpy(dtype=float) for name, col in cols.items()}
    if default not in fronts_x and "x_front_m" in ts.columns:
        default = default or "default"
        fronts_x[str(default)] = ts["x_front_m"].to_numpy(dtype=float)

    T = martin_moyce_time(t, a, n2, g)
    fronts_Z = {name: front_position(x, a) for name, x in fronts_x.items()}

    result: dict[str, Any] = {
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
        "T_range": [float(np.nanmin(T)), float(np.nanmax(T))] if np.isfinite(T).any() else None,
        "conventions": {
            "T": "n t sqrt(g/a)", "Z": "x_front/a", "tau": "t sqrt(g/a)", "H": "eta/H0",
            "shift": "T_sim + shift; positive = simulation runs ahead of experiment",
            "differences": "simulation minus reference",
        },
        "front": {},
        "height": {},
        "skipped": {},
        "analytical": None,
        "estimator_spread": None,
        "summary": {},
    }

    for name in front_names:
        ref = load_reference(name)
        try:
            check_conventions(ref, n2)
        except ReferenceMismatchError as exc:
            if strict:
                raise
            result["skipped"][name] = str(exc)
            continue
        result["front"][name] = {
            "citation": ref.source,
            "n_points": len(ref),
            "by_estimator": {
                est: _front_metrics(T, Z, ref, a, n2, g) for est, Z in fronts_Z.items()
            },
        }

    for name in height_names:
        ref = load_reference(name)
        try:
            check_conventions(ref, n2)
        except ReferenceMismatchError as exc:
            if strict:
                raise
            result["skipped"][name] = str(exc)
            continue
        if "column_height_m" not in ts.columns:
            result["skipped"][name] = "timeseries.csv has no column_height_m column"
            continue
        tau = height_time(t, a, g)
        H = residual_height(ts["column_height_m"].to_numpy(dtype=float), H0)
        result["height"][name] = {
            "citation": ref.source,
            "height_error": M.height_error(tau, H, ref.x, ref.y),
        }

    result["analytical"] = _analytical(cfg, t, fronts_x, a, H0, g)
    result["impact"] = _impact(cfg, ts) if reference is None else None
    result["pressure"] = pressure.compare_probes(run_dir, cfg) if reference is None else None
    named = {k: v for k, v in fronts_Z.items() if k in cols}
    result["estimator_spread"] = M.estimator_spread(T, named)

    # headline numbers: default estimator vs the primary (or requested) front reference
    primary = reference if reference in result["front"] else (
        PRIMARY_FRONT_REFERENCE if PRIMARY_FRONT_REFERENCE in result["front"]
        else next(iter(result["front"]), None)
    )
    if primary is not None and default in result["front"][primary]["by_estimator"]:
        fm = result["front"][primary]["by_estimator"][default]
        result["summary"] = {
            "reference": primary,
            "estimator": default,
            "front_rms_Z": fm["front_error"]["rms"],
            "front_max_abs_Z": fm["front_error"]["max_abs"],
            "arrival_rms_T": fm["arrival_time_error"]["rms"],
            "best_shift_T": fm["best_time_shift"]["shift"],
            "best_shift_s": fm["best_time_shift"]["shift_s"],
            "front_rms_Z_shifted": fm["best_time_shift"]["rms_shifted"],
        }
    for name, hm in result["height"].items():
        result["summary"]["height_rms_H"] = hm["height_error"]["rms"]
    imp = result["impact"] or {}
    if "force" in imp:
        result["summary"].update({k: imp["force"].get(k) for k in (
            "peak_sim_N", "peak_exp_N", "peak_time_after_onset_sim_s",
            "peak_time_after_onset_exp_s", "quasi_steady_sim_N", "quasi_steady_exp_N")})
    if "velocity" in imp:
        result["summary"]["probe_rms_u_m_per_s"] = imp["velocity"].get("rms_m_per_s")
    result["summary"].update(pressure.summary(result["pressure"]))

    result = _jsonable(result)
    _write_json_atomic(run_dir / "metrics.json", result)
    return result


# ----------------------------------------------------------------------------- table
def _fmt(v, spec: str = ".3f", width: int = 8) -> str:
    if v is None:
        return "-".rjust(width)
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return str(v).rjust(width)
    return format(float(v), spec).rjust(width)


def format_table(metrics: dict) -> str:
    """A readable fixed-width table of a :func:`compare_run` result."""
    lines: list[str] = []
    default = metrics.get("default_estimator")
    n2 = metrics.get("n2")
    lines.append(
        f"run: {metrics.get('run_dir')}  case: {metrics.get('case')}  "
        f"n^2 = {_fmt(n2, '.3g', 0).strip()}  default estimator: {default}"
    )
    head = (f"{'reference':<28} {'estimator':<14} {'used':>7} {'T range':>13} "
            f"{'RMS dZ':>8} {'max|dZ|':>8} {'RMS dT':>8} {'shift T':>8} {'shift s':>8} "
            f"{'RMS dZ sh':>9}")
    front = metrics.get("front") or {}
    if front:
        lines.append("")
        lines.append("Front vs experiment (Z = x/a on the reference's T; shift > 0: "
                     "simulation ahead)")
        lines.append(head)
        lines.append("-" * len(head))
        for ref_name, block in front.items():
            for est, fm in block["by_estimator"].items():
                fe, ae, bs = fm["front_error"], fm["arrival_time_error"], fm["best_time_shift"]
                rng = fe.get("covered_range")
                rng_s = f"{rng[0]:.2f}-{rng[1]:.2f}" if rng else "-"
                mark = "*" if est == default else " "
                lines.append(
                    f"{ref_name:<28} {(est + mark):<14} "
                    f"{str(fe['n_used']) + '/' + str(fe['n_total']):>7} {rng_s:>13} "
                    f"{_fmt(fe['rms'])} {_fmt(fe['max_abs'])} {_fmt(ae['rms'])} "
                    f"{_fmt(bs['shift'])} {_fmt(bs.get('shift_s'), '.4f')} "
                    f"{_fmt(bs['rms_shifted'], '.3f', 9)}"
                )
                reason = fe.get("reason") or bs.get("reason")
                if reason:
                    lines.append(f"{'':<28}   note: {reason}")
    height = metrics.get("height") or {}
    if height:
        lines.append("")
        lines.append("Residual height vs experiment (H = eta/H0 on tau = t sqrt(g/a))")
        for ref_name, hm in height.items():
            he = hm["height_error"]
            lines.append(
                f"{ref_name:<28} used {he['n_used']}/{he['n_total']}  "
                f"RMS dH {_fmt(he['rms']).strip()}  max|dH| {_fmt(he['max_abs']).strip()}"
                + (f"  note: {he['reason']}" if he.get("reason") else "")
            )
    an = metrics.get("analytical")
    if an:
        lines.append("")
        lines.append(
            f"Analytical front ({an.get('model')}): exact speed "
            f"{_fmt(an.get('front_speed_exact_m_per_s')).strip()} m/s"
        )
        for est, em in (an.get("by_estimator") or {}).items():
            mark = "*" if est == default else " "
            lines.append(
                f"  {(est + mark):<14} RMS dx {_fmt(em['x_rms_m'], '.4f').strip()} m  "
                f"fitted speed {_fmt(em['front_speed_fit_m_per_s']).strip()} m/s  "
                f"ratio {_fmt(em['speed_ratio']).strip()}"
            )
    imp = metrics.get("impact")
    if imp:
        lines.append("")
        lines.append("Impact on the column vs Yeh & Petroff")
        if imp.get("reason"):
            lines.append(f"  {imp['reason']}")
        fo = imp.get("force")
        if fo:
            lines.append(f"  force, aligned by {fo['alignment']}:")
            lines.append(f"    {'':<22} {'simulation':>10} {'experiment':>10}")
            for label, ks, ke in (("onset [s, own clock]", "onset_sim_s", "onset_exp_s"),
                                  ("peak [N]", "peak_sim_N", "peak_exp_N"),
                                  ("peak after onset [s]", "peak_time_after_onset_sim_s",
                                   "peak_time_after_onset_exp_s"),
                                  ("quasi-steady [N]", "quasi_steady_sim_N",
                                   "quasi_steady_exp_N")):
                lines.append(f"    {label:<22} {_fmt(fo.get(ks), '.3f', 10)} "
                             f"{_fmt(fo.get(ke), '.3f', 10)}")
            if fo.get("reason"):
                lines.append(f"    note: {fo['reason']}")
        ve = imp.get("velocity")
        if ve:
            lines.append(f"  probe velocity, aligned by {ve['alignment']} "
                         f"(simulated arrival {_fmt(ve.get('arrival_sim_s'), '.3f', 0).strip()} s):")
            lines.append(f"    RMS du {_fmt(ve.get('rms_m_per_s')).strip()} m/s  "
                         f"max|du| {_fmt(ve.get('max_abs_m_per_s')).strip()} m/s"
                         + (f"  note: {ve['reason']}" if ve.get("reason") else ""))
    lines += pressure.format_lines(metrics.get("pressure"))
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
    """CLI entry: compare, print the table; 0 on success, 2 with a one-line error."""
    try:
        result = compare_run(run_dir, reference)
    except (RunDirError, UnknownReferenceError, ReferenceMismatchError,
            FileNotFoundError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"sphval compare: error: {msg}", file=sys.stderr)
        return 2
    print(format_table(result))
    return 0

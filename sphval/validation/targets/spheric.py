"""SPHERIC Test 2 (Kleefsman et al. 2005): pressures on the box and water heights, for the
case that declares ``pressure = "spheric-test2"`` (``spheric-test2-3d``: its tank, water,
box, sensors P1-P8 and gauges H1-H4 are the experiment's layout, x mirrored so that the
reservoir is at x = 0).

t in s, p in Pa. P1, P3: the first-impact peak (onset: first p > :data:`ONSET_PA`; peak
within :data:`IMPACT_WINDOW_S` of it) and its time, and the quasi-steady mean of p over
:data:`QUASI_STEADY_S` (the flow past the box after the impact, before the wave reflected
from the far wall comes back at about 2.3 s). H2, H4: RMS of H_sim - H_exp over the
simulated samples with t in :data:`LEVEL_WINDOW_S` (the part covered is reported).
Pressures are computed on the raw and on the low-pass filtered signal.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from ..pressure import (
    NO_SAMPLES,
    first_peak,
    lowpass,
    no_samples,
    rms_difference,
    window_mean,
)
from ..reference import load_reference
from . import sensors
from .base import RunInput, Target, declaring_case
from .table import short

NAME = "spheric-test2"
ONSET_PA = 1000.0
IMPACT_WINDOW_S = 0.2
QUASI_STEADY_S = (0.8, 2.0)
LEVEL_WINDOW_S = (0.0, 6.0)
#: The sensors and gauges compared (names in the data file's numbering).
COMPARED_SENSORS = ("P1", "P3")
COMPARED_LEVELS = ("H2", "H4")

#: the signals of each sensor: the point probe raw and filtered, and the wall sensor's two
#: estimators (the fluid's acceleration; the wall's, i.e. hydrostatic only)
SIGNALS = (("raw", ""), ("filtered", "_f"), ("wall", "_w"), ("wall_fixed", "_g"))
SUMMARY_KEYS = tuple(f"{n}_{k}{s}" for n in COMPARED_SENSORS
                     for k, s in (("peak_Pa", ""), ("peak_t_s", ""), ("peak_Pa", "_f"),
                                  ("peak_t_s", "_f"), ("peak_Pa", "_w"), ("peak_t_s", "_w"),
                                  ("peak_Pa", "_g"), ("peak_t_s", "_g"),
                                  ("peak_Pa", "_exp"), ("peak_t_s", "_exp"))
                     ) + tuple(f"{n}_rms_m{s}" for n in COMPARED_LEVELS for s in ("", "_depth"))

sensors.register_convention(
    "spheric",
    "t [s], p [Pa]; first impact: onset p > 1 kPa, peak within 0.2 s; quasi-steady "
    "mean over t in [0.8, 2.0] s; H2, H4: RMS of H_sim - H_exp over t in [0, 6] s")


def experiment_sensors() -> dict[str, tuple]:
    """The compared pressure sensors and their full positions, from the declaring case."""
    at = sensors.case_sensors(declaring_case(NAME, "pressure"))
    return {name: at[name] for name in COMPARED_SENSORS}


def experiment_levels() -> dict[str, tuple]:
    """The compared level gauges and their horizontal positions, from the declaring case."""
    at = sensors.case_levels(declaring_case(NAME, "pressure"))
    return {name: at[name] for name in COMPARED_LEVELS}


def compare_frame(cfg: dict, frame: pd.DataFrame) -> dict:
    """The sensors and gauges of a run's probes.csv ``frame`` against the experiment."""
    t = frame["t_s"].to_numpy(dtype=float)
    out: dict[str, Any] = {"experiment": NAME, "sensors": {}, "levels": {}, "skipped": {}}
    for name, want in experiment_sensors().items():
        col, why = sensors.find_sensor(cfg, frame, name, want)
        if col is None:
            out["skipped"][name] = why
            continue
        raw = frame[col].to_numpy(dtype=float)
        ref = load_reference(f"spheric-{name}")
        block: dict[str, Any] = {"missing_fraction": float(np.mean(~np.isfinite(raw)))}
        block["experiment"] = {"reference": f"spheric-{name}", "citation": ref.source,
                               **first_peak(ref.x, ref.y, ONSET_PA, IMPACT_WINDOW_S),
                               "quasi_steady_mean": window_mean(ref.x, ref.y, QUASI_STEADY_S)}
        signals = [("raw", raw), ("filtered", lowpass(t, raw))]  # missing as NaN: see pressure.py
        signals += list(sensors.wall_signals(frame, col, block).items())  # read on the face
        for kind, p in signals:
            qs = window_mean(t, p, QUASI_STEADY_S) if t[-1] >= QUASI_STEADY_S[1] - 1e-9 else None
            block[kind] = {**first_peak(t, p, ONSET_PA, IMPACT_WINDOW_S),
                           "quasi_steady_mean": qs}
            if qs is None:
                block[kind]["quasi_steady_reason"] = (
                    NO_SAMPLES if no_samples(p)
                    else f"run ends at t = {t[-1]:.3g} s, before {QUASI_STEADY_S[1]} s")
            sensors.differences(block[kind], block["experiment"], ("peak", "peak_time", "onset", "quasi_steady_mean"))
        out["sensors"][name] = block
    for name, at in experiment_levels().items():
        col = sensors.find_level(cfg, frame, at)
        if col is None:
            out["skipped"][name] = f"no level probe at {at} m (the case's frame)"
            continue
        ref = load_reference(f"spheric-{name}")
        out["levels"][name] = {"column": col, "x_m": at[0], "citation": ref.source,
                               **rms_difference(t, frame[col].to_numpy(dtype=float), ref.x, ref.y,
                                                LEVEL_WINDOW_S)}
        depth_col = sensors.depth_column(col)
        if depth_col in frame.columns:  # the integrated depth under the same gauge
            d = rms_difference(t, frame[depth_col].to_numpy(dtype=float), ref.x, ref.y,
                               LEVEL_WINDOW_S)
            out["levels"][name]["depth"] = {"column": depth_col, **d}
    out["t_range_s"] = [float(t[0]), float(t[-1])] if t.size else None
    return out


def applies(run: RunInput) -> bool:
    return run.reference is None and run.case.compare.pressure == NAME


def compare(run: RunInput) -> dict:
    """The ``pressure`` block of metrics.json."""
    return sensors.compare_probes_of(run, NAME, "pressure", compare_frame)


def summary(result: dict) -> dict:
    """P1, P3 peaks (raw; '_f' filtered; '_exp' the experiment) and the gauges' RMS."""
    block = result.get("pressure")
    if not block or block.get("reason") or block.get("experiment") != NAME:
        return {}
    out: dict[str, Any] = {}
    s = block.get("sensors", {})
    for name in COMPARED_SENSORS:
        if name in s:
            for kind, suffix in SIGNALS:
                if kind not in s[name]:
                    continue
                out[f"{name}_peak_Pa{suffix}"] = s[name][kind]["peak"]
                out[f"{name}_peak_t_s{suffix}"] = s[name][kind]["peak_time"]
            out[f"{name}_peak_Pa_exp"] = s[name]["experiment"]["peak"]
            out[f"{name}_peak_t_s_exp"] = s[name]["experiment"]["peak_time"]
    for name, lv in block.get("levels", {}).items():
        out[f"{name}_rms_m"] = lv["rms"]
        if "depth" in lv:
            out[f"{name}_rms_m_depth"] = lv["depth"]["rms"]
    return out


def lines(metrics: dict) -> list[str]:
    block = metrics.get("pressure")
    if not block or not (block.get("experiment") == NAME or (
            block.get("reason") and sensors.declared_pressure(metrics) == NAME)):
        return []
    out = sensors.head_lines(block)
    if block.get("reason"):
        return out
    conv = block.get("conventions", {})
    out.append(f"  convention: {conv.get('spheric')}")
    out.append(f"  {'sensor':<6} {'signal':<10} {'onset s':>8} {'peak Pa':>9} {'peak s':>7} "
               f"{'mean 0.8-2 s Pa':>16}")
    for name, b in block.get("sensors", {}).items():
        for kind in ("experiment", *(k for k, _ in SIGNALS)):
            if kind not in b:
                continue
            r = b[kind]
            out.append(f"  {name:<6} {kind:<10} {short(r.get('onset')):>8} "
                       f"{short(r.get('peak'), '.0f'):>9} {short(r.get('peak_time')):>7} "
                       f"{short(r.get('quasi_steady_mean'), '.0f'):>16}")
    for name, lv in block.get("levels", {}).items():
        cov = lv.get("covered")
        out.append(f"  {name} ({lv['column']}, x = {lv['x_m']} m): RMS dH {short(lv['rms'], '.4f')} m"
                   + (f" over t = {cov[0]:.2f}-{cov[1]:.2f} s" if cov else "")
                   + (f"; integrated depth {short(lv['depth']['rms'], '.4f')} m" if "depth" in lv
                      else ""))
    for name, why in block.get("skipped", {}).items():
        out.append(f"  skipped {name}: {why}")
    return out


TARGET = Target(NAME, ("pressure",), applies, compare, summary, lines)

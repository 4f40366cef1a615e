"""Lobovsky et al. (2014), H = 300 mm: impact pressures on the downstream wall, for the
case that declares ``pressure = "lobovsky-2014"`` (``lobovsky-2d``: its tank, water and
sensors 1-4 are the experiment's layout).

Axes: T = t sqrt(g/H) (:func:`~sphval.validation.nondim.impact_time`), P = p/(rho0 g H)
(:func:`~sphval.validation.nondim.impact_pressure`) with the run's rho0 and g, H = 0.3 m.
Sensor 2: the *band fraction* is the fraction of the simulated samples with T in
:data:`BAND_WINDOW_T` whose P lies inside the experiment's 2.5-97.5 % band (interpolated
linearly onto the simulated times). The *first impact* starts at the first sample with
P > :data:`ONSET_P` (the onset); its peak is the largest P within :data:`IMPACT_WINDOW_T`
of the onset in T, its *impulse* the integral of P dT over [onset, onset + 0.5]
(trapezoidal), each signal from its own onset. Sensors 1, 3, 4: the largest P over T in
:data:`BAND_WINDOW_T` and its T, against the digitised curve. Every metric is computed on
the raw and on the low-pass filtered signal (:func:`~sphval.validation.pressure.lowpass`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from ..nondim import G_DEFAULT, impact_pressure, impact_time
from ..pressure import band_fraction, first_peak, impulse, lowpass, peak
from ..reference import LOBOVSKY_H_M, load_reference
from . import sensors
from .base import RunInput, Target, declaring_case
from .table import short

NAME = "lobovsky-2014"
BAND_WINDOW_T = (2.0, 7.0)
ONSET_P = 0.1
IMPACT_WINDOW_T = 0.5
#: The sensors compared (names of the declaring case's pressure probes).
COMPARED = ("sensor1", "sensor2", "sensor3", "sensor4")
BAND_SENSOR = "sensor2"  # the sensor with the repeats' percentile band

#: the signals of each sensor: the point probe raw and filtered, and the wall sensor
SIGNALS = (("raw", ""), ("filtered", "_f"), ("wall", "_w"), ("wall_fixed", "_g"))
SUMMARY_KEYS = tuple(f"p2_{k}{s}" for _, s in SIGNALS for k in
                     ("band_fraction", "peak", "peak_T", "impulse")) + (
    "p2_peak_exp", "p2_peak_T_exp", "p2_impulse_exp") + tuple(
    f"p{n}_peak{s}" for n in (1, 3) for _, s in SIGNALS) + ("p1_peak_exp", "p3_peak_exp")

sensors.register_convention(
    "lobovsky",
    "T = t sqrt(g/H), P = p/(rho0 g H), H = 0.3 m; band fraction over T in [2.0, 7.0]; "
    "first impact: onset P > 0.1, peak within 0.5 in T, impulse = int P dT over "
    "[onset, onset + 0.5]; sensors 1, 3, 4: peak over T in [2.0, 7.0]")


def experiment_sensors() -> dict[str, tuple]:
    """The compared sensors and their positions, from the declaring case."""
    at = sensors.case_sensors(declaring_case(NAME, "pressure"))
    return {name: at[name] for name in COMPARED}


def compare_frame(cfg: dict, frame: pd.DataFrame) -> dict:
    """The sensors of a run's probes.csv ``frame`` against the experiment."""
    rho0 = float(cfg.get("rho0", 1000.0))
    g = float(cfg.get("gravity", G_DEFAULT))
    H = LOBOVSKY_H_M
    t = frame["t_s"].to_numpy(dtype=float)
    T = impact_time(t, H, g)
    out: dict[str, Any] = {"experiment": NAME, "sensors": {}, "skipped": {}}
    for name, want in experiment_sensors().items():
        col, why = sensors.find_sensor(cfg, frame, name, want)
        if col is None:
            out["skipped"][name] = why
            continue
        raw = frame[col].to_numpy(dtype=float)
        block: dict[str, Any] = {"missing_fraction": float(np.mean(~np.isfinite(raw)))}
        signals = {"raw": impact_pressure(raw, rho0, H, g),  # missing as NaN: see pressure.py
                   "filtered": impact_pressure(lowpass(t, raw), rho0, H, g)}
        for kind, wall in sensors.wall_signals(frame, col, block).items():  # read on the face
            signals[kind] = impact_pressure(wall, rho0, H, g)
        if name == BAND_SENSOR:
            lo = load_reference(f"lobovsky-{name}-p025")
            med = load_reference(f"lobovsky-{name}-median")
            hi = load_reference(f"lobovsky-{name}-p975")
            ref_peak = first_peak(med.x, med.y, ONSET_P, IMPACT_WINDOW_T)
            block["experiment"] = {
                "reference": f"lobovsky-{name}-median (band: p025-p975)", "citation": med.source,
                **ref_peak, "impulse": impulse(med.x, med.y, ref_peak["onset"], IMPACT_WINDOW_T)}
            for kind, P in signals.items():
                fp = first_peak(T, P, ONSET_P, IMPACT_WINDOW_T)
                block[kind] = {"band": band_fraction(T, P, lo.x, lo.y, hi.y, BAND_WINDOW_T),
                               **fp, "impulse": impulse(T, P, fp["onset"], IMPACT_WINDOW_T)}
                sensors.differences(block[kind], block["experiment"], ("peak", "peak_time", "impulse", "onset"))
        else:
            ref = load_reference(f"lobovsky-{name}")
            block["experiment"] = {"reference": f"lobovsky-{name}", "citation": ref.source,
                                   **peak(ref.x, ref.y, BAND_WINDOW_T)}
            for kind, P in signals.items():
                block[kind] = peak(T, P, BAND_WINDOW_T)
                sensors.differences(block[kind], block["experiment"], ("peak", "peak_time"))
        out["sensors"][name] = block
    out["T_range"] = [float(T[0]), float(T[-1])] if T.size else None
    return out


def applies(run: RunInput) -> bool:
    return run.reference is None and run.case.compare.pressure == NAME


def compare(run: RunInput) -> dict:
    """The ``pressure`` block of metrics.json."""
    return sensors.compare_probes_of(run, NAME, "pressure", compare_frame)


def summary(result: dict) -> dict:
    """Sensor 2's headline numbers (raw signal; '_f' = filtered)."""
    block = result.get("pressure")
    if not block or block.get("reason") or block.get("experiment") != NAME:
        return {}
    s = block.get("sensors", {})
    if BAND_SENSOR not in s:
        return {}
    b = s[BAND_SENSOR]
    out: dict[str, Any] = {}
    for kind, suffix in SIGNALS:
        if kind not in b:
            continue
        out[f"p2_band_fraction{suffix}"] = b[kind]["band"]["fraction"]
        out[f"p2_peak{suffix}"] = b[kind]["peak"]
        out[f"p2_peak_T{suffix}"] = b[kind]["peak_time"]
        out[f"p2_impulse{suffix}"] = b[kind]["impulse"]
    out["p2_peak_exp"] = b["experiment"]["peak"]
    out["p2_peak_T_exp"] = b["experiment"]["peak_time"]
    out["p2_impulse_exp"] = b["experiment"]["impulse"]
    for n in (1, 3):  # the other first-impact sensors' peaks
        other = s.get(f"sensor{n}")
        if other is None:
            continue
        for kind, suffix in SIGNALS:
            if kind in other:
                out[f"p{n}_peak{suffix}"] = other[kind]["peak"]
        out[f"p{n}_peak_exp"] = other["experiment"]["peak"]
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
    out.append(f"  convention: {conv.get('lobovsky')}")
    out.append(f"  {'sensor':<8} {'signal':<10} {'band':>6} {'onset T':>8} {'peak P':>7} "
               f"{'peak T':>7} {'impulse':>8}")
    for name, b in block.get("sensors", {}).items():
        e = b["experiment"]
        rows = [("exp", None, e.get("onset"), e.get("peak"), e.get("peak_time"), e.get("impulse"))]
        for kind, _ in SIGNALS:
            if kind not in b:
                continue
            r = b[kind]
            band = r.get("band", {}).get("fraction") if "band" in r else None
            rows.append((kind, band, r.get("onset"), r.get("peak"), r.get("peak_time"), r.get("impulse")))
        for kind, band, on, pk, pt, imp in rows:
            out.append(f"  {name:<8} {kind:<10} {short(band, '.3f'):>6} {short(on, '.3f'):>8} "
                       f"{short(pk, '.3f'):>7} {short(pt, '.3f'):>7} {short(imp, '.3f'):>8}")
        out.append(f"  {name:<8} missing (dry) samples: {short(b['missing_fraction'], '.1%')}")
        band = b["raw"].get("band") or {}
        if band.get("reason"):
            out.append(f"  {name:<8} note: {band['reason']}")
    for name, why in block.get("skipped", {}).items():
        out.append(f"  skipped {name}: {why}")
    return out


TARGET = Target(NAME, ("pressure",), applies, compare, summary, lines)

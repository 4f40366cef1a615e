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

Sensors 1-4, *first peak against the spread*: the first-impact peak of each signal (onset
P > :data:`ONSET_P`, the largest P within :data:`IMPACT_WINDOW_T`) against Table 2's range
[p025, p975] of the peak over the experiment's 100 repetitions (``lobovsky-peaks-*``): a
verdict ``within`` / ``below`` / ``above`` and the distance to the range in rho g H
(:func:`~sphval.validation.pressure.range_verdict`). One run is one sample of that
distribution, so this is the primary test; the comparison with the peak of the median (or
digitised) curve stays as a secondary number. The signal ``protocol`` is the declared sensor
protocol (:data:`PROTOCOL_SIGNAL` low-passed at :data:`PROTOCOL_LOWPASS_HZ`; the argument is
in docs/scheme.md), and ``sensitivity`` gives its first peak over :data:`SENSITIVITY_HZ`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from ..nondim import G_DEFAULT, impact_pressure, impact_time
from ..pressure import (
    band_fraction,
    first_peak,
    impulse,
    lowpass,
    mean_excess,
    peak,
    range_verdict,
)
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

#: The declared sensor protocol (docs/scheme.md, "The declared sensor protocol"): the wall
#: sensor's reading on the face in Adami's fixed-wall form (``pwallg_``, face-averaged over
#: ``pressure_sensor_size`` as the run was made), low-passed by a zero-phase Butterworth of
#: this order at this cut-off.
PROTOCOL_SIGNAL = "wall_fixed"
PROTOCOL_LOWPASS_HZ = 1000.0
PROTOCOL_ORDER = 4
#: the cut-offs of the protocol's sensitivity band [Hz] (the same reading, the same filter)
SENSITIVITY_HZ = (200.0, 500.0, 1000.0, 2000.0, 5000.0)
#: the Table 2 series (first-impact peak over the 100 repetitions), by statistic
PEAK_STATS = {"median": "lobovsky-peaks-median", "p025": "lobovsky-peaks-p025",
              "p975": "lobovsky-peaks-p975"}

#: the signals of each sensor: the point probe raw and filtered, the wall sensor (both
#: estimators, raw) and the declared protocol
SIGNALS = (("raw", ""), ("filtered", "_f"), ("wall", "_w"), ("wall_fixed", "_g"),
           ("protocol", "_p"))
#: the summary keys of the first peak against Table 2's range, per sensor and signal
RANGE_KEYS = tuple(f"p{n}_{k}{s}" for n in (1, 2, 3, 4) for _, s in SIGNALS for k in
                   ("first_peak", "peak_verdict", "peak_in_range", "peak_range_distance")) + tuple(
    f"p{n}_{k}" for n in (1, 2, 3, 4) for k in
    ("peak_median", "peak_p025", "peak_p975", "peak_sens_min", "peak_sens_max"))
SUMMARY_KEYS = tuple(f"p2_{k}{s}" for _, s in SIGNALS for k in
                     ("band_fraction", "plateau_excess", "peak", "peak_T", "impulse")) + (
    "p2_peak_exp", "p2_peak_T_exp", "p2_impulse_exp") + tuple(
    f"p{n}_peak{s}" for n in (1, 3) for _, s in SIGNALS) + ("p1_peak_exp", "p3_peak_exp") + RANGE_KEYS

sensors.register_convention(
    "lobovsky",
    "T = t sqrt(g/H), P = p/(rho0 g H), H = 0.3 m; band fraction over T in [2.0, 7.0]; "
    "first impact: onset P > 0.1, peak within 0.5 in T, impulse = int P dT over "
    "[onset, onset + 0.5]; sensors 1, 3, 4: peak over T in [2.0, 7.0]; sensors 1-4: the "
    "first-impact peak (the same onset and window) against Table 2's 2.5-97.5 % range of the "
    "peak over 100 repetitions (verdict within/below/above, distance in rho g H); the "
    f"protocol: the {PROTOCOL_SIGNAL} wall sensor (read on the face), zero-phase "
    f"{PROTOCOL_ORDER}th-order Butterworth at "
    f"{PROTOCOL_LOWPASS_HZ:g} Hz; its sensitivity over {', '.join(f'{f:g}' for f in SENSITIVITY_HZ)} Hz")


def table2(sensor: str) -> dict[str, float]:
    """Table 2's median, p025 and p975 of the first-impact peak of ``sensor`` ("sensor1" ...
    "sensor4") in rho g H (``lobovsky-peaks-*``)."""
    k = int(sensor.removeprefix("sensor"))
    out = {}
    for stat, name in PEAK_STATS.items():
        ref = load_reference(name)
        hit = np.flatnonzero(ref.x == k)
        if hit.size != 1:
            raise ValueError(f"{name}: {hit.size} rows for sensor {k}, expected 1")
        out[stat] = float(ref.y[hit[0]])
    return out


def _nyquist_ok(t: np.ndarray, cutoff_hz: float) -> bool:
    """True when a cut-off lies below the Nyquist frequency of the samples ``t`` [s] (the
    filter does something); :func:`~sphval.validation.pressure.lowpass` otherwise returns the
    signal unchanged."""
    return t.size > 1 and cutoff_hz < 0.5 / float(np.median(np.diff(t)))


def score_first_peak(T, P, rng: dict) -> dict:
    """The first-impact peak of (T, P) and its verdict against ``rng`` (:func:`table2`)."""
    fp = first_peak(T, P, ONSET_P, IMPACT_WINDOW_T)
    v = range_verdict(fp["peak"], rng["p025"], rng["p975"])
    return {"onset": fp["onset"], "peak": fp["peak"], "peak_time": fp["peak_time"],
            "verdict": v["verdict"], "distance": v["distance"],
            "reason": fp["reason"] or v["reason"]}


def sensitivity(t, T, wall_pa, rho0: float, g: float, rng: dict, size: float) -> dict:
    """The protocol's first peak (and verdict) under each cut-off of :data:`SENSITIVITY_HZ`
    (those at or above the samples' Nyquist frequency are left out and listed), and the size
    range, which post-processing cannot cover."""
    used, peaks, verdicts, skipped = [], [], [], []
    for f in SENSITIVITY_HZ:
        if not _nyquist_ok(t, f):
            skipped.append(f)
            continue
        r = score_first_peak(T, impact_pressure(lowpass(t, wall_pa, f, PROTOCOL_ORDER),
                                                rho0, LOBOVSKY_H_M, g), rng)
        used.append(f)
        peaks.append(r["peak"])
        verdicts.append(r["verdict"])
    known = [p for p in peaks if p is not None]
    return {"signal": PROTOCOL_SIGNAL, "filters_hz": used, "peaks": peaks, "verdicts": verdicts,
            "min": min(known) if known else None, "max": max(known) if known else None,
            "above_nyquist_hz": skipped,
            "sizes": (f"not covered: read at pressure_sensor_size = {size:g} m as the run was "
                      "made; other face sizes need other runs")}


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
        walls = sensors.wall_signals(frame, col, block)
        for kind, wall in walls.items():  # read on the face
            signals[kind] = impact_pressure(wall, rho0, H, g)
        rng = table2(name)
        if PROTOCOL_SIGNAL in walls:  # a run written before the wall sensor has no protocol
            signals["protocol"] = impact_pressure(
                lowpass(t, walls[PROTOCOL_SIGNAL], PROTOCOL_LOWPASS_HZ, PROTOCOL_ORDER), rho0, H, g)
            block["sensitivity"] = sensitivity(t, T, walls[PROTOCOL_SIGNAL], rho0, g, rng,
                                               float(cfg.get("pressure_sensor_size", 0.0)))
        block["range"] = {"reference": "lobovsky-peaks-median/-p025/-p975 (Table 2)", **rng,
                          "protocol_filter_applied": _nyquist_ok(t, PROTOCOL_LOWPASS_HZ)}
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
                               "plateau": mean_excess(T, P, med.x, med.y, BAND_WINDOW_T),
                               **fp, "impulse": impulse(T, P, fp["onset"], IMPACT_WINDOW_T)}
                sensors.differences(block[kind], block["experiment"], ("peak", "peak_time", "impulse", "onset"))
        else:
            ref = load_reference(f"lobovsky-{name}")
            block["experiment"] = {"reference": f"lobovsky-{name}", "citation": ref.source,
                                   **peak(ref.x, ref.y, BAND_WINDOW_T)}
            for kind, P in signals.items():
                block[kind] = peak(T, P, BAND_WINDOW_T)
                sensors.differences(block[kind], block["experiment"], ("peak", "peak_time"))
        for kind, P in signals.items():
            block[kind]["first"] = score_first_peak(T, P, rng)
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
    out: dict[str, Any] = range_summary(s)
    if BAND_SENSOR not in s:
        return out
    b = s[BAND_SENSOR]
    for kind, suffix in SIGNALS:
        if kind not in b:
            continue
        out[f"p2_band_fraction{suffix}"] = b[kind]["band"]["fraction"]
        out[f"p2_plateau_excess{suffix}"] = b[kind].get("plateau", {}).get("mean_excess")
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


def range_summary(sensors_block: dict) -> dict:
    """The first peaks against Table 2's range, per sensor and signal (:data:`RANGE_KEYS`).
    A block written before the range existed (no ``range``, no ``first``) gives none of
    its keys: such a run is rescored from its probes.csv by the current analysis."""
    out: dict[str, Any] = {}
    for n in (1, 2, 3, 4):
        b = sensors_block.get(f"sensor{n}")
        if not b or "range" not in b:
            continue
        rng = b["range"]
        out[f"p{n}_peak_median"] = rng.get("median")
        out[f"p{n}_peak_p025"] = rng.get("p025")
        out[f"p{n}_peak_p975"] = rng.get("p975")
        for kind, suffix in SIGNALS:
            first = (b.get(kind) or {}).get("first")
            if first is None:
                continue
            out[f"p{n}_first_peak{suffix}"] = first["peak"]
            out[f"p{n}_peak_verdict{suffix}"] = first["verdict"]
            out[f"p{n}_peak_in_range{suffix}"] = (None if first["verdict"] is None
                                                  else first["verdict"] == "within")
            out[f"p{n}_peak_range_distance{suffix}"] = first["distance"]
        sens = b.get("sensitivity")
        if sens is not None:
            out[f"p{n}_peak_sens_min"] = sens.get("min")
            out[f"p{n}_peak_sens_max"] = sens.get("max")
    return out


def _range_lines(block: dict) -> list[str]:
    """The compare table's rows of the first peaks against Table 2's range."""
    out = [f"  first peak against Table 2's 2.5-97.5 % range of 100 repetitions (rho g H); "
           f"protocol: {PROTOCOL_SIGNAL} sensor, {PROTOCOL_LOWPASS_HZ:g} Hz low-pass",
           f"  {'sensor':<8} {'signal':<10} {'peak P':>7} {'median':>7} {'p025':>6} {'p975':>6} "
           f"{'verdict':>8} {'distance':>8}"]
    for name, b in block.get("sensors", {}).items():
        rng = b.get("range")
        if rng is None:
            continue
        for kind, _ in SIGNALS:
            first = (b.get(kind) or {}).get("first")
            if first is None:
                continue
            out.append(f"  {name:<8} {kind:<10} {short(first['peak'], '.3f'):>7} "
                       f"{short(rng['median'], '.3f'):>7} {short(rng['p025'], '.3f'):>6} "
                       f"{short(rng['p975'], '.3f'):>6} {first['verdict'] or '-':>8} "
                       f"{short(first['distance'], '.3f'):>8}")
        sens = b.get("sensitivity")
        if sens is not None:
            cells = ", ".join(f"{f:g} Hz {short(p, '.2f')}" for f, p in
                              zip(sens["filters_hz"], sens["peaks"], strict=True))
            out.append(f"  {name:<8} protocol sensitivity: {cells}; sizes {sens['sizes']}")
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
    out += _range_lines(block)
    for name, why in block.get("skipped", {}).items():
        out.append(f"  skipped {name}: {why}")
    return out


TARGET = Target(NAME, ("pressure",), applies, compare, summary, lines)

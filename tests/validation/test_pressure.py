"""Impact-pressure and level metrics (sphval.validation.pressure) on synthetic signals, and
their use in compare on synthetic run directories."""

import json

import numpy as np
import pandas as pd
import pytest

from sphval.solver.setup import resolve
from sphval.validation import compare as C
from sphval.validation import pressure as PM
from sphval.validation.nondim import (impact_pressure, impact_pressure_to_pascal, impact_time,
                                      impact_time_to_seconds)
from sphval.validation.reference import load_reference


def test_impact_axes_roundtrip():
    assert impact_time(1.25, 0.3, 9.81) == pytest.approx(1.25 * np.sqrt(9.81 / 0.3))
    assert impact_time_to_seconds(impact_time(0.7, 0.3), 0.3) == pytest.approx(0.7)
    assert impact_pressure(2943.0, 1000.0, 0.3, 9.81) == pytest.approx(1.0)
    assert impact_pressure_to_pascal(1.0, 1000.0, 0.3, 9.81) == pytest.approx(2943.0)


def _pulse(T, onset, peak, rise=0.1, decay=0.3, plateau=0.5):
    s = T - onset
    up = np.clip(s / rise, 0, 1) * peak
    down = plateau + (peak - plateau) * np.exp(-np.clip(s - rise, 0, None) / decay)
    return np.where(s < 0, 0.0, np.where(s < rise, up, down))


def test_first_peak_onset_and_impulse_of_a_pulse():
    T = np.linspace(0, 7, 70001)
    P = _pulse(T, 2.5, 2.0)
    fp = PM.first_peak(T, P, 0.1, 0.5)
    assert fp["onset"] == pytest.approx(2.5 + 0.1 * 0.1 / 2.0, abs=2e-4)
    assert fp["peak"] == pytest.approx(2.0, rel=1e-6)
    assert fp["peak_time"] == pytest.approx(2.6, abs=2e-4)
    # impulse of a pure triangle-free plateau: integral of 1 over 0.5 = 0.5
    assert PM.impulse(T, np.ones_like(T), 1.0, 0.5) == pytest.approx(0.5, rel=1e-9)
    assert PM.impulse(T, P, None, 0.5) is None
    assert PM.impulse(T, P, 6.8, 0.5) is None  # the signal ends before the window does
    assert PM.first_peak(T[T < 2.7], P[T < 2.7], 0.1, 0.5)["reason"]  # incomplete window flagged
    assert PM.first_peak(T, np.zeros_like(T), 0.1, 0.5)["peak"] is None


def test_first_peak_ignores_a_later_larger_peak():
    T = np.linspace(0, 7, 7001)
    P = _pulse(T, 2.5, 1.0) + _pulse(T, 5.0, 3.0, plateau=0.0)
    assert PM.first_peak(T, P, 0.1, 0.5)["peak"] == pytest.approx(1.0, rel=1e-3)
    assert PM.peak(T, P, (2.0, 7.0))["peak"] == pytest.approx(3.5, rel=1e-2)


def test_band_fraction_inside_outside_and_missing_as_zero():
    Tr = np.linspace(0, 7.15, 1000)
    lo, hi = np.full_like(Tr, -0.1), np.full_like(Tr, 0.1)
    T = np.linspace(0, 7, 701)
    P = np.where(T < 4.5, 0.0, 1.0)  # inside up to 4.5, outside after
    bf = PM.band_fraction(T, P, Tr, lo, hi, (2.0, 7.0))
    sel = (T >= 2.0) & (T <= 7.0)
    assert bf["fraction"] == pytest.approx(np.mean(T[sel] < 4.5))
    assert bf["covered_T"] == [2.0, 7.0]
    P2 = np.where(T < 4.5, np.nan, 1.0)  # dry at first: missing reads 0, inside the band
    assert PM.band_fraction(T, P2, Tr, lo, hi, (2.0, 7.0))["fraction"] == bf["fraction"]
    P3 = np.full_like(T, np.nan)  # no sample at all (issue 30): no fraction, not 1.0
    none = PM.band_fraction(T, P3, Tr, lo, hi, (2.0, 7.0))
    assert none["fraction"] is None and none["reason"] == PM.NO_SAMPLES
    assert PM.band_fraction(T[:100], P[:100], Tr, lo, hi, (2.0, 7.0))["fraction"] is None


def test_mean_excess_is_the_mean_offset_from_the_median_in_the_window():
    Tr = np.linspace(0, 7.15, 1000)
    med = 0.5 + 0.01 * Tr  # a sloping median: interpolated, not taken as a constant
    T = np.linspace(0, 7, 701)
    P = 0.5 + 0.01 * T + np.where(T < 4.5, 0.3, -0.1)
    got = PM.mean_excess(T, P, Tr, med, (2.0, 7.0))
    sel = (T >= 2.0) & (T <= 7.0)
    assert got["mean_excess"] == pytest.approx(np.mean(np.where(T[sel] < 4.5, 0.3, -0.1)))
    assert got["n_used"] == int(sel.sum()) and got["whole_window"] and got["reason"] is None
    part = PM.mean_excess(T[:400], P[:400], Tr, med, (2.0, 7.0))  # ends at T = 3.99
    assert not part["whole_window"] and "covers T = 2.00-3.99" in part["reason"]
    dry = np.where(T < 4.5, np.nan, P)  # missing reads 0, as in band_fraction
    want = np.mean(np.where(T[sel] < 4.5, 0.0, P[sel]) - (0.5 + 0.01 * T[sel]))
    assert PM.mean_excess(T, dry, Tr, med, (2.0, 7.0))["mean_excess"] == pytest.approx(want)
    none = PM.mean_excess(T, np.full_like(T, np.nan), Tr, med, (2.0, 7.0))
    assert none["mean_excess"] is None and none["reason"] == PM.NO_SAMPLES
    assert PM.mean_excess(T[:100], P[:100], Tr, med, (2.0, 7.0))["mean_excess"] is None


def test_lowpass_keeps_slow_and_removes_fast():
    t = np.arange(0, 1.0, 1 / 2000)
    slow = np.sin(2 * np.pi * 5 * t)
    fast = 0.5 * np.sin(2 * np.pi * 800 * t)
    out = PM.lowpass(t, slow + fast, 200.0)
    inner = slice(200, -200)
    assert np.max(np.abs(out[inner] - slow[inner])) < 0.01
    # zero phase: the filtered slow signal's peak stays where it was
    assert abs(t[np.argmax(out[:400])] - t[np.argmax(slow[:400])]) <= 1 / 2000
    np.testing.assert_array_equal(PM.lowpass(t, np.where(t > 0.5, np.nan, 1.0), 5000.0),
                                  np.where(t > 0.5, 0.0, 1.0))  # cut-off above Nyquist: unchanged


def test_rms_difference_and_window_mean():
    t = np.linspace(0, 8, 801)
    ref_t = np.linspace(0, 7.4, 741)
    r = PM.rms_difference(t, np.full_like(t, 0.3), ref_t, np.full_like(ref_t, 0.1), (0.0, 6.0))
    assert r["rms"] == pytest.approx(0.2)
    assert r["covered"] == [0.0, 6.0]
    assert PM.window_mean(t, t, (1.0, 3.0)) == pytest.approx(2.0)
    assert PM.window_mean(t, t, (9.0, 10.0)) is None


# ----------------------------------------------------------------------------- compare
def _run_dir(tmp_path, case, frame, overrides=None):
    cfg = resolve(case, overrides or {})
    d = tmp_path / case
    d.mkdir()
    (d / "config.json").write_text(cfg.to_json())
    pd.DataFrame({"t_s": frame.t_s, "x_front_m": np.nan}).to_csv(d / "timeseries.csv", index=False)
    frame.to_csv(d / "probes.csv", index=False)
    return d, cfg


def test_compare_lobovsky_with_the_experiment_median_itself(tmp_path):
    """A simulated sensor 2 that *is* the experiment's median lies inside the band (nearly)
    everywhere and reproduces its first peak, time and impulse."""
    med = load_reference("lobovsky-sensor2-median")
    cfg = resolve("lobovsky-2d")
    t = np.arange(0, cfg.t_end, 1 / cfg.probe_rate)
    T = impact_time(t, 0.3, cfg.gravity)
    p2 = impact_pressure_to_pascal(np.interp(T, med.x, med.y), cfg.rho0, 0.3, cfg.gravity)
    frame = pd.DataFrame({"t_s": t, "p_sensor1_Pa": 0.0, "p_sensor2_Pa": p2,
                          "p_sensor3_Pa": np.nan, "p_sensor4_Pa": 0.0})
    d, _ = _run_dir(tmp_path, "lobovsky-2d", frame)
    m = C.compare_run(d)
    s2 = m["pressure"]["sensors"]["sensor2"]
    assert s2["raw"]["band"]["fraction"] > 0.98
    assert abs(s2["raw"]["plateau"]["mean_excess"]) < 0.02  # rho g H: it is the median
    assert s2["raw"]["peak"] == pytest.approx(s2["experiment"]["peak"], abs=0.01)
    dT = impact_time(1 / cfg.probe_rate, 0.3, cfg.gravity)  # one sample
    assert s2["raw"]["peak_time"] == pytest.approx(s2["experiment"]["peak_time"], abs=dT)
    assert s2["raw"]["impulse"] == pytest.approx(s2["experiment"]["impulse"], rel=0.01)
    assert s2["experiment"]["peak"] == pytest.approx(1.871, abs=1e-3)  # the data header's value
    assert s2["experiment"]["peak_time"] == pytest.approx(2.599, abs=1e-3)
    assert m["pressure"]["sensors"]["sensor3"]["missing_fraction"] == 1.0
    assert m["summary"]["p2_band_fraction"] == s2["raw"]["band"]["fraction"]
    assert "p2_band_fraction_f" in m["summary"]  # the filtered signal beside the raw one
    assert m["summary"]["p2_plateau_excess"] == s2["raw"]["plateau"]["mean_excess"]
    assert json.loads((d / "metrics.json").read_text())["pressure"]["conventions"]["filter"]
    text = C.format_table(m)
    assert "Impact pressures" in text and "Butterworth" in text


def test_compare_lobovsky_scores_both_wall_estimators_side_by_side(tmp_path):
    """A run with ``pwall_`` and ``pwallg_`` columns gets a ``wall`` and a ``wall_fixed``
    signal per sensor, each peak that of its own column (summary keys ``_w`` and ``_g``);
    a run written before ``pwallg_`` existed is scored without it."""
    med = load_reference("lobovsky-sensor2-median")
    cfg = resolve("lobovsky-2d")
    t = np.arange(0, cfg.t_end, 1 / cfg.probe_rate)
    T = impact_time(t, 0.3, cfg.gravity)
    p2 = impact_pressure_to_pascal(np.interp(T, med.x, med.y), cfg.rho0, 0.3, cfg.gravity)
    cols = {"t_s": t}
    for n in (1, 2, 3, 4):
        cols[f"p_sensor{n}_Pa"] = p2
    for n in (1, 2, 3, 4):
        cols[f"pwall_sensor{n}_Pa"] = 3.0 * p2
    for n in (1, 2, 3, 4):
        cols[f"pwallg_sensor{n}_Pa"] = 1.5 * p2
    d, _ = _run_dir(tmp_path, "lobovsky-2d", pd.DataFrame(cols))
    m = C.compare_run(d)
    s2 = m["pressure"]["sensors"]["sensor2"]
    assert s2["wall"]["peak"] == pytest.approx(3.0 * s2["raw"]["peak"], rel=1e-9)
    assert s2["wall_fixed"]["peak"] == pytest.approx(1.5 * s2["raw"]["peak"], rel=1e-9)
    assert m["summary"]["p2_peak_g"] == s2["wall_fixed"]["peak"]
    assert m["summary"]["p3_peak_g"] == pytest.approx(1.5 * m["summary"]["p3_peak"], rel=1e-9)
    assert "wall_fixed" in C.format_table(m)
    old = tmp_path / "old"
    old.mkdir()
    frame = pd.DataFrame({k: v for k, v in cols.items() if not k.startswith("pwallg_")})
    d2, _ = _run_dir(old, "lobovsky-2d", frame)
    m2 = C.compare_run(d2)
    assert "wall_fixed" not in m2["pressure"]["sensors"]["sensor2"]
    assert "p2_peak_g" not in m2["summary"] and "p2_peak_w" in m2["summary"]


def test_compare_lobovsky_checks_the_sensor_position(tmp_path):
    frame = pd.DataFrame({"t_s": [0.0, 0.001], "p_sensor2_Pa": [0.0, 0.0]})
    d, _ = _run_dir(tmp_path, "lobovsky-2d", frame,
                    {"pressure_probes": "sensor2:1.61:0.05"})
    m = C.compare_run(d)
    assert "sensor2" in m["pressure"]["skipped"]
    assert "sensor2" not in m["pressure"]["sensors"]


def test_compare_undeclared_case_or_changed_geometry_is_not_compared(tmp_path):
    frame = pd.DataFrame({"t_s": [0.0, 0.001], "p_a_Pa": [1.0, 1.0]})
    d, _ = _run_dir(tmp_path, "hydrostatic-tank", frame, {"pressure_probes": "a:0.2:0.05"})
    m = C.compare_run(d)
    assert m["pressure"]["reason"].startswith("the case declares no pressure experiment")
    frame = pd.DataFrame({"t_s": [0.0, 0.001], "p_sensor2_Pa": [1.0, 1.0]})
    d, _ = _run_dir(tmp_path, "lobovsky-2d", frame, {"column_height": 0.2})
    m = C.compare_run(d)
    assert m["pressure"]["reason"] == ("not compared with lobovsky-2014: column_height = 0.2 "
                                       "(the experiment: 0.3)")


def test_compare_spheric_with_the_experiment_itself(tmp_path):
    p1 = load_reference("spheric-P1")
    h2 = load_reference("spheric-H2")
    h4 = load_reference("spheric-H4")
    cfg = resolve("spheric-test2-3d")
    t = np.arange(0, cfg.t_end + 1e-9, 1 / cfg.probe_rate)
    frame = pd.DataFrame({"t_s": t, "p_P1_Pa": np.interp(t, p1.x, p1.y), "p_P3_Pa": 0.0,
                          "level_1_m": 0.0, "level_2_m": np.interp(t, h2.x, h2.y) + 0.01,
                          "level_3_m": 0.0, "level_4_m": np.interp(t, h4.x, h4.y)})
    d, _ = _run_dir(tmp_path, "spheric-test2-3d", frame)
    m = C.compare_run(d)
    P1 = m["pressure"]["sensors"]["P1"]
    assert P1["raw"]["peak"] == pytest.approx(P1["experiment"]["peak"], rel=0.02)
    assert P1["raw"]["peak_time"] == pytest.approx(0.415, abs=2e-3)
    assert P1["raw"]["quasi_steady_mean"] == pytest.approx(P1["experiment"]["quasi_steady_mean"], rel=0.01)
    assert P1["filtered"]["peak"] < P1["raw"]["peak"]  # the filter lowers a sharp peak
    assert m["pressure"]["levels"]["H2"]["rms"] == pytest.approx(0.01, abs=1e-3)
    assert m["pressure"]["levels"]["H4"]["rms"] < 1e-3
    assert m["pressure"]["levels"]["H2"]["covered"][1] == pytest.approx(cfg.t_end)

import json
import math

import numpy as np
import pandas as pd
import pytest

from sphval.validation import compare as C
from sphval.validation.reference import ReferenceMismatchError, UnknownReferenceError, data_dir

G = 9.81


def _table(name, xcol, ycol):
    df = pd.read_csv(data_dir() / "martin_moyce_1952" / name, comment="#")
    return df[xcol].to_numpy(float), df[ycol].to_numpy(float)


T2, Z2 = _table("front_n2-2_table2.csv", "T", "Z")
TAU6, H6 = _table("height_n2-2_table6.csv", "tau", "H")
# the experimental curve with its initial point, as a piecewise-linear function
T2_full, Z2_full = np.r_[0.0, T2], np.r_[1.0, Z2]


def _z_exp(T):
    """Table 2 front curve, extended linearly beyond the last point (test data only)."""
    T = np.asarray(T, float)
    slope = (Z2_full[-1] - Z2_full[-2]) / (T2_full[-1] - T2_full[-2])
    return np.where(T <= T2_full[-1], np.interp(T, T2_full, Z2_full),
                    Z2_full[-1] + slope * (T - T2_full[-1]))


def _write_run(path, cfg, ts, meta=None):
    path.mkdir(parents=True, exist_ok=True)
    (path / "config.json").write_text(json.dumps(cfg))
    pd.DataFrame(ts).to_csv(path / "timeseries.csv", index=False)
    if meta is not None:
        (path / "meta.json").write_text(json.dumps(meta))
    return path


def _dry_bed_1_run(path, shift_T=0.2, a=0.1, H0=0.2, t_end=0.28):
    """Synthetic dry-bed-1 run whose front is Table 2 running ahead by shift_T."""
    n = math.sqrt(H0 / a)
    t = np.linspace(0.0, t_end, 2801)
    T = n * t * math.sqrt(G / a)  # written out here, independent of sphval.validation.nondim
    x = a * _z_exp(T + shift_T)
    tau = t * math.sqrt(G / a)
    eta = H0 * np.interp(tau, np.r_[0.0, TAU6], np.r_[1.0, H6])
    ts = {
        "t_s": t, "step": np.arange(t.size), "x_front_m": x,
        "x_front_max_m": x + 0.05 * a, "x_front_main_body_m": x,
        "x_front_interpolated_m": x - 0.02 * a, "column_height_m": eta,
    }
    cfg = {"case": "dry-bed-1", "column_width": a, "column_height": H0,
           "downstream_depth": 0.0, "gravity": G, "dx": 0.0025, "tank_length": 1.0,
           "front_estimator": "main_body"}
    return _write_run(path, cfg, ts, meta={"status": "completed", "front_estimator": "main_body"})


def test_compare_recovers_known_shift(tmp_path):
    run = _dry_bed_1_run(tmp_path / "run", shift_T=0.2)
    m = C.compare_run(run)
    assert m["default_estimator"] == "main_body"
    assert m["n2"] == pytest.approx(2.0)
    assert set(m["front"]) == {"martin-moyce-table2", "martin-moyce-fig3-long",
                               "martin-moyce-lethe", "martin-moyce-koshizuka-oka"}
    fm = m["front"]["martin-moyce-table2"]["by_estimator"]["main_body"]
    bs = fm["best_time_shift"]
    assert bs["shift"] == pytest.approx(0.2, abs=3e-3)
    assert bs["shift_s"] == pytest.approx(0.2 / 14.007, abs=3e-4)
    assert bs["rms_shifted"] < 5e-3
    # unshifted error known independently: Z_exp(T + 0.2) - Z_exp(T) at the table's T
    expected = math.sqrt(np.mean((_z_exp(T2 + 0.2) - Z2) ** 2))
    assert fm["front_error"]["rms"] == pytest.approx(expected, rel=1e-3)
    assert fm["front_error"]["n_used"] == fm["front_error"]["n_total"] == 15
    # the simulated front arrives ~0.2 early at every reference Z
    assert fm["arrival_time_error"]["bias"] == pytest.approx(-0.2, abs=5e-3)
    # offset estimator: constant +0.05 in Z
    fmax = m["front"]["martin-moyce-table2"]["by_estimator"]["max"]["front_error"]
    assert fmax["max_abs"] > 0.05
    assert m["estimator_spread"]["rms"] == pytest.approx(0.07, abs=1e-9)
    assert m["estimator_spread"]["estimators"] == ["max", "main_body", "interpolated"]
    # residual height built from Table 6 itself
    he = m["height"]["martin-moyce-table6-height"]["height_error"]
    assert he["rms"] < 1e-3
    assert he["n_used"] < he["n_total"]  # t_end limits tau: the late points are not used
    assert m["analytical"] is None  # dry-bed-1 is not an analytical case
    assert m["summary"]["best_shift_T"] == pytest.approx(0.2, abs=3e-3)
    # written atomically beside the run, strict JSON, no temp files left
    on_disk = json.loads((run / "metrics.json").read_text(),
                         parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert on_disk == m
    assert sorted(p.name for p in run.iterdir()) == ["config.json", "meta.json",
                                                     "metrics.json", "timeseries.csv"]


def test_compare_no_extrapolation_for_short_run(tmp_path):
    run = _dry_bed_1_run(tmp_path / "short", shift_T=0.0, t_end=0.1)  # T up to 1.40
    m = C.compare_run(run, reference="martin-moyce-table2")
    fe = m["front"]["martin-moyce-table2"]["by_estimator"]["main_body"]["front_error"]
    assert fe["n_used"] == int(np.sum(T2 <= 0.1 * 14.0071)) == 3
    assert fe["covered_range"][1] <= 1.41
    assert fe["rms"] < 1e-3
    assert list(m["front"]) == ["martin-moyce-table2"]


def test_n2_1_run_refused_for_n2_2_data(tmp_path):
    run = _dry_bed_1_run(tmp_path / "square", a=0.1, H0=0.1)
    with pytest.raises(ReferenceMismatchError):
        C.compare_run(run, reference="martin-moyce-table2")
    assert not (run / "metrics.json").exists()
    m = C.compare_run(run)  # default set: every Martin & Moyce series skipped, with reasons
    assert m["front"] == {} and m["height"] == {}
    assert "martin-moyce-table2" in m["skipped"] and "n^2" in m["skipped"]["martin-moyce-table2"]
    assert C.main_compare(run, "martin-moyce-table2") == 2


def test_main_compare_exit_codes(tmp_path, capsys):
    run = _dry_bed_1_run(tmp_path / "run")
    assert C.main_compare(run, None) == 0
    out = capsys.readouterr().out
    assert "martin-moyce-table2" in out and "main_body*" in out
    assert C.main_compare(tmp_path / "missing", None) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not found" in err
    assert C.main_compare(run, "no-such-reference") == 2
    assert "unknown reference" in capsys.readouterr().err
    with pytest.raises(UnknownReferenceError):
        C.compare_run(run, "no-such-reference")
    assert C.main_compare(run, "yeh-petroff-force") == 2


def test_compare_bad_run_dir(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(C.RunDirError, match="config.json"):
        C.compare_run(tmp_path / "empty")


def test_wet_bed_stoker_front(tmp_path):
    a, H0, h1 = 0.38, 0.15, 0.018
    t = np.linspace(0.0, 0.8, 161)
    S = 1.186  # Stoker bore speed for h0 = 0.15, h1 = 0.018 (data/README.md)
    x = a + S * t
    cfg = {"case": "wet-bed", "column_width": a, "column_height": H0,
           "downstream_depth": h1, "gravity": G, "dx": 0.0045, "tank_length": 1.14,
           "front_estimator": "max"}
    run = _write_run(tmp_path / "wet", cfg,
                     {"t_s": t, "x_front_m": x, "x_front_max_m": x,
                      "x_front_main_body_m": 0.9 * x, "column_height_m": np.full(t.size, H0)})
    m = C.compare_run(run)
    an = m["analytical"]
    assert an["model"] == "stoker"
    assert an["front_speed_exact_m_per_s"] == pytest.approx(S, abs=5e-4)
    em = an["by_estimator"]["max"]
    assert em["speed_ratio"] == pytest.approx(1.0, abs=1e-3)
    assert em["x_rms_m"] < 5e-4 * 0.8
    # only while the exact bore is inside the tank: (1.14 - 0.38) / S = 0.64 s
    assert an["t_range_s"][1] == pytest.approx(0.64, abs=0.01)
    assert an["by_estimator"]["main_body"]["speed_ratio"] == pytest.approx(0.9, abs=1e-3)
    assert m["front"] == {}  # n^2 = 0.39: no Martin & Moyce data apply
    assert "Analytical front (stoker)" in C.format_table(m)


def test_dry_bed_2_ritter_front(tmp_path):
    a, H0 = 0.38, 0.15
    t = np.linspace(0.0, 0.3, 61)
    speed = 2 * math.sqrt(G * H0)
    x = a + 0.8 * speed * t
    cfg = {"case": "dry-bed-2", "column_width": a, "column_height": H0,
           "downstream_depth": 0.0, "gravity": G, "dx": 0.005, "front_estimator": "max"}
    run = _write_run(tmp_path / "dry2", cfg, {"t_s": t, "x_front_m": x, "x_front_max_m": x})
    m = C.compare_run(run)
    assert m["analytical"]["model"] == "ritter"
    em = m["analytical"]["by_estimator"]["max"]
    assert em["speed_ratio"] == pytest.approx(0.8, abs=1e-6)
    assert em["x_bias_m"] == pytest.approx(-0.2 * speed * 0.15, rel=1e-3)  # mean of -0.2 S t
    assert m["estimator_spread"]["rms"] is None  # one estimator only
    assert m["height"] == {}


def test_format_table_shows_none_as_dash(tmp_path):
    run = _dry_bed_1_run(tmp_path / "run", t_end=0.02)  # T < 0.29: no Table 2 point covered
    m = C.compare_run(run, reference="martin-moyce-table2")
    fe = m["front"]["martin-moyce-table2"]["by_estimator"]["main_body"]["front_error"]
    assert fe["rms"] is None and fe["reason"]
    table = C.format_table(m)
    assert "note:" in table and " - " in table


def test_dry_bed_1_with_a_wet_bed_is_not_scored_against_martin_moyce(tmp_path):
    run = _dry_bed_1_run(tmp_path / "wet")
    cfg = json.loads((run / "config.json").read_text())
    cfg["downstream_depth"] = 0.01
    (run / "config.json").write_text(json.dumps(cfg))
    m = C.compare_run(run)
    assert m["front"] == {} and m["height"] == {} and m["summary"] == {}
    assert "dry-bed experiment" in m["skipped"]["martin-moyce-table2"]
    assert m["analytical"]["model"] == "stoker"  # a wet bed is compared with Stoker instead


def test_cases_declare_what_they_are_compared_with(tmp_path):
    # the same n^2 = 2 column in a case that does not declare Martin & Moyce: not compared
    run = _dry_bed_1_run(tmp_path / "tank")
    cfg = json.loads((run / "config.json").read_text())
    cfg["case"] = "hydrostatic-tank"
    (run / "config.json").write_text(json.dumps(cfg))
    m = C.compare_run(run)
    assert m["front"] == {} and m["analytical"] is None


def test_unknown_case_in_config_is_refused(tmp_path):
    run = _dry_bed_1_run(tmp_path / "nope")
    cfg = json.loads((run / "config.json").read_text())
    cfg["case"] = "no-such-case"
    (run / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(C.RunDirError, match="unknown case 'no-such-case'"):
        C.compare_run(run)


def test_metrics_carry_the_analysis_version_and_stale_ones_are_recomputed(tmp_path):
    run = _dry_bed_1_run(tmp_path / "run")
    m, recomputed = C.ensure_metrics(run)
    assert recomputed and m["analysis_version"] == C.analysis_version()
    again, recomputed = C.ensure_metrics(run)
    assert not recomputed and again == m
    stale = dict(m, analysis_version="0.0.0+old", summary={"front_rms_Z": 123.0})
    (run / "metrics.json").write_text(json.dumps(stale))
    fresh, recomputed = C.ensure_metrics(run)
    assert recomputed and fresh["summary"]["front_rms_Z"] == m["summary"]["front_rms_Z"]
    assert json.loads((run / "metrics.json").read_text())["analysis_version"] == C.analysis_version()

import json
import math

import numpy as np
import pytest

from sphval.validation import metrics as M


def _json_ok(d):
    json.dumps(d, allow_nan=False)


def test_front_error_known_offsets_and_no_extrapolation():
    T = np.linspace(0.0, 2.0, 201)
    Z = 1.0 + 2.0 * T
    T_ref = np.array([0.5, 1.0, 1.5, 3.0])  # 3.0 is outside the simulated range
    offsets = np.array([0.1, -0.2, 0.2, 5.0])
    Z_ref = 1.0 + 2.0 * T_ref - offsets  # sim - ref = offsets
    r = M.front_error(T, Z, T_ref, Z_ref)
    assert r["n_used"] == 3 and r["n_total"] == 4
    assert r["rms"] == pytest.approx(math.sqrt((0.01 + 0.04 + 0.04) / 3))
    assert r["max_abs"] == pytest.approx(0.2)
    assert r["bias"] == pytest.approx(0.1 / 3)
    assert r["covered_range"] == pytest.approx([0.5, 1.5])
    assert r["sim_range"] == pytest.approx([0.0, 2.0])
    assert r["reason"] is None
    _json_ok(r)


def test_front_error_interpolates_between_samples():
    T = np.array([0.0, 1.0, 2.0])
    Z = np.array([1.0, 2.0, 4.0])
    r = M.front_error(T, Z, [0.5, 1.5], [1.5, 3.0])
    assert r["rms"] == pytest.approx(0.0, abs=1e-12)


def test_front_error_not_computable():
    r = M.front_error([0.0, 1.0], [1.0, 2.0], [2.0, 3.0], [5.0, 6.0])
    assert r["rms"] is None and r["max_abs"] is None and r["n_used"] == 0
    assert "range" in r["reason"]
    _json_ok(r)
    r = M.front_error([0.0], [1.0], [0.0], [1.0])
    assert r["rms"] is None and r["reason"]


def test_front_error_ignores_nan_samples():
    T = np.array([0.0, 1.0, np.nan, 2.0])
    Z = np.array([1.0, 3.0, 99.0, 5.0])
    r = M.front_error(T, Z, [0.5, 1.5], [2.0, 4.0])
    assert r["rms"] == pytest.approx(0.0, abs=1e-12)


def test_first_arrival_time_first_crossing():
    T = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    Z = np.array([1.0, 3.0, 2.0, 2.0, 5.0])  # rises to 3, falls back, rises again
    t = M.first_arrival_time(T, Z, [1.0, 2.0, 2.5, 4.0, 6.0, 0.5])
    np.testing.assert_allclose(t[:4], [0.0, 0.5, 0.75, 3.0 + 2.0 / 3.0])
    assert np.isnan(t[4])  # never reached
    assert np.isnan(t[5])  # passed before the first sample


def test_arrival_time_error_known():
    T = np.linspace(0.0, 2.0, 401)
    Z = 1.0 + 2.0 * T  # reaches Z at T = (Z - 1)/2
    Z_ref = np.array([2.0, 3.0, 4.0, 9.0])
    T_ref = np.array([0.4, 1.0, 1.6, 4.0])  # arrivals at 0.5, 1.0, 1.5 -> dT = .1, 0, -.1
    r = M.arrival_time_error(T, Z, T_ref, Z_ref)
    assert r["n_used"] == 3 and r["n_total"] == 4
    assert r["rms"] == pytest.approx(math.sqrt(0.02 / 3))
    assert r["max_abs"] == pytest.approx(0.1)
    assert r["bias"] == pytest.approx(0.0, abs=1e-12)
    assert r["covered_range"] == pytest.approx([2.0, 4.0])
    _json_ok(r)


def _curve(T):
    return 1.0 + 0.5 * T + 0.3 * T**2


@pytest.mark.parametrize("true_shift", [0.3, -0.25, 0.0])
def test_best_time_shift_recovers_shift(true_shift):
    # simulation ahead by s: Z_sim(T) = f(T + s); shifted sim T_sim + s matches f exactly
    T = np.linspace(0.0, 4.0, 2001)
    Z = _curve(T + true_shift)
    T_ref = np.linspace(0.5, 3.0, 11)
    r = M.best_time_shift(T, Z, T_ref, _curve(T_ref))
    assert r["shift"] == pytest.approx(true_shift, abs=2e-3)
    assert r["rms_shifted"] < 2e-3
    expected_unshifted = math.sqrt(np.mean((_curve(T_ref + true_shift) - _curve(T_ref)) ** 2))
    assert r["rms_unshifted"] == pytest.approx(expected_unshifted, rel=1e-3, abs=1e-6)
    assert r["n_used"] == 11
    assert r["at_bound"] is False
    _json_ok(r)


def test_best_time_shift_only_uses_covered_points():
    # the simulation covers T in [0, 2]; a shift of +0.5 moves it to [0.5, 2.5]
    T = np.linspace(0.0, 2.0, 801)
    Z = _curve(T + 0.5)
    T_ref = np.array([0.1, 0.7, 1.2, 1.8, 2.4, 3.5])
    r = M.best_time_shift(T, Z, T_ref, _curve(T_ref))
    assert r["shift"] == pytest.approx(0.5, abs=2e-3)
    assert r["n_used"] == 4  # 0.7 ... 2.4
    assert r["covered_range"] == pytest.approx([0.7, 2.4])


def test_best_time_shift_bounded():
    T = np.linspace(0.0, 6.0, 601)
    Z = _curve(T + 2.0)  # true shift outside [-1, 1]
    T_ref = np.linspace(0.5, 3.0, 11)
    r = M.best_time_shift(T, Z, T_ref, _curve(T_ref))
    assert -1.0 <= r["shift"] <= 1.0
    assert r["at_bound"] is True
    assert r["rms_shifted"] > 0.1


def test_best_time_shift_not_computable():
    r = M.best_time_shift([0.0, 0.1], [1.0, 1.1], [5.0, 6.0], [2.0, 3.0])
    assert r["shift"] is None and r["reason"]
    _json_ok(r)


def test_height_error_known():
    tau = np.linspace(0.0, 3.0, 301)
    H = 1.0 - 0.2 * tau
    tau_ref = np.array([0.5, 1.0, 2.0, 7.4])
    H_ref = 1.0 - 0.2 * tau_ref + np.array([0.03, -0.04, 0.0, 0.0])
    r = M.height_error(tau, H, tau_ref, H_ref)
    assert r["axis"] == "tau"
    assert r["n_used"] == 3
    assert r["rms"] == pytest.approx(math.sqrt((0.0009 + 0.0016) / 3))
    assert r["max_abs"] == pytest.approx(0.04)


def test_estimator_spread():
    T = np.linspace(0, 1, 5)
    base = 1 + T
    r = M.estimator_spread(T, {"a": base, "b": base + 0.1, "c": base - 0.05})
    assert r["rms"] == pytest.approx(0.15) and r["max"] == pytest.approx(0.15)
    r = M.estimator_spread(T, {"a": base, "b": base + np.array([0, 0.1, 0.2, 0.1, np.nan])})
    assert r["n_samples"] == 4
    assert r["max"] == pytest.approx(0.2)
    assert r["rms"] == pytest.approx(math.sqrt((0 + 0.01 + 0.04 + 0.01) / 4))
    r = M.estimator_spread(T, {"a": base})
    assert r["rms"] is None and r["reason"]


def test_registry():
    for name in ("front_error", "arrival_time_error", "best_time_shift", "height_error"):
        assert name in M.METRICS
    for name, m in M.METRICS.items():
        assert callable(m.func) and m.description, name

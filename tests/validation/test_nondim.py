import math

import numpy as np
import pandas as pd
import pytest

from sphval.validation import nondim as nd
from sphval.validation.reference import data_dir


def test_martin_moyce_time_dry_bed_1():
    # dry-bed-1: a = 0.1 m, n^2 = 2  ->  T = 14.007 t
    assert nd.martin_moyce_time(1.0, 0.1, 2.0) == pytest.approx(14.007, abs=5e-4)
    assert nd.martin_moyce_time_to_seconds(14.007, 0.1, 2.0) == pytest.approx(1.0, abs=5e-5)


def test_martin_moyce_time_equals_t_sqrt_gH0_over_a():
    a, H0, g = 0.05715, 3 * 0.05715, 9.80665
    t = np.linspace(0.0, 0.5, 7)
    T = nd.martin_moyce_time(t, a, nd.aspect_ratio_n2(H0, a), g)
    np.testing.assert_allclose(T, t * math.sqrt(g * H0) / a, rtol=1e-12)


def test_time_round_trip_arrays():
    T = np.array([0.0, 0.41, 1.0, 3.33])
    t = nd.martin_moyce_time_to_seconds(T, 0.38, 0.15 / 0.38, 9.81)
    assert isinstance(t, np.ndarray) and t.shape == T.shape
    np.testing.assert_allclose(nd.martin_moyce_time(t, 0.38, 0.15 / 0.38, 9.81), T, rtol=1e-12)


def test_height_time_has_no_factor_n():
    t = np.array([0.05, 0.1, 0.2])
    for n2 in (2.0, 4.0):
        np.testing.assert_allclose(
            nd.martin_moyce_time(t, 0.1, n2), math.sqrt(n2) * nd.height_time(t, 0.1), rtol=1e-12
        )
    assert nd.height_time(1.0, 9.81, 9.81) == pytest.approx(1.0)
    assert nd.height_time_to_seconds(nd.height_time(0.3, 0.1), 0.1) == pytest.approx(0.3)


def test_table6_T_equiv_column_is_sqrt2_tau():
    # The data file carries a derived T_equiv = sqrt(2) tau column: check our two time
    # axes reproduce it when converted through seconds.
    df = pd.read_csv(data_dir() / "martin_moyce_1952" / "height_n2-2_table6.csv", comment="#")
    a = 0.05715
    t = nd.height_time_to_seconds(df["tau"].to_numpy(), a)
    np.testing.assert_allclose(nd.martin_moyce_time(t, a, 2.0), df["T_equiv"], atol=1e-4)


def test_front_position_and_inverse():
    assert nd.front_position(0.132, 0.1) == pytest.approx(1.32)
    assert nd.front_position_to_metres(2.35, 0.1) == pytest.approx(0.235)
    z = np.array([0.1, 0.2, 0.45])
    np.testing.assert_allclose(nd.front_position_to_metres(nd.front_position(z, 0.1), 0.1), z)


def test_residual_height_and_aspect_ratio():
    assert nd.residual_height(0.1, 0.2) == pytest.approx(0.5)
    assert nd.residual_height_to_metres(0.5, 0.2) == pytest.approx(0.1)
    assert nd.aspect_ratio_n2(0.2, 0.1) == pytest.approx(2.0)
    assert nd.aspect_ratio_n2(0.15, 0.38) == pytest.approx(0.15 / 0.38)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan")])
def test_invalid_lengths_raise(bad):
    with pytest.raises(ValueError):
        nd.martin_moyce_time(1.0, bad, 2.0)
    with pytest.raises(ValueError):
        nd.front_position(1.0, bad)
    with pytest.raises(ValueError):
        nd.aspect_ratio_n2(0.2, bad)

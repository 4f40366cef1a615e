"""Self-convergence, observed order and GCI on curves with a known error law."""

import numpy as np
import pytest

from sphval.validation import convergence as CV

T = np.linspace(0.0, 3.5, 400)
EXACT = 1.0 + T**2 / 4


def _curves(dxs, order, amplitude=2.0):
    """Curves with error amplitude * dx^order * sin(T): the observed order must be ``order``."""
    return [(T, EXACT + amplitude * dx**order * np.sin(T)) for dx in dxs]


@pytest.mark.parametrize("order", [1.0, 2.0])
def test_observed_order_of_halving(order):
    dxs = [0.04, 0.02, 0.01]
    grid, diffs = CV.self_convergence(_curves(dxs, order))
    assert grid[0] == 0.0 and grid[-1] == CV.T_MAX and grid.size == CV.N_GRID
    (p,) = CV.observed_orders(dxs, diffs)
    assert p == pytest.approx(order, rel=1e-9)
    assert CV.fitted_order(dxs[1:], diffs) == pytest.approx(order, rel=1e-9)


def test_unequal_ratios_and_gci_extrapolates_to_the_exact_value():
    dxs = [0.05, 0.02, 0.01]
    curves = _curves(dxs, 2.0)
    g = CV.gci(dxs, curves)
    exact = float(np.interp(g["T_star"], T, EXACT))
    assert g["p"] == pytest.approx(2.0, rel=1e-6)
    assert g["f_extrapolated"] == pytest.approx(exact, abs=1e-9)
    assert g["gci_fine"] > 0 and g["reason"] is None


def test_no_common_range_and_too_few_curves():
    with pytest.raises(ValueError, match="share no T range"):
        CV.self_convergence([(np.array([0.0, 1.0]), np.zeros(2)), (np.array([2.0, 3.0]), np.zeros(2))])
    assert CV.gci([0.02, 0.01], _curves([0.02, 0.01], 1.0))["reason"] == "needs three resolutions"


def test_check_and_report_use_the_same_implementation():
    from sphval.harness import check
    from sphval.report import analysis

    assert check.DEFAULT_CHECK["t_max_T"] == CV.T_MAX == analysis.T_SELF_MAX
    assert check.DEFAULT_CHECK["n_grid"] == CV.N_GRID
    assert analysis.fitted_order is CV.fitted_order

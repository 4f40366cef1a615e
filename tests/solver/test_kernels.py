"""Every registered kernel, in 1D, 2D and 3D: normalisation, derivative, support."""

import numpy as np
import pytest
from scipy.integrate import quad

from sphval.solver.kernels import KERNELS, TruncatedGaussian, make_kernel

H = 0.013  # an arbitrary smoothing length, in metres
ALL = [(name, dim) for name in KERNELS for dim in (1, 2, 3)]


def radial_integral(kernel, h):
    """Integral of W over R^d by quadrature in the radius."""
    shell = {1: lambda r: 2.0, 2: lambda r: 2.0 * np.pi * r, 3: lambda r: 4.0 * np.pi * r * r}[kernel.dim]
    return quad(lambda r: shell(r) * kernel.w(r, h), 0.0, kernel.support * h,
                epsabs=1e-14, epsrel=1e-13, limit=200)[0]


@pytest.mark.parametrize("name,dim", ALL)
def test_integral_is_one_minus_expected_deficit(name, dim):
    k = make_kernel(name, dim)
    expected = 1.0 - k.mass_deficit()
    assert radial_integral(k, H) == pytest.approx(expected, abs=1e-6)


@pytest.mark.parametrize("dim", (1, 2, 3))
def test_gaussian_deficit_matches_tail_of_full_gaussian(dim):
    """The documented deficit is the mass of the untruncated Gaussian beyond 3h."""
    k = TruncatedGaussian(dim=dim)
    shell = {1: lambda r: 2.0, 2: lambda r: 2.0 * np.pi * r, 3: lambda r: 4.0 * np.pi * r * r}[dim]
    full = lambda r: shell(r) * np.exp(-(r / H) ** 2) / (np.sqrt(np.pi) * H) ** dim  # noqa: E731
    tail = quad(full, 3.0 * H, 12.0 * H, epsabs=1e-15, epsrel=1e-12)[0]
    assert k.mass_deficit() == pytest.approx(tail, rel=1e-6)
    assert k.mass_deficit() > 1e-5  # the truncation does lose mass


@pytest.mark.parametrize("name,dim", ALL)
def test_derivative_matches_finite_differences(name, dim):
    k = make_kernel(name, dim)
    r = np.linspace(0.02, 0.98 * k.support, 60) * H
    eps = 1e-7 * H
    fd = (k.w(r + eps, H) - k.w(r - eps, H)) / (2 * eps)
    scale = np.abs(k.dw_dr(r, H)).max()
    np.testing.assert_allclose(k.dw_dr(r, H), fd, atol=1e-6 * scale)
    np.testing.assert_allclose(k.f(r, H), k.dw_dr(r, H) / r, rtol=1e-10)


@pytest.mark.parametrize("name,dim", ALL)
def test_zero_outside_support(name, dim):
    k = make_kernel(name, dim)
    r = np.array([1.0, 1.0001, 1.5, 3.0]) * k.support * H
    assert np.all(k.w(r, H) == 0.0)
    assert np.all(k.dw_dr(r, H) == 0.0)
    assert np.all(k.f(r, H) == 0.0)
    assert k.w(np.array([0.999 * k.support * H]), H)[0] >= 0.0


@pytest.mark.parametrize("name,dim", ALL)
def test_f_is_finite_at_zero_and_continuous(name, dim):
    k = make_kernel(name, dim)
    f0 = k.f(np.array([0.0]), H)[0]
    assert np.isfinite(f0)
    assert f0 == pytest.approx(k.f(np.array([1e-6 * H]), H)[0], rel=1e-4)


def test_double_cosine_constants_are_the_papers():
    """alpha_d of eq. (16) with k = 2 (the 3D constant is the one often misprinted)."""
    kh = 2.0 * H
    assert make_kernel("double-cosine", 1).alpha(H) == pytest.approx(1 / (6 * kh))
    assert make_kernel("double-cosine", 2).alpha(H) == pytest.approx(np.pi / ((3 * np.pi**2 - 16) * kh**2))
    assert make_kernel("double-cosine", 3).alpha(H) == pytest.approx(np.pi / ((4 * np.pi**2 - 30) * kh**3))


def test_unknown_kernel_is_refused():
    with pytest.raises(KeyError, match="allowed"):
        make_kernel("cubic", 2)

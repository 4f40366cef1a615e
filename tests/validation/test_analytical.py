import math

import numpy as np
import pytest

from sphval.validation import analytical as A
from sphval.validation.nondim import front_position, martin_moyce_time

G = 9.81


def test_ritter_front_speed():
    assert A.ritter_front_position(0.1, 0.2, 0.1, G) == pytest.approx(0.1 + 0.2 * math.sqrt(G * 0.2))
    t = np.array([0.0, 0.05])
    np.testing.assert_allclose(A.ritter_front_position(t, 0.3), [0.0, 0.1 * math.sqrt(G * 0.3)])


def test_ritter_front_is_Z_equals_1_plus_2T():
    a, H0 = 0.1, 0.2
    t = np.linspace(0.0, 0.2, 9)
    Z = front_position(A.ritter_front_position(t, H0, x0=a, g=G), a)
    np.testing.assert_allclose(Z, 1.0 + 2.0 * martin_moyce_time(t, a, H0 / a, G), rtol=1e-12)


def test_ritter_profile_values():
    h0, x0, t = 0.2, 1.0, 0.3
    c0 = math.sqrt(G * h0)
    x = np.array([x0 - 2 * c0 * t, x0 - c0 * t, x0, x0 + c0 * t, x0 + 2 * c0 * t, x0 + 3 * c0 * t])
    h, u = A.ritter_profile(x, t, h0, x0, G)
    np.testing.assert_allclose(h, [h0, h0, 4 * h0 / 9, h0 / 9, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(u, [0.0, 0.0, 2 * c0 / 3, 4 * c0 / 3, 2 * c0, 0.0], atol=1e-12)


def test_ritter_initial_step():
    h, u = A.ritter_profile([0.5, 1.5], 0.0, 0.2, 1.0)
    np.testing.assert_allclose(h, [0.2, 0.0])
    assert np.all(u == 0)


def test_ritter_mass_conservation():
    h0, x0, L = 0.15, 2.0, 2.0
    x = np.linspace(x0 - L, x0 + L, 200001)
    for t in (0.1, 0.4, 0.8):  # waves stay inside [x0 - L, x0 + L]
        h, _ = A.ritter_profile(x, t, h0, x0, G)
        assert np.trapezoid(h, x) == pytest.approx(h0 * L, rel=1e-5)


def test_stoker_reference_values():
    st = A.stoker_state(0.15, 0.018, 9.81)
    assert st.h2 == pytest.approx(0.0634, abs=5e-5)
    assert st.u2 == pytest.approx(0.849, abs=5e-4)
    assert st.S == pytest.approx(1.186, abs=5e-4)
    assert st.c2 == pytest.approx(math.sqrt(9.81 * st.h2))


def test_stoker_bore_conserves_mass_and_momentum():
    st = A.stoker_state(0.4, 0.05, G)
    # Rankine-Hugoniot across the bore moving at S into still water h1
    assert st.S * (st.h2 - st.h1) == pytest.approx(st.h2 * st.u2, rel=1e-10)
    lhs = st.S * (st.h2 * st.u2)
    rhs = st.h2 * st.u2**2 + 0.5 * G * st.h2**2 - 0.5 * G * st.h1**2
    assert lhs == pytest.approx(rhs, rel=1e-8)
    # Riemann invariant through the fan
    assert st.u2 + 2 * st.c2 == pytest.approx(2 * st.c0, rel=1e-12)
    assert st.h1 < st.h2 < st.h0


def test_stoker_approaches_ritter_as_h1_vanishes():
    h0 = 0.15
    c0 = math.sqrt(G * h0)
    ratios = [A.stoker_state(h0, h1, G).S / (2 * c0) for h1 in (1e-2, 1e-4, 1e-8, 1e-12)]
    assert all(b > a for a, b in zip(ratios, ratios[1:]))
    assert ratios[-1] > 0.99 and ratios[-1] < 1.0
    x = np.linspace(-1.0, 2.0, 3001)
    hr, ur = A.ritter_profile(x, 0.3, h0, 0.0, G)
    diffs = []
    for h1 in (1e-3, 1e-6, 1e-10):
        hs, _ = A.stoker_profile(x, 0.3, h0, h1, 0.0, G)
        diffs.append(np.trapezoid(np.abs(hs - hr), x))
    assert diffs[0] > diffs[1] > diffs[2]
    assert diffs[2] < 1e-3 * h0
    h0p, u0p = A.stoker_profile(x, 0.3, h0, 0.0, 0.0, G)
    np.testing.assert_allclose(h0p, hr, atol=1e-12)
    np.testing.assert_allclose(u0p, ur, atol=1e-12)


def test_stoker_profile_regions_and_mass():
    h0, h1, x0, t = 0.15, 0.018, 0.38, 0.4
    st = A.stoker_state(h0, h1, G)
    xb = x0 + st.S * t
    h, u = A.stoker_profile([x0 - 1.0, xb - 0.01, xb + 0.01], t, h0, h1, x0, G)
    np.testing.assert_allclose(h, [h0, st.h2, h1])
    np.testing.assert_allclose(u, [0.0, st.u2, 0.0])
    assert A.stoker_front_position(t, h0, h1, x0, G) == pytest.approx(xb)
    L = 1.5
    x = np.linspace(x0 - L, x0 + L, 300001)
    hh, _ = A.stoker_profile(x, t, h0, h1, x0, G)
    assert np.trapezoid(hh, x) == pytest.approx(h0 * L + h1 * L, rel=1e-5)


def test_stoker_rejects_bad_depths():
    with pytest.raises(ValueError):
        A.stoker_state(0.1, 0.2)
    with pytest.raises(ValueError):
        A.stoker_state(0.1, -0.01)


def test_depth_profile_from_particles():
    dx = 0.01
    xs, ys = [], []
    heights = [3, 5, 0, 2]  # particle rows per column; column 2 empty
    for i, n in enumerate(heights):
        for j in range(n):
            xs.append((i + 0.5) * dx)
            ys.append((j + 0.5) * dx)
    xs.append(4 * dx)  # exactly on the last edge: belongs to the last bin
    ys.append(0.5 * dx)
    xs.append(9.0)  # outside every bin: ignored
    ys.append(9.0)
    edges = np.arange(5) * dx
    h = A.depth_profile_from_particles(np.array(xs), np.array(ys), dx, edges)
    np.testing.assert_allclose(h[[0, 1, 3]], [0.03, 0.05, 0.02])
    assert np.isnan(h[2])
    np.testing.assert_allclose(A.bin_centres(edges), [0.005, 0.015, 0.025, 0.035])
    with pytest.raises(ValueError):
        A.depth_profile_from_particles([0.0], [0.0], dx, [0.1, 0.0])


def test_profile_error():
    edges = np.linspace(0.0, 0.4, 5)
    h_sim = np.array([0.1, np.nan, 0.3, 0.2])
    h_ex = np.array([0.12, 0.2, 0.26, np.nan])
    r = A.profile_error(edges, h_sim, h_ex)
    assert r["n_used"] == 2 and r["n_total"] == 4
    assert r["rms"] == pytest.approx(math.sqrt((0.02**2 + 0.04**2) / 2))
    assert r["max_abs"] == pytest.approx(0.04)
    assert r["covered_range"] == pytest.approx([0.05, 0.25])
    r = A.profile_error(edges, np.full(4, np.nan), h_ex)
    assert r["rms"] is None and r["reason"]

"""The two pair sums of the diagnostics (:mod:`sphval.solver.diagnostics`) over the CSR
rows, so that a sample does not build the NumPy pair arrays (at Δx = 1 mm those arrays were
most of a run's peak memory: 1.4 of 2.5 KB per particle in 2D).

Same definitions as the reference: :func:`~sphval.solver.diagnostics.fluid_neighbour_counts`
(fluid neighbours inside the support) and the Shepard average of
:func:`~sphval.solver.diagnostics.pressure_noise`; results in the original order.
"""

from __future__ import annotations

from math import sqrt

import numpy as np
from numba import njit, prange

from .kernels import kernel_w
from .rates import gather_scalar, gather_vector


@njit(cache=True, error_model="numpy", parallel=True)
def _fluid_sums(row_start, nbr, X, p, v, n_fluid, kid, kc, reach2, w0, counts, num, den):
    dim = X.shape[0]
    for a in prange(n_fluid):
        c = 0
        sn = v[a] * p[a] * w0
        sd = v[a] * w0
        for m in range(row_start[a], row_start[a + 1]):
            b = nbr[m]
            if b >= n_fluid:
                continue
            r0 = X[0, a] - X[0, b]
            r1 = X[1, a] - X[1, b]
            rr = r0 * r0
            rr = rr + r1 * r1
            if dim == 3:
                r2c = X[2, a] - X[2, b]
                rr = rr + r2c * r2c
            if rr >= reach2:
                continue
            c += 1
            w = kernel_w(kid, kc, sqrt(rr))
            sn += v[b] * p[b] * w
            sd += v[b] * w
        counts[a] = c
        num[a] = sn
        den[a] = sd


def fluid_sums(pairs, position, pressure, volume, kernel_id, kernel_c, reach, w0, n_fluid):
    """(fluid neighbour counts, Shepard numerator, denominator) per fluid particle, in the
    original order, for :func:`sphval.solver.diagnostics.sample`."""
    order = pairs.order
    n = position.shape[1]
    X = np.empty_like(position)
    gather_vector(np.ascontiguousarray(position), order, X)
    p = np.empty(n)
    v = np.empty(n)
    gather_scalar(np.ascontiguousarray(pressure, dtype=float), order, p)
    gather_scalar(np.ascontiguousarray(volume, dtype=float), order, v)
    counts = np.zeros(n, dtype=np.int64)
    num = np.zeros(n)
    den = np.ones(n)
    _fluid_sums(pairs.row_start, pairs.nbr, X, p, v, n_fluid, kernel_id, kernel_c,
                reach * reach, w0, counts, num, den)
    out_c = np.empty(n, dtype=np.int64)
    out_n = np.empty(n)
    out_d = np.empty(n)
    out_c[order] = counts  # back to the original order
    out_n[order] = num
    out_d[order] = den
    return out_c[:n_fluid], out_n[:n_fluid], out_d[:n_fluid]

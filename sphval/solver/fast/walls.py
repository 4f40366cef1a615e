"""The wall models' pass of the Numba backend: the pair sums of the wall rows.

The NumPy reference (:mod:`sphval.solver.walls`) sums, for every wall particle w, over the
fluid-wall pairs (f, w) of its :class:`~sphval.solver.equations.PairGeometry` (the pairs
with r^2 < (support h)^2) with ``np.bincount`` in the pair list's (f, w) order. Here each
wall row of the CSR neighbour list gathers the same terms over its own fluid neighbours,
with the same in-support test r^2 < reach^2 as the pair passes of :mod:`.rates`, in a
parallel loop over wall rows (each row writes only its own entries: no atomics, and the
result does not depend on the number of threads). Only the sums are compiled; the
per-wall algebra that combines them (the division by sum W, the gravity term, EOS (15)
inverted, the mirrored velocity) is the reference's own functions,
:func:`sphval.solver.walls.adami_from_sums` and :func:`~sphval.solver.walls.free_slip_from_sums`
(called by :meth:`sphval.solver.fast.backend.NumbaBackend.wall_state`), so the two backends
differ only in the order of each wall's sum.

Each per-pair term repeats the reference's arithmetic: W_wf = W(sqrt(r^2)) (the compiled
W of :mod:`.kernels`), and r_w - r_f is formed as X_w - X_f, which is bit-for-bit the
reference's -(r_f - r_w) = -rij (IEEE negation is exact).
"""

from __future__ import annotations

from math import sqrt

from numba import njit, prange

from .kernels import kernel_w
from .slots import pair_offset


@njit(cache=True, error_model="numpy", parallel=True)
def wall_sums(row_start, nbr, order, position, velocity, density, pressure, n_fluid, kid, kc,
              reach2, sum_w, sum_p, sum_r, sum_u):
    """The Shepard sums of every wall particle over its fluid neighbours f (r^2 < reach^2):

    * ``sum_w``  = sum_f W_wf - the denominator of Adami et al. (2012) eqs. (22) and (27),
      ``sum_w`` of :func:`sphval.solver.walls.adami_wall_pass` (and of
      :func:`sphval.solver.walls.free_slip_velocity`);
    * ``sum_p``  = sum_f p_f W_wf - the first numerator term of eq. (27), ``num`` before the
      gravity term in ``adami_wall_pass`` (``pressure`` is EOS (15), before the clamp);
    * ``sum_r[d]`` = sum_f (r_w - r_f)_d (rho_f W_wf) - the sum of the second numerator term
      of eq. (27), (g - a_w) . sum_f rho_f (r_w - r_f) W_wf, per component before the dot
      product with (g - a_w): ``np.bincount(w_idx, -rij[d] * rho_w)`` in ``adami_wall_pass``;
    * ``sum_u[d]`` = sum_f (v_f)_d W_wf - the numerator of the Shepard velocity u~_w of
      eq. (22) (``adami_wall_pass``'s ``u_tilde`` and ``free_slip_velocity``'s ``avg``).

    Inputs are in the original particle order (``position``, ``velocity`` (dim, N),
    ``density``, ``pressure`` (N,)); the CSR list (``row_start``, ``nbr``) is in the internal
    order, ``order[k]`` the original index of internal slot k, and the wall rows are the
    internal slots from ``n_fluid`` on. Outputs are indexed by the original wall index
    (original index - n_fluid), so (nw,) and (dim, nw). A wall without fluid neighbours in
    the support gets zero sums, as ``np.bincount`` gives it."""
    dim, n = position.shape
    for a in prange(n_fluid, n):
        w = order[a]
        xw0 = position[0, w]
        xw1 = position[1, w]
        xw2 = position[2, w] if dim == 3 else 0.0
        sw = 0.0
        sp = 0.0
        sr0 = 0.0
        sr1 = 0.0
        sr2 = 0.0
        su0 = 0.0
        su1 = 0.0
        su2 = 0.0
        for m in range(row_start[a], row_start[a + 1]):
            b = nbr[m]
            if b >= n_fluid:  # the list holds no wall-wall pairs; kept as the reference's fw
                continue
            f = order[b]
            r0, r1, r2c, rr = pair_offset(position, xw0, xw1, xw2, f, dim)  # r_w - r_f
            if rr >= reach2:  # pair_geometry keeps r^2 < reach * reach
                continue
            wgt = kernel_w(kid, kc, sqrt(rr))
            sw += wgt
            sp += pressure[f] * wgt
            rho_w = density[f] * wgt
            sr0 += r0 * rho_w
            sr1 += r1 * rho_w
            su0 += velocity[0, f] * wgt
            su1 += velocity[1, f] * wgt
            if dim == 3:
                sr2 += r2c * rho_w
                su2 += velocity[2, f] * wgt
        k = w - n_fluid
        sum_w[k] = sw
        sum_p[k] = sp
        sum_r[0, k] = sr0
        sum_r[1, k] = sr1
        sum_u[0, k] = su0
        sum_u[1, k] = su1
        if dim == 3:
            sum_r[2, k] = sr2
            sum_u[2, k] = su2


@njit(cache=True, error_model="numpy", parallel=True)
def bed_weights(row_start, nbr, order, position, n_fluid, is_surface, sum_w, kid, kc, reach2,
                dx, out):
    """S_a = (1/dx) sum_b W_ab / sum_f W_bf of every fluid particle over its bed-surface
    wall neighbours b (``is_surface`` over the original wall index, original index - n_fluid;
    ``sum_w`` the walls' Shepard sums of :func:`wall_sums`), written to ``out[order[a]]``:
    the weights of the bed friction law (:mod:`sphval.solver.wall_friction`), the NumPy
    reference :func:`sphval.solver.wall_friction.bed_weights_from_pairs`. Each fluid row
    sums its own terms (no atomics); a fluid particle without such neighbours gets 0."""
    dim = position.shape[0]
    for a in prange(n_fluid):
        f = order[a]
        xf0 = position[0, f]
        xf1 = position[1, f]
        xf2 = position[2, f] if dim == 3 else 0.0
        s = 0.0
        for m in range(row_start[a], row_start[a + 1]):
            b = nbr[m]
            if b < n_fluid:
                continue
            w = order[b]
            k = w - n_fluid
            if not is_surface[k]:
                continue
            r0, r1, r2c, rr = pair_offset(position, xf0, xf1, xf2, w, dim)  # r_f - r_w
            if rr >= reach2:
                continue
            s += kernel_w(kid, kc, sqrt(rr)) / sum_w[k]
        out[f] = s / dx

"""What the compiled passes do at one neighbour slot and at the end of one row: the
geometry of a slot (r_ab, |r_ab|^2, F_ab, inside the support or not, the compacted in-support
row), a slot's continuity (10) and density-diffusion term, a slot's strain-rate term, and the
turbulence closure (5)-(6) at the end of a fluid row.

Each is inlined into the passes of :mod:`.rates` (``inline="always"``), so a pass that fuses
two sums over the same row (``density_strain_pass``) adds, at each slot, exactly what the
single-sum passes add: the sums, and hence the results, are the same term for term. The
physics in them is the reference's own elementwise functions, compiled (:mod:`.terms`).
"""

from __future__ import annotations

from math import sqrt

from numba import njit

from .kernels import kernel_f
from .terms import (
    continuity_pair,
    density_diffusion_term,
    double_contraction_2d,
    double_contraction_3d,
    eddy_viscosity,
    reynolds_stress_component,
    strain_pair_diagonal,
    strain_pair_off_diagonal,
    yoshizawa_k,
)


@njit(cache=True, error_model="numpy", inline="always")
def pair_offset(X, xa0, xa1, xa2, b, dim):
    """r_ab = r_a - r_b (components, 0 for z in 2D) and |r_ab|^2, summed in the order of
    :func:`sphval.solver.equations.pair_geometry`."""
    r0 = xa0 - X[0, b]
    r1 = xa1 - X[1, b]
    rr = r0 * r0
    rr = rr + r1 * r1
    r2c = 0.0
    if dim == 3:
        r2c = xa2 - X[2, b]
        rr = rr + r2c * r2c
    return r0, r1, r2c, rr


@njit(cache=True, error_model="numpy", inline="always")
def row_origin(X, U, a, dim):
    """Position and velocity components of particle a (z components 0 in 2D)."""
    xa2 = X[2, a] if dim == 3 else 0.0
    ua2 = U[2, a] if dim == 3 else 0.0
    return X[0, a], X[1, a], xa2, U[0, a], U[1, a], ua2


@njit(cache=True, error_model="numpy", inline="always")
def keep_slot(nbr_in, F_pairs, k, b, F):
    """Append in-support neighbour b and its F_ab at slot k of the compacted row; the next
    slot."""
    nbr_in[k] = b
    F_pairs[k] = F
    return k + 1


@njit(cache=True, error_model="numpy", inline="always")
def slot_geometry(X, xa0, xa1, xa2, nbr, m, dim, kid, kc, reach2, F_pairs, have_F):
    """Neighbour b of slot m, r_ab, |r_ab|^2, F_ab and whether the pair is inside the
    support (r^2 < reach^2, the reference's test in ``pair_geometry``). With ``have_F`` the
    row is the compacted in-support list of this geometry and F is read from ``F_pairs``;
    else F is evaluated (eq. (8))."""
    b = nbr[m]
    r0, r1, r2c, rr = pair_offset(X, xa0, xa1, xa2, b, dim)
    if have_F:
        return b, r0, r1, r2c, rr, F_pairs[m], True
    if rr >= reach2:
        return b, r0, r1, r2c, rr, 0.0, False
    return b, r0, r1, r2c, rr, kernel_f(kid, kc, sqrt(rr)), True


@njit(cache=True, error_model="numpy", inline="always")
def visit_slot(X, xa0, xa1, xa2, nbr, m, dim, kid, kc, reach2, F_pairs, have_F, store_F,
               nbr_in, k):
    """:func:`slot_geometry` of slot m, and the compacted row's next free slot: an
    in-support pair is appended there when this pass stores the geometry (``store_F``)."""
    b, r0, r1, r2c, rr, F, inside = slot_geometry(X, xa0, xa1, xa2, nbr, m, dim, kid, kc,
                                                  reach2, F_pairs, have_F)
    if inside and store_F:
        k = keep_slot(nbr_in, F_pairs, k, b, F)
    return b, r0, r1, r2c, rr, F, inside, k


@njit(cache=True, error_model="numpy", inline="always")
def continuity_slot(s, U, ua0, ua1, ua2, b, r0, r1, r2c, rr, F, dim, use_delta, fluid_a,
                    n_fluid, uniform_mass, m0, mass, rho_a, rho, volume, dd_code, dd_args):
    """``s`` plus slot b's term of d rho_a/dt: m_b U_ab . grad_a W_ab (eq. (10)), with
    ``use_delta`` plus V_b psi_ab for fluid-fluid pairs (the density-diffusion entry
    ``dd_code``, parameters ``dd_args`` = (delta, c, h, rho0, g)). With a uniform mass and no
    diffusion the mass is left out (the row's sum is multiplied by it at the end:
    :func:`continuity_row`)."""
    dot = (ua0 - U[0, b]) * r0
    dot = dot + (ua1 - U[1, b]) * r1
    if dim == 3:
        dot = dot + (ua2 - U[2, b]) * r2c
    q = continuity_pair(dot, F)
    if use_delta:
        delta, sound, h, rho0, g = dd_args
        mq = (m0 if uniform_mass else mass[b]) * q
        if fluid_a and b < n_fluid:
            r_up = r2c if dim == 3 else r1  # (r_a - r_b) upwards
            psi = density_diffusion_term(dd_code, rho_a, rho[b], r_up, delta, sound, h, rho0,
                                         g, rr, F)
            return s + (mq + volume[b] * psi)
        return s + mq
    if uniform_mass:
        return s + q
    return s + mass[b] * q


@njit(cache=True, error_model="numpy", inline="always")
def continuity_row(s, uniform_mass, use_delta, m0):
    """A row's d rho_a/dt from its sum of :func:`continuity_slot` terms."""
    return m0 * s if (uniform_mass and not use_delta) else s


@njit(cache=True, error_model="numpy", inline="always")
def strain_slot(S, U, ua0, ua1, ua2, b, r0, r1, r2c, F, uniform_volume, volume, dim):
    """The strain sums S = (s00, s01, s02, s11, s12, s22) plus slot b's terms
    (U_ab)_(k (r_ab)_l) F, times V_b unless the volume is uniform (then it multiplies the
    row's sums at the end: :func:`strain_closure`)."""
    s00, s01, s02, s11, s12, s22 = S
    u0 = ua0 - U[0, b]
    u1 = ua1 - U[1, b]
    w = 1.0 if uniform_volume else volume[b]
    if dim == 2:
        q00 = strain_pair_diagonal(u0, r0, F)
        q01 = strain_pair_off_diagonal(u0, r1, u1, r0, F)
        q11 = strain_pair_diagonal(u1, r1, F)
        if uniform_volume:
            s00 += q00
            s01 += q01
            s11 += q11
        else:
            s00 += w * q00
            s01 += w * q01
            s11 += w * q11
    else:
        u2 = ua2 - U[2, b]
        q00 = strain_pair_diagonal(u0, r0, F)
        q01 = strain_pair_off_diagonal(u0, r1, u1, r0, F)
        q02 = strain_pair_off_diagonal(u0, r2c, u2, r0, F)
        q11 = strain_pair_diagonal(u1, r1, F)
        q12 = strain_pair_off_diagonal(u1, r2c, u2, r1, F)
        q22 = strain_pair_diagonal(u2, r2c, F)
        if uniform_volume:
            s00 += q00
            s01 += q01
            s02 += q02
            s11 += q11
            s12 += q12
            s22 += q22
        else:
            s00 += w * q00
            s01 += w * q01
            s02 += w * q02
            s11 += w * q11
            s12 += w * q12
            s22 += w * q22
    return s00, s01, s02, s11, s12, s22


@njit(cache=True, error_model="numpy", inline="always")
def strain_closure(a, S, uniform_volume, v0, cs, h, ci, k_width, rho_a, nu_t, R_over_rho, dim):
    """At the end of fluid row a: S_kl = -sum (times V when uniform), then the closure
    (:mod:`sphval.solver.turbulence`): nu_t (eq. (6)) into ``nu_t[a]``, Yoshizawa k and
    R/rho_a (eq. (5)) into ``R_over_rho[:, a]``."""
    s00, s01, s02, s11, s12, s22 = S
    if uniform_volume:
        s00 = -(v0 * s00)
        s01 = -(v0 * s01)
        s02 = -(v0 * s02)
        s11 = -(v0 * s11)
        s12 = -(v0 * s12)
        s22 = -(v0 * s22)
    else:
        s00 = -s00
        s01 = -s01
        s02 = -s02
        s11 = -s11
        s12 = -s12
        s22 = -s22
    if dim == 2:
        S2 = double_contraction_2d(s00, s01, s11)
    else:
        S2 = double_contraction_3d(s00, s01, s02, s11, s12, s22)
    nut = eddy_viscosity(S2, cs, h)
    k = yoshizawa_k(S2, ci, k_width)
    nu_t[a] = nut
    if dim == 2:
        R_over_rho[0, a] = reynolds_stress_component(nut, s00, k, True) / rho_a
        R_over_rho[1, a] = reynolds_stress_component(nut, s01, k, False) / rho_a
        R_over_rho[2, a] = reynolds_stress_component(nut, s11, k, True) / rho_a
    else:
        R_over_rho[0, a] = reynolds_stress_component(nut, s00, k, True) / rho_a
        R_over_rho[1, a] = reynolds_stress_component(nut, s01, k, False) / rho_a
        R_over_rho[2, a] = reynolds_stress_component(nut, s02, k, False) / rho_a
        R_over_rho[3, a] = reynolds_stress_component(nut, s11, k, True) / rho_a
        R_over_rho[4, a] = reynolds_stress_component(nut, s12, k, False) / rho_a
        R_over_rho[5, a] = reynolds_stress_component(nut, s22, k, True) / rho_a

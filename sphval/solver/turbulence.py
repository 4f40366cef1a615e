"""Turbulence: the Smagorinsky / mixing-length eddy-viscosity closure, eqs. (5), (6), (13).

Strain rate. The velocity gradient at a fluid particle uses the SPH *difference* form

    (dU_k/dx_l)_a = -sum_b (m_b / rho_b) (U_a - U_b)_k (grad_a W_ab)_l,

which is exact for a uniform field; wall particles take part as neighbours with U = 0
(so the no-slip wall shears the fluid). S_kl = (G_kl + G_lk) / 2.

Closure. Eq. (6): nu_t = l^2 sqrt(2 S:S) with l = Cs h. The paper's k = -R_ii/2 is circular,
so k needs a closure of Yoshizawa's form k = C_I Delta^2 (2 S:S) (C_I = 0.0066 by default, a
configuration value), and the filter width Delta is a choice (``k_closure``):
``mixing-length`` takes Delta = l = Cs h (the default), ``dalrymple-rogers`` takes
Delta = dx, the form of Dalrymple & Rogers (2006) and DualSPHysics (about
(h/dx)^2 / Cs^2 = 30-40 times larger k at h = 1.3-1.5 dx, Cs = 0.12). Eq. (5): R = 2 nu_t S - (2/3) k I. With Cs = 0 both nu_t and k
are exactly zero, so the Reynolds-stress term adds exact zeros: bit-for-bit the laminar
model. R is computed for fluid particles only; wall particles carry R = 0.

The models are registered in :mod:`sphval.solver.models` (``TURBULENCE``, ``K_CLOSURES``).
"""

from __future__ import annotations

import numpy as np

from .equations import PairGeometry, PairWeights, scatter_symmetric


def tensor_components(dim: int) -> list[tuple[int, int]]:
    """Independent components (k, l), k <= l, of a symmetric dim x dim tensor."""
    return [(k, l) for k in range(dim) for l in range(k, dim)]


def strain_rate(pg: PairGeometry, uij, volume: PairWeights, n: int, dim: int) -> dict:
    """Mean strain-rate tensor S_kl at every particle from the difference-form gradient.

    Returns {(k, l): array (n,)} for k <= l.
    """
    S = {}
    for k, l in tensor_components(dim):
        if k == l:
            q = uij[k] * pg.rij[k] * pg.F
        else:
            q = 0.5 * (uij[k] * pg.rij[l] + uij[l] * pg.rij[k]) * pg.F
        S[(k, l)] = -scatter_symmetric(pg, volume, q, n)
    return S


def strain_rate_norm_squared(S: dict, dim: int) -> np.ndarray:
    """2 S:S = 2 sum_kl S_kl S_kl."""
    out = np.zeros_like(next(iter(S.values())))
    for (k, l), s in S.items():
        out += (2.0 if k == l else 4.0) * s * s
    return out


def eddy_viscosity(S2: np.ndarray, cs: float, h: float) -> np.ndarray:
    """Smagorinsky eddy viscosity, eq. (6): nu_t = (Cs h)^2 sqrt(2 S:S)."""
    l = cs * h
    return l * l * np.sqrt(S2)


def mixing_length_k(S2: np.ndarray, cs: float, ci: float, h: float) -> np.ndarray:
    """Turbulent kinetic energy k = C_I l^2 (2 S:S) with the mixing length l = Cs h of eq. (6)
    as the filter width (Yoshizawa's form; the default ``k_closure = "mixing-length"``)."""
    l = cs * h
    return ci * l * l * S2


def dalrymple_rogers_k(S2: np.ndarray, ci: float, dx: float) -> np.ndarray:
    """Turbulent kinetic energy k = C_I dx^2 (2 S:S): Yoshizawa's form with the particle
    spacing as the filter width (Dalrymple & Rogers 2006; DualSPHysics)."""
    return ci * dx * dx * S2


def reynolds_stress(S: dict, nu_t, k, dim: int) -> dict:
    """Eq. (5): R_kl = 2 nu_t S_kl - (2/3) k delta_kl."""
    R = {}
    for (a, b), s in S.items():
        R[(a, b)] = 2.0 * nu_t * s - ((2.0 / 3.0) * k if a == b else 0.0)
    return R


def reynolds_stress_pair(pg: PairGeometry, R_over_rho: dict, dim: int) -> list:
    """Reynolds-stress term, eq. (13): (R_a/rho_a + R_b/rho_b) . grad_a W_ab per dimension.

    Scattered antisymmetrically with the masses it is (1/rho) div(rho R) at both ends.
    """
    out = [None] * dim
    for (k, l), R in R_over_rho.items():
        Rab = (R[pg.i] + R[pg.j]) * pg.F
        terms = [(k, pg.rij[l])] + ([(l, pg.rij[k])] if k != l else [])
        for row, r_comp in terms:
            out[row] = Rab * r_comp if out[row] is None else out[row] + Rab * r_comp
    return out

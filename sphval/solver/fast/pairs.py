"""Pair terms of Yang & Peng's scheme as compiled scalar functions (Numba).

Each function is the twin of the one of the same name in :mod:`sphval.solver.equations`
or :mod:`sphval.solver.turbulence` and repeats its arithmetic in the same order, for one
pair (a, b) seen from a: ``r = r_a - r_b``, ``u = U_a - U_b``, ``F = (1/r) dW/dr`` at |r|,
so ``grad_a W_ab = r F`` (eq. (8)). Every term is symmetric or antisymmetric under a <-> b
*exactly* in floating point (IEEE addition and multiplication commute), so the value a
particle gathers from its own row is bit-for-bit the one the NumPy reference scatters to it
from the pair (min(a, b), max(a, b)); only the order of the sum over neighbours differs.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, error_model="numpy", inline="always")
def continuity_pair(dot_ur: float, F: float) -> float:
    """Continuity, eq. (10): U_ab . grad_a W_ab = (U_ab . r_ab) F (times m_b)."""
    return dot_ur * F


@njit(cache=True, error_model="numpy", inline="always")
def pressure_pair(p_over_rho2_a: float, p_over_rho2_b: float, F: float) -> float:
    """Pressure gradient, eq. (11): -(P_a/rho_a^2 + P_b/rho_b^2) F, the factor of r_ab."""
    return -(p_over_rho2_a + p_over_rho2_b) * F


@njit(cache=True, error_model="numpy", inline="always")
def laminar_viscosity_pair(rho_a: float, rho_b: float, eight_mu: float, r2: float, F: float,
                           eps2: float) -> float:
    """Laminar viscosity, eq. (12): 8 mu r^2 F / ((rho_a + rho_b)^2 (r^2 + 0.01 h^2)),
    the factor of U_ab (``eight_mu`` = 8 mu, ``eps2`` = 0.01 h^2)."""
    rho_sum = rho_a + rho_b
    return eight_mu * r2 * F / (rho_sum * rho_sum * (r2 + eps2))


@njit(cache=True, error_model="numpy", inline="always")
def artificial_viscosity_pair(dot_ur: float, rho_a: float, rho_b: float, alpha_c_h: float,
                              r2: float, F: float, eps2: float) -> float:
    """Monaghan artificial viscosity: -Pi_ab F with Pi_ab = -alpha c h min(U_ab . r_ab, 0) /
    (rhobar (r^2 + 0.01 h^2)), the factor of r_ab (``alpha_c_h`` = alpha c h)."""
    rho_bar = 0.5 * (rho_a + rho_b)
    pi_ab = -alpha_c_h * min(dot_ur, 0.0) / (rho_bar * (r2 + eps2))
    return -pi_ab * F


@njit(cache=True, error_model="numpy", inline="always")
def density_diffusion_pair(rho_a: float, rho_b: float, two_delta_h_c: float, r2: float,
                           F: float, eps2: float) -> float:
    """delta-SPH (Molteni & Colagrossi 2009): psi_ab = 2 delta h c (rho_a - rho_b) r^2 F /
    (r^2 + 0.01 h^2), times V_b; fluid-fluid pairs only (the caller decides)."""
    return two_delta_h_c * (rho_a - rho_b) * r2 * F / (r2 + eps2)


@njit(cache=True, error_model="numpy", inline="always")
def strain_pair_diagonal(u_k: float, r_k: float, F: float) -> float:
    """Strain rate, diagonal component: (U_ab)_k (r_ab)_k F (times -V_b; eq. (5)'s S)."""
    return u_k * r_k * F


@njit(cache=True, error_model="numpy", inline="always")
def strain_pair_off_diagonal(u_k: float, r_l: float, u_l: float, r_k: float, F: float) -> float:
    """Strain rate, off-diagonal: 0.5 ((U_ab)_k (r_ab)_l + (U_ab)_l (r_ab)_k) F (times -V_b)."""
    return 0.5 * (u_k * r_l + u_l * r_k) * F


@njit(cache=True, error_model="numpy", inline="always")
def reynolds_stress_pair(R_over_rho_a: float, R_over_rho_b: float, F: float) -> float:
    """Reynolds stress, eq. (13): (R_a/rho_a + R_b/rho_b)_kl F, to be multiplied by
    (r_ab)_l for row k (and by (r_ab)_k for row l when k != l)."""
    return (R_over_rho_a + R_over_rho_b) * F

"""The right-hand side: one interaction pass calling one function per physical term.

    d U_a / dt   = g - eq. (11) + eq. (12) + eq. (13)   = eq. (14)  [+ artificial viscosity, optional]
    d rho_a / dt = eq. (10)  [+ delta-SPH density diffusion, optional]

The continuity rate is evaluated by :func:`continuity_rate` on the pair geometry of the
same pass but with the velocity the integrator passes in (see :mod:`sphval.simulation`).
Wall particles are fixed: their density evolves (eq. (10)), their acceleration is not used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import SimConfig
from .eos import pressure_from_density
from .equations import (
    PairGeometry,
    artificial_viscosity_pair,
    continuity_pair,
    density_diffusion_pair,
    laminar_viscosity_pair,
    pair_geometry,
    pressure_pair,
    scatter_antisymmetric,
    scatter_symmetric,
)
from .turbulence import (
    eddy_viscosity,
    reynolds_stress,
    reynolds_stress_pair,
    strain_rate,
    strain_rate_norm_squared,
    yoshizawa_k,
)


@dataclass
class Rates:
    """Time derivatives and the by-products the time-step control and diagnostics use."""

    acceleration: list  # per dimension, (N,) (wall rows meaningless)
    diffusion_rate: np.ndarray  # (N,) density-diffusion part of d rho/dt (zeros when off)
    pressure: np.ndarray  # (N,)
    nu_t_max: float
    geometry: PairGeometry  # the pair geometry of this pass, reused by continuity_rate


def continuity_rate(pg: PairGeometry, velocity, mass, n: int) -> np.ndarray:
    """Continuity, eq. (10): d rho_a/dt = sum_b m_b U_ab . grad_a W_ab."""
    uij = [velocity[d][pg.i] - velocity[d][pg.j] for d in range(len(velocity))]
    return scatter_symmetric(pg, mass, continuity_pair(pg, uij), n)


def compute_rates(cfg: SimConfig, kernel, pairs, position, velocity, density, mass,
                  n_fluid: int) -> Rates:
    """Evaluate eqs. (10)-(15) (and the optional remedies) for all particles."""
    dim = cfg.dim
    n = position.shape[1]
    h = cfg.h
    pg = pair_geometry(pairs.i, pairs.j, position, kernel, h)
    uij = [velocity[d][pg.i] - velocity[d][pg.j] for d in range(dim)]
    pressure = pressure_from_density(density, cfg.rho0, cfg.sound_speed)  # eq. (15)

    # --- optional density diffusion (the continuity part is continuity_rate) -----------
    diffusion = np.zeros(n)
    if cfg.density_diffusion == "delta-sph":
        psi = density_diffusion_pair(pg, density, pg.j < n_fluid, cfg.delta, cfg.sound_speed, h)
        diffusion = scatter_antisymmetric(pg, mass / density, psi, n)

    # --- momentum, eq. (14): pressure (11) and laminar viscosity (12) -----------------
    radial = pressure_pair(pg, pressure / (density * density))  # factor of r_ab
    if cfg.artificial_viscosity > 0.0:
        radial = radial + artificial_viscosity_pair(pg, uij, density, cfg.artificial_viscosity,
                                                    cfg.sound_speed, h)
    visc = laminar_viscosity_pair(pg, density, cfg.viscosity, h)  # factor of U_ab
    pair_acc = [radial * pg.rij[d] + visc * uij[d] for d in range(dim)]

    # --- Reynolds stress, eq. (13), from the closure (5)-(6) ---------------------------
    nu_t_max = 0.0
    if cfg.turbulence == "smagorinsky":
        S = strain_rate(pg, uij, mass / density, n, dim)
        S2 = strain_rate_norm_squared(S, dim)
        S2[n_fluid:] = 0.0  # R is carried by fluid particles only
        nu_t = eddy_viscosity(S2, cfg.cs, h)
        k = yoshizawa_k(S2, cfg.cs, cfg.ci, h)
        R = reynolds_stress(S, nu_t, k, dim)
        R_over_rho = {key: val / density for key, val in R.items()}
        turb = reynolds_stress_pair(pg, R_over_rho, dim)
        pair_acc = [pair_acc[d] + turb[d] for d in range(dim)]
        nu_t_max = float(nu_t[:n_fluid].max(initial=0.0))

    acceleration = [scatter_antisymmetric(pg, mass, pair_acc[d], n) for d in range(dim)]
    acceleration[-1] -= cfg.gravity
    return Rates(acceleration, diffusion, pressure, nu_t_max, pg)

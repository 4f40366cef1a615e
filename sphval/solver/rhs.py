"""The right-hand side: one interaction pass calling one function per physical term.

    d U_a / dt   = g - eq. (11) + eq. (12) + eq. (13)   = eq. (14)  [+ artificial viscosity, optional]
    d rho_a / dt = eq. (10)  [+ delta-SPH density diffusion, optional]

The density rate is evaluated by :func:`density_rate` on the pair geometry of the same pass
but with the velocity the integrator passes in (see :mod:`sphval.solver.simulation`).
Wall particles are fixed: their density evolves (eq. (10)), their acceleration is not used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import SimConfig
from .eos import pressure_from_density
from .equations import (
    PairGeometry,
    PairWeights,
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
    """Accelerations and the by-products the time-step control and diagnostics use."""

    acceleration: list  # per dimension, (N,) (wall rows meaningless)
    pressure: np.ndarray  # (N,)
    nu_t_max: float
    geometry: PairGeometry  # the pair geometry of this pass, reused by density_rate
    density: np.ndarray  # the density this pass used (for the density diffusion)


def density_rate(cfg: SimConfig, rates: Rates, velocity, mass, n_fluid: int) -> np.ndarray:
    """d rho/dt: continuity, eq. (10), sum_b m_b U_ab . grad_a W_ab, plus the optional
    delta-SPH diffusion, on the pair geometry and density of the last force pass."""
    pg = rates.geometry
    n = len(rates.density)
    uij = [velocity[d][pg.i] - velocity[d][pg.j] for d in range(len(velocity))]
    masses = PairWeights.of(pg, mass)
    q = continuity_pair(pg, uij)
    if cfg.density_diffusion != "delta-sph":
        return scatter_symmetric(pg, masses, q, n)
    rho = rates.density
    psi = density_diffusion_pair(pg, rho, pg.j < n_fluid, cfg.delta, cfg.sound_speed, cfg.h)
    volumes = PairWeights.of(pg, mass / rho)
    # one scatter for both: continuity is symmetric in (a, b), diffusion antisymmetric
    return (np.bincount(pg.i, masses.at_i * q + volumes.at_i * psi, n)
            + np.bincount(pg.j, masses.at_j * q - volumes.at_j * psi, n))


def compute_rates(cfg: SimConfig, kernel, pairs, position, velocity, density, mass,
                  n_fluid: int) -> Rates:
    """Evaluate the momentum equation (14) with EOS (15) for all particles."""
    dim = cfg.dim
    n = position.shape[1]
    h = cfg.h
    pg = pair_geometry(pairs.i, pairs.j, position, kernel, h)
    uij = [velocity[d][pg.i] - velocity[d][pg.j] for d in range(dim)]
    pressure = pressure_from_density(density, cfg.rho0, cfg.sound_speed)  # eq. (15)
    if cfg.wall_pressure == "non-negative":
        # a dummy wall whose continuity density fell below rho0 (fluid receding from it)
        # would pull fluid onto the wall and hold it there; clamped, walls only push
        pressure[n_fluid:] = np.maximum(pressure[n_fluid:], 0.0)
    masses = PairWeights.of(pg, mass)

    # --- pressure (11) and laminar viscosity (12) ----------------------------------------
    radial = pressure_pair(pg, pressure / (density * density))  # factor of r_ab
    if cfg.artificial_viscosity > 0.0:
        radial = radial + artificial_viscosity_pair(pg, uij, density, cfg.artificial_viscosity,
                                                    cfg.sound_speed, h)
    visc = laminar_viscosity_pair(pg, density, cfg.viscosity, h)  # factor of U_ab
    pair_acc = [radial * pg.rij[d] + visc * uij[d] for d in range(dim)]

    # --- Reynolds stress, eq. (13), from the closure (5)-(6) ---------------------------
    nu_t_max = 0.0
    if cfg.turbulence == "smagorinsky":
        S = strain_rate(pg, uij, PairWeights.of(pg, mass / density), n, dim)
        S2 = strain_rate_norm_squared(S, dim)
        S2[n_fluid:] = 0.0  # R is carried by fluid particles only
        nu_t = eddy_viscosity(S2, cfg.cs, h)
        k = yoshizawa_k(S2, cfg.cs, cfg.ci, h)
        R = reynolds_stress(S, nu_t, k, dim)
        R_over_rho = {key: val / density for key, val in R.items()}
        turb = reynolds_stress_pair(pg, R_over_rho, dim)
        pair_acc = [pair_acc[d] + turb[d] for d in range(dim)]
        nu_t_max = float(nu_t[:n_fluid].max(initial=0.0))

    acceleration = [scatter_antisymmetric(pg, masses, pair_acc[d], n) for d in range(dim)]
    acceleration[-1] -= cfg.gravity
    return Rates(acceleration, pressure, nu_t_max, pg, density.copy())

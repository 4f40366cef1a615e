"""The right-hand side: one wall pass, then one interaction pass calling one function per
physical term, each term the entry of its registry (:mod:`sphval.solver.models`).

    d U_a / dt   = g - eq. (11) + eq. (12) + eq. (13)   = eq. (14)  [+ artificial viscosity]
                   [+ the wall model's bed friction, :func:`bed_friction_term`]
    d rho_a / dt = eq. (10)  [+ density diffusion]

The wall pass (``wall_model``, :mod:`sphval.solver.walls`) runs first and sets the pressure,
density and velocity of the dummy wall particles; the pair terms consume those per-particle
arrays (a compiled backend of the pair loops can consume the same arrays). The density rate
is evaluated by :func:`density_rate` on the pair geometry of the same pass but with the
velocity the integrator passes in (see :mod:`sphval.solver.simulation`). Wall particles do
not move with the fluid: their acceleration is not used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import SimConfig
from .eos import pressure_from_density
from .equations import (
    PairGeometry,
    PairWeights,
    continuity_pair,
    laminar_viscosity_pair,
    pair_geometry,
    pressure_pair,
    scatter_antisymmetric,
)
from .models import (
    ARTIFICIAL_VISCOSITY,
    DENSITY_DIFFUSION,
    TURBULENCE,
    WALL_MODELS,
    WALL_PRESSURE,
)
from .wall_friction import bed_surface_rows, bed_weights_from_pairs
from .walls import WallContext, WallState, free_slip_velocity, wall_sums


@dataclass
class Rates:
    """Accelerations and the by-products the time-step control and diagnostics use."""

    acceleration: list  # per dimension, (N,) (wall rows meaningless)
    pressure: np.ndarray  # (N,)
    nu_t_max: float
    geometry: PairGeometry  # the pair geometry of this pass, reused by density_rate
    density: np.ndarray  # the density this pass used (wall rows: the wall model's)
    velocity: list | None = None  # the velocity the pair terms used (wall rows: the wall model's)


def density_rate(cfg: SimConfig, rates: Rates, velocity, mass, n_fluid: int) -> np.ndarray:
    """d rho/dt: continuity, eq. (10), sum_b m_b U_ab . grad_a W_ab, plus the selected
    density diffusion, on the pair geometry and density of the last force pass."""
    pg = rates.geometry
    n = len(rates.density)
    uij = [velocity[d][pg.i] - velocity[d][pg.j] for d in range(len(velocity))]
    masses = PairWeights.of(pg, mass)
    dot = uij[0] * pg.rij[0]
    for d in range(1, len(uij)):
        dot = dot + uij[d] * pg.rij[d]
    q = continuity_pair(dot, pg.F)
    return DENSITY_DIFFUSION[cfg.density_diffusion].apply(pg, masses, q, rates.density, mass, n,  # type: ignore[misc]  # every entry of this registry has apply
                                                          n_fluid, cfg)


def wall_pass(cfg: SimConfig, walls: WallContext | None, kernel, pg: PairGeometry, velocity,
              density, n_fluid: int) -> WallState:
    """The pass before the pair forces: EOS (15) for every particle, then the wall model's
    wall rows (pressure, density, velocity) and the wall-pressure clamp. Its arrays are all
    the pair terms need of the walls."""
    pressure = pressure_from_density(density, cfg.rho0, cfg.sound_speed)  # eq. (15)
    wall = WALL_MODELS[cfg.wall_model].apply(cfg, walls, kernel, pg, velocity, density, pressure)  # type: ignore[misc]  # every entry of this registry has apply
    wall.pressure[n_fluid:] = WALL_PRESSURE[cfg.wall_pressure].apply(wall.pressure[n_fluid:])  # type: ignore[misc]  # every entry of this registry has apply
    wall.velocity = free_slip_velocity(cfg, walls, kernel, pg, wall.velocity)
    return wall


def compute_rates(cfg: SimConfig, kernel, pairs, position, velocity, density, mass,
                  n_fluid: int, walls: WallContext | None = None,
                  geometry: PairGeometry | None = None,
                  turbulence_density=None) -> Rates:
    """Evaluate the momentum equation (14) with EOS (15) for all particles.

    ``walls``: what the wall model needs beyond the state (built once per run by
    :func:`sphval.solver.simulation.wall_context`; the ``continuity`` model needs none).
    ``geometry``: the pair geometry of ``position`` when the caller has it.
    ``turbulence_density``: the density the strain rate's volumes m/rho and R/rho use, where
    it is not ``density``'s wall state (the staggered step: :func:`staggered_rates`)."""
    dim = cfg.dim
    n = position.shape[1]
    h = cfg.h
    pg = pair_geometry(pairs.i, pairs.j, position, kernel, h) if geometry is None else geometry
    wall = wall_pass(cfg, walls, kernel, pg, velocity, density, n_fluid)
    pressure, density = wall.pressure, wall.density
    uij = [wall.velocity[d][pg.i] - wall.velocity[d][pg.j] for d in range(dim)]
    masses = PairWeights.of(pg, mass)

    # --- pressure (11), artificial viscosity and laminar viscosity (12) ------------------
    p_over_rho2 = pressure / (density * density)
    radial = pressure_pair(p_over_rho2[pg.i], p_over_rho2[pg.j], pg.F)  # factor of r_ab
    radial = ARTIFICIAL_VISCOSITY[cfg.artificial_viscosity].apply(pg, radial, uij, density, cfg)  # type: ignore[misc]  # every entry of this registry has apply
    visc = laminar_viscosity_pair(density[pg.i], density[pg.j], cfg.viscosity, h, pg.r2,
                                  pg.F)  # factor of U_ab
    pair_acc = [radial * pg.rij[d] + visc * uij[d] for d in range(dim)]

    # --- Reynolds stress, eq. (13), from the closure (5)-(6) ---------------------------
    rho_turb = density if turbulence_density is None else turbulence_density
    pair_acc, nu_t_max = TURBULENCE[cfg.turbulence].apply(pg, uij, pair_acc, rho_turb, mass, n,  # type: ignore[misc]  # every entry of this registry has apply
                                                          n_fluid, cfg)

    acceleration = [scatter_antisymmetric(pg, masses, pair_acc[d], n) for d in range(dim)]
    acceleration[-1] -= cfg.gravity
    friction = bed_friction_term(cfg, walls, kernel, pg, position, velocity, density, n_fluid)
    if friction is not None:  # the wall model's bed friction law (sphval.solver.wall_friction)
        for d in range(dim):
            acceleration[d][:n_fluid] += friction[d]
    return Rates(acceleration, pressure, nu_t_max, pg, density.copy(), wall.velocity)


def bed_friction_term(cfg: SimConfig, walls: WallContext | None, kernel, pg: PairGeometry,
                      position, velocity, density, n_fluid: int) -> list | None:
    """The bed's friction on the fluid rows [m/s^2] where the wall model has a friction law
    (``WallLaw.bed_friction``, :mod:`sphval.solver.wall_friction`), else None: the weights
    S_a over the bed-surface rows from the walls' Shepard sums, then the law at each fluid
    particle's own velocity and height."""
    law = WALL_MODELS[cfg.wall_model].extra.bed_friction
    if law is None or walls is None:
        return None
    zeros = np.zeros(len(density))  # only the sums of W are used
    sum_w = wall_sums(cfg, walls, kernel, pg, velocity, zeros, zeros)[0]
    surface = bed_surface_rows(position[:, n_fluid:], walls.bed, cfg.dx)
    weight = bed_weights_from_pairs(cfg, n_fluid, kernel, pg, surface, sum_w)
    return law(cfg, position, velocity, n_fluid, weight)


def staggered_rates(cfg: SimConfig, kernel, pairs, position, velocity, density, mass,
                    n_fluid: int, walls: WallContext | None, dt: float) -> Rates:
    """The two passes of the staggered step (:mod:`sphval.solver.integrators`), both at the
    new positions x^{n+1}:

    1. d rho/dt = eq. (10) at (x^{n+1}, U^{n+1/2}) [+ density diffusion at rho^n], and the
       strain rate of the closure (5)-(6) from the same pairs with volumes m/rho^n;
       ``density`` (rho^n, every row) is advanced in place to rho^{n+1} = rho^n + dt d rho/dt;
    2. eqs. (11)-(14) at (x^{n+1}, rho^{n+1}, U^{n+1/2}), the Reynolds stress R/rho^n of
       pass 1.

    The wall state of pass 1 is the wall model's at rho^n (the integrator admits only wall
    models whose wall state needs no sums over the fluid, so the velocity is the state's)."""
    pg = pair_geometry(pairs.i, pairs.j, position, kernel, cfg.h)
    before = wall_pass(cfg, walls, kernel, pg, velocity, density, n_fluid)
    first = Rates([], before.pressure, 0.0, pg, before.density.copy(), before.velocity)
    density += dt * density_rate(cfg, first, velocity, mass, n_fluid)
    return compute_rates(cfg, kernel, pairs, position, velocity, density, mass, n_fluid, walls,
                         geometry=pg, turbulence_density=first.density)

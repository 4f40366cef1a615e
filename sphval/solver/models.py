"""Model registries: every switchable term of the scheme is a named entry.

A configuration field that selects a model (``density_diffusion``, ``artificial_viscosity``,
``turbulence``, ``k_closure``, ``wall_model``, ``wall_pressure``, ``gate``, ``timestep``,
``kernel``, ``start``) names an entry of one registry below. A switched-off term is its ``none``
entry: the right-hand side (:mod:`sphval.solver.rhs`) calls the selected entry's function
and never tests a flag. The registries are the single source for

* :func:`sphval.solver.config.validate` (the allowed names),
* :func:`canonical_parameters` (a parameter of an inactive model, e.g. ``cs`` with
  ``turbulence = "none"``, is set to the field's default in the resolved configuration,
  so that it cannot split the cache),
* ``sphval list`` and the generated table ``docs/models.md`` (:func:`models_markdown`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .equations import (
    PairWeights,
    artificial_viscosity_pair,
    density_diffusion_pair,
    hydrostatic_density_diffusion_pair,
    scatter_symmetric,
)
from .integrators import LEAPFROG, STAGGERED
from .kernels import KERNELS, make_kernel
from .start import DAMPED, RELEASED
from .turbulence import (
    eddy_viscosity,
    mixing_length_width,
    particle_spacing_width,
    reynolds_stress,
    reynolds_stress_force,
    strain_rate,
    strain_rate_norm_squared,
    yoshizawa_k,
)
from .walls import (
    LOG_LAW_BED,
    WallLaw,
    adami_free_slip_bed_from_sums,
    adami_free_slip_bed_wall_pass,
    adami_free_slip_from_sums,
    adami_free_slip_wall_pass,
    adami_from_sums,
    adami_log_law_bed_wall_pass,
    adami_wall_pass,
    clamp_non_negative,
    continuity_wall,
    continuity_wall_pass,
    fixed_hydrostatic_wall,
    fixed_hydrostatic_wall_pass,
)


@dataclass(frozen=True)
class Model:
    """One entry of a registry.

    ``params``: the configuration fields used by this model only (canonicalised to their
    defaults when the model is not selected); ``paper``: what the paper says about it
    ("the paper's": the paper uses it; "open": the paper does not say, a
    choice; "not in the paper": a remedy or alternative); ``apply``: the model's function (its
    signature is the registry's, see each registry's comment); ``compiled``: the integer code
    by which the compiled backend's loops select this entry (:mod:`sphval.solver.fast.terms`),
    or None where only the NumPy backend implements it; ``extra``: what else both backends
    take from the entry (a k closure's filter width, a wall model's combination of its
    sums), so that neither switches on the model's name."""

    name: str
    description: str
    params: tuple = ()
    paper: str = "not in the paper"
    apply: Callable | None = None
    compiled: int | None = None
    extra: Any = None


def _registry(*models: Model) -> dict[str, Model]:
    return {m.name: m for m in models}


# --- density diffusion: apply(pg, masses, q, rho, mass, n, n_fluid, cfg) -> d rho/dt -----------
def _continuity_only(pg, masses, q, rho, mass, n, n_fluid, cfg):
    """Continuity, eq. (10), alone: sum_b m_b U_ab . grad_a W_ab."""
    return scatter_symmetric(pg, masses, q, n)


def _continuity_delta_sph(pg, masses, q, rho, mass, n, n_fluid, cfg):
    """Continuity, eq. (10), plus the delta-SPH diffusion (Molteni & Colagrossi 2009)."""
    psi = density_diffusion_pair(rho[pg.i], rho[pg.j], cfg.delta, cfg.sound_speed, cfg.h,
                                 pg.r2, pg.F)
    return _continuity_plus_diffusion(pg, masses, q, np.where(pg.j < n_fluid, psi, 0.0), rho,
                                      mass, n)


def _continuity_hydrostatic_delta_sph(pg, masses, q, rho, mass, n, n_fluid, cfg):
    """Continuity, eq. (10), plus delta-SPH on the dynamic density (Fourtakas et al. 2019)."""
    psi = hydrostatic_density_diffusion_pair(rho[pg.i], rho[pg.j], pg.rij[-1], cfg.delta,
                                             cfg.sound_speed, cfg.h, cfg.rho0, cfg.gravity,
                                             pg.r2, pg.F)
    return _continuity_plus_diffusion(pg, masses, q, np.where(pg.j < n_fluid, psi, 0.0), rho,
                                      mass, n)


def _continuity_plus_diffusion(pg, masses, q, psi, rho, mass, n):
    """sum_b m_b q_ab + sum_b V_b psi_ab at a (q symmetric, psi antisymmetric in (a, b))."""
    volumes = PairWeights.of(pg, mass / rho)
    # one scatter for both: continuity is symmetric in (a, b), diffusion antisymmetric
    return (np.bincount(pg.i, masses.at_i * q + volumes.at_i * psi, n)
            + np.bincount(pg.j, masses.at_j * q - volumes.at_j * psi, n))


DENSITY_DIFFUSION = _registry(
    Model("none", "continuity eq. (10) only (the paper as written)", paper="the paper's",
          apply=_continuity_only, compiled=0),
    Model("delta-sph", "delta-SPH density diffusion, Molteni & Colagrossi 2009, fluid-fluid "
          "pairs (remedy for the pressure checkerboard; default)", params=("delta",),
          apply=_continuity_delta_sph, compiled=1),
    Model("delta-sph-hydrostatic", "delta-SPH on the dynamic density rho - rho_hydrostatic, "
          "Fourtakas et al. 2019 (Comput. Fluids 190): zero at hydrostatic rest, fluid-fluid "
          "pairs", params=("delta",), apply=_continuity_hydrostatic_delta_sph, compiled=2),
)


# --- artificial viscosity: apply(pg, radial, uij, density, cfg) -> radial pair factor ------------
def _no_artificial_viscosity(pg, radial, uij, density, cfg):
    return radial


def _monaghan(pg, radial, uij, density, cfg):
    """Monaghan's artificial viscosity added to the pressure term's factor of r_ab."""
    dot = uij[0] * pg.rij[0]
    for d in range(1, len(uij)):
        dot = dot + uij[d] * pg.rij[d]
    return radial + artificial_viscosity_pair(dot, density[pg.i], density[pg.j], cfg.av_alpha,
                                              cfg.sound_speed, cfg.h, pg.r2, pg.F)


ARTIFICIAL_VISCOSITY = _registry(
    Model("none", "no artificial viscosity (the paper; default)", paper="the paper's",
          apply=_no_artificial_viscosity, compiled=0),
    Model("monaghan", "Monaghan artificial viscosity Pi_ab with coefficient av_alpha "
          "(approaching pairs only)", params=("av_alpha",), apply=_monaghan, compiled=1),
)


# --- k closure: Yoshizawa's k = C_I Delta^2 2S:S; extra(cfg) -> the filter width Delta [m] -------
def _yoshizawa(S2, cfg):
    return yoshizawa_k(S2, cfg.ci, K_CLOSURES[cfg.k_closure].extra(cfg))


K_CLOSURES = _registry(
    Model("mixing-length", "k = C_I (Cs h)^2 2S:S: the filter width is the mixing length "
          "l = Cs h of eq. (6) (default)", paper="open", apply=_yoshizawa, compiled=0,
          extra=mixing_length_width),
    Model("dalrymple-rogers", "k = C_I dx^2 2S:S: the filter width is the particle spacing "
          "(Dalrymple & Rogers 2006, DualSPHysics)", paper="open", apply=_yoshizawa,
          compiled=0, extra=particle_spacing_width),
)


# --- turbulence: apply(pg, uij, pair_acc, density, mass, n, n_fluid, cfg) -> (pair_acc, nu_t_max) -
def _laminar(pg, uij, pair_acc, density, mass, n, n_fluid, cfg):
    return pair_acc, 0.0


def _smagorinsky(pg, uij, pair_acc, density, mass, n, n_fluid, cfg):
    """Reynolds stress, eq. (13), from the closure (5)-(6) and the selected k closure."""
    dim = cfg.dim
    S = strain_rate(pg, uij, PairWeights.of(pg, mass / density), n, dim)
    S2 = strain_rate_norm_squared(S, dim)
    S2[n_fluid:] = 0.0  # R is carried by fluid particles only
    nu_t = eddy_viscosity(S2, cfg.cs, cfg.h)
    k = K_CLOSURES[cfg.k_closure].apply(S2, cfg)
    R = reynolds_stress(S, nu_t, k, dim)
    R_over_rho = {key: val / density for key, val in R.items()}
    turb = reynolds_stress_force(pg, R_over_rho, dim)
    pair_acc = [pair_acc[d] + turb[d] for d in range(dim)]
    return pair_acc, float(nu_t[:n_fluid].max(initial=0.0))


TURBULENCE = _registry(
    Model("none", "laminar: eq. (14) without the Reynolds-stress term (13)", paper="not in the paper",
          apply=_laminar, compiled=0),
    Model("smagorinsky", "mixing-length eddy viscosity, eqs. (5)-(6), l = Cs h, k from "
          "k_closure (the paper; default)", params=("cs", "ci", "k_closure"), paper="the paper's",
          apply=_smagorinsky, compiled=1),
)


# --- wall model: a pass over the fluid-wall pairs BEFORE the pair forces (see walls.py) ----------
# apply(cfg, ctx, kernel, pg, velocity, density, pressure) -> WallState is the NumPy pass;
# extra = walls.WallLaw: called as extra(cfg, ctx, sums, velocity, density, pressure) -> WallState,
# the combination both backends run, and its bed_friction (None, or the bed's friction law added
# after the force pass); compiled = 1 where it needs the fluid sums of every wall row
# (walls.wall_sums), 0 if not
WALL_MODELS = _registry(
    Model("continuity", "dummy density evolved by continuity eq. (10), pressure from EOS (15) "
          "(a 'dynamic' wall; default)", paper="open", apply=continuity_wall_pass,
          compiled=0, extra=WallLaw(continuity_wall)),
    Model("fixed-hydrostatic", "dummy pressure from the initial hydrostatic field "
          "rho0 g (eta - z), never evolved", paper="open", apply=fixed_hydrostatic_wall_pass,
          compiled=0, extra=WallLaw(fixed_hydrostatic_wall)),
    Model("adami", "Adami, Hu & Adams 2012: dummy pressure extrapolated from the fluid "
          "(Shepard sum with the gravity term), density from EOS (15) inverted, velocity "
          "mirrored for no-slip in the viscous and strain-rate terms", paper="open",
          apply=adami_wall_pass, compiled=1, extra=WallLaw(adami_from_sums)),
    Model("adami-free-slip", "Adami, Hu & Adams 2012 pressure and density as 'adami', the "
          "wall free-slip in the viscous and strain-rate terms (its velocity there the "
          "fluid's own average: no shear)", paper="open",
          apply=adami_free_slip_wall_pass, compiled=1, extra=WallLaw(adami_free_slip_from_sums)),
    Model("adami-free-slip-bed", "Adami, Hu & Adams 2012 pressure and density as 'adami'; "
          "a slip condition per surface: the bed free-slip, the end and side walls and "
          "obstacles no-slip, in the viscous and strain-rate terms", paper="open",
          apply=adami_free_slip_bed_wall_pass, compiled=1,
          extra=WallLaw(adami_free_slip_bed_from_sums)),
    Model("adami-log-law-bed", "as 'adami-free-slip-bed', and the bed's friction from the "
          "smooth-wall law of the wall (kappa 0.41, E 9.8) as a traction on the fluid above "
          "it: a bed shear stress that does not depend on dx (sphval.solver.wall_friction)",
          paper="open", apply=adami_log_law_bed_wall_pass, compiled=1, extra=LOG_LAW_BED),
)


# --- wall pressure clamp: apply(pressure_of_walls) -> pressure_of_walls --------------------------
WALL_PRESSURE = _registry(
    Model("eos", "no clamp: the wall model's pressure as it is (can be negative and pull)",
          paper="open", apply=lambda p: p, compiled=0),
    Model("non-negative", "wall pressure clamped at 0: walls push, never pull (default)",
          apply=clamp_non_negative, compiled=0),
)


# --- gate: the lift motion z_bottom(t) of an optional gate (see walls.gate_lift) -----------------
GATES = _registry(
    Model("none", "no gate: the column is released at t = 0 (the paper's idealisation; default)",
          paper="the paper's"),
    Model("constant-speed", "gate lifted at gate_speed from t = 0: z = V t",
          params=("gate_speed", "gate_slip")),
    Model("constant-acceleration", "gate lifted with gate_acceleration from rest: z = a t^2 / 2",
          params=("gate_acceleration", "gate_slip")),
    Model("polynomial", "gate lift z = sum_k c_k t^k (k = 1, 2, ...; gate_coefficients c_1, c_2, ...)",
          params=("gate_coefficients", "gate_slip")),
)


# --- sound speed: how c in EOS (15) is set (resolved before the run, the same for both backends) --
SOUND_SPEEDS = _registry(
    Model("fixed", "c = sound_speed as given (the paper: 35 m/s; default)", paper="the paper's"),
    Model("ratio", "c = sound_speed_ratio sqrt(g H1), a multiple of the shallow-water wave speed "
          "of the initial depth (how most weakly-compressible codes set it; e.g. 50 in "
          "TrixiParticles' Lobovsky runs)", params=("sound_speed_ratio",)),
    Model("flow", "c = sound_speed_flow_factor sqrt(2 g H), H = max(H1, H2): a multiple of the "
          "free-fall speed of the deepest initial water, the scale of a dam break's largest "
          "speeds (c >= 10 x the largest speed is the usual weakly-compressible rule)",
          params=("sound_speed_flow_factor",)),
)


# --- time integrator (sphval.solver.integrators): extra = the step's two hooks ----------------------
INTEGRATORS = _registry(
    Model("leapfrog", "kick-drift-kick, the density advanced like a position on the last force "
          "pass's geometry: three neighbour passes a step (density, strain, force; default)",
          paper="open", extra=LEAPFROG, compiled=0),
    Model("staggered", "kick-drift-kick with the density rate and the strain rate in one pass at "
          "x^{n+1}, then the forces: two neighbour passes a step (walls whose state needs no "
          "fluid sums only)", paper="open", extra=STAGGERED, compiled=1),
)


# --- start (sphval.solver.start): extra.damp(cfg, t, dt, velocity, mass, n_fluid) -> J removed,
# called by the shared Python integrator after each step
START = _registry(
    Model("none", "the fluid released from the hydrostatic initial state at t = 0 (default)",
          paper="the paper's", extra=RELEASED),
    Model("damped", "velocity damping dU/dt = -beta(t) U over the first start_damping_time "
          "seconds (beta a half-cosine ramp to 0, a free motion attenuated 1000 x), its removed "
          "kinetic energy counted in the sanity gate's energy budget", params=("start_damping_time",),
          extra=DAMPED),
)


# --- time step -----------------------------------------------------------------------------------
TIMESTEPS = _registry(
    Model("adaptive", "CFL, force and viscous limits (default)",
          params=("cfl", "force_cfl", "viscous_cfl")),
    Model("fixed", "fixed dt (the paper: 5e-6 s in 2D at dx = 1 mm, 2e-5 s in 3D at 0.01 m)",
          params=("dt",), paper="the paper's"),
)


def _kernel_registry() -> dict[str, Model]:
    params = {"gaussian": ("gaussian_cutoff",)}
    return {name: Model(name, make_kernel(name, 2).description, params.get(name, ()),
                        "the paper's" if name in ("double-cosine", "gaussian") else "not in the paper",
                        compiled=cls.compiled)
            for name, cls in KERNELS.items()}


KERNEL_MODELS = _kernel_registry()


# selector field -> (title, registry); the order is the order of `sphval list` and docs/models.md
REGISTRIES: dict[str, tuple[str, dict[str, Model]]] = {
    "kernel": ("kernels", KERNEL_MODELS),
    "density_diffusion": ("density diffusion", DENSITY_DIFFUSION),
    "artificial_viscosity": ("artificial viscosity", ARTIFICIAL_VISCOSITY),
    "turbulence": ("turbulence models", TURBULENCE),
    "k_closure": ("k closures (turbulence = smagorinsky)", K_CLOSURES),
    "wall_model": ("wall models (dummy-particle pressure)", WALL_MODELS),
    "wall_pressure": ("wall pressure clamp", WALL_PRESSURE),
    "gate": ("gate (release of the column)", GATES),
    "sound_speed_model": ("sound speed", SOUND_SPEEDS),
    "timestep": ("time step", TIMESTEPS),
    "integrator": ("time integrator", INTEGRATORS),
    "start": ("start (how the run leaves the initial state)", START),
}
# Which entries the Numba backend (sphval.solver.fast) implements: those with a ``compiled``
# code, plus the selectors it takes whole from the shared Python code (the gate's motion, the
# time step and the sound speed, resolved before the run, and the start, applied by the shared
# integrator: the same for both backends). A setting
# it lacks runs on the NumPy backend, and the run's execution record says so
# (sphval.solver.backends.numba_missing); the `numba` column of docs/models.md is generated
# from it.
SHARED_WITH_NUMBA = ("gate", "sound_speed_model", "timestep", "start")
NUMBA_MODELS = {
    field: tuple(name for name, m in registry.items()
                 if field in SHARED_WITH_NUMBA or m.compiled is not None)
    for field, (_, registry) in REGISTRIES.items()
}


def numba_implements(field: str, name: str) -> bool:
    """Whether the Numba backend implements entry ``name`` of selector ``field``."""
    return name in NUMBA_MODELS.get(field, ())


# a selector that is itself a parameter of another model: active only when that model is
PARENT = {"k_closure": ("turbulence", "smagorinsky")}


def inactive_parameters(values: dict) -> list[str]:
    """The parameter fields of the models not selected in ``values`` (field -> value)."""
    out = []
    for selector, (_, registry) in REGISTRIES.items():
        parent = PARENT.get(selector)
        active = parent is None or values[parent[0]] == parent[1]
        used = registry[values[selector]].params if active else ()
        for model in registry.values():
            out += [p for p in model.params if p not in used and p not in out]
    return out


def canonical_parameters(values: dict, defaults: dict) -> dict:
    """``values`` with every inactive model's parameters set to the field default."""
    out = dict(values)
    for p in inactive_parameters(values):
        out[p] = defaults[p]
    return out


def models_markdown(field_docs: dict[str, str] | None = None) -> str:
    """The table of every registry, as in ``docs/models.md`` (generated, tested to match)."""
    lines = ["# Models (generated from `sphval/solver/models.py`; do not edit by hand)", "",
             "Every switchable term is a registry entry; `none` is a model, not a flag. A "
             "parameter of a model that is not selected is set to its default in the resolved "
             "configuration (canonicalised), so it never splits the cache. Both backends run every "
             "entry marked `yes` in the `numba` column (`NUMBA_MODELS` in "
             "`sphval/solver/models.py`); an entry marked `no` runs on the NumPy backend "
             "even where `--backend numba` is asked for, and `meta.json` records the fallback. "
             "Regenerate with `python -m sphval.solver.models > docs/models.md`.", ""]
    for selector, (title, registry) in REGISTRIES.items():
        lines += [f"## {title} (`{selector}`)", "",
                  "| name | parameters | in the paper | numba | description |",
                  "|---|---|---|---|---|"]
        for m in registry.values():
            params = ", ".join(f"`{p}`" for p in m.params) or "-"
            numba = "yes" if numba_implements(selector, m.name) else "no (runs on numpy)"
            lines.append(f"| `{m.name}` | {params} | {m.paper} | {numba} | {m.description} |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    print(models_markdown(), end="")

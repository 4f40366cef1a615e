"""Equation of state, Yang & Peng eq. (15), in both directions."""

from __future__ import annotations

import math

import numpy as np

from .errors import ConfigError


def pressure_from_density(rho, rho0: float, c: float):
    """Linear weakly-compressible EOS, eq. (15): P = c^2 (rho - rho0)."""
    return c * c * (np.asarray(rho) - rho0)


def density_from_pressure(p, rho0: float, c: float):
    """Inverse of eq. (15): rho = rho0 + P / c^2."""
    return rho0 + np.asarray(p) / (c * c)


def water_depth(cfg) -> float:
    """H: the highest initial water surface above the bed [m], max(H1, H2)."""
    return max(cfg.column_height, cfg.downstream_depth)


def flow_speed_scale(gravity: float, depth: float) -> float:
    """sqrt(2 g H) [m/s]: the free-fall speed of a water depth H, the scale of a dam break's
    speeds (Ritter's dry-bed front runs at 2 sqrt(g H) = sqrt(2) times it)."""
    return math.sqrt(2.0 * gravity * depth)


# The largest Mach number sqrt(2 g H) / c a run may start with. A weakly-compressible scheme's
# density error grows as Ma^2; Ritter's dry-bed front runs at sqrt(2) sqrt(2 g H), so at this
# bound the front's Mach number is 0.28 and its density error ~8 %, near the default
# density_error_limit (10 %) at which a run is stopped. Above it the run would not be
# weakly compressible: it is refused before it starts.
FLOW_MACH_LIMIT = 0.2


def mach_number(speed: float, c: float) -> float:
    """Ma = speed / c."""
    return speed / c


def sound_speed_for_flow(factor: float, gravity: float, depth: float) -> float:
    """The numerical sound speed c = factor * sqrt(2 g H) [m/s] (``sound_speed_model =
    'flow'``): ``factor`` times the flow's speed scale :func:`flow_speed_scale`, so that the
    Mach number of the flow, and with it the density error (~ Ma^2), is the same in every
    case whatever its size."""
    return factor * flow_speed_scale(gravity, depth)


def sound_speed_for_ratio(ratio: float, gravity: float, depth: float) -> float:
    """The numerical sound speed c = ratio * sqrt(g H) [m/s] for a sound-speed ratio
    c / sqrt(g H) (the shallow-water wave speed of the initial water depth H): the usual way
    weakly-compressible codes set c (10-20 is common; TrixiParticles' Lobovsky runs use 50;
    the default 35 m/s is 20 sqrt(g H) for Lobovsky's H = 0.3 m)."""
    return ratio * math.sqrt(gravity * depth)


def check_flow_mach(cfg) -> None:
    """The Mach bound: the flow's speed scale sqrt(2 g H) (H = max(H1, H2)) over c may not
    exceed :data:`sphval.solver.eos.FLOW_MACH_LIMIT` (a softer c is not weakly compressible)."""
    depth = water_depth(cfg)
    scale = flow_speed_scale(cfg.gravity, depth)
    ma = mach_number(scale, cfg.sound_speed)
    if ma > FLOW_MACH_LIMIT:
        if cfg.sound_speed_model == "flow":
            raise ConfigError(
                f"sound_speed_flow_factor={cfg.sound_speed_flow_factor:g} breaks the Mach bound: "
                f"Ma = sqrt(2 g H) / c = {ma:.3g} (allowed <= {FLOW_MACH_LIMIT:g}); allowed "
                f"sound_speed_flow_factor >= {1.0 / FLOW_MACH_LIMIT:g}")
        raise ConfigError(
            f"sound_speed={cfg.sound_speed:.4g} m/s breaks the Mach bound: sqrt(2 g H) = "
            f"{scale:.3g} m/s for H = {depth:g} m is Ma = {ma:.3g} of it (allowed <= "
            f"{FLOW_MACH_LIMIT:g}); allowed sound_speed >= {scale / FLOW_MACH_LIMIT:.4g} m/s")

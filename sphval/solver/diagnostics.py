"""Diagnostics sampled during a run (one row of ``timeseries.csv``)."""

from __future__ import annotations

import numpy as np

from .equations import pair_geometry
from .fronts import FrontContext, all_fronts, column_height
from .geometry import OBSTACLE


def fluid_neighbour_counts(pg, kernel, h, n_fluid: int) -> np.ndarray:
    """Number of fluid neighbours inside the kernel support, per fluid particle."""
    inside = (pg.r2 < (kernel.support * h) ** 2) & (pg.j < n_fluid)
    n = n_fluid
    return (np.bincount(pg.i[inside], minlength=n)[:n] + np.bincount(pg.j[inside], minlength=n)[:n])


def pressure_noise(pg, kernel, h, pressure, volume, n_fluid: int, scale: float) -> float:
    """RMS over fluid particles of (P_a - Pbar_a) / scale, Pbar the Shepard neighbour average.

    Pbar_a = sum_b V_b P_b W_ab / sum_b V_b W_ab over fluid particles b (a included); a
    checkerboard pressure field makes this large, a smooth one keeps it near zero.
    """
    fluid = pg.j < n_fluid
    i, j = pg.i[fluid], pg.j[fluid]
    w = kernel.w(np.sqrt(pg.r2[fluid]), h)
    w0 = float(kernel.w(np.array(0.0), h))
    p = pressure[:n_fluid]
    v = volume[:n_fluid]
    num = v * p * w0 + np.bincount(i, v[j] * p[j] * w, n_fluid) + np.bincount(j, v[i] * p[i] * w, n_fluid)
    den = v * w0 + np.bincount(i, v[j] * w, n_fluid) + np.bincount(j, v[i] * w, n_fluid)
    return float(np.sqrt(np.mean(((p - num / den) / scale) ** 2)))


def probe_velocity(cfg, kernel, position, velocity, volume, n_fluid: int) -> float:
    """Streamwise velocity at the probe point, Shepard-interpolated from fluid particles:
    u = sum_b V_b u_b W / sum_b V_b W over fluid b.

    NaN where the kernel support is mostly empty: sum_b V_b W < 0.5 over all particles b
    (fluid and wall: both fill space), or no fluid particle in the support at all."""
    point = [cfg.probe_x, cfg.probe_y] + ([cfg.probe_z] if cfg.dim == 3 else [])
    r2 = np.asarray(sum((position[d] - point[d]) ** 2 for d in range(cfg.dim)))
    near = np.flatnonzero(r2 < (kernel.support * cfg.h) ** 2)
    w = kernel.w(np.sqrt(r2[near]), cfg.h) * volume[near]
    is_fluid = near < n_fluid
    fluid_fill = float(w[is_fluid].sum())
    if fluid_fill <= 0.0 or float(w.sum()) < 0.5:
        return float("nan")
    return float(np.sum(w[is_fluid] * velocity[0][near[is_fluid]]) / fluid_fill)


def obstacle_force(rates, mass, kind, obstacle_kind: int) -> float:
    """Net streamwise force on the obstacle's wall particles [N]: sum of m_b a_b,x over them
    (their a_b holds only the fluid pair forces of eqs. (11)-(13), walls do not interact)."""
    sel = kind == obstacle_kind
    return float(np.sum(mass[sel] * rates.acceleration[0][sel]))


#: a bin counts as wet on a surface when its nearest fluid particle is closer than this [dx]:
#: farther, it is a droplet or a splash passing over, not water on the surface
GAP_CONTACT_DX = 3.0
#: the fewest wet bins a gap is measured over (fewer: NaN)
GAP_MIN_BINS = 3


def _median_gap(coord, bins, sign, plane, dx) -> float:
    """Median over the occupied bins of the nearest particle's distance from the plane, in dx:
    ``coord`` the coordinate normal to the surface, ``sign`` +1 for a floor (nearest = lowest),
    -1 for a wall at x = plane facing -x (nearest = largest x)."""
    if coord.size == 0:
        return float("nan")
    dist = sign * (coord - plane)  # >= 0 in the fluid
    _, inverse = np.unique(bins, axis=1, return_inverse=True)
    inverse = np.ravel(inverse)
    nearest = np.full(inverse.max() + 1, np.inf)
    np.minimum.at(nearest, inverse, dist)
    wet = nearest[nearest < GAP_CONTACT_DX * dx]
    if wet.size < GAP_MIN_BINS:
        return float("nan")
    return float(np.median(wet) / dx)


def dry_surface_gaps(cfg, position, n_fluid: int) -> tuple[float, float]:
    """How far the water rides above the surfaces that were dry at the start, in units of dx
    (a particle centre on a surface that water wets sits dx/2 from it): the floor downstream
    of the column, and the downstream wall x = tank_length. Each is the median over bins of
    width dx along the surface (x for the floor, z for the wall; and y in 3D) of the nearest
    fluid particle's distance, over the bins where that particle is within
    :data:`GAP_CONTACT_DX` dx (water on the surface, not a splash). NaN where the surface was
    wet at the start (a wet bed, a full tank) or fewer than :data:`GAP_MIN_BINS` bins are wet."""
    dx, dim = cfg.dx, cfg.dim
    if cfg.column_width >= cfg.tank_length:
        return float("nan"), float("nan")
    pos = position[:, :n_fluid]
    x, z = pos[0], pos[-1]
    floor = float("nan")
    if cfg.downstream_depth <= 0.0:
        sel = (x > cfg.column_width + dx) & (x < cfg.tank_length - 2.0 * dx)
        bins = [np.floor(x[sel] / dx)] + ([np.floor(pos[1][sel] / dx)] if dim == 3 else [])
        floor = _median_gap(z[sel], np.array(bins), +1.0, 0.0, dx)
    sel = z > cfg.downstream_depth + dx
    bins = [np.floor(z[sel] / dx)] + ([np.floor(pos[1][sel] / dx)] if dim == 3 else [])
    wall = _median_gap(x[sel], np.array(bins), -1.0, cfg.tank_length, dx)
    return floor, wall


def sample(cfg, kernel, geom, pairs, state, rates, mass, kind, n_fluid: int, reflections: int,
           dt: float, dt_limit: str, escaped: int) -> dict:
    """All diagnostics at the current state, as a flat dict (SI units in the keys)."""
    nf = n_fluid
    pos = state.position
    vel = state.velocity
    rho = state.density
    volume = mass / rho
    noise_scale = cfg.rho0 * cfg.gravity * cfg.column_height
    if hasattr(pairs, "fluid_sums"):  # the numba backend: the same sums over its CSR rows
        neighbours, noise = pairs.fluid_sums(pos, kernel, cfg.h, rates.pressure, volume, nf,
                                             noise_scale)
    else:
        pg = pair_geometry(pairs.i, pairs.j, pos, kernel, cfg.h)
        neighbours = fluid_neighbour_counts(pg, kernel, cfg.h, nf)
        noise = pressure_noise(pg, kernel, cfg.h, rates.pressure, volume, nf, noise_scale)
    ctx = FrontContext(pos[:, :nf], volume[:nf], neighbours, cfg.dx, cfg.h, kernel,
                       cfg.front_min_neighbours, cfg.tank_length,
                       centreline=0.5 * cfg.tank_width if cfg.dim == 3 else None,
                       bed_level=cfg.downstream_depth)
    fronts = all_fronts(ctx)
    speed2 = np.asarray(sum(vel[d][:nf] ** 2 for d in range(cfg.dim)))
    m = mass[:nf]
    row = {
        "t_s": state.t,
        "step": state.step,
        "dt_s": dt,
        "dt_limit": dt_limit,
        "x_front_m": fronts[cfg.front_estimator],
    }
    for name, value in fronts.items():
        row[f"x_front_{name}_m"] = value
    row.update({
        "column_height_m": column_height(ctx),
        "mass_kg": float(m.sum()),
        "kinetic_energy_J": float(0.5 * np.sum(m * speed2)),
        "potential_energy_J": float(cfg.gravity * np.sum(m * pos[-1][:nf])),
        "max_density_error": float(np.max(np.abs(rho[:nf] / cfg.rho0 - 1.0))),
        "pressure_noise": noise,
        "reflections": reflections,
        "escaped": escaped,
        "max_speed_m_per_s": float(np.sqrt(speed2.max())),
        "nu_t_max_m2_per_s": rates.nu_t_max,
    })
    row["floor_gap_dx"], row["wall_gap_dx"] = dry_surface_gaps(cfg, pos, nf)
    if geom.obstacles:
        row["obstacle_force_x_N"] = obstacle_force(rates, mass, kind, OBSTACLE)
    if cfg.probe_x >= 0:
        row["probe_u_m_per_s"] = probe_velocity(cfg, kernel, pos, vel, volume, nf)
    return row

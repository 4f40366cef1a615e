"""Every position of a configuration checked against the whole geometry, before anything runs.

:func:`check_geometry` raises :class:`~sphval.solver.errors.ConfigError` with one line
naming the bad value when:

* an obstacle is given in 2D (obstacles are 3D only), has an empty extent along one axis
  while the other is set, or does not lie inside the tank;
* the gate (``gate`` != "none") has no room: its slab of ``wall_layers`` cells,
  x in [d1, d1 + wall_layers dx], reaches the end wall x = L (nothing downstream of it), or
  cuts an obstacle;
* the gate's bottom edge z_b(t) (:func:`sphval.solver.walls.gate_lift`) goes below the bed
  z = 0 at some time of the run [0, t_end] (a polynomial with a negative leading motion);
  the minimum is found exactly, at the ends and at the real roots of dz_b/dt;
* a probe breaks a placement rule of :mod:`sphval.solver.probe_placement`, all geometric
  (the same at every dx): a pressure probe outside the tank or strictly inside an obstacle
  (however thin), or evaluated there; a wall sensor's face (``pressure_sensor_size``
  across) past the edge of the wall face it sits on (into the floor, off a box's face) or
  into an obstacle (the message gives the largest size that fits); a level gauge outside
  the tank, on an obstacle, or nearer than h to a wall (the tank's or an obstacle's side);
  the velocity probe (``probe_x`` >= 0) outside the tank or inside an obstacle;
* a fixed time step exceeds the stability limits (:func:`sphval.solver.sanity.fixed_dt_problem`);
* the probes would record more than :data:`MAX_PROBE_VALUES` values
  (:func:`probe_sample_count`, counted like the particles: before anything is allocated).

Called by :func:`sphval.solver.config.validate`, so every resolved configuration (command
line, experiment file, a cached ``config.json``) passes through it.
"""

from __future__ import annotations

import numpy as np

from .errors import ConfigError
from .geometry import tank_geometry
from .probe_placement import build_probes, check_placement, probe_columns
from .sanity import fixed_dt_problem
from .walls import gate_lift

_EPS = 1e-9  # [m]: positions are compared with this slack for rounding of the inputs

# The probes keep every sample in memory until probes.csv is written: 10^7 values are
# ~0.3 GB as Python rows and ~0.15 GB of CSV, ~30x the largest shipped run (Lobovsky at the
# experiment's 20 kHz: 25 001 rows x 13 columns = 3.3e5).
MAX_PROBE_VALUES = 10_000_000


def probe_sample_count(cfg) -> tuple[int, int]:
    """(rows, columns) of probes.csv: one row per sample time k / probe_rate in [0, t_end],
    the columns of :func:`sphval.solver.probes.probe_columns`; (0, 0) without probes."""
    pressure, levels = build_probes(cfg, tank_geometry(cfg))
    if not pressure and not levels:
        return 0, 0
    return int(cfg.probe_rate * cfg.t_end * (1 + 1e-9)) + 1, len(probe_columns(pressure, levels))


def _check_obstacle(cfg, geom) -> None:
    set_x = cfg.obstacle_x1 != cfg.obstacle_x0
    set_y = cfg.obstacle_y1 != cfg.obstacle_y0
    if cfg.dim == 2:
        if set_x or set_y or cfg.obstacle_height > 0:
            raise ConfigError(f"obstacle_x0..obstacle_height set in 2D (obstacle_x0="
                              f"{cfg.obstacle_x0}, obstacle_x1={cfg.obstacle_x1}): obstacles are "
                              "3D only; allowed all 0 with dim = 2")
        return
    if set_x != set_y or (set_x and (cfg.obstacle_x1 < cfg.obstacle_x0 or cfg.obstacle_y1 < cfg.obstacle_y0)):
        raise ConfigError(f"obstacle x {cfg.obstacle_x0}..{cfg.obstacle_x1}, y {cfg.obstacle_y0}.."
                          f"{cfg.obstacle_y1} is not a box; allowed obstacle_x0 < obstacle_x1 and "
                          "obstacle_y0 < obstacle_y1 (or all four 0: no obstacle)")
    for box in geom.obstacles:
        if (box.lo[0] < -_EPS or box.hi[0] > cfg.tank_length + _EPS or box.lo[1] < -_EPS
                or box.hi[1] > cfg.tank_width + _EPS):
            raise ConfigError(f"obstacle x {box.lo[0]}..{box.hi[0]}, y {box.lo[1]}..{box.hi[1]} "
                              f"is not inside the tank; allowed x in [0, {cfg.tank_length}], "
                              f"y in [0, {cfg.tank_width}]")


def gate_lowest(cfg) -> tuple[float, float]:
    """(lowest z_b over [0, t_end], the time it is reached) of the gate's bottom edge."""
    times = [0.0, cfg.t_end]
    if cfg.gate == "polynomial":
        # dz/dt = sum_k k c_k t^(k-1): its real roots inside the run are the candidates
        deriv = [k * c for k, c in enumerate(cfg.gate_coefficients, start=1)]
        if any(deriv[1:]):
            roots = np.roots(deriv[::-1])
            times += [float(r.real) for r in roots
                      if abs(r.imag) < 1e-12 and 0.0 < r.real < cfg.t_end]
    z = [(gate_lift(cfg, t)[0], t) for t in times]
    return min(z)


def _check_gate(cfg, geom) -> None:
    if cfg.gate == "none":
        return
    slab = (cfg.column_width, cfg.column_width + cfg.wall_layers * cfg.dx)
    if slab[1] > cfg.tank_length - _EPS:
        raise ConfigError(
            f"gate={cfg.gate!r} at column_width={cfg.column_width}: its slab x in "
            f"[{slab[0]:g}, {slab[1]:g}] m reaches the end wall x = tank_length = "
            f"{cfg.tank_length} (no water can flow past it); allowed column_width < "
            f"{cfg.tank_length - cfg.wall_layers * cfg.dx:g}")
    for box in geom.obstacles:
        if box.lo[0] < slab[1] and box.hi[0] > slab[0]:
            raise ConfigError(f"gate at x in [{slab[0]:g}, {slab[1]:g}] m cuts the obstacle at "
                              f"x {box.lo[0]}..{box.hi[0]}; move the obstacle or the column")
    z, t = gate_lowest(cfg)
    if z < -_EPS:
        what = (f"gate_coefficients={list(cfg.gate_coefficients)}" if cfg.gate == "polynomial"
                else f"gate={cfg.gate!r}")
        raise ConfigError(f"{what}: the gate's bottom edge goes below the bed (z = {z:.3g} m at "
                          f"t = {t:.3g} s); allowed a lift z(t) >= 0 over the run [0, {cfg.t_end}]")


def check_geometry(cfg) -> None:
    """Raise ConfigError (one line) for the first position that the geometry rules out
    (module docstring); return None when every position is consistent."""
    geom = tank_geometry(cfg)
    _check_obstacle(cfg, geom)
    _check_gate(cfg, geom)
    check_placement(cfg, geom)  # every probe (sphval.solver.probe_placement)
    rows, cols = probe_sample_count(cfg)
    if rows * cols > MAX_PROBE_VALUES:
        raise ConfigError(
            f"probe_rate={cfg.probe_rate:g} Hz x t_end={cfg.t_end:g} s would record ~{rows:.3g} "
            f"samples of {cols - 1} probes (~{rows * cols:.3g} values, ~{rows * cols * 16 / 1e9:.2g} GB "
            f"of probes.csv), above the limit of {MAX_PROBE_VALUES:.0e}; lower probe_rate")
    problem = fixed_dt_problem(cfg)
    if problem:
        raise ConfigError(problem)

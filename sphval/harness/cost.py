"""What a run will cost before it runs: particles, steps and CPU time from measured rates.

``sphval sweep --dry-run`` prints these estimates, and the sweep orders its runs by them
(longest first). ``sphval bench`` projects a whole run's wall time from its measured ms per
step with the same step model (:func:`projected_dt`, :func:`projected_rebuilds`).

The rates are a table per backend and dimension, (particles, particle-steps/s of one
thread): :data:`MEASURED_RATES` by default, any other table through ``estimate(cfg,
rates=...)``; :func:`rate_table_from_bench` makes one from ``sphval bench --json`` rows, and
``benchmarks/refresh_rates.py`` prints such a table (and the parallel efficiency) for pasting
here after a change of speed.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from ..solver.config import SimConfig
from ..solver.eos import water_depth
from ..solver.execution import Execution
from ..solver.geometry import DEFAULT_MAX_PARTICLES, estimate_particle_count
from ..solver.sanity import stability_limits
from ..solver.simulation import kernel_for

# backend -> {dim: ((particles, particle-steps/s of one thread), ...)}
RateTable = dict[str, dict[int, tuple[tuple[float, float], ...]]]

# numba backend, one thread, whole runs (rebuilds, sampling, probes, output included),
# particle-steps per CPU-second of the time loop, default scheme (Wendland C2, h = 1.5 dx),
# on the 2-core reference VM. Refreshed 2026-12-20 from the 15 whole 2D runs of the
# `paper` and `loads` experiments of 2026-12-19/20 (their meta.json: particles x steps /
# cpu_time_s; `benchmarks/estimate_check.py` lists them), the double-cosine runs converted
# to Wendland-equivalent rates by the reach scaling and :data:`KERNEL_COST` below:
# the column-3d sections (2.5 k particles) 1.18 (Wendland) and 1.14 (double cosine); the
# seven Lobovsky runs at H/50 (6.8 k) 0.73-0.99, median 0.84; at 1 mm (21-25 k) dry bed I
# 1.11 (Wendland) and 1.00 (double cosine), the tank 0.90, Lobovsky H/100 0.84 (median
# 0.95); dry bed II and the wet bed at 1 mm (62-76 k, double cosine, 2 threads) 0.84.
# The throughput barely moves with size in 2D; it moves with the VM's day (the bench's
# steps of dry bed I at 1 mm took 18-19 ms on 2026-12-19 and 25 ms on 2026-12-20) and with
# a run's rebuilds per step (a violent run such as Lobovsky rebuilds every 8 steps, dry
# bed I every 12). Per CPU-second because the VM was shared: wall-clock rates say more
# about the load than the code. (Before: a/10-a/200 rates of 2026-12-16 to 12-19, 0.99-1.48;
# they made the 2026-12-20 paper runs' estimates 1.2-2.3x optimistic.)
NUMBA_RATES_2D = ((2.5e3, 1.16e6), (6.8e3, 0.84e6), (2.4e4, 0.95e6), (7.6e4, 0.84e6))
# 3D: column-3d 0.04 m to 0.4 s 0.98e6 (an earlier session); 0.02 m 0.71e6 and 0.01 m
# 0.47e6 (`sphval bench`, quiet machine, 40 and 10 steps); the whole yeh-petroff-3d run at
# 0.01 m to 1 s (180 k particles, 12 650 steps, 2 threads) ran at 0.36e6 per CPU-second.
NUMBA_RATES_3D = ((1.0e4, 0.98e6), (4.3e4, 0.71e6), (2.2e5, 0.45e6))
# 2 threads vs 1, measured (bench, interleaved, quiet machine): 2D 1 mm 1.27-1.45x, 3D 0.02 m
# 1.5-1.6x, 0.01 m 1.43x; the whole 0.01 m run 0.565e6 on 2 threads against ~0.47e6 on one.
# The serial NumPy work of a step (integrator, EOS, copies: 10-15 % of it) and memory
# bandwidth shared by the two cores take the rest. 0.7 per thread is used.
NUMBA_PARALLEL_EFFICIENCY = 0.7

# Measured throughput, particle-steps per second on one core of the reference machine
# (2-core x86 VM, sphval 0.1.0, default scheme; whole runs with the other core busy, so
# pair rebuilds, sampling and output are included: ~20-30 % below `sphval bench`), as
# (particles, rate) per dimension. Throughput falls with size (cache misses; in 3D each
# particle has ~4x the neighbours of 2D). Estimates interpolate log-log, clamped at the ends.
#
# "numba": the compiled backend, per thread (NUMBA_RATES_* above).
MEASURED_RATES: RateTable = {
    "numpy": {
        2: ((1.8e3, 1.0e6), (5.1e3, 0.83e6), (2.5e4, 0.5e6)),
        3: ((1.0e4, 0.42e6), (4.3e4, 0.18e6), (2.2e5, 0.06e6)),
    },
    "numba": {
        2: NUMBA_RATES_2D,
        3: NUMBA_RATES_3D,
    },
}
# a numba run on T threads runs at T x PARALLEL_EFFICIENCY x its one-thread rate
PARALLEL_EFFICIENCY = NUMBA_PARALLEL_EFFICIENCY
MEASURED_REACH = 3.0  # kernel support over dx of the measured runs (Wendland C2: 2 x 1.5)

# The kernel's own cost: a kernel's rate over Wendland C2's at the same reach, after the
# reach scaling (reach / dx)^dim of the neighbour count. The first pass on a geometry
# evaluates F = (1/r) dW/dr at every slot of the full rows, and the double cosine's sine
# and cosine (eq. (16)) and the Gaussian's exponential (eq. (17)) cost more than Wendland's
# polynomial: that pass takes 20-22 ms a step on dry bed I at 1 mm against 9-10 ms, with
# fewer neighbours (h = 1.3 dx) or as many (1.5 dx). Measured 2026-12-20, `sphval bench`
# (numba, 1 thread, background paused; --set kernel=...): dry-bed-1 at 1 mm, 2 interleaved
# repeats, double cosine 0.66 / Wendland 1.01 M particle-steps per CPU-second = 0.65,
# Gaussian 0.35 / (1.01 x (3 / 4.5)^2) = 0.78; column-3d at 0.02 m, 3 repeats (the VM
# spread +-20 %), 0.67 and 0.88 (medians of the per-repeat ratios). One factor per kernel,
# the rounder of the two: estimates of the paper's scheme were 1.5-2.3x optimistic without.
KERNEL_COST: dict[str, float] = {"wendland-c2": 1.0, "double-cosine": 0.65, "gaussian": 0.8}


def nominal_rate(dim: int, n_particles: float, backend: str = "numba",
                 rates: RateTable | None = None) -> float:
    """Expected particle-steps/s of one thread for a run of ``n_particles`` in ``dim``
    dimensions on ``backend``, from ``rates`` (default :data:`MEASURED_RATES`)."""
    table = (MEASURED_RATES if rates is None else rates)[backend][3 if dim == 3 else 2]
    n = np.log([p for p, _ in table])
    r = np.log([q for _, q in table])
    return float(np.exp(np.interp(np.log(max(n_particles, 1.0)), n, r)))


# ----------------------------------------------------------------------------- estimates
# The mean over a dam break of its largest fluid speed max|u|, as a fraction of the Ritter
# front speed 2 sqrt(g H). Fitted to whole runs (numba, default scheme c = 35 m/s, to the
# presets' end; 2026-12-19): dry-bed-1 at dx = 0.01 and 0.005 m (to 0.25 s), lobovsky-2d at
# 0.012 m (to 1.25 s) and column-3d at 0.04 m (to 1 s) took 3046, 6099, 12 946 and 3140
# steps (the model at 0.6: 3057, 6114, 12 868, 3115) and rebuilt their pairs 246, 505, 1492
# and 414 times (the model: 281, 561, 1430, 397): mean speeds of 0.53-0.63 of it. The
# recorded finer runs (docs/results.md): dry-bed-1 at 1 mm 30 514 steps (the model 30 568),
# column-3d at 0.01 m 12 817 (12 460: 3 % fewer; its splashes at the column are faster).
MEAN_SPEED_FRACTION = 0.6


def flow_speed(cfg: SimConfig) -> float:
    """U = 2 sqrt(g H) [m/s], H the deepest initial water (:func:`~sphval.solver.sanity.
    water_depth`): the Ritter front speed of a dam break (the flow speed of
    :func:`~sphval.solver.sanity.fixed_dt_problem`)."""
    return 2.0 * math.sqrt(cfg.gravity * water_depth(cfg))


def run_speed(cfg: SimConfig) -> float:
    """The largest fluid speed max|u| averaged over a run: :data:`MEAN_SPEED_FRACTION` x
    :func:`flow_speed`. It sets both the mean acoustic time step and how often the pairs
    are rebuilt."""
    return MEAN_SPEED_FRACTION * flow_speed(cfg)


def projected_dt(cfg: SimConfig) -> float:
    """The mean time step of a whole run: a fixed dt as given, else the smallest stability
    limit at max|u| = :func:`run_speed` and max|a| = g (no turbulence).

    In a dam break the acoustic limit cfl h / (c + max|u|) sets dt. At the start the water is
    at rest (max|u| ~ 0), so the first steps are longer than the mean: the first 100 steps of
    dry-bed-1 at 1 mm take dt = cfl h / c, which would count 29 167 steps to 0.25 s where the
    run takes 30 514; this gives 30 568 (:data:`MEAN_SPEED_FRACTION`)."""
    if cfg.timestep == "fixed":
        return float(cfg.dt)
    return min(stability_limits(cfg, run_speed(cfg), cfg.gravity, 0.0).values())


def estimate_steps(cfg: SimConfig, t_end: float | None = None) -> int:
    """Steps to ``t_end`` (default ``cfg.t_end``) at :func:`projected_dt`."""
    t_end = cfg.t_end if t_end is None else t_end
    return int(math.ceil(t_end / projected_dt(cfg)))


def projected_rebuilds(cfg: SimConfig, t_end: float | None = None) -> int:
    """Neighbour rebuilds to ``t_end``: the pairs are rebuilt each time the fastest
    particle has moved skin/2 (:mod:`sphval.solver.neighbours`), so about t_end x
    :func:`run_speed` / (skin h / 2) of them; at most one a step."""
    t_end = cfg.t_end if t_end is None else t_end
    steps = estimate_steps(cfg, t_end)
    half_skin = 0.5 * cfg.skin * cfg.h
    if half_skin <= 0.0:
        return steps
    return min(int(math.ceil(t_end * run_speed(cfg) / half_skin)), steps)


def estimate_particles(cfg: SimConfig) -> tuple[int, int]:
    """(fluid, wall) particle counts from the geometry, without allocating the lattice."""
    return estimate_particle_count(cfg)


def particle_limit(value: int | None = None) -> int:
    """The particle limit: ``value`` (``--max-particles``), else the environment variable
    ``SPHVAL_MAX_PARTICLES``, else :data:`sphval.solver.geometry.DEFAULT_MAX_PARTICLES`."""
    if value is not None:
        return int(value)
    text = os.environ.get("SPHVAL_MAX_PARTICLES")
    if text is None or not text.strip():
        return DEFAULT_MAX_PARTICLES
    from ..solver.bounds import check  # the one table of bounds (docs/bounds.md)

    return int(check("max_particles", text.strip(), "SPHVAL_MAX_PARTICLES"))


@dataclass
class Estimate:
    n_fluid: int
    n_wall: int
    steps: int
    dim: int = 2
    reach: float = MEASURED_REACH  # kernel support radius over dx
    backend: str = "numba"
    threads: int = 1
    rates: RateTable | None = None  # the rate table (None: MEASURED_RATES)
    parallel_efficiency: float = PARALLEL_EFFICIENCY
    kernel_cost: float = 1.0  # the kernel's own cost factor (:data:`KERNEL_COST`)

    @property
    def particle_steps(self) -> float:
        return float(self.n_fluid + self.n_wall) * self.steps

    @property
    def seconds(self) -> float:
        return self.particle_steps / self.rate

    @property
    def rate(self) -> float:
        """Measured rate, scaled by the neighbour count (pairs per particle ~ reach^dim)
        and the kernel's own cost (``kernel_cost``) and, for numba on several threads, by
        threads x ``parallel_efficiency``."""
        one = nominal_rate(self.dim, self.n_fluid + self.n_wall, self.backend, self.rates) \
            * (MEASURED_REACH / self.reach) ** self.dim * self.kernel_cost
        if self.backend == "numba" and self.threads > 1:
            return one * self.threads * self.parallel_efficiency
        return one


def estimate(cfg: SimConfig, execution: Execution | None = None,
             rates: RateTable | None = None,
             parallel_efficiency: float | None = None) -> Estimate:
    """The cost of ``cfg`` on ``execution`` at the rates of ``rates`` (default
    :data:`MEASURED_RATES`, :data:`PARALLEL_EFFICIENCY`)."""
    execution = execution or Execution.from_env()
    nf, nw = estimate_particles(cfg)
    reach = kernel_for(cfg).support * cfg.h_over_dx
    return Estimate(nf, nw, estimate_steps(cfg), cfg.dim, reach, execution.backend,
                    execution.n_threads, rates,
                    PARALLEL_EFFICIENCY if parallel_efficiency is None else parallel_efficiency,
                    KERNEL_COST[cfg.kernel])


# ----------------------------------------------------------------------------- refresh
# whole runs (pair rebuilds as a run needs them, sampling, output) over `sphval bench`'s
# steps near t = 0 (rarely a rebuild): column-3d 0.01 m, the whole yeh-petroff-3d run 0.36 M
# per CPU-second against bench's 0.47 M on one thread (0.77); docs/results.md "Cost"
WHOLE_RUN_FACTOR = 0.75


def rate_table_from_bench(rows: list[dict],
                          whole_run_factor: float = WHOLE_RUN_FACTOR) -> tuple[RateTable, float | None]:
    """(rate table, parallel efficiency) from ``sphval bench --json`` rows.

    A table entry is (particles, particle-steps per CPU-second x ``whole_run_factor``) of a
    one-thread row, per backend and dimension, sorted by particles (the median where rows
    repeat a size). The efficiency is the median over numba rows on T > 1 threads of their
    rate / (T x the one-thread rate of the same case and size); None without such rows."""
    samples: dict[tuple[str, int, int], list[float]] = {}
    for r in rows:
        if r["threads"] == 1:
            key = (r["backend"], 3 if r["dim"] == 3 else 2, int(r["n_particles"]))
            samples.setdefault(key, []).append(r["particle_steps_per_cpu_s"] * whole_run_factor)
    table: RateTable = {}
    for (backend, dim, n), values in sorted(samples.items()):
        table.setdefault(backend, {}).setdefault(dim, ())
        table[backend][dim] += ((float(n), float(np.median(values))),)
    one = {(r["case"], r["dx"]): r["particle_steps_per_s"] for r in rows
           if r["backend"] == "numba" and r["threads"] == 1}
    ratios = [r["particle_steps_per_s"] / (r["threads"] * one[(r["case"], r["dx"])])
              for r in rows if r["backend"] == "numba" and r["threads"] > 1
              and one.get((r["case"], r["dx"]))]
    return table, (float(np.median(ratios)) if ratios else None)

"""What a run will cost before it runs: particles, steps and CPU time from measured rates.

``sphval sweep --dry-run`` prints these estimates, and the sweep orders its runs by them
(longest first).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from ..solver.config import SimConfig
from ..solver.execution import Execution
from ..solver.config import ConfigError
from ..solver.geometry import DEFAULT_MAX_PARTICLES, estimate_particle_count
from ..solver.simulation import kernel_for

# numba backend, one thread, whole runs (rebuilds, sampling, output included), particle-steps
# per CPU-second of the time loop, default scheme, measured on the 2-core reference VM.
# 2D: the `resolution` sweep (dry-bed-1 to 0.25 s, 2 jobs x 1 thread, sphval after the
# in-support row compaction): a/10 1.24e6, a/20 1.37e6, a/25 1.48e6, a/40 1.33e6, a/50 1.48e6,
# a/80 1.06e6 and a/100 (1 mm) 0.99e6 - the last two while a third process shared the two
# cores (a sweep's jobs share caches and memory bandwidth too, so these are what a sweep gets);
# a/200 (89.6 k particles, 61 023 steps) 1.29e6, with two other runs on the two cores.
# Per CPU-second because the VM was shared: wall-clock rates were lower and say more about
# the load than the code.
NUMBA_RATES_2D = ((1.8e3, 1.37e6), (7.4e3, 1.48e6), (1.67e4, 1.06e6), (2.5e4, 0.99e6),
                  (9.0e4, 1.29e6))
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
MEASURED_RATES = {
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


def nominal_rate(dim: int, n_particles: float, backend: str = "numba") -> float:
    """Expected particle-steps/s of one thread for a run of ``n_particles`` in ``dim``
    dimensions on ``backend``."""
    table = MEASURED_RATES[backend][3 if dim == 3 else 2]
    n = np.log([p for p, _ in table])
    r = np.log([q for _, q in table])
    return float(np.exp(np.interp(np.log(max(n_particles, 1.0)), n, r)))


# ----------------------------------------------------------------------------- estimates
def estimate_steps(cfg: SimConfig) -> int:
    """Steps to t_end: fixed dt, or the acoustic limit with c + max|u| ~ 1.1 c."""
    if cfg.timestep == "fixed":
        return int(math.ceil(cfg.t_end / cfg.dt))
    dt = cfg.cfl * cfg.h / (cfg.sound_speed * 1.1)
    return int(math.ceil(cfg.t_end / dt))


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
    try:
        limit = int(text.strip())
    except ValueError:
        limit = 0
    if limit < 1:
        raise ConfigError(f"SPHVAL_MAX_PARTICLES={text!r} is not a positive integer")
    return limit


@dataclass
class Estimate:
    n_fluid: int
    n_wall: int
    steps: int
    dim: int = 2
    reach: float = MEASURED_REACH  # kernel support radius over dx
    backend: str = "numba"
    threads: int = 1

    @property
    def particle_steps(self) -> float:
        return float(self.n_fluid + self.n_wall) * self.steps

    @property
    def seconds(self) -> float:
        return self.particle_steps / self.rate

    @property
    def rate(self) -> float:
        """Measured rate, scaled by the neighbour count (pairs per particle ~ reach^dim)
        and, for numba on several threads, by threads x PARALLEL_EFFICIENCY."""
        one = nominal_rate(self.dim, self.n_fluid + self.n_wall, self.backend) \
            * (MEASURED_REACH / self.reach) ** self.dim
        if self.backend == "numba" and self.threads > 1:
            return one * self.threads * PARALLEL_EFFICIENCY
        return one


def estimate(cfg: SimConfig, execution: Execution | None = None) -> Estimate:
    execution = execution or Execution.from_env()
    nf, nw = estimate_particles(cfg)
    reach = kernel_for(cfg).support * cfg.h_over_dx
    return Estimate(nf, nw, estimate_steps(cfg), cfg.dim, reach, execution.backend,
                    execution.n_threads)

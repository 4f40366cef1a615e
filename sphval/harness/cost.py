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
from ..solver.config import ConfigError
from ..solver.geometry import DEFAULT_MAX_PARTICLES, estimate_particle_count
from ..solver.simulation import kernel_for

# Measured throughput, particle-steps per second on one core of the reference machine
# (2-core x86 VM, sphval 0.1.0, default scheme; whole runs with the other core busy, so
# pair rebuilds, sampling and output are included: ~20-30 % below `sphval bench`), as
# (particles, rate) per dimension. Throughput falls with size (cache misses; in 3D each
# particle has ~4x the neighbours of 2D). Estimates interpolate log-log, clamped at the ends.
MEASURED_RATES = {
    2: ((1.8e3, 1.0e6), (5.1e3, 0.83e6), (2.5e4, 0.5e6)),
    3: ((1.0e4, 0.42e6), (4.3e4, 0.18e6), (2.2e5, 0.06e6)),
}
MEASURED_REACH = 3.0  # kernel support over dx of the measured runs (Wendland C2: 2 x 1.5)


def nominal_rate(dim: int, n_particles: float) -> float:
    """Expected particle-steps/s for a run of ``n_particles`` in ``dim`` dimensions."""
    table = MEASURED_RATES[3 if dim == 3 else 2]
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

    @property
    def particle_steps(self) -> float:
        return float(self.n_fluid + self.n_wall) * self.steps

    @property
    def seconds(self) -> float:
        return self.particle_steps / self.rate

    @property
    def rate(self) -> float:
        """Measured rate, scaled by the neighbour count (pairs per particle ~ reach^dim)."""
        return nominal_rate(self.dim, self.n_fluid + self.n_wall) * (MEASURED_REACH / self.reach) ** self.dim


def estimate(cfg: SimConfig) -> Estimate:
    nf, nw = estimate_particles(cfg)
    reach = kernel_for(cfg).support * cfg.h_over_dx
    return Estimate(nf, nw, estimate_steps(cfg), cfg.dim, reach)

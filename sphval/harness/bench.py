"""Throughput benchmark: full time steps of a case, in particle-steps per second.

particle-steps/s = (fluid + wall particles) x steps / wall seconds, the figure compiled
codes quote. Peak memory is the process's peak resident set size (``resource``), read after
each case; cases run smallest first so each peak belongs to the case just run.
"""

from __future__ import annotations

import resource
import sys
import time

from ..solver.config import resolve
from ..solver.simulation import simulate

DEFAULT_CASES = (("dry-bed-1", 0.0025), ("dry-bed-1", 0.001))


def peak_rss_mb() -> float:
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / 1024.0 if sys.platform != "darwin" else rss / 2**20


def bench_case(case: str, dx: float, steps: int = 50, overrides: dict | None = None) -> dict:
    """Time ``steps`` full steps (after the set-up and first force evaluation)."""
    values = {"dx": dx, "t_end": 100.0, "sample_interval": 100.0, "snapshot_times": ()}
    values.update(overrides or {})
    cfg = resolve(case, values)
    t0 = time.perf_counter()
    result = simulate(cfg, max_steps=steps)
    total = time.perf_counter() - t0
    n = result.n_fluid + result.n_wall
    return {
        "case": case,
        "dx": dx,
        "dim": cfg.dim,
        "kernel": cfg.kernel,
        "turbulence": cfg.turbulence,
        "density_diffusion": cfg.density_diffusion,
        "n_fluid": result.n_fluid,
        "n_wall": result.n_wall,
        "n_particles": n,
        "steps": result.n_steps,
        "pair_builds": result.n_pair_builds,
        "step_time_ms": 1e3 * result.wall_time_s / max(result.n_steps, 1),
        "particle_steps_per_s": result.particle_steps_per_s,
        "setup_s": total - result.wall_time_s,
        "peak_rss_mb": peak_rss_mb(),
    }

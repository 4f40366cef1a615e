"""Throughput benchmarks (pytest-benchmark): full time steps of dry-bed-1.

Run with ``python -m pytest benchmarks/ --benchmark-only``; not part of the unit tests.
The figure to compare with other codes is particle-steps/s (fluid + wall particles x
steps / wall seconds), stored in each benchmark's ``extra_info``.
"""

import pytest

from sphval.solver.config import resolve
from sphval.solver.simulation import simulate

CONFIGS = {
    "default": {},
    "paper-as-written": {"kernel": "double-cosine", "h_over_dx": 1.3, "density_diffusion": "none",
                         "wall_pressure": "eos"},
}


@pytest.mark.parametrize("dx", [0.0025, 0.001], ids=["dx2.5mm", "dx1mm-paper"])
@pytest.mark.parametrize("scheme", list(CONFIGS))
def test_dry_bed_steps(benchmark, dx, scheme):
    values = {"dx": dx, "t_end": 100.0, "sample_interval": 100.0, "snapshot_times": ()}
    values.update(CONFIGS[scheme])
    cfg = resolve("dry-bed-1", values)
    steps = 20
    result = benchmark.pedantic(simulate, args=(cfg,), kwargs={"max_steps": steps}, rounds=3, iterations=1)
    benchmark.extra_info["n_particles"] = result.n_fluid + result.n_wall
    # the time loop only (set-up and the first pair search excluded), last round
    benchmark.extra_info["particle_steps_per_s"] = result.particle_steps_per_s


@pytest.mark.parametrize("dx", [0.04, 0.02], ids=["dx4cm", "dx2cm"])
def test_column_3d_steps(benchmark, dx):
    """The paper's 3D case (column-3d), default scheme."""
    cfg = resolve("column-3d", {"dx": dx, "t_end": 100.0, "sample_interval": 100.0, "snapshot_times": ()})
    result = benchmark.pedantic(simulate, args=(cfg,), kwargs={"max_steps": 10}, rounds=2, iterations=1)
    benchmark.extra_info["n_particles"] = result.n_fluid + result.n_wall
    benchmark.extra_info["particle_steps_per_s"] = result.particle_steps_per_s

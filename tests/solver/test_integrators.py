"""The time integrators (sphval.solver.integrators): what each refuses, that the staggered
step makes two neighbour passes and stays an O(dt) neighbour of the leapfrog, and that its
threads change no number."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from sphval.solver.config import ConfigError
from sphval.solver.execution import Execution
from sphval.solver.models import INTEGRATORS
from sphval.solver.setup import resolve
from sphval.solver.simulation import simulate

BASE = {"dx": 0.01, "t_end": 100.0, "sample_interval": 100.0, "snapshot_times": ()}


def _run(integrator, execution, steps=80, **over):
    cfg = resolve("dry-bed-1", dict(BASE, integrator=integrator, **over))
    return simulate(cfg, max_steps=steps, execution=execution)


@pytest.mark.parametrize("over,words", [
    ({"wall_model": "adami"}, "wall_model='adami'"),
    ({"wall_model": "adami-free-slip"}, "wall_model='adami-free-slip'"),
    ({"gate": "constant-speed", "gate_speed": 1.0}, "gate_slip='free-slip'"),
])
def test_staggered_refuses_what_it_cannot_honour(over, words):
    with pytest.raises(ConfigError, match="cannot honour") as err:
        resolve("dry-bed-1", dict(over, integrator="staggered"))
    assert words in str(err.value) and "\n" not in str(err.value)


def test_staggered_runs_a_no_slip_gate_and_fixed_hydrostatic_walls():
    resolve("dry-bed-1", {"integrator": "staggered", "gate": "constant-speed",
                          "gate_speed": 1.0, "gate_slip": "no-slip"})
    resolve("dry-bed-1", {"integrator": "staggered", "wall_model": "fixed-hydrostatic"})


def test_unknown_integrator_is_refused():
    with pytest.raises(ConfigError, match="integrator='rk4' is not known; allowed: leapfrog"):
        resolve("dry-bed-1", {"integrator": "rk4"})


def test_every_entry_says_how_many_passes_it_makes():
    assert {n: m.extra.passes for n, m in INTEGRATORS.items()} == {"leapfrog": 3, "staggered": 2}


def test_the_staggered_step_makes_two_passes_and_no_density_pass():
    r = _run("staggered", Execution("numba", 1), steps=5)
    phases = r.execution["phase_s"]
    assert "density" not in phases and "strain" not in phases
    assert phases["density+strain"] > 0 and phases["force"] > 0


def test_staggered_is_an_order_dt_neighbour_of_the_leapfrog():
    """Same step sizes, states within a small fraction of what either moved from the start:
    the schemes differ by O(dt) in the geometry of the continuity sum and the closure's
    density, not in the physics."""
    ex = Execution("numba", 1)
    lf, st = _run("leapfrog", ex), _run("staggered", ex)
    init = resolve("dry-bed-1", BASE)
    a, b = lf.final_state, st.final_state
    assert a.t == pytest.approx(b.t, rel=1e-3)
    moved = np.max(np.abs(a.velocity))
    assert 0 < np.max(np.abs(a.velocity - b.velocity)) < 0.02 * moved
    drho = np.max(np.abs(a.density - init.rho0))
    assert 0 < np.max(np.abs(a.density - b.density)) < 0.05 * drho


def test_staggered_threads_do_not_change_results():
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has one thread here")
    one, two = _run("staggered", Execution("numba", 1)), _run("staggered", Execution("numba", 2))
    for x, y in [(one.final_state.position, two.final_state.position),
                 (one.final_state.velocity, two.final_state.velocity),
                 (one.final_state.density, two.final_state.density)]:
        assert np.array_equal(x, y)

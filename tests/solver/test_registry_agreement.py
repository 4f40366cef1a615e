"""Every entry of every model registry, present and future, agrees in both backends.

The entries are read from :data:`sphval.solver.models.REGISTRIES`, not listed here: a new
entry is tested the moment it is registered. A physics entry (kernel, density diffusion,
artificial viscosity, turbulence, k closure, wall model, wall-pressure clamp) is held to
one rate evaluation from a perturbed state where every term is non-zero, in 2D and in 3D
with the column; an entry of how a run steps (gate, time step, sound speed, the time
integrator) to a short run on both backends (the time integrator's in 3D too).
Every entry must run compiled: a registry entry without a ``compiled`` code fails here.
"""

import pytest

from sphval.solver.execution import Execution
from sphval.solver.models import REGISTRIES, SHARED_WITH_NUMBA, numba_implements
from test_fast_backend import _run, assert_round_off_agreement
from test_fast_wall_models import _both_rates, _check, _perturbed

# the parameters an entry needs to do something measurable (its own defaults otherwise)
ACTIVE = {
    ("artificial_viscosity", "monaghan"): {"av_alpha": 0.1},
    ("gate", "constant-speed"): {"gate_speed": 1.0},
    ("gate", "polynomial"): {"gate_coefficients": (0.5, 20.0)},
    ("timestep", "fixed"): {"dt": 2e-5},
    ("sound_speed_model", "ratio"): {"sound_speed_ratio": 30.0},
}
# each entry switches its own term on; the k closures act only through the Smagorinsky term
REQUIRES = {"k_closure": {"turbulence": "smagorinsky"}}
# the selectors held to a short run rather than one rate evaluation: how a run steps
RUN_LEVEL = (*SHARED_WITH_NUMBA, "integrator")


def _entries(kind):
    for field, (_, registry) in REGISTRIES.items():
        if (field in RUN_LEVEL) == (kind == "integrator"):
            for name in registry:
                yield pytest.param(field, name, id=f"{field}={name}")


def _overrides(field, name):
    return dict(REQUIRES.get(field, {}), **{field: name}, **ACTIVE.get((field, name), {}))


@pytest.mark.parametrize("field,name", list(_entries("physics")))
def test_every_physics_entry_agrees_in_one_rate_evaluation_2d(field, name):
    assert numba_implements(field, name), f"{field}={name} has no compiled code"
    cfg, init, pos, vel, rho, walls = _perturbed("dry-bed-1", 0.01, _overrides(field, name))
    assert getattr(cfg, field) == name
    _check(cfg, init, *_both_rates(cfg, init, pos, vel, rho, walls))


@pytest.mark.parametrize("field,name", list(_entries("physics")))
def test_every_physics_entry_agrees_in_one_rate_evaluation_3d(field, name):
    cfg, init, pos, vel, rho, walls = _perturbed("column-3d", 0.05, _overrides(field, name),
                                                 shift_x=0.48)
    _check(cfg, init, *_both_rates(cfg, init, pos, vel, rho, walls))


@pytest.mark.parametrize("field,name", list(_entries("integrator")))
def test_every_integrator_entry_agrees_over_a_short_run(field, name):
    overrides = dict(_overrides(field, name), dx=0.01)
    ref = _run("dry-bed-1", overrides, Execution("numpy"), 40)
    fast = _run("dry-bed-1", overrides, Execution("numba", 2), 40)
    assert fast.execution["backend"] == "numba"
    assert_round_off_agreement(ref, fast, 40)


@pytest.mark.parametrize("name", list(REGISTRIES["integrator"][1]))
def test_every_time_integrator_agrees_over_a_short_3d_run(name):
    overrides = {"integrator": name, "dx": 0.05}
    ref = _run("column-3d", overrides, Execution("numpy"), 20)
    fast = _run("column-3d", overrides, Execution("numba", 2), 20)
    assert fast.execution["backend"] == "numba" and ref.config.integrator == name
    assert_round_off_agreement(ref, fast, 20)

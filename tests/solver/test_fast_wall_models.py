"""The Numba backend's wall models, k closures and gate against the NumPy reference: one
rate evaluation from a perturbed state where the model matters (2D and 3D), short runs,
thread-count independence, and the fallback record for a model it would lack."""

import dataclasses

import numba
import numpy as np
import pytest

from sphval.solver import backends
from sphval.solver.backends import NumpyBackend, make_backend
from sphval.solver.setup import resolve
from sphval.solver.execution import Execution
from sphval.solver.fast.cells import build_neighbours
from sphval.solver.geometry import GATE, initial_state
from sphval.solver.neighbours import build_pairs
from sphval.solver.simulation import kernel_for, simulate, wall_context
from test_fast_backend import _perturbed as perturbed_fluid
from test_fast_backend import _run, assert_round_off_agreement

TOL = 1e-12  # one rate evaluation, relative to the largest value of the field


def _perturbed(case, dx, overrides, seed=0, shift_x=0.0, wall_motion=True):
    """The perturbed dam-break state of test_fast_backend (fluid moved +-0.15 dx and by
    ``shift_x``, random velocities and densities) plus, with ``wall_motion``, random wall
    velocities and prescribed wall accelerations, so that every term of the wall models is
    non-zero."""
    cfg, init, pos, vel, rho = perturbed_fluid(case, dx, overrides, seed, shift_x)
    nf, dim = init.n_fluid, cfg.dim
    walls = wall_context(cfg, init)
    if wall_motion:
        rng = np.random.default_rng(seed + 1000)
        nw = pos.shape[1] - nf
        vel[:, nf:] = rng.normal(0.0, 0.2, (dim, nw))
        walls.wall_acceleration = [rng.normal(0.0, 3.0, nw) for _ in range(dim)]
    return cfg, init, pos, vel, rho, walls


def _both_rates(cfg, init, pos, vel, rho, walls, threads=2):
    kernel = kernel_for(cfg)
    n_fixed = int(np.sum(init.kind != GATE))
    out = []
    for backend in (NumpyBackend(cfg, kernel, init.mass, init.n_fluid, walls, n_fixed),
                    make_backend(cfg, kernel, init.mass, init.n_fluid, Execution("numba", threads),
                                 walls=walls, n_fixed=n_fixed)):
        assert getattr(backend, "fallback", None) is None  # no NumPy stand-in
        pairs = backend.build_pairs(pos)
        rates = backend.compute_rates(pairs, pos, vel, rho)
        vel_half = vel + 1e-3 * np.asarray(rates.acceleration)
        drho = backend.density_rate(rates, vel_half)
        out.append((np.asarray(rates.acceleration), drho, rates))
    assert backend.name == "numba"  # the compiled backend ran
    return out


def _rel(a, b):
    scale = np.max(np.abs(a))
    assert scale > 0
    return float(np.max(np.abs(a - b)) / scale)


def _check(cfg, init, ref, fast):
    (a_ref, d_ref, r_ref), (a_fast, d_fast, r_fast) = ref, fast
    nf = init.n_fluid
    assert _rel(a_ref[:, :nf], a_fast[:, :nf]) <= TOL
    assert _rel(a_ref, a_fast) <= TOL  # wall rows too: the force the fluid exerts on walls
    assert _rel(d_ref, d_fast) <= TOL
    # the wall model's per-particle arrays. Adami's p_w (eq. (27)) is a Shepard sum of fluid
    # pressures of either sign (random densities) plus the gravity term, which nearly cancel
    # at some walls: a wall's value can be far smaller than its terms, so its round-off
    # (from the order of the sum, the only difference between the backends) is bounded
    # relative to the scale of the field, max |p|, not relative to each value
    p_scale = np.max(np.abs(r_ref.pressure))
    assert np.max(np.abs(r_ref.pressure - r_fast.pressure)) <= TOL * p_scale
    rho_dev = np.abs(r_ref.density - cfg.rho0)
    assert np.max(np.abs(r_ref.density - r_fast.density)) <= TOL * max(np.max(rho_dev), 1e-300)
    u_ref, u_fast = np.asarray(r_ref.velocity), np.asarray(r_fast.velocity)
    assert _rel(u_ref, u_fast) <= TOL
    if cfg.turbulence == "smagorinsky":
        assert r_ref.nu_t_max > 0
        assert abs(r_fast.nu_t_max - r_ref.nu_t_max) <= TOL * r_ref.nu_t_max
    return r_ref


CASES = {
    "fixed-hydrostatic": {"wall_model": "fixed-hydrostatic"},
    "fixed-hydrostatic-eos": {"wall_model": "fixed-hydrostatic", "wall_pressure": "eos"},
    "adami": {"wall_model": "adami"},
    "adami-eos": {"wall_model": "adami", "wall_pressure": "eos"},
    "adami-laminar-av": {"wall_model": "adami", "turbulence": "none",
                         "artificial_viscosity": "monaghan", "av_alpha": 0.1},
    "dalrymple-rogers": {"k_closure": "dalrymple-rogers"},
    "adami-dalrymple-rogers": {"wall_model": "adami", "k_closure": "dalrymple-rogers"},
    "adami-log-law-bed": {"wall_model": "adami-log-law-bed"},
}


def _wall_rows_matter(cfg, init, r_ref, model, vel):
    """The wall rows carry what the model sets: non-zero wall pressures at the walls with
    fluid within the support (the clamp zeroes those that came out negative), both signs
    when unclamped, and for Adami mirrored velocities that differ from the walls' own."""
    nf = init.n_fluid
    pg = r_ref.geometry
    touched = np.unique(pg.j[pg.j >= nf])
    assert touched.size > 20
    p_w = r_ref.pressure[touched]
    if model.startswith("adami") or model.startswith("fixed"):
        assert np.count_nonzero(p_w) > 0.25 * touched.size
    if model.startswith("adami") and cfg.wall_pressure == "eos":
        assert np.count_nonzero(p_w) == touched.size
        assert p_w.min() < 0.0 < p_w.max()  # unclamped: both signs reach the pair terms
    if model.startswith("adami"):
        assert np.all(np.asarray(r_ref.velocity)[:, touched] != vel[:, touched])


# every kernel for the two wall models (Adami's pass sums the kernel value W), the default
# kernel for the variants
@pytest.mark.parametrize("model, kernel", [
    (m, k) for m in CASES for k in (["double-cosine", "gaussian", "wendland-c2"]
                                    if m in ("adami", "fixed-hydrostatic") else ["wendland-c2"])])
def test_one_rate_evaluation_2d(model, kernel):
    cfg, init, pos, vel, rho, walls = _perturbed("dry-bed-1", 0.01, dict(CASES[model], kernel=kernel))
    ref, fast = _both_rates(cfg, init, pos, vel, rho, walls)
    r_ref = _check(cfg, init, ref, fast)
    _wall_rows_matter(cfg, init, r_ref, model, vel)


@pytest.mark.parametrize("model", ["fixed-hydrostatic", "adami", "adami-eos", "dalrymple-rogers"])
def test_one_rate_evaluation_3d_with_column(model):
    # the reservoir moved against the column (x = 0.9 m), so the column's walls feel the water
    cfg, init, pos, vel, rho, walls = _perturbed("column-3d", 0.05, CASES[model], shift_x=0.48)
    ref, fast = _both_rates(cfg, init, pos, vel, rho, walls)
    r_ref = _check(cfg, init, ref, fast)
    _wall_rows_matter(cfg, init, r_ref, model, vel)
    from sphval.solver.diagnostics import obstacle_force
    from sphval.solver.geometry import OBSTACLE

    f_ref = obstacle_force(r_ref, init.mass, init.kind, OBSTACLE)
    f_fast = obstacle_force(fast[2], init.mass, init.kind, OBSTACLE)
    assert f_ref != 0.0
    assert abs(f_fast - f_ref) <= TOL * np.max(np.abs(ref[0])) * init.mass.sum()


def test_dalrymple_rogers_changes_the_compiled_closure():
    """The k closure reaches the compiled strain pass (k = C_I dx^2 2S:S is ~35x the
    mixing-length k here, so the accelerations differ far beyond round-off)."""
    rates = []
    for closure in ("mixing-length", "dalrymple-rogers"):
        cfg, init, pos, vel, rho, walls = _perturbed("dry-bed-1", 0.01, {"k_closure": closure})
        rates.append(_both_rates(cfg, init, pos, vel, rho, walls)[1][0])
    assert _rel(rates[0], rates[1]) > 1e-6


# ----------------------------------------------------------------------------- the gate
def _lifted_gate_state(overrides, lift=0.037):
    """A perturbed dry-bed state with the gate (the last rows) lifted by ``lift`` and moving
    up at 1.4 m/s with 20 m/s^2, so the fluid under and beside it sees a moving wall."""
    cfg, init, pos, vel, rho, walls = _perturbed("dry-bed-1", 0.01,
                                                 dict(overrides, gate="constant-speed"),
                                                 wall_motion=False)
    gate = init.kind == GATE
    assert gate.any() and np.all(np.flatnonzero(gate) >= int(np.sum(~gate)))
    pos[-1][gate] += lift
    vel[-1][gate] = 1.4
    walls.wall_acceleration[-1][gate[init.n_fluid:]] = 20.0
    return cfg, init, pos, vel, rho, walls


def test_pairs_with_a_lifted_gate_equal_the_reference():
    """Gate-fluid pairs are in the compiled list and gate-wall pairs are not, exactly as
    neighbours.build_pairs(..., n_fixed=first gate index) gives them."""
    cfg, init, pos, vel, rho, walls = _lifted_gate_state({})
    n_fixed = int(np.sum(init.kind != GATE))
    radius = kernel_for(cfg).support * cfg.h + cfg.skin * cfg.h
    ref = build_pairs(pos, init.n_fluid, radius, n_fixed=n_fixed)
    fast = build_neighbours(pos, init.n_fluid, radius)
    assert np.any(ref.j >= n_fixed)  # the gate has fluid neighbours
    assert np.array_equal(fast.i, ref.i) and np.array_equal(fast.j, ref.j)


@pytest.mark.parametrize("slip", ["free-slip", "no-slip"])
@pytest.mark.parametrize("model", ["continuity", "adami"])
def test_one_rate_evaluation_with_a_lifted_gate(model, slip):
    cfg, init, pos, vel, rho, walls = _lifted_gate_state({"wall_model": model, "gate_slip": slip})
    ref, fast = _both_rates(cfg, init, pos, vel, rho, walls)
    r_ref = _check(cfg, init, ref, fast)
    gate = np.flatnonzero(init.kind == GATE)
    pg = r_ref.geometry
    touched = np.intersect1d(gate, pg.j)
    assert touched.size > 5
    if slip == "free-slip":  # the gate's rows take their fluid neighbours' mean velocity
        assert np.all(np.asarray(r_ref.velocity)[0][touched] != 0.0)


def test_the_rebuild_sees_the_gate_move():
    """The fluid is at rest, the gate moves: the list must be rebuilt once the gate alone has
    moved skin/2, as the reference's criterion says."""
    cfg, init, pos, vel, rho, walls = _lifted_gate_state({}, lift=0.0)
    ex = Execution("numba", 1)
    b = make_backend(cfg, kernel_for(cfg), init.mass, init.n_fluid, ex, walls=walls,
                     n_fixed=int(np.sum(init.kind != GATE)))
    pairs = b.build_pairs(pos)
    moved = pos.copy()
    gate = init.kind == GATE
    moved[-1][gate] += 0.51 * b.skin
    assert b.needs_rebuild(pairs, moved)
    moved[-1][gate] -= 0.02 * b.skin
    assert not b.needs_rebuild(pairs, moved)


# ----------------------------------------------------------------------------- runs
RUNS = {
    "fixed-hydrostatic": ("dry-bed-1", {"dx": 0.01, "wall_model": "fixed-hydrostatic"}),
    "adami": ("dry-bed-1", {"dx": 0.01, "wall_model": "adami"}),
    "dalrymple-rogers": ("dry-bed-1", {"dx": 0.01, "k_closure": "dalrymple-rogers"}),
    "gate": ("dry-bed-1", {"dx": 0.01, "gate": "constant-acceleration",
                           "gate_acceleration": 200.0}),
    "gate-adami-no-slip": ("dry-bed-1", {"dx": 0.01, "gate": "constant-speed", "gate_speed": 2.0,
                                         "gate_slip": "no-slip", "wall_model": "adami"}),
    "adami-3d": ("column-3d", {"dx": 0.05, "wall_model": "adami"}),
    "log-law-bed": ("dry-bed-1", {"dx": 0.01, "wall_model": "adami-log-law-bed"}),
    "log-law-bed-3d": ("column-3d", {"dx": 0.05, "wall_model": "adami-log-law-bed"}),
}


@pytest.mark.parametrize("name", list(RUNS))
def test_100_steps_agree_to_round_off(name):
    """After 100 steps the backends differ by round-off grown from ~1e-16 only, with the
    bounds of test_fast_backend.py's default-scheme run (positions 1e-13 of the tank,
    velocities 1e-11 of the fastest particle, density 1e-13 rho0)."""
    case, over = RUNS[name]
    ref = _run(case, over, Execution("numpy"), 100)
    fast = _run(case, over, Execution("numba", 2), 100)
    assert "fallback" not in fast.execution and fast.execution.get("backend", "numba") == "numba"
    assert_round_off_agreement(ref, fast, 100)
    a = ref.final_state
    if name.startswith("gate"):
        gate = ref.kind == GATE
        assert ref.final_state.position.shape == fast.final_state.position.shape
        assert np.max(a.position[-1][gate]) > np.max(initial_state(ref.config).position[-1][gate])


def test_a_gate_removed_on_both_backends():
    """A fast gate is cut from the run on both backends at the same step (remove_gate), and
    the runs go on agreeing to round-off on the shorter arrays."""
    over = {"dx": 0.02, "gate": "constant-acceleration", "gate_acceleration": 2000.0}
    ref = _run("dry-bed-1", over, Execution("numpy"), 150)
    fast = _run("dry-bed-1", over, Execution("numba", 2), 150)
    assert ref.gate_removed_at is not None and ref.gate_removed_at == fast.gate_removed_at
    assert not np.any(fast.kind == GATE) and fast.final_state.position.shape == ref.final_state.position.shape
    a, b = ref.final_state, fast.final_state
    assert np.max(np.abs(a.position - b.position)) <= 1e-13 * ref.config.tank_length
    assert np.max(np.abs(a.density - b.density)) <= 1e-13 * ref.config.rho0


@pytest.mark.parametrize("name", ["adami", "gate-adami-no-slip", "adami-3d", "log-law-bed"])
def test_threads_do_not_change_results(name):
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has one thread here")
    case, over = RUNS[name]
    one = _run(case, over, Execution("numba", 1), 60)
    two = _run(case, over, Execution("numba", 2), 60)
    assert one.execution["threads"] == 1 and two.execution["threads"] == 2
    for x, y in [(one.final_state.position, two.final_state.position),
                 (one.final_state.velocity, two.final_state.velocity),
                 (one.final_state.density, two.final_state.density)]:
        assert np.array_equal(x, y)


# ----------------------------------------------------------------------------- fallback record
def test_every_registered_model_runs_on_the_numba_backend():
    """NUMBA_MODELS lists every entry of every registry: no configuration falls back to the
    NumPy backend today (a new entry would, until the compiled backend has it)."""
    from sphval.solver.models import REGISTRIES

    assert set(backends.NUMBA_MODELS) == set(REGISTRIES)
    for field, (_, registry) in REGISTRIES.items():
        assert set(backends.NUMBA_MODELS[field]) == set(registry), field


def test_a_model_missing_from_numba_models_falls_back_and_says_so(monkeypatch):
    """The fallback path stays: a model taken out of NUMBA_MODELS runs on the NumPy backend
    and the run's execution record names it."""
    monkeypatch.setitem(backends.NUMBA_MODELS, "wall_model", ("continuity",))
    cfg = resolve("dry-bed-1", dict(dx=0.01, wall_model="adami", t_end=0.002))
    init = initial_state(cfg)
    b = make_backend(cfg, kernel_for(cfg), init.mass, init.n_fluid, Execution("numba", 1))
    assert b.name == "numpy" and "wall_model=adami" in b.fallback
    res = simulate(dataclasses.replace(cfg, t_end=0.002), execution=Execution("numba", 1))
    assert res.execution["backend"] == "numpy" and "lacks" in res.execution["fallback"]

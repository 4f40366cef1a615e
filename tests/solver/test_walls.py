"""Wall models on the tank at rest, the Adami pass itself, and the gate."""

import dataclasses
import math

import numpy as np
import pytest

from sphval.solver.eos import pressure_from_density
from sphval.solver.equations import pair_geometry
from sphval.solver.geometry import GATE, WALL, initial_state
from sphval.solver.neighbours import brute_force_pairs, build_pairs
from sphval.solver.setup import resolve
from sphval.solver.simulation import kernel_for, simulate, wall_context
from sphval.solver.walls import (
    adami_free_slip_bed_wall_pass,
    adami_free_slip_wall_pass,
    adami_wall_pass,
    fixed_hydrostatic_wall_pass,
    gate_lift,
)

WALL_MODELS = ["continuity", "fixed-hydrostatic", "adami", "adami-free-slip", "adami-free-slip-bed",
               "adami-log-law-bed"]


@pytest.fixture(scope="module", params=WALL_MODELS)
def at_rest(request):
    cfg = resolve("hydrostatic-tank", dict(dx=0.01, t_end=0.3, snapshot_times=(),
                                           wall_model=request.param))
    return cfg, simulate(cfg)


def test_each_wall_model_holds_the_tank_at_rest_in_the_default_scheme(at_rest):
    """Default scheme (Wendland C2, delta-SPH): every wall model keeps the late speed under
    2 % sqrt(gH), nothing escapes, and the pressure profile extrapolated to the bed is
    rho0 g H within 3 % with slope rho0 g within 3 % (measured: 0.1 %)."""
    cfg, res = at_rest
    assert res.status == "completed"
    t = np.array([r["t_s"] for r in res.rows])
    u = np.array([r["max_speed_m_per_s"] for r in res.rows])
    assert u[t >= 0.5 * t[-1]].max() < 0.02 * math.sqrt(cfg.gravity * cfg.column_height)
    assert res.rows[-1]["escaped"] == 0
    s, nf = res.final_state, res.n_fluid
    p = pressure_from_density(s.density, cfg.rho0, cfg.sound_speed)
    z = s.position[-1]
    interior = (np.arange(len(z)) < nf) & (z > 3 * cfg.dx) & (z < cfg.column_height - 3 * cfg.dx)
    slope, p_bed = np.polyfit(z[interior], p[interior], 1)
    rho_g_H = cfg.rho0 * cfg.gravity * cfg.column_height
    assert p_bed == pytest.approx(rho_g_H, rel=0.03)
    assert -slope == pytest.approx(cfg.rho0 * cfg.gravity, rel=0.03)


def test_fixed_hydrostatic_wall_pressure_never_changes(at_rest):
    cfg, res = at_rest
    if cfg.wall_model != "fixed-hydrostatic":
        pytest.skip("fixed-hydrostatic only")
    init = initial_state(cfg)
    nf = res.n_fluid
    assert np.array_equal(res.final_state.density[nf:], init.density[nf:])


def _hydrostatic_pass(model, velocity=None):
    cfg = resolve("hydrostatic-tank", dict(dx=0.01, wall_model=model))
    init = initial_state(cfg)
    kernel = kernel_for(cfg)
    pairs = build_pairs(init.position, init.n_fluid, kernel.support * cfg.h)
    pg = pair_geometry(pairs.i, pairs.j, init.position, kernel, cfg.h)
    vel = np.zeros_like(init.position) if velocity is None else velocity(init)
    p = pressure_from_density(init.density, cfg.rho0, cfg.sound_speed)
    ctx = wall_context(cfg, init)
    fn = {"adami": adami_wall_pass, "adami-free-slip": adami_free_slip_wall_pass,
          "adami-free-slip-bed": adami_free_slip_bed_wall_pass,
          "fixed-hydrostatic": fixed_hydrostatic_wall_pass}[model]
    return cfg, init, pg, fn(cfg, ctx, kernel, pg, vel, init.density, p)


def test_adami_pass_extrapolates_the_hydrostatic_field_into_the_bed():
    """Adami et al. (2012) eq. (27) on the lattice at rest: the bed's dummy particles under
    the water get rho0 g (H - z_w) (to 0.5 %), fluid rows are untouched, and the density
    is EOS (15) inverted."""
    cfg, init, pg, ws = _hydrostatic_pass("adami")
    nf = init.n_fluid
    pos = init.position
    bed = (np.arange(pos.shape[1]) >= nf) & (pos[-1] < 0) & (pos[0] > 2 * cfg.dx) & (
        pos[0] < cfg.tank_length - 2 * cfg.dx)
    reached = bed & (pos[-1] > -2 * cfg.dx)  # the two layers within the fluid's kernel reach
    want = cfg.rho0 * cfg.gravity * (cfg.column_height - pos[-1][reached])
    assert np.allclose(ws.pressure[reached], want, rtol=5e-3)
    p_fluid = pressure_from_density(init.density[:nf], cfg.rho0, cfg.sound_speed)
    assert np.array_equal(ws.pressure[:nf], p_fluid)
    assert np.allclose(ws.density, cfg.rho0 + ws.pressure / cfg.sound_speed**2)
    # a dummy particle out of every fluid particle's reach has p = 0, rho = rho0
    far = (np.arange(pos.shape[1]) >= nf) & (pos[-1] > cfg.column_height + 2.0 * cfg.h)
    assert far.any() and np.all(ws.pressure[far] == 0.0) and np.all(ws.density[far] == cfg.rho0)


def _uniform_fluid_velocity(U):
    """A velocity for :func:`_hydrostatic_pass`: U on every fluid particle, 0 on the walls."""

    def vel(init):
        v = np.zeros_like(init.position)
        for d in range(len(U)):
            v[d][:init.n_fluid] = U[d]
        return v

    return vel


def test_adami_pass_mirrors_the_fluid_velocity_for_no_slip():
    """A uniform fluid velocity U seen by a fixed wall: u_w = 2 * 0 - U = -U (eqs. (22)-(23))."""
    U = (0.3, -0.1)
    vel = _uniform_fluid_velocity(U)

    cfg, init, pg, ws = _hydrostatic_pass("adami", vel)
    nf = init.n_fluid
    touched = np.unique(pg.j[pg.j >= nf])
    for d in range(2):
        assert np.allclose(ws.velocity[d][touched], -U[d])
        assert np.all(ws.velocity[d][:nf] == U[d])


def test_adami_free_slip_pass_gives_the_wall_the_fluid_velocity_and_adami_pressure():
    """The free-slip form: a uniform fluid velocity U seen by a fixed wall gives u_w = U (no
    relative velocity, no shear), and the pressure and density are those of ``adami``."""
    U = (0.3, -0.1)
    vel = _uniform_fluid_velocity(U)

    cfg, init, pg, ws = _hydrostatic_pass("adami-free-slip", vel)
    _, _, _, no_slip = _hydrostatic_pass("adami", vel)
    nf = init.n_fluid
    touched = np.unique(pg.j[pg.j >= nf])
    for d in range(2):
        assert np.allclose(ws.velocity[d][touched], U[d])
        assert np.all(ws.velocity[d][:nf] == U[d])
    assert np.array_equal(ws.pressure, no_slip.pressure)
    assert np.array_equal(ws.density, no_slip.density)


def test_adami_free_slip_bed_pass_slips_on_the_bed_only():
    """A slip condition per surface: a uniform fluid velocity U gives the bed's rows u_w = U
    (free slip) and every other touched wall row u_w = -U (the no-slip mirror); pressure and
    density are Adami's. The bed rows are the tank-wall particles under the floor within the
    tank's horizontal extent, the corner blocks excluded."""
    from sphval.solver.geometry import tank_geometry
    from sphval.solver.walls import bed_rows

    U = (0.3, -0.1)
    vel = _uniform_fluid_velocity(U)
    cfg, init, pg, ws = _hydrostatic_pass("adami-free-slip-bed", vel)
    _, _, _, no_slip = _hydrostatic_pass("adami", vel)
    nf = init.n_fluid
    wpos = init.position[:, nf:]
    bed = bed_rows(wpos, init.kind[nf:], tank_geometry(cfg), WALL)
    assert np.all(wpos[-1][bed] < 0.0)
    assert np.all((wpos[0][bed] > 0.0) & (wpos[0][bed] < tank_geometry(cfg).interior_hi[0]))
    is_bed = np.zeros(len(init.kind), dtype=bool)
    is_bed[nf + bed] = True
    touched = np.unique(pg.j[pg.j >= nf])
    on_bed, off_bed = touched[is_bed[touched]], touched[~is_bed[touched]]
    assert on_bed.size > 10 and off_bed.size > 10  # the bed and the side walls both touch water
    corner = touched[(init.position[-1][touched] < 0.0) & ~is_bed[touched]]
    assert corner.size > 0  # corner blocks under the floor are walls, not bed
    for d in range(2):
        assert np.allclose(ws.velocity[d][on_bed], U[d])
        assert np.allclose(ws.velocity[d][off_bed], -U[d])
        assert np.all(ws.velocity[d][:nf] == U[d])
    assert np.array_equal(ws.pressure, no_slip.pressure)
    assert np.array_equal(ws.density, no_slip.density)


def test_pairs_with_a_moving_wall_match_brute_force():
    """The fixed-wall tree is built once; moving (gate) particles are searched at every
    build: after the gate moved, the pair list is exactly the brute-force one."""
    cfg = resolve("dry-bed-1", dict(dx=0.01, gate="constant-speed"))
    init = initial_state(cfg)
    nf = init.n_fluid
    n_fixed = int(np.sum(init.kind != GATE))
    pos = init.position.copy()
    radius = 2.4 * cfg.h
    first = build_pairs(pos, nf, radius, n_fixed=n_fixed)
    pos[-1][n_fixed:] += 0.037  # the gate is lifted
    again = build_pairs(pos, nf, radius, 2, first.wall_tree, n_fixed=n_fixed)
    i, j = brute_force_pairs(pos, radius)
    keep = i < nf
    assert np.array_equal(again.i, i[keep]) and np.array_equal(again.j, j[keep])


def test_gate_moves_as_prescribed():
    cfg = resolve("dry-bed-1", dict(dx=0.01, t_end=0.02, gate="constant-acceleration",
                                    gate_acceleration=40.0, snapshot_times=()))
    init = initial_state(cfg)
    res = simulate(cfg)
    assert res.status == "completed" and res.gate_removed_at is None
    gate = res.kind == GATE
    assert gate.sum() == np.sum(init.kind == GATE) == cfg.wall_layers * round(cfg.tank_height / cfg.dx)
    t = res.final_state.t
    lift = res.final_state.position[-1][gate] - init.position[-1][init.kind == GATE]
    assert np.allclose(lift, 0.5 * 40.0 * t * t, rtol=0, atol=1e-12)
    assert gate_lift(cfg, t)[1] == pytest.approx(40.0 * t)
    poly = resolve("dry-bed-1", dict(dx=0.01, gate="polynomial", gate_coefficients=(0.5, 2.0, -3.0)))
    z, v, a = gate_lift(poly, 0.1)
    assert (z, v, a) == pytest.approx((0.05 + 0.02 - 0.003, 0.5 + 0.4 - 0.09, 4.0 - 1.8))


@pytest.mark.parametrize("wall_model", WALL_MODELS)
def test_no_fluid_passes_a_closed_gate(wall_model):
    cfg = resolve("dry-bed-1", dict(dx=0.01, t_end=0.1, gate="constant-speed", gate_speed=0.0,
                                    wall_model=wall_model, sample_interval=0.005))
    res = simulate(cfg)
    assert res.status == "completed"
    assert max(r["x_front_max_m"] for r in res.rows) <= cfg.column_width + 0.5 * cfg.dx + 1e-12
    assert res.final_state.position[0][:res.n_fluid].max() < cfg.column_width


def test_a_removed_gate_exerts_no_force():
    """A gate lifted at 5.6 m/s is cut from the run once clear of the water (z_b > top + 2h,
    ~41 ms): afterwards the run holds exactly the particles of a run without a gate (the
    gate's rows are gone, so no pair and no force involves them), and the water it held has
    been released (its front has moved past the gate)."""
    base = dict(dx=0.01, t_end=0.06, snapshot_times=())
    free = simulate(resolve("dry-bed-1", base))
    gated = simulate(resolve("dry-bed-1", dict(base, gate="constant-speed", gate_speed=5.6)))
    assert gated.status == "completed"
    assert gated.gate_removed_at is not None and 0.03 < gated.gate_removed_at < 0.05
    assert not np.any(gated.kind == GATE)
    assert gated.final_state.position.shape == free.final_state.position.shape
    assert np.array_equal(gated.kind, free.kind) and np.all(free.kind[free.n_fluid:] >= WALL)
    kernel = kernel_for(gated.config)
    pairs = build_pairs(gated.final_state.position, gated.n_fluid, kernel.support * gated.config.h)
    assert pairs.j.max() < len(gated.kind)
    assert gated.rows[-1]["x_front_m"] > gated.config.column_width + 2 * gated.config.dx


@pytest.mark.parametrize("slip, expect_fluid_velocity", [("free-slip", True), ("no-slip", False)])
def test_a_free_slip_gate_exerts_no_shear(slip, expect_fluid_velocity):
    """Free-slip (the gate's default): the gate's velocity in the viscous and strain-rate
    terms is its fluid neighbours' average, a uniform flow sees no shear from it; no-slip:
    the gate's own (lift) velocity."""
    from sphval.solver.rhs import wall_pass

    cfg = resolve("dry-bed-1", dict(dx=0.01, gate="constant-speed", gate_slip=slip))
    init = initial_state(cfg)
    nf = init.n_fluid
    kernel = kernel_for(cfg)
    pairs = build_pairs(init.position, nf, kernel.support * cfg.h,
                        n_fixed=int(np.sum(init.kind != GATE)))
    pg = pair_geometry(pairs.i, pairs.j, init.position, kernel, cfg.h)
    vel = np.zeros_like(init.position)
    vel[0][:nf], vel[1][:nf] = 0.2, -0.3
    gate = init.kind == GATE
    vel[1][gate] = 1.4
    ws = wall_pass(cfg, wall_context(cfg, init), kernel, pg, vel, init.density, nf)
    touched = np.zeros(len(gate), bool)
    touched[pg.j[pg.j >= nf]] = True
    rows = gate & touched
    assert rows.any()
    if expect_fluid_velocity:
        assert np.allclose(ws.velocity[0][rows], 0.2) and np.allclose(ws.velocity[1][rows], -0.3)
    else:
        assert np.all(ws.velocity[1][rows] == 1.4) and np.all(ws.velocity[0][rows] == 0.0)
    # the fixed walls keep their own (zero) velocity under the continuity model
    fixed = (np.arange(len(gate)) >= nf) & ~gate
    assert np.all(ws.velocity[0][fixed] == 0.0)


@pytest.mark.parametrize("over", [{"wall_model": "adami"}, {"wall_model": "fixed-hydrostatic"},
                                  {"k_closure": "dalrymple-rogers"}, {"gate": "constant-speed"}])
def test_the_wall_models_closures_and_gate_run_on_the_numba_backend(over):
    """Once NumPy-only (they fell back to the NumPy backend); the compiled backend runs them
    (tests/solver/test_fast_wall_models.py compares the two)."""
    from sphval.solver.backends import make_backend
    from sphval.solver.execution import Execution

    cfg = resolve("dry-bed-1", dict(dx=0.01, **over))
    init = initial_state(cfg)
    b = make_backend(cfg, kernel_for(cfg), init.mass, init.n_fluid, Execution("numba", 1),
                     walls=wall_context(cfg, init))
    assert b.name == "numba" and getattr(b, "fallback", None) is None
    res = simulate(dataclasses.replace(cfg, t_end=0.002), execution=Execution("numba", 1))
    assert res.status == "completed" and "fallback" not in res.execution
    assert res.execution["backend"] == "numba"


def test_continuity_sees_a_free_slip_gate_slide_along_its_face_only(monkeypatch):
    """A free-slip gate: in continuity (10) its rows take the fluid's mean velocity along the
    face (z) but keep their own motion across it (x = 0: the gate does not move in x), so
    water pressing on the gate is not let through by a fictitious normal velocity."""
    from sphval.solver import backends
    from sphval.solver.execution import Execution
    from sphval.solver.geometry import GATE, initial_state
    from sphval.solver.simulation import simulate

    cfg = resolve("dry-bed-1", {"dx": 0.01, "gate": "constant-speed", "gate_speed": 0.3,
                                "gate_slip": "free-slip", "t_end": 100.0,
                                "sample_interval": 100.0, "snapshot_times": ()})
    gate = np.flatnonzero(initial_state(cfg).kind == GATE)
    seen = []
    original = backends.NumpyBackend.density_rate

    def spy(self, rates, velocity):
        if len(velocity[0]) > gate.max():
            seen.append((np.array(velocity[0][gate]), np.array(velocity[-1][gate]),
                         np.array(rates.velocity[-1][gate])))
        return original(self, rates, velocity)

    monkeypatch.setattr(backends.NumpyBackend, "density_rate", spy)
    simulate(cfg, max_steps=30, execution=Execution("numpy"))
    assert len(seen) == 30
    ux = np.concatenate([s[0] for s in seen])
    assert np.all(ux == 0.0)  # across the face: the gate's own motion
    uz, mean_z = np.concatenate([s[1] for s in seen]), np.concatenate([s[2] for s in seen])
    assert np.array_equal(uz, mean_z) and np.any(uz != 0.3)  # along it: the fluid's mean

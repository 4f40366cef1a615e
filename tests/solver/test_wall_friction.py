"""The bed's wall-friction law (sphval.solver.wall_friction, wall model adami-log-law-bed):
the law of the wall itself, the traction's total force on a lattice, and its place in a run.

The law is checked against its own definition: a velocity profile that *is* the law of the
wall for a chosen u_tau must give back that u_tau at every height (the property that makes
the bed shear independent of where, i.e. at which dx, the fluid is sampled)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sphval.solver import wall_friction as WF
from sphval.solver.equations import pair_geometry
from sphval.solver.execution import Execution
from sphval.solver.geometry import initial_state
from sphval.solver.models import WALL_MODELS
from sphval.solver.neighbours import build_pairs
from sphval.solver.rhs import bed_friction_term
from sphval.solver.setup import resolve
from sphval.solver.simulation import kernel_for, simulate, wall_context

NU = 1e-6  # water [m^2/s]


def log_profile(u_tau, y):
    """U(y) of the log layer for friction velocity u_tau: u_tau ln(E y u_tau / nu) / kappa."""
    return u_tau * np.log(WF.LOG_LAW_E * y * u_tau / NU) / WF.KAPPA


@pytest.mark.parametrize("u_tau", [0.02, 0.1, 0.3])
def test_a_log_layer_profile_gives_its_own_friction_velocity_at_every_height(u_tau):
    y_plus = np.array([15.0, 30.0, 100.0, 1e3, 1e4])
    y = y_plus * NU / u_tau
    got = WF.friction_velocity_squared(log_profile(u_tau, y), y, NU)
    assert np.allclose(got, u_tau**2, rtol=1e-9, atol=0.0)


def test_the_viscous_sublayer_is_the_linear_profile_exactly():
    u_tau = 0.01
    y = np.array([1.0, 5.0, 11.0]) * NU / u_tau  # y+ = 1, 5, 11
    speed = u_tau * (y * u_tau / NU)  # U+ = y+
    assert np.allclose(WF.friction_velocity_squared(speed, y, NU), NU * speed / y, rtol=1e-14)
    assert np.allclose(WF.friction_velocity_squared(speed, y, NU), u_tau**2, rtol=1e-12)


def test_the_two_branches_meet_at_the_switch():
    # the switch is where U+ = y+ meets U+ = ln(E y+) / kappa: the law is continuous there
    yp = WF.Y_PLUS_SUBLAYER
    assert yp == pytest.approx(math.log(WF.LOG_LAW_E * yp) / WF.KAPPA, rel=1e-6)
    y = 1e-3
    u_switch = (yp * NU / y) ** 2 / NU * y  # U at which sqrt(U y / nu) = y+ switch
    below = WF.friction_velocity_squared(u_switch * (1 - 1e-6), y, NU)
    above = WF.friction_velocity_squared(u_switch * (1 + 1e-6), y, NU)
    assert above == pytest.approx(below, rel=1e-4)


def test_the_shear_grows_with_the_speed_and_is_zero_at_rest():
    speeds = np.array([0.0, 1e-4, 0.01, 0.1, 1.0, 3.0])
    tau = WF.friction_velocity_squared(speeds, np.full(6, 2e-3), NU)
    assert tau[0] == 0.0 and np.all(np.diff(tau) > 0)
    # a 2 m/s surge 1.5 mm above a smooth bed: c_f = 2 tau / (rho U^2) of a few per mille
    c_f = 2.0 * WF.friction_velocity_squared(2.0, 1.5e-3, NU) / 4.0
    assert 1e-3 < c_f < 1e-2


def _tank_with_log_profile(u_tau=0.05, dx=0.01):
    cfg = resolve("hydrostatic-tank", dict(dx=dx, wall_model="adami-log-law-bed"))
    init = initial_state(cfg)
    nf = init.n_fluid
    kernel = kernel_for(cfg)
    pairs = build_pairs(init.position, nf, kernel.support * cfg.h)
    pg = pair_geometry(pairs.i, pairs.j, init.position, kernel, cfg.h)
    vel = np.zeros_like(init.position)
    vel[0][:nf] = log_profile(u_tau, init.position[-1][:nf])  # along the bed, the law's profile
    return cfg, init, pg, vel, kernel


def test_the_traction_on_a_log_profile_is_the_wall_shear_times_the_bed_length():
    """Every fluid particle carries the same u_tau (the profile is the law's), so the total
    force the bed exerts is -rho0 u_tau^2 L, L the bed length under the water, whatever the
    share of each particle; the force is along -x, none vertical, and only the particles
    within a kernel support of the bed feel it."""
    u_tau = 0.05
    cfg, init, pg, vel, kernel = _tank_with_log_profile(u_tau)
    nf = init.n_fluid
    acc = bed_friction_term(cfg, wall_context(cfg, init), kernel, pg, init.position, vel,
                            init.density, nf)
    assert acc is not None
    fx = float(np.sum(init.mass[:nf] * acc[0]))
    length = cfg.tank_length  # the water covers the whole bed of the tank
    assert fx == pytest.approx(-cfg.rho0 * u_tau**2 * length, rel=1e-9)
    assert np.all(acc[-1] == 0.0) and np.all(acc[0] <= 0.0)
    felt = acc[0] < 0.0
    assert np.all(init.position[-1][:nf][felt] < kernel.support * cfg.h)
    assert felt.sum() > 0


def test_the_total_traction_does_not_depend_on_dx():
    u_tau = 0.05
    forces = []
    for dx in (0.01, 0.005):
        cfg, init, pg, vel, kernel = _tank_with_log_profile(u_tau, dx)
        nf = init.n_fluid
        acc = bed_friction_term(cfg, wall_context(cfg, init), kernel, pg, init.position, vel,
                                init.density, nf)
        forces.append(float(np.sum(init.mass[:nf] * acc[0])))
    assert forces[1] == pytest.approx(forces[0], rel=1e-9)


def test_only_the_log_law_entry_carries_a_bed_friction_law():
    laws = {name: m.extra.bed_friction for name, m in WALL_MODELS.items()}
    assert laws.pop("adami-log-law-bed") is WF.bed_acceleration
    assert all(law is None for law in laws.values())


def test_the_bed_friction_takes_energy_between_free_slip_and_no_slip():
    """Dry bed I at a/10 to 0.15 s on the numba backend: the surge keeps less kinetic energy
    over the log-law bed than over the free-slip bed (the traction is a drag), and more than
    over the no-slip mirror, whose one-spacing shear at this dx is ~10x a smooth bed's
    (nu_t ~ (Cs h)^2 U/dx); every run passes the sanity gate (energy budget included)."""
    energy = {}
    for model in ("adami-free-slip-bed", "adami-log-law-bed", "adami"):
        cfg = resolve("dry-bed-1", dict(dx=0.01, t_end=0.15, snapshot_times=(),
                                        wall_model=model))
        res = simulate(cfg, execution=Execution("numba", 1))
        assert res.status == "completed", res.reason
        energy[model] = res.rows[-1]["kinetic_energy_J"]
    assert energy["adami"] < energy["adami-log-law-bed"] < energy["adami-free-slip-bed"]

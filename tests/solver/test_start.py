"""The start registry (sphval.solver.start): the damped start's law, its energy accounting
in the sanity gate, and its bad input refused in one line with nothing written.

No simulation runs here (each check is well under a second); the damped start's effect on
the tanks at rest is measured in docs/results.md."""

from __future__ import annotations

import contextlib
import io
import math

import numpy as np
import pytest

from sphval.cli import main
from sphval.solver.config import ConfigError
from sphval.solver.models import NUMBA_MODELS, START
from sphval.solver.sanity import SanityBounds, SanityMonitor
from sphval.solver.setup import resolve
from sphval.solver.start import ATTENUATION, DAMPED, RELEASED


def _cfg(**over):
    return resolve("hydrostatic-tank", dict(dict(start="damped", start_damping_time=0.1), **over))


def test_registry_entries_and_both_backends():
    assert set(START) == {"none", "damped"}
    assert START["none"].extra is RELEASED and START["damped"].extra is DAMPED
    assert set(NUMBA_MODELS["start"]) == {"none", "damped"}  # shared Python integrator code
    assert resolve("hydrostatic-tank").start == "none"  # the default is unchanged


def test_damping_integral_attenuates_a_free_motion_by_the_stated_factor():
    t_d = 0.1
    assert DAMPED.beta_integral(t_d, 0.0, t_d) == pytest.approx(math.log(ATTENUATION))
    # additive over sub-steps, zero past the window and before t = 0
    parts = sum(DAMPED.beta_integral(t_d, a, a + 0.013) for a in np.arange(0.0, 0.13, 0.013))
    assert parts == pytest.approx(math.log(ATTENUATION))
    assert DAMPED.beta_integral(t_d, t_d, 2 * t_d) == 0.0
    assert DAMPED.beta_integral(t_d, -1.0, 0.0) == 0.0
    # beta falls to 0 at t_d: the last step of the window damps far less than the first
    assert DAMPED.beta_integral(t_d, t_d - 1e-3, t_d) < 1e-3 * DAMPED.beta_integral(t_d, 0.0, 1e-3)


def test_damp_scales_the_fluid_velocity_and_returns_the_kinetic_energy_removed():
    cfg = _cfg()
    rng = np.random.default_rng(3)
    vel = [rng.normal(size=7), rng.normal(size=7)]
    before = [v.copy() for v in vel]
    mass = rng.uniform(0.5, 2.0, size=7)
    nf = 5  # rows 5, 6 are walls: untouched
    ke0 = 0.5 * np.sum(mass[:nf] * (vel[0][:nf] ** 2 + vel[1][:nf] ** 2))
    removed = DAMPED.damp(cfg, 0.01, 0.002, vel, mass, nf)
    f = math.exp(-DAMPED.beta_integral(0.1, 0.01, 0.012))
    assert 0.0 < f < 1.0
    for d in range(2):
        np.testing.assert_allclose(vel[d][:nf], f * before[d][:nf])
        np.testing.assert_array_equal(vel[d][nf:], before[d][nf:])
    ke1 = 0.5 * np.sum(mass[:nf] * (vel[0][:nf] ** 2 + vel[1][:nf] ** 2))
    assert removed == pytest.approx(ke0 - ke1)
    # past the window, and with the released start: nothing happens
    for start, t in ((DAMPED, 0.1), (RELEASED, 0.0)):
        kept = [v.copy() for v in vel]
        assert start.damp(cfg, t, 0.002, vel, mass, nf) == 0.0
        for d in range(2):
            np.testing.assert_array_equal(vel[d], kept[d])


def test_the_damping_work_enters_the_energy_budget():
    cfg = resolve("dry-bed-1", dict(dx=0.02))

    class S:  # two particles at rest: E0 = g sum m z
        t = 0.0
        step = 0
        position = np.array([[0.01, 0.03], [0.01, 0.03]])
        velocity = np.zeros((2, 2))

    class R:
        acceleration = [np.zeros(2), np.zeros(2)]
        nu_t_max = 0.0

    def row(e):
        return {"t_s": 0.1, "kinetic_energy_J": 0.0, "potential_energy_J": e,
                "max_speed_m_per_s": 0.0, "escaped": 0, "max_density_error": 0.0}

    kind = np.zeros(2, dtype=np.int8)
    m = SanityMonitor(cfg, SanityBounds(), S, R, np.ones(2), kind, 2)
    e0 = m.e0
    assert m.check_row(row(e0)) is None  # energy held: no gain
    m = SanityMonitor(cfg, SanityBounds(), S, R, np.ones(2), kind, 2)
    m.add_work(-0.06 * e0)  # the damping took 6 % out, yet E is still E0: a 6 % gain
    assert "energy" in m.check_row(row(e0))
    assert m.record()["energy_excess_max"] == pytest.approx(0.06)


def test_damping_time_not_below_t_end_is_refused_and_ignored_when_released():
    with pytest.raises(ConfigError, match="start_damping_time=0.5 is not below t_end=0.5"):
        _cfg(start_damping_time=0.5, t_end=0.5)
    with pytest.raises(ConfigError, match="start_damping_time"):
        _cfg(start_damping_time=0.0)
    with pytest.raises(ConfigError, match="start='bogus' is not known"):
        _cfg(start="bogus")
    # a parameter of an inactive start is canonicalised away: it cannot split the cache
    assert resolve("hydrostatic-tank", dict(start_damping_time=0.3)).start_damping_time == 0.1


def _cli(*argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main([str(a) for a in argv])
        except SystemExit as exc:
            rc = exc.code
    return rc, [ln for ln in err.getvalue().splitlines() if ln.strip()]


@pytest.mark.parametrize("sets,word", [
    (("start=bogus",), "start='bogus'"),
    (("start=damped", "start_damping_time=0.5"), "start_damping_time=0.5"),
    (("start=damped", "start_damping_time=2"), "start_damping_time=2"),
])
def test_hostile_start_input_one_line_exit_2_nothing_written(tmp_path, sets, word):
    out = tmp_path / "run"
    argv = ["run", "hydrostatic-tank"]
    for s in sets:
        argv += ["--set", s]
    rc, lines = _cli(*argv, "--out", out)
    assert rc == 2
    assert len(lines) == 1 and lines[0].startswith("sphval: error: ") and word in lines[0]
    assert not out.exists()

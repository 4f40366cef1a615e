"""The sanity gate's Mach bound and density error (issue 30, item 6): a run whose sound
speed is below its flow speed is failed, not compared, and every run records both margins."""

import dataclasses

import numpy as np
import pytest

from sphval.solver.execution import Execution
from sphval.solver.sanity import SanityBounds, SanityMonitor
from sphval.solver.setup import resolve
from sphval.solver.simulation import simulate

NUMPY = Execution("numpy", 1)


def _monitor(**overrides):
    cfg = resolve("dry-bed-1", dict(dx=0.02, **overrides))

    class S:  # two particles at rest
        t = 0.0
        step = 0
        position = np.array([[0.01, 0.03], [0.01, 0.03]])
        velocity = np.zeros((2, 2))

    class R:
        acceleration = [np.zeros(2), np.zeros(2)]
        nu_t_max = 0.0

    mass = np.array([1.0, 1.0])
    m = SanityMonitor(cfg, SanityBounds(), S, R, mass, np.zeros(2, dtype=np.int8), 2)
    return cfg, m


def _row(m, t, speed=0.0, density_error=0.0):
    """A diagnostic row at the initial energy with the given speed and density error."""
    return {"t_s": t, "kinetic_energy_J": 0.0, "potential_energy_J": m.e0, "escaped": 0,
            "max_speed_m_per_s": speed, "max_density_error": density_error}


def test_mach_bound_fails_a_row_above_it_and_records_the_margin():
    cfg, m = _monitor(sound_speed=10.0)
    assert SanityBounds().mach_limit == 0.3 and "Ma^2" in SanityBounds().mach_reason
    assert m.check_row(_row(m, 0.1, speed=2.9)) is None  # Ma 0.29, below 2.5 sqrt(2 g H)
    failure = m.check_row(_row(m, 0.2, speed=3.1))  # Ma 0.31: still below the speed bound
    assert failure.startswith("sanity: t = 0.2 s: Mach number 0.31")
    bound = m.speed_bound  # 2.5 sqrt(2 g H): the c that keeps it at Ma 0.3 is suggested
    assert "c = 10 m/s" in failure and f"allowed sound_speed >= {bound / 0.3:.3g} m/s" in failure
    rec = m.record()
    assert rec["passed"] is False
    assert rec["mach_max"] == pytest.approx(0.31) and rec["mach_max_at_s"] == 0.2
    assert rec["mach_over_limit"] == pytest.approx(0.31 / 0.3)
    assert rec["bounds"]["mach_limit"] == 0.3 and rec["bounds"]["mach_reason"]


def test_density_error_is_checked_and_recorded_against_the_runs_limit():
    cfg, m = _monitor(density_error_limit=0.05)
    assert m.check_row(_row(m, 0.1, density_error=0.049)) is None
    rec = m.record()
    assert rec["density_error_max"] == 0.049 and rec["density_error_limit"] == 0.05
    assert rec["density_error_over_limit"] == pytest.approx(0.98)
    assert "density_error_limit = 0.05" in m.check_row(_row(m, 0.2, density_error=0.051))
    assert m.record()["density_error_at_s"] == 0.2 and m.record()["passed"] is False


def test_issue_example_sound_speed_below_the_flow_speed_fails():
    """The issue's run: dry bed I with c = 2 m/s, slower than its front (2 sqrt(g H) = 2.8
    m/s), with the density-error stop raised out of the way (the issue's run reached 63 %).
    The configuration is refused before the run now (the flow's Mach bound of
    ``sphval.solver.config``); past that check (not validated here), the gate's Mach bound
    fails it as soon as the water moves faster than 0.3 c."""
    cfg = resolve("dry-bed-1", dict(dx=0.02, t_end=0.25, snapshot_times=(),
                                    density_error_limit=10.0))
    res = simulate(dataclasses.replace(cfg, sound_speed=2.0), execution=NUMPY)
    assert res.status == "failed"
    assert res.reason.startswith("sanity: ") and "Mach number" in res.reason, res.reason
    assert res.sanity["passed"] is False and res.sanity["mach_max"] > 0.3
    assert res.rows[-1]["t_s"] < 0.1  # stopped early, not run to the end


def test_a_legitimate_run_records_both_margins_below_one():
    cfg = resolve("dry-bed-1", dict(dx=0.02, t_end=0.1, snapshot_times=()))
    res = simulate(cfg, execution=NUMPY)
    assert res.status == "completed", res.reason
    s = res.sanity
    assert 0.01 < s["mach_max"] < 0.3 and 0.0 < s["mach_over_limit"] < 1.0
    assert 0.0 < s["density_error_max"] < s["density_error_limit"] == cfg.density_error_limit
    assert s["mach_max"] == pytest.approx(max(r["max_speed_m_per_s"] for r in res.rows)
                                          / cfg.sound_speed)


def test_a_run_stopped_by_the_density_limit_fails_the_gate_too():
    """The integrator stops a run at the step whose density error passes the limit; the
    gate's record then agrees that the run is not sane (never 'passed' on a failed run)."""
    cfg = resolve("dry-bed-1", dict(dx=0.02, t_end=0.25, snapshot_times=()))
    cfg = dataclasses.replace(cfg, sound_speed=5.0)  # below the flow's Mach bound: not validated
    loose = dataclasses.replace(SanityBounds(), mach_limit=100.0)  # only the density stops it
    from sphval.solver.cases import CASES

    case = CASES["dry-bed-1"]
    CASES["dry-bed-1"] = dataclasses.replace(case, sanity=loose)
    try:
        res = simulate(cfg, execution=NUMPY)
    finally:
        CASES["dry-bed-1"] = case
    assert res.status == "failed" and "density error" in res.reason, res.reason
    assert res.sanity["passed"] is False
    assert res.sanity["density_error_over_limit"] > 1.0

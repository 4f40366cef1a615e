"""The physical sanity gate (sphval.solver.sanity) on real tiny runs and on its pieces."""

import dataclasses
import math

import numpy as np
import pytest

from sphval.solver.cases import CASES
from sphval.solver.config import ConfigError
from sphval.solver.setup import resolve
from sphval.solver.execution import Execution
from sphval.solver.sanity import (
    SanityBounds,
    SanityMonitor,
    fixed_dt_problem,
    gate_power,
    stability_limits,
)
from sphval.solver.geometry import GATE
from sphval.solver.simulation import simulate

NUMPY = Execution("numpy", 1)


def test_stability_limits_are_the_three_formulas():
    cfg = resolve("dry-bed-1", dict(dx=0.01))
    lim = stability_limits(cfg, 2.0, 9.81, 1e-5)
    h = cfg.h
    assert lim["acoustic"] == pytest.approx(cfg.cfl * h / (cfg.sound_speed + 2.0))
    assert lim["force"] == pytest.approx(cfg.force_cfl * math.sqrt(h / 9.81))
    assert lim["viscous"] == pytest.approx(cfg.viscous_cfl * h * h / (cfg.viscosity / cfg.rho0 + 1e-5))
    assert "force" not in stability_limits(cfg, 0.0, 0.0, 0.0)


def test_paper_dt_passes_the_before_run_check_and_a_large_dt_is_refused():
    for case in ("dry-bed-1", "hydrostatic-tank", "column-3d", "spheric-test2-3d"):
        dx = CASES[case].defaults["dx"]
        assert fixed_dt_problem(resolve(case, {"dx": dx}, scheme="paper")) is None
    with pytest.raises(ConfigError, match=r"dt=0.5 s is above the acoustic stability limit"):
        resolve("dry-bed-1", {"dx": 0.02, "dt": 0.5}, scheme="paper")
    # an adaptive step is never checked before the run (it is the limit by construction)
    assert fixed_dt_problem(resolve("dry-bed-1", {"dx": 0.02})) is None


def _rows_monitor(bounds=SanityBounds()):
    cfg = resolve("dry-bed-1", dict(dx=0.02))

    class S:  # a state at rest: E0 = g sum m z
        t = 0.0
        step = 0
        position = np.array([[0.01, 0.03], [0.01, 0.03]])
        velocity = np.zeros((2, 2))

    class R:
        acceleration = [np.zeros(2), np.zeros(2)]
        nu_t_max = 0.0

    mass = np.array([1.0, 1.0])
    kind = np.zeros(2, dtype=np.int8)
    return cfg, SanityMonitor(cfg, bounds, S, R, mass, kind, 2)


def _row(t, ke, pe, speed=0.0, escaped=0):
    return {"t_s": t, "kinetic_energy_J": ke, "potential_energy_J": pe,
            "max_speed_m_per_s": speed, "escaped": escaped, "max_density_error": 0.0}


def test_monitor_fails_energy_gain_mass_loss_and_speed():
    cfg, m = _rows_monitor()
    e0 = cfg.gravity * 0.04
    assert m.e0 == pytest.approx(e0)
    assert m.check_row(_row(0.1, 0.5 * e0, 0.51 * e0)) is None  # 1 % gain: within 5 %
    assert m.record()["energy_excess_max"] == pytest.approx(0.01)
    assert "energy" in m.check_row(_row(0.2, 0.5 * e0, 0.56 * e0))
    _, m = _rows_monitor()
    assert "outside the tank" in m.check_row(_row(0.1, 0.0, e0, escaped=1))
    _, m = _rows_monitor()
    bound = 2.5 * math.sqrt(2 * cfg.gravity * cfg.column_height)
    assert m.check_row(_row(0.1, 0.0, e0, speed=0.99 * bound)) is None
    assert "largest speed" in m.check_row(_row(0.1, 0.0, e0, speed=1.01 * bound))
    rec = m.record()
    assert rec["passed"] is False and rec["failure"].startswith("sanity: ")
    assert rec["speed_over_bound"] == pytest.approx(1.01)


def test_issue_example_fixed_dt_far_above_the_limit_fails_not_completes(monkeypatch):
    """The issue's run (dry bed I, paper scheme, dt far above the stable step) skipped past
    the before-run check: the step check fails it at step 1; with that check disabled the
    energy budget or the speed bound fails it, never 'completed'."""
    cfg = resolve("dry-bed-1", dict(dx=0.02, t_end=0.02, snapshot_times=()), scheme="paper")
    bad = dataclasses.replace(cfg, dt=0.004)  # ~8x the acoustic limit, not validated
    res = simulate(bad, execution=NUMPY)
    assert res.status == "failed"
    assert "stability limit" in res.reason and res.reason.startswith("sanity: step 1")
    assert res.sanity["passed"] is False and res.sanity["dt_over_limit_max"] > 5
    loose = dataclasses.replace(CASES["dry-bed-1"].sanity, dt_factor=1e9)
    monkeypatch.setitem(CASES, "dry-bed-1", dataclasses.replace(CASES["dry-bed-1"], sanity=loose))
    res = simulate(dataclasses.replace(cfg, dt=0.002, density_error_limit=10.0), execution=NUMPY)
    assert res.status == "failed", res.sanity
    assert "energy" in res.reason or "largest speed" in res.reason or "NaN" in res.reason


def test_legitimate_tiny_runs_pass_and_record_their_margins():
    for scheme in (None, "paper"):
        cfg = resolve("dry-bed-1", dict(dx=0.02, t_end=0.1, snapshot_times=()), scheme=scheme)
        res = simulate(cfg, execution=NUMPY)
        assert res.status == "completed", res.reason
        s = res.sanity
        assert s["passed"] and s["failure"] is None
        assert s["energy_excess_max"] < 0.01
        assert 0.1 < s["speed_over_bound"] < 1.0  # the water moves, below the bound
        assert s["mass_lost_max"] == 0.0
        if scheme == "paper":
            assert 0.0 < s["dt_over_limit_max"] <= 1.0
        else:
            assert "dt_over_limit_max" not in s


def test_gate_work_is_accounted():
    """A gate lifted through the water does work on it: the monitor integrates a nonzero
    gate work and the budget still closes within the bound."""
    cfg = resolve("dry-bed-1", dict(dx=0.02, t_end=0.06, snapshot_times=(), gate="constant-speed",
                                    gate_speed=0.7, gate_slip="no-slip"))
    res = simulate(cfg, execution=NUMPY)
    assert res.status == "completed", res.reason
    assert res.sanity["gate_work_J"] != 0.0
    assert res.sanity["energy_excess_max"] < 0.05


def test_gate_power_sign():
    """The fluid pulling the gate down (force_z < 0) while it rises gives the fluid energy."""
    cfg = resolve("dry-bed-1", dict(dx=0.02, gate="constant-speed", gate_speed=1.0))

    class R:
        acceleration = [np.zeros(3), np.array([0.0, -cfg.gravity - 2.0, -cfg.gravity])]

    kind = np.array([0, GATE, GATE], dtype=np.int8)
    p = gate_power(cfg, 0.1, R, np.ones(3), np.flatnonzero(kind == GATE))
    assert p == pytest.approx(2.0 * 1.0)
    assert gate_power(cfg, 0.1, R, np.ones(3), np.array([], dtype=int)) == 0.0

"""Time to solution (issue 27): the bench's projection of a whole run, the reference runs,
the cost model's steps and rebuilds, and the sweep estimate's rates.

The projection and the model are checked on their arithmetic with rows and rate tables made
here (no timing is asserted); one tiny NumPy bench run checks that a real row carries the
keys and that they agree with each other. The refused inputs are walked through the command
line in the style of tests/harness/test_hostile.py: exit 2, one line naming the value,
nothing run.
"""

from __future__ import annotations

import contextlib
import io
import json
import math

import pytest

import sphval.cli as C
from sphval.cli import main
from sphval.harness import bench as B
from sphval.harness import cost
from sphval.harness.cost import (
    MEAN_SPEED_FRACTION,
    estimate,
    estimate_steps,
    flow_speed,
    projected_dt,
    projected_rebuilds,
    rate_table_from_bench,
)
from sphval.solver.setup import resolve
from sphval.validation.nondim import impact_time, martin_moyce_time


def cfg_of(case="dry-bed-1", **values):
    return resolve(case, {"dx": 0.01, **values})


def row_of(steps=10, step_ms=2.0, sim_time=None, builds=1, rebuild_ms=5.0, setup=1.5, dt=None):
    """A bench row's inputs to :func:`time_to_solution` (``sim_time``: steps x ``dt``)."""
    sim = sim_time if sim_time is not None else steps * dt
    return {"steps": steps, "step_time_ms": step_ms, "sim_time_s": sim, "pair_builds": builds,
            "rebuild_ms": rebuild_ms, "setup_s": setup}


# ----------------------------------------------------------------------------- cost model
def test_projected_dt_is_the_acoustic_limit_at_the_mean_speed():
    cfg = cfg_of()
    U = 2.0 * math.sqrt(cfg.gravity * cfg.column_height)
    assert flow_speed(cfg) == pytest.approx(U)
    assert projected_dt(cfg) == pytest.approx(cfg.cfl * cfg.h / (cfg.sound_speed
                                                                  + MEAN_SPEED_FRACTION * U))
    # a stiffer fluid takes shorter steps, so more of them; a sound speed resolved from the
    # case (c = 10 sqrt(2 g H) ~ 20 m/s here, softer than the fixed 35) fewer
    assert estimate_steps(cfg_of(sound_speed=70.0)) > 1.9 * estimate_steps(cfg)
    flow = cfg_of(sound_speed_model="flow")
    assert flow.sound_speed < cfg.sound_speed
    assert projected_dt(flow) == pytest.approx(flow.cfl * flow.h / (flow.sound_speed
                                                                    + MEAN_SPEED_FRACTION * U))
    assert estimate_steps(cfg, t_end=2 * cfg.t_end) in (2 * estimate_steps(cfg),
                                                        2 * estimate_steps(cfg) - 1)


def test_fixed_dt_is_taken_as_given():
    cfg = cfg_of(timestep="fixed", dt=1e-5)
    assert projected_dt(cfg) == 1e-5
    assert estimate_steps(cfg) == math.ceil(cfg.t_end / 1e-5)


def test_rebuilds_follow_the_skin_and_stay_at_most_one_a_step():
    cfg = cfg_of()
    n = projected_rebuilds(cfg)
    expected = cfg.t_end * MEAN_SPEED_FRACTION * flow_speed(cfg) / (0.5 * cfg.skin * cfg.h)
    assert n == math.ceil(expected)
    assert projected_rebuilds(cfg_of(skin=0.4)) == pytest.approx(n / 2, abs=1)
    assert projected_rebuilds(cfg_of(skin=0.0)) == estimate_steps(cfg_of(skin=0.0))


# ----------------------------------------------------------------------------- projection
def test_projection_adds_steps_rebuilds_and_the_set_up():
    cfg = cfg_of(timestep="fixed", dt=5e-5)
    row = row_of(steps=10, step_ms=2.0, dt=5e-5, builds=1, rebuild_ms=5.0, setup=1.5)
    out = B.time_to_solution(cfg, row, t_end=0.5)
    steps, rebuilds = 10000, projected_rebuilds(cfg, 0.5)
    assert out["projected_steps"] == steps and out["projected_rebuilds"] == rebuilds
    wall = steps * 2e-3 + rebuilds * 5e-3
    assert out["projected_wall_s"] == pytest.approx(1.5 + wall)
    assert out["wall_s_per_physical_s"] == pytest.approx(wall / 0.5)
    assert out["steps_per_physical_s"] == pytest.approx(2e4)
    assert out["wall_s_per_physical_s_measured"] == pytest.approx(2e-3 / 5e-5)
    # twice the ms per step: twice the steps' share; a dearer rebuild: only the rebuilds' share
    slow = B.time_to_solution(cfg, {**row, "step_time_ms": 4.0}, 0.5)
    assert slow["projected_wall_s"] - out["projected_wall_s"] == pytest.approx(steps * 2e-3)
    dear = B.time_to_solution(cfg, {**row, "rebuild_ms": 10.0}, 0.5)
    assert dear["projected_wall_s"] - out["projected_wall_s"] == pytest.approx(rebuilds * 5e-3)


def test_rebuilds_the_timed_steps_made_are_not_counted_twice():
    cfg = cfg_of(timestep="fixed", dt=5e-5)
    none = B.time_to_solution(cfg, row_of(steps=10, dt=5e-5, builds=1), 0.5)
    every = B.time_to_solution(cfg, row_of(steps=10, dt=5e-5, builds=11), 0.5)
    assert every["projected_wall_s"] == pytest.approx(1.5 + 10000 * 2e-3)  # in the ms/step
    assert none["projected_wall_s"] > every["projected_wall_s"]


def test_the_first_steps_long_dt_is_not_projected_but_a_shorter_one_is():
    """Early in a dam break dt is longer than the run's mean (the water is at rest): the
    model's dt is used; a limit that makes the timed steps shorter than it is kept."""
    cfg = cfg_of()
    model = projected_dt(cfg)
    early = B.time_to_solution(cfg, row_of(dt=1.1 * model), cfg.t_end)
    assert early["dt_projected_s"] == pytest.approx(model)
    assert early["dt_measured_s"] == pytest.approx(1.1 * model)
    short = B.time_to_solution(cfg, row_of(dt=0.5 * model), cfg.t_end)
    assert short["dt_projected_s"] == pytest.approx(0.5 * model)
    assert short["projected_steps"] == math.ceil(cfg.t_end / (0.5 * model))


def test_target_time_is_the_flag_then_the_set_value_then_the_preset():
    assert B.target_time("dry-bed-1") == 0.25
    assert B.target_time("dry-bed-1", {"t_end": 0.1}) == 0.1
    assert B.target_time("dry-bed-1", {"t_end": 0.1}, 2.0) == 2.0


# ----------------------------------------------------------------------------- reference runs
def test_reference_runs_are_the_papers_runs_at_their_own_definitions_of_T():
    runs = {r.case: r for r in B.REFERENCE_RUNS}
    assert set(runs) == {"dry-bed-1", "lobovsky-2d", "column-3d"}
    dry, lob, col = runs["dry-bed-1"], runs["lobovsky-2d"], runs["column-3d"]
    assert dry.dx == 0.001 and martin_moyce_time(dry.t_end_s, 0.1, 2.0) == pytest.approx(3.5)
    assert lob.dx == pytest.approx(0.3 / 200) and impact_time(lob.t_end_s, 0.3) == pytest.approx(7.15)
    assert (col.dx, col.t_end_s) == (0.01, 1.0)
    # dry bed I's T = 3.5 is the preset's end, Lobovsky's T = 7.15 its preset's too
    assert dry.t_end_s == pytest.approx(0.25, abs=1e-3) and lob.t_end_s == pytest.approx(1.25, abs=1e-3)
    assert all(r.steps >= 10 for r in B.REFERENCE_RUNS)


def test_reference_runs_time_each_run_at_its_spacing_with_its_sampling(monkeypatch):
    seen = []

    def fake(case, dx, steps, overrides, executions, repeat, isolate, t_end):
        seen.append((case, dx, steps, overrides, t_end))
        return [{"case": case}]
    monkeypatch.setattr(B, "bench_compare", fake)
    rows = B.bench_reference_runs([B.Execution("numpy", 1)], repeat=1, overrides={"cs": 0.1})
    assert [r["run"] for r in rows] == [r.label for r in B.REFERENCE_RUNS]
    for (case, dx, steps, overrides, t_end), ref in zip(seen, B.REFERENCE_RUNS, strict=True):
        assert (case, dx, steps, t_end) == (ref.case, ref.dx, ref.steps, ref.t_end_s)
        assert overrides["t_end"] == ref.t_end_s and overrides["cs"] == 0.1
        assert overrides["sample_interval"] == C.CASES[case].defaults["sample_interval"]
    seen.clear()
    B.bench_reference_runs([B.Execution("numpy", 1)], repeat=1, steps=3)
    assert {s[2] for s in seen} == {3}


# ----------------------------------------------------------------------------- rates
def _table(rate):
    return {"numba": {2: ((1e3, rate), (1e5, rate))}, "numpy": {2: ((1e3, rate), (1e5, rate))}}


def test_the_estimate_moves_with_the_rate_it_is_given():
    cfg = cfg_of()
    one = estimate(cfg, B.Execution("numba", 1), rates=_table(1e6))
    two = estimate(cfg, B.Execution("numba", 1), rates=_table(2e6))
    assert one.rate == pytest.approx(1e6 * (cost.MEASURED_REACH / one.reach) ** 2)
    assert two.seconds == pytest.approx(one.seconds / 2)
    # threads x the parallel efficiency it is given
    t2 = estimate(cfg, B.Execution("numba", 2), rates=_table(1e6), parallel_efficiency=0.9)
    assert t2.rate == pytest.approx(one.rate * 2 * 0.9)
    # the default is the module's table
    assert estimate(cfg, B.Execution("numba", 1)).rate == pytest.approx(
        cost.nominal_rate(2, one.n_fluid + one.n_wall, "numba")
        * (cost.MEASURED_REACH / one.reach) ** 2)


def test_a_kernel_costs_its_own_factor_beside_the_neighbour_count():
    # the double cosine at Wendland's reach (h = 1.5 dx, support 2h): as many neighbours,
    # the kernel's own cost only; the Gaussian (support 3h) pays both
    wendland = estimate(cfg_of(), B.Execution("numba", 1), rates=_table(1e6))
    cosine = estimate(cfg_of(kernel="double-cosine"), B.Execution("numba", 1), rates=_table(1e6))
    gauss = estimate(cfg_of(kernel="gaussian"), B.Execution("numba", 1), rates=_table(1e6))
    assert cosine.reach == pytest.approx(wendland.reach)
    assert cosine.rate == pytest.approx(wendland.rate * cost.KERNEL_COST["double-cosine"])
    assert cosine.seconds > wendland.seconds
    assert gauss.rate == pytest.approx(wendland.rate * cost.KERNEL_COST["gaussian"]
                                       * (wendland.reach / gauss.reach) ** 2)


def test_every_kernel_of_the_registry_has_a_measured_cost():
    from sphval.solver.models import KERNEL_MODELS

    assert set(cost.KERNEL_COST) == set(KERNEL_MODELS)
    assert all(0.0 < f <= 1.0 for f in cost.KERNEL_COST.values())


def _bench_row(backend, threads, n, rate, cpu_rate, dim=2, case="dry-bed-1", dx=0.001):
    return {"backend": backend, "threads": threads, "n_particles": n, "dim": dim, "case": case,
            "dx": dx, "particle_steps_per_s": rate, "particle_steps_per_cpu_s": cpu_rate}


def test_a_rate_table_from_bench_rows_drives_the_estimate():
    rows = [_bench_row("numba", 1, 2.5e4, 2.0e6, 2.1e6),
            _bench_row("numba", 2, 2.5e4, 3.2e6, 1.7e6),
            _bench_row("numba", 1, 5.1e3, 1.5e6, 1.6e6, dx=0.0025),
            _bench_row("numpy", 1, 2.5e4, 0.5e6, 0.52e6),
            _bench_row("numba", 1, 2.1e5, 0.5e6, 0.55e6, dim=3, case="column-3d", dx=0.01)]
    table, efficiency = rate_table_from_bench(rows, whole_run_factor=0.5)
    assert table["numba"][2] == ((5.1e3, 0.8e6), (2.5e4, 1.05e6))
    assert table["numba"][3] == ((2.1e5, 0.275e6),)
    assert table["numpy"][2] == ((2.5e4, 0.26e6),)
    assert efficiency == pytest.approx(3.2e6 / (2 * 2.0e6))
    cfg = cfg_of()
    slow = estimate(cfg, B.Execution("numba", 1), rates=rate_table_from_bench(rows, 0.25)[0])
    fast = estimate(cfg, B.Execution("numba", 1), rates=table)
    assert slow.seconds == pytest.approx(2 * fast.seconds)
    assert rate_table_from_bench([r for r in rows if r["threads"] == 1])[1] is None


# ----------------------------------------------------------------------------- one real row
def test_a_bench_row_carries_its_time_to_solution(capsys):
    assert main(["bench", "--dx", "0.02", "--steps", "3", "--repeat", "1", "--backend", "numpy",
                 "--json", "--t-end", "0.5"]) == 0
    (row,) = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert row["t_end_s"] == 0.5 and row["rebuild_ms"] >= 0.0
    assert row["sim_time_s"] == pytest.approx(row["dt_measured_s"] * row["steps"])
    assert row["dt_projected_s"] <= row["dt_measured_s"]
    assert row["projected_steps"] == math.ceil(0.5 / row["dt_projected_s"])
    assert row["projected_wall_s"] == pytest.approx(
        row["setup_s"] + 0.5 * row["wall_s_per_physical_s"])
    assert row["projected_wall_s"] >= row["setup_s"] + row["projected_steps"] * row["step_time_ms"] / 1e3


def test_the_table_shows_the_time_to_solution(capsys):
    assert main(["bench", "--dx", "0.02", "--steps", "2", "--repeat", "1",
                 "--backend", "numpy"]) == 0
    out = capsys.readouterr().out
    assert "wall s/phys s" in out and "to t=0.25 s" in out and "rebuilds at the measured" in out


def test_the_reference_table_has_a_line_per_row():
    row = {"run": "dry bed I, 1 mm", "target": "T = 3.5", "t_end_s": 0.2499, "n_particles": 10,
           "backend": "numba", "threads": 2, "steps": 5, "step_time_ms": 1.0,
           "dt_projected_s": 1e-5, "projected_steps": 25000, "projected_rebuilds": 10,
           "rebuild_ms": 2.0, "wall_s_per_physical_s": 100.0, "projected_wall_s": 30.0,
           "repeat": 3}
    text = B.format_reference_rows([row, {**row, "threads": 1, "projected_wall_s": 7200.0}])
    lines = text.splitlines()
    assert "T = 3.5 (0.2499 s)" in lines[-2] and lines[-2].rstrip().endswith("30 s")
    assert lines[-1].rstrip().endswith("2.0 h")


# ----------------------------------------------------------------------------- refused input
def cli(*argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main([str(a) for a in argv])
        except SystemExit as exc:
            rc = exc.code
    return rc, out.getvalue(), err.getvalue()


@pytest.fixture
def nothing_runs(monkeypatch):
    """Any timing would fail the case: refusals come before anything is run."""
    def boom(*a, **k):
        raise AssertionError("timed something")
    monkeypatch.setattr(C, "bench_compare", boom)
    monkeypatch.setattr(C, "bench_reference_runs", boom)


@pytest.mark.parametrize("argv, names", [
    (["--t-end", "-1"], ["--t-end", "-1"]),
    (["--t-end", "0"], ["--t-end"]),
    (["--t-end", "nan"], ["--t-end", "nan"]),
    (["--t-end", "inf"], ["--t-end"]),
    (["--t-end", "1e9"], ["--t-end", "1e9"]),
    (["--t-end", "soon"], ["--t-end", "soon"]),
    (["--reference-runs", "--case", "dry-bed-1"], ["--case", "--reference-runs"]),
    (["--reference-runs", "--dx", "0.01"], ["--dx", "--reference-runs"]),
    (["--reference-runs", "--t-end", "1"], ["--t-end", "--reference-runs"]),
    (["--reference-runs", "--steps", "0"], ["--steps"]),
    (["--reference-runs", "--threads", "-1"], ["--threads"]),
    (["--reference-runs", "--max-particles", "1000"], ["particles"]),
    (["--reference-runs", "--set", "nope=1"], ["nope"]),
    (["--scheme", "nope"], ["nope"]),
    (["--reference-runs", "--scheme", "nope"], ["nope"]),
])
def test_bad_bench_input_is_one_line_and_runs_nothing(nothing_runs, argv, names):
    rc, out, err = cli("bench", *argv)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("sphval: error:"), (rc, err)
    assert "Traceback" not in err and out == ""
    for name in names:
        assert name in lines[0], (name, lines[0])


def test_reference_runs_default_to_numba_on_every_core(monkeypatch):
    seen = []
    monkeypatch.delenv("SPHVAL_THREADS", raising=False)
    monkeypatch.setattr(C, "bench_reference_runs", lambda executions, **k: seen.append(
        (executions, k)) or [])
    rc, _, err = cli("bench", "--reference-runs", "--json")
    assert rc == 0, err
    ((executions, kw),) = seen
    assert [(e.backend, e.threads) for e in executions] == [("numba", 0)]
    assert kw["steps"] is None and kw["repeat"] == 3
    seen.clear()
    rc, _, err = cli("bench", "--reference-runs", "--json", "--threads", "1", "--steps", "4")
    assert rc == 0, err
    assert [(e.backend, e.threads) for e in seen[0][0]] == [("numba", 1)] and seen[0][1]["steps"] == 4


def test_bench_times_the_named_scheme_with_the_set_values_over_it(monkeypatch):
    seen = []

    def record(case, dx, steps=50, overrides=None, **kwargs):
        seen.append(B.bench_config(case, dx, overrides))
        return []
    monkeypatch.setattr(C, "bench_compare", record)
    rc, _, err = cli("bench", "--case", "dry-bed-1", "--dx", "0.01", "--scheme", "paper",
                     "--set", "cs=0.2", "--backend", "numpy", "--json")
    assert rc == 0, err
    (cfg,) = seen
    assert (cfg.kernel, cfg.density_diffusion, cfg.timestep) == ("double-cosine", "none", "fixed")
    assert cfg.cs == 0.2  # --set over the scheme

"""Throughput benchmark: full time steps of a case, in particle-steps per second, for
both backends and several thread counts side by side.

particle-steps/s = (fluid + wall particles) x steps / wall seconds, the figure compiled
codes quote. Steps include pair rebuilds; the set-up, the first force evaluation and the
JIT compilation (or loading it from the disk cache) are not in it - the compile time is
reported on its own (``jit_s``). Combinations are run interleaved (A, B, C, A, B, C, ...)
and medians reported, because the reference machine is shared.

Peak memory is the process's peak resident set size (``resource``); with several
combinations in one process it is the largest so far, so ``isolate=True`` (``--isolate``)
runs each in its own process and gives each its own peak.

Time to solution: integrators differ in passes per step and in steps per physical second,
so each row also says what a whole run to a physical time ``t_end_s`` costs
(:func:`time_to_solution`): the wall seconds per physical second and the projected wall
time, from the measured ms per step, the step count of the cost model
(:func:`sphval.harness.cost.projected_dt`: the acoustic limit at the run's mean largest
speed, since the first steps, with the water still at rest, are longer than the mean), the
cost model's rebuild count and the measured cost of a neighbour rebuild
(:func:`rebuild_seconds`; the timed steps near t = 0 rarely rebuild, a run under way
rebuilds every few steps). ``--reference-runs``
(:data:`REFERENCE_RUNS`) times a short stretch of each of the paper's reference runs at its
real resolution and projects the whole run.
"""

from __future__ import annotations

import json
import math
import os
import resource
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass

import numpy as np

from ..solver.backends import make_backend
from ..solver.bounds import check
from ..solver.cases import CASES
from ..solver.config import SimConfig
from ..solver.execution import Execution, available_cores, env_threads
from ..solver.fast import WAIT_VARIABLES
from ..solver.geometry import GATE, initial_state
from ..solver.setup import resolve
from ..solver.simulation import kernel_for, simulate, wall_context
from ..validation.nondim import impact_time_to_seconds, martin_moyce_time_to_seconds
from .cost import projected_dt, projected_rebuilds
from .progress import fmt_seconds

DEFAULT_CASES = (("dry-bed-1", 0.0025), ("dry-bed-1", 0.001))


def peak_rss_mb() -> float:
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / 1024.0 if sys.platform != "darwin" else rss / 2**20


def target_time(case: str, overrides: dict | None = None, t_end: float | None = None) -> float:
    """The physical time [s] a projection runs to: ``t_end``, else a ``t_end`` in
    ``overrides``, else the case preset's (dry-bed-1: 0.25 s, T = 3.5)."""
    if t_end is not None:
        return float(t_end)
    if overrides and "t_end" in overrides:
        return float(overrides["t_end"])
    return float(CASES[case].defaults["t_end"])


def bench_config(case: str, dx: float, overrides: dict | None = None) -> SimConfig:
    """The configuration a bench row times: ``case`` at ``dx``, no sampling or snapshots
    and an end far away (the steps are counted), then ``overrides``."""
    values = {"dx": dx, "t_end": 100.0, "sample_interval": 100.0, "snapshot_times": ()}
    return resolve(case, {**values, **(overrides or {})})


def bench_case(case: str, dx: float, steps: int = 50, overrides: dict | None = None,
               execution: Execution | None = None, t_end: float | None = None,
               rebuild_s: float | None = None) -> dict:
    """Time ``steps`` full steps (after the set-up and first force evaluation), and project
    a whole run to :func:`target_time` (``rebuild_s``: the rebuild cost measured already,
    else measured here, see :func:`rebuild_seconds`)."""
    cfg = bench_config(case, dx, overrides)
    execution = execution or Execution.from_env()
    t0 = time.perf_counter()
    result = simulate(cfg, max_steps=steps, execution=execution)
    total = time.perf_counter() - t0
    n = result.n_fluid + result.n_wall
    if rebuild_s is None:
        rebuild_s = rebuild_seconds(cfg, execution)
    row = {
        "case": case,
        "dx": dx,
        "dim": cfg.dim,
        "scheme": str((overrides or {}).get("scheme", "default")),
        "kernel": cfg.kernel,
        "turbulence": cfg.turbulence,
        "density_diffusion": cfg.density_diffusion,
        "backend": result.execution["backend"],
        "threads": result.execution["threads"],
        "n_fluid": result.n_fluid,
        "n_wall": result.n_wall,
        "n_particles": n,
        "steps": result.n_steps,
        "pair_builds": result.n_pair_builds,
        "step_time_ms": 1e3 * result.wall_time_s / max(result.n_steps, 1),
        "particle_steps_per_s": result.particle_steps_per_s,
        # per second of CPU (all threads): what a core gives when the machine is shared
        "cpu_time_ms_per_step": 1e3 * result.cpu_time_s / max(result.n_steps, 1),
        "particle_steps_per_cpu_s": (n * result.n_steps / result.cpu_time_s
                                     if result.cpu_time_s > 0 else float("nan")),
        "jit_s": result.execution.get("jit_s", 0.0),
        # where the time goes: wall ms per step in each backend phase (see phase_profile)
        "phase_ms_per_step": {k: 1e3 * v / max(result.n_steps, 1)
                              for k, v in result.execution.get("phase_s", {}).items()},
        "setup_s": total - result.wall_time_s - result.execution.get("jit_s", 0.0),
        "peak_rss_mb": peak_rss_mb(),
        # numba: threading layer and how idle threads wait (sphval.solver.fast.wait_settings)
        "threading": result.execution.get("threading"),
        # physical seconds the timed steps covered, and one neighbour rebuild's wall time
        "sim_time_s": float(result.final_state.t),
        "rebuild_ms": 1e3 * rebuild_s,
    }
    row.update(time_to_solution(cfg, row, target_time(case, overrides, t_end)))
    return row


def rebuild_seconds(cfg: SimConfig, execution: Execution, repeat: int = 3) -> float:
    """Wall seconds a neighbour rebuild adds to a step, on ``execution``'s backend: the
    least of ``repeat`` (rebuild + force evaluation) minus the least force evaluation alone,
    on the initial state (whatever a new list costs the passes after it is counted)."""
    init = initial_state(cfg)
    n = init.position.shape[1]
    n_fixed = n - int(np.count_nonzero(init.kind == GATE))
    backend = make_backend(cfg, kernel_for(cfg), init.mass, init.n_fluid, execution,
                           walls=wall_context(cfg, init), n_fixed=n_fixed)
    position, density = init.position, init.density.copy()
    velocity = np.zeros_like(position)
    pairs = backend.build_pairs(position)
    backend.compute_rates(pairs, position, velocity, density)
    with_build, alone = [], []
    for _ in range(max(repeat, 1)):
        t0 = time.perf_counter()
        pairs = backend.build_pairs(position, pairs)
        backend.compute_rates(pairs, position, velocity, density)
        t1 = time.perf_counter()
        backend.compute_rates(pairs, position, velocity, density)
        t2 = time.perf_counter()
        with_build.append(t1 - t0)
        alone.append(t2 - t1)
    return max(min(with_build) - min(alone), 0.0)


def time_to_solution(cfg: SimConfig, row: dict, t_end: float) -> dict:
    """What a whole run of ``cfg`` to ``t_end`` costs, from a bench row's ms per step,
    set-up, steps, rebuilds and the physical time its steps covered (``sim_time_s``).

    * ``dt_measured_s``: the mean dt of the timed steps (the first ones: the water is still
      nearly at rest, so they are the longest of the run);
    * ``dt_projected_s``: the smaller of that and the cost model's mean dt of a whole run
      (:func:`~sphval.harness.cost.projected_dt`); ``steps_per_physical_s`` = 1 / it;
    * ``projected_steps`` and ``projected_rebuilds`` (the cost model's,
      :func:`~sphval.harness.cost.projected_rebuilds`) to ``t_end``;
    * ``wall_s_per_physical_s``: the whole run's wall seconds per physical second: steps at
      the measured ms per step plus the rebuilds the timed steps did not already make, at
      ``rebuild_ms`` each; ``wall_s_per_physical_s_measured``: the timed steps' own;
    * ``projected_wall_s`` = ``setup_s`` + ``wall_s_per_physical_s`` x ``t_end``.

    It assumes the timed steps' ms per step holds for the whole run (the neighbour count
    per particle changes as the water spreads: not modelled)."""
    steps = max(int(row["steps"]), 1)
    step_s = row["step_time_ms"] / 1e3
    sim_t = row["sim_time_s"]
    dt_measured = sim_t / steps if sim_t > 0 else float("nan")
    dt = min(dt_measured, projected_dt(cfg)) if math.isfinite(dt_measured) else projected_dt(cfg)
    projected = int(math.ceil(t_end / dt))
    rebuilds = projected_rebuilds(cfg, t_end)
    own = max(int(row["pair_builds"]) - 1, 0) / steps  # rebuilds a timed step already holds
    extra = max(rebuilds - own * projected, 0.0) * row["rebuild_ms"] / 1e3
    wall = projected * step_s + extra
    return {
        "t_end_s": t_end,
        "dt_measured_s": dt_measured,
        "dt_projected_s": dt,
        "steps_per_physical_s": 1.0 / dt,
        "projected_steps": projected,
        "projected_rebuilds": rebuilds,
        "wall_s_per_physical_s": wall / t_end,
        "wall_s_per_physical_s_measured": (step_s * steps / sim_t if sim_t > 0
                                           else float("nan")),
        "projected_wall_s": row["setup_s"] + wall,
    }


@dataclass(frozen=True)
class ReferenceRun:
    """A whole run the paper (or its experiment) asks for, timed over ``steps`` steps after
    the start-up and projected to ``t_end_s`` (:func:`bench_reference_runs`)."""

    label: str
    case: str
    dx: float
    t_end_s: float
    steps: int
    target: str  # the end time as the reference data's axis states it


def _reference_runs() -> tuple[ReferenceRun, ...]:
    dry, lob = CASES["dry-bed-1"].defaults, CASES["lobovsky-2d"].defaults
    a, H = dry["column_width"], dry["column_height"]
    H_lob = lob["column_height"]
    return (
        # Martin & Moyce: T = n t sqrt(g/a), n^2 = H1/a (sphval.validation.nondim)
        ReferenceRun("dry bed I, 1 mm", "dry-bed-1", 0.001,
                     float(martin_moyce_time_to_seconds(3.5, a, H / a)), 100,
                     "T = n t sqrt(g/a) = 3.5"),
        # Lobovsky et al. 2014: T = t sqrt(g/H), the end of the sensor-2 record
        ReferenceRun("Lobovsky, H/200", "lobovsky-2d", H_lob / 200,
                     float(impact_time_to_seconds(7.15, H_lob)), 50, "T = t sqrt(g/H) = 7.15"),
        ReferenceRun("3D column, 0.01 m", "column-3d", 0.01, 1.0, 10, "t = 1 s"),
    )


REFERENCE_RUNS = _reference_runs()


def bench_reference_runs(executions: list[Execution], repeat: int = 3, steps: int | None = None,
                         overrides: dict | None = None, isolate: bool = False,
                         runs: tuple[ReferenceRun, ...] = REFERENCE_RUNS) -> list[dict]:
    """Each reference run at its own spacing, with the case's own sampling and probes,
    ``steps`` (default: each run's own) timed steps after the start-up, interleaved over
    ``executions`` and projected to the run's end (:func:`time_to_solution`). One row per
    run and execution, with ``run`` and ``target`` added."""
    rows = []
    for ref in runs:
        values = {"t_end": ref.t_end_s,
                  "sample_interval": CASES[ref.case].defaults["sample_interval"]}
        for row in bench_compare(ref.case, ref.dx, steps or ref.steps,
                                 {**values, **(overrides or {})}, executions, repeat,
                                 isolate, ref.t_end_s):
            rows.append({"run": ref.label, "target": ref.target, **row})
    return rows


def format_reference_rows(rows: list[dict]) -> str:
    """The projected time to solution of each reference run, one line per execution."""
    lines = ["reference runs: timed steps after the start-up, medians of "
             f"{rows[0]['repeat'] if rows else 0} interleaved runs, projected to the end:\n"
             "  steps and rebuilds from the cost model (sphval.harness.cost.projected_dt, "
             "projected_rebuilds), each step at the\n  measured ms/step, each rebuild at its "
             "measured cost (rebuild ms), plus the set-up",
             f"  {'run':<20}{'to':<36}{'particles':>10}{'backend':>8}{'thr':>4}{'steps':>6}"
             f"{'ms/step':>9}{'dt us':>7}{'steps to end':>13}{'rebuilds':>9}"
             f"{'rebuild ms':>11}{'wall s/phys s':>14}{'projected':>11}"]
    for r in rows:
        lines.append(f"  {r['run']:<20}{_target(r):<36}{r['n_particles']:>10}{r['backend']:>8}"
                     f"{r['threads']:>4}{r['steps']:>6}{r['step_time_ms']:>9.1f}"
                     f"{1e6 * r['dt_projected_s']:>7.2f}{r['projected_steps']:>13}"
                     f"{r['projected_rebuilds']:>9}{r['rebuild_ms']:>11.1f}"
                     f"{r['wall_s_per_physical_s']:>14.0f}"
                     f"{fmt_seconds(r['projected_wall_s']):>11}")
    return "\n".join(lines)


def _target(row: dict) -> str:
    return f"{row['target']} ({row['t_end_s']:.4g} s)"


def combinations(backends=None, threads=None) -> list[Execution]:
    """numpy (1 thread) and numba on 1 and all cores, unless narrowed by the arguments or
    by SPHVAL_BACKEND / SPHVAL_THREADS."""
    env_backend = os.environ.get("SPHVAL_BACKEND", "").strip()
    backends = backends or ([Execution(env_backend).backend] if env_backend else ["numpy", "numba"])
    if threads is None and env_threads() is not None:
        threads = [env_threads()]
    cores = available_cores()
    out = []
    for b in backends:
        if b == "numpy":
            out.append(Execution("numpy", 1))
            continue
        for t in (threads or sorted({1, cores})):
            out.append(Execution("numba", t))
    return out


def bench_executions(backends=None, threads: int | None = None) -> list[Execution]:
    """:func:`combinations` for ``bench --backend``/``--threads``: a thread count the user
    gave (``threads``, or ``SPHVAL_THREADS``) is checked and clamped exactly as ``run``
    does it (:meth:`Execution.from_env`: above numba's limit, clamped with its warning)."""
    out: list[Execution] = []
    for ex in combinations(backends, None if threads is None else [threads]):
        if ex.backend == "numba" and (threads is not None or env_threads() is not None):
            ex = Execution.from_env("numba", threads)  # None: SPHVAL_THREADS, named as such
        if ex not in out:
            out.append(ex)
    return out


def _isolated(case, dx, steps, overrides, ex: Execution, t_end: float | None = None) -> dict:
    cmd = [sys.executable, "-m", "sphval", "bench", "--case", case, "--dx", repr(dx),
           "--steps", str(steps), "--repeat", "1", "--json", "--backend", ex.backend,
           "--threads", str(ex.threads)]
    if t_end is not None:
        cmd += ["--t-end", repr(t_end)]
    for k, v in (overrides or {}).items():
        cmd += ["--scheme", str(v)] if k == "scheme" else ["--set", f"{k}={v}"]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def bench_compare(case: str, dx: float, steps: int = 50, overrides: dict | None = None,
                  executions: list[Execution] | None = None, repeat: int = 3,
                  isolate: bool = False, t_end: float | None = None) -> list[dict]:
    """One row per execution: medians over ``repeat`` interleaved runs, with every run's
    rate in ``particle_steps_per_s_all``, and the time to solution to ``t_end`` (default:
    :func:`target_time`) from the medians. The rebuild cost is measured once per execution
    (in its first run)."""
    steps, repeat = check("steps", steps), check("repeat", repeat)  # the CLI's bounds
    executions = executions or combinations()
    runs: dict[int, list[dict]] = {k: [] for k in range(len(executions))}
    for _ in range(max(repeat, 1)):
        for k, ex in enumerate(executions):
            known = runs[k][0]["rebuild_ms"] / 1e3 if runs[k] else None
            row = (_isolated(case, dx, steps, overrides, ex, t_end) if isolate
                   else bench_case(case, dx, steps, overrides, ex, t_end, known))
            runs[k].append(row)
    rows = []
    for k, ex in enumerate(executions):
        rs = runs[k]
        row = dict(rs[-1])
        for key in ("step_time_ms", "particle_steps_per_s", "setup_s", "cpu_time_ms_per_step",
                    "particle_steps_per_cpu_s"):
            row[key] = statistics.median(r[key] for r in rs)
        row["jit_s"] = max(r["jit_s"] for r in rs)
        row["phase_ms_per_step"] = {k: statistics.median(r["phase_ms_per_step"].get(k, 0.0)
                                                         for r in rs)
                                    for k in rs[-1]["phase_ms_per_step"]}
        row["peak_rss_mb"] = max(r["peak_rss_mb"] for r in rs)
        row["repeat"] = len(rs)
        row["particle_steps_per_s_all"] = [r["particle_steps_per_s"] for r in rs]
        row["rebuild_ms"] = statistics.median(r["rebuild_ms"] for r in rs)
        row.update(time_to_solution(bench_config(case, dx, overrides), row,
                                    target_time(case, overrides, t_end)))
        rows.append(row)
    base = {(r["backend"], r["threads"]): r["particle_steps_per_s"] for r in rows}
    ref = base.get(("numpy", 1))
    one = base.get(("numba", 1))
    for r in rows:
        r["ratio_vs_numpy"] = r["particle_steps_per_s"] / ref if ref else None
        r["ratio_vs_1_thread"] = (r["particle_steps_per_s"] / one
                                  if one and r["backend"] == "numba" else None)
    return rows


def format_rows(rows: list[dict], isolate: bool) -> str:
    r0 = rows[0]
    lines = [f"{r0['case']} dx={r0['dx']:g} m: {r0['n_particles']} particles "
             f"({r0['n_fluid']} fluid), {r0['steps']} steps, {r0['pair_builds']} pair builds; "
             f"medians of {r0['repeat']} interleaved runs",
             f"  {'backend':<8}{'threads':>7}{'ms/step':>10}{'M p-st/s':>10}"
             f"{'x numpy':>9}{'x 1 thread':>11}{'CPU ms/st':>10}{'M p-st/CPU-s':>13}"
             f"{'peak RSS MB':>13}{'JIT s':>7}{'wall s/phys s':>14}"
             f"{_to_column(r0):>14}"]
    for r in rows:
        vs_np = f"{r['ratio_vs_numpy']:.2f}" if r["ratio_vs_numpy"] else "-"
        vs_1 = f"{r['ratio_vs_1_thread']:.2f}" if r["ratio_vs_1_thread"] else "-"
        rss = f"{r['peak_rss_mb']:.0f}" + ("" if isolate else "*")
        lines.append(f"  {r['backend']:<8}{r['threads']:>7}{r['step_time_ms']:>10.2f}"
                     f"{r['particle_steps_per_s'] / 1e6:>10.2f}{vs_np:>9}{vs_1:>11}"
                     f"{r['cpu_time_ms_per_step']:>10.2f}{r['particle_steps_per_cpu_s'] / 1e6:>13.2f}"
                     f"{rss:>13}{r['jit_s']:>7.1f}"
                     f"{_number(r.get('wall_s_per_physical_s'), '.0f'):>14}"
                     f"{_duration(r.get('projected_wall_s')):>14}")
    if not isolate:
        lines.append("  * peak RSS of the process so far (use --isolate for each run's own)")
    wait = next((r["threading"] for r in rows if r.get("threading")), None)
    if wait:
        lines.append("  numba threads: " + threading_line(wait))
    lines.append("  where the time goes, ms per step (% of the step); " + PHASE_NOTE)
    for r in rows:
        lines.append(f"  {r['backend']:<8}{r['threads']:>7}  " + phase_profile(r))
    if "projected_wall_s" in r0:
        costs = ", ".join(f"{r['backend']} {r['threads']}t {r['rebuild_ms']:.1f} ms" for r in rows)
        lines.append("  " + TIME_NOTE.format(**r0, dt_us=1e6 * r0["dt_projected_s"], costs=costs))
    return "\n".join(lines)


TIME_NOTE = ("wall s/phys s and the time to t = {t_end_s:g} s: {projected_steps} steps at dt = "
             "{dt_us:.3g} us (the cost model's mean dt of a\n  whole run: "
             "sphval.harness.cost.projected_dt), {projected_rebuilds} rebuilds at the measured "
             "cost of one ({costs}), the set-up")


def _to_column(row: dict) -> str:
    return f"to t={row['t_end_s']:g} s" if "t_end_s" in row else "to t_end"


def _number(value, spec: str) -> str:
    return "-" if value is None or not math.isfinite(value) else format(value, spec)


def _duration(seconds) -> str:
    return "-" if seconds is None else fmt_seconds(seconds)


def threading_line(threading: dict) -> str:
    """The threading layer and the idle-wait variables, e.g. ``omp layer; OMP_WAIT_POLICY=
    passive, GOMP_SPINCOUNT unset`` (spinning is an opt-in: sphval.solver.fast)."""
    waits = ", ".join(f"{k}={threading[k]}" if threading.get(k) is not None else f"{k} unset"
                      for k in WAIT_VARIABLES)
    return f"{threading.get('layer')} layer; {waits}"


PHASE_NOTE = ("neighbours: rebuild test and rebuilds;\n  per-particle: EOS, wall pressure, "
              "copies to and from the cell order; other: the integrator, reflections, "
              "sampling")
# the order phases are printed in (a backend's own phases; "other" by difference)
PHASE_ORDER = ("neighbours", "per-particle", "walls", "strain", "force", "rates", "density")


def phase_profile(row: dict) -> str:
    """One line: each backend phase's median ms per step and share of the step, then the
    rest of the step ("other") by difference."""
    measured = row.get("phase_ms_per_step", {})
    phases = {k: measured[k] for k in sorted(measured, key=lambda k: (
        PHASE_ORDER.index(k) if k in PHASE_ORDER else len(PHASE_ORDER), k))}
    step = row["step_time_ms"]
    phases["other"] = max(step - sum(phases.values()), 0.0)
    return ", ".join(f"{k} {v:.2f} ({100.0 * v / step:.0f}%)" for k, v in phases.items()
                     if step > 0)

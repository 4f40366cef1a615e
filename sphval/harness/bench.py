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
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
import time

from ..solver.bounds import check
from ..solver.setup import resolve
from ..solver.execution import Execution, available_cores, env_threads
from ..solver.fast import WAIT_VARIABLES
from ..solver.simulation import simulate

DEFAULT_CASES = (("dry-bed-1", 0.0025), ("dry-bed-1", 0.001))


def peak_rss_mb() -> float:
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / 1024.0 if sys.platform != "darwin" else rss / 2**20


def bench_case(case: str, dx: float, steps: int = 50, overrides: dict | None = None,
               execution: Execution | None = None) -> dict:
    """Time ``steps`` full steps (after the set-up and first force evaluation)."""
    values = {"dx": dx, "t_end": 100.0, "sample_interval": 100.0, "snapshot_times": ()}
    values.update(overrides or {})
    cfg = resolve(case, values)
    execution = execution or Execution.from_env()
    t0 = time.perf_counter()
    result = simulate(cfg, max_steps=steps, execution=execution)
    total = time.perf_counter() - t0
    n = result.n_fluid + result.n_wall
    return {
        "case": case,
        "dx": dx,
        "dim": cfg.dim,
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
    }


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


def _isolated(case, dx, steps, overrides, ex: Execution) -> dict:
    cmd = [sys.executable, "-m", "sphval", "bench", "--case", case, "--dx", repr(dx),
           "--steps", str(steps), "--repeat", "1", "--json", "--backend", ex.backend,
           "--threads", str(ex.threads)]
    for k, v in (overrides or {}).items():
        cmd += ["--set", f"{k}={v}"]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def bench_compare(case: str, dx: float, steps: int = 50, overrides: dict | None = None,
                  executions: list[Execution] | None = None, repeat: int = 3,
                  isolate: bool = False) -> list[dict]:
    """One row per execution: medians over ``repeat`` interleaved runs, with every run's
    rate in ``particle_steps_per_s_all``."""
    steps, repeat = check("steps", steps), check("repeat", repeat)  # the CLI's bounds
    executions = executions or combinations()
    runs: dict[int, list[dict]] = {k: [] for k in range(len(executions))}
    for _ in range(max(repeat, 1)):
        for k, ex in enumerate(executions):
            row = (_isolated(case, dx, steps, overrides, ex) if isolate
                   else bench_case(case, dx, steps, overrides, ex))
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
             f"{'peak RSS MB':>13}{'JIT s':>7}"]
    for r in rows:
        vs_np = f"{r['ratio_vs_numpy']:.2f}" if r["ratio_vs_numpy"] else "-"
        vs_1 = f"{r['ratio_vs_1_thread']:.2f}" if r["ratio_vs_1_thread"] else "-"
        rss = f"{r['peak_rss_mb']:.0f}" + ("" if isolate else "*")
        lines.append(f"  {r['backend']:<8}{r['threads']:>7}{r['step_time_ms']:>10.2f}"
                     f"{r['particle_steps_per_s'] / 1e6:>10.2f}{vs_np:>9}{vs_1:>11}"
                     f"{r['cpu_time_ms_per_step']:>10.2f}{r['particle_steps_per_cpu_s'] / 1e6:>13.2f}"
                     f"{rss:>13}{r['jit_s']:>7.1f}")
    if not isolate:
        lines.append("  * peak RSS of the process so far (use --isolate for each run's own)")
    wait = next((r["threading"] for r in rows if r.get("threading")), None)
    if wait:
        lines.append("  numba threads: " + threading_line(wait))
    lines.append("  where the time goes, ms per step (% of the step); " + PHASE_NOTE)
    for r in rows:
        lines.append(f"  {r['backend']:<8}{r['threads']:>7}  " + phase_profile(r))
    return "\n".join(lines)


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

"""How good are `sweep --dry-run`'s estimates? Each completed run of a results folder beside
what the cost model (sphval.harness.cost) says it should have cost.

    python benchmarks/estimate_check.py [RESULTS]     (default: results)

For every ``RESULTS/runs/KEY/`` with a ``meta.json`` it prints the case, spacing, kernel,
threads, particles and steps (the model's steps in brackets), then the run's measured CPU
time and wall time beside the model's: CPU time against the one-thread estimate
(particle-steps over the rate per CPU-second, the table's unit), wall time against the
estimate on the run's own threads. ``cpu/est`` > 1 means the model was optimistic. The
runs of a shared machine have wall times that say more about the load than the code; the
CPU times are the comparison that the rate table is made for. Nothing is run.
"""

from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from sphval.harness.cost import estimate  # noqa: E402
from sphval.solver.execution import Execution  # noqa: E402
from sphval.solver.setup import from_dict  # noqa: E402


def rows(results: Path) -> list[dict]:
    out = []
    for run in sorted((results / "runs").glob("*")):
        meta_path, cfg_path = run / "meta.json", run / "config.json"
        if not (run.is_dir() and meta_path.is_file() and cfg_path.is_file()):
            continue  # a checkpoint, a lock or a run in progress
        meta = json.loads(meta_path.read_text())
        cfg = from_dict(json.loads(cfg_path.read_text()))
        threads = int(meta["execution"].get("threads", 1))
        n = meta["n_fluid"] + meta["n_wall"]
        wall = n * meta["n_steps"] / meta["particle_steps_per_s"]
        one = estimate(cfg, Execution("numba", 1))
        own = estimate(cfg, Execution("numba", threads))
        out.append({"key": run.name, "case": cfg.case, "dx": cfg.dx, "kernel": cfg.kernel,
                    "threads": threads, "particles": n, "steps": meta["n_steps"],
                    "steps_model": one.steps, "cpu_s": meta["cpu_time_s"], "wall_s": wall,
                    "est_cpu_s": one.seconds, "est_wall_s": own.seconds})
    return out


def main(argv: list[str]) -> int:
    results = Path(argv[0]) if argv else REPO / "results"
    table = rows(results)
    if not table:
        print(f"estimate_check: no completed run under {results / 'runs'}", file=sys.stderr)
        return 2
    print("| run | case | dx | kernel | threads | particles | steps (model) | CPU min | "
          "model CPU min | cpu/est | wall min | model wall min | wall/est |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in table:
        print(f"| {r['key']} | {r['case']} | {r['dx']:g} | {r['kernel']} | {r['threads']} | "
              f"{r['particles']} | {r['steps']} ({r['steps_model']}) | {r['cpu_s'] / 60:.1f} | "
              f"{r['est_cpu_s'] / 60:.1f} | {r['cpu_s'] / r['est_cpu_s']:.2f} | "
              f"{r['wall_s'] / 60:.1f} | {r['est_wall_s'] / 60:.1f} | "
              f"{r['wall_s'] / r['est_wall_s']:.2f} |")
    cpu = [r["cpu_s"] / r["est_cpu_s"] for r in table]
    wall = [r["wall_s"] / r["est_wall_s"] for r in table]
    print(f"\n{len(table)} runs: cpu/est median {statistics.median(cpu):.2f} "
          f"[{min(cpu):.2f}, {max(cpu):.2f}]; wall/est median {statistics.median(wall):.2f} "
          f"[{min(wall):.2f}, {max(wall):.2f}]")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

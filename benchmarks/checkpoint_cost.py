"""The cost of checkpointing: a run's wall time without checkpoints, with the default
interval and with a short one, interleaved, medians.

    NUMBA_NUM_THREADS=1 python benchmarks/checkpoint_cost.py            # ~1 min runs, x9
    python benchmarks/checkpoint_cost.py --dx 0.004 --repeat 5 --json

Each repeat runs the three variants in a rotated order, in this process, each into its own
run folder through :func:`sphval.io.runner.run_to_directory` (as ``sphval run`` does):

* ``none``: no checkpoint machinery at all (``checkpoint=None``);
* ``default``: the default interval (300 s; a run shorter than that writes none, so this
  measures what the loop pays for watching the clock);
* ``short``: a checkpoint every ``--interval`` seconds (default 10).

Reported: the median wall time of the time loop (``meta.json``'s ``wall_time_s``) and of
the whole call (folder writing included), each variant's overhead against ``none``, the
checkpoints written and the seconds spent writing them (measured around each write), and
from that the cost per checkpoint and the overhead it implies at the default interval. A
shared machine's noise is larger than the effect; the per-checkpoint seconds are the
direct measurement. If ``/tmp/sphval-quiet`` exists (someone is timing), each run waits.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

QUIET = Path("/tmp/sphval-quiet")


def one(cfg, ex, variant: str, interval: float, root: Path) -> dict:
    from sphval.io.atomic import safe_rmtree
    from sphval.io.resume import DEFAULT_INTERVAL_S, RunCheckpoint, checkpoint_dir
    from sphval.io.runner import run_to_directory

    while QUIET.exists():
        time.sleep(5)
    out = root / f"{variant}-{time.time_ns()}"
    seconds = {"none": None, "default": DEFAULT_INTERVAL_S, "short": interval}[variant]
    ck = None if seconds is None else RunCheckpoint(checkpoint_dir(out), cfg, ex,
                                                    interval_s=seconds)
    t = time.perf_counter()
    meta = run_to_directory(cfg, out, progress=False, execution=ex, checkpoint=ck)
    total = time.perf_counter() - t
    cps = meta["execution"].get("checkpoints") or {"written": 0, "save_s": 0.0}
    safe_rmtree(out, root)
    return {"variant": variant, "loop_s": meta["wall_time_s"], "total_s": total,
            "written": cps["written"], "save_s": cps["save_s"], "steps": meta["n_steps"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="dry-bed-1")
    ap.add_argument("--dx", type=float, default=0.003)
    ap.add_argument("--t-end", type=float, dest="t_end", default=0.25)
    ap.add_argument("--interval", type=float, default=10.0,
                    help="seconds between checkpoints of the 'short' variant (default 10)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--backend", default="numba")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--json", action="store_true", help="one JSON object per run, then the summary")
    args = ap.parse_args()

    from sphval.io.resume import DEFAULT_INTERVAL_S
    from sphval.solver.execution import Execution
    from sphval.solver.setup import resolve

    cfg = resolve(args.case, {"dx": args.dx, "t_end": args.t_end})
    ex = Execution(args.backend, args.threads)
    variants = ["none", "default", "short"]
    rows: list[dict] = []
    with tempfile.TemporaryDirectory(prefix="sphval-ckpt-cost-") as tmp:
        one(cfg, ex, "none", args.interval, Path(tmp))  # warm-up: JIT load, caches
        for k in range(args.repeat):
            order = variants[k % 3:] + variants[:k % 3]
            for v in order:
                row = one(cfg, ex, v, args.interval, Path(tmp))
                rows.append(row)
                if args.json:
                    print(json.dumps(row), flush=True)
                else:
                    print(f"  {v:8s} loop {row['loop_s']:7.2f} s  total {row['total_s']:7.2f} s  "
                          f"{row['written']} checkpoints ({row['save_s']:.3f} s)", file=sys.stderr)
    med = {v: {key: statistics.median(r[key] for r in rows if r["variant"] == v)
               for key in ("loop_s", "total_s", "written", "save_s")} for v in variants}
    base = med["none"]
    short = [r for r in rows if r["variant"] == "short" and r["written"]]
    per = statistics.median(r["save_s"] / r["written"] for r in short) if short else float("nan")
    summary = {
        "case": args.case, "dx": args.dx, "t_end": args.t_end, "backend": args.backend,
        "threads": args.threads, "repeat": args.repeat, "steps": rows[0]["steps"],
        "medians": med,
        "overhead_pct": {v: {key: 100 * (med[v][key] / base[key] - 1) for key in ("loop_s", "total_s")}
                         for v in ("default", "short")},
        "seconds_per_checkpoint": per,
        "writing_pct_of_loop_short": 100 * med["short"]["save_s"] / med["short"]["loop_s"],
        "implied_pct_at_default_interval": 100 * per / DEFAULT_INTERVAL_S,
    }
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"{args.case} dx={args.dx:g} t_end={args.t_end:g} ({summary['steps']} steps), "
              f"{args.backend} x{args.threads}, {args.repeat} interleaved repeats (medians):")
        for v in variants:
            m = med[v]
            over = "" if v == "none" else (f"  {summary['overhead_pct'][v]['loop_s']:+.2f} % loop, "
                                           f"{summary['overhead_pct'][v]['total_s']:+.2f} % total")
            print(f"  {v:8s} loop {m['loop_s']:7.2f} s  total {m['total_s']:7.2f} s  "
                  f"{m['written']:g} checkpoints, {m['save_s']:.3f} s writing{over}")
        print(f"  one checkpoint: {1000 * per:.1f} ms; writing = "
              f"{summary['writing_pct_of_loop_short']:.2f} % of the loop at {args.interval:g} s; "
              f"{summary['implied_pct_at_default_interval']:.3f} % at the default "
              f"{DEFAULT_INTERVAL_S:g} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

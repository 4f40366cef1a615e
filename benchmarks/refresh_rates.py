"""Refresh the rates `sweep --dry-run` estimates from (sphval.harness.cost.MEASURED_RATES)
with `sphval bench`, after a change of speed.

    python benchmarks/refresh_rates.py [--quick] > rates.txt

runs `sphval bench --json` (numba on 1 and all cores, numpy on 1; 3 interleaved repeats) at
the sizes of the table - dry-bed-1 from 0.7 k to 90 k particles, column-3d from 10 k to
215 k - and prints the table that :func:`sphval.harness.cost.rate_table_from_bench` makes of
the rows (one-thread particle-steps per CPU-second x ``WHOLE_RUN_FACTOR``) and the measured
parallel efficiency, as Python to paste over ``MEASURED_RATES`` and
``NUMBA_PARALLEL_EFFICIENCY`` in sphval/harness/cost.py, with the date, the commit and the
bench rows themselves as comments. Run it on a quiet machine (about 10 minutes on two
cores; ``--quick``: fewer steps and sizes, one repeat, to check the script, not to refresh).
"""

from __future__ import annotations

import argparse
import datetime
import json
import pprint
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from sphval.harness.cost import WHOLE_RUN_FACTOR, rate_table_from_bench  # noqa: E402

# (case, dx, steps, backends): numpy is left out where a step takes seconds
SIZES = (
    ("dry-bed-1", 0.01, 400, ("numpy", "numba")),
    ("dry-bed-1", 0.0025, 200, ("numpy", "numba")),
    ("dry-bed-1", 0.001, 100, ("numpy", "numba")),
    ("dry-bed-1", 0.0005, 40, ("numba",)),
    ("column-3d", 0.04, 40, ("numpy", "numba")),
    ("column-3d", 0.02, 20, ("numpy", "numba")),
    ("column-3d", 0.01, 10, ("numba",)),
)
QUICK = (("dry-bed-1", 0.01, 20, ("numpy", "numba")), ("column-3d", 0.04, 4, ("numba",)))


def bench(case: str, dx: float, steps: int, backend: str, repeat: int) -> list[dict]:
    cmd = [sys.executable, "-m", "sphval", "bench", "--case", case, "--dx", repr(dx),
           "--steps", str(steps), "--repeat", str(repeat), "--backend", backend, "--json"]
    out = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"refresh_rates: {' '.join(cmd[2:])} failed: {out.stderr.strip()}")
    return [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]


def commit() -> str:
    out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True,
                         text=True)
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=REPO,
                           capture_output=True, text=True).stdout.strip()
    return (out.stdout.strip() or "?") + (" + uncommitted changes" if dirty else "")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="check the script: few steps, 1 repeat")
    args = p.parse_args(argv)
    sizes, repeat = (QUICK, 1) if args.quick else (SIZES, 3)
    rows: list[dict] = []
    for case, dx, steps, backends in sizes:
        for backend in backends:
            got = bench(case, dx, steps, backend, repeat)
            rows += got
            for r in got:
                print(f"# {case} dx={dx:g}: {r['backend']} {r['threads']}t {r['n_particles']} "
                      f"particles, {r['particle_steps_per_s'] / 1e6:.3f} M p-st/s, "
                      f"{r['particle_steps_per_cpu_s'] / 1e6:.3f} M per CPU-s", file=sys.stderr)
    table, efficiency = rate_table_from_bench(rows)
    stamp = datetime.date.today().isoformat()
    print(f"# refreshed {stamp} by benchmarks/refresh_rates.py{' --quick' if args.quick else ''}"
          f" at {commit()}: `sphval bench`, {repeat} interleaved repeat(s), one-thread "
          f"particle-steps per CPU-second x WHOLE_RUN_FACTOR = {WHOLE_RUN_FACTOR}")
    for r in rows:
        print(f"#   {r['case']} dx={r['dx']:g} {r['backend']} {r['threads']}t: "
              f"{r['n_particles']} particles, {r['particle_steps_per_s'] / 1e6:.3f} M p-st/s, "
              f"{r['particle_steps_per_cpu_s'] / 1e6:.3f} M per CPU-s")
    print("MEASURED_RATES: RateTable = " + pprint.pformat(
        {b: {d: tuple((round(n), float(f"{q:.3g}")) for n, q in v) for d, v in dims.items()}
         for b, dims in table.items()}, width=96))
    if efficiency is not None:
        print(f"NUMBA_PARALLEL_EFFICIENCY = {efficiency:.2f}  # median rate / (threads x one thread)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

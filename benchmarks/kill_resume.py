"""A kill -9 in the middle of a run, then ``--resume``: the final state against an
uninterrupted run's, by hash.

    NUMBA_NUM_THREADS=1 python benchmarks/kill_resume.py                 # lobovsky-2d, ~2 min
    python benchmarks/kill_resume.py --case dry-bed-1 --dx 0.004 --t-end 0.25 --json

Three commands, each a fresh process (``python -m sphval run``):

1. the uninterrupted run (``--checkpoint-s 0``), timed;
2. the same run with a checkpoint every ``--checkpoint-s`` seconds, killed with SIGKILL at
   ``--kill-at`` of the first run's wall time (once it has written a checkpoint);
3. ``--resume`` of the killed run.

The final state's hash is the SHA-256 of the bytes of the last snapshot's positions,
velocities, densities and time (the hash of benchmarks/state_hashes.py; the run is given a
snapshot at its end time); timeseries.csv, probes.csv and every snapshot file are hashed
whole. Exit status 0 when every hash agrees, 1 otherwise. Hashes are of one machine's
floating point: compare them on one machine.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]


def state_hash(npz: Path) -> str:
    """SHA-256 of a snapshot's position, velocity, density and t (float64 bytes)."""
    with np.load(npz) as d:
        h = hashlib.sha256()
        for a in (d["position"], d["velocity"], d["density"], np.array([float(d["t"])])):
            h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()


def file_hashes(run: Path) -> dict[str, str]:
    """SHA-256 of the run's result files (meta.json holds timings and is left out)."""
    names = ["timeseries.csv", "probes.csv", "config.json"]
    names += sorted(p.relative_to(run).as_posix() for p in (run / "snapshots").glob("*"))
    return {n: hashlib.sha256((run / n).read_bytes()).hexdigest() for n in names
            if (run / n).is_file()}


def sphval(args, env, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "sphval", "run", *args], env=env, cwd=HERE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def finished(proc: subprocess.Popen, what: str) -> None:
    out, err = proc.communicate()
    if proc.returncode != 0:
        sys.exit(f"{what} failed ({proc.returncode}): {err.strip() or out.strip()}")
    print(f"{what}: {out.splitlines()[0] if out else ''}", file=sys.stderr)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="lobovsky-2d")
    ap.add_argument("--dx", type=float, default=None, help="spacing [m] (default: the preset's)")
    ap.add_argument("--t-end", type=float, dest="t_end", default=None,
                    help="end time [s] (default: the preset's)")
    ap.add_argument("--checkpoint-s", type=float, dest="checkpoint_s", default=10.0,
                    help="wall seconds between checkpoints of the killed run (default 10)")
    ap.add_argument("--kill-at", type=float, dest="kill_at", default=0.5,
                    help="kill at this fraction of the uninterrupted run's wall time")
    ap.add_argument("--keep", type=Path, default=None, help="keep the two runs in this folder")
    ap.add_argument("--json", action="store_true", help="print the result as JSON")
    args = ap.parse_args()

    from sphval.solver.setup import resolve

    cfg = resolve(args.case, {k: v for k, v in (("dx", args.dx), ("t_end", args.t_end))
                              if v is not None})
    snaps = ",".join(f"{t:g}" for t in sorted({0.0, cfg.t_end / 2, cfg.t_end}))
    common = [args.case, "--dx", repr(cfg.dx), "--t-end", repr(cfg.t_end),
              "--set", f"snapshot_times={snaps}"]
    env = {**os.environ, "NUMBA_NUM_THREADS": os.environ.get("NUMBA_NUM_THREADS", "1")}
    root = args.keep or Path(tempfile.mkdtemp(prefix="sphval-kill-resume-"))
    root.mkdir(parents=True, exist_ok=True)
    a, b = root / "uninterrupted", root / "killed"

    t0 = time.monotonic()
    finished(sphval([*common, "--out", str(a), "--checkpoint-s", "0"], env), "uninterrupted")
    wall_a = time.monotonic() - t0

    ckpt = b.parent / f".{b.name}.checkpoint" / "loop.ckpt"
    t0 = time.monotonic()
    proc = sphval([*common, "--out", str(b), "--checkpoint-s", str(args.checkpoint_s)], env)
    while proc.poll() is None and (time.monotonic() - t0 < args.kill_at * wall_a
                                   or not ckpt.is_file()):
        time.sleep(0.05)
    killed_after = time.monotonic() - t0
    if proc.poll() is not None:
        sys.exit("the run ended before it was killed: raise --kill-at or lower --checkpoint-s")
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate()
    from sphval.solver.checkpoint import read_header

    header = read_header(ckpt)
    print(f"killed after {killed_after:.1f} s (of {wall_a:.1f} s); last checkpoint: step "
          f"{header['step']}, t = {header['t']:.6g} s", file=sys.stderr)
    t0 = time.monotonic()
    finished(sphval([*common, "--out", str(b), "--resume"], env), "resumed")
    wall_resume = time.monotonic() - t0

    last = f"snapshots/snapshot_{len(snaps.split(',')) - 1:04d}.npz"
    ha, hb = file_hashes(a), file_hashes(b)
    result = {
        "case": args.case, "dx": cfg.dx, "t_end": cfg.t_end,
        "threads": env["NUMBA_NUM_THREADS"],
        "uninterrupted_s": round(wall_a, 1), "killed_after_s": round(killed_after, 1),
        "resumed_s": round(wall_resume, 1),
        "checkpoint_step": header["step"], "checkpoint_t": header["t"],
        "final_state_uninterrupted": state_hash(a / last),
        "final_state_resumed": state_hash(b / last),
        "files": {n: [ha.get(n), hb.get(n)] for n in sorted(set(ha) | set(hb))},
    }
    same = (result["final_state_uninterrupted"] == result["final_state_resumed"]
            and all(x == y for x, y in result["files"].values()))
    result["identical"] = same
    if args.json:
        print(json.dumps(result, indent=1))
    else:
        print(f"{args.case} dx={cfg.dx:g} t_end={cfg.t_end:g}: uninterrupted {wall_a:.1f} s; "
              f"killed after {killed_after:.1f} s at checkpoint step {header['step']}; resumed "
              f"in {wall_resume:.1f} s")
        print(f"  final state  {result['final_state_uninterrupted']}  uninterrupted")
        print(f"               {result['final_state_resumed']}  resumed")
        for n, (x, y) in result["files"].items():
            print(f"  {n:32s} {x[:16] if x else '-':16s} {y[:16] if y else '-':16s} "
                  f"{'same' if x == y else 'DIFFERENT'}")
        print("identical" if same else "NOT identical")
    if args.keep is None:
        shutil.rmtree(root)
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())

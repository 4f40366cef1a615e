"""Final-state hashes of ten short runs on both backends: the proof that a speed-only change
of the solver changes no number.

    python benchmarks/state_hashes.py --write before.json      # on the code before the change
    python benchmarks/state_hashes.py --check before.json      # on the code after it

Each run makes a fixed number of steps; its hash is the SHA-256 of the bytes of the final
positions, velocities, densities and time. The configurations select most registry entries
(kernels, wall models, closures, density diffusion, artificial viscosity, the gate, 3D).
Hashes are of one machine's floating point: compare them on the same machine, not in CI
(CI holds the results to 1e-9 through tests/harness/test_results_schema.py).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys

import numpy as np

from sphval.solver.execution import Execution
from sphval.solver.setup import resolve
from sphval.solver.simulation import simulate

STEPS = 60
RUNS = {
    "dry-bed-1 default": ("dry-bed-1", {"dx": 0.01}),
    "dry-bed-1 paper": ("dry-bed-1", {"dx": 0.01, "scheme": "paper"}),
    "dry-bed-1 adami gaussian monaghan": ("dry-bed-1", {"dx": 0.01, "wall_model": "adami",
                                                        "kernel": "gaussian",
                                                        "artificial_viscosity": "monaghan"}),
    "dry-bed-1 adami-free-slip dalrymple": ("dry-bed-1", {"dx": 0.01,
                                                          "wall_model": "adami-free-slip",
                                                          "k_closure": "dalrymple-rogers"}),
    "dry-bed-1 laminar": ("dry-bed-1", {"dx": 0.01, "turbulence": "none"}),
    "wet-bed": ("wet-bed", {"dx": 0.0045}),
    "lobovsky-2d": ("lobovsky-2d", {"dx": 0.01, "probe_rate": 100.0}),
    "hydrostatic-tank": ("hydrostatic-tank", {"dx": 0.01}),
    "column-3d": ("column-3d", {"dx": 0.05}),
    "hydrostatic-tank-3d adami": ("hydrostatic-tank-3d", {"dx": 0.025, "column_width": 0.1,
                                                          "tank_length": 0.2, "tank_width": 0.1,
                                                          "wall_model": "adami"}),
}


def state_hash(result) -> str:
    s = result.final_state
    h = hashlib.sha256()
    for a in (s.position, s.velocity, s.density, np.array([s.t])):
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()


def hashes(backends=("numpy", "numba"), threads=(1, 2)) -> dict[str, str]:
    out = {}
    configs = {name: resolve(case, dict(over, t_end=100.0, sample_interval=100.0,
                                        snapshot_times=()))
               for name, (case, over) in RUNS.items()}  # every one valid before any runs
    for name, cfg in configs.items():
        for backend in backends:
            for th in (threads if backend == "numba" else (1,)):
                r = simulate(cfg, max_steps=STEPS, execution=Execution(backend, th))
                out[f"{name} / {backend} / {th}"] = state_hash(r)
                print(f"{name} / {backend} / {th}: {out[f'{name} / {backend} / {th}'][:16]} "
                      f"({r.n_steps} steps, {r.status})", file=sys.stderr)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--write", metavar="JSON")
    g.add_argument("--check", metavar="JSON")
    args = ap.parse_args()
    now = hashes()
    if args.write:
        with open(args.write, "w") as f:
            json.dump(now, f, indent=1, sort_keys=True)
        return 0
    with open(args.check) as f:
        ref = json.load(f)
    bad = [k for k in ref if ref[k] != now.get(k)]
    for k in sorted(ref):
        print(f"{'same   ' if k not in bad else 'CHANGED'} {k}")
    print(f"{len(ref) - len(bad)}/{len(ref)} identical")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())

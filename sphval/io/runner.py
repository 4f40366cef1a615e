"""Run a configuration into a directory: config.json, meta.json, timeseries.csv, snapshots.

See ``docs/run-format.md`` for the layout. Files are written to temporary names and moved
into place, so a reader never sees a half-written file.
"""

from __future__ import annotations

import json
import platform
import subprocess
from pathlib import Path

import meshio
import numpy as np
import pandas as pd
import scipy

from .. import __version__
from .atomic import write_atomic, write_text_atomic
from ..solver.config import SimConfig
from ..solver.simulation import Progress, SimulationResult, simulate


def git_commit() -> str | None:
    """The commit of the sphval source tree, with '+dirty' if it has local changes."""
    here = Path(__file__).resolve().parents[1]  # the sphval package
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True,
                                text=True, timeout=5).stdout.strip()
        if not commit:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--", str(here)], cwd=here,
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return commit + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None


def environment() -> dict:
    """Code and machine versions recorded with every result."""
    return {
        "sphval_version": __version__,
        "git_commit": git_commit(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "pandas": pd.__version__,
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor() or None,
    }




def save_snapshot(directory: Path, index: int, state, pressure, kind, cfg: SimConfig) -> Path:
    """One particle snapshot as NPZ (positions, velocities, density, pressure, kind)."""
    directory.mkdir(parents=True, exist_ok=True)

    def write(tmp):
        with open(tmp, "wb") as fh:  # a file object: numpy would append .npz to a name
            np.savez_compressed(fh, t=state.t, step=state.step, position=state.position,
                                velocity=state.velocity, density=state.density,
                                pressure=pressure, kind=kind, dx=cfg.dx, dim=cfg.dim)

    return write_atomic(directory / f"snapshot_{index:04d}.npz", write)


def save_vtk_snapshot(directory: Path, index: int, state, pressure, kind) -> Path:
    """A 3D snapshot as VTK XML unstructured grid (``.vtu``, opens in ParaView): every
    particle a vertex cell, with velocity, speed, pressure, density and kind as point data.
    Written with meshio, which handles the binary encoding and the XML schema."""
    points = np.ascontiguousarray(state.position.T, dtype=float)
    n = points.shape[0]
    velocity = np.ascontiguousarray(state.velocity.T, dtype=float)
    mesh = meshio.Mesh(points, [("vertex", np.arange(n).reshape(-1, 1))], point_data={
        "velocity": velocity,
        "speed": np.sqrt((velocity**2).sum(axis=1)),
        "pressure": np.asarray(pressure, dtype=float),
        "density": np.asarray(state.density, dtype=float),
        "kind": np.asarray(kind, dtype=np.int32),
    })
    return write_atomic(directory / f"snapshot_{index:04d}.vtu",
                        lambda tmp: meshio.write(tmp, mesh, file_format="vtu"))


def write_pvd(directory: Path, times: dict[int, float]) -> Path:
    """``snapshots.pvd``: a ParaView collection of the .vtu snapshots with their times."""
    rows = "\n".join(f'    <DataSet timestep="{t:.9g}" file="snapshot_{i:04d}.vtu"/>'
                     for i, t in sorted(times.items()))
    text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
            f"  <Collection>\n{rows}\n  </Collection>\n</VTKFile>\n")
    path = directory / "snapshots.pvd"
    return write_text_atomic(path, text)


def result_meta(result: SimulationResult) -> dict:
    meta = environment()
    meta.update({
        "case": result.config.case,
        "n_fluid": result.n_fluid,
        "n_wall": result.n_wall,
        "n_steps": result.n_steps,
        "n_pair_builds": result.n_pair_builds,
        "t_reached_s": result.final_state.t,
        "wall_time_s": result.wall_time_s,
        "particle_steps_per_s": result.particle_steps_per_s,
        "dt_limit_counts": result.dt_limit_counts,
        "status": result.status,
        "reason": result.reason,
        "front_estimator": result.config.front_estimator,
        "max_escaped": int(max((r["escaped"] for r in result.rows), default=0)),
        "total_reflections": int(result.rows[-1]["reflections"]) if result.rows else 0,
    })
    return meta


def run_to_directory(cfg: SimConfig, out_dir, progress: bool | None = None,
                     label: str | None = None) -> dict:
    """Simulate ``cfg`` and write its run directory; returns meta.json's content.

    The configuration is written first (so a crashed run can be traced), the time series
    and meta.json last.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "config.json", cfg.to_json() + "\n")
    snaps = out / "snapshots"

    vtk_times: dict[int, float] = {}

    def on_snapshot(index, state, pressure, kind):
        save_snapshot(snaps, index, state, pressure, kind, cfg)
        if cfg.dim == 3:  # ParaView-ready copies of the 3D snapshots
            save_vtk_snapshot(snaps, index, state, pressure, kind)
            vtk_times[index] = float(state.t)

    prog = Progress(cfg.t_end, label or cfg.case, enabled=progress)
    result = simulate(cfg, on_snapshot=on_snapshot, progress=prog)
    if vtk_times:
        write_pvd(snaps, vtk_times)
    frame = pd.DataFrame(result.rows)
    write_atomic(out / "timeseries.csv", lambda tmp: frame.to_csv(tmp, index=False, float_format="%.9g"))
    meta = result_meta(result)
    write_text_atomic(out / "meta.json", json.dumps(meta, indent=2, sort_keys=True) + "\n")
    return meta

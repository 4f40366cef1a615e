"""Run a configuration into a directory: config.json, meta.json, timeseries.csv, snapshots.

See ``docs/run-format.md`` for the layout. The directory is built in a hidden sibling and
renamed into place when complete (:func:`sphval.io.atomic.replace_dir`), so a reader never
sees a half-written run, and an earlier run is never mixed with a new one; an earlier run
given to ``replace`` is swapped out only for a new run that completed.
"""

from __future__ import annotations

import json
import platform
import subprocess
import warnings
from contextlib import contextmanager
from pathlib import Path

import meshio
import numpy as np
import pandas as pd
import scipy

from .. import __version__
from . import rundir
from .atomic import replace_dir, write_atomic, write_text_atomic
from ..solver.config import SimConfig
from ..solver.execution import Execution
from ..solver.simulation import Progress, SimulationResult, simulate
from .resume import RunCheckpoint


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


def vtk_points(vectors: np.ndarray) -> np.ndarray:
    """(dim, N) positions or velocities as the (N, 3) rows VTK stores. A 2D run's (x, z)
    become (x, 0, z): the tank's vertical plane is the x-z plane in ParaView too."""
    v = np.asarray(vectors, dtype=float)
    if v.shape[0] == 2:
        v = np.stack([v[0], np.zeros_like(v[0]), v[1]])
    return np.ascontiguousarray(v.T)


def save_vtk_snapshot(directory: Path, index: int, state, pressure, kind) -> Path:
    """A snapshot as VTK XML unstructured grid (``.vtu``, opens in ParaView): every
    particle a vertex cell, with velocity, speed, pressure, density and kind as point data.
    2D runs lie in the x-z plane (:func:`vtk_points`). Written with meshio, which handles
    the binary encoding and the XML schema."""
    points = vtk_points(state.position)
    n = points.shape[0]
    velocity = vtk_points(state.velocity)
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
        "cpu_time_s": result.cpu_time_s,  # process CPU time of the time loop, all threads
        "particle_steps_per_s": result.particle_steps_per_s,
        "dt_limit_counts": result.dt_limit_counts,
        "status": result.status,
        "reason": result.reason,
        "front_estimator": result.config.front_estimator,
        "max_escaped": int(max((r["escaped"] for r in result.rows), default=0)),
        # how it ran, not what it computed (not in config.json, not in the cache key)
        "execution": result.execution,
        "total_reflections": int(result.rows[-1]["reflections"]) if result.rows else 0,
        # the physical sanity gate: bounds, reasons, measured margins (sphval.solver.sanity)
        "sanity": result.sanity,
    })
    return meta


@contextmanager
def collect_warnings():
    """Record the RuntimeWarnings (NumPy/SciPy overflow, invalid value...) raised inside
    the block instead of printing them; yields a list that holds, at the end, one
    ``"message (module)"`` line per distinct warning with its count."""
    seen: dict[str, int] = {}
    out: list[str] = []

    def count(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, RuntimeWarning):
            text = f"{message} ({Path(str(filename)).parent.name or '?'})"
            seen[text] = seen.get(text, 0) + 1
        else:  # other warnings are shown as usual
            previous(message, category, filename, lineno, file, line)

    with warnings.catch_warnings():
        previous = warnings.showwarning
        warnings.simplefilter("always", RuntimeWarning)
        warnings.showwarning = count  # counted, not stored: a blow-up may warn every step
        try:
            yield out
        finally:
            out.extend(f"{t} x{n}" if n > 1 else t for t, n in seen.items())


def warnings_note(lines: list[str], limit: int = 3) -> str:
    """One short clause naming the captured warnings."""
    shown = "; ".join(lines[:limit]) + (f"; +{len(lines) - limit} more" if len(lines) > limit else "")
    return f"numerical warnings: {shown}"


# every entry a run directory may hold: --replace replaces only a folder made of these
RUN_ENTRIES = frozenset({rundir.CONFIG, rundir.META, rundir.TIMESERIES, rundir.PROBES,
                         rundir.METRICS, rundir.SNAPSHOTS, rundir.ERROR, rundir.COMPARE_ERROR,
                         rundir.RUN_INFO, rundir.MARKER})


def is_run_dir(path) -> bool:
    """True if ``path`` is a folder holding a sphval run (config.json) and nothing else."""
    p = Path(path)
    try:
        names = {q.name for q in p.iterdir()}
    except OSError:
        return False
    return "config.json" in names and names <= RUN_ENTRIES


class ReplaceFailedError(Exception):
    """A rerun with ``replace`` did not complete (a blow-up, the sanity gate, the density
    limit): the earlier run was kept byte for byte and the new one was not kept. ``meta``
    is the failed run's meta.json content, ``out`` the folder that still holds the earlier
    run."""

    def __init__(self, out: Path, meta: dict):
        self.out = Path(out)
        self.meta = meta
        reason = meta.get("reason") or f"status {meta.get('status')!r}"
        super().__init__(f"the new run failed ({reason}); the earlier run in {str(out)!r} is "
                         "kept unchanged and the failed run was not kept (run it into a new "
                         "--out to see its files)")


def run_to_directory(cfg: SimConfig, out_dir, progress: bool | None = None,
                     label: str | None = None, replace: bool = False,
                     execution: Execution | None = None,
                     checkpoint: RunCheckpoint | None = None) -> dict:
    """Simulate ``cfg`` and write its run directory; returns meta.json's content.

    The directory is built in a hidden sibling and renamed to ``out_dir`` only when every
    file is written: a crash or Ctrl-C leaves no run behind, never a mixture. ``out_dir``
    must not exist or be empty; with ``replace`` it may hold an earlier run
    (:func:`is_run_dir`), which is swapped out only when the new one has *completed*: a new
    run that fails (status ``failed``: a blow-up, the sanity gate, the density-error limit)
    raises :class:`ReplaceFailedError` and leaves the earlier run byte for byte, and the
    failed run is removed with its temporary folder. Into a new or empty folder a failed
    run is written as such (status ``failed``). RuntimeWarnings of the solver are recorded
    in meta.json (``warnings``) and named in a failed run's reason, never printed.
    ``checkpoint``: the run's checkpoint folder (:mod:`sphval.io.resume`): checkpoints at
    intervals, and the state a resumed run continues from; removed once the run is done.
    """
    out = Path(out_dir)
    replacing = replace and out.is_dir() and any(out.iterdir())

    def build(tmp: Path) -> dict:
        write_text_atomic(tmp / "config.json", cfg.to_json() + "\n")
        snaps = tmp / "snapshots"
        vtk_times: dict[int, float] = {}
        checkpoints = checkpoint.start(tmp, vtk_times) if checkpoint is not None else None

        def on_snapshot(index, state, pressure, kind):
            save_snapshot(snaps, index, state, pressure, kind, cfg)
            save_vtk_snapshot(snaps, index, state, pressure, kind)  # ParaView-ready copy
            vtk_times[index] = float(state.t)

        prog = Progress(cfg.t_end, label or cfg.case, enabled=progress)
        with collect_warnings() as caught:
            result = simulate(cfg, on_snapshot=on_snapshot, progress=prog,
                              execution=execution, checkpoints=checkpoints)
        if vtk_times:
            write_pvd(snaps, vtk_times)
        if result.probes is not None and result.probes.active:  # probes.csv: docs/run-format.md
            probe_frame = pd.DataFrame(result.probes.table(), columns=result.probes.columns)
            write_atomic(tmp / rundir.PROBES,
                         lambda t: probe_frame.to_csv(t, index=False, float_format="%.9g"))
        frame = pd.DataFrame(result.rows)
        write_atomic(tmp / "timeseries.csv",
                     lambda t: frame.to_csv(t, index=False, float_format="%.9g"))
        meta = result_meta(result)
        meta["warnings"] = caught
        if caught and meta["status"] != "completed":
            meta["reason"] = f"{meta['reason'] or meta['status']} ({warnings_note(caught)})"
        if replacing and meta["status"] != "completed":
            raise ReplaceFailedError(out, meta)  # replace_dir removes tmp, keeps the old run
        write_text_atomic(tmp / "meta.json", json.dumps(meta, indent=2, sort_keys=True) + "\n")
        return meta

    try:
        meta = replace_dir(out, build, root=out.parent, replace_ok=is_run_dir if replace else None)
    except ReplaceFailedError:
        if checkpoint is not None:
            checkpoint.finish()  # the run ended (failed): its checkpoint is spent
        raise
    if checkpoint is not None:
        checkpoint.finish()  # the run is in place: its checkpoint is spent
    return meta

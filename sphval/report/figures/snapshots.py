"""2D particle snapshots with the shallow-water depth profile, and their animation."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np
from matplotlib import animation
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure as MplFigure

from ...validation.analytical import ritter_profile, stoker_profile
from ..data import Run
from .common import RC, FigureWriter
from .snapshots_3d import MAX_POINTS_3D, snapshot_views_3d

__all__ = ["GIF_MAX_FRAMES", "load_snapshot", "pick_evenly", "snapshot_figure", "snapshot_gif"]


def load_snapshot(path: Path):
    with np.load(path) as z:
        snap = {k: z[k] for k in ("t", "position", "velocity", "kind", "dim")}
        if "dx" in z.files:
            snap["dx"] = z["dx"]
        return snap


def pick_evenly(items: list, n: int) -> list:
    if len(items) <= n:
        return list(items)
    idx = np.unique(np.round(np.linspace(0, len(items) - 1, n)).astype(int))
    return [items[i] for i in idx]


def depth_profile(run: Run, x, t):
    if run.h1 > 0:
        h, _ = stoker_profile(x, t, run.H0, run.h1, run.a, run.g)
        return h, "Stoker"
    h, _ = ritter_profile(x, t, run.H0, run.a, run.g)
    return h, "Ritter"


def draw_snapshot(ax, snap, run: Run, vmax: float, size: float):
    pos, vel, kind = snap["position"], snap["velocity"], snap["kind"]
    x, z = pos[0], pos[-1]
    wall = kind != 0
    ax.scatter(x[wall], z[wall], s=size, c="0.6", marker="s", linewidths=0, rasterized=True)
    fl = ~wall
    speed = np.sqrt(np.sum(vel[:, fl] ** 2, axis=0))
    sc = ax.scatter(x[fl], z[fl], s=size, c=speed, vmin=0.0, vmax=vmax, cmap="viridis",
                    linewidths=0, rasterized=True)
    tank = float(run.config.get("tank_length", np.nanmax(x)))
    xx = np.linspace(0.0, tank, 400)
    h, model = depth_profile(run, xx, float(snap["t"]))
    ax.plot(xx, h, color="#D55E00", lw=1.3, ls="--", label=f"{model} depth")
    ax.set_aspect("equal")
    ax.set_title(f"t = {float(snap['t']):.3g} s")
    return sc


def fluid_speed_max(snaps) -> float:
    """The largest fluid speed over ``snaps`` (the shared colour scale), 1 when all rest."""
    return max(float(np.sqrt(np.sum(s["velocity"][:, s["kind"] == 0] ** 2, axis=0)).max(initial=0))
               for s in snaps) or 1.0


def snapshot_figure(fw: FigureWriter, stem: str, run: Run, max_panels: int = 4,
                    max_points: int = MAX_POINTS_3D):
    """Particle snapshots of ``run``: 2D, one x-z panel per time with the shallow-water
    depth; 3D, a side (x-z) and a top (x-y) view per time (see :func:`snapshot_views_3d`)."""
    paths = pick_evenly(run.snapshot_paths(), max_panels)
    if not paths:
        return None
    snaps = [load_snapshot(p) for p in paths]
    if int(snaps[0]["dim"]) == 3:
        return snapshot_views_3d(fw, stem, run, snaps, max_points)
    if int(snaps[0]["dim"]) != 2:
        fw.notes.append(f"{run.label}: snapshots have dim = {int(snaps[0]['dim'])}; not drawn")
        return None
    vmax = fluid_speed_max(snaps)
    n = int((snaps[0]["kind"] == 0).sum())
    size = float(np.clip(4000.0 / max(n, 1), 0.3, 12.0))
    tank = float(run.config.get("tank_length", 1.0))
    top = float(run.config.get("tank_height", run.H0))
    w = 8.0
    nrows = len(snaps)
    fig, axes = fw.new(nrows, 1, width=w, height=nrows * ((w - 1.6) * top / tank + 0.55) + 0.5,
                       sharex=True, sharey=True)
    sc = None
    for ax, snap in zip(axes.flat, snaps):
        sc = draw_snapshot(ax, snap, run, vmax, size)
    axes.flat[0].legend(loc="upper right")
    for ax in axes[-1, :]:
        ax.set_xlabel("x [m]")
    for ax in axes[:, 0]:
        ax.set_ylabel("z [m]")
    fig.colorbar(sc, ax=axes, label="speed |u| [m/s]", shrink=0.9)
    model = "Stoker" if run.h1 > 0 else "Ritter"
    return fw.save(fig, stem, f"{run.case}, {run.label}: fluid particles coloured by speed, "
                   f"walls grey; dashed: {model} depth profile at the same time (gate at "
                   f"x = a = {run.a:g} m).")


GIF_MAX_FRAMES = 20  # an animation shows at most this many of a run's snapshots


def snapshot_gif(fw: FigureWriter, stem: str, run: Run,
                 max_frames: int = GIF_MAX_FRAMES) -> str | None:
    if not animation.PillowWriter.isAvailable():
        fw.notes.append(f"{run.label}: Pillow not installed, animation skipped")
        return None
    paths = pick_evenly(run.snapshot_paths(), max_frames)
    if len(paths) < 2:
        return None
    snaps = [load_snapshot(p) for p in paths]
    if int(snaps[0]["dim"]) != 2:
        return None
    vmax = fluid_speed_max(snaps)
    n = int((snaps[0]["kind"] == 0).sum())
    size = float(np.clip(1500.0 / max(n, 1), 0.2, 6.0))
    tank = float(run.config.get("tank_length", 1.0))
    top = float(run.config.get("tank_height", run.H0))
    with matplotlib.rc_context(RC):
        fig = MplFigure(figsize=(5.0, max(1.6, 5.0 * top / tank + 0.8)))
        FigureCanvasAgg(fig)  # the animation draws its first frame on the figure's own canvas
        ax = fig.subplots()
        first = snaps[0]
        wall = first["kind"] != 0
        draw_snapshot(ax, first, run, vmax, size)
        ax.set_xlabel("x [m]")
        fluid_sc = ax.collections[-1]
        wall_sc = ax.collections[0]
        line = ax.lines[-1]
        xx = line.get_xdata()

        def frame(i):
            s = snaps[i]
            fl = s["kind"] == 0
            pos = s["position"]
            wall_sc.set_offsets(np.column_stack([pos[0][~fl], pos[-1][~fl]]))
            fluid_sc.set_offsets(np.column_stack([pos[0][fl], pos[-1][fl]]))
            fluid_sc.set_array(np.sqrt(np.sum(s["velocity"][:, fl] ** 2, axis=0)))
            line.set_ydata(depth_profile(run, xx, float(s["t"]))[0])
            ax.set_title(f"t = {float(s['t']):.3g} s")
            return [wall_sc, fluid_sc, line]

        del wall
        anim = animation.FuncAnimation(fig, frame, frames=len(snaps), blit=False)
        path = fw.dir / f"{stem}.gif"
        anim.save(path, writer=animation.PillowWriter(fps=2), dpi=80)
    return path.relative_to(fw.report_dir).as_posix()

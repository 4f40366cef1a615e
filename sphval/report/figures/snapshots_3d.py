"""3D particle snapshots: side (x-z) and top (x-y) views in the layout of the paper's
Figs. 8 and 9, the column grey, the tank outlined."""

from __future__ import annotations

import numpy as np
from matplotlib.patches import Rectangle

from ..data import Run
from .common import Figure, FigureWriter

__all__ = ["MAX_POINTS_3D", "obstacle_box", "snapshot_views_3d"]

MAX_POINTS_3D = 30000  # fluid particles drawn per 3D panel at most (a fixed random subset)
SUBSAMPLE_SEED = 20040101  # seed of that subset: the same particles on every rebuild
COLUMN_GREY = "0.55"


def _speed(snap) -> np.ndarray:
    fl = snap["kind"] == 0
    return np.sqrt(np.sum(snap["velocity"][:, fl] ** 2, axis=0))


def obstacle_box(run: Run, snap=None) -> tuple[float, float, float, float, float] | None:
    """The column as (x0, x1, y0, y1, height) [m]: from the config's ``obstacle_*`` keys
    (height = ``tank_height``), else from the extent of the snapshot's kind == 2 particles
    (widened by dx/2); None without a column."""
    c = run.config
    keys = ("obstacle_x0", "obstacle_x1", "obstacle_y0", "obstacle_y1")
    try:
        x0, x1, y0, y1 = (float(c[k]) for k in keys)
        if x1 > x0 and y1 > y0:
            top = c.get("tank_height")
            if top is None and snap is not None and (snap["kind"] == 2).any():
                top = float(snap["position"][2, snap["kind"] == 2].max())
            if top is not None:
                return x0, x1, y0, y1, float(top)
    except (KeyError, TypeError, ValueError):
        pass
    if snap is None or not (snap["kind"] == 2).any():
        return None
    pos = snap["position"][:, snap["kind"] == 2]
    half = 0.5 * float(snap.get("dx", run.dx or 0.0) or 0.0)
    lo, hi = pos.min(axis=1) - half, pos.max(axis=1) + half
    top = float(c.get("tank_height", hi[2]))
    return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]), top


def _subsample(n: int, max_points: int) -> np.ndarray:
    """Indices of at most ``max_points`` of ``n`` items: all, or a fixed random subset."""
    if n <= max_points:
        return np.arange(n)
    rng = np.random.default_rng(SUBSAMPLE_SEED)
    return np.sort(rng.choice(n, size=max_points, replace=False))


def _tank_extent(run: Run, snaps) -> tuple[float, float, float]:
    """(length, width, height) of the tank [m], from the config or the particles."""
    c = run.config
    fl = [s["position"][:, s["kind"] == 0] for s in snaps]
    hi = np.max([f.max(axis=1) for f in fl if f.size], axis=0) if any(f.size for f in fl) \
        else np.ones(3)
    return (float(c.get("tank_length", hi[0])), float(c.get("tank_width", hi[1])),
            float(c.get("tank_height", hi[2])))


def _draw_view(ax, snap, idx, box, tank, view: str, vmax: float, size: float):
    """One 3D view of the fluid particles ``idx``: ``view='side'`` projects on x-z with the
    nearer (smaller y) particles on top and the column hiding what is behind it;
    ``view='top'`` projects on x-y with the higher particles on top."""
    L, W, Ht = tank
    fl = snap["kind"] == 0
    pos = snap["position"][:, fl][:, idx]
    speed = _speed(snap)[idx]
    if view == "side":
        order = np.argsort(-pos[1], kind="stable")  # far (large y) first
        h, v, depth = pos[0][order], pos[2][order], pos[1][order]
        speed = speed[order]
        behind = np.zeros(h.size, bool) if box is None else depth > box[3]
        ax.plot([0, 0, L, L], [Ht, 0, 0, Ht], color="black", lw=1.0, zorder=4)
        if box is not None:
            ax.add_patch(Rectangle((box[0], 0.0), box[1] - box[0], box[4], facecolor=COLUMN_GREY,
                                   edgecolor="0.25", lw=0.8, zorder=2))
        for sel, z in ((behind, 1), (~behind, 3)):  # behind the column, then the rest
            sc = ax.scatter(h[sel], v[sel], s=size, c=speed[sel], vmin=0.0, vmax=vmax,
                            cmap="viridis", linewidths=0, rasterized=True, zorder=z)
        ax.set_ylim(-0.02 * Ht, 1.02 * Ht)
        ax.set_ylabel("z [m]")
    else:
        order = np.argsort(pos[2], kind="stable")  # low first: the free surface on top
        h, v, speed = pos[0][order], pos[1][order], speed[order]
        ax.add_patch(Rectangle((0.0, 0.0), L, W, facecolor="none", edgecolor="black", lw=1.0,
                               zorder=4))
        sc = ax.scatter(h, v, s=size, c=speed, vmin=0.0, vmax=vmax, cmap="viridis",
                        linewidths=0, rasterized=True, zorder=1)
        if box is not None:
            ax.add_patch(Rectangle((box[0], box[2]), box[1] - box[0], box[3] - box[2],
                                   facecolor=COLUMN_GREY, edgecolor="0.25", lw=0.8, zorder=3))
        ax.set_ylim(-0.02 * W, 1.02 * W)
        ax.set_ylabel("y [m]")
    ax.set_xlim(-0.02 * L, 1.02 * L)
    ax.set_aspect("equal")
    ax.grid(False)
    return sc


def snapshot_views_3d(fw: FigureWriter, stem: str, run: Run, snaps: list,
                      max_points: int = MAX_POINTS_3D) -> Figure | None:
    """Side (x-z) and top (x-y) views of a 3D run's fluid particles, one row per snapshot,
    coloured by speed with one shared colour bar; column grey, tank outline black (the
    layout of the paper's Figs. 8 and 9).  At most ``max_points`` particles per panel."""
    snaps = [s for s in snaps if (s["kind"] == 0).any()]
    if not snaps:
        return None
    box = obstacle_box(run, snaps[0])
    tank = _tank_extent(run, snaps)
    L, W, Ht = tank
    vmax = max(float(_speed(s).max(initial=0.0)) for s in snaps) or 1.0
    n_fluid = int((snaps[0]["kind"] == 0).sum())
    nrows = len(snaps)
    width = 10.0
    panel_w = (width - 2.2) / 2.0  # inches per panel, less labels and the colour bar
    panel_h = panel_w * max(Ht, W) / L
    fig, axes = fw.new(nrows, 2, width=width, height=nrows * (panel_h + 0.38) + 0.55,
                       sharex=True)
    pts_per_m = panel_w * 72.0 / (1.04 * L)
    dx = float(snaps[0].get("dx", run.dx or 0.02) or 0.02)
    sc = None
    subsampled = False
    for row, snap in zip(axes, snaps):
        nf = int((snap["kind"] == 0).sum())
        idx = _subsample(nf, max_points)
        subsampled |= idx.size < nf
        # marker ~0.9 of the drawn particles' spacing (which grows as (N/n)^(1/3))
        spacing = dx * (nf / max(idx.size, 1)) ** (1.0 / 3.0)
        size = float(np.clip((0.9 * spacing * pts_per_m) ** 2, 0.2, 40.0))
        t = float(snap["t"])
        for ax, view, name in zip(row, ("side", "top"), ("side view, x–z", "top view, x–y")):
            sc = _draw_view(ax, snap, idx, box, tank, view, vmax, size)
            ax.set_title(f"t = {t:.3g} s: {name}")
    for ax in axes[-1, :]:
        ax.set_xlabel("x [m]")
    fig.colorbar(sc, ax=axes, label="speed |u| [m/s]", shrink=min(0.9, 1.5 / nrows + 0.3),
                 aspect=25)
    times = ", ".join(format(float(s["t"]), ".3g") for s in snaps)
    col = ("" if box is None else
           f"the column (x = {box[0]:.3g}–{box[1]:.3g} m, y = {box[2]:.3g}–{box[3]:.3g} m) "
           "filled grey, ")
    sub = (f" Each panel draws a fixed random subset of {max_points:,} of the "
           f"{n_fluid:,} fluid particles (same seed on every build)." if subsampled else
           f" All {n_fluid:,} fluid particles are drawn.")
    who = run.case if run.label == run.case else f"{run.case}, {run.label}"
    return fw.save(fig, stem, f"{who}: 3D snapshots at t = {times} s (the "
                   f"run's snapshot times, at most {nrows} picked evenly). Left: side view "
                   "(x–z, seen from y < 0; nearer particles drawn on top, the column hides "
                   "the water behind it); right: top view (x–y, higher particles on top). "
                   f"Fluid particles coloured by speed |u| [m/s], one colour scale; {col}"
                   f"tank outline black (L = {L:.3g} m, W = {W:.3g} m), tank walls not drawn; "
                   f"equal aspect.{sub}")

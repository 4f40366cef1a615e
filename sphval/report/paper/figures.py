"""The paper report's figures, drawn from compact runs (water frames and time series).

Each function draws one figure of the page and writes it as a PNG through ``save``. The
panels show the water as the frames hold it (:mod:`sphval.io.frames`): wet cells of
the run's Δx, coloured by the mean particle speed, with the shallow-water solution's depth
drawn over the 2D panels where one exists.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from ...io.compact import CompactRun
from ...io.frames import Frame
from ...validation import analytical
from ...validation.reference import PRIMARY_FRONT_REFERENCE, load_reference

__all__ = ["save_figure", "front_dry_bed_1", "snapshots_2d", "fronts_2d", "views_3d",
           "force_3d", "section_front"]

G = 9.81
SCHEME_STYLE = {"paper": dict(color="#1f4e9c", ls="-"), "default": dict(color="#c0392b", ls="--")}


def save_figure(fig, path: Path) -> str:
    """Write ``fig`` as a PNG without a timestamp in its metadata; returns the file name."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight", metadata={"Software": None})
    return path.name


def _subplots(nrows: int = 1, ncols: int = 1, **kw):
    """A figure and its axes without pyplot: no GUI backend is selected and the caller's
    matplotlib state is left alone (as every figure of the reports)."""
    figsize = kw.pop("figsize", None)
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(nrows, ncols, **kw)


def _style(label: str) -> dict:
    for k, v in SCHEME_STYLE.items():
        if label.startswith(k):
            return v
    return dict(color="#333333", ls=":")


def front_dry_bed_1(runs: Sequence[tuple[str, CompactRun, float | None]], path: Path) -> str:
    """Fig. 4: X = x/d1 against T = t sqrt(2g/d1), unshifted and after each run's best
    single time shift, with Martin & Moyce's Table 2 (n^2 = 2)."""
    ref = load_reference(PRIMARY_FRONT_REFERENCE)
    fig, axes = _subplots(1, 2, figsize=(10, 3.8), sharey=True)
    for ax, shifted in zip(axes, (False, True), strict=True):
        ax.plot(ref.x, ref.y, "ko", ms=4, mfc="none", label="Martin & Moyce (1952), Table 2")
        for label, run, shift in runs:
            d1 = float(run.config["column_width"])
            t = run.timeseries["t_s"].to_numpy()
            T = t * math.sqrt(2.0 * G / d1)
            if shifted:
                if shift is None:
                    continue
                T = T + shift
            X = run.timeseries["x_front_m"].to_numpy() / d1
            ax.plot(T, X, lw=1.4, label=label + (f" (+{shift:.2f})" if shifted and shift else ""),
                    **_style(label))
        ax.set_xlabel("T = t √(2g/d1)")
        ax.set_title("shifted by the best single time shift" if shifted else "as run")
        ax.set_xlim(0, 3.5)
        ax.set_ylim(1, 4.2)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    axes[0].set_ylabel("X = x / d1")
    return save_figure(fig, path)


def _draw_frame_2d(ax, frame: Frame, vmax: float, x_max: float, z_max: float):
    wet = frame.wet
    speed = frame.speed if frame.speed is not None else wet.astype(float)
    img = np.where(wet, speed, np.nan).T
    extent = (0.0, wet.shape[0] * frame.cell, 0.0, wet.shape[1] * frame.cell)
    im = ax.imshow(img, origin="lower", extent=extent, cmap="viridis", vmin=0.0, vmax=vmax,
                   interpolation="nearest", aspect="equal")
    ax.set_xlim(0, x_max)
    ax.set_ylim(0, z_max)
    return im


def snapshots_2d(rows: Sequence[tuple[str, CompactRun]], times: Sequence[float], path: Path,
                 z_max: float) -> str:
    """Figs. 5 and 6: one row per panel time (as the paper stacks its snapshots), one column
    per run, water coloured by speed, the shallow-water depth (Ritter on a dry bed, Stoker on
    a wet one) dotted over it."""
    ncol = len(rows)
    L = max(float(run.config["tank_length"]) for _, run in rows)
    width = 5.2
    panel_h = max(0.9, width * z_max / L * 1.15)
    fig, axes = _subplots(len(times), ncol, figsize=(width * ncol + 1.0,
                                                        panel_h * len(times) + 0.8),
                             squeeze=False, sharex=True, sharey=True)
    vmax = max(2.0 * math.sqrt(G * float(run.config["column_height"])) for _, run in rows)
    im = None
    for j, (label, run) in enumerate(rows):
        cfg = run.config
        d1 = float(cfg["column_width"])
        h0, h1 = float(cfg["column_height"]), float(cfg["downstream_depth"])
        x = np.linspace(0.0, float(cfg["tank_length"]), 600)
        for i, t in enumerate(times):
            ax = axes[i][j]
            frame = run.frame_at(t)
            if frame is None:
                ax.text(0.5, 0.5, f"no frame at {t:g} s", transform=ax.transAxes, ha="center")
                ax.set_xlim(0, L)
                ax.set_ylim(0, z_max)
            else:
                im = _draw_frame_2d(ax, frame, vmax, L, z_max)
            if t > 0:
                prof = (analytical.stoker_profile(x, t, h0, h1, d1) if h1 > 0
                        else analytical.ritter_profile(x, t, h0, d1))[0]
                ax.plot(x, prof, "k:", lw=0.9)
            ax.tick_params(labelsize=7)
            if i == 0:
                ax.set_title(label, fontsize=9)
            if j == 0:
                ax.set_ylabel(f"t = {t:g} s", fontsize=8)
    axes[-1][0].set_xlabel("x [m]")
    if im is not None:
        fig.colorbar(im, ax=axes, shrink=0.6, label="speed [m/s]")
    return save_figure(fig, path)


def fronts_2d(runs: Sequence[tuple[str, CompactRun]], path: Path) -> str:
    """The front x(t) of each run against Ritter's (dry) or Stoker's (wet) front, while the
    exact front is inside the tank."""
    fig, ax = _subplots(figsize=(6, 3.6))
    exact_drawn = False
    for label, run in runs:
        cfg = run.config
        t = run.timeseries["t_s"].to_numpy()
        ax.plot(t, run.timeseries["x_front_m"].to_numpy(), lw=1.3, label=label, **_style(label))
        if not exact_drawn:
            h1 = float(cfg["downstream_depth"])
            xe = analytical.exact_front_position(t, float(cfg["column_height"]), h1,
                                                 float(cfg["column_width"]),
                                                 float(cfg["tank_length"]))
            ax.plot(t, xe, "k:", lw=1.2, label="Stoker (bore)" if h1 > 0 else "Ritter")
            exact_drawn = True
    ax.set_xlabel("t [s]")
    ax.set_ylabel("front x [m] from the back wall")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def views_3d(rows: Sequence[tuple[str, CompactRun]], times: Sequence[float], path: Path,
             obstacle: tuple[float, float, float, float]) -> str:
    """Figs. 8-9: side view (water anywhere across the width, x-z) and top view (the water's
    top height, x-y) per run at the panel times; the column drawn in outline."""
    ncol = len(times)
    fig, axes = _subplots(2 * len(rows), ncol, figsize=(2.9 * ncol, 2.0 * 2 * len(rows) + 0.5),
                             squeeze=False)
    x0, x1, y0, y1 = obstacle
    for i, (label, run) in enumerate(rows):
        for j, t in enumerate(times):
            side, top = axes[2 * i][j], axes[2 * i + 1][j]
            frame = run.frame_at(t)
            if frame is None:
                side.text(0.5, 0.5, f"no frame at {t:g} s", transform=side.transAxes, ha="center")
                continue
            c = frame.cell
            nx, ny, nz = frame.wet.shape
            side.imshow(frame.wet.any(axis=1).T, origin="lower", cmap="Blues", vmin=0, vmax=1.3,
                        extent=(0, nx * c, 0, nz * c), interpolation="nearest")
            side.add_patch(Rectangle((x0, 0), x1 - x0, float(run.config["obstacle_height"]),
                                         fill=False, ec="k", lw=0.8))
            hm = frame.height_map()
            top.imshow(np.where(hm > 0, hm, np.nan).T, origin="lower", cmap="viridis", vmin=0,
                       vmax=float(run.config["column_height"]), extent=(0, nx * c, 0, ny * c),
                       interpolation="nearest")
            top.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=True, fc="#888888",
                                        ec="k", lw=0.8))
            for ax in (side, top):
                ax.set_xticks([0, 0.4, 0.8, 1.2, 1.6])
                ax.tick_params(labelsize=7)
            if i == 0:
                side.set_title(f"t = {t:g} s", fontsize=9)
            if j == 0:
                side.set_ylabel(f"{label}\nside: z [m]", fontsize=8)
                top.set_ylabel("top: y [m]", fontsize=8)
    return save_figure(fig, path)


def force_3d(runs: Sequence[tuple[str, CompactRun]], path: Path) -> str:
    """The streamwise force of the water on the column, F_x(t)."""
    fig, ax = _subplots(figsize=(6, 3.4))
    for label, run in runs:
        ts = run.timeseries
        if "obstacle_force_x_N" in ts:
            ax.plot(ts["t_s"], ts["obstacle_force_x_N"], lw=1.2, label=label, **_style(label))
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("F_x on the column [N]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def section_front(pairs: Sequence[tuple[str, np.ndarray, np.ndarray, CompactRun]], path: Path,
                  x_column: float) -> str:
    """The 3D run's centre-line front (at its frames) against its 2D section's front."""
    fig, ax = _subplots(figsize=(6, 3.4))
    for label, t3, x3, run2d in pairs:
        st = _style(label)
        ax.plot(t3, x3, "o", ms=4, color=st["color"], label=f"{label}: 3D centre line")
        ts = run2d.timeseries
        ax.plot(ts["t_s"], ts["x_front_m"], lw=1.2, label=f"{label}: 2D section", **st)
    ax.axhline(x_column, color="k", lw=0.7, ls=":")
    ax.text(0.005, x_column, " column face", va="bottom", fontsize=8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("front x [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, path)



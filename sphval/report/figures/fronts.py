"""Surge-front curves Z(T) (against Martin & Moyce or the shallow-water fronts) and the
residual column height H(τ) against Martin & Moyce's Table 6."""

from __future__ import annotations

import numpy as np

from ...validation.analytical import ritter_front_position, stoker_front_position
from ...validation.nondim import front_position, martin_moyce_time_to_seconds
from ...validation.reference import HEIGHT_REFERENCE, PRIMARY_FRONT_REFERENCE, load_reference
from ..data import Run
from .common import (
    Figure,
    FigureWriter,
    colour_index,
    finish_panel_grid,
    grid_shape,
    group_runs,
    run_legend,
    style,
    title_lines,
    wrap_title,
)

__all__ = ["front_panels", "height_panels"]

LONG_REFERENCE = "martin-moyce-fig3-long"
T_LABEL = "T = n t√(g/a) = t√(2g/a) for n² = 2 (dimensionless)"
Z_LABEL = "Z = x_front/a (dimensionless)"
TAU_LABEL = "τ = t√(g/a) (dimensionless)"
H_LABEL = "H = η/H₀ (dimensionless)"


def _ritter_Z(T, run: Run):
    """Ritter front Z(T) for the run's geometry (= 1 + 2T)."""
    t = martin_moyce_time_to_seconds(T, run.a, run.n2, run.g)
    return front_position(ritter_front_position(t, run.H0, run.a, run.g), run.a)


def _exact_Z(T, run: Run):
    """Ritter (dry) or Stoker (wet) front Z(T), NaN once the exact front leaves the tank."""
    t = martin_moyce_time_to_seconds(T, run.a, run.n2, run.g)
    if run.h1 > 0:
        x = stoker_front_position(t, run.H0, run.h1, run.a, run.g)
    else:
        x = ritter_front_position(t, run.H0, run.a, run.g)
    x = np.asarray(x, dtype=float)
    tank = run.config.get("tank_length")
    if tank is not None:
        x = np.where(x <= float(tank), x, np.nan)
    return front_position(x, run.a)


def front_panels(fw: FigureWriter, stem: str, runs: list[Run], panel_axes: list[str],
                 colour_axes: list[str], mode: str, caption: str, title: str | None = None,
                 size: tuple[float, float] | None = None) -> Figure | None:
    """Front curves Z(T), one panel per combination of ``panel_axes``.

    ``mode='experiment'``: Martin & Moyce Table 2 and Fig. 3 plus Ritter Z = 1 + 2T;
    ``mode='analytical'``: the run's Ritter or Stoker front (within the tank).
    ``title`` replaces the panel title of a single panel; ``size`` (inches) the figure size.
    """
    curves = {r.key: r.front_xz() for r in runs}
    runs = [r for r in runs if curves[r.key] is not None]
    if not runs:
        return None
    groups = group_runs(runs, panel_axes)
    if title is not None and len(groups) == 1:
        groups = [(title, groups[0][1])]
    nrows, ncols = grid_shape(len(groups))
    extra = 0.18 * (title_lines(groups) - 1)
    width, height = size or (min(4.2 * ncols, 12.0), (3.4 + extra) * nrows + 0.4)
    fig, axes = fw.new(nrows, ncols, width=width, height=height, sharex=True, sharey=True)
    cidx = colour_index(runs, colour_axes)
    t_max = max(float(np.nanmax(curves[r.key][0])) for r in runs)
    cites: list[str] = []
    if mode == "experiment":
        tab2, long = load_reference(PRIMARY_FRONT_REFERENCE), load_reference(LONG_REFERENCE)
        cites = [PRIMARY_FRONT_REFERENCE, LONG_REFERENCE]
        x_hi = max(3.5, 1.05 * t_max)
    else:
        x_hi = 1.05 * t_max if t_max > 0 else 1.0
    T_line = np.linspace(0.0, x_hi, 200)
    for ax, (title, rs) in zip(axes.flat, groups):
        if mode == "experiment":
            ax.plot(T_line, _ritter_Z(T_line, rs[0]), color="0.45", ls="--", lw=1.2,
                    label="Ritter Z = 1 + 2T")
            m = long.x <= x_hi
            ax.plot(long.x[m], long.y[m], "s", ms=4, mfc="none", color="0.35",
                    label="Martin & Moyce Fig. 3")
            m = tab2.x <= x_hi
            ax.plot(tab2.x[m], tab2.y[m], "o", ms=5, color="black",
                    label="Martin & Moyce Table 2")
        else:
            seen = set()
            for r in rs:
                geo = (r.a, r.H0, r.h1, r.config.get("tank_length"))
                if geo in seen:
                    continue
                seen.add(geo)
                name = f"Stoker (h₁/h₀ = {r.h1 / r.H0:.3g})" if r.h1 > 0 else "Ritter Z = 1 + 2T"
                ax.plot(T_line, _exact_Z(T_line, r), color="0.35", ls="--", lw=1.2,
                        label=name + ("" if len(seen) == 1 else f" [{r.case}]"))
        for r in sorted(rs, key=lambda r: (cidx[r.key], r.key)):
            T, Z = curves[r.key]
            ax.plot(T, Z, label=run_legend(r, colour_axes), **style(cidx[r.key]))
        ax.set_title(wrap_title(title), fontsize=9.5)
        ax.set_xlim(0.0, x_hi)
        ax.legend(loc="upper left", frameon=True, fontsize=7.5)
    finish_panel_grid(axes, len(groups),
                      T_LABEL if mode == "experiment" else "T = n t√(g/a) (dimensionless)", Z_LABEL)
    return fw.save(fig, stem, caption, cites)


def height_panels(fw: FigureWriter, stem: str, runs: list[Run], panel_axes, colour_axes):
    curves = {r.key: r.height_tau_h() for r in runs}
    runs = [r for r in runs if curves[r.key] is not None]
    if not runs:
        return None
    ref = load_reference(HEIGHT_REFERENCE)
    groups = group_runs(runs, panel_axes)
    nrows, ncols = grid_shape(len(groups))
    extra = 0.18 * (title_lines(groups) - 1)
    fig, axes = fw.new(nrows, ncols, width=min(4.2 * ncols, 12.0),
                       height=(3.3 + extra) * nrows + 0.4, sharex=True, sharey=True)
    cidx = colour_index(runs, colour_axes)
    tau_max = max(float(np.nanmax(curves[r.key][0])) for r in runs)
    x_hi = max(1.05 * tau_max, float(ref.x.max()) * 1.05)
    for ax, (title, rs) in zip(axes.flat, groups):
        ax.plot(ref.x, ref.y, "o", ms=5, color="black", label="Martin & Moyce Table 6")
        for r in sorted(rs, key=lambda r: (cidx[r.key], r.key)):
            tau, H = curves[r.key]
            ax.plot(tau, H, label=run_legend(r, colour_axes), **style(cidx[r.key]))
        ax.set_title(wrap_title(title), fontsize=9.5)
        ax.set_xlim(0.0, x_hi)
        ax.legend(loc="lower left", fontsize=7.5)
    finish_panel_grid(axes, len(groups), TAU_LABEL, H_LABEL)
    return fw.save(fig, stem, "Residual column height at the back wall, H = η/H₀ against "
                   "τ = t√(g/a), with Martin & Moyce (1952) Table 6.", [HEIGHT_REFERENCE])

"""Per-run diagnostics against time: energies, density error, pressure noise, mirror
reflections and the time step."""

from __future__ import annotations

import math

import numpy as np

from ..data import Run
from .common import Figure, FigureWriter, style

__all__ = ["diagnostics_figure"]


def diagnostics_figure(fw: FigureWriter, stem: str, runs: list[Run]) -> Figure | None:
    runs = [r for r in runs if r.timeseries() is not None]
    if not runs:
        return None
    fig, axes = fw.new(2, 3, width=12.0, height=6.4 + 0.25 * math.ceil(len(runs) / 3))
    panels = axes.flat
    handles = []
    for i, r in enumerate(runs):
        st = style(i)
        t = r.t()
        ke, pe = r.column("kinetic_energy_J"), r.column("potential_energy_J")
        if ke is not None and pe is not None and ke.size and np.isfinite(ke[0] + pe[0]) \
                and (ke[0] + pe[0]) != 0:
            e0 = abs(ke[0] + pe[0])
            (h,) = panels[0].plot(t, ke / e0, **st)
            panels[0].plot(t, (pe[0] - pe) / e0, color=st["color"], ls=":", lw=1.2)
            panels[1].plot(t, (ke + pe - ke[0] - pe[0]) / e0, **st)
        else:
            (h,) = panels[0].plot([], [], **st)
        handles.append((h, r.label))
        for ax, col in zip(panels[2:], ("max_density_error", "pressure_noise", "reflections",
                                        "dt_s")):
            y = r.column(col)
            if y is not None:
                ax.plot(t, y, **st)
    titles = ["kinetic (solid) and released potential (dotted) / E₀",
              "total energy (E − E₀)/E₀", "max |ρ/ρ₀ − 1|", "pressure noise (RMS, / ρ₀gH)",
              "mirror reflections (cumulative)", "time step Δt [s]"]
    for ax, title in zip(panels, titles):
        ax.set_title(title)
        ax.set_xlabel("t [s]")
    axes[1, 2].set_yscale("log")
    fig.legend([h for h, _ in handles], [lab for _, lab in handles], loc="outside lower center",
               ncols=min(3, len(handles)))
    return fw.save(fig, stem, "Diagnostics from timeseries.csv, one line per run.")

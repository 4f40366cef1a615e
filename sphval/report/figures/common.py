"""What every report figure shares: the palette and rc settings, the writer (PNG + SVG),
panel grids and legends.

Figures are :class:`matplotlib.figure.Figure` objects made directly, never through pyplot:
the report needs no GUI backend and changes no global matplotlib state of its caller.
:class:`FigureWriter` pins matplotlib's SVG hash salt and drops the date metadata so that
rebuilding gives the same files.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.figure import Figure as MplFigure
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

from ..data import Run, fmt_value, params_label, value_sort_key

__all__ = ["Figure", "FigureWriter", "OKABE_ITO", "RC", "style"]

#: Okabe & Ito colour-blind-safe palette (yellow last: weak on white).
OKABE_ITO = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9",
             "#000000", "#F0E442"]
LINESTYLES = ["-", "--", "-.", ":"]
RC = {
    "font.size": 10,
    "axes.titlesize": 10,
    "axes.labelsize": 10,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "legend.fontsize": 9,
    "figure.titlesize": 11,
    "figure.constrained_layout.use": True,
    "svg.hashsalt": "sphval-report",
    "svg.fonttype": "path",
    "axes.grid": True,
    "grid.alpha": 0.3,
    "lines.linewidth": 1.5,
    "image.cmap": "viridis",
}


def style(i: int) -> dict:
    return {"color": OKABE_ITO[i % len(OKABE_ITO)],
            "linestyle": LINESTYLES[(i // len(OKABE_ITO)) % len(LINESTYLES)]}


@dataclass
class Figure:
    png: str  # relative to the report folder
    vector: str | None
    caption: str
    citations: list = field(default_factory=list)  # reference names drawn


class FigureWriter:
    """Writes figures under ``<report>/figures`` and remembers what it wrote."""

    def __init__(self, report_dir: Path, dpi: int = 130):
        self.report_dir = Path(report_dir)
        self.dir = self.report_dir / "figures"
        self.dir.mkdir(parents=True, exist_ok=True)
        self.dpi = dpi
        self.notes: list[str] = []

    def new(self, nrows=1, ncols=1, width=6.4, height=3.6, **kw):
        """A matplotlib Figure (no pyplot, so no GUI backend and no global figure list) and
        its axes as a 2D array."""
        with matplotlib.rc_context(RC):
            fig = MplFigure(figsize=(width, height))
            axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
        return fig, axes

    def save(self, fig, stem: str, caption: str, citations=()) -> Figure:
        png = self.dir / f"{stem}.png"
        svg = self.dir / f"{stem}.svg"
        with matplotlib.rc_context(RC):
            fig.savefig(png, dpi=self.dpi, metadata={"Software": None})
            # the layout is done: keep it for the vector copy instead of solving it again
            fig.set_layout_engine("none")
            fig.savefig(svg, metadata={"Date": None, "Creator": None})
        rel = lambda p: p.relative_to(self.report_dir).as_posix()  # noqa: E731
        return Figure(rel(png), rel(svg), caption, list(citations))


# ----------------------------------------------------------------------------- helpers
def wrap_title(text: str, width: int = 44) -> str:
    """Long parameter lists broken into lines (at spaces) so that they do not overlap."""
    return textwrap.fill(text, width=width, break_long_words=False, break_on_hyphens=False)


def title_lines(groups) -> int:
    return max((wrap_title(title).count("\n") + 1 for title, _ in groups), default=1)


def finish_panel_grid(axes, n_used: int, xlabel: str, ylabel: str) -> None:
    """Hide unused panels, label the bottom visible panel of each column and the left column."""
    nrows, ncols = axes.shape
    for ax in axes.flat[n_used:]:
        ax.set_visible(False)
    for c in range(ncols):
        rows = [r for r in range(nrows) if r * ncols + c < n_used]
        if rows:
            ax = axes[rows[-1], c]
            ax.xaxis.set_tick_params(labelbottom=True)
            ax.set_xlabel(xlabel)
    for ax in axes[:, 0]:
        ax.set_ylabel(ylabel)


def grid_shape(n: int) -> tuple[int, int]:
    ncols = min(n, 3)
    return math.ceil(n / ncols), ncols


def group_runs(runs: list[Run], panel_axes: list[str]) -> list[tuple[str, list[Run]]]:
    groups: dict[tuple, list[Run]] = {}
    for r in runs:
        groups.setdefault(tuple(hashable(r.param(a)) for a in panel_axes), []).append(r)
    out = []
    for k in sorted(groups, key=lambda k: tuple(value_sort_key(v) for v in k)):
        rs = groups[k]
        out.append((params_label(rs[0].params or {a: rs[0].param(a) for a in panel_axes},
                                 panel_axes) or "all runs", rs))
    return out


def hashable(v):
    return tuple(v) if isinstance(v, list) else v


def colour_index(runs: list[Run], colour_axes: list[str]) -> dict[str, int]:
    """Run key -> palette index, consistent across panels."""
    if not colour_axes:
        return {r.key: i for i, r in enumerate(runs)}
    vals = sorted({tuple(hashable(r.param(a)) for a in colour_axes) for r in runs},
                  key=lambda k: tuple(value_sort_key(v) for v in k))
    pos = {v: i for i, v in enumerate(vals)}
    return {r.key: pos[tuple(hashable(r.param(a)) for a in colour_axes)] for r in runs}


def run_legend(run: Run, colour_axes: list[str]) -> str:
    if colour_axes:
        return wrap_title(", ".join(f"{a}={fmt_value(run.param(a))}" for a in colour_axes), 36)
    return wrap_title(run.label, 36)


def log_ticks(ax, xs=None):
    """Readable log-log ticks: the dx values on x, 1-2-5 decades on y, no minor labels."""
    fmt = FuncFormatter(lambda v, _pos: format(v, ".3g"))
    if xs is not None and len(xs):
        xs = sorted({float(x) for x in xs if np.isfinite(x) and x > 0})
        ax.set_xticks(xs, [format(x, ".3g") for x in xs])
        ax.xaxis.set_minor_formatter(NullFormatter())
    ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(fmt)
    ax.yaxis.set_minor_formatter(NullFormatter())


def no_data(ax, text="no data"):
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, fontsize=9)


def summary_value(run: Run, key: str):
    m = run.metrics or {}
    return (m.get("summary") or {}).get(key)

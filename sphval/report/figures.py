"""Report figures: PNG for the page plus SVG beside each for papers.

Every figure is written through :class:`FigureWriter`, which pins matplotlib's SVG hash
salt and drops the date metadata so that rebuilding gives the same files.  All
nondimensional axes come from :mod:`sphval.validation.nondim`, exact solutions from
:mod:`sphval.validation.analytical`.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..validation.analytical import (  # noqa: E402
    ritter_front_position,
    ritter_profile,
    stoker_front_position,
    stoker_profile,
)
from ..validation.nondim import (  # noqa: E402
    front_position,
    martin_moyce_time_to_seconds,
)
from ..validation.reference import HEIGHT_REFERENCE, PRIMARY_FRONT_REFERENCE, load_reference  # noqa: E402
from ..validation.impact import QUASI_STEADY_WINDOW_S, moving_average  # noqa: E402
from .analysis import (  # noqa: E402
    ConvergenceFamily,
    ImpactRecord,
    diagnostics_summary,
    fitted_order,
)
from .data import Run, fmt_value, params_label, value_sort_key  # noqa: E402

__all__ = ["Figure", "FigureWriter", "OKABE_ITO"]

#: Okabe & Ito colour-blind-safe palette (yellow last: weak on white).
OKABE_ITO = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9",
             "#000000", "#F0E442"]
LINESTYLES = ["-", "--", "-.", ":"]
LONG_REFERENCE = "martin-moyce-fig3-long"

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

T_LABEL = "T = n t√(g/a) = t√(2g/a) for n² = 2 (dimensionless)"
Z_LABEL = "Z = x_front/a (dimensionless)"
TAU_LABEL = "τ = t√(g/a) (dimensionless)"
H_LABEL = "H = η/H₀ (dimensionless)"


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
        with plt.rc_context(RC):
            fig, axes = plt.subplots(nrows, ncols, figsize=(width, height), squeeze=False, **kw)
        return fig, axes

    def save(self, fig, stem: str, caption: str, citations=()) -> Figure:
        png = self.dir / f"{stem}.png"
        svg = self.dir / f"{stem}.svg"
        with plt.rc_context(RC):
            fig.savefig(png, dpi=self.dpi, metadata={"Software": None})
            # the layout is done: keep it for the vector copy instead of solving it again
            fig.set_layout_engine("none")
            fig.savefig(svg, metadata={"Date": None, "Creator": None})
        plt.close(fig)
        rel = lambda p: p.relative_to(self.report_dir).as_posix()  # noqa: E731
        return Figure(rel(png), rel(svg), caption, list(citations))


# ----------------------------------------------------------------------------- helpers
def _wrap_title(text: str, width: int = 44) -> str:
    """Long parameter lists broken into lines (at spaces) so that they do not overlap."""
    return textwrap.fill(text, width=width, break_long_words=False, break_on_hyphens=False)


def _title_lines(groups) -> int:
    return max((_wrap_title(title).count("\n") + 1 for title, _ in groups), default=1)


def _finish_panel_grid(axes, n_used: int, xlabel: str, ylabel: str) -> None:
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


def _grid(n: int) -> tuple[int, int]:
    ncols = min(n, 3)
    return math.ceil(n / ncols), ncols


def _group(runs: list[Run], panel_axes: list[str]) -> list[tuple[str, list[Run]]]:
    groups: dict[tuple, list[Run]] = {}
    for r in runs:
        groups.setdefault(tuple(_key(r.param(a)) for a in panel_axes), []).append(r)
    out = []
    for k in sorted(groups, key=lambda k: tuple(value_sort_key(v) for v in k)):
        rs = groups[k]
        out.append((params_label(rs[0].params or {a: rs[0].param(a) for a in panel_axes},
                                 panel_axes) or "all runs", rs))
    return out


def _key(v):
    return tuple(v) if isinstance(v, list) else v


def _colour_index(runs: list[Run], colour_axes: list[str]) -> dict[str, int]:
    """Run key -> palette index, consistent across panels."""
    if not colour_axes:
        return {r.key: i for i, r in enumerate(runs)}
    vals = sorted({tuple(_key(r.param(a)) for a in colour_axes) for r in runs},
                  key=lambda k: tuple(value_sort_key(v) for v in k))
    pos = {v: i for i, v in enumerate(vals)}
    return {r.key: pos[tuple(_key(r.param(a)) for a in colour_axes)] for r in runs}


def _run_legend(run: Run, colour_axes: list[str]) -> str:
    if colour_axes:
        return _wrap_title(", ".join(f"{a}={fmt_value(run.param(a))}" for a in colour_axes), 36)
    return _wrap_title(run.label, 36)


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


def _log_ticks(ax, xs=None):
    """Readable log-log ticks: the dx values on x, 1-2-5 decades on y, no minor labels."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    fmt = FuncFormatter(lambda v, _pos: format(v, ".3g"))
    if xs is not None and len(xs):
        xs = sorted({float(x) for x in xs if np.isfinite(x) and x > 0})
        ax.set_xticks(xs, [format(x, ".3g") for x in xs])
        ax.xaxis.set_minor_formatter(NullFormatter())
    ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(fmt)
    ax.yaxis.set_minor_formatter(NullFormatter())


def _no_data(ax, text="no data"):
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, fontsize=9)


# ----------------------------------------------------------------------------- fronts
def front_panels(fw: FigureWriter, stem: str, runs: list[Run], panel_axes: list[str],
                 colour_axes: list[str], mode: str, caption: str) -> Figure | None:
    """Front curves Z(T), one panel per combination of ``panel_axes``.

    ``mode='experiment'``: Martin & Moyce Table 2 and Fig. 3 plus Ritter Z = 1 + 2T;
    ``mode='analytical'``: the run's Ritter or Stoker front (within the tank).
    """
    curves = {r.key: r.front_xz() for r in runs}
    runs = [r for r in runs if curves[r.key] is not None]
    if not runs:
        return None
    groups = _group(runs, panel_axes)
    nrows, ncols = _grid(len(groups))
    extra = 0.18 * (_title_lines(groups) - 1)
    fig, axes = fw.new(nrows, ncols, width=min(4.2 * ncols, 12.0),
                       height=(3.4 + extra) * nrows + 0.4, sharex=True, sharey=True)
    cidx = _colour_index(runs, colour_axes)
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
            ax.plot(T, Z, label=_run_legend(r, colour_axes), **style(cidx[r.key]))
        ax.set_title(_wrap_title(title), fontsize=9.5)
        ax.set_xlim(0.0, x_hi)
        ax.legend(loc="upper left", frameon=True, fontsize=7.5)
    _finish_panel_grid(axes, len(groups),
                       T_LABEL if mode == "experiment" else "T = n t√(g/a) (dimensionless)", Z_LABEL)
    return fw.save(fig, stem, caption, cites)


def height_panels(fw: FigureWriter, stem: str, runs: list[Run], panel_axes, colour_axes):
    curves = {r.key: r.height_tau_h() for r in runs}
    runs = [r for r in runs if curves[r.key] is not None]
    if not runs:
        return None
    ref = load_reference(HEIGHT_REFERENCE)
    groups = _group(runs, panel_axes)
    nrows, ncols = _grid(len(groups))
    extra = 0.18 * (_title_lines(groups) - 1)
    fig, axes = fw.new(nrows, ncols, width=min(4.2 * ncols, 12.0),
                       height=(3.3 + extra) * nrows + 0.4, sharex=True, sharey=True)
    cidx = _colour_index(runs, colour_axes)
    tau_max = max(float(np.nanmax(curves[r.key][0])) for r in runs)
    x_hi = max(1.05 * tau_max, float(ref.x.max()) * 1.05)
    for ax, (title, rs) in zip(axes.flat, groups):
        ax.plot(ref.x, ref.y, "o", ms=5, color="black", label="Martin & Moyce Table 6")
        for r in sorted(rs, key=lambda r: (cidx[r.key], r.key)):
            tau, H = curves[r.key]
            ax.plot(tau, H, label=_run_legend(r, colour_axes), **style(cidx[r.key]))
        ax.set_title(_wrap_title(title), fontsize=9.5)
        ax.set_xlim(0.0, x_hi)
        ax.legend(loc="lower left", fontsize=7.5)
    _finish_panel_grid(axes, len(groups), TAU_LABEL, H_LABEL)
    return fw.save(fig, stem, "Residual column height at the back wall, H = η/H₀ against "
                   "τ = t√(g/a), with Martin & Moyce (1952) Table 6.", [HEIGHT_REFERENCE])


# ----------------------------------------------------------------------------- convergence
def _summary_err(run: Run, key: str):
    m = run.metrics or {}
    return (m.get("summary") or {}).get(key)


def _analytical_err(run: Run):
    an = (run.metrics or {}).get("analytical") or {}
    em = (an.get("by_estimator") or {}).get(run.default_estimator) or {}
    return em.get("Z_rms")


def convergence_figure(fw: FigureWriter, stem: str, fam: ConvergenceFamily, selfconv: list,
                       title: str) -> tuple[Figure, dict]:
    fig, axes = fw.new(1, 2, width=9.0, height=3.6)
    dx = fam.dxs
    orders: dict = {}
    ax = axes[0, 0]
    mm = fam.runs[0].matches_martin_moyce()
    if mm:
        series = [("front_rms_Z", "RMS ΔZ vs Table 2"),
                  ("front_rms_Z_shifted", "RMS ΔZ after best shift"),
                  ("arrival_rms_T", "RMS ΔT (arrival)")]
        values = {k: [_summary_err(r, k) for r in fam.runs] for k, _ in series}
    else:
        series = [("analytical_Z_rms", "RMS ΔZ vs Ritter/Stoker")]
        values = {"analytical_Z_rms": [_analytical_err(r) for r in fam.runs]}
    drew = False
    for i, (k, name) in enumerate(series):
        v = np.array([np.nan if e is None else abs(e) for e in values[k]], dtype=float)
        ok = np.isfinite(v) & (v > 0)
        if not ok.any():
            continue
        p = fitted_order(dx, v)
        orders[k] = p
        ax.loglog(dx[ok], v[ok], marker="o",
                  label=name + ("" if p is None else f" (slope {p:.2f})"), **style(i))
        drew = True
    if not drew:
        _no_data(ax, "no error against the reference\n(runs too short or not applicable)")
    ax.set_xlabel("dx [m]")
    ax.set_ylabel("error (dimensionless)")
    ax.set_title("error vs resolution")
    if drew:
        _log_ticks(ax, dx)
        ax.legend(loc="best")
    ax = axes[0, 1]
    sd = np.array([np.nan if e["diff"] is None else e["diff"] for e in selfconv], dtype=float)
    sdx = np.array([e["dx"] for e in selfconv], dtype=float)
    ok = np.isfinite(sd) & (sd > 0)
    p = fitted_order(sdx, sd)
    orders["self_convergence"] = p
    if ok.any():
        ax.loglog(sdx[ok], sd[ok], marker="s",
                  label="‖Z_dx − Z_coarser‖₂, T ≤ 3"
                  + ("" if p is None else f"\n(observed order {p:.2f})"), **style(0))
        if p is not None and ok.sum() >= 2:
            c = np.exp(np.mean(np.log(sd[ok]) - p * np.log(sdx[ok])))
            xx = np.array([sdx[ok].min(), sdx[ok].max()])
            ax.loglog(xx, c * xx ** p, color="0.4", ls=":", lw=1.2, label=f"fit ∝ dx^{p:.2f}")
        _log_ticks(ax, sdx[ok])
        ax.legend(loc="best")
    else:
        _no_data(ax, "no self-convergence difference")
    ax.set_xlabel("dx of the finer run [m]")
    ax.set_ylabel("L2 difference of Z(T)")
    ax.set_title("self-convergence")
    fig.suptitle(title)
    cites = [PRIMARY_FRONT_REFERENCE] if mm else []
    return fw.save(fig, stem, f"Convergence for {title}.", cites), orders


# ----------------------------------------------------------------------------- effects
PARAM_METRICS = [
    ("front_rms_Z", "RMS ΔZ vs Table 2"),
    ("front_rms_Z_shifted", "RMS ΔZ after best shift"),
    ("pressure_noise_max", "max pressure noise"),
    ("max_density_error", "max |ρ/ρ₀ − 1|"),
    ("at_rest_speed_ratio", "at rest: max speed / 2 % √(gH)"),
]


def parameter_figure(fw: FigureWriter, stem: str, runs: list[Run], axis: str,
                     other_axes: list[str]) -> Figure | None:
    vals = sorted({_key(r.param(axis)) for r in runs}, key=value_sort_key)
    if len(vals) < 2:
        return None
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals)
    xpos = {v: (float(v) if numeric else i) for i, v in enumerate(vals)}
    diag = {r.key: diagnostics_summary(r) for r in runs}

    def value(r: Run, mkey: str) -> float | None:
        v = diag[r.key].get(mkey) if mkey in diag[r.key] else _summary_err(r, mkey)
        return v if v is not None and math.isfinite(v) else None

    # only the metrics some run has (a tank at rest has no front error)
    metrics = [(k, n) for k, n in PARAM_METRICS if any(value(r, k) is not None for r in runs)]
    if not metrics:
        return None
    fig, axes = fw.new(1, len(metrics), width=3.0 * len(metrics), height=3.4)
    series: dict[tuple, list[Run]] = {}
    for r in runs:
        series.setdefault(tuple(_key(r.param(a)) for a in other_axes), []).append(r)
    skeys = sorted(series, key=lambda k: tuple(value_sort_key(v) for v in k))
    for ax, (mkey, mname) in zip(axes.flat, metrics):
        any_drawn = False
        for i, sk in enumerate(skeys):
            pts = []
            for r in series[sk]:
                v = value(r, mkey)
                if v is not None:
                    pts.append((xpos[_key(r.param(axis))], v))
            if not pts:
                continue
            pts.sort()
            lab = ", ".join(f"{a}={fmt_value(v)}" for a, v in zip(other_axes, sk)) or "runs"
            ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=lab, **style(i))
            any_drawn = True
        if not any_drawn:
            _no_data(ax)
        ax.set_title(mname)
        ax.set_xlabel(axis)
        if not numeric:
            ax.set_xticks(range(len(vals)), [fmt_value(v) for v in vals], rotation=20)
            ax.set_xlim(-0.5, len(vals) - 0.5)
        if any_drawn and ax is axes.flat[0]:
            ax.legend()
    return fw.save(fig, stem, f"Metrics against {axis} (default front estimator, "
                   "Table 2 errors where n² = 2).", [PRIMARY_FRONT_REFERENCE])


# ----------------------------------------------------------------------------- snapshots
MAX_POINTS_3D = 30000  # fluid particles drawn per 3D panel at most (a fixed random subset)
SUBSAMPLE_SEED = 20040101  # seed of that subset: the same particles on every rebuild
COLUMN_GREY = "0.55"


def _load_snapshot(path: Path):
    with np.load(path) as z:
        snap = {k: z[k] for k in ("t", "position", "velocity", "kind", "dim")}
        if "dx" in z.files:
            snap["dx"] = z["dx"]
        return snap


def _pick(items: list, n: int) -> list:
    if len(items) <= n:
        return list(items)
    idx = np.unique(np.round(np.linspace(0, len(items) - 1, n)).astype(int))
    return [items[i] for i in idx]


def _profile(run: Run, x, t):
    if run.h1 > 0:
        h, _ = stoker_profile(x, t, run.H0, run.h1, run.a, run.g)
        return h, "Stoker"
    h, _ = ritter_profile(x, t, run.H0, run.a, run.g)
    return h, "Ritter"


def _draw_snapshot(ax, snap, run: Run, vmax: float, size: float):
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
    h, model = _profile(run, xx, float(snap["t"]))
    ax.plot(xx, h, color="#D55E00", lw=1.3, ls="--", label=f"{model} depth")
    ax.set_aspect("equal")
    ax.set_title(f"t = {float(snap['t']):.3g} s")
    return sc


def snapshot_figure(fw: FigureWriter, stem: str, run: Run, max_panels: int = 4,
                    max_points: int = MAX_POINTS_3D):
    """Particle snapshots of ``run``: 2D, one x-z panel per time with the shallow-water
    depth; 3D, a side (x-z) and a top (x-y) view per time (see :func:`snapshot_views_3d`)."""
    paths = _pick(run.snapshot_paths(), max_panels)
    if not paths:
        return None
    snaps = [_load_snapshot(p) for p in paths]
    if int(snaps[0]["dim"]) == 3:
        return snapshot_views_3d(fw, stem, run, snaps, max_points)
    if int(snaps[0]["dim"]) != 2:
        fw.notes.append(f"{run.label}: snapshots have dim = {int(snaps[0]['dim'])}; not drawn")
        return None
    vmax = max(float(np.sqrt(np.sum(s["velocity"][:, s["kind"] == 0] ** 2, axis=0)).max(initial=0))
               for s in snaps) or 1.0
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
        sc = _draw_snapshot(ax, snap, run, vmax, size)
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


# ----------------------------------------------------------------------------- 3D views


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
    from matplotlib.patches import Rectangle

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


# ----------------------------------------------------------------------------- 3D impact
FORCE_REFERENCE = "yeh-petroff-force"
VELOCITY_REFERENCE = "yeh-petroff-velocity"


MAX_GAP_S = 0.03  # a moving-average line is broken where samples are further apart


def _broken(t, y, max_gap: float = MAX_GAP_S):
    """(t, y) with a NaN inserted wherever consecutive times differ by more than
    ``max_gap``: a line is not drawn across a data gap (a dry probe, a digitisation gap)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.size < 2:
        return t, y
    cut = np.nonzero(np.diff(t) > max_gap)[0] + 1
    return (np.insert(t, cut, np.nan), np.insert(y, cut, np.nan))


def _raw_and_smooth(ax, t, y, st, label):
    """The raw record thin and light (NaN = gap), its moving average (sphval.validation.impact) bold."""
    ax.plot(t, y, color=st["color"], lw=0.6, alpha=0.4, zorder=2, label=f"{label} (raw)")
    ts, ys = moving_average(t, y)
    ax.plot(*_broken(ts, ys), zorder=3, label=f"{label} (moving average)", **st)
    return ys


def _clip_ylim(ax, smooth_hi, raw_hi, smooth_lo, raw_lo) -> bool:
    """Limits that show the smoothed curves fully; raw samples further than half their range
    above (a quarter below) are cut off.
    Returns True when something was clipped."""
    hi = max(smooth_hi, 0.0) * 1.12
    lo = min(smooth_lo, 0.0) * 1.12
    span = hi - lo
    if span < 1e-6 and max(abs(raw_hi), abs(raw_lo)) < 1e-6:  # an all-zero record
        ax.set_ylim(-1.0, 1.0)
        return False
    if span < 1e-6:
        hi, lo = max(raw_hi, 0.0), min(raw_lo, 0.0)
        span = hi - lo
    top = raw_hi if raw_hi <= hi + 0.5 * span else hi + 0.5 * span
    bot = raw_lo if raw_lo >= lo - 0.25 * span else lo - 0.25 * span
    ax.set_ylim(min(bot, lo) - 0.03 * span, max(top, hi) + 0.03 * span)
    return top < raw_hi or bot > raw_lo


def _finite_max(arrs, default=0.0):
    vals = [float(np.nanmax(a)) for a in arrs if a is not None and np.isfinite(a).any()]
    return max(vals) if vals else default


def _finite_min(arrs, default=0.0):
    vals = [float(np.nanmin(a)) for a in arrs if a is not None and np.isfinite(a).any()]
    return min(vals) if vals else default


def impact_comparison_figure(fw: FigureWriter, stem: str, forces: list[ImpactRecord],
                             velocities: list[ImpactRecord]) -> Figure | None:
    """(a) force on the column after the force onset and (b) probe velocity after the bore
    arrival, simulation (raw and moving average) against Yeh & Petroff, for the records that
    were compared (``record.compared``)."""
    forces = [r for r in forces if r.compared]
    velocities = [r for r in velocities if r.compared]
    if not forces and not velocities:
        return None
    keys = sorted({r.run.key for r in forces + velocities},
                  key=lambda k: next(r.run.label for r in forces + velocities if r.run.key == k))
    cidx = {k: i for i, k in enumerate(keys)}
    npan = int(bool(forces)) + int(bool(velocities))
    fig, axes = fw.new(1, npan, width=6.0 * npan, height=4.4)
    panels = list(axes.flat)
    cites = []
    clipped = False
    if forces:
        ax = panels.pop(0)
        ref = load_reference(FORCE_REFERENCE)
        cites.append(FORCE_REFERENCE)
        onset_exp = float(forces[0].metrics["onset_exp_s"])
        t_hi = max(float(np.nanmax(r.t)) - r.shift for r in forces)
        w = (forces[0].metrics or {}).get("quasi_steady_window_after_onset_s") \
            or list(QUASI_STEADY_WINDOW_S)
        t_hi = max(t_hi, float(w[1])) + 0.05
        t_lo = -0.15
        ax.axvspan(float(w[0]), float(w[1]), color="0.88", zorder=0,
                   label=f"quasi-steady window ({float(w[0]):g}–{float(w[1]):g} s)")
        te = ref.x - onset_exp
        m = (te >= t_lo) & (te <= t_hi)
        ax.plot(te[m], ref.y[m], "o", ms=2.5, color="black", alpha=0.45, mew=0, zorder=2,
                label="Yeh & Petroff (digitised)")
        ts_e, ys_e = moving_average(te, ref.y)
        me = (ts_e >= t_lo) & (ts_e <= t_hi)
        ax.plot(*_broken(ts_e[me], ys_e[me]), color="black", lw=1.6, zorder=4,
                label="Yeh & Petroff (moving average)")
        smooth = [ys_e[me]]
        raw = [ref.y[m]]
        for r in sorted(forces, key=lambda r: cidx[r.run.key]):
            tt = r.t - r.shift
            sel = (tt >= t_lo) & (tt <= t_hi)
            ys = _raw_and_smooth(ax, tt[sel], r.y[sel], style(cidx[r.run.key]), r.run.label)
            smooth.append(ys)
            raw.append(r.y[sel])
        clipped |= _clip_ylim(ax, _finite_max(smooth), _finite_max(raw), _finite_min(smooth),
                              _finite_min(raw))
        ax.axhline(0.0, color="0.4", lw=0.6, zorder=1)
        ax.set_xlim(t_lo, t_hi)
        ax.set_xlabel("t − t_onset [s] (force onset of each record at 0)")
        ax.set_ylabel("streamwise force on the column F_x [N]")
        ax.set_title("(a) force on the column")
        ax.legend(loc="upper right", fontsize=8)
    if velocities:
        ax = panels.pop(0)
        ref = load_reference(VELOCITY_REFERENCE)
        cites.append(VELOCITY_REFERENCE)
        t_hi = max(max(float(np.nanmax(r.t)) - r.shift for r in velocities),
                   float(ref.x.max())) + 0.05
        t_lo = -0.1
        ax.plot(ref.x, ref.y, "o", ms=3, color="black", alpha=0.55, mew=0, zorder=2,
                label="Yeh & Petroff (digitised)")
        ts_e, ys_e = moving_average(ref.x, ref.y)
        ax.plot(*_broken(ts_e, ys_e), color="black", lw=1.6, zorder=4,
                label="Yeh & Petroff (moving average)")
        smooth, raw = [ys_e], [ref.y]
        for r in sorted(velocities, key=lambda r: cidx[r.run.key]):
            tt = r.t - r.shift
            sel = (tt >= t_lo) & (tt <= t_hi)
            smooth.append(_raw_and_smooth(ax, tt[sel], r.y[sel], style(cidx[r.run.key]),
                                          r.run.label))
            raw.append(r.y[sel])
        clipped |= _clip_ylim(ax, _finite_max(smooth), _finite_max(raw), _finite_min(smooth),
                              _finite_min(raw))
        ax.axhline(0.0, color="0.4", lw=0.6, zorder=1)
        ax.set_xlim(t_lo, t_hi)
        ax.set_xlabel("t − t_arrival [s] (bore arrival at the probe at 0)")
        ax.set_ylabel("streamwise velocity at the probe u [m/s]")
        ax.set_title("(b) probe velocity")
        ax.legend(loc="upper right", fontsize=8)
    parts = []
    if forces:
        parts.append("(a) net streamwise force on the column against time after the force "
                     "onset, each record shifted by its own onset (first time the moving "
                     "average reaches 25 % of its peak; simulation and experiment onsets in "
                     "the table below); the quasi-steady window of the metric shaded")
    if velocities:
        parts.append("(b) streamwise velocity at the probe against time after the bore "
                     "arrival: the simulation shifted by its first wet sample, the "
                     "experiment's t = 0 already is the arrival")
    cap = ("Bore impact on the column against Yeh & Petroff: " + "; ".join(parts)
           + ". Simulation raw thin and light, its centred moving average (0.02 s, "
           "sphval.validation.impact) bold; experiment digitised points and the same moving average "
           "(black).")
    if clipped:
        cap += " Raw spikes far beyond the smoothed curves are cut off by the axes."
    return fw.save(fig, stem, cap, cites)


def force_history_figure(fw: FigureWriter, stem: str, forces: list[ImpactRecord]) -> Figure | None:
    """Force on the column against the time from release for 3D runs with a force record
    but no Yeh & Petroff comparison (e.g. the paper's column-3d layout)."""
    forces = [r for r in forces if not r.compared]
    if not forces:
        return None
    fig, axes = fw.new(1, 1, width=7.0, height=3.8)
    ax = axes[0, 0]
    smooth, raw = [], []
    for i, r in enumerate(sorted(forces, key=lambda r: (r.run.label, r.run.key))):
        smooth.append(_raw_and_smooth(ax, r.t, r.y, style(i), r.run.label))
        raw.append(r.y)
    clipped = _clip_ylim(ax, _finite_max(smooth), _finite_max(raw), _finite_min(smooth),
                         _finite_min(raw))
    ax.axhline(0.0, color="0.4", lw=0.6, zorder=1)
    ax.set_xlim(0.0, max(float(np.nanmax(r.t)) for r in forces))
    ax.set_xlabel("t [s] from release")
    ax.set_ylabel("streamwise force on the column F_x [N]")
    ax.set_title("force on the column (not compared with the experiment)")
    ax.legend(loc="upper right", fontsize=8)
    cap = ("Net streamwise force of the fluid on the column's wall particles against the "
           "time from release, raw (thin, light) and its centred moving average (0.02 s). "
           "Not compared with Yeh & Petroff: "
           + "; ".join(f"{r.run.label}: {r.reason}" for r in forces if r.reason) + ".")
    if clipped:
        cap += " Raw spikes far beyond the smoothed curve are cut off by the axes."
    return fw.save(fig, stem, cap)


def snapshot_gif(fw: FigureWriter, stem: str, run: Run, max_frames: int = 20) -> str | None:
    from matplotlib import animation

    if not animation.PillowWriter.isAvailable():
        fw.notes.append(f"{run.label}: Pillow not installed, animation skipped")
        return None
    paths = _pick(run.snapshot_paths(), max_frames)
    if len(paths) < 2:
        return None
    snaps = [_load_snapshot(p) for p in paths]
    if int(snaps[0]["dim"]) != 2:
        return None
    vmax = max(float(np.sqrt(np.sum(s["velocity"][:, s["kind"] == 0] ** 2, axis=0)).max(initial=0))
               for s in snaps) or 1.0
    n = int((snaps[0]["kind"] == 0).sum())
    size = float(np.clip(1500.0 / max(n, 1), 0.2, 6.0))
    tank = float(run.config.get("tank_length", 1.0))
    top = float(run.config.get("tank_height", run.H0))
    with plt.rc_context(RC):
        fig, ax = plt.subplots(figsize=(5.0, max(1.6, 5.0 * top / tank + 0.8)))
        first = snaps[0]
        wall = first["kind"] != 0
        _draw_snapshot(ax, first, run, vmax, size)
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
            line.set_ydata(_profile(run, xx, float(s["t"]))[0])
            ax.set_title(f"t = {float(s['t']):.3g} s")
            return [wall_sc, fluid_sc, line]

        del wall
        anim = animation.FuncAnimation(fig, frame, frames=len(snaps), blit=False)
        path = fw.dir / f"{stem}.gif"
        anim.save(path, writer=animation.PillowWriter(fps=2), dpi=80)
        plt.close(fig)
    return path.relative_to(fw.report_dir).as_posix()


# ----------------------------------------------------------------------------- diagnostics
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

"""Report figures: PNG for the page plus SVG beside each for papers.

Every figure is written through :class:`FigureWriter`, which pins matplotlib's SVG hash
salt and drops the date metadata so that rebuilding gives the same files.  All
nondimensional axes come from :mod:`sphval.nondim`, exact solutions from
:mod:`sphval.analytical`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..analytical import (  # noqa: E402
    ritter_front_position,
    ritter_profile,
    stoker_front_position,
    stoker_profile,
)
from ..nondim import (  # noqa: E402
    front_position,
    martin_moyce_time_to_seconds,
)
from ..reference import HEIGHT_REFERENCE, PRIMARY_FRONT_REFERENCE, load_reference  # noqa: E402
from .analysis import ConvergenceFamily, diagnostics_summary, fitted_order  # noqa: E402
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
        return ", ".join(f"{a}={fmt_value(run.param(a))}" for a in colour_axes)
    return run.label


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
    fig, axes = fw.new(nrows, ncols, width=min(4.2 * ncols, 12.0), height=3.4 * nrows + 0.4,
                       sharex=True, sharey=True)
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
        ax.set_title(title)
        ax.set_xlim(0.0, x_hi)
        ax.legend(loc="upper left", frameon=True)
    for ax in axes.flat[len(groups):]:
        ax.set_visible(False)
    for ax in axes[-1, :]:
        ax.set_xlabel(T_LABEL if mode == "experiment" else "T = n t√(g/a) (dimensionless)")
    for ax in axes[:, 0]:
        ax.set_ylabel(Z_LABEL)
    return fw.save(fig, stem, caption, cites)


def height_panels(fw: FigureWriter, stem: str, runs: list[Run], panel_axes, colour_axes):
    curves = {r.key: r.height_tau_h() for r in runs}
    runs = [r for r in runs if curves[r.key] is not None]
    if not runs:
        return None
    ref = load_reference(HEIGHT_REFERENCE)
    groups = _group(runs, panel_axes)
    nrows, ncols = _grid(len(groups))
    fig, axes = fw.new(nrows, ncols, width=min(4.2 * ncols, 12.0), height=3.3 * nrows + 0.4,
                       sharex=True, sharey=True)
    cidx = _colour_index(runs, colour_axes)
    tau_max = max(float(np.nanmax(curves[r.key][0])) for r in runs)
    x_hi = max(1.05 * tau_max, float(ref.x.max()) * 1.05)
    for ax, (title, rs) in zip(axes.flat, groups):
        ax.plot(ref.x, ref.y, "o", ms=5, color="black", label="Martin & Moyce Table 6")
        for r in sorted(rs, key=lambda r: (cidx[r.key], r.key)):
            tau, H = curves[r.key]
            ax.plot(tau, H, label=_run_legend(r, colour_axes), **style(cidx[r.key]))
        ax.set_title(title)
        ax.set_xlim(0.0, x_hi)
        ax.legend(loc="lower left")
    for ax in axes.flat[len(groups):]:
        ax.set_visible(False)
    for ax in axes[-1, :]:
        ax.set_xlabel(TAU_LABEL)
    for ax in axes[:, 0]:
        ax.set_ylabel(H_LABEL)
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
]


def parameter_figure(fw: FigureWriter, stem: str, runs: list[Run], axis: str,
                     other_axes: list[str]) -> Figure | None:
    vals = sorted({_key(r.param(axis)) for r in runs}, key=value_sort_key)
    if len(vals) < 2:
        return None
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals)
    xpos = {v: (float(v) if numeric else i) for i, v in enumerate(vals)}
    diag = {r.key: diagnostics_summary(r) for r in runs}
    fig, axes = fw.new(1, len(PARAM_METRICS), width=12.0, height=3.4)
    series: dict[tuple, list[Run]] = {}
    for r in runs:
        series.setdefault(tuple(_key(r.param(a)) for a in other_axes), []).append(r)
    skeys = sorted(series, key=lambda k: tuple(value_sort_key(v) for v in k))
    for ax, (mkey, mname) in zip(axes.flat, PARAM_METRICS):
        any_drawn = False
        for i, sk in enumerate(skeys):
            pts = []
            for r in series[sk]:
                v = diag[r.key].get(mkey) if mkey in diag[r.key] else _summary_err(r, mkey)
                if v is not None and math.isfinite(v):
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
def _load_snapshot(path: Path):
    with np.load(path) as z:
        return {k: z[k] for k in ("t", "position", "velocity", "kind", "dim")}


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


def snapshot_figure(fw: FigureWriter, stem: str, run: Run, max_panels: int = 4):
    paths = _pick(run.snapshot_paths(), max_panels)
    if not paths:
        return None
    snaps = [_load_snapshot(p) for p in paths]
    if int(snaps[0]["dim"]) != 2:
        fw.notes.append(f"{run.label}: snapshots are 3D; particle plots are drawn for 2D only")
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

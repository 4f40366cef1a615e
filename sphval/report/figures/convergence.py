"""Error against the reference and self-convergence against dx, with the fitted orders."""

from __future__ import annotations

import numpy as np

from ...validation.reference import PRIMARY_FRONT_REFERENCE
from ..analysis import T_SELF_MAX, ConvergenceFamily, fitted_order
from ..data import Run
from .common import Figure, FigureWriter, log_ticks, no_data, style, summary_value, wrap_title

__all__ = ["convergence_figure"]


def _analytical_err(run: Run):
    an = (run.metrics or {}).get("analytical") or {}
    em = (an.get("by_estimator") or {}).get(run.default_estimator) or {}
    return em.get("Z_rms")


def convergence_figure(fw: FigureWriter, stem: str, fam: ConvergenceFamily, selfconv: list,
                       title: str, fixed: str = "") -> tuple[Figure, dict]:
    """Two panels against dx: the error against the reference, and the self-convergence
    difference with its fitted (observed) order. ``title`` says what varies (dx);
    ``fixed`` (the settings the family shares) goes in the caption."""
    fig, axes = fw.new(1, 2, width=9.0, height=3.6)
    dx = fam.dxs
    orders: dict = {}
    ax = axes[0, 0]
    mm = fam.runs[0].matches_martin_moyce()
    if mm:
        series = [("front_rms_Z", "RMS ΔZ vs Table 2"),
                  ("front_rms_Z_shifted", "RMS ΔZ after best shift"),
                  ("arrival_rms_T", "RMS ΔT (arrival)")]
        values = {k: [summary_value(r, k) for r in fam.runs] for k, _ in series}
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
        no_data(ax, "no error against the reference\n(runs too short or not applicable)")
    ax.set_xlabel("dx [m]")
    ax.set_ylabel("error (dimensionless)")
    ax.set_title("error vs resolution")
    if drew:
        log_ticks(ax, dx)
        ax.legend(loc="best")
    ax = axes[0, 1]
    sd = np.array([np.nan if e["diff"] is None else e["diff"] for e in selfconv], dtype=float)
    sdx = np.array([e["dx"] for e in selfconv], dtype=float)
    ok = np.isfinite(sd) & (sd > 0)
    p = fitted_order(sdx, sd)
    orders["self_convergence"] = p
    if ok.any():
        ax.loglog(sdx[ok], sd[ok], marker="s",
                  label=f"‖Z_dx − Z_coarser‖₂, T ≤ {T_SELF_MAX:g}"
                  + ("" if p is None else f"\n(observed order {p:.2f})"), **style(0))
        if p is not None and ok.sum() >= 2:
            c = np.exp(np.mean(np.log(sd[ok]) - p * np.log(sdx[ok])))
            xx = np.array([sdx[ok].min(), sdx[ok].max()])
            ax.loglog(xx, c * xx ** p, color="0.4", ls=":", lw=1.2, label=f"fit ∝ dx^{p:.2f}")
        log_ticks(ax, sdx[ok])
        ax.legend(loc="best")
    else:
        no_data(ax, "no self-convergence difference")
    ax.set_xlabel("dx of the finer run [m]")
    ax.set_ylabel("L2 difference of Z(T)")
    ax.set_title("self-convergence")
    fig.suptitle(wrap_title(title, 90))
    cites = [PRIMARY_FRONT_REFERENCE] if mm else []
    what = ("RMS errors against Martin & Moyce (1952) Table 2 (left)" if mm else
            "RMS ΔZ against the shallow-water front (left)")
    cap = (f"{title}. {what} and the RMS difference of Z(T) between successive resolutions on "
           f"T ≤ {T_SELF_MAX:g} (right), log-log, with fitted slopes."
           + (f" Fixed settings: {fixed}." if fixed else ""))
    return fw.save(fig, stem, cap, cites), orders

"""3D bore impact: force on the column and probe velocity against Yeh & Petroff, each
record aligned by its own event, and force histories of runs that are not compared."""

from __future__ import annotations

import numpy as np

from ...validation.impact import ONSET_FRACTION, QUASI_STEADY_WINDOW_S, SMOOTHING_S, moving_average
from ...validation.reference import load_reference
from ..analysis import ImpactRecord
from .common import Figure, FigureWriter, style

__all__ = ["FORCE_REFERENCE", "VELOCITY_REFERENCE", "force_history_figure",
           "impact_comparison_figure"]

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


def _record_panel(ax, t_exp, y_exp, records, cidx, t_lo, t_hi, marker) -> bool:
    """One panel of :func:`impact_comparison_figure` on [t_lo, t_hi]: the experiment's
    digitised points (``marker`` = (size, alpha)) and moving average, then each run's raw
    and smoothed record shifted by its own ``shift``; True when the y range was clipped."""
    m = (t_exp >= t_lo) & (t_exp <= t_hi)
    ax.plot(t_exp[m], y_exp[m], "o", ms=marker[0], color="black", alpha=marker[1], mew=0,
            zorder=2, label="Yeh & Petroff (digitised)")
    ts_e, ys_e = moving_average(t_exp, y_exp)
    me = (ts_e >= t_lo) & (ts_e <= t_hi)
    ax.plot(*_broken(ts_e[me], ys_e[me]), color="black", lw=1.6, zorder=4,
            label="Yeh & Petroff (moving average)")
    smooth, raw = [ys_e[me]], [y_exp[m]]
    for r in sorted(records, key=lambda r: cidx[r.run.key]):
        tt = r.t - r.shift
        sel = (tt >= t_lo) & (tt <= t_hi)
        smooth.append(_raw_and_smooth(ax, tt[sel], r.y[sel], style(cidx[r.run.key]),
                                      r.run.label))
        raw.append(r.y[sel])
    clipped = _clip_ylim(ax, _finite_max(smooth), _finite_max(raw), _finite_min(smooth),
                         _finite_min(raw))
    ax.axhline(0.0, color="0.4", lw=0.6, zorder=1)
    ax.set_xlim(t_lo, t_hi)
    return clipped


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
        clipped |= _record_panel(ax, ref.x - onset_exp, ref.y, forces, cidx, t_lo, t_hi,
                                 (2.5, 0.45))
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
        clipped |= _record_panel(ax, ref.x, ref.y, velocities, cidx, -0.1, t_hi, (3.0, 0.55))
        ax.set_xlabel("t − t_arrival [s] (bore arrival at the probe at 0)")
        ax.set_ylabel("streamwise velocity at the probe u [m/s]")
        ax.set_title("(b) probe velocity")
        ax.legend(loc="upper right", fontsize=8)
    parts = []
    if forces:
        parts.append("(a) net streamwise force on the column against time after the force "
                     "onset, each record shifted by its own onset (first time the moving "
                     f"average reaches {100 * ONSET_FRACTION:g} % of its peak; simulation and "
                     "experiment onsets in the table below); the quasi-steady window of the "
                     "metric shaded")
    if velocities:
        parts.append("(b) streamwise velocity at the probe against time after the bore "
                     "arrival: the simulation shifted by its first wet sample, the "
                     "experiment's t = 0 already is the arrival")
    cap = ("Bore impact on the column against Yeh & Petroff: " + "; ".join(parts)
           + f". Simulation raw thin and light, its centred moving average ({SMOOTHING_S:g} s, "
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
           "time from release, raw (thin, light) and its centred moving average "
           f"({SMOOTHING_S:g} s). "
           "Not compared with Yeh & Petroff: "
           + "; ".join(f"{r.run.label}: {r.reason}" for r in forces if r.reason) + ".")
    if clipped:
        cap += " Raw spikes far beyond the smoothed curve are cut off by the axes."
    return fw.save(fig, stem, cap)

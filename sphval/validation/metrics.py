"""Error metrics between a simulated curve and a reference curve.

All metrics are pure functions over numpy arrays and return plain, JSON-serialisable
dicts: floats, ints, lists, strings and ``None``.  A value that cannot be computed is
``None`` and the dict's ``"reason"`` says why (``"reason"`` is ``None`` otherwise).

Rules shared by every metric:

* The simulation is linearly interpolated onto the reference's own abscissae and is
  **never extrapolated**: only reference points inside the simulated range are used.
  Every result reports the points used / total and the covered range.
* Differences are simulation minus reference.

Time-shift sign convention (:func:`best_time_shift`): the shifted simulation is
``T_sim + shift``.  A **positive** shift therefore means that the simulation runs *ahead*
of the experiment (its front arrives early) and must be delayed by ``shift`` to match.
The shift is reported beside the unshifted error; it is never applied silently.

:data:`METRICS` maps metric names to the function and a one-line description.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar

__all__ = [
    "METRICS",
    "Metric",
    "arrival_time_error",
    "best_time_shift",
    "curve_error",
    "estimator_spread",
    "first_arrival_time",
    "front_error",
    "height_error",
]


# ----------------------------------------------------------------------------- helpers
def _f(value) -> float | None:
    """A finite float, or None."""
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _clean(x, y) -> tuple[np.ndarray, np.ndarray]:
    """Drop non-finite pairs and sort by x (stable)."""
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if x.shape != y.shape:
        raise ValueError(f"x and y must have the same length, got {x.size} and {y.size}")
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    order = np.argsort(x, kind="stable")
    return x[order], y[order]


def _rms(d: np.ndarray) -> float:
    """Root mean square sqrt(mean(d^2))."""
    return float(np.sqrt(np.mean(np.square(d))))


def _interp_on_reference(x_sim, y_sim, x_ref, shift: float = 0.0):
    """Linear interpolation of the (shifted) simulation at reference abscissae.

    The shifted simulation is y_sim as a function of x_sim + shift.  Returns
    (mask of covered reference points, interpolated values at the covered points).
    """
    lo, hi = x_sim[0] + shift, x_sim[-1] + shift
    covered = (x_ref >= lo) & (x_ref <= hi)
    values = np.interp(x_ref[covered] - shift, x_sim, y_sim)
    return covered, values


def _range(values: np.ndarray) -> list[float] | None:
    return [float(values.min()), float(values.max())] if values.size else None


def _difference_stats(d: np.ndarray, where: np.ndarray) -> dict:
    """RMS, largest magnitude and mean of the differences d (simulation minus reference),
    and the range of the reference coordinate they cover."""
    return {"rms": _f(_rms(d)), "max_abs": _f(np.max(np.abs(d))), "bias": _f(np.mean(d)),
            "covered_range": _range(where)}


# ----------------------------------------------------------------------------- metrics
def curve_error(x_sim, y_sim, x_ref, y_ref, axis: str = "x") -> dict:
    """RMS and max |Δy| of a simulated curve on the reference's abscissae.

    Δy_i = y_sim(x_ref_i) - y_ref_i with y_sim linearly interpolated; RMS = sqrt(mean Δy²),
    max = max |Δy|, bias = mean Δy, over the reference points inside the simulated
    x range only (no extrapolation).
    """
    xs, ys = _clean(x_sim, y_sim)
    xr, yr = _clean(x_ref, y_ref)
    out = {
        "axis": axis,
        "rms": None,
        "max_abs": None,
        "bias": None,
        "n_used": 0,
        "n_total": int(xr.size),
        "covered_range": None,
        "sim_range": _range(xs),
        "reason": None,
    }
    if xs.size < 2:
        out["reason"] = "simulation has fewer than 2 finite samples"
        return out
    if xr.size == 0:
        out["reason"] = "reference has no finite points"
        return out
    covered, values = _interp_on_reference(xs, ys, xr)
    n_used = int(covered.sum())
    out["n_used"] = n_used
    if n_used == 0:
        out["reason"] = (
            f"no reference point inside the simulated {axis} range "
            f"[{xs[0]:.4g}, {xs[-1]:.4g}]"
        )
        return out
    out.update(_difference_stats(values - yr[covered], xr[covered]))
    return out


def front_error(T_sim, Z_sim, T_ref, Z_ref) -> dict:
    """Front position error: RMS and max |ΔZ|, ΔZ = Z_sim(T_ref) - Z_ref.

    Z_sim is linearly interpolated in T at the reference's own time points; only points
    inside the simulated T range are used (see :func:`curve_error`).
    """
    return curve_error(T_sim, Z_sim, T_ref, Z_ref, axis="T")


def height_error(tau_sim, H_sim, tau_ref, H_ref) -> dict:
    """Residual-height error: RMS and max |ΔH|, ΔH = H_sim(τ_ref) - H_ref.

    τ = t·sqrt(g/a) and H = η/H0 (Martin & Moyce Table 6 axes); the simulation is linearly
    interpolated in τ, only points inside the simulated τ range are used.
    """
    return curve_error(tau_sim, H_sim, tau_ref, H_ref, axis="tau")


def first_arrival_time(T_sim, Z_sim, Z_targets) -> np.ndarray:
    """First time T at which the simulated front reaches each target Z (inverse of Z(T)).

    For each target z: the first sample i with Z_sim[i] >= z; the crossing time is
    interpolated linearly between samples i-1 and i,
    T = T[i-1] + (z - Z[i-1]) (T[i] - T[i-1]) / (Z[i] - Z[i-1]).
    NaN where the front never reaches z, or had already passed it at the first sample
    (Z_sim[0] > z: the crossing lies before the simulated range).
    """
    T, Z = _clean(T_sim, Z_sim)
    targets = np.atleast_1d(np.asarray(Z_targets, dtype=float))
    result = np.full(targets.shape, np.nan)
    if T.size == 0:
        return result
    for k, z in enumerate(targets):
        if not math.isfinite(z):
            continue
        reached = np.nonzero(Z >= z)[0]
        if reached.size == 0:
            continue
        i = int(reached[0])
        if i == 0:
            if Z[0] == z:
                result[k] = T[0]
            continue
        z0, z1 = Z[i - 1], Z[i]
        t0, t1 = T[i - 1], T[i]
        result[k] = t0 + (z - z0) * (t1 - t0) / (z1 - z0)
    return result


def arrival_time_error(T_sim, Z_sim, T_ref, Z_ref) -> dict:
    """Arrival-time error at the reference's Z values: ΔT_i = T_sim(Z_ref_i) - T_ref_i.

    T_sim(Z) is the first time the simulated front reaches Z (:func:`first_arrival_time`).
    Reports RMS = sqrt(mean ΔT²), max |ΔT| and the bias mean ΔT (negative: the simulated
    front arrives early), over the reference points the simulated front covers.
    """
    Tr, Zr = _clean(T_ref, Z_ref)
    Ts, Zs = _clean(T_sim, Z_sim)
    out = {
        "axis": "Z",
        "rms": None,
        "max_abs": None,
        "bias": None,
        "n_used": 0,
        "n_total": int(Tr.size),
        "covered_range": None,
        "sim_range": [float(np.min(Zs)), float(np.max(Zs))] if Zs.size else None,
        "reason": None,
    }
    if Ts.size < 2:
        out["reason"] = "simulation has fewer than 2 finite samples"
        return out
    t_arr = first_arrival_time(Ts, Zs, Zr)
    ok = np.isfinite(t_arr)
    out["n_used"] = int(ok.sum())
    if not ok.any():
        out["reason"] = (
            f"the simulated front (Z in [{Zs.min():.4g}, {Zs.max():.4g}]) reaches none of "
            "the reference Z values"
        )
        return out
    out.update(_difference_stats(t_arr[ok] - Tr[ok], Zr[ok]))
    return out


def best_time_shift(
    T_sim,
    Z_sim,
    T_ref,
    Z_ref,
    bounds: tuple[float, float] = (-1.0, 1.0),
    min_points: int = 3,
    n_scan: int = 201,
) -> dict:
    """Single time shift ΔT minimising the RMS front error of the shifted simulation.

    Shifted simulation: Z_sim as a function of T_sim + ΔT.  Objective:
    RMS(ΔT) = sqrt(mean_i (Z_sim(T_ref_i - ΔT) - Z_ref_i)²) over the reference points
    covered by the *shifted* simulated range (no extrapolation), with at least
    ``min_points`` points.  Minimised by a scan of ``n_scan`` shifts over ``bounds``
    followed by bounded Brent minimisation (``scipy.optimize.minimize_scalar``,
    method='bounded') around the best scanned shift.

    Sign: positive ΔT = the simulation runs ahead of the experiment and must be delayed
    by ΔT to match.  Returns the shift, the shifted RMS / max and the unshifted RMS.
    """
    Ts, Zs = _clean(T_sim, Z_sim)
    Tr, Zr = _clean(T_ref, Z_ref)
    lo, hi = float(bounds[0]), float(bounds[1])
    out: dict[str, Any] = {
        "shift": None,
        "rms_shifted": None,
        "max_abs_shifted": None,
        "rms_unshifted": None,
        "n_used": 0,
        "n_total": int(Tr.size),
        "covered_range": None,
        "bounds": [lo, hi],
        "at_bound": None,
        "sign_convention": "T_sim + shift; positive = simulation runs ahead of experiment",
        "reason": None,
    }
    if Ts.size < 2:
        out["reason"] = "simulation has fewer than 2 finite samples"
        return out
    if not hi > lo:
        raise ValueError(f"bounds must satisfy lo < hi, got {bounds}")

    def rms_at(shift: float) -> tuple[float, np.ndarray, np.ndarray]:
        covered, values = _interp_on_reference(Ts, Zs, Tr, shift)
        if covered.sum() < min_points:
            return math.inf, covered, values
        return _rms(values - Zr[covered]), covered, values

    cov0, values0 = _interp_on_reference(Ts, Zs, Tr, 0.0)
    if cov0.any():
        out["rms_unshifted"] = _f(_rms(values0 - Zr[cov0]))

    grid = np.linspace(lo, hi, max(int(n_scan), 3))
    scores = np.array([rms_at(s)[0] for s in grid])
    if not np.isfinite(scores).any():
        out["reason"] = (
            f"fewer than {min_points} reference points covered for every shift in "
            f"[{lo:g}, {hi:g}]"
        )
        return out
    k = int(np.argmin(scores))
    step = grid[1] - grid[0]
    a, b = max(lo, grid[k] - step), min(hi, grid[k] + step)
    # Brent's bounded search compares objective values: an infinite RMS (too few points
    # covered near the scan's edge) gives inf - inf there. A finite penalty above every
    # scanned RMS keeps the search on covered shifts; it is never the answer (res.fun must
    # beat the best scanned RMS below)
    penalty = 2.0 * float(np.max(scores[np.isfinite(scores)])) + 1.0
    res = minimize_scalar(lambda s: min(rms_at(s)[0], penalty), bounds=(a, b), method="bounded",
                          options={"xatol": 1e-6})
    shift = float(res.x) if np.isfinite(res.fun) and res.fun <= scores[k] else float(grid[k])
    best, covered, values = rms_at(shift)
    d = values - Zr[covered]
    out.update(
        shift=_f(shift),
        rms_shifted=_f(best),
        max_abs_shifted=_f(np.max(np.abs(d))),
        n_used=int(covered.sum()),
        covered_range=_range(Tr[covered]),
        at_bound=bool(abs(shift - lo) < 1e-3 * (hi - lo) or abs(shift - hi) < 1e-3 * (hi - lo)),
    )
    return out


def estimator_spread(T, Z_by_estimator: dict) -> dict:
    """Spread among front estimators: s(T) = max_k Z_k(T) - min_k Z_k(T) at each sample.

    Reports RMS over time sqrt(mean s²) and max s, over samples where every estimator is
    finite.  All estimators must be sampled at the same times ``T``.
    """
    names = list(Z_by_estimator)
    out: dict[str, Any] = {"rms": None, "max": None, "n_samples": 0, "estimators": names, "reason": None}
    if len(names) < 2:
        out["reason"] = "fewer than 2 front estimators"
        return out
    T = np.asarray(T, dtype=float).ravel()
    stack = np.vstack([np.asarray(Z_by_estimator[n], dtype=float).ravel() for n in names])
    if stack.shape[1] != T.size:
        raise ValueError("every estimator must have one value per time sample")
    ok = np.all(np.isfinite(stack), axis=0) & np.isfinite(T)
    out["n_samples"] = int(ok.sum())
    if not ok.any():
        out["reason"] = "no sample where every estimator is finite"
        return out
    s = stack[:, ok].max(axis=0) - stack[:, ok].min(axis=0)
    out.update(rms=_f(_rms(s)), max=_f(np.max(s)))
    return out


# ----------------------------------------------------------------------------- registry
@dataclass(frozen=True)
class Metric:
    """A registered metric: the function and a one-line description."""

    func: Callable[..., dict]
    description: str


METRICS: dict[str, Metric] = {
    "front_error": Metric(
        front_error,
        "RMS and max |ΔZ| of the front on the reference's T points (interpolated, no "
        "extrapolation)",
    ),
    "arrival_time_error": Metric(
        arrival_time_error,
        "RMS and max |ΔT| of the first arrival of the simulated front at the reference's Z",
    ),
    "best_time_shift": Metric(
        best_time_shift,
        "time shift ΔT (T_sim + ΔT; positive = simulation ahead) minimising RMS ΔZ, with "
        "the shifted RMS",
    ),
    "height_error": Metric(
        height_error,
        "RMS and max |ΔH| of the residual column height on the reference's τ points",
    ),
    "estimator_spread": Metric(
        estimator_spread,
        "max minus min Z among front estimators, RMS and max over time",
    ),
    "curve_error": Metric(
        curve_error,
        "generic RMS and max |Δy| on the reference's abscissae (no extrapolation)",
    ),
}

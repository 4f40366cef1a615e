"""Metrics of a sampled pressure or level signal: the low-pass filter, the band fraction,
the first impact (onset, peak, impulse), a window's peak and mean, and an RMS difference.

The targets :mod:`sphval.validation.targets.lobovsky` and
:mod:`sphval.validation.targets.spheric` apply these to a run's ``probes.csv`` with their
experiment's windows. Missing samples (the probe's kernel support nearly empty of fluid: a
dry sensor) count as gauge pressure 0 for every metric and before filtering - but a signal
with no sample at all (every one missing: the sensor never had fluid in its support) has no
band fraction, onset, peak, impulse or mean: each is None with the reason
:data:`NO_SAMPLES`, never a value made of zeros.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, filtfilt

__all__ = [
    "LOWPASS_HZ",
    "LOWPASS_ORDER",
    "NO_SAMPLES",
    "band_fraction",
    "mean_excess",
    "first_peak",
    "impulse",
    "lowpass",
    "peak",
    "range_verdict",
    "rms_difference",
    "window_mean",
]

#: Cut-off of the documented low-pass filter [Hz] (4th-order Butterworth, zero phase).
LOWPASS_HZ = 200.0
LOWPASS_ORDER = 4

#: the reason a metric of a signal without a single sample is None
NO_SAMPLES = "no samples: every sample is missing (no fluid in the probe's support at any time)"


def no_samples(y) -> bool:
    """True when ``y`` holds no sample: empty, or every value missing (NaN)."""
    return not bool(np.isfinite(np.asarray(y, dtype=float)).any())


# ----------------------------------------------------------------------------- signals
def lowpass(t, p, cutoff_hz: float = LOWPASS_HZ, order: int = LOWPASS_ORDER) -> np.ndarray:
    """Zero-phase Butterworth low-pass (scipy.signal.butter + filtfilt) of ``p`` sampled at
    the uniform times ``t`` [s]. NaN (missing) samples are taken as 0 first. Returned
    unchanged when the cut-off is at or above the Nyquist frequency or the signal is too
    short for filtfilt's padding; a signal with no sample (:func:`no_samples`) is returned
    as it is (all missing: there is nothing to filter)."""
    t = np.asarray(t, dtype=float)
    if no_samples(p):
        return np.asarray(p, dtype=float).copy()
    p = np.nan_to_num(np.asarray(p, dtype=float), nan=0.0)
    if t.size < 2:
        return p.copy()
    fs = 1.0 / float(np.median(np.diff(t)))
    if cutoff_hz >= 0.5 * fs:
        return p.copy()
    b, a = butter(order, cutoff_hz / (0.5 * fs))
    if p.size <= 3 * max(len(a), len(b)):
        return p.copy()
    return filtfilt(b, a, p)


def _in_window(T, P, T_ref, window):
    """(T, P) of the samples with T in ``window`` and in the reference's T range, a missing
    sample reading 0 (a dry sensor); None when there is none."""
    T = np.asarray(T, dtype=float)
    P = np.nan_to_num(np.asarray(P, dtype=float), nan=0.0)
    sel = (T >= window[0]) & (T <= window[1]) & (T >= T_ref[0]) & (T <= T_ref[-1])
    if not sel.any():
        return None
    return T[sel], P[sel]


def _no_sample_in(window) -> str:
    return f"no simulated sample with T in {list(window)}"


def _coverage(T, T_used, T_ref, window) -> dict:
    """Which part of ``window`` the used samples ``T_used`` (of all samples ``T``) cover:
    ``covered_T``, ``whole_window`` and the reason when it is not whole."""
    T = np.asarray(T, dtype=float)
    covered = [float(T_used[0]), float(T_used[-1])]
    step = float(np.median(np.diff(T))) if T.size > 1 else 0.0
    whole = covered[1] >= min(window[1], T_ref[-1]) - 1.5 * step
    return {"covered_T": covered, "whole_window": bool(whole),
            "reason": None if whole else f"the run covers T = {covered[0]:.2f}-{covered[1]:.2f} "
                                         f"of {list(window)} only"}


def band_fraction(T, P, T_ref, lo_ref, hi_ref, window) -> dict:
    """Fraction of the samples (T, P) with T in ``window`` whose P lies in [lo, hi], the
    band interpolated linearly onto T. Only samples inside the reference's T range count.
    None (with :data:`NO_SAMPLES`) for a signal without a sample."""
    if no_samples(P):
        return {"fraction": None, "n_used": 0, "covered_T": None, "reason": NO_SAMPLES}
    used = _in_window(T, P, T_ref, window)
    if used is None:
        return {"fraction": None, "n_used": 0, "covered_T": None,
                "reason": _no_sample_in(window)}
    Tw, Pw = used
    inside = (Pw >= np.interp(Tw, T_ref, lo_ref)) & (Pw <= np.interp(Tw, T_ref, hi_ref))
    return {"fraction": float(inside.mean()), "n_used": int(Tw.size),
            **_coverage(T, Tw, T_ref, window)}


def mean_excess(T, P, T_ref, median_ref, window) -> dict:
    """How far (T, P) sits above the reference's median over ``window``: the mean of
    P - median (the median interpolated linearly onto T) over the samples with T in the
    window and in the reference's T range, in P's units (the post-impact plateau's offset,
    which a band fraction only counts); a missing sample reads 0 as in :func:`band_fraction`.
    None (with the reason) without such a sample."""
    if no_samples(P):
        return {"mean_excess": None, "n_used": 0, "reason": NO_SAMPLES}
    used = _in_window(T, P, T_ref, window)
    if used is None:
        return {"mean_excess": None, "n_used": 0, "reason": _no_sample_in(window)}
    Tw, Pw = used
    d = Pw - np.interp(Tw, T_ref, median_ref)
    return {"mean_excess": float(d.mean()), "n_used": int(Tw.size),
            **_coverage(T, Tw, T_ref, window)}


def first_peak(x, y, onset_level: float, window: float) -> dict:
    """The first impact: onset = first x with y > ``onset_level``; peak = largest y within
    ``window`` of the onset (x is time, either axis); all None (with :data:`NO_SAMPLES`) for
    a signal without a sample."""
    if no_samples(y):
        return {"onset": None, "peak": None, "peak_time": None, "reason": NO_SAMPLES}
    x = np.asarray(x, dtype=float)
    y = np.nan_to_num(np.asarray(y, dtype=float), nan=0.0)
    above = np.flatnonzero(y > onset_level)
    if above.size == 0:
        return {"onset": None, "peak": None, "peak_time": None,
                "reason": f"never above {onset_level:g}"}
    on = x[above[0]]
    sel = (x >= on) & (x <= on + window)
    k = np.flatnonzero(sel)[int(np.argmax(y[sel]))]
    step = float(np.median(np.diff(x))) if x.size > 1 else 0.0
    complete = bool(x[-1] >= on + window - 1.5 * step)
    return {"onset": float(on), "peak": float(y[k]), "peak_time": float(x[k]),
            "reason": None if complete else f"the signal ends at {x[-1]:.4g}, before onset + {window:g}"}


def impulse(x, y, start: float | None, window: float) -> float | None:
    """Trapezoidal integral of y dx over [start, start + window]; None without a start or
    when the signal ends before start + window (an incomplete impulse is not reported), or
    has no sample."""
    if start is None or no_samples(y):
        return None
    x = np.asarray(x, dtype=float)
    y = np.nan_to_num(np.asarray(y, dtype=float), nan=0.0)
    sel = (x >= start) & (x <= start + window)
    step = float(np.median(np.diff(x))) if x.size > 1 else 0.0
    if sel.sum() < 2 or x[-1] < start + window - 1.5 * step:
        return None
    return float(np.trapezoid(y[sel], x[sel]))


def peak(x, y, window) -> dict:
    """Largest y with x in ``window`` and its x; None (with :data:`NO_SAMPLES`) for a signal
    without a sample."""
    if no_samples(y):
        return {"peak": None, "peak_time": None, "reason": NO_SAMPLES}
    x = np.asarray(x, dtype=float)
    y = np.nan_to_num(np.asarray(y, dtype=float), nan=0.0)
    sel = (x >= window[0]) & (x <= window[1])
    if not sel.any():
        return {"peak": None, "peak_time": None, "reason": f"no sample in {list(window)}"}
    k = np.flatnonzero(sel)[int(np.argmax(y[sel]))]
    return {"peak": float(y[k]), "peak_time": float(x[k]), "reason": None}


def range_verdict(value: float | None, lo: float, hi: float) -> dict:
    """Where ``value`` lies against the range [lo, hi] (an experiment's 2.5-97.5 % spread of
    a quantity over its repetitions): ``verdict`` "within", "below" or "above", and
    ``distance`` to the range (0 inside, lo - value below, value - hi above; the units of the
    range). None for both (with the reason) without a value."""
    if not lo <= hi:
        raise ValueError(f"range_verdict: lower end {lo!r} above the upper end {hi!r}")
    if value is None or not np.isfinite(value):
        return {"verdict": None, "distance": None, "reason": "no value to score"}
    value = float(value)
    if value < lo:
        return {"verdict": "below", "distance": float(lo - value), "reason": None}
    if value > hi:
        return {"verdict": "above", "distance": float(value - hi), "reason": None}
    return {"verdict": "within", "distance": 0.0, "reason": None}


def window_mean(x, y, window) -> float | None:
    """Mean of y over the samples with x in ``window`` (None if there are none, or the signal
    has no sample at all)."""
    if no_samples(y):
        return None
    x = np.asarray(x, dtype=float)
    y = np.nan_to_num(np.asarray(y, dtype=float), nan=0.0)
    sel = (x >= window[0]) & (x <= window[1])
    return float(y[sel].mean()) if sel.any() else None


def rms_difference(x, y, x_ref, y_ref, window) -> dict:
    """RMS of y - y_ref(x) (reference interpolated linearly) over the samples with x in
    ``window`` and inside the reference's range."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    sel = (x >= window[0]) & (x <= window[1]) & (x >= x_ref[0]) & (x <= x_ref[-1]) & np.isfinite(y)
    if not sel.any():
        return {"rms": None, "n_used": 0, "covered": None, "reason": "no sample in the window"}
    d = y[sel] - np.interp(x[sel], x_ref, y_ref)
    return {"rms": float(np.sqrt(np.mean(d * d))), "n_used": int(sel.sum()),
            "covered": [float(x[sel][0]), float(x[sel][-1])], "reason": None}

"""Metrics against one swept parameter, one line per combination of the others."""

from __future__ import annotations

import math

from ...validation.reference import PRIMARY_FRONT_REFERENCE
from ..analysis import AT_REST_LABEL, diagnostics_summary
from ..data import Run, fmt_value, value_sort_key
from .common import Figure, FigureWriter, hashable, no_data, style, summary_value

__all__ = ["PARAM_METRICS", "parameter_figure"]

PARAM_METRICS = [
    ("front_rms_Z", "RMS ΔZ vs Table 2"),
    ("front_rms_Z_shifted", "RMS ΔZ after best shift"),
    ("pressure_noise_max", "max pressure noise"),
    ("max_density_error", "max |ρ/ρ₀ − 1|"),
    ("at_rest_speed_ratio", AT_REST_LABEL),
]


def parameter_figure(fw: FigureWriter, stem: str, runs: list[Run], axis: str,
                     other_axes: list[str]) -> Figure | None:
    vals = sorted({hashable(r.param(axis)) for r in runs}, key=value_sort_key)
    if len(vals) < 2:
        return None
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals)
    xpos = {v: (float(v) if numeric else i) for i, v in enumerate(vals)}
    diag = {r.key: diagnostics_summary(r) for r in runs}

    def value(r: Run, mkey: str) -> float | None:
        v = diag[r.key].get(mkey) if mkey in diag[r.key] else summary_value(r, mkey)
        return v if v is not None and math.isfinite(v) else None

    # only the metrics some run has (a tank at rest has no front error)
    metrics = [(k, n) for k, n in PARAM_METRICS if any(value(r, k) is not None for r in runs)]
    if not metrics:
        return None
    fig, axes = fw.new(1, len(metrics), width=3.0 * len(metrics), height=3.4)
    series: dict[tuple, list[Run]] = {}
    for r in runs:
        series.setdefault(tuple(hashable(r.param(a)) for a in other_axes), []).append(r)
    skeys = sorted(series, key=lambda k: tuple(value_sort_key(v) for v in k))
    for ax, (mkey, mname) in zip(axes.flat, metrics):
        any_drawn = False
        for i, sk in enumerate(skeys):
            pts = []
            for r in series[sk]:
                v = value(r, mkey)
                if v is not None:
                    pts.append((xpos[hashable(r.param(axis))], v))
            if not pts:
                continue
            pts.sort()
            lab = ", ".join(f"{a}={fmt_value(v)}" for a, v in zip(other_axes, sk)) or "runs"
            ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=lab, **style(i))
            any_drawn = True
        if not any_drawn:
            no_data(ax)
        ax.set_title(mname)
        ax.set_xlabel(axis)
        if not numeric:
            ax.set_xticks(range(len(vals)), [fmt_value(v) for v in vals], rotation=20)
            ax.set_xlim(-0.5, len(vals) - 0.5)
        if any_drawn and ax is axes.flat[0]:
            ax.legend()
    return fw.save(fig, stem, f"Metrics against {axis} (default front estimator, "
                   "Table 2 errors where the run's n² is Martin & Moyce's).", [PRIMARY_FRONT_REFERENCE])

"""Report section: the impact loads of every run that has them, one row per run.

For each run scored against Lobovsky et al. (2014): the first peaks of sensors 1-3 as the
point probe reads them and as the wall sensor does (extrapolated to the wall face, interval
means, with the fluid's acceleration and, in Adami's fixed-wall form, with the hydrostatic
term only; :mod:`sphval.solver.probes`) beside the experiment's, sensor 2's band fraction, and
the gap above the floor and the downstream wall that were dry at the start. A figure shows
sensor 2's first peak against dx per scheme choice, so that convergence (or its absence)
is visible. A second table scores each sensor's (1-4) first peak against Table 2's
2.5-97.5 % range of the peak over the experiment's 100 repetitions, under the raw signal and
under the declared sensor protocol side by side, with the protocol's sensitivity band over
its stated filters (:mod:`sphval.validation.targets.lobovsky`). The numbers are the runs'
metrics.json summaries; nothing is recomputed here.
"""

from __future__ import annotations

from ...solver.config import FIELDS
from ...validation.targets import lobovsky
from ..data import Run, sort_key
from ..html import Table, esc, figure_html, num
from .context import Context, Section

#: the settings a load-deciding choice is made of (shown per run)
CHOICES = ("wall_model", "density_diffusion", "sound_speed", "h_over_dx")
#: the limits of the loads issue, shown beside the table (nothing is tuned to them)
PEAK_TOLERANCE = 0.25
GAP_LIMIT_DX = 0.6


def _summary(r: Run) -> dict:
    return (r.metrics or {}).get("summary") or {}


def _has_loads(r: Run) -> bool:
    s = _summary(r)
    return "p2_peak" in s or "floor_gap_dx" in s or "p1_first_peak" in s


def applies(ctx: Context) -> bool:
    return any(_has_loads(r) for r in ctx.completed)


def _choice_label(r: Run) -> str:
    return ", ".join(f"{k}={r.config.get(k, FIELDS[k].default)}" for k in CHOICES)


def _ratio_cell(value, exp) -> str:
    if value is None or exp in (None, 0):
        return num(value, ".2f")
    return f"{num(value, '.2f')} <small>({value / exp:.2f}×)</small>"


def _table(runs: list[Run], axes) -> str:
    headers = ["run", "dx [m]"]
    for n in (1, 2, 3):
        headers += [f"sensor {n} point", f"sensor {n} wall", f"sensor {n} wall (g)",
                    f"sensor {n} exp"]
    headers += ["sensor 2 band (point)", "sensor 2 band (wall)", "sensor 2 band (wall, g)",
                "sensor 2 plateau − median [ρgH] (protocol)", "floor gap [dx]", "wall gap [dx]"]
    t = Table(headers, left=(0,))
    for r in sorted(runs, key=lambda r: sort_key(r, axes)):
        s = _summary(r)
        row = [esc(r.label), num(r.config.get("dx"))]
        for n in (1, 2, 3):
            exp = s.get(f"p{n}_peak_exp")
            row += [_ratio_cell(s.get(f"p{n}_peak"), exp), _ratio_cell(s.get(f"p{n}_peak_w"), exp),
                    _ratio_cell(s.get(f"p{n}_peak_g"), exp), num(exp, ".2f")]
        row += [num(s.get("p2_band_fraction"), ".2f"), num(s.get("p2_band_fraction_w"), ".2f"),
                num(s.get("p2_band_fraction_g"), ".2f"), num(s.get("p2_plateau_excess_p"), "+.2f"),
                num(s.get("floor_gap_dx"), ".2f"), num(s.get("wall_gap_dx"), ".2f")]
        t.row(row)
    return t.html()


def _verdict_cell(s: dict, n: int, suffix: str) -> str:
    """A first peak with its verdict against Table 2's range (and the distance outside)."""
    value, verdict = s.get(f"p{n}_first_peak{suffix}"), s.get(f"p{n}_peak_verdict{suffix}")
    if value is None or verdict is None:
        return num(value, ".2f")
    dist = s.get(f"p{n}_peak_range_distance{suffix}")
    sign = {"above": "+", "below": "−"}.get(verdict)
    extra = f" {sign}{dist:.2f}" if sign and dist is not None else ""
    return f"{num(value, '.2f')} <small>{esc(verdict)}{extra}</small>"


def _band_cell(s: dict, n: int) -> str:
    lo, hi = s.get(f"p{n}_peak_sens_min"), s.get(f"p{n}_peak_sens_max")
    return "–" if lo is None or hi is None else f"{num(lo, '.2f')}–{num(hi, '.2f')}"


def range_table(runs: list, axes=None) -> str:
    """Per run and sensor 1-4: the first peak raw and under the declared protocol, each with
    its verdict against Table 2's [p025, p975] (the range is in the header), and the
    protocol's sensitivity band over :data:`~sphval.validation.targets.lobovsky.SENSITIVITY_HZ`."""
    headers = ["run", "dx [m]"]
    for n in (1, 2, 3, 4):
        r = lobovsky.table2(f"sensor{n}")
        head = f"sensor {n}, Table 2 {r['median']:.2f} [{r['p025']:.2f}, {r['p975']:.2f}]"
        headers += [f"{head}: raw", f"sensor {n}: protocol", f"sensor {n}: protocol band"]
    t = Table(headers, left=(0,))
    ordered = sorted(runs, key=lambda r: sort_key(r, axes)) if axes is not None else runs
    for r in ordered:
        s = _summary(r)
        row = [esc(r.label), num(r.config.get("dx"))]
        for n in (1, 2, 3, 4):
            row += [_verdict_cell(s, n, ""), _verdict_cell(s, n, "_p"), _band_cell(s, n)]
        t.row(row)
    return t.html()


def range_text() -> str:
    filters = ", ".join(f"{f:g}" for f in lobovsky.SENSITIVITY_HZ)
    return (f"<p>First-impact peaks (onset P &gt; {lobovsky.ONSET_P:g}, the largest P within "
            f"{lobovsky.IMPACT_WINDOW_T:g} in T) against Table 2 of Lobovský et al. (2014): the "
            f"median and the 2.5–97.5 % range of the peak over 100 repetitions, in ρgH. One run "
            f"is one sample of that spread: 'within' is the verdict, the distance outside the "
            f"range is in ρgH. Raw: the point probe as sampled (20 kHz). Protocol (declared, "
            f"docs/scheme.md): the wall sensor in its fixed-wall form, read on the face "
            f"(pressure_sensor_size as the run was made), zero-phase {lobovsky.PROTOCOL_ORDER}th-"
            f"order Butterworth at {lobovsky.PROTOCOL_LOWPASS_HZ:g} Hz. Protocol band: its first "
            f"peak under cut-offs of {filters} Hz (those below the run's Nyquist frequency). "
            f"Face sizes are not covered: each run is read at the size it was made with, and "
            f"other sizes need other runs. A dash: the run has no such signal (a run written "
            f"before the wall sensor has no protocol) or no peak.</p>")


def _peak_figure(ctx: Context, runs: list[Run]) -> str:
    groups: dict[str, list[Run]] = {}
    for r in runs:
        if _summary(r).get("p2_peak") is not None:
            groups.setdefault(_choice_label(r), []).append(r)
    if not groups:
        return ""
    fig, axes = ctx.fw.new(width=7.0, height=4.0)
    ax = axes[0, 0]
    exp = None
    for label, members in sorted(groups.items()):
        members.sort(key=lambda r: -float(r.config["dx"]))
        dx = [float(r.config["dx"]) for r in members]
        for key, style, name in (("p2_peak", "o-", "point"), ("p2_peak_w", "s--", "wall"),
                                 ("p2_peak_g", "^:", "wall (g)")):
            y = [_summary(r).get(key) for r in members]
            if any(v is not None for v in y):
                ax.plot(dx, [float("nan") if v is None else v for v in y], style,
                        label=f"{name}: {label}")
        exp = _summary(members[0]).get("p2_peak_exp", exp)
    if exp is not None:
        ax.axhline(exp, color="k", lw=1.5, label="experiment (median)")
        ax.axhspan(exp * (1 - PEAK_TOLERANCE), exp * (1 + PEAK_TOLERANCE), color="0.85",
                   label=f"±{PEAK_TOLERANCE:.0%}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.invert_xaxis()
    ax.set_xlabel("dx [m]")
    ax.set_ylabel("sensor 2 first peak p/(ρ₀gH)")
    ax.legend(fontsize=6, loc="best")
    return figure_html(ctx.fw.save(fig, "loads_sensor2_peak_vs_dx",
                                   "Sensor 2's first-impact peak against dx, per scheme choice: "
                                   "point probe and wall sensor, against the experiment's median"))


def render(ctx: Context) -> str:
    runs = [r for r in ctx.completed if _has_loads(r)]
    return (f"<p>First-impact peaks in ρ₀gH (ratio to the experiment in brackets), sensor 2's "
            f"band fraction over T ∈ [2, 7], and the median gap above the initially dry floor "
            f"and downstream wall in dx (ideal 0.5). The loads issue's targets: peaks within "
            f"±{PEAK_TOLERANCE:.0%}, band fraction ≥ 0.8, gap ≤ {GAP_LIMIT_DX} dx. The point "
            f"probe is read h into the fluid; the wall sensor on the face, extrapolated with "
            f"the hydrostatic and the fluid's acceleration term; the wall sensor (g) on the "
            f"face with the hydrostatic term only (Adami et al.'s form for a fixed wall, the "
            f"pressure their wall model applies). A dash is a value the run does not have: a "
            f"sensor with no sample at all (every one missing, no fluid in its support) has "
            f"no peak and no band fraction, never one computed from zeros.</p>"
            + _table(runs, ctx.axes) + _peak_figure(ctx, runs)
            + range_text() + range_table(runs, ctx.axes))


SECTION = Section("loads", "Impact loads and dry-surface gaps", applies, render)

"""Report section: impact pressures and water levels (Lobovsky et al. 2014, SPHERIC Test 2).

Reads each run's ``probes.csv`` and the ``pressure`` block of its ``metrics.json``
(:mod:`sphval.validation.targets.lobovsky`, :mod:`sphval.validation.targets.spheric`); never simulates. :func:`pressure_section` returns the
section's HTML, or None when no completed run has probes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ...io import rundir
from ...solver.config import FIELDS
from ...solver.setup import scheme_of
from ...validation.nondim import impact_pressure, impact_time
from ...validation.pressure import LOWPASS_HZ, LOWPASS_ORDER, lowpass
from ...validation.reference import LOBOVSKY_H_M, load_reference
from ..data import Run
from ..figures.common import FigureWriter, no_data, style
from ..html import Table, esc, figure_html, num
from . import loads
from .context import Section

__all__ = ["draw_lobovsky_sensor", "pressure_section"]

LOBOVSKY_T_LABEL = "T = t√(g/H), H = 0.3 m"
LOBOVSKY_P_LABEL = "p/(ρ₀gH)"


def _probes(run: Run) -> pd.DataFrame | None:
    path = Path(run.path) / rundir.PROBES
    if not path.is_file():
        return None
    try:
        return rundir.read_numeric_csv(path)
    except rundir.RunDirError:
        return None


def _block(run: Run) -> dict | None:
    b = (run.metrics or {}).get("pressure")
    return b if isinstance(b, dict) and not b.get("reason") else None


def _variant(run: Run) -> str:
    """The run's scheme, plus its density-error guard where that is not the default."""
    text = scheme_of(run.config)
    limit = run.config.get("density_error_limit", FIELDS["density_error_limit"].default)
    if limit != FIELDS["density_error_limit"].default:
        text += f", guard {limit:g}"
    return text


def _label(run: Run) -> str:
    scheme = _variant(run)
    short = scheme.replace("paper as written", "paper")
    text = f"{short}, dx={run.dx:g}" if run.dx is not None else short
    if not run.completed:
        t = run.meta.get("t_reached_s")
        text += " (failed" + (f" at t = {t:.3g} s)" if t is not None else ")")
    return text


def _order(runs: list[Run]) -> list[Run]:
    return sorted(runs, key=lambda r: (scheme_of(r.config), -(r.dx or 0.0)))


def _sensor2_band(ax) -> None:
    """Lobovsky sensor 2: the experiment's 2.5-97.5 % band and its median."""
    lo = load_reference("lobovsky-sensor2-p025")
    med = load_reference("lobovsky-sensor2-median")
    hi = load_reference("lobovsky-sensor2-p975")
    ax.fill_between(lo.x, lo.y, hi.y, color="0.8", label="experiment 2.5-97.5 %", rasterized=True)
    ax.plot(med.x, med.y, color="k", lw=1.0, label="experiment median")


def _sensor_signal(run: Run, k: int):
    """(T, raw p/(ρ₀gH), low-passed p/(ρ₀gH)) of Lobovsky sensor ``k`` of a run's probes, or
    None without that probe; missing (dry) samples are 0 in the raw signal."""
    fr = _probes(run)
    col = f"p_sensor{k}_Pa"
    if fr is None or col not in fr:
        return None
    t = fr.t_s.to_numpy(dtype=float)
    raw = fr[col].to_numpy(dtype=float)
    rho0 = float(run.config.get("rho0", 1000.0))
    return (impact_time(t, LOBOVSKY_H_M, run.g),
            impact_pressure(np.nan_to_num(raw), rho0, LOBOVSKY_H_M, run.g),
            impact_pressure(lowpass(t, raw), rho0, LOBOVSKY_H_M, run.g))


def draw_lobovsky_sensor(ax, runs: list[Run], k: int) -> list[str]:
    """One panel of Lobovsky sensor ``k`` (1-4): sensor 2 with the experiment's band and
    median and each run's raw (pale) and low-passed signal; sensors 1, 3, 4 with the
    digitised experimental curve and each run's low-passed signal. Returns the references
    drawn."""
    if k == 2:
        _sensor2_band(ax)
        cites = ["lobovsky-sensor2-median"]
    else:
        ref = load_reference(f"lobovsky-sensor{k}")
        ax.plot(ref.x, ref.y, "k.", ms=2, label="experiment (digitised)")
        cites = [f"lobovsky-sensor{k}"]
    for i, r in enumerate(_order(runs)):
        sig = _sensor_signal(r, k)
        if sig is None:
            continue
        T, raw, smooth = sig
        st = style(i)
        if k == 2:
            ax.plot(T, raw, color=st["color"], lw=0.5, alpha=0.35, rasterized=True)
            ax.plot(T, smooth, label=f"{_label(r)} (filtered; raw pale)", **st)
        else:
            ax.plot(T, smooth, label=_label(r), lw=1.0, **st)
    ax.set_xlim(0, 7.2)
    ax.set_ylim(-0.5, 4.0)
    if k == 2:
        ax.set_title("sensor 2 (z = 15 mm)", fontsize=9)
        ax.set_ylabel(LOBOVSKY_P_LABEL)
        ax.legend(fontsize=7, loc="upper right")
    else:
        ax.set_title(f"sensor {k}", fontsize=9)
        ax.set_xlabel(LOBOVSKY_T_LABEL)
    return cites


def _lobovsky_figures(fw: FigureWriter, runs: list[Run], cites: set) -> list:
    schemes = sorted({scheme_of(r.config) for r in runs})
    figs = []
    fig, axes = fw.new(len(schemes), 1, width=7.6, height=3.0 * len(schemes), sharex=True)
    for ax, scheme in zip(axes[:, 0], schemes):
        draw_lobovsky_sensor(ax, [r for r in runs if scheme_of(r.config) == scheme], 2)
        ax.set_title(f"sensor 2 (z = 15 mm), {scheme}", fontsize=9)
    axes[-1, 0].set_xlabel(LOBOVSKY_T_LABEL)
    cites.update({"lobovsky-sensor2-median"})
    figs.append(fw.save(fig, "pressure_lobovsky_sensor2",
                        "Lobovsky et al. (2014) sensor 2: the experiment's 2.5-97.5 % band and median, "
                        f"each run's raw probe signal (pale) and its {LOWPASS_HZ:g} Hz zero-phase "
                        f"{LOWPASS_ORDER}th-order Butterworth low-pass (solid); missing (dry) "
                        "samples drawn as 0. Values beyond the axis are clipped.",
                        ["lobovsky-sensor2-median"]))
    fig, axes = fw.new(1, 3, width=10.5, height=3.2, sharey=True)
    for ax, k in zip(axes[0], (1, 3, 4)):
        draw_lobovsky_sensor(ax, runs, k)
    axes[0, 0].set_ylabel(LOBOVSKY_P_LABEL + " (filtered)")
    axes[0, -1].legend(fontsize=6)
    cites.update({f"lobovsky-sensor{k}" for k in (1, 3, 4)})
    figs.append(fw.save(fig, "pressure_lobovsky_sensors_1_3_4",
                        "Lobovsky et al. (2014) sensors 1, 3, 4 (z = 3, 30, 80 mm): one digitised "
                        f"curve each, and every run's {LOWPASS_HZ:g} Hz low-passed probe signal.",
                        [f"lobovsky-sensor{k}" for k in (1, 3, 4)]))
    return figs


def _spheric_figures(fw: FigureWriter, runs: list[Run], cites: set) -> list:
    fig, axes = fw.new(2, 2, width=9.5, height=6.0, sharex=True)
    panels = [("P1", "p_P1_Pa", "spheric-P1", "p [Pa]"), ("P3", "p_P3_Pa", "spheric-P3", "p [Pa]"),
              ("H2", None, "spheric-H2", "water height [m]"), ("H4", None, "spheric-H4", "water height [m]")]
    for ax, (name, col, refname, ylabel) in zip(axes.ravel(), panels):
        ref = load_reference(refname)
        ax.plot(ref.x, ref.y, color="k", lw=0.8, label="experiment")
        cites.add(refname)
        for i, r in enumerate(_order(runs)):
            fr = _probes(r)
            if fr is None:
                continue
            c = col
            if c is None:  # the level column the metrics matched to this probe
                lv = ((_block(r) or {}).get("levels") or {}).get(name)
                c = lv.get("column") if lv else None
            if c is None or c not in fr:
                continue
            t = fr.t_s.to_numpy(dtype=float)
            y = fr[c].to_numpy(dtype=float)
            st = style(i)
            if col is not None:
                ax.plot(t, np.nan_to_num(y), color=st["color"], lw=0.5, alpha=0.35, rasterized=True)
                ax.plot(t, lowpass(t, y), label=f"{_label(r)} (filtered; raw pale)", **st)
            else:
                ax.plot(t, y, label=_label(r), **st)
        ax.set_title(name, fontsize=9)
        ax.set_ylabel(ylabel)
        ax.set_xlim(0, max([2.0] + [float(r.config.get("t_end", 0)) for r in runs]))
    for ax in axes[-1]:
        ax.set_xlabel("t [s] from the release")
    axes[0, 0].legend(fontsize=7)
    return [fw.save(fig, "pressure_spheric",
                    "SPHERIC Test 2 (Kleefsman et al. 2005): pressure P1, P3 on the box face "
                    f"(raw pale, {LOWPASS_HZ:g} Hz low-pass solid; missing samples as 0) and water "
                    "heights H2, H4 (the data file's numbering), against the measured series.",
                    ["spheric-P1", "spheric-P3", "spheric-H2", "spheric-H4"])]


def _effects_figure(fw: FigureWriter, runs: list[Run], metrics: list[tuple[str, str, str]],
                    stem: str, caption: str):
    """x = dx (log), one line per scheme variant, one panel per metric (raw solid, filtered
    dashed); completed runs only (a failed run's metrics cover part of the window)."""
    runs = [r for r in runs if r.completed]
    schemes = sorted({_variant(r) for r in runs})
    if len({r.dx for r in runs}) < 2 and len(schemes) < 2:
        return None
    fig, axes = fw.new(1, len(metrics), width=3.4 * len(metrics), height=3.0)
    drew = False
    for ax, (key, exp_key, ylabel) in zip(axes[0], metrics):
        exp_val = None
        panel = False
        for i, scheme in enumerate(schemes):
            rs = sorted([r for r in runs if _variant(r) == scheme], key=lambda r: r.dx)
            for suffix, ls in (("", "-"), ("_f", "--")):
                xs = [r.dx for r in rs if (r.metrics or {}).get("summary", {}).get(key + suffix) is not None]
                ys = [r.metrics["summary"][key + suffix] for r in rs
                      if (r.metrics or {}).get("summary", {}).get(key + suffix) is not None]
                if xs:
                    ax.plot(xs, ys, marker="o", ls=ls, color=style(i)["color"],
                            label=f"{scheme}{' (filtered)' if suffix else ''}")
                    panel = drew = True
            for r in rs:
                exp_val = (r.metrics or {}).get("summary", {}).get(exp_key) if exp_key else exp_val
        if exp_val is not None:
            ax.axhline(exp_val, color="k", lw=0.8, label="experiment")
        ax.set_xscale("log")
        ticks = sorted({r.dx for r in runs})
        ax.set_xticks(ticks, [f"{v:g}" for v in ticks])
        ax.minorticks_off()
        ax.set_xlabel("dx [m]")
        ax.set_ylabel(ylabel)
        if not panel:  # e.g. a sensor without samples in every run: its metric is None
            no_data(ax, "no run has this value")
    if not drew:
        return None
    next(ax for ax in axes[0] if ax.get_legend_handles_labels()[0]).legend(fontsize=6)
    return fw.save(fig, stem, caption)


def _status(run: Run) -> str:
    if run.completed:
        return "completed"
    return f'<span class="failed" title="{esc(run.reason or "")}">failed</span>'


def _missing_cell(fraction) -> str:
    """The missing-samples cell; a sensor with no sample at all says that it has no metrics
    (its band fraction, peak and impulse are None: sphval.validation.pressure.NO_SAMPLES)."""
    if fraction is not None and fraction >= 1.0:
        return '<span class="failed">100 % – no samples, no metrics</span>'
    return num(fraction, ".1%")


def _lobovsky_table(runs: list[Run]) -> str:
    t = Table(["run", "key", "scheme", "dx [m]", "status", "signal", "band fraction", "T covered",
               "onset T", "peak P", "peak T", "impulse", "missing"], left=(0, 1, 2, 4, 5))
    exp_done = False
    for r in _order(runs):
        b = _block(r)
        s2 = (b or {}).get("sensors", {}).get("sensor2")
        if s2 is None:
            continue
        if not exp_done:
            e = s2["experiment"]
            t.row(["experiment (median)", "", "", "", "", "", "", "", num(e.get("onset"), ".3f"),
                   num(e.get("peak"), ".3f"), num(e.get("peak_time"), ".3f"),
                   num(e.get("impulse"), ".3f"), ""])
            exp_done = True
        for kind in ("raw", "filtered"):
            m = s2[kind]
            cov = m["band"].get("covered_T")
            t.row([esc(r.label), f'<span class="mono">{esc(r.key)}</span>', esc(_variant(r)),
                   num(r.dx, ".4g"), _status(r), kind,
                   num(m["band"]["fraction"], ".3f", m["band"].get("reason")),
                   f"{cov[0]:.2f}-{cov[1]:.2f}" if cov else "–",
                   num(m.get("onset"), ".3f", m.get("reason")),
                   num(m.get("peak"), ".3f", m.get("reason")),
                   num(m.get("peak_time"), ".3f", m.get("reason")),
                   num(m.get("impulse"), ".3f", m.get("reason")),
                   _missing_cell(s2.get("missing_fraction"))])
    return t.html()


def _lobovsky_other_table(runs: list[Run]) -> str:
    t = Table(["run", "scheme", "dx [m]", "sensor", "peak P raw", "peak P filtered", "peak P exp",
               "peak T raw", "peak T filtered", "peak T exp"], left=(0, 1, 3))
    for r in _order(runs):
        for k in ("sensor1", "sensor3", "sensor4"):
            s = ((_block(r) or {}).get("sensors") or {}).get(k)
            if s is None:
                continue
            t.row([esc(r.label), esc(_variant(r)), num(r.dx, ".4g"), k,
                   num(s["raw"].get("peak"), ".3f", s["raw"].get("reason")),
                   num(s["filtered"].get("peak"), ".3f", s["filtered"].get("reason")),
                   num(s["experiment"].get("peak"), ".3f"), num(s["raw"].get("peak_time"), ".3f"),
                   num(s["filtered"].get("peak_time"), ".3f"),
                   num(s["experiment"].get("peak_time"), ".3f")])
    return t.html()


def _spheric_table(runs: list[Run]) -> str:
    t = Table(["run", "key", "scheme", "dx [m]", "sensor", "signal", "onset [s]", "peak [Pa]",
               "peak t [s]", "mean 0.8-2 s [Pa]"], left=(0, 1, 2, 4, 5))
    lv = Table(["run", "dx [m]", "level", "RMS ΔH [m]", "over t [s]"], left=(0, 2))
    for r in _order(runs):
        b = _block(r) or {}
        for name, s in (b.get("sensors") or {}).items():
            for kind in ("experiment", "raw", "filtered"):
                m = s[kind]
                t.row([esc(r.label), f'<span class="mono">{esc(r.key)}</span>',
                       esc(_variant(r)), num(r.dx, ".4g"), name, kind,
                       num(m.get("onset"), ".3f", m.get("reason")),
                       num(m.get("peak"), ".0f", m.get("reason")),
                       num(m.get("peak_time"), ".3f"),
                       num(m.get("quasi_steady_mean"), ".0f", m.get("quasi_steady_reason"))])
        for name, m in (b.get("levels") or {}).items():
            cov = m.get("covered")
            lv.row([esc(r.label), num(r.dx, ".4g"), f"{name} ({esc(m['column'])})",
                    num(m.get("rms"), ".4f", m.get("reason")),
                    f"{cov[0]:.2f}-{cov[1]:.2f}" if cov else "–"])
    return t.html() + "<h4>Water heights</h4>" + lv.html()


def _shown(ctx) -> list[Run]:
    """The completed runs, and the failed ones for the window they covered (marked failed);
    a run the sanity gate failed (sphval.solver.sanity) shows nothing: its numbers are not
    results."""
    return ctx.completed + [r for r in ctx.failed
                            if (r.meta.get("sanity") or {}).get("passed") is not False]


def pressure_section(fw: FigureWriter, runs: list[Run], cites: set) -> str | None:
    """HTML of the impact-pressure section, or None when no run has probes.csv. Failed runs
    (e.g. stopped by the density-error guard at the impact) are shown up to where they
    stopped, marked failed, with the part of the window they cover."""
    with_probes = [r for r in runs if (Path(r.path) / rundir.PROBES).is_file()]
    if not with_probes:
        return None
    lob = [r for r in with_probes if (_block(r) or {}).get("experiment") == "lobovsky-2014"]
    sph = [r for r in with_probes if (_block(r) or {}).get("experiment") == "spheric-test2"]
    conv = next(((_block(r) or {}).get("conventions") for r in lob + sph), None) or {}
    out = ["<p>Pressure probes and level gauges (<code>probes.csv</code>, "
           "<code>sphval.solver.probes</code>: a Shepard-normalised kernel sum of the fluid "
           "pressure at the sensor moved h into the fluid along the wall normal; a gauge reads "
           "the highest z where the kernel fluid fraction is at least 1/2). Conventions of the "
           "metrics (<code>sphval.validation.pressure</code>):</p><ul>"
           + "".join(f"<li><b>{esc(k)}</b>: {esc(v)}</li>" for k, v in conv.items()) + "</ul>"]
    if lob:
        out.append("<h3>Lobovsky et al. (2014), H = 300 mm</h3>")
        out += [figure_html(f) for f in _lobovsky_figures(fw, lob, cites)]
        out.append("<h4>Sensor 2 against the experiment's band</h4>" + _lobovsky_table(lob))
        out.append("<h4>Sensors 1, 3, 4: peak over T in [2, 7]</h4>" + _lobovsky_other_table(lob))
        out.append("<h4>Sensors 1-4: first peak against the experiment's spread (Table 2), raw "
                   "and under the declared sensor protocol</h4>" + loads.range_text()
                   + loads.range_table(_order(lob)))
        fig = _effects_figure(
            fw, lob, [("p2_band_fraction", None, "sensor-2 band fraction"),
                      ("p2_peak", "p2_peak_exp", "first peak p/(ρ₀gH)"),
                      ("p2_peak_T", "p2_peak_T_exp", "first peak T"),
                      ("p2_impulse", "p2_impulse_exp", "first-impact impulse")],
            "pressure_lobovsky_effects",
            "Effect of dx and of the scheme on the sensor-2 metrics, completed runs (raw solid, "
            "filtered dashed; black: the experiment's median).")
        if fig is not None:
            out.append("<h4>Effect of dx and of the scheme</h4>" + figure_html(fig))
    if sph:
        out.append("<h3>SPHERIC Test 2 (Kleefsman et al. 2005)</h3>")
        out += [figure_html(f) for f in _spheric_figures(fw, sph, cites)]
        out.append(_spheric_table(sph))
        fig = _effects_figure(
            fw, sph, [("P1_peak_Pa", "P1_peak_Pa_exp", "P1 first peak [Pa]"),
                      ("P1_peak_t_s", "P1_peak_t_s_exp", "P1 peak time [s]"),
                      ("H2_rms_m", None, "H2 RMS ΔH [m]")],
            "pressure_spheric_effects",
            "Effect of dx and of the scheme on the SPHERIC metrics (raw solid, filtered dashed; "
            "black: the experiment).")
        if fig is not None:
            out.append("<h4>Effect of dx and of the scheme</h4>" + figure_html(fig))
    others = [r for r in with_probes if r not in lob and r not in sph]
    if others:
        out.append("<p>Runs with probes but no matching experiment: "
                   + ", ".join(esc(r.label) for r in others) + ".</p>")
    return "\n".join(out)


def _applies(c) -> bool:
    return bool(c.completed) and any((Path(r.path) / rundir.PROBES).is_file()
                                     for r in c.completed + c.failed)


SECTION = Section("pressure", "Impact pressures and water levels", _applies,
                  lambda c: pressure_section(c.fw, _shown(c), c.cites))

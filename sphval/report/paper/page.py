"""The paper report's page: one section per figure of Yang & Peng, laid out as the paper
lays them out (Fig. 4, 5, 6a/6b, 8-9), then the wall check, the runs and the provenance.

Every section shows its panels, the paper's claim for that figure as measured statements
with verdicts (:mod:`sphval.report.paper.claims`), a line per claim saying whether it
matches the paper, and each run's cost with a link to its compact run folder.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import claims as C
from . import figures as F
from .sources import DeclaredRun, Missing, PaperRun

__all__ = ["PANEL_TIMES_2D", "PANEL_TIMES_3D", "render"]

#: Panel times [s] of Figs. 5 and 6 (the paper prints none): t sqrt(g/H1) = 0.8, 1.6, 2.4,
#: 3.2 for H1 = 0.15 m, from the release to the front's arrival at the end wall (~0.35 s),
#: fixed before any run of the paper's resolution was seen.
PANEL_TIMES_2D = (0.1, 0.2, 0.3, 0.4)
#: Panel times [s] of Figs. 8-9: the front at the column (~0.15 s), past it, at the end wall,
#: and the backflow onto the column.
PANEL_TIMES_3D = (0.1, 0.2, 0.3, 0.4, 0.6, 0.8)
#: Height of the 2D panels [m]: the reservoir's 0.15 m and a little above
SNAPSHOT_Z_MAX = 0.16

SCHEME_NAMES = {"paper": "paper's scheme", "default": "default scheme"}
KERNEL_NAMES = {"double-cosine": "double cosine", "gaussian": "Gaussian",
                "wendland-c2": "Wendland C2"}


@dataclass
class Section:
    ident: str
    title: str
    paper_says: str
    body: list[str] = field(default_factory=list)
    claims: list[C.Claim] = field(default_factory=list)


def _label(r: PaperRun) -> str:
    case, scheme, kernel = r.role
    return f"{scheme}: {KERNEL_NAMES.get(kernel, kernel)}"


def _pick(runs: Sequence[PaperRun], case: str, scheme: str | None = None,
          kernel: str | None = None) -> list[PaperRun]:
    return [r for r in runs if r.role[0] == case and (scheme is None or r.role[1] == scheme)
            and (kernel is None or r.role[2] == kernel)]


def _fmt(v: Any, spec: str = ".3g") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return format(v, spec)
    return str(v)


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(_fmt(c) for c in row) + " |" for row in rows]
    return out + [""]


def _hours(s: Any) -> str:
    if not isinstance(s, (int, float)):
        return "–"
    if s < 60:
        return f"{s:.0f} s"
    return f"{s / 3600:.2f} h" if s >= 3600 else f"{s / 60:.1f} min"


def _cost_lines(runs: Sequence[PaperRun]) -> list[str]:
    rows = []
    for r in runs:
        m = r.run.meta
        ex = m.get("execution") or {}
        rows.append([_label(r), f"[{r.spec.key}](runs/{r.spec.key}/)", m.get("n_fluid"),
                     m.get("n_wall"), m.get("n_steps"), _hours(m.get("wall_time_s")),
                     ex.get("threads"), ex.get("backend")])
    if not rows:
        return []
    return ["Cost of the runs drawn here:", ""] + _table(
        ["run", "folder", "fluid", "wall", "steps", "wall time", "threads", "backend"], rows)


def _claims_lines(claims: Sequence[C.Claim]) -> list[str]:
    if not claims:
        return []
    lines = ["The paper's claims, measured:", ""]
    for c in claims:
        unit = "" if c.unit in ("", "-") else c.unit
        value = _fmt(c.value) + (f" {unit}" if unit and c.value is not None else "")
        paper = (f"the paper's value: {_fmt(c.paper_value)}" if c.paper_value is not None
                 else (c.paper_note or ""))
        statement = c.statement if c.statement.rstrip().endswith((".", ")")) else c.statement + "."
        lines.append(f"- **{c.verdict}** ({c.run_label}): {statement} *Measured:* {c.measure} "
                     f"= **{value}**" + (f" ({c.reason})" if c.reason else "") + ". "
                     f"*Criterion:* {c.criterion}." + (f" *Paper:* {paper}." if paper else ""))
    lines.append("")
    match = [c for c in claims if c.verdict == "pass"]
    differ = [c for c in claims if c.verdict == "fail"]
    undecided = [c for c in claims if c.verdict not in ("pass", "fail")]
    if match:
        lines.append("**Matches the paper:** " + "; ".join(
            f"{c.short} ({c.run_label})" for c in match) + ".")
    if differ:
        lines.append("**Does not match the paper:** " + "; ".join(
            f"{c.short} ({c.run_label}: {_fmt(c.value)}"
            f"{' ' + c.unit if c.unit not in ('', '-') else ''})"
            for c in differ) + ".")
    if undecided:
        lines.append("**Undecided:** " + "; ".join(
            f"{c.short} ({c.run_label}: {c.reason or 'n/a'})" for c in undecided) + ".")
    return lines + [""]


def _missing_note(missing: Sequence[Missing], case: str) -> list[str]:
    here = [m for m in missing if m.role[0] == case]
    if not here:
        return []
    return ["> **Not yet run:** " + "; ".join(
        f"{m.role[1]} scheme, {KERNEL_NAMES.get(m.role[2], m.role[2])} ({m.spec.key}: {m.why})"
        for m in here) + ".", ""]


def _fig(name: str, caption: str) -> list[str]:
    return [f"![{caption}](figures/{name})", "", f"*{caption}*", ""]


# ----------------------------------------------------------------------------- sections
def section_fig4(runs, missing, figdir: Path) -> Section:
    s = Section("fig-4", "Fig. 4 — the surge front on dry bed I against Martin & Moyce",
                "“The simulated results agree with the experiment” (d1 = 0.1 m, H1 = 0.2 m, "
                "Δx = 1 mm, Δt = 5e-6 s).")
    here = _pick(runs, "dry-bed-1")
    s.body += _missing_note(missing, "dry-bed-1")
    if here:
        series = [(_label(r), r.run, ((r.run.metrics or {}).get("summary") or {})
                   .get("best_shift_T")) for r in here]
        s.body += _fig(F.front_dry_bed_1(series, figdir / "fig4_front.png"),
                       "X = x/d1 against T = t√(2g/d1): as run (left) and after each run's "
                       "best single time shift (right), with Martin & Moyce's Table 2 (n² = 2).")
        rows = []
        for r in here:
            sm = (r.run.metrics or {}).get("summary") or {}
            rows.append([_label(r), sm.get("front_rms_Z"), sm.get("front_max_abs_Z"),
                         sm.get("best_shift_T"), sm.get("front_rms_Z_shifted")])
        s.body += _table(["run", "RMS ΔX as run", "largest ΔX as run", "best shift ΔT",
                          "RMS ΔX after the shift"], rows)
        for r in here:
            s.claims.append(C.dry_bed_1_agreement(r))
    s.body += _cost_lines(here)
    return s


def section_fig5(runs, missing, figdir: Path) -> Section:
    s = Section("fig-5", "Fig. 5 — dry bed II: snapshots, front and depth against Ritter",
                "“Over the dry bed the water runs straight along the floor, with no rolled-up "
                "wave and no splash” (d1 = 0.38 m, H1 = 0.15 m, H2 = 0).")
    here = _pick(runs, "dry-bed-2")
    s.body += _missing_note(missing, "dry-bed-2")
    if here:
        s.body += _surge_figures(here, figdir, "fig5", "Water coloured by speed at the panel "
                                 "times; the dotted line is Ritter's shallow-water depth.",
                                 "The front against Ritter's 2√(gH1) t while it is inside "
                                 "the tank.")
        for r in here:
            s.claims += C.dry_bed_2_claims(r)
    s.body += _cost_lines(here)
    return s


def _surge_figures(here: Sequence[PaperRun], figdir: Path, stem: str, snap_caption: str,
                   front_caption: str) -> list[str]:
    """Figs. 5 and 6 alike: the snapshot panels, the front against the shallow-water
    solution, and its errors."""
    rows = [(_label(r), r.run) for r in here]
    return (_fig(F.snapshots_2d(rows, PANEL_TIMES_2D, figdir / f"{stem}_snapshots.png",
                                SNAPSHOT_Z_MAX), snap_caption)
            + _fig(F.fronts_2d(rows, figdir / f"{stem}_front.png"), front_caption)
            + _shallow_water_table(here))


def _shallow_water_table(here: Sequence[PaperRun]) -> list[str]:
    rows = []
    for r in here:
        an = (r.run.metrics or {}).get("analytical") or {}
        est = (r.run.metrics or {}).get("default_estimator")
        e = (an.get("by_estimator") or {}).get(est) or {}
        rows.append([_label(r), an.get("model"), e.get("x_rms_m"), e.get("x_bias_m"),
                     e.get("speed_ratio")])
    return _table(["run", "exact solution", "RMS Δx [m]", "mean Δx [m]",
                   "front speed / exact"], rows)


def section_fig6(runs, missing, figdir: Path) -> Section:
    s = Section("fig-6", "Fig. 6a/6b — wet bed: the double cosine and the Gaussian kernel",
                "“Over the wet bed the surge lifts the shallow water and its front rolls up. "
                "With the Gaussian kernel the front's roll-up is captured more clearly than "
                "with the double cosine, but the second rolled-up wave is clearly higher than "
                "in the experiment” (H2 = 0.018 m).")
    here = sorted(_pick(runs, "wet-bed"), key=lambda r: (r.role[1] != "paper",
                                                         r.role[2] != "double-cosine"))
    s.body += _missing_note(missing, "wet-bed")
    if here:
        s.body += _surge_figures(here, figdir, "fig6", "Columns: 6a the paper's scheme with the "
                                 "double cosine, 6b with the Gaussian, and the default scheme; "
                                 "the dotted line is Stoker's depth.",
                                 "The front against Stoker's bore while it is inside the tank.")
        for r in here:
            s.claims += C.wet_bed_claims(r)
        dc = _pick(here, "wet-bed", "paper", "double-cosine")
        ga = _pick(here, "wet-bed", "paper", "gaussian")
        if dc and ga:
            s.claims += C.kernel_comparison(dc[0], ga[0])
    s.body += _cost_lines(here)
    return s


def section_fig89(runs, missing, figdir: Path) -> Section:
    s = Section("fig-8-9", "Figs. 8–9 — 3D: the dam break against a square column",
                "“Before the front meets the column the 3D flow is like the 2D one; at the "
                "column it splashes and passes on both sides; at the end wall the two streams "
                "meet, and the backflow strikes the column again.”")
    here = sorted(_pick(runs, "column-3d"), key=lambda r: r.role[1] != "paper")
    sections2d = _pick(runs, "column-3d-section")
    s.body += _missing_note(missing, "column-3d") + _missing_note(missing, "column-3d-section")
    if here:
        cfg = here[0].run.config
        obstacle = (float(cfg["obstacle_x0"]), float(cfg["obstacle_x1"]),
                    float(cfg["obstacle_y0"]), float(cfg["obstacle_y1"]))
        rows = [(_label(r), r.run) for r in here]
        s.body += _fig(F.views_3d(rows, PANEL_TIMES_3D, figdir / "fig8_9_views.png", obstacle),
                       "Per run: side view (water anywhere across the width; Fig. 8) and top "
                       "view (the water's top height; Fig. 9), the column in grey.")
        s.body += _fig(F.force_3d(rows, figdir / "fig8_9_force.png"),
                       "The streamwise force of the water on the column (the paper shows none).")
        pairs = []
        for r in here:
            twin = [q for q in sections2d if q.role[1] == r.role[1]]
            claims3, centre = C.column_claims(r, twin[0] if twin else None)
            s.claims += claims3
            if twin and centre is not None:
                pairs.append((_label(r), centre[0], centre[1], twin[0].run))
        if pairs:
            s.body += _fig(F.section_front(pairs, figdir / "fig8_9_section.png", obstacle[0]),
                           "The 3D run's centre-line front against its 2D section (same Δx and "
                           "scheme, no column) until the column.")
    s.body += _cost_lines(here + sections2d)
    return s


def section_tank(runs, missing, figdir: Path) -> Section:
    s = Section("tank", "The wall check — water at rest at the paper's resolution",
                "Not a figure of the paper: its wall treatment, held still for 0.5 s.")
    here = _pick(runs, "hydrostatic-tank")
    s.body += _missing_note(missing, "hydrostatic-tank")
    rows = []
    for r in here:
        ar = (r.run.metrics or {}).get("at_rest") or {}
        rows.append([_label(r), ar.get("speed_ratio"), ar.get("passed")])
    if rows:
        s.body += _table(["run", "late max speed / (2 % √(gH))", "holds"], rows)
    s.body += _cost_lines(here)
    return s


SECTIONS = (section_fig4, section_fig5, section_fig6, section_fig89, section_tank)


def render(declared: Sequence[DeclaredRun], runs: list[PaperRun], missing: list[Missing],
           figdir: Path) -> tuple[str, list[str]]:
    """The page's Markdown and the figure files it references."""
    figdir.mkdir(parents=True, exist_ok=True)
    sections = [f(runs, missing, figdir) for f in SECTIONS]
    verdicts = [c for s in sections for c in s.claims]
    n_pass = sum(c.verdict == "pass" for c in verdicts)
    n_fail = sum(c.verdict == "fail" for c in verdicts)
    lines = ["# The paper, reproduced: Yang & Peng's dam breaks with SPH", "",
             "Every figure of Yang & Peng's paper (restated in docs/scheme.md and "
             "docs/equations.md) at its resolution — Δx = 1 mm in 2D, 0.01 m in 3D — run by "
             "sphval in the paper's scheme exactly as written and in sphval's default scheme, "
             "with each of the paper's qualitative claims turned into a number and a verdict "
             "(definitions: [docs/paper-claims.md](../paper-claims.md)). Rebuild this page with "
             "`sphval report paper --out docs` (from the result cache, or from `runs/` here "
             "without rerunning anything).", ""]
    if missing:
        lines += [f"> **Incomplete: {len(missing)} of {len(declared)} declared runs are not "
                  "here yet** (listed in their sections and under Runs); `sphval sweep paper "
                  "--dry-run` shows what they cost and how they split into sessions.", ""]
    lines += [f"Claims measured: {len(verdicts)}; matching the paper: {n_pass}; not matching: "
              f"{n_fail}; undecided: {len(verdicts) - n_pass - n_fail}.", ""]
    lines += [f"- [{s.title}](#{s.ident})" for s in sections] + [
        "- [Runs and provenance](#runs)", ""]
    for s in sections:
        lines += [f'<a id="{s.ident}"></a>', "", f"## {s.title}", "", f"The paper: {s.paper_says}",
                  ""]
        lines += s.body
        lines += _claims_lines(s.claims)
    lines += ['<a id="runs"></a>', "", "## Runs and provenance", ""]
    lines += ["The experiment's declared runs (`sphval/experiments/paper.toml`); the key is the "
              "hash of the run's resolved configuration, code version and solver schema "
              "(`gallery.json` lists them; a test checks them against the declaration).", ""]
    present = {r.spec.key: r for r in runs}
    rows = []
    for spec in declared:
        r = present.get(spec.key)
        if r is None:
            why = next(m.why for m in missing if m.spec.key == spec.key)
            rows.append([spec.key, spec.label, "missing: " + why, "–", "–"])
        else:
            m = r.run.meta
            rows.append([f"[{spec.key}](runs/{spec.key}/)", spec.label,
                         f"{_hours(m.get('wall_time_s'))} on "
                         f"{(m.get('execution') or {}).get('threads')} thread(s)",
                         m.get("sphval_version"), str(m.get("git_commit") or "–")[:10]])
    lines += _table(["key", "run", "wall time", "sphval", "commit"], rows)
    figures = sorted(p.name for p in figdir.iterdir())
    return "\n".join(lines).rstrip() + "\n", figures

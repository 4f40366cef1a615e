"""The paper's claims for each figure, measured on the runs of the page.

The measures themselves live in :mod:`sphval.validation.paper_claims` (pure functions over
water frames and time series, tested on synthetic fields); this module feeds them a run's
compact form and labels what they return for the page. The one claim measured from a run's
metrics rather than its frames, Fig. 4's agreement with Martin & Moyce, is defined here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...validation import paper_claims as PC
from .sources import PaperRun

__all__ = ["Claim", "FRONT_SHIFTED_LIMIT", "dry_bed_1_agreement", "dry_bed_2_claims",
           "wet_bed_claims", "kernel_comparison", "column_claims"]

#: Dry bed I's RMS front error after the best single time shift that counts as agreement
#: [X = x/d1]: the suite's threshold for the default scheme (README, `check ci`), near the
#: scatter of the experiment itself (Martin & Moyce's two column sizes differ by 0.05-0.07 in
#: T; measured-behaviour notes: an RMS of about 0.04 after one shift is what the data support).
FRONT_SHIFTED_LIMIT = 0.045


@dataclass(frozen=True)
class Claim:
    """A measured claim as the page shows it."""

    run_label: str
    short: str  # a few words naming the claim, for the matches / does-not-match lines
    statement: str
    measure: str
    value: float | None
    unit: str
    criterion: str
    verdict: str  # "pass" | "fail" | "n/a"
    paper_value: float | None = None
    paper_note: str | None = None
    reason: str | None = None
    detail: dict[str, Any] = field(default_factory=dict)


def _label(r: PaperRun) -> str:
    _, scheme, kernel = r.role
    return f"{scheme}, {kernel}"


def _wrap(r: PaperRun | str, c: Any) -> Claim:
    label = r if isinstance(r, str) else _label(r)
    return Claim(run_label=label, short=c.key.replace("-", " "), statement=c.statement,
                 measure=c.measure, value=c.value, unit=c.unit or "", criterion=c.criterion,
                 verdict=c.verdict, paper_value=c.paper_value, paper_note=c.paper_note,
                 reason=c.reason,
                 detail=dict(c.detail or {}))


def _num(v: Any) -> str:
    return "–" if v is None else f"{float(v):.3g}"


def dry_bed_1_agreement(r: PaperRun) -> Claim:
    """Fig. 4: "the results agree with the experiment", as the RMS front error after the
    best single time shift (the release of the experiment was not instantaneous: every code
    leads it by ~0.2 in T), against :data:`FRONT_SHIFTED_LIMIT`."""
    sm = (r.run.metrics or {}).get("summary") or {}
    value = sm.get("front_rms_Z_shifted")
    verdict = "n/a" if value is None else ("pass" if value <= FRONT_SHIFTED_LIMIT else "fail")
    return Claim(
        run_label=_label(r), short="front agrees with Martin & Moyce",
        statement="the simulated front agrees with the experiment",
        measure="RMS of X_sim − X over Table 2 (T ≤ 3.33) after the best single time shift",
        value=value, unit="", criterion=f"≤ {FRONT_SHIFTED_LIMIT} (the experiment's own scatter)",
        verdict=verdict, paper_value=None,
        paper_note="the paper shows the curves and gives no error",
        reason=("no front metrics" if value is None else
                f"as run {_num(sm.get('front_rms_Z'))}, leading the experiment by ΔT = "
                f"{_num(sm.get('best_shift_T'))}: its release was not instantaneous"),
        detail={"rms_unshifted": sm.get("front_rms_Z"), "best_shift_T": sm.get("best_shift_T")})


def dry_bed_2_claims(r: PaperRun) -> list[Claim]:
    """Fig. 5: no roll-up and no splash over the dry bed."""
    return [_wrap(r, c) for c in PC.dry_bed_claims(r.run.frames(), r.run.config)]


def wet_bed_claims(r: PaperRun) -> list[Claim]:
    """Fig. 6: the front lifts the layer and rolls up; the first jet and the second roll-up."""
    return [_wrap(r, c) for c in PC.wet_bed_claims(r.run.frames(), r.run.config)]


def kernel_comparison(dc: PaperRun, ga: PaperRun) -> list[Claim]:
    """Fig. 6a against 6b: the Gaussian's first roll-up clearer, its second roll-up higher."""
    return [_wrap("Gaussian vs double cosine", c) for c in
            PC.kernel_comparison_claims((dc.run.frames(), dc.run.config),
                                        (ga.run.frames(), ga.run.config))]


def column_claims(r: PaperRun, section: PaperRun | None
                  ) -> tuple[list[Claim], tuple[np.ndarray, np.ndarray] | None]:
    """Figs. 8-9: like 2D before the column, splash, both sides, the streams meet, the
    backflow strikes the column. Returns the claims and the 3D centre-line front (t, x) at
    the frames, for the figure."""
    ts = r.run.timeseries
    kwargs: dict[str, Any] = {}
    if "obstacle_force_x_N" in ts:
        kwargs.update(force_t=ts["t_s"].to_numpy(dtype=float),
                      force_x=ts["obstacle_force_x_N"].to_numpy(dtype=float))
    if section is not None:
        sts = section.run.timeseries
        kwargs.update(section_t=sts["t_s"].to_numpy(dtype=float),
                      section_front=sts["x_front_m"].to_numpy(dtype=float))
    frames = r.run.frames()
    found = PC.column_3d_claims(frames, r.run.config, **kwargs)
    centre = None
    if frames:
        cr = PC.column_run(frames, r.run.config)
        centre = (np.array([c.frame.t for c in cr.frames]), np.array([c.front for c in cr.frames]))
    return [_wrap(r, c) for c in found], centre

"""Figs. 5 and 6 (Jánosi et al.'s tank: d1 = 0.38 m, H1 = 0.15 m, 1.14 m long): the dry bed's
front that hugs the floor, the wet bed's plunging front and second roll-up, and the two kernels.

All measures read 2D frames from the instant the surge leaves the gate (x = d1) until its front
comes within ``WALL_CELLS`` of the end wall (x = tank_length): after that the run-up on the
end wall and its reflection make overturning water that the paper's claims are not about.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...io.frames import Frame
from .claim import (
    HEIGHT_RESOLUTION_CELLS,
    MIN_AIR_CELLS,
    MIN_FRAMES,
    PAPER_GIVES_NO_VALUE,
    WALL_CELLS,
    Claim,
    ClaimInputError,
    check_frames,
    config_value,
)
from .raster import (
    AirPocket,
    air_pockets,
    air_runs,
    body_front,
    bore_front,
    detached_clearance,
    main_body,
)

# Over a wet bed the bore is the water standing more than this many cells above the still
# layer's depth H2: the layer's surface is resolved to a cell, and the walls' stand-off and
# the layer's own ripples lift it by about one more.
BORE_MARGIN_CELLS = 2

_AIR = (f"a vertical run of at least {MIN_AIR_CELLS} dry cells under water: the raster's "
        f"one-cell closing fills every gap of 1-2 cells and the walls hold the water up to "
        f"2 dx off the floor, so {MIN_AIR_CELLS} cells is the smallest gap that is air")


@dataclass(frozen=True)
class Geometry2D:
    """The Jánosi tank as a run's config gives it [m]."""

    d1: float  # column_width: the gate
    h1: float  # column_height
    length: float  # tank_length
    h2: float  # downstream_depth
    kernel: str

    @classmethod
    def from_config(cls, config: Mapping[str, Any]) -> Geometry2D:
        dim = config.get("dim", 2) if isinstance(config, Mapping) else 2
        if dim != 2:
            raise ClaimInputError(f"paper claims: a 2D run's config is needed, got dim={dim!r}")
        g = cls(d1=config_value(config, "column_width"), h1=config_value(config, "column_height"),
                length=config_value(config, "tank_length"),
                h2=config_value(config, "downstream_depth", zero_ok=True),
                kernel=str(config.get("kernel", "unknown")))
        if not g.d1 < g.length:
            raise ClaimInputError("paper claims: column_width must be less than tank_length")
        return g


@dataclass(frozen=True)
class SurgeFrame:
    """A frame the Jánosi measures read: its main body and its front (the body's front over a
    dry bed, the bore's over a wet bed)."""

    frame: Frame
    body: np.ndarray
    front: float


def surge_frames(frames: Sequence[Frame], geom: Geometry2D) -> list[SurgeFrame]:
    """The frames with t > 0 whose front is downstream of the gate and short of the end wall
    by more than ``WALL_CELLS`` cells, in time order."""
    out = []
    for f in check_frames(frames, 2):
        if f.t <= 0.0:
            continue
        body = main_body(f.wet)
        if geom.h2 > 0.0:
            front = bore_front(f, body, geom.h2, BORE_MARGIN_CELLS)
        else:
            front = body_front(f, body)
        if np.isfinite(front) and geom.d1 < front < geom.length - WALL_CELLS * f.cell:
            out.append(SurgeFrame(f, body, front))
    return out


def _too_few(n: int) -> str:
    return (f"{n} frame(s) between the gate's opening and the front's arrival at the end wall; "
            f"at least {MIN_FRAMES} are needed")


# ------------------------------------------------------------------------------ Fig. 5
def dry_bed_claims(frames: Sequence[Frame], config: Mapping[str, Any]) -> list[Claim]:
    """Fig. 5 (dry bed II): "the front runs along the floor with no roll-up and no splash".

    Two claims over the frames of :func:`surge_frames`, downstream of the gate (x >= d1):

    * ``dry-bed-no-roll-up``: the largest overhang of the main body, in cells (dx): the
      longest vertical run of dry cells under the body's own water in one x column
      (:func:`~sphval.validation.paper_claims.raster.air_runs`: water above dry cells above
      water or the floor). Pass when it is below ``MIN_AIR_CELLS``.
    * ``dry-bed-no-splash``: the largest clearance of detached water, in cells (dx): over
      every connected piece of water that is not the main body, the height of its lowest
      cell above the floor. Water that slides along the floor apart from the body has
      clearance 0 and is not a splash. Pass when it is below ``MIN_AIR_CELLS``.

    Both are "n/a" with fewer than ``MIN_FRAMES`` such frames.
    """
    geom = Geometry2D.from_config(config)
    surge = surge_frames(frames, geom)
    per_frame: list[dict] = []
    gaps: list[int] = []
    clears: list[int] = []
    for s in surge:
        runs = air_runs(s.body)
        runs[s.frame.centres(0) < geom.d1] = 0
        k = np.unravel_index(int(np.argmax(runs)), runs.shape)
        clearance, n_detached = detached_clearance(s.frame, s.body, geom.d1)
        per_frame.append(dict(
            t_s=s.frame.t, front_m=s.front, max_gap_cells=int(runs[k]),
            max_gap_x_m=float(s.frame.centres(0)[k[0]]) if runs[k] else None,
            max_gap_on_floor=bool(runs[k]) and not s.body[k[0], :k[1]].any(),
            detached_pieces=n_detached, max_clearance_cells=clearance,
            particles_outside=s.frame.outside))
        gaps.append(int(runs[k]))
        clears.append(clearance)
    common = dict(frames=per_frame, usable_frames=len(surge), min_frames=MIN_FRAMES,
                  min_air_cells=MIN_AIR_CELLS)
    statement_r = ("On a dry bed the front runs along the floor with no roll-up (Fig. 5, "
                   "dry bed II).")
    statement_s = "On a dry bed the front runs along the floor with no splash (Fig. 5, dry bed II)."
    crit_r = (f"pass when the largest gap is below {MIN_AIR_CELLS} cells ({_AIR}); any air "
              "gap under the body's own water is an overturning surface")
    crit_s = (f"pass when no detached water is {MIN_AIR_CELLS} cells or more above the floor "
              f"(the smallest gap that is air, as for the roll-up)")
    measure_r = ("largest vertical air gap under the main body's water in one x column "
                 "(water above dry cells above water or the floor), downstream of the gate, "
                 "over the frames before the front reaches the end wall [dx]")
    measure_s = ("largest height above the floor of the lowest cell of water detached from the "
                 "main body, downstream of the gate, over the same frames [dx]")
    if len(surge) < MIN_FRAMES:
        reason = _too_few(len(surge))
        return [Claim("dry-bed-no-roll-up", "5", statement_r, measure_r, None, "dx", crit_r,
                      "n/a", reason, detail=common),
                Claim("dry-bed-no-splash", "5", statement_s, measure_s, None, "dx", crit_s,
                      "n/a", reason, detail=common)]
    gap, clear = max(gaps), max(clears)
    t_gap = surge[gaps.index(gap)].frame.t
    t_clear = surge[clears.index(clear)].frame.t
    ok_r, ok_s = gap < MIN_AIR_CELLS, clear < MIN_AIR_CELLS
    reason_r = (f"largest gap {gap} cell(s) (t = {t_gap:.3f} s) over {len(surge)} frames: "
                + ("no resolved air under the front" if ok_r else "the surface overturns"))
    reason_s = (f"largest clearance {clear} cell(s) (t = {t_clear:.3f} s) over {len(surge)} "
                "frames: " + ("no airborne water" if ok_s else "water thrown clear of the floor"))
    return [Claim("dry-bed-no-roll-up", "5", statement_r, measure_r, float(gap), "dx", crit_r,
                  "pass" if ok_r else "fail", reason_r, detail=common),
            Claim("dry-bed-no-splash", "5", statement_s, measure_s, float(clear), "dx", crit_s,
                  "pass" if ok_s else "fail", reason_s, detail=common)]


# ------------------------------------------------------------------------------ Fig. 6
@dataclass
class RollUp:
    """One overturning event of a wet-bed run: an air pocket under the front's own water,
    followed from frame to frame (:func:`roll_ups`).

    ``t_onset``: the first frame it is seen in (it formed after ``t_before``, the previous
    usable frame, or the gate's opening); ``pockets``: (t, pocket) per frame it is seen in.
    """

    index: int
    t_onset: float
    t_before: float | None
    pockets: list[tuple[float, AirPocket]] = field(default_factory=list)
    front_last: float = float("nan")

    @property
    def last(self) -> AirPocket:
        """Its pocket in the latest frame it is seen in."""
        return self.pockets[-1][1]

    @property
    def crest_onset_m(self) -> float:
        return self.pockets[0][1].crest_m

    @property
    def crest_max_m(self) -> float:
        """The event's height: the highest crest over the frames it is seen in [m]."""
        return max(p.crest_m for _, p in self.pockets)

    @property
    def largest(self) -> tuple[float, AirPocket]:
        """The frame where its pocket is largest (area), and that pocket."""
        return max(self.pockets, key=lambda tp: tp[1].area_cells)

    def as_dict(self) -> dict:
        t_big, big = self.largest
        return dict(index=self.index, t_onset_s=self.t_onset, t_before_s=self.t_before,
                    crest_onset_m=self.crest_onset_m, crest_max_m=self.crest_max_m,
                    t_crest_max_s=max(self.pockets, key=lambda tp: tp[1].crest_m)[0],
                    largest_t_s=t_big, largest_area_cells=big.area_cells,
                    largest_boundary_cells=big.boundary_cells, jet_length_onset_m=(
                        self.pockets[0][1].x1 - self.pockets[0][1].x0),
                    frames=[dict(t_s=t, **p.as_dict()) for t, p in self.pockets])


def roll_ups(frames: Sequence[Frame], config: Mapping[str, Any]) -> tuple[list[RollUp], dict]:
    """The overturning events of a wet-bed run, in order, and the per-frame numbers.

    In each frame of :func:`surge_frames` the candidate pockets are the main body's air
    pockets (:func:`~sphval.validation.paper_claims.raster.air_pockets`: air runs of at least
    ``MIN_AIR_CELLS`` cells, connected) that reach downstream of the gate and lie within
    H1 (column_height) behind the bore's front: a breaking wave is no longer than it is
    high, and no wave of the run is higher than H1.

    Following a pocket from frame to frame: an event seen in the previous usable frame with
    extent [a, b] continues as the most upstream candidate that overlaps
    [a - tol, b + adv + tol] (adv: how far the bore's front moved between the two frames,
    tol = ``MIN_AIR_CELLS`` cells); an event not seen in the previous frame has ended. A
    candidate that continues no event starts the next event when it lies wholly downstream of
    the latest event's last pocket, by more than tol (x0 > b + tol): a new jet ahead of the
    previous roll-up, in the same frame (separated in space) or after the previous one has
    ended (separated in time). Any other candidate (a piece of an older pocket, air entrained
    behind it) is counted as a fragment and starts nothing.
    """
    geom = Geometry2D.from_config(config)
    if geom.h2 <= 0.0:
        raise ClaimInputError("paper claims: the wet-bed measures need downstream_depth > 0")
    surge = surge_frames(frames, geom)
    events: list[RollUp] = []
    per_frame = []
    t_prev: float | None = None
    for s in surge:
        tol = MIN_AIR_CELLS * s.frame.cell
        cands = [p for p in air_pockets(s.frame, s.body)
                 if p.x1 > geom.d1 and p.x1 >= s.front - geom.h1]
        taken = [False] * len(cands)
        for ev in events:
            if ev.pockets[-1][0] != t_prev:
                continue  # not seen in the previous frame: ended
            adv = max(0.0, s.front - ev.front_last)
            last = ev.last
            for i, p in enumerate(cands):
                if not taken[i] and p.x0 <= last.x1 + adv + tol and p.x1 >= last.x0 - tol:
                    taken[i] = True
                    ev.pockets.append((s.frame.t, p))
                    ev.front_last = s.front
                    break
        fragments = 0
        for i, p in enumerate(cands):
            if taken[i]:
                continue
            if events:
                if not p.x0 > events[-1].last.x1 + tol:
                    fragments += 1
                    continue
            events.append(RollUp(len(events) + 1, s.frame.t, t_prev, [(s.frame.t, p)], s.front))
        per_frame.append(dict(t_s=s.frame.t, front_m=s.front, pockets=len(cands),
                              fragments=fragments,
                              largest_gap_cells=max((p.max_gap_cells for p in cands), default=0)))
        t_prev = s.frame.t
    return events, dict(frames=per_frame, usable_frames=len(surge), min_frames=MIN_FRAMES,
                        min_air_cells=MIN_AIR_CELLS, bore_margin_cells=BORE_MARGIN_CELLS)


def wet_bed_claims(frames: Sequence[Frame], config: Mapping[str, Any]) -> list[Claim]:
    """Fig. 6, one run: the first plunging jet and the second roll-up (:func:`roll_ups`).

    * ``wet-bed-first-roll-up-KERNEL``: the time of the first overturning event [s] (its
      crest above the bed, at onset and at its highest, and its jet's length in ``detail``).
      Pass when there is one; fail when the front reaches the end wall without one; "n/a"
      with fewer than ``MIN_FRAMES`` frames.
    * ``wet-bed-second-roll-up-KERNEL``: the time of the second event [s] (its height in
      ``detail``). Pass when there is one; fail when the frames after the first roll-up show
      none; "n/a" without a first roll-up or with no frame after it.
    """
    geom = Geometry2D.from_config(config)
    events, info = roll_ups(frames, config)
    k = geom.kernel
    detail = dict(info, kernel=k, events=[e.as_dict() for e in events])
    n = info["usable_frames"]
    st1 = ("On a wet bed the surge lifts the shallow water and the front rolls up (a plunging "
           "breaker) (Fig. 6).")
    st2 = "On a wet bed the first roll-up is followed by a second rolled-up wave (Fig. 6)."
    m1 = ("time of the first frame whose bore carries resolved air under its own water "
          "(an overturning front); crest height above the bed in detail [s]")
    m2 = ("time of the first frame with a second, distinct overturning event ahead of the "
          "first (see roll_ups) [s]")
    c1 = (f"pass when an overturning front ({_AIR}) appears before the bore reaches the end "
          "wall: the paper's plunging breaker")
    c2 = (f"pass when a second air pocket forms wholly ahead of the first one's last pocket, "
          f"by more than {MIN_AIR_CELLS} cells (see roll_ups): a new jet, not a piece of the "
          "first")
    if n < MIN_FRAMES:
        r = _too_few(n)
        return [Claim(f"wet-bed-first-roll-up-{k}", "6", st1, m1, None, "s", c1, "n/a", r,
                      detail=detail),
                Claim(f"wet-bed-second-roll-up-{k}", "6", st2, m2, None, "s", c2, "n/a", r,
                      detail=detail)]
    last_t = info["frames"][-1]["t_s"]
    if not events:
        r = f"no overturning front in {n} frames up to t = {last_t:.3f} s"
        return [Claim(f"wet-bed-first-roll-up-{k}", "6", st1, m1, None, "s", c1, "fail", r,
                      detail=detail),
                Claim(f"wet-bed-second-roll-up-{k}", "6", st2, m2, None, "s", c2, "n/a",
                      "no first roll-up to follow", detail=detail)]
    e1 = events[0]
    after = "the gate's opening" if e1.t_before is None else f"t = {e1.t_before:.3f} s"
    r1 = (f"first overturning front at t = {e1.t_onset:.3f} s (formed after {after}), crest "
          f"{e1.crest_onset_m:.4f} m above the bed at onset, {e1.crest_max_m:.4f} m at its "
          "highest")
    first = Claim(f"wet-bed-first-roll-up-{k}", "6", st1, m1, e1.t_onset, "s", c1, "pass", r1,
                  detail=detail)
    if len(events) >= 2:
        e2 = events[1]
        r2 = (f"second roll-up at t = {e2.t_onset:.3f} s, crest {e2.crest_max_m:.4f} m above "
              "the bed at its highest")
        second = Claim(f"wet-bed-second-roll-up-{k}", "6", st2, m2, e2.t_onset, "s", c2,
                       "pass", r2, detail=detail)
    elif last_t <= e1.t_onset:
        second = Claim(f"wet-bed-second-roll-up-{k}", "6", st2, m2, None, "s", c2, "n/a",
                       "no frame after the first roll-up before the front reaches the end wall",
                       detail=detail)
    else:
        second = Claim(f"wet-bed-second-roll-up-{k}", "6", st2, m2, None, "s", c2, "fail",
                       f"no second roll-up up to t = {last_t:.3f} s", detail=detail)
    return [first, second]


def kernel_comparison_claims(double_cosine: tuple[Sequence[Frame], Mapping[str, Any]],
                             gaussian: tuple[Sequence[Frame], Mapping[str, Any]]) -> list[Claim]:
    """Fig. 6a against 6b: each argument is a wet-bed run's (frames, config), its config's
    ``kernel`` ``"double-cosine"`` and ``"gaussian"``, the same tank and the same cell size.

    * ``wet-bed-gaussian-first-roll-up-clearer``: "with the Gaussian kernel the first roll-up
      is captured more clearly". Measure: the area of the first event's air pocket where it
      is largest, Gaussian minus double cosine [dx^2]. Pass when the difference exceeds half
      the two pockets' boundary cells (each area is uncertain by half its boundary cells: the
      surface lies somewhere in them), or when only the Gaussian run rolls up; fail when it
      does not exceed it or only the double cosine rolls up; "n/a" when neither does.
    * ``wet-bed-gaussian-second-roll-up-higher``: "its second roll-up is higher than the
      experiment's". The paper gives no experimental height, so the verdict is the
      comparison the paper makes between its kernels: the Gaussian run's second event's
      height (highest crest) minus the double cosine's [m]; pass when it exceeds
      ``HEIGHT_RESOLUTION_CELLS`` cells; fail when the Gaussian run has no second roll-up;
      "n/a" when the double-cosine run has none.
    """
    runs = {}
    for name, arg in (("double-cosine", double_cosine), ("gaussian", gaussian)):
        if not (isinstance(arg, tuple) and len(arg) == 2):
            raise ClaimInputError(f"paper claims: {name} must be a (frames, config) pair")
        frames, config = arg
        geom = Geometry2D.from_config(config)
        if geom.kernel != name:
            raise ClaimInputError(f"paper claims: the {name} run's config has kernel="
                                  f"{geom.kernel!r}")
        events, info = roll_ups(frames, config)
        cells = {f.cell for f in frames}
        runs[name] = (geom, events, info, cells.pop() if cells else None)
    (gc, ec, ic, cc), (gg, eg, ig, cg) = runs["double-cosine"], runs["gaussian"]
    if (gc.d1, gc.h1, gc.length, gc.h2) != (gg.d1, gg.h1, gg.length, gg.h2):
        raise ClaimInputError("paper claims: the two kernels' runs are of different tanks")
    if cc is not None and cg is not None and cc != cg:
        raise ClaimInputError(f"paper claims: the two kernels' frames have different cells "
                              f"({cc} and {cg} m)")
    cell = cc if cc is not None else cg
    detail = {"double-cosine": [e.as_dict() for e in ec], "gaussian": [e.as_dict() for e in eg],
              "usable_frames": {"double-cosine": ic["usable_frames"],
                                "gaussian": ig["usable_frames"]}}
    note = ("the paper gives no value: its Fig. 6 shows snapshots, and for the second roll-up "
            "it gives no experimental height (only that the Gaussian's is higher than the "
            "experiment's); the verdict is the comparison between the kernels that it states")
    few = [n for n, i in (("double cosine", ic), ("Gaussian", ig)) if i["usable_frames"] < MIN_FRAMES]
    st1 = ("With the Gaussian kernel the first roll-up is captured more clearly than with the "
           "double cosine (Fig. 6).")
    m1 = ("area of the first roll-up's air pocket where it is largest, Gaussian minus double "
          "cosine [dx^2]")
    c1 = ("pass when the Gaussian's pocket is larger by more than half the two pockets' boundary "
          "cells (each area is uncertain by half its boundary cells), or only the Gaussian "
          "rolls up")
    st2 = ("With the Gaussian kernel the second roll-up is higher than the experiment's "
           "(Fig. 6); tested as: higher than the double cosine's.")
    m2 = "highest crest of the second roll-up above the bed, Gaussian minus double cosine [m]"
    c2 = (f"pass when the Gaussian's is higher by more than {HEIGHT_RESOLUTION_CELLS:g} cell "
          "(each water top is known to half a cell)")
    if few:
        r = (f"too few frames in the {' and the '.join(few)} run (at least {MIN_FRAMES} "
             "between the gate's opening and the front's arrival at the end wall are needed)")
        return [Claim("wet-bed-gaussian-first-roll-up-clearer", "6", st1, m1, None, "dx^2", c1,
                      "n/a", r, paper_note=note, detail=detail),
                Claim("wet-bed-gaussian-second-roll-up-higher", "6", st2, m2, None, "m", c2,
                      "n/a", r, paper_note=note, detail=detail)]
    # first roll-up: clearer
    if not ec and not eg:
        clearer = Claim("wet-bed-gaussian-first-roll-up-clearer", "6", st1, m1, None, "dx^2", c1,
                        "n/a", "neither run rolls up", paper_note=note, detail=detail)
    elif not ec or not eg:
        only = "Gaussian" if eg else "double cosine"
        area = (eg or ec)[0].largest[1].area_cells * (1 if eg else -1)
        clearer = Claim("wet-bed-gaussian-first-roll-up-clearer", "6", st1, m1, float(area),
                        "dx^2", c1, "pass" if eg else "fail", f"only the {only} run rolls up",
                        paper_note=note, detail=detail)
    else:
        pc, pg = ec[0].largest[1], eg[0].largest[1]
        diff = pg.area_cells - pc.area_cells
        margin = 0.5 * (pc.boundary_cells + pg.boundary_cells)
        ok = diff > margin
        clearer = Claim(
            "wet-bed-gaussian-first-roll-up-clearer", "6", st1, m1, float(diff), "dx^2", c1,
            "pass" if ok else "fail",
            f"first pocket {pg.area_cells} cells (Gaussian) against {pc.area_cells} (double "
            f"cosine): difference {diff}, uncertainty {margin:g}", paper_note=note, detail=detail)
    # second roll-up: higher
    if len(eg) < 2:
        higher = Claim("wet-bed-gaussian-second-roll-up-higher", "6", st2, m2, None, "m", c2,
                       "fail", "the Gaussian run has no second roll-up", paper_note=note,
                       detail=detail)
    elif len(ec) < 2:
        higher = Claim("wet-bed-gaussian-second-roll-up-higher", "6", st2, m2, None, "m", c2,
                       "n/a", "the double-cosine run has no second roll-up to compare with",
                       paper_note=note, detail=detail)
    else:
        hc, hg = ec[1].crest_max_m, eg[1].crest_max_m
        assert cell is not None
        ok = hg - hc > HEIGHT_RESOLUTION_CELLS * cell
        higher = Claim("wet-bed-gaussian-second-roll-up-higher", "6", st2, m2, hg - hc, "m", c2,
                       "pass" if ok else "fail",
                       f"second roll-up {hg:.4f} m (Gaussian) against {hc:.4f} m (double cosine)",
                       paper_note=note, detail=detail)
    return [clearer, higher]


__all__ = ["BORE_MARGIN_CELLS", "PAPER_GIVES_NO_VALUE", "Geometry2D", "RollUp", "SurgeFrame",
           "dry_bed_claims", "kernel_comparison_claims", "roll_ups", "surge_frames",
           "wet_bed_claims"]

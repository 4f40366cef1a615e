"""Figs. 8-9 (the 3D dam break against a square column): like the 2D flow before the column,
a splash at the column and flow past both of its sides, the streams meeting at the end wall,
and the backflow hitting the column again.

Geometry from the run's config [m]: the reservoir ``column_width`` (L1) long and
``column_height`` (H) deep at x = 0, the tank ``tank_length`` (L) by ``tank_width`` (B), the
column over ``obstacle_x0..obstacle_x1`` and ``obstacle_y0..obstacle_y1``. Every frame measure
reads the main body (the largest connected water, 26-connected), except the run-up, which
counts any water on the column's face (a splash may be detached).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...io.frames import Frame
from ..impact import SMOOTHING_S, moving_average
from .claim import (
    MIN_FRAMES,
    WALL_CELLS,
    Claim,
    ClaimInputError,
    check_frames,
    check_series,
    config_value,
)
from .raster import main_body, right_edge

G = 9.81
# The centre line: the rows of cells whose centres lie within this many cells of y = B/2
# (four rows): the furthest water over a few rows is not lost to one empty cell of a disordered
# front, and 2 cells is narrow against the tank's width (60 cells at the paper's dx).
CENTRE_BAND_CELLS = 2
# "Like the 2D flow": the largest difference of the fronts within 5 % of the travel, the level
# at which dam-break fronts are said to agree (repeated experiments scatter by a few percent),
# and never tighter than what the two fronts resolve: 2.5 cells (the raster's front is a cell
# edge, the 2D series' estimator a particle centre plus dx/2 behind a neighbour-count threshold
# that drops about one cell of sparse tip). At the paper's dx = 0.01 m and 0.5 m of travel the
# two bounds coincide (0.025 m).
FRONT_AGREEMENT_FRACTION = 0.05
FRONT_RESOLUTION_CELLS = 2.5
# A splash: the water on the upstream face rises to at least twice the incoming depth. Water
# that stagnates on a wall rises by its velocity head u^2/(2g); twice the depth means a head at
# least equal to the depth, a Froude number u/sqrt(g h) >= sqrt(2): the flow is thrown up, not
# merely banked up (a subcritical stream rises by less than half its depth).
SPLASH_RATIO = 2.0
# Both sides: the smaller of the two streams (volumes beside and past the column) is at least
# half the larger. The set-up is symmetric, so the split should be even; the claim is only that
# both sides carry the flow, and a column that sent most of it one way would fail.
BOTH_SIDES_RATIO = 0.5
# The backflow's push: the smoothed force stays negative at least this long, and at least half
# the tank's longest acoustic period L/c (an acoustic oscillation of the force swings negative
# for at most that long).
BACKFLOW_HOLD_S = 0.05


@dataclass(frozen=True)
class Geometry3D:
    d1: float
    h: float
    length: float
    width: float
    x0: float
    x1: float
    y0: float
    y1: float
    sound_speed: float

    @classmethod
    def from_config(cls, config: Mapping[str, Any]) -> Geometry3D:
        dim = config.get("dim", 3) if isinstance(config, Mapping) else 3
        if dim != 3:
            raise ClaimInputError(f"paper claims: a 3D run's config is needed, got dim={dim!r}")
        g = cls(d1=config_value(config, "column_width"), h=config_value(config, "column_height"),
                length=config_value(config, "tank_length"),
                width=config_value(config, "tank_width"),
                x0=config_value(config, "obstacle_x0"), x1=config_value(config, "obstacle_x1"),
                y0=config_value(config, "obstacle_y0"), y1=config_value(config, "obstacle_y1"),
                sound_speed=(config_value(config, "sound_speed") if "sound_speed" in config
                             else 35.0))
        if not (g.d1 < g.x0 < g.x1 < g.length and 0.0 < g.y0 < g.y1 < g.width):
            raise ClaimInputError("paper claims: the column must stand in the tank downstream "
                                  "of the reservoir (column_width < obstacle_x0 < obstacle_x1 < "
                                  "tank_length, 0 < obstacle_y0 < obstacle_y1 < tank_width)")
        return g

    @property
    def column_length(self) -> float:
        return self.x1 - self.x0


@dataclass(frozen=True)
class ColumnFrame:
    frame: Frame
    body: np.ndarray
    front: float  # centre-line front [m]


@dataclass(frozen=True)
class ColumnRun:
    """A 3D run's frames read once: each frame's main body and centre-line front, the frame
    the front reaches the column (``arrival``: its centre-line front within ``WALL_CELLS``
    cells of the face) and the first frame after it with main-body water within
    ``WALL_CELLS`` cells of the end wall (``end_wall``); None where there is none."""

    geom: Geometry3D
    frames: list[ColumnFrame]
    arrival: int | None
    end_wall: int | None

    def xc(self) -> np.ndarray:
        return self.frames[0].frame.centres(0)

    def yc(self) -> np.ndarray:
        return self.frames[0].frame.centres(1)


def centre_rows(frame: Frame, width: float) -> np.ndarray:
    """The y rows of the centre line (``CENTRE_BAND_CELLS``)."""
    return np.abs(frame.centres(1) - 0.5 * width) <= CENTRE_BAND_CELLS * frame.cell + 1e-12


def column_run(frames: Sequence[Frame], config: Mapping[str, Any]) -> ColumnRun:
    """Read a 3D run's frames (:class:`ColumnRun`)."""
    geom = Geometry3D.from_config(config)
    out = []
    for f in check_frames(frames, 3):
        body = main_body(f.wet)
        rows = centre_rows(f, geom.width)
        out.append(ColumnFrame(f, body, right_edge(f, np.asarray(body[:, rows, :].any(axis=(1, 2))))))
    arrival = next((i for i, c in enumerate(out)
                    if c.front >= geom.x0 - WALL_CELLS * c.frame.cell), None)
    end_wall = None
    if arrival is not None:
        for i in range(arrival, len(out)):
            c = out[i]
            near = c.frame.centres(0) >= geom.length - WALL_CELLS * c.frame.cell
            if c.body[near].any():
                end_wall = i
                break
    return ColumnRun(geom, out, arrival, end_wall)


_FIG = "8-9"


def _run(run_or_frames: Sequence[Frame] | ColumnRun, config: Mapping[str, Any]) -> ColumnRun:
    if isinstance(run_or_frames, ColumnRun):
        return run_or_frames
    return column_run(run_or_frames, config)


# ------------------------------------------------------------------------------ (a)
def like_2d_claim(frames: Sequence[Frame] | ColumnRun, config: Mapping[str, Any],
                  section_t: Any, section_front: Any) -> Claim:
    """``column-3d-like-2d``: "before the front reaches the column the flow is like the 2D one".

    The 3D centre-line front (the downstream edge of the main body's furthest cell in the
    rows within ``CENTRE_BAND_CELLS`` cells of y = B/2) at each frame with t > 0 before the
    front reaches the column's face, against the 2D section run's front series
    (``section_t`` [s], ``section_front`` [m], e.g. timeseries.csv's ``x_front_m`` of case
    ``column-3d-section``) interpolated linearly at the frame's time (frames outside the
    series are skipped). Value: the largest difference divided by the travel from the gate to
    the face (x0 - L1); the RMS in ``detail``. Pass when the largest difference is within
    max(``FRONT_AGREEMENT_FRACTION`` of the travel, ``FRONT_RESOLUTION_CELLS`` cells); "n/a"
    with fewer than ``MIN_FRAMES`` frames compared or no section series.
    """
    run = _run(frames, config)
    geom = run.geom
    statement = ("Before the front reaches the column the flow is like the 2D one "
                 "(Figs. 8-9).")
    measure = ("largest |3D centre-line front - 2D section front| before the 3D front reaches "
               "the column's face, over the travel from the gate to the face [-]")
    travel = geom.x0 - geom.d1
    if section_t is None or section_front is None:
        return Claim("column-3d-like-2d", _FIG, statement, measure, None, "-",
                     _like_2d_criterion(None, travel), "n/a",
                     "no 2D section run (case column-3d-section) was given")
    t2, x2 = check_series(section_t, section_front, "the 2D section's front")
    rows = []
    for c in run.frames:
        f = c.frame
        if f.t <= 0.0 or not math.isfinite(c.front):
            continue
        if c.front >= geom.x0 - WALL_CELLS * f.cell:
            break
        if t2.size >= 2 and t2[0] <= f.t <= t2[-1]:
            x_2d = float(np.interp(f.t, t2, x2))
            rows.append(dict(t_s=f.t, front_3d_m=c.front, front_2d_m=x_2d,
                             difference_m=c.front - x_2d))
    cell = run.frames[0].frame.cell if run.frames else None
    crit = _like_2d_criterion(cell, travel)
    detail: dict = dict(frames=rows, travel_m=travel, centre_band_cells=CENTRE_BAND_CELLS)
    if len(rows) < MIN_FRAMES:
        return Claim("column-3d-like-2d", _FIG, statement, measure, None, "-", crit, "n/a",
                     f"{len(rows)} frame(s) before the column inside the 2D series; at least "
                     f"{MIN_FRAMES} are needed", detail=detail)
    d = np.array([r["difference_m"] for r in rows])
    worst = float(np.max(np.abs(d)))
    rms = float(np.sqrt(np.mean(d * d)))
    assert cell is not None
    tol = max(FRONT_AGREEMENT_FRACTION * travel, FRONT_RESOLUTION_CELLS * cell)
    detail.update(max_difference_m=worst, rms_difference_m=rms, rms_fraction=rms / travel,
                  tolerance_m=tol)
    ok = worst <= tol
    return Claim("column-3d-like-2d", _FIG, statement, measure, worst / travel, "-", crit,
                 "pass" if ok else "fail",
                 f"largest difference {worst:.4f} m (RMS {rms:.4f} m) over {len(rows)} frames, "
                 f"tolerance {tol:.4f} m", detail=detail)


def _like_2d_criterion(cell: float | None, travel: float) -> str:
    cells = "" if cell is None else f" = {max(FRONT_AGREEMENT_FRACTION * travel, FRONT_RESOLUTION_CELLS * cell):.4f} m"
    return (f"pass when the largest difference is within max({FRONT_AGREEMENT_FRACTION:.0%} of "
            f"the travel, {FRONT_RESOLUTION_CELLS:g} cells){cells}: before the column the only "
            "3D effect is the side walls' thin boundary layer (the supercritical front carries "
            "no news of the column upstream), so the fronts should agree to the level at which "
            "dam-break fronts agree, and no better than the two fronts resolve")


# ------------------------------------------------------------------------------ (b)
def splash_claim(frames: Sequence[Frame] | ColumnRun, config: Mapping[str, Any]) -> Claim:
    """``column-3d-splash``: "at the column the flow splashes".

    Run-up: the highest top of any water in the cells against the upstream face (x within
    ``WALL_CELLS`` cells upstream of x0, y0 <= y <= y1), over the frames from the front's
    arrival at the column to the water's arrival at the end wall (after that the reflected
    flow acts on the face too). Incoming depth: at the arrival frame, the main body's depth at
    one column length upstream of the face, x0 - (x1 - x0), averaged over the centre-line
    rows. Value: run-up / incoming depth. Pass when it is at least ``SPLASH_RATIO``; "n/a"
    when the front never reaches the column or the station is dry.
    """
    run = _run(frames, config)
    geom = run.geom
    statement = "At the column the flow splashes (Figs. 8-9)."
    measure = ("highest water on the column's upstream face from the front's arrival to the "
               "water's arrival at the end wall, over the incoming depth one column length "
               "upstream at arrival [-]")
    crit = (f"pass when the run-up is at least {SPLASH_RATIO:g} times the incoming depth: a "
            "stagnating stream rises by its velocity head u^2/2g, so twice its depth means a "
            "head at least its depth (Froude number >= sqrt(2)): thrown up, not banked up")
    if run.arrival is None:
        return Claim("column-3d-splash", _FIG, statement, measure, None, "-", crit, "n/a",
                     "the front does not reach the column in the frames")
    last = run.end_wall if run.end_wall is not None else len(run.frames) - 1
    arr = run.frames[run.arrival]
    f0 = arr.frame
    xc, yc = run.xc(), run.yc()
    face = (xc >= geom.x0 - WALL_CELLS * f0.cell) & (xc < geom.x0)
    across = (yc >= geom.y0) & (yc <= geom.y1)
    nz = f0.wet.shape[-1]
    per_frame = []
    for c in run.frames[run.arrival:last + 1]:
        region = c.frame.wet[np.ix_(face, across, np.arange(nz))]
        top = np.max(np.where(region, np.arange(1, nz + 1), 0), initial=0)
        per_frame.append(dict(t_s=c.frame.t, run_up_m=f0.origin[-1] + top * f0.cell))
    x_station = geom.x0 - geom.column_length
    i_s = int(np.clip(np.floor((x_station - f0.origin[0]) / f0.cell), 0, len(xc) - 1))
    rows = centre_rows(f0, geom.width)
    col = arr.body[i_s][rows]
    tops = np.max(np.where(col, np.arange(1, nz + 1), 0), axis=-1)
    depth = float(np.mean(tops)) * f0.cell
    run_up = max(p["run_up_m"] for p in per_frame)
    detail = dict(frames=per_frame, arrival_t_s=f0.t, station_x_m=x_station,
                  incoming_depth_m=depth, run_up_m=run_up,
                  end_wall_t_s=None if run.end_wall is None else run.frames[run.end_wall].frame.t)
    if depth <= 0.0:
        return Claim("column-3d-splash", _FIG, statement, measure, None, "-", crit, "n/a",
                     f"the approach station x = {x_station:.3f} m is dry at arrival "
                     f"(t = {f0.t:.3f} s)", detail=detail)
    ratio = run_up / depth
    return Claim("column-3d-splash", _FIG, statement, measure, ratio, "-", crit,
                 "pass" if ratio >= SPLASH_RATIO else "fail",
                 f"run-up {run_up:.3f} m against an incoming depth of {depth:.3f} m "
                 f"(arrival t = {f0.t:.3f} s)", detail=detail)


# ------------------------------------------------------------------------------ (c)
def both_sides_claim(frames: Sequence[Frame] | ColumnRun, config: Mapping[str, Any]) -> Claim:
    """``column-3d-both-sides``: "the flow passes the column on both sides".

    The main body's volume downstream of the column's face (x >= x0) on each side
    (y < y0 and y > y1) [m^3], at the first frame with water at the end wall (the streams have
    passed the column), else at the last frame. Value: the smaller over the larger. Pass when
    it is at least ``BOTH_SIDES_RATIO``; "n/a" when the front never reaches the column.
    """
    run = _run(frames, config)
    geom = run.geom
    statement = "At the column the flow passes on both sides (Figs. 8-9)."
    measure = ("main-body volume downstream of the column's face on the side y < y0 against "
               "y > y1, smaller over larger, when the water reaches the end wall [-]")
    crit = (f"pass when the smaller side holds at least {BOTH_SIDES_RATIO:g} of the larger: the "
            "set-up is symmetric, so an even split is expected; the claim is that both sides "
            "carry the flow, and a column that sent most of it one way fails")
    if run.arrival is None:
        return Claim("column-3d-both-sides", _FIG, statement, measure, None, "-", crit, "n/a",
                     "the front does not reach the column in the frames")
    k = run.end_wall if run.end_wall is not None else len(run.frames) - 1
    c = run.frames[k]
    xc, yc = run.xc(), run.yc()
    down = xc >= geom.x0
    cell3 = c.frame.cell ** 3
    left = float(c.body[np.ix_(down, yc < geom.y0)].sum()) * cell3
    right = float(c.body[np.ix_(down, yc > geom.y1)].sum()) * cell3
    big = max(left, right)
    ratio = min(left, right) / big if big > 0.0 else 0.0
    detail = dict(t_s=c.frame.t, volume_low_y_m3=left, volume_high_y_m3=right,
                  at_end_wall=run.end_wall is not None)
    return Claim("column-3d-both-sides", _FIG, statement, measure, ratio, "-", crit,
                 "pass" if ratio >= BOTH_SIDES_RATIO else "fail",
                 f"at t = {c.frame.t:.3f} s: {left:.4f} m^3 (y < y0) and {right:.4f} m^3 "
                 f"(y > y1)", detail=detail)


# ------------------------------------------------------------------------------ (d)
def streams_meet_claim(frames: Sequence[Frame] | ColumnRun, config: Mapping[str, Any]) -> Claim:
    """``column-3d-streams-meet``: "the two streams meet at the end wall".

    From the front's arrival at the column on, the first frame in which the main body fills
    the column's shadow (y0 <= y <= y1) within ``WALL_CELLS`` cells of the end wall while it
    also stands at the end wall on both sides (y < y0 and y > y1) and runs beside the column
    on both sides (x0 <= x <= x1 + (x1 - x0), y < y0 and y > y1: two streams, not one that
    spread along the end wall): ``t_meet`` [s], the value.
    The near wake (x1 <= x <= x1 + (x1 - x0), y0 <= y <= y1) first wet by the main body:
    ``t_wake``. Pass when ``t_meet`` exists and the near wake is not wet before it (the
    streams met at the wall, not just behind the column); "n/a" when the water never reaches
    the end wall in the frames.
    """
    run = _run(frames, config)
    geom = run.geom
    statement = "The two streams meet at the end wall (Figs. 8-9)."
    measure = ("first time the column's shadow (y0..y1) is wet at the end wall while both sides "
               "are wet there and water runs past the column on both sides [s]")
    crit = ("pass when the shadow at the end wall is wet, with water on both sides of it there, "
            "no later than the near wake (one column length behind the column) is wet: the "
            "streams closed the shadow at the wall, not right behind the column")
    if run.arrival is None or run.end_wall is None:
        return Claim("column-3d-streams-meet", _FIG, statement, measure, None, "s", crit, "n/a",
                     "the water does not reach the end wall in the frames")
    xc, yc = run.xc(), run.yc()
    cell = run.frames[0].frame.cell
    wall = xc >= geom.length - WALL_CELLS * cell
    shadow = (yc >= geom.y0) & (yc <= geom.y1)
    wake = (xc >= geom.x1) & (xc <= geom.x1 + geom.column_length)
    beside = (xc >= geom.x0) & (xc <= geom.x1 + geom.column_length)
    t_meet = t_wake = None
    per_frame = []
    for c in run.frames[run.arrival:]:
        at_wall = np.asarray(c.body[wall].any(axis=-1).any(axis=0))  # (ny,) wet somewhere at the end wall
        s, lo, hi = at_wall[shadow].any(), at_wall[yc < geom.y0].any(), at_wall[yc > geom.y1].any()
        w = bool(c.body[np.ix_(wake, shadow)].any())
        streams = (bool(c.body[np.ix_(beside, yc < geom.y0)].any())
                   and bool(c.body[np.ix_(beside, yc > geom.y1)].any()))
        per_frame.append(dict(t_s=c.frame.t, shadow_at_wall=bool(s), low_y_at_wall=bool(lo),
                              high_y_at_wall=bool(hi), streams_both_sides=streams,
                              near_wake=w))
        if t_meet is None and s and lo and hi and streams:
            t_meet = c.frame.t
        if t_wake is None and w:
            t_wake = c.frame.t
    detail = dict(frames=per_frame, t_meet_s=t_meet, t_wake_s=t_wake)
    if t_meet is None:
        return Claim("column-3d-streams-meet", _FIG, statement, measure, None, "s", crit, "fail",
                     "the shadow at the end wall is never wet while two streams pass the "
                     "column and stand at the end wall on both sides",
                     detail=detail)
    ok = t_wake is None or t_meet <= t_wake
    wake_txt = "never" if t_wake is None else f"at t = {t_wake:.3f} s"
    return Claim("column-3d-streams-meet", _FIG, statement, measure, t_meet, "s", crit,
                 "pass" if ok else "fail",
                 f"the streams meet at the end wall at t = {t_meet:.3f} s; the near wake is wet "
                 f"{wake_txt}", detail=detail)


# ------------------------------------------------------------------------------ (e)
def backflow_reaches_claim(frames: Sequence[Frame] | ColumnRun,
                           config: Mapping[str, Any]) -> Claim:
    """``column-3d-backflow-reaches``: "the backflow hits the column again", from the frames.

    After the streams meet at the end wall (:func:`streams_meet_claim`'s ``t_meet``), the
    first frame in which the main body fills the column's shadow (y0 <= y <= y1) in every x
    column from the column's back face (x1) to the end wall: water returned from the wall
    stands against the back face. The value is that time. Pass when it happens; "n/a" when
    the streams do not meet in the frames; fail when the frames go on past the meeting and it
    never happens.
    """
    run = _run(frames, config)
    geom = run.geom
    statement = "The two streams flow back from the end wall and hit the column again (Figs. 8-9)."
    measure = ("first time after the streams meet at the end wall that the column's shadow is "
               "wet all the way from the end wall to the column's back face [s]")
    crit = ("pass when it happens within the run: the returning water then stands against "
            "the column's back face (the net force need not turn: the reservoir still pushes "
            "on the front face; see column-3d-backflow)")
    meet = streams_meet_claim(run, config)
    t_meet = meet.detail.get("t_meet_s") if meet.detail else None
    if t_meet is None:
        return Claim("column-3d-backflow-reaches", _FIG, statement, measure, None, "s", crit,
                     "n/a", "the streams do not meet at the end wall in the frames")
    xc, yc = run.xc(), run.yc()
    between = (xc >= geom.x1) & (xc <= geom.length)
    shadow = (yc >= geom.y0) & (yc <= geom.y1)
    per_frame = []
    for c in run.frames:
        if c.frame.t < t_meet:
            continue
        filled = np.asarray(c.body[np.ix_(between, shadow)].any(axis=(1, 2)))
        frac = float(filled.mean()) if filled.size else 0.0
        per_frame.append(dict(t_s=c.frame.t, shadow_filled_fraction=frac))
        if filled.size and filled.all():
            return Claim("column-3d-backflow-reaches", _FIG, statement, measure, c.frame.t, "s",
                         crit, "pass", f"the shadow is wet from the end wall to the back face "
                         f"at t = {c.frame.t:.3f} s (the streams met at {t_meet:.3f} s)",
                         detail=dict(frames=per_frame, t_meet_s=t_meet))
    return Claim("column-3d-backflow-reaches", _FIG, statement, measure, None, "s", crit, "fail",
                 f"up to t = {run.frames[-1].frame.t:.3f} s the shadow is never wet all the way "
                 "from the end wall to the back face", detail=dict(frames=per_frame,
                                                                   t_meet_s=t_meet))


# ------------------------------------------------------------------------------ (f)
def backflow_claim(t: Any, force_x: Any, config: Mapping[str, Any]) -> Claim:
    """``column-3d-backflow``: "the backflow hits the column again".

    From the column's streamwise force (timeseries.csv ``obstacle_force_x_N`` [N] against
    ``t_s``), smoothed by the impact module's centred moving average (``SMOOTHING_S``): the
    first force peak is the smoothed force's maximum; the value is the first time after it
    that the smoothed force turns negative and stays negative for ``hold`` = max(
    ``BACKFLOW_HOLD_S``, L/c) (c: config ``sound_speed``, default 35 m/s). Pass when there is
    one; fail when there is none although the series runs past the earliest conceivable
    return (the peak plus the trip from the column's back face to the end wall and back at
    the dam-break front's speed 2 sqrt(g H), plus the hold); else "n/a".
    """
    geom = Geometry3D.from_config(config)
    tt, ff = check_series(t, force_x, "the column's force")
    hold = max(BACKFLOW_HOLD_S, geom.length / geom.sound_speed)
    statement = ("The backflow strikes the column hard enough to turn the net force upstream "
                 "(a consequence the paper does not state; Figs. 8-9).")
    measure = ("first time after the first force peak that the column's smoothed streamwise "
               f"force turns negative and stays negative for {hold:.3f} s [s]")
    crit = (f"pass when it happens: a negative force is water pushing the column upstream, i.e. "
            f"the backflow on its back face; held {hold:.3f} s, longer than half the tank's "
            "longest acoustic period (L/c) and than the smoothing window, so pressure noise "
            "cannot make it")
    if tt.size == 0:
        return Claim("column-3d-backflow", _FIG, statement, measure, None, "s", crit, "n/a",
                     "no force samples")
    ts, fs = moving_average(tt, ff, SMOOTHING_S)
    k = int(np.argmax(fs))
    if not fs[k] > 0.0:
        return Claim("column-3d-backflow", _FIG, statement, measure, None, "s", crit, "n/a",
                     "the force never becomes positive: no first impact")
    t_peak = float(ts[k])
    t_min = t_peak + 2.0 * (geom.length - geom.x1) / (2.0 * math.sqrt(G * geom.h)) + hold
    detail: dict = dict(t_peak_s=t_peak, peak_N=float(fs[k]), hold_s=hold,
                        earliest_return_s=t_min, series_end_s=float(ts[-1]),
                        smoothing_s=SMOOTHING_S)
    neg = fs < 0.0
    i = k + 1
    open_run = False
    while i < ts.size:
        if not neg[i]:
            i += 1
            continue
        j = i
        while j + 1 < ts.size and neg[j + 1]:
            j += 1
        if ts[j] - ts[i] >= hold:
            detail.update(t_return_s=float(ts[i]), negative_until_s=float(ts[j]),
                          min_N=float(fs[i:j + 1].min()))
            return Claim("column-3d-backflow", _FIG, statement, measure, float(ts[i]), "s", crit,
                         "pass", f"first peak {fs[k]:.2f} N at t = {t_peak:.3f} s; negative from "
                         f"t = {ts[i]:.3f} s to {ts[j]:.3f} s", detail=detail)
        open_run = j == ts.size - 1
        i = j + 1
    if open_run or ts[-1] < t_min:
        why = ("the series ends during a negative stretch shorter than the hold" if open_run
               else f"the series ends at t = {ts[-1]:.3f} s, before the earliest conceivable "
                    f"return at {t_min:.3f} s")
        return Claim("column-3d-backflow", _FIG, statement, measure, None, "s", crit, "n/a", why,
                     detail=detail)
    return Claim("column-3d-backflow", _FIG, statement, measure, None, "s", crit, "fail",
                 f"no sustained negative force after the peak at t = {t_peak:.3f} s up to "
                 f"t = {ts[-1]:.3f} s", detail=detail)


def column_3d_claims(frames: Sequence[Frame], config: Mapping[str, Any], *,
                     section_t: Any = None, section_front: Any = None,
                     force_t: Any = None, force_x: Any = None) -> list[Claim]:
    """All of Figs. 8-9's claims for one 3D run, in the paper's order: (a) like 2D (needs the
    section's front series, else "n/a"), (b) splash, (c) both sides, (d) streams meet,
    (e) the backflow reaches the column (frames), (f) its force turns the net force upstream
    (needs the force series, else "n/a")."""
    run = column_run(frames, config)
    out = [like_2d_claim(run, config, section_t, section_front), splash_claim(run, config),
           both_sides_claim(run, config), streams_meet_claim(run, config),
           backflow_reaches_claim(run, config)]
    if force_t is None or force_x is None:
        out.append(Claim("column-3d-backflow", _FIG, "The backflow strikes the column hard "
                         "enough to turn the net force upstream (Figs. 8-9).", "first sustained "
                         "negative force on the column after its first peak [s]", None, "s",
                         "see backflow_claim", "n/a", "no force series was given"))
    else:
        out.append(backflow_claim(force_t, force_x, config))
    return out


__all__ = ["BACKFLOW_HOLD_S", "BOTH_SIDES_RATIO", "CENTRE_BAND_CELLS", "ColumnRun",
           "FRONT_AGREEMENT_FRACTION", "FRONT_RESOLUTION_CELLS", "Geometry3D", "SPLASH_RATIO",
           "backflow_claim", "backflow_reaches_claim", "both_sides_claim", "column_3d_claims", "column_run",
           "like_2d_claim", "splash_claim", "streams_meet_claim"]

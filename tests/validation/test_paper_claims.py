"""The paper's claims as measures (sphval.validation.paper_claims) on hand-made rasters.

Every field is built here, cell by cell, so that the right answer is known: a dry-bed front
that hugs the floor, the same with an overhang or a flying blob, a wet bed whose front
overturns at known frames with known crests, a 3D flow past the column on both sides or one,
force series with a known sign change. No simulation runs.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from sphval.api.errors import SphvalError, input_errors
from sphval.validation import paper_claims as pc
from sphval.io.frames import Frame, close_one_cell
from sphval.validation.impact import SMOOTHING_S

# ----------------------------------------------------------------------------- 2D tank
CELL = 0.005  # m: the Janosi tank (1.14 x 0.3 m) in 228 x 60 cells
NX, NZ = 228, 60
DRY = dict(dim=2, dx=CELL, column_width=0.38, column_height=0.15, tank_length=1.14,
           downstream_depth=0.0, kernel="double-cosine")
WET = dict(DRY, downstream_depth=0.018)


def cells(x: float) -> int:
    return int(round(x / CELL))


def frame2d(t: float, wet: np.ndarray) -> Frame:
    return Frame(t=t, cell=CELL, origin=(0.0, 0.0), wet=wet)


def dry_wet(front: float, standoff: int = 1) -> np.ndarray:
    """A dry-bed surge: water from the back wall to ``front``, its top falling linearly from
    0.1 m to 2 cells, held ``standoff`` cells off the floor (the dummy walls' stand-off)."""
    wet = np.zeros((NX, NZ), dtype=bool)
    nf = cells(front)
    for i in range(nf):
        top = int(round(20 + (2 - 20) * i / max(nf - 1, 1)))
        wet[i, standoff:standoff + max(top, 2)] = True
    return wet


def dry_run(n: int = 6) -> list[np.ndarray]:
    return [dry_wet(0.45 + 0.1 * k) for k in range(n)]


def dry_frames(wets) -> list[Frame]:
    return [frame2d(0.05 * (k + 1), w) for k, w in enumerate(wets)]


def claim(claims, key):
    (c,) = [c for c in claims if c.key == key]
    return c


def test_min_air_is_the_smallest_gap_the_rasters_closing_keeps():
    """MIN_AIR_CELLS is argued from frames.close_one_cell: it fills MIN_AIR - 1 cells of gap
    between two bodies of water and keeps MIN_AIR."""
    for gap, kept in ((pc.MIN_AIR_CELLS - 1, False), (pc.MIN_AIR_CELLS, True)):
        a = np.zeros((12, 30), dtype=bool)
        a[:, :8] = True
        a[:, 8 + gap:16 + gap] = True
        closed = close_one_cell(a)
        assert (not closed[6, 8:8 + gap].any()) == kept


def test_dry_bed_front_hugging_the_floor_passes():
    claims = pc.dry_bed_claims(dry_frames(dry_run()), DRY)
    r, s = claim(claims, "dry-bed-no-roll-up"), claim(claims, "dry-bed-no-splash")
    assert (r.verdict, s.verdict) == ("pass", "pass")
    assert r.value == 1.0  # the one-cell stand-off under the body, below MIN_AIR_CELLS
    assert s.value == 0.0
    assert r.detail["usable_frames"] == 6
    assert r.paper_value is None and r.paper_note == pc.PAPER_GIVES_NO_VALUE
    json.dumps([c.as_dict() for c in claims])


@pytest.mark.parametrize("gap", [pc.MIN_AIR_CELLS - 1, pc.MIN_AIR_CELLS, 6])
def test_dry_bed_overhang_fails_from_the_smallest_air_gap(gap):
    wets = dry_run()
    w = wets[3]  # front at 0.75 m
    i0, i1 = cells(0.70), cells(0.75)  # a jet over the front's last 0.05 m, `gap` cells up
    w[i0:i1, :] = False
    w[i0:i1, 1:3] = True  # the thin front underneath
    w[i0:i1, 3 + gap:3 + gap + 3] = True
    w[cells(0.69):cells(0.70), 1:3 + gap + 3] = True  # the jet's root on the body
    claims = pc.dry_bed_claims(dry_frames(wets), DRY)
    r = claim(claims, "dry-bed-no-roll-up")
    assert r.value == float(max(gap, 1))
    assert r.verdict == ("fail" if gap >= pc.MIN_AIR_CELLS else "pass")
    assert claim(claims, "dry-bed-no-splash").verdict == "pass"


def test_dry_bed_detached_blob_in_the_air_fails_no_splash():
    wets = dry_run()
    wets[2][cells(0.70):cells(0.72), 5:8] = True  # ahead of the 0.65 m front, 5 cells up
    claims = pc.dry_bed_claims(dry_frames(wets), DRY)
    s = claim(claims, "dry-bed-no-splash")
    assert (s.verdict, s.value) == ("fail", 5.0)
    assert claim(claims, "dry-bed-no-roll-up").verdict == "pass"


def test_dry_bed_drop_sliding_on_the_floor_is_not_a_splash():
    wets = dry_run()
    wets[2][cells(0.70):cells(0.72), 1:3] = True  # detached, one cell (the stand-off) up
    s = claim(pc.dry_bed_claims(dry_frames(wets), DRY), "dry-bed-no-splash")
    assert (s.verdict, s.value) == ("pass", 1.0)


def test_dry_bed_frames_after_the_end_wall_are_not_read():
    wets = dry_run() + [dry_wet(1.14)]
    w = wets[-1]
    w[cells(1.0):cells(1.1), 30:33] = True  # an overturning run-up at the wall
    w[cells(0.99):cells(1.0), 1:33] = True
    claims = pc.dry_bed_claims(dry_frames(wets), DRY)
    assert claim(claims, "dry-bed-no-roll-up").verdict == "pass"
    assert claim(claims, "dry-bed-no-roll-up").detail["usable_frames"] == 6


def test_dry_bed_too_few_frames_is_not_applicable():
    claims = pc.dry_bed_claims(dry_frames(dry_run(2)), DRY)
    assert [c.verdict for c in claims] == ["n/a", "n/a"]
    assert all(c.value is None and "2 frame" in c.reason for c in claims)
    assert [c.verdict for c in pc.dry_bed_claims([], DRY)] == ["n/a", "n/a"]


# ----------------------------------------------------------------------------- wet bed
LAYER = 4  # cells: H2 = 0.018 m -> the layer's top cell is k = 3
BORE_TOP = 16  # cells: 0.08 m


def wet_base(front: float) -> np.ndarray:
    """A bore 0.08 m deep from the back wall to ``front`` over the 0.018 m layer."""
    wet = np.zeros((NX, NZ), dtype=bool)
    wet[:, :LAYER] = True
    wet[:cells(front), :BORE_TOP] = True
    return wet


def add_jet(wet: np.ndarray, x0: float, length: float = 0.05, bottom: int = 12,
            top: int = BORE_TOP) -> None:
    """A jet from the bore's face at x0 over the layer: air from k = LAYER to ``bottom``."""
    wet[cells(x0):cells(x0 + length), bottom:top] = True


def add_pocket(wet: np.ndarray, x0: float, length: float = 0.04) -> None:
    """Air trapped under the bore (the first jet, closed): cells 5..10 dry over x0..x0+length."""
    wet[cells(x0):cells(x0 + length), 5:11] = False


def wet_frames(wets, dt: float = 0.02) -> list[Frame]:
    return [frame2d(dt * (k + 1), w) for k, w in enumerate(wets)]


def fronts(n: int) -> list[float]:
    return [0.40 + 0.03 * k for k in range(n)]


def test_wet_bed_first_plunging_jet_at_a_known_frame_and_height():
    wets = [wet_base(x) for x in fronts(10)]
    for k in (4, 5, 6):  # t = 0.10, 0.12, 0.14
        add_jet(wets[k], fronts(10)[k])
    claims = pc.wet_bed_claims(wet_frames(wets), WET)
    first = claim(claims, "wet-bed-first-roll-up-double-cosine")
    assert first.verdict == "pass"
    assert first.value == pytest.approx(0.10)
    (ev,) = first.detail["events"]
    assert ev["t_before_s"] == pytest.approx(0.08)
    assert ev["crest_onset_m"] == pytest.approx(BORE_TOP * CELL)
    assert ev["jet_length_onset_m"] == pytest.approx(0.05)
    assert ev["largest_area_cells"] == cells(0.05) * (12 - LAYER)
    assert len(ev["frames"]) == 3  # followed as it moves with the front
    second = claim(claims, "wet-bed-second-roll-up-double-cosine")
    assert second.verdict == "fail" and second.value is None


def test_wet_bed_second_roll_up_separated_in_time():
    f = fronts(12)
    wets = [wet_base(x) for x in f]
    for k in (3, 4):  # first: t = 0.08, 0.10
        add_jet(wets[k], f[k])
    for k in (8, 9):  # second: t = 0.18, 0.20, after two frames without, higher crest
        wets[k][:cells(f[k]), :BORE_TOP + 2] = True
        add_jet(wets[k], f[k], top=BORE_TOP + 2)
    events, info = pc.roll_ups(wet_frames(wets), WET)
    assert [e.t_onset for e in events] == pytest.approx([0.08, 0.18])
    assert events[1].crest_max_m == pytest.approx((BORE_TOP + 2) * CELL)
    second = claim(pc.wet_bed_claims(wet_frames(wets), WET), "wet-bed-second-roll-up-double-cosine")
    assert (second.verdict, second.value) == ("pass", pytest.approx(0.18))


def test_wet_bed_second_roll_up_separated_in_space():
    f = fronts(12)
    wets = [wet_base(x) for x in f]
    for k in (3, 4):
        add_jet(wets[k], f[k])
    for k in range(5, 12):  # the first pocket trapped under the bore, drifting 0.015 m a frame
        add_pocket(wets[k], f[4] - 0.04 + 0.015 * (k - 4))
    add_jet(wets[8], f[8])  # second jet at the front, while the first pocket is still there
    add_jet(wets[9], f[9])
    events, info = pc.roll_ups(wet_frames(wets), WET)
    assert [e.t_onset for e in events] == pytest.approx([0.08, 0.18])
    assert len(events[0].pockets) == 9  # jet (2 frames) then trapped pocket (7)
    assert all(fr["fragments"] == 0 for fr in info["frames"])


def test_wet_bed_piece_of_the_first_pocket_is_not_a_second_roll_up():
    f = fronts(8)
    wets = [wet_base(x) for x in f]
    for k in range(3, 8):
        add_pocket(wets[k], f[3] - 0.05)  # x = 0.44 .. 0.48 m
        if k >= 5:  # a piece just ahead of it (one column of water between): not a new jet
            add_pocket(wets[k], f[3] - 0.005, 0.01)
    events, info = pc.roll_ups(wet_frames(wets), WET)
    assert len(events) == 1
    assert sum(fr["fragments"] for fr in info["frames"]) == 3


def test_wet_bed_without_overturning_fails_and_too_few_frames_is_na():
    wets = [wet_base(x) for x in fronts(6)]
    wets[2][cells(0.42):cells(0.44), 5:7] = False  # a 2-cell bubble under the bore: not air
    claims = pc.wet_bed_claims(wet_frames(wets), WET)
    assert [c.verdict for c in claims] == ["fail", "n/a"]
    claims = pc.wet_bed_claims(wet_frames(wets[:2]), WET)
    assert [c.verdict for c in claims] == ["n/a", "n/a"]


def wet_run(pocket_bottom: int, second_top: int) -> list[Frame]:
    f = fronts(12)
    wets = [wet_base(x) for x in f]
    for k in (3, 4):
        add_jet(wets[k], f[k], bottom=pocket_bottom)
    for k in (8, 9):
        wets[k][:cells(f[k]), :second_top] = True
        add_jet(wets[k], f[k], top=second_top)
    return wet_frames(wets)


def test_kernels_gaussian_clearer_first_and_higher_second_pass():
    dc = (wet_run(pocket_bottom=9, second_top=BORE_TOP), dict(WET, kernel="double-cosine"))
    ga = (wet_run(pocket_bottom=13, second_top=BORE_TOP + 3), dict(WET, kernel="gaussian"))
    clearer, higher = pc.kernel_comparison_claims(dc, ga)
    assert clearer.value == cells(0.05) * (13 - 9)
    assert clearer.verdict == "pass"  # 40 cells more, against half of 26 + 34 boundary cells
    assert higher.value == pytest.approx(3 * CELL)
    assert higher.verdict == "pass"
    assert higher.paper_value is None and "no experimental height" in higher.paper_note


def test_kernels_reversed_or_within_resolution_fail():
    dc = (wet_run(pocket_bottom=13, second_top=BORE_TOP + 1), dict(WET, kernel="double-cosine"))
    ga = (wet_run(pocket_bottom=9, second_top=BORE_TOP + 2), dict(WET, kernel="gaussian"))
    clearer, higher = pc.kernel_comparison_claims(dc, ga)
    assert clearer.verdict == "fail" and clearer.value < 0
    # one cell higher: within the two surfaces' half-cell uncertainties
    assert higher.value == pytest.approx(CELL) and higher.verdict == "fail"


def test_kernels_without_roll_ups_are_not_applicable_and_wrong_kernels_refused():
    flat = wet_frames([wet_base(x) for x in fronts(6)])
    clearer, higher = pc.kernel_comparison_claims((flat, dict(WET, kernel="double-cosine")),
                                                  (flat, dict(WET, kernel="gaussian")))
    assert clearer.verdict == "n/a"
    assert higher.verdict == "fail"  # the Gaussian run has no second roll-up
    with pytest.raises(pc.ClaimInputError, match="kernel"):
        pc.kernel_comparison_claims((flat, dict(WET, kernel="gaussian")),
                                    (flat, dict(WET, kernel="gaussian")))


# ----------------------------------------------------------------------------- 3D column
C3 = 0.02  # m: the 1.6 x 0.6 x 0.6 m tank in 80 x 30 x 30 cells
COL = dict(dim=3, dx=C3, column_width=0.4, column_height=0.4, tank_length=1.6, tank_width=0.6,
           downstream_depth=0.0, obstacle_x0=0.9, obstacle_x1=1.02, obstacle_y0=0.24,
           obstacle_y1=0.36, kernel="double-cosine")
I0, I1, J0, J1 = 45, 51, 12, 18  # the column's cells


def c3(x: float) -> int:
    return int(round(x / C3))


def frame3d(t: float, wet: np.ndarray) -> Frame:
    return Frame(t=t, cell=C3, origin=(0.0, 0.0, 0.0), wet=wet)


def slab(front: float, depth: int = 5) -> np.ndarray:
    wet = np.zeros((80, 30, 30), dtype=bool)
    wet[:c3(front), :, :depth] = True
    return wet


def column_frames(both_sides: bool = True, meet: bool = True, wake_early: bool = False,
                  run_up: int = 15, backflow: bool = False) -> list[Frame]:
    """Before the column: a slab advancing 0.5 .. 0.8 m; then the flow against the column
    (run-up cells on its face), past it on one or both sides, reaching the end wall; with
    ``backflow`` a last frame (t = 0.32 s) in which the returned water fills the column's
    shadow from the end wall to its back face."""
    out = [frame3d(0.04 * (k + 1), slab(0.5 + 0.1 * k)) for k in range(4)]  # t 0.04..0.16
    for k, reach in enumerate((1.2, 1.6, 1.6)):  # t 0.2, 0.24, 0.28
        w = slab(0.9)  # up to the column's face (x = 0.9 m)
        w[I0 - 2:I0, J0:J1, :run_up] = True  # the splash on the face
        w[I0:c3(reach), :J0, :4] = True
        if both_sides:
            w[I0:c3(reach), J1:, :4] = True
        if meet and k == 2:
            w[c3(1.54):, :, :4] = True  # the end wall, shadow included
        if wake_early and k == 1:
            w[I1:I1 + 6, J0:J1, :3] = True
        out.append(frame3d(0.2 + 0.04 * k, w))
    if backflow:
        w = out[-1].wet.copy()
        w[I1:, J0:J1, :3] = True  # the shadow, back face to end wall
        out.append(frame3d(0.32, w))
    return out


def test_3d_centre_line_like_the_2d_section():
    frames = column_frames()
    t2 = np.linspace(0.0, 0.3, 61)
    x2 = np.interp(t2, [0.0, 0.04, 0.16, 0.3], [0.4, 0.5, 0.8, 1.15])
    c = pc.like_2d_claim(frames, COL, t2, x2 + 0.01)
    assert c.verdict == "pass"
    assert c.value == pytest.approx(0.01 / 0.5)
    assert len(c.detail["frames"]) == 4  # t = 0.04 .. 0.16, before the face
    far = pc.like_2d_claim(frames, COL, t2, x2 + 0.06)  # 12 % of the travel, 3 cells
    assert far.verdict == "fail" and far.value == pytest.approx(0.12)
    short = pc.like_2d_claim(frames, COL, t2[:9], x2[:9])  # the series ends at 0.04 s
    assert short.verdict == "n/a"
    assert pc.like_2d_claim(frames, COL, None, None).verdict == "n/a"


def test_3d_splash_run_up_against_incoming_depth():
    c = pc.splash_claim(column_frames(), COL)
    assert c.detail["incoming_depth_m"] == pytest.approx(5 * C3)
    assert c.value == pytest.approx(15 / 5) and c.verdict == "pass"
    low = pc.splash_claim(column_frames(run_up=8), COL)
    assert low.value == pytest.approx(8 / 5) and low.verdict == "fail"


def test_3d_both_sides_and_one_side_only():
    c = pc.both_sides_claim(column_frames(), COL)
    assert c.verdict == "pass" and c.value == pytest.approx(1.0)
    one = pc.both_sides_claim(column_frames(both_sides=False), COL)
    assert one.verdict == "fail" and one.value == 0.0


def test_3d_streams_meet_at_the_end_wall():
    c = pc.streams_meet_claim(column_frames(), COL)
    assert c.verdict == "pass" and c.value == pytest.approx(0.28)
    assert c.detail["t_wake_s"] is None
    early = pc.streams_meet_claim(column_frames(wake_early=True), COL)
    assert early.verdict == "fail" and early.detail["t_wake_s"] == pytest.approx(0.24)
    one = pc.streams_meet_claim(column_frames(both_sides=False), COL)
    assert one.verdict == "fail"
    never = pc.streams_meet_claim(column_frames()[:5], COL)  # ends before the end wall
    assert never.verdict == "n/a"


def test_3d_backflow_reaches_the_back_face():
    c = pc.backflow_reaches_claim(column_frames(backflow=True), COL)
    assert c.verdict == "pass" and c.value == pytest.approx(0.32)
    assert c.detail["t_meet_s"] == pytest.approx(0.28)
    never = pc.backflow_reaches_claim(column_frames(), COL)  # the shadow stays dry behind
    assert never.verdict == "fail" and never.value is None
    assert never.detail["frames"][0]["shadow_filled_fraction"] < 1.0
    no_meet = pc.backflow_reaches_claim(column_frames(meet=False, backflow=False), COL)
    assert no_meet.verdict == "n/a"


def test_3d_before_the_column_only_is_not_applicable():
    frames = column_frames()[:4]
    claims = pc.column_3d_claims(frames, COL)
    assert [c.verdict for c in claims] == ["n/a"] * 6


def force(t, negative_from=0.6, negative_for=0.2):
    f = 10.0 * np.exp(-(((t - 0.2) / 0.05) ** 2))
    return f - 5.0 * ((t >= negative_from) & (t <= negative_from + negative_for))


def test_3d_backflow_sign_change_time():
    t = np.arange(0.0, 1.0, 0.005)
    c = pc.backflow_claim(t, force(t), COL)
    assert c.verdict == "pass"
    assert abs(c.value - 0.6) <= 0.5 * SMOOTHING_S + 0.005
    assert c.detail["t_peak_s"] == pytest.approx(0.2, abs=0.005)


def test_3d_backflow_short_blip_fails_and_short_series_is_na():
    t = np.arange(0.0, 1.0, 0.005)
    blip = pc.backflow_claim(t, force(t, negative_for=0.02), COL)
    assert blip.verdict == "fail" and blip.value is None
    early = pc.backflow_claim(t[t < 0.4], force(t[t < 0.4]), COL)
    assert early.verdict == "n/a" and "earliest conceivable return" in early.reason
    tail = pc.backflow_claim(t[t < 0.62], force(t[t < 0.62]), COL)
    assert tail.verdict == "n/a"


def test_claims_of_a_whole_3d_run_in_order():
    t = np.arange(0.0, 1.0, 0.005)
    t2 = np.linspace(0.0, 0.3, 61)
    x2 = np.interp(t2, [0.0, 0.04, 0.16, 0.3], [0.4, 0.5, 0.8, 1.15])
    claims = pc.column_3d_claims(column_frames(backflow=True), COL, section_t=t2,
                                 section_front=x2, force_t=t, force_x=force(t))
    assert [c.key for c in claims] == ["column-3d-like-2d", "column-3d-splash",
                                       "column-3d-both-sides", "column-3d-streams-meet",
                                       "column-3d-backflow-reaches", "column-3d-backflow"]
    assert [c.verdict for c in claims] == ["pass"] * 6
    assert all(c.figure == "8-9" and type(c.value) is float for c in claims)
    json.dumps([c.as_dict() for c in claims])


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("call, match", [
    (lambda: pc.dry_bed_claims(["not a frame"], DRY), "Frame"),
    (lambda: pc.dry_bed_claims(dry_frames(dry_run()), {k: v for k, v in DRY.items()
                                                       if k != "tank_length"}), "tank_length"),
    (lambda: pc.dry_bed_claims(dry_frames(dry_run()), dict(DRY, column_height=math.nan)),
     "column_height"),
    (lambda: pc.dry_bed_claims(dry_frames(dry_run()) + [Frame(2.0, CELL, (0.0, 0.0),
                                                              np.zeros((10, 10), bool))], DRY),
     "share"),
    (lambda: pc.wet_bed_claims(dry_frames(dry_run()), DRY), "downstream_depth"),
    (lambda: pc.dry_bed_claims(column_frames(), DRY), "3D frame"),
    (lambda: pc.backflow_claim([0.0, 1.0], [1.0], COL), "one length"),
    (lambda: pc.splash_claim(column_frames(), dict(COL, obstacle_x0=2.0)), "column must stand"),
])
def test_bad_input_is_one_sphval_error(call, match):
    with pytest.raises(SphvalError, match=match) as info:
        with input_errors():
            call()
    assert "\n" not in str(info.value)


def test_claim_refuses_an_unknown_verdict():
    with pytest.raises(ValueError):
        pc.Claim("k", "5", "s", "m", 1.0, "dx", "c", "maybe", "r")

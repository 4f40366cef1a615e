"""Lobovsky's first peaks against the experiment's own spread (Table 2: the 2.5-97.5 % range of
the peak over 100 repetitions), and the declared sensor protocol, on synthetic signals (no
simulation)."""

import json

import numpy as np
import pytest

from sphval.report.sections import loads
from sphval.solver.setup import resolve
from sphval.validation import pressure as PM
from sphval.validation import reference as R
from sphval.validation.nondim import impact_pressure_to_pascal, impact_time
from sphval.validation.targets import lobovsky as L

#: Table 2 in rho g H (rho = 1000), as published: (median, p025, p975)
PUBLISHED = {1: (3.107, 2.550, 4.451), 2: (1.953, 1.810, 2.151),
             3: (1.487, 1.352, 1.686), 4: (1.024, 0.822, 1.234)}


def _cfg(**over) -> dict:
    return json.loads(resolve("lobovsky-2d", over).to_json())


def _pulse(T, onset, height, width=0.15):
    """A smooth first impact: a raised-cosine bump of ``height`` starting at ``onset`` (T),
    ``width`` long in T (the experiment's first peak lasts about 0.15 in T, 25 ms)."""
    x = (T - onset) / width
    return np.where((x > 0) & (x < 1), height * 0.5 * (1 - np.cos(2 * np.pi * x)), 0.0)


def _frame(cfg, heights, spike=None, with_wall=True):
    """A probes frame: sensor n reads a bump of ``heights[n]`` (rho g H) from T = 2.5, in
    every column; ``spike`` = (sensor, height) adds one 50 us sample of that height on top."""
    import pandas as pd

    t = np.arange(0.0, cfg["t_end"], 1.0 / cfg["probe_rate"])
    T = impact_time(t, 0.3, cfg["gravity"])
    cols = {"t_s": t}
    for n, h in heights.items():
        P = _pulse(T, 2.5, h)
        if spike is not None and spike[0] == n:
            P[np.argmax(P)] += spike[1]
        pa = impact_pressure_to_pascal(P, cfg["rho0"], 0.3, cfg["gravity"])
        cols[f"p_sensor{n}_Pa"] = pa
        if with_wall:
            cols[f"pwall_sensor{n}_Pa"] = pa
            cols[f"pwallg_sensor{n}_Pa"] = pa
    return pd.DataFrame(cols)


def test_table2_is_shipped_with_its_header_and_the_published_numbers():
    for n, (med, lo, hi) in PUBLISHED.items():
        assert L.table2(f"sensor{n}") == pytest.approx({"median": med, "p025": lo, "p975": hi},
                                                       abs=5e-4)
    for name in L.PEAK_STATS.values():
        assert name in R.list_references()
        s = R.load_reference(name)
        raw = [ln.rstrip("\r\n") for ln in s.path.read_text(encoding="utf-8").splitlines()]
        assert s.header == [ln for ln in raw if ln.startswith("#")] and len(s.header) >= 8
        assert s.source.startswith("L. Lobovsky") and "Table 2" in s.source
        assert "10.1016/j.jfluidstructs.2014.03.009" in "\n".join(s.header)
    # the mbar columns are the same numbers at rho g H = 29.43 mbar (the header's conversion)
    text = R.load_reference("lobovsky-peaks-median").path.read_text(encoding="utf-8")
    row1 = next(ln for ln in text.splitlines() if ln.startswith("1,"))
    assert float(row1.split(",")[2]) / 29.43 == pytest.approx(3.107, abs=2e-3)


def test_range_verdict_within_below_above_and_the_distance():
    assert PM.range_verdict(2.0, 1.81, 2.151) == {"verdict": "within", "distance": 0.0, "reason": None}
    below = PM.range_verdict(1.5, 1.81, 2.151)
    assert below["verdict"] == "below" and below["distance"] == pytest.approx(0.31)
    above = PM.range_verdict(3.0, 1.81, 2.151)
    assert above["verdict"] == "above" and above["distance"] == pytest.approx(0.849)
    assert PM.range_verdict(1.81, 1.81, 2.151)["verdict"] == "within"  # the ends are inside
    assert PM.range_verdict(None, 1.81, 2.151)["verdict"] is None
    assert PM.range_verdict(float("nan"), 1.81, 2.151)["distance"] is None
    with pytest.raises(ValueError):
        PM.range_verdict(1.0, 2.0, 1.0)


def test_synthetic_peaks_inside_below_and_above_get_their_verdicts():
    """Sensor 1 inside its range, 2 below, 3 above, 4 inside; every signal (the bumps are
    slow, so the filters leave them) gets the same verdict, and the old keys stay."""
    cfg = _cfg()
    heights = {1: 3.5, 2: 1.5, 3: 2.0, 4: 1.0}
    res = L.compare_frame(cfg, _frame(cfg, heights))
    s = L.summary({"pressure": {**res, "reason": None}})
    want = {1: "within", 2: "below", 3: "above", 4: "within"}
    for n, verdict in want.items():
        med, lo, hi = PUBLISHED[n]
        assert s[f"p{n}_peak_p025"] == pytest.approx(lo, abs=5e-4)
        assert s[f"p{n}_peak_p975"] == pytest.approx(hi, abs=5e-4)
        assert s[f"p{n}_peak_median"] == pytest.approx(med, abs=5e-4)
        for _, suffix in L.SIGNALS:
            assert s[f"p{n}_peak_verdict{suffix}"] == verdict, (n, suffix)
            assert s[f"p{n}_peak_in_range{suffix}"] is (verdict == "within")
        assert s[f"p{n}_first_peak"] == pytest.approx(heights[n], rel=1e-3)
    assert s["p2_peak_range_distance"] == pytest.approx(1.810 - 1.5, abs=2e-3)
    assert s["p3_peak_range_distance"] == pytest.approx(2.0 - 1.686, abs=2e-3)
    assert s["p1_peak_range_distance"] == 0.0
    # the median-curve comparison stays beside it (the scorecard reads these)
    assert s["p2_peak_f"] == pytest.approx(1.5, rel=0.02)
    assert s["p2_peak_exp"] == pytest.approx(1.871, abs=1e-3)
    assert set(s) <= set(L.SUMMARY_KEYS)


def test_the_protocol_filter_takes_a_one_sample_spike_off_and_keeps_the_impact():
    """A 50 us spike of +2 rho g H on sensor 2's face, on a 25 ms impact of 1.85: raw it is
    the peak (above the range). The protocol (zero-phase 4th-order Butterworth at f_c = 1 kHz,
    |H|^4 overall) keeps of a one-sample spike of height A only its area spread over the
    filter's band, A dt * 2 f_c * (pi/8)/sin(pi/8) = 0.103 A at dt = 50 us, so the run's peak
    is back inside; the impact alone keeps its height within 2 %."""
    cfg = _cfg()
    heights = {1: 3.0, 2: 1.85, 3: 1.5, 4: 1.0}
    A = 2.0
    res = L.compare_frame(cfg, _frame(cfg, heights, spike=(2, A)))
    b = res["sensors"]["sensor2"]
    assert b["wall_fixed"]["first"]["peak"] == pytest.approx(1.85 + A, rel=1e-3)
    assert b["wall_fixed"]["first"]["verdict"] == "above"
    clean = L.compare_frame(cfg, _frame(cfg, heights))["sensors"]["sensor2"]
    assert clean["protocol"]["first"]["peak"] == pytest.approx(1.85, rel=0.02)
    prot = b["protocol"]["first"]
    kept = 2 * L.PROTOCOL_LOWPASS_HZ / cfg["probe_rate"] * (np.pi / 8) / np.sin(np.pi / 8)
    assert prot["peak"] - clean["protocol"]["first"]["peak"] == pytest.approx(kept * A, rel=0.05)
    assert prot["verdict"] == "within"
    assert b["range"]["protocol_filter_applied"] is True
    sens = b["sensitivity"]
    assert sens["filters_hz"] == list(L.SENSITIVITY_HZ) and sens["above_nyquist_hz"] == []
    assert sens["min"] == min(sens["peaks"]) and sens["max"] == max(sens["peaks"])
    k = sens["filters_hz"].index(L.PROTOCOL_LOWPASS_HZ)
    assert sens["peaks"][k] == pytest.approx(prot["peak"])
    assert sens["peaks"][-1] > sens["peaks"][0]  # a 5 kHz filter lets more of the spike through
    assert "not covered" in sens["sizes"]


def test_sampling_below_the_filter_says_so():
    """At 1 kHz sampling the 0.5-5 kHz cut-offs are at or above Nyquist: listed, not applied."""
    cfg = _cfg(probe_rate=1000.0)
    b = L.compare_frame(cfg, _frame(cfg, {2: 1.95}))["sensors"]["sensor2"]
    assert b["range"]["protocol_filter_applied"] is False
    assert b["sensitivity"]["above_nyquist_hz"] == [500.0, 1000.0, 2000.0, 5000.0]
    assert b["sensitivity"]["filters_hz"] == [200.0]


def test_runs_scored_before_the_range_existed_still_score_and_render():
    """A run without wall columns has no protocol but its raw verdicts; a metrics.json
    written before the range existed keeps its old keys and the report still renders it."""
    cfg = _cfg()
    res = L.compare_frame(cfg, _frame(cfg, {2: 1.5}, with_wall=False))
    s = L.summary({"pressure": {**res, "reason": None}})
    assert s["p2_peak_verdict"] == "below" and "p2_peak_verdict_p" not in s
    old = json.loads(json.dumps(res))
    for b in old["sensors"].values():
        b.pop("range")
        b.pop("sensitivity", None)
        for kind, _ in L.SIGNALS:
            (b.get(kind) or {}).pop("first", None)
    s_old = L.summary({"pressure": {**old, "reason": None}})
    assert "p2_peak_verdict" not in s_old and s_old["p2_peak"] == pytest.approx(1.5, rel=1e-3)
    html = loads.range_table([_Run({"summary": s_old})])
    assert "sensor 2" in html and "1.81" in html  # the range shown, the run's cells dashes
    html_new = loads.range_table([_Run({"summary": s})])
    assert "below" in html_new


class _Run:
    """The little of a report Run the range table reads."""

    def __init__(self, metrics):
        self.metrics = metrics
        self.label = "synthetic"
        self.config = {"dx": 0.003}

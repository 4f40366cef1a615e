"""The report's Lobovsky sections show each sensor's first peak against Table 2's range, raw and
under the declared sensor protocol, from a tiny cache of runs with synthetic probes (the
experiment's median plus noise; no simulation beyond the 2 ms runs that make the folders)."""

from __future__ import annotations

import json

from test_pressure_report import _cache  # the same synthetic cache

from sphval.report import build_report


def test_the_pressure_section_scores_the_first_peaks_against_table_2(tmp_path):
    keys = _cache(tmp_path / "results")
    html = build_report("imp", tmp_path / "results", tmp_path / "reports").read_text()
    assert "first peak against the experiment's spread (Table 2)" in html
    for rng in ("3.11 [2.55, 4.45]", "1.95 [1.81, 2.15]", "1.49 [1.35, 1.69]", "1.02 [0.82, 1.23]"):
        assert rng in html
    assert "1 kHz" in html or "1000 Hz" in html  # the protocol's filter is named
    s = json.loads((tmp_path / "results" / "runs" / keys[0] / "metrics.json").read_text())["summary"]
    verdict = s["p2_peak_verdict"]
    assert verdict in ("within", "below", "above")
    assert f"{s['p2_first_peak']:.2f} <small>{verdict}" in html
    assert "p2_peak_verdict_p" not in s  # these runs have no wall sensor: no protocol, a dash

"""The scorecard: a tiny matrix end to end, --against, failed rows, bad input, generation
of the rows from the registries."""

from __future__ import annotations

import csv
import json
import math
import re
import shutil
from pathlib import Path

import pytest

from sphval.cli import main
from sphval.harness import scorecard as S
from sphval.harness.cache import ResultStore
from sphval.io import rundir
from sphval.solver import models

TARGETS = """
[[targets]]
name = "front"
case = "dry-bed-1"
metric = "summary.front_rms_Z_shifted"
resolutions = [0.02, 0.0125]
t_end = 0.1
threshold = 0.04
source = "Table 2 reading grid"

[[targets]]
name = "rest"
case = "hydrostatic-tank"
metric = "derived.at_rest_speed_ratio"
resolutions = [0.025, 0.02]
t_end = 0.04
threshold = 1.0
source = "2 % of sqrt(g H)"
"""
TINY = """
name = "tiny"
[variants]
rows = ["default", "kernel=gaussian", "density_error_limit=0.0001"]
""" + TARGETS


def _write(tmp_path, text, name="tiny.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """The tiny scorecard run once: 3 variants x 2 targets x 2 resolutions = 12 runs."""
    tmp = tmp_path_factory.mktemp("scorecard")
    toml = _write(tmp, TINY)
    results, out = tmp / "res", tmp / "reports"
    code = main(["scorecard", str(toml), "--results", str(results), "--out", str(out),
                 "--jobs", "1"])
    return {"code": code, "toml": toml, "results": results, "out": out,
            "dir": out / "scorecard-tiny"}


def test_tiny_scorecard_writes_its_report(tiny_run):
    assert tiny_run["code"] == 0
    d = tiny_run["dir"]
    for name in ("index.html", "scorecard.csv", "scorecard.png"):
        assert (d / name).is_file(), name
    assert (d / "scorecard.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tiny_run["results"] / "scorecards" / "scorecard-tiny.csv").read_text() == \
        (d / "scorecard.csv").read_text()


def test_csv_equals_the_runs_metrics_json(tiny_run):
    rows = _rows(tiny_run["dir"] / "scorecard.csv")
    assert list(rows[0]) == list(S.CSV_COLUMNS)
    store = ResultStore(tiny_run["results"])
    scored = [r for r in rows if r["variant"] in ("default", "kernel=gaussian")]
    assert len(scored) == 2 * 2 * 2
    for r in scored:
        d = store.run_dir(r["run_key"])
        cfg = json.loads((d / "config.json").read_text())
        assert cfg["dx"] == float(r["resolution"])
        if r["target"] == "front":
            want = json.loads((d / "metrics.json").read_text())["summary"]["front_rms_Z_shifted"]
        else:  # derived from timeseries.csv: the late max speed over 2 % sqrt(g H)
            ts = rundir.read_timeseries(d)
            late = ts["max_speed_m_per_s"][ts["t_s"] >= 0.5 * ts["t_s"].iloc[-1]]
            want = late.max() / (0.02 * math.sqrt(9.81 * 0.1))
        assert float(r["value"]) == pytest.approx(want, rel=1e-8), r
    # the cell: the finest value, the change from the coarser one, the verdict
    for variant in ("default", "kernel=gaussian"):
        for target, threshold in (("front", 0.04), ("rest", 1.0)):
            coarse, fine = [r for r in scored if r["variant"] == variant and r["target"] == target]
            assert float(coarse["resolution"]) > float(fine["resolution"])
            assert coarse["verdict"] == "" and fine["verdict"] in ("within", "near", "outside")
            u = abs(float(fine["value"]) - float(coarse["value"]))
            assert float(fine["uncertainty"]) == pytest.approx(u, rel=1e-8)
            v = abs(float(fine["value"]))
            want = "within" if v <= threshold else (
                "near" if v <= 2 * threshold or v - u <= threshold else "outside")
            assert fine["verdict"] == want
            assert fine["source"]


def test_a_failing_variant_shows_failed_with_its_reason(tiny_run):
    rows = [r for r in _rows(tiny_run["dir"] / "scorecard.csv")
            if r["variant"] == "density_error_limit=0.0001"]
    assert rows
    for r in rows:
        assert r["value"] == ""  # never a score
        assert r["status"] == "failed"
    cells = [r for r in rows if r["verdict"]]
    assert len(cells) == 2 and all(r["verdict"] == "failed" for r in cells)
    assert all("density" in r["reason"] for r in cells), [r["reason"] for r in cells]
    page = (tiny_run["dir"] / "index.html").read_text()
    assert "data-variant='density_error_limit=0.0001' data-target='front' data-verdict='failed'" \
        in page
    assert "data-state='failed'" in page


def test_rerun_reuses_every_run(tiny_run, capsys):
    before = {p.name: (p / "COMPLETE").stat().st_mtime_ns
              for p in (tiny_run["results"] / "runs").iterdir() if p.is_dir()}
    assert main(["scorecard", str(tiny_run["toml"]), "--results", str(tiny_run["results"]),
                 "--out", str(tiny_run["out"]), "--check"]) == 0
    out = capsys.readouterr().out
    assert "12 cached, 0 completed" in out and "check default: PASS" in out
    after = {p.name: (p / "COMPLETE").stat().st_mtime_ns
             for p in (tiny_run["results"] / "runs").iterdir() if p.is_dir()}
    assert before == after


def test_check_fails_on_the_check_row(tiny_run, tmp_path, capsys):
    text = TINY.replace('[variants]', '[check]\nvariant = "density_error_limit=0.0001"\n'
                                      '[variants]')
    toml = _write(tmp_path, text)
    assert main(["scorecard", str(toml), "--results", str(tiny_run["results"]), "--out",
                 str(tmp_path / "r"), "--check"]) == 1
    assert "FAIL" in capsys.readouterr().out


def _synthetic(root: Path, sc, values: dict) -> Path:
    """A results folder whose runs are stored metrics.json files with the given values."""
    store = ResultStore(root)
    for (variant, target), per_dx in values.items():
        cell = sc.cells[(variant, target)]
        for r, v in zip(cell.runs, per_dx):
            d = store.run_dir(r.key)
            d.mkdir(parents=True, exist_ok=True)
            (d / "config.json").write_text(r.cfg.to_json())
            (d / "meta.json").write_text(json.dumps({"status": "completed", "cpu_time_s": 1.5}))
            (d / "metrics.json").write_text(json.dumps({"summary": {"front_rms_Z_shifted": v}}))
            (d / "run.json").write_text(json.dumps({"key": r.key, "status": "completed"}))
            rundir.write_marker(d, r.key, "completed")
    return root


AGAINST = """
name = "cmp"
[variants]
rows = ["default", "kernel=gaussian", "cs=0"]

[[targets]]
name = "a"
case = "dry-bed-1"
metric = "summary.front_rms_Z_shifted"
resolutions = [0.02, 0.0125]
t_end = 0.1
threshold = 0.04
source = "s"

[[targets]]
name = "b"
case = "dry-bed-1"
metric = "summary.front_rms_Z_shifted"
resolutions = [0.025, 0.01]
t_end = 0.1
threshold = 0.04
source = "s"
"""


def test_against_highlights_exactly_the_cells_that_moved(tmp_path, capsys):
    toml = _write(tmp_path, AGAINST, "cmp.toml")
    sc = S.load_scorecard(toml)
    base = {("default", "a"): (0.050, 0.030), ("default", "b"): (0.050, 0.030),
            ("kernel=gaussian", "a"): (0.060, 0.020), ("kernel=gaussian", "b"): (0.070, 0.065),
            ("cs=0", "a"): (0.040, 0.036), ("cs=0", "b"): (0.040, 0.036)}
    # against the new cells' uncertainty (fine minus coarse): default/b moves by 0.025 >
    # 0.005 (and from within to near); cs=0/a by 0.003 < 0.007 and kernel=gaussian/b by
    # 0.004 < 0.006 stay (same verdicts)
    moved = dict(base)
    moved[("default", "b")] = (0.050, 0.055)
    moved[("cs=0", "a")] = (0.046, 0.039)
    moved[("kernel=gaussian", "b")] = (0.075, 0.069)
    other = _synthetic(tmp_path / "old", sc, base)
    assert main(["scorecard", str(toml), "--results", str(other), "--out",
                 str(tmp_path / "rep-old")]) == 0
    new = _synthetic(tmp_path / "new", sc, moved)
    capsys.readouterr()
    assert main(["scorecard", str(toml), "--results", str(new), "--out",
                 str(tmp_path / "rep-new"), "--against", str(other)]) == 0
    out = capsys.readouterr().out
    assert "0 completed" in out  # nothing was simulated: every run was in the cache
    assert "1 cell(s) moved: default/b" in out
    page = (tmp_path / "rep-new" / "scorecard-cmp" / "index.html").read_text()
    moved_cells = re.findall(r"<td class='cell [a-z/]+ moved'[^>]*data-variant='([^']+)' "
                             r"data-target='([^']+)'", page)
    assert moved_cells == [("default", "b")]
    # a report folder or the CSV itself work as well
    for where in (tmp_path / "rep-old" / "scorecard-cmp",
                  tmp_path / "rep-old" / "scorecard-cmp" / "scorecard.csv"):
        assert main(["scorecard", str(toml), "--results", str(new), "--out",
                     str(tmp_path / "rep-new"), "--against", str(where)]) == 0
        assert "1 cell(s) moved: default/b" in capsys.readouterr().out


def test_rows_come_from_the_registries(monkeypatch, tmp_path, capsys):
    names = S.registry_variants()
    assert names[:2] == ["paper", "default"]
    for selector, (_, registry) in models.REGISTRIES.items():
        for entry in registry:
            default = S.FIELDS[selector].default
            assert (f"{selector}={entry}" in names) == (entry != default)
    monkeypatch.setitem(models.WALL_PRESSURE, "halved",
                        models.Model("halved", "a new clamp", apply=lambda p: 0.5 * p))
    # a polynomial gate without coefficients contradicts itself (refused): give it some
    toml = _write(tmp_path, "name = 'gen'\n[variants]\ngenerate = true\n[variants.settings]\n"
                  "'gate=polynomial' = { gate_coefficients = [1.0] }\n" + TARGETS, "gen.toml")
    sc = S.load_scorecard(toml)
    assert "wall_pressure=halved" in [v.name for v in sc.variants]
    assert main(["scorecard", str(toml), "--results", str(tmp_path / "r"), "--dry-run"]) == 0
    assert "[wall_pressure=halved]" in capsys.readouterr().out
    assert not (tmp_path / "r").exists()


def test_shipped_scorecards_load_and_dry_run(capsys, tmp_path):
    assert set(S.available_scorecards()) >= {"scorecard", "scorecard-quick", "scorecard-walls"}
    walls = S.load_scorecard("walls")
    assert [v.name for v in walls.variants] == [
        "default", "wall_model=adami", "wall_model=adami-free-slip",
        "wall_model=adami-free-slip-bed", "wall_model=adami-log-law-bed",
        "wall_model=adami+wall_pressure=eos", "wall_model=adami-log-law-bed+wall_pressure=eos"]
    assert all(t.source for t in walls.targets)
    for name in ("quick", None):
        sc = S.load_scorecard(name)
        assert sc.variants[0].name == "paper" and sc.variants[1].name == "default"
        assert all(t.source for t in sc.targets)
    assert main(["scorecard", "quick", "--dry-run", "--results", str(tmp_path / "r")]) == 0
    out = capsys.readouterr().out
    assert "scorecard scorecard-quick:" in out and "CPU-s estimated" in out
    assert main(["scorecard", "--dry-run", "--results", str(tmp_path / "r")]) == 0
    assert "scorecard scorecard:" in capsys.readouterr().out


BAD = [
    ("unknown variant", TINY.replace('"kernel=gaussian"', '"kernel=quintic"'), "unknown variant"),
    ("unknown field", TINY.replace('"kernel=gaussian"', '"colour=red"'), "unknown variant"),
    ("duplicate rows", TINY.replace('"kernel=gaussian"', '"default"'), "duplicate row"),
    ("same physics", TINY.replace('"kernel=gaussian"', '"cs=0.12"'), "duplicate rows"),
    ("unknown target metric", TINY.replace('summary.front_rms_Z_shifted', 'summary.speed'),
     "unknown metric"),
    ("not applicable", TINY.replace('case = "hydrostatic-tank"', 'case = "dry-bed-2"'),
     "does not apply"),
    ("gap on a full tank", TINY.replace('metric = "derived.at_rest_speed_ratio"',
                                        'metric = "summary.floor_gap_dx"'), "does not apply"),
    ("threshold without source", TINY.replace('source = "2 % of sqrt(g H)"', ''), "no source"),
    ("duplicate target", TINY.replace('name = "rest"', 'name = "front"'), "duplicate target"),
    ("unknown exclude", "name='x'\n[variants]\nexclude = ['kernel=nope']\n" + TARGETS,
     "unknown variant"),
    ("resolutions order", TINY.replace("[0.02, 0.0125]", "[0.0125, 0.02]"), "coarse to fine"),
]


@pytest.mark.parametrize("what,text,msg", BAD, ids=[b[0] for b in BAD])
def test_bad_input_one_line_exit_2_nothing_run(what, text, msg, tmp_path, capsys):
    toml = _write(tmp_path, text)
    results = tmp_path / "res"
    assert main(["scorecard", str(toml), "--results", str(results), "--out",
                 str(tmp_path / "rep")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and msg in err, err
    assert not results.exists() and not (tmp_path / "rep").exists()


def test_unknown_scorecard_name(capsys):
    assert main(["scorecard", "nonesuch", "--dry-run"]) == 2
    assert "unknown scorecard" in capsys.readouterr().err


def test_too_large_is_refused_before_anything_runs(tmp_path, capsys):
    toml = _write(tmp_path, TINY)
    results = tmp_path / "res"
    assert main(["scorecard", str(toml), "--results", str(results), "--max-particles", "100"]) == 2
    assert "particle" in capsys.readouterr().err
    over = TINY.replace('name = "tiny"', 'name = "tiny"\nbudget_cpu_s = 0.001')
    assert main(["scorecard", str(_write(tmp_path, over)), "--results", str(results)]) == 2
    assert "budget_cpu_s" in capsys.readouterr().err
    assert not results.exists()


def test_verdict_rules():
    t = S.Target("t", "t", "dry-bed-1", "summary.front_rms_Z", None, (0.02, 0.01), 0.1, {},
                 0.1, "s")
    assert S.verdict(0.1, 0.0, t, 2.0) == "within"
    assert S.verdict(-0.05, 0.0, t, 2.0) == "within"  # |value|
    assert S.verdict(0.19, 0.0, t, 2.0) == "near"
    assert S.verdict(0.25, 0.16, t, 2.0) == "near"  # within given its uncertainty
    assert S.verdict(0.25, 0.1, t, 2.0) == "outside"
    hi = S.Target("t", "t", "lobovsky-2d", "summary.p2_band_fraction", None, (0.02, 0.01), 0.1,
                  {}, 0.9, "s", "higher")
    assert S.verdict(0.95, 0.0, hi, 2.0) == "within"
    assert S.verdict(0.5, 0.0, hi, 2.0) == "near"
    assert S.verdict(0.3, 0.1, hi, 2.0) == "outside"
    # observed order: errors halving with dx halving -> p = 1
    assert S.observed_order((0.04, 0.02, 0.01), (1.0, 0.5, 0.25)) == pytest.approx(1.0)


def test_a_combined_variant_sets_every_change_and_refuses_a_repeat():
    from sphval.harness.scorecard import parse_variant
    from sphval.solver.config import ConfigError

    v = parse_variant("wall_model=adami+h_over_dx=2")
    assert v.values == {"wall_model": "adami", "h_over_dx": 2.0}
    with pytest.raises(ConfigError, match="given twice"):
        parse_variant("h_over_dx=2+h_over_dx=1.3")
    with pytest.raises(ConfigError, match="no entry"):
        parse_variant("wall_model=adami+kernel=nope")

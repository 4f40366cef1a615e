"""`sphval report paper`: the gallery from a tiny swept copy of the paper experiment
(real solver runs of a few seconds), its compact runs, its refusals, and the committed
gallery's hashes against the shipped `paper` declaration."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from sphval.cli import main
from sphval.harness.experiments import load_experiment
from sphval.harness.reports import paper_report as build_paper_report
from sphval.io.compact import read_compact
from sphval.io.rundir import RunDirError
from sphval.report.paper import MissingRunsError

REPO = Path(__file__).resolve().parents[2]
FRAMES = "[0, 0.01, 0.02, 0.03, 0.04]"
TINY = f"""
name = "paper-tiny"
[base]
dx = 0.02
t_end = 0.04
[[groups]]
label = "paper-scheme"
base = {{ scheme = "paper", snapshot_times = {FRAMES} }}
product = {{ case = ["dry-bed-1"] }}
[[groups]]
label = "default-scheme"
base = {{ snapshot_times = {FRAMES} }}
product = {{ case = ["dry-bed-1"] }}
[[groups]]
label = "paper-scheme-janosi"
base = {{ scheme = "paper", dx = 0.0045, t_end = 0.02, snapshot_times = [0, 0.01, 0.02] }}
product = {{ case = ["wet-bed"], kernel = ["double-cosine", "gaussian"] }}
[[groups]]
label = "column-3d"
base = {{ case = "column-3d", dx = 0.04, t_end = 0.04, snapshot_times = {FRAMES} }}
product = {{ scheme = ["default"] }}
"""


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    root = tmp_path_factory.mktemp("paper")
    toml = root / "paper-tiny.toml"
    toml.write_text(TINY)
    results = root / "results"
    assert main(["sweep", str(toml), "--results", str(results), "--no-report", "--jobs", "1",
                 "--threads", "1"]) == 0
    return toml, results


@pytest.fixture(scope="module")
def gallery(swept, tmp_path_factory):
    toml, results = swept
    out = tmp_path_factory.mktemp("out")
    page = build_paper_report(results, out, experiment=str(toml))
    return toml, results, out, page


def _tree(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_page_has_a_section_per_figure_and_every_declared_key(gallery):
    toml, _, out, page = gallery
    text = page.read_text(encoding="utf-8")
    for title in ("Fig. 4", "Fig. 5", "Fig. 6a/6b", "Figs. 8–9"):
        assert f"## {title}" in text
    exp = load_experiment(str(toml))
    manifest = json.loads((out / "paper" / "gallery.json").read_text())
    assert set(manifest["runs"]) == {r.key for r in exp.runs}
    assert all(v["present"] for v in manifest["runs"].values())
    for name in manifest["figures"]:
        assert (out / "paper" / "figures" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"figures/{name}" in text
    for r in exp.runs:
        assert (out / "paper" / "runs" / r.key / "compact.json").is_file()
        assert f"runs/{r.key}/" in text
    assert "Incomplete" not in text


def test_rebuild_from_the_gallery_alone_and_from_the_cache_is_the_same(gallery, tmp_path):
    toml, results, out, _ = gallery
    before = _tree(out / "paper")
    copy = tmp_path / "docs"
    shutil.copytree(out, copy)
    build_paper_report(None, copy, experiment=str(toml))  # no cache at all
    assert _tree(copy / "paper") == before
    build_paper_report(results, copy, experiment=str(toml))  # from the cache again
    assert _tree(copy / "paper") == before


def test_missing_runs_are_listed_and_nothing_is_written(swept, tmp_path, capsys):
    toml, _ = swept
    out = tmp_path / "never"
    with pytest.raises(MissingRunsError) as err:
        build_paper_report(tmp_path / "empty", out, experiment=str(toml))
    exp = load_experiment(str(toml))
    listed = "\n".join(err.value.lines)
    assert all(r.key in listed for r in exp.runs)
    assert "sphval sweep" in listed
    assert not out.exists()


def test_allow_missing_draws_what_there_is_and_says_what_is_not(swept, tmp_path):
    toml, results = swept
    exp = load_experiment(str(toml))
    partial = tmp_path / "partial"
    shutil.copytree(results, partial)
    gone = exp.runs[0].key
    shutil.rmtree(partial / "runs" / gone)
    page = build_paper_report(partial, tmp_path / "out", experiment=str(toml), allow_missing=True)
    text = page.read_text(encoding="utf-8")
    assert "Incomplete: 1 of" in text and gone in text
    manifest = json.loads(page.with_name("gallery.json").read_text())
    assert manifest["runs"][gone]["present"] is False


def test_a_tampered_compact_run_is_refused(gallery, tmp_path):
    toml, _, out, _ = gallery
    copy = tmp_path / "docs"
    shutil.copytree(out, copy)
    key = load_experiment(str(toml)).runs[0].key
    ts = copy / "paper" / "runs" / key / "timeseries.csv"
    ts.write_text(ts.read_text().replace("0.", "9.", 1))
    with pytest.raises(RunDirError, match="differs"):
        read_compact(ts.parent, key)
    with pytest.raises(RunDirError):
        build_paper_report(None, copy, experiment=str(toml))


def test_frames_round_trip_the_water(gallery):
    toml, results, out, _ = gallery
    from sphval.io.compact import frames_of_run
    from sphval.io.verify import verify_run
    key = load_experiment(str(toml)).runs[0].key
    direct = frames_of_run(verify_run(results / "runs" / key, key))
    stored = read_compact(out / "paper" / "runs" / key, key).frames()
    assert [f.t for f in direct] == [f.t for f in stored]
    for a, b in zip(direct, stored, strict=True):
        assert np.array_equal(a.wet, b.wet)
        assert np.allclose(a.speed, b.speed, atol=float(a.speed.max()) / 255 + 1e-12)


def test_cli_report_paper_missing_exits_2(tmp_path, capsys):
    """`sphval report paper` with no runs anywhere: every declared run listed with its key,
    the command that makes them, exit 2, and no folder written."""
    out = tmp_path / "o"
    rc = main(["report", "paper", "--results", str(tmp_path / "none"), "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2
    assert all(r.key in err for r in load_experiment("paper").runs)
    assert "sphval sweep paper" in err and err.strip().splitlines()[-1].startswith("sphval: error:")
    assert not out.exists()


def test_cli_allow_missing_is_refused_for_a_standard_report(tmp_path, capsys):
    rc = main(["report", "default", "--results", str(tmp_path), "--allow-missing"])
    assert rc == 2 and "--allow-missing" in capsys.readouterr().err


def test_committed_gallery_matches_the_declared_paper_runs():
    """docs/paper/gallery.json lists exactly the keys of the shipped `paper` experiment: a
    change of any declared run's configuration, of the version or of the solver schema
    changes its key and fails this until the gallery is rebuilt."""
    manifest = json.loads((REPO / "docs" / "paper" / "gallery.json").read_text())
    exp = load_experiment("paper")
    assert manifest["experiment"] == "paper"
    assert set(manifest["runs"]) == {r.key for r in exp.runs}
    for key, entry in manifest["runs"].items():
        present = (REPO / "docs" / "paper" / "runs" / key / "compact.json").is_file()
        assert entry["present"] is present
        if present:
            read_compact(REPO / "docs" / "paper" / "runs" / key, key)

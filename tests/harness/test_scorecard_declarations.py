"""The scorecard's declarations checked when the file is loaded (issue 30, item 3): what a
target fixes, rows that contradict themselves, a [check] or a target that could run
nothing, finite thresholds, the run count, and --against read as a scorecard's CSV of the
same declared targets. Nothing here simulates: every case parses a declaration (resolving
its configurations) or reads a CSV."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from sphval.harness import scorecard as S
from sphval.harness.scorecard import scoring
from sphval.solver.config import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

FRONT = """
[[targets]]
name = "front"
case = "dry-bed-1"
metric = "summary.front_rms_Z_shifted"
resolutions = [0.02, 0.0125]
t_end = 0.1
threshold = 0.04
source = "Table 2 reading grid"
"""
REST = """
[[targets]]
name = "rest"
case = "hydrostatic-tank"
metric = "derived.at_rest_speed_ratio"
resolutions = [0.025, 0.02]
t_end = 0.04
threshold = 1.0
source = "2 % of sqrt(g H)"
"""
WET = """
[[targets]]
name = "stoker"
case = "wet-bed"
metric = "analytical.by_estimator.@default.speed_ratio"
relative_to = 1.0
resolutions = [0.02, 0.015]
t_end = 0.05
set = { downstream_depth = 0.08 }
threshold = 0.1
source = "a declared tolerance"
"""


def card(rows='["default"]', targets=FRONT + REST, head="", settings=""):
    return (f'name = "t"\n{head}\n[variants]\nrows = {rows}\n'
            + (f"[variants.settings]\n{settings}\n" if settings else "") + targets)


def parse(text, max_runs=None):
    return S.parse_scorecard(tomllib.loads(text), "t", None, max_runs)


def refused(text, *words, max_runs=None):
    with pytest.raises(ConfigError) as info:
        parse(text, max_runs)
    message = str(info.value)
    assert "\n" not in message
    for w in words:
        assert w in message, (w, message)
    return message


# ----------------------------------------------------------------------------- fixed keys
@pytest.mark.parametrize("row, key, what", [
    ('"dx=0.01"', "dx", "its resolutions dx = 0.02, 0.0125"),
    ('"t_end=0.5"', "t_end", "its end time t_end = 0.1 s"),
    ('"case=wet-bed"', "case", "its case 'dry-bed-1'"),
    ('"kernel=gaussian+dx=0.01"', "dx", "its resolutions"),
])
def test_a_row_may_not_set_what_a_target_fixes(row, key, what):
    msg = refused(card(f'["default", {row}]'), f"row {row}".replace('"', "'"), f"sets {key}",
                  "target 'front'", what)
    assert "not what a target measures" in msg


def test_a_row_setting_may_not_set_what_a_target_fixes():
    refused(card('["default", "kernel=gaussian"]', settings='"kernel=gaussian" = { dx = 0.01 }'),
            "row 'kernel=gaussian' sets dx", "target 'front'")


def test_a_row_may_not_set_a_key_of_a_targets_set_table():
    refused(card('["default", "downstream_depth=0.05"]', targets=FRONT + WET),
            "row 'downstream_depth=0.05' sets downstream_depth", "target 'stoker'",
            "downstream_depth = 0.08 in its set table")
    # sound_speed_factor sets the sound speed: a target that sets it fixes it
    wet_c = WET.replace("set = { downstream_depth = 0.08 }",
                        "set = { downstream_depth = 0.08, sound_speed = 40.0 }")
    refused(card('["default", "sound_speed_factor=2"]', targets=wet_c),
            "row 'sound_speed_factor=2' sets sound_speed", "target 'stoker'")


# ----------------------------------------------------------------------------- contradictions
@pytest.mark.parametrize("rows, settings, words", [
    # settings that undo the row's own change
    ('["default", "kernel=gaussian"]', '"kernel=gaussian" = { kernel = "double-cosine" }',
     ["row 'kernel=gaussian'", "settings set kernel", "cannot both hold"]),
    ('["default", "cs=0+h_over_dx=2"]', '"cs=0+h_over_dx=2" = { h_over_dx = 1.3 }',
     ["settings set h_over_dx", "cannot both hold"]),
    ('["default", "sound_speed_factor=2"]', '"sound_speed_factor=2" = { sound_speed = 80.0 }',
     ["settings set sound_speed", "cannot both hold"]),
    # 'default' and 'paper' promise a scheme: no settings
    ('["default", "cs=0"]', 'default = { cs = 0.2 }', ["row 'default'", "takes no settings"]),
    ('["default", "paper"]', 'paper = { kernel = "gaussian" }',
     ["row 'paper'", "takes no settings", "paper+KEY=VALUE"]),
    # an unknown model, a value of the wrong type or out of range in the settings
    ('["default", "cs=0"]', '"cs=0" = { kernel = "quintic" }',
     ["row 'cs=0'", "kernel has no entry 'quintic'"]),
    ('["default", "cs=0"]', '"cs=0" = { delta = "lots" }', ["row 'cs=0'", "delta='lots'"]),
    ('["default", "cs=0"]', '"cs=0" = { colour = 1 }', ["unknown configuration key 'colour'"]),
])
def test_contradictory_settings_are_refused(rows, settings, words):
    refused(card(rows, settings=settings), *words)


def test_a_row_the_solver_refuses_everywhere_is_refused_saying_why():
    # a polynomial gate without coefficients, and a sound speed beside the ratio model
    refused(card('["default", "gate=polynomial"]'), "row 'gate=polynomial' contradicts itself",
            "gate_coefficients is empty")
    refused(card('["default", "sound_speed_model=ratio"]',
                 settings='"sound_speed_model=ratio" = { sound_speed = 50.0 }'),
            "row 'sound_speed_model=ratio' contradicts itself", "give one of them")
    refused(card('["default", "sound_speed_factor=0"]'), "sound_speed_factor=0.0",
            "out of range")


def test_a_row_with_a_value_that_changes_nothing_is_refused():
    # dt is a parameter of the fixed time step; delta of delta-SPH; cs of Smagorinsky
    refused(card('["default", "dt=1e-5"]'), "row 'dt=1e-5' contradicts itself",
            "dt=1e-05 has no effect", "timestep=fixed", "timestep='adaptive'")
    refused(card('["default", "density_diffusion=none+delta=0.2"]'), "delta=0.2 has no effect")
    refused(card('["default", "turbulence=none"]', settings='"turbulence=none" = { cs = 0.2 }'),
            "cs=0.2 has no effect", "turbulence=smagorinsky")


def test_a_row_that_fails_only_in_some_cases_keeps_its_na_cells():
    """A gate on a wet bed (or in the hydrostatic tank, whose end wall it reaches) is no
    contradiction of the row itself: those cells are n/a with the solver's reason."""
    sc = parse(card('["default", "gate=constant-speed"]', targets=FRONT + REST + WET))
    assert sc.cells[("gate=constant-speed", "front")].na_reason is None
    assert "end wall" in sc.cells[("gate=constant-speed", "rest")].na_reason
    assert "dry bed" in sc.cells[("gate=constant-speed", "stoker")].na_reason
    # a polynomial gate with coefficients runs too
    sc = parse(card('["default", "gate=polynomial"]',
                    settings='"gate=polynomial" = { gate_coefficients = [1.0] }'))
    assert sc.cells[("gate=polynomial", "front")].runs[0].cfg.gate_coefficients == (1.0,)


# ----------------------------------------------------------------------------- runnable
def test_a_target_no_row_can_run_is_refused():
    refused(card('["gate=constant-speed"]', targets=FRONT + REST,
                 head='[check]\nvariant = "gate=constant-speed"'),
            "target 'rest': no row can run it", "end wall")


def test_a_check_row_with_no_runnable_cell_is_refused():
    refused(card('["default", "gate=constant-speed"]', targets=REST,
                 head='[check]\nvariant = "gate=constant-speed"'),
            "check: row 'gate=constant-speed' has no runnable cell",
            "--check would pass with nothing run")


def test_check_row_fails_when_nothing_was_scored():
    sc = parse(card('["default", "cs=0"]'))
    cells = [S.CellResult("default", "front", [], verdict=S.MISSING),
             S.CellResult("default", "rest", [], verdict=S.NA, reason="no"),
             S.CellResult("cs=0", "front", [], value=0.01, verdict=S.WITHIN)]
    sc_check = S.Scorecard(sc.name, "", None, sc.variants, sc.targets, None, 2.0,
                           {"variant": "default", "fail_on": []}, sc.cells)
    passed, bad = S.check_row(sc_check, cells)
    assert not passed and "no cell of row 'default' was scored" in bad[-1]
    cells[0] = S.CellResult("default", "front", [], value=0.01, verdict=S.NEAR)
    assert S.check_row(sc_check, cells) == (True, [])


# ----------------------------------------------------------------------------- finite numbers
@pytest.mark.parametrize("line, words", [
    ("threshold = inf", ["threshold=inf", "not a finite number"]),
    ("threshold = nan", ["threshold=nan", "not a finite number"]),
    ("threshold = 0.0", ["threshold=0.0", "out of range"]),
    ("threshold = -0.1", ["threshold=-0.1", "out of range"]),
    ("threshold = true", ["threshold=True", "not a number"]),
    ("relative_to = inf\nthreshold = 0.1", ["relative_to=inf", "not a finite number"]),
    ("relative_to = nan\nthreshold = 0.1", ["relative_to=nan", "not a finite number"]),
    ("relative_to = 0\nthreshold = 0.1", ["relative_to=0", "non-zero"]),
    ("relative_to = 1e300\nthreshold = 0.1", ["relative_to=1e+300", "out of range"]),
    ("relative_to = 'summary.nope'\nthreshold = 0.1", ["relative_to='summary.nope'"]),
])
def test_thresholds_and_references_must_be_finite(line, words):
    target = FRONT.replace("threshold = 0.04", line)
    refused(card(targets=target), *words)


@pytest.mark.parametrize("head, target, words", [
    ("near_factor = inf", FRONT, ["near_factor=inf"]),
    ("near_factor = 0.5", FRONT, ["near_factor=0.5", "out of range"]),
    ("budget_cpu_s = nan", FRONT, ["budget_cpu_s=nan"]),
    ("", FRONT.replace("[0.02, 0.0125]", "[inf, 0.0125]"), ["resolutions=inf"]),
    ("", FRONT.replace("t_end = 0.1", "t_end = nan"), ["t_end=nan"]),
    ("", FRONT.replace("t_end = 0.1\n", ""), ["no t_end"]),
])
def test_every_number_of_the_file_is_bounded(head, target, words):
    refused(card(targets=target, head=head), *words)


# ----------------------------------------------------------------------------- run count
def test_the_run_count_is_bounded_as_in_sweep(monkeypatch):
    text = card('["default", "cs=0", "kernel=gaussian"]')  # 3 rows x 4 resolutions
    refused(text, "declares 12 runs", "3 rows x 4 target resolutions", "limit of 11",
            "--max-runs", max_runs=11)
    assert len(parse(text, max_runs=12).experiment.runs) == 12
    monkeypatch.setenv("SPHVAL_MAX_RUNS", "5")
    refused(text, "limit of 5")
    assert parse(text, max_runs=12)  # the flag overrides the environment
    monkeypatch.setenv("SPHVAL_MAX_RUNS", "lots")
    refused(text, "SPHVAL_MAX_RUNS='lots'")


def test_the_shipped_cards_pass_every_check():
    for name in S.available_scorecards():
        sc = S.load_scorecard(name)
        assert sc.variants and sc.targets
        for v in sc.variants:
            assert not v.keys() & set(S.TARGET_FIXES)


# ----------------------------------------------------------------------------- --against
@pytest.fixture
def tiny(tmp_path):
    """A card, and its CSV from an empty cache (every cell 'missing')."""
    sc = parse(card('["default", "cs=0"]', targets=FRONT + REST))
    cells, _ = S.evaluate(sc, tmp_path / "empty")
    csv_path = tmp_path / "scorecard.csv"
    csv_path.write_text(S.csv_text(sc, cells))
    assert not (tmp_path / "empty").exists()
    return sc, csv_path


def test_against_accepts_the_same_cards_csv_and_a_results_folder(tiny, tmp_path):
    sc, csv_path = tiny
    path, cells = S.load_against(csv_path, sc)
    assert path == csv_path and set(cells) == {(v.name, t.name) for v in sc.variants
                                               for t in sc.targets}
    results = tmp_path / "res"
    (results / "scorecards").mkdir(parents=True)
    (results / "scorecards" / f"{sc.name}.csv").write_text(csv_path.read_text())
    assert S.load_against(results, sc)[1] == cells
    # other rows are fine (a row added or removed between two versions)
    other_rows = parse(card('["default", "kernel=gaussian"]', targets=FRONT + REST))
    assert S.load_against(csv_path, other_rows)[1] == cells


def _rewrite(path: Path, old: str, new: str) -> Path:
    path.write_text(path.read_text().replace(old, new))
    return path


@pytest.mark.parametrize("damage, words", [
    (lambda p: p.write_text("root:x:0:0:root:/root:/bin/bash\n"), ["not a scorecard's CSV"]),
    (lambda p: p.write_text(""), ["not a scorecard's CSV"]),
    (lambda p: p.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe\x00"), ["cannot read"]),
    (lambda p: p.write_text(",".join(S.CSV_COLUMNS) + "\n"), ["holds no cells"]),
    (lambda p: _rewrite(p, ",missing,", ",great,"), ["verdict 'great'"]),
    (lambda p: _rewrite(p, ",0.04,", ",lots,"), ["threshold='lots'", "line 2"]),
    (lambda p: _rewrite(p, "0.0125", "0.01"), ["target 'front' there was run at dx = 0.01, 0.02"]),
    (lambda p: _rewrite(p, ",0.04,", ",0.05,"), ["target 'front' there has threshold"]),
    (lambda p: _rewrite(p, "summary.front_rms_Z_shifted", "summary.front_rms_Z"),
     ["target 'front' there has metric summary.front_rms_Z"]),
    (lambda p: _rewrite(p, "rest,", "calm,"), ["scores other targets (calm, front)"]),
    (lambda p: p.write_text(p.read_text() + p.read_text().splitlines()[2] + "\n"),
     ["a second cell for row"]),
    (lambda p: p.write_text(p.read_text() + "x,y\n"), ["has 2 fields, not 13"]),
])
def test_against_refuses_what_is_not_this_cards_results(tiny, damage, words):
    sc, csv_path = tiny
    damage(csv_path)
    with pytest.raises(ConfigError) as info:
        S.load_against(csv_path, sc)
    for w in words:
        assert w in str(info.value), (w, str(info.value))
    assert "\n" not in str(info.value)


def test_against_refuses_another_cards_csv(tmp_path):
    quick, walls = S.load_scorecard("quick"), S.load_scorecard("walls")
    cells, _ = S.evaluate(walls, tmp_path / "empty")
    p = tmp_path / "walls.csv"
    p.write_text(S.csv_text(walls, cells))
    with pytest.raises(ConfigError, match="not the same declared targets|other targets"):
        S.load_against(p, quick)


def test_against_refuses_a_huge_file_without_reading_it(tiny, monkeypatch):
    sc, csv_path = tiny
    monkeypatch.setattr(scoring, "MAX_AGAINST_BYTES", 100)
    with pytest.raises(ConfigError, match="larger than any scorecard's CSV"):
        S.load_against(csv_path, sc)


def test_against_refuses_a_folder_without_a_scorecard(tmp_path):
    sc = parse(card())
    with pytest.raises(ConfigError, match="no scorecard 'scorecard-t' there"):
        S.load_against(tmp_path, sc)

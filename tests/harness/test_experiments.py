"""Experiment files: parsing, expansion, validation of bad input, the shipped files."""

from __future__ import annotations

import pytest

from sphval.solver.config import ConfigError
from sphval.harness.experiments import (
    EXPERIMENTS_DIR,
    available_experiments,
    load_experiment,
    parse_experiment,
)


def write(tmp_path, text, name="exp"):
    p = tmp_path / f"{name}.toml"
    p.write_text(text)
    return p


def test_product_and_zip_expansion(tmp_path):
    p = write(tmp_path, """
name = "x"
[base]
case = "dry-bed-1"
t_end = 0.01
[[groups]]
label = "g"
base = { cs = 0.1 }
product = { dx = [0.01, 0.005] }
zip = { kernel = ["wendland-c2", "double-cosine"], h_over_dx = [1.3, 1.5] }
""")
    exp = load_experiment(p)
    assert exp.name == "x"
    assert len(exp.runs) == 4
    combos = [(r.cfg.dx, r.cfg.kernel, r.cfg.h_over_dx) for r in exp.runs]
    assert combos == [(0.01, "wendland-c2", 1.3), (0.01, "double-cosine", 1.5),
                      (0.005, "wendland-c2", 1.3), (0.005, "double-cosine", 1.5)]
    assert all(r.cfg.cs == 0.1 and r.cfg.t_end == 0.01 for r in exp.runs)
    assert exp.runs[0].label == "dry-bed-1 dx=0.01 kernel=wendland-c2 h_over_dx=1.3"
    assert len({r.key for r in exp.runs}) == 4
    assert exp.swept == ["dx", "kernel", "h_over_dx"]


def test_groups_concatenate_and_duplicates_run_once(tmp_path):
    p = write(tmp_path, """
[base]
t_end = 0.01
dx = 0.01
[[groups]]
label = "a"
product = { cs = [0.0, 0.12] }
[[groups]]
label = "b"
product = { kernel = ["wendland-c2", "gaussian"] }
[[groups]]
label = "wet"
base = { case = "wet-bed", dx = 0.0045 }
""")
    exp = load_experiment(p)
    assert exp.name == "exp"  # file stem
    # a: cs 0, 0.12 ; b: wendland (== a's cs=0.12, removed), gaussian ; wet
    assert [r.group for r in exp.runs] == ["a", "a", "b", "wet"]
    assert exp.runs[-1].cfg.case == "wet-bed"
    assert exp.runs[-1].cfg.downstream_depth > 0
    assert "cs=0.12" in exp.runs[1].label and "kernel=wendland-c2" in exp.runs[1].label


def test_top_level_axes_and_case_axis(tmp_path):
    exp = load_experiment(write(tmp_path, """
product = { case = ["dry-bed-1", "hydrostatic-tank"] }
[base]
dx = 0.01
t_end = 0.01
"""))
    assert [r.cfg.case for r in exp.runs] == ["dry-bed-1", "hydrostatic-tank"]
    assert exp.runs[1].label.startswith("hydrostatic-tank")


@pytest.mark.parametrize("text, match", [
    ('bogus = 1\n', "unknown top-level key 'bogus'"),
    ('[base]\nnot_a_field = 1\n', "unknown configuration key 'not_a_field'"),
    ('product = { not_a_field = [1, 2] }\n', "axis over unknown configuration key 'not_a_field'"),
    ('product = { dx = [] }\n', "empty axis"),
    ('zip = { dx = [0.01, 0.005], cs = [0.1] }\n', "equal lengths"),
    ('product = { dx = 0.01 }\n', "must be a list"),
    ('product = { cs = [0.1, 2.0] }\n[base]\ndx = 0.01\n', "cs=2.0 is out of range"),
    ('product = { kernel = ["nope"] }\n[base]\ndx = 0.01\n', "kernel='nope' is not known"),
    ('product = { dx = [0.5] }\n', "too coarse"),
    ('product = { case = ["no-such-case"] }\n', "unknown case"),
    ('[base]\nwall_layers = "three"\n', "not a valid int"),
    ('[[groups]]\nlabel = "g"\nproducts = { dx = [0.01] }\n', "unknown group key 'products'"),
    ('product = { dx = [0.01] }\n[[groups]]\nlabel = "g"\n', "either"),
    ('product = { dx = [0.01], cs = [0.1] }\nzip = { dx = [0.01] }\n', "both a product and a zip"),
    ('groups = []\n', "non-empty"),
    ('[check]\nnope = 1\n', "unknown key 'nope'"),
    ('[check]\nmax_front_rms_Z_shifted = "x"\n', "not a valid float"),
    ('this is not toml', "invalid TOML"),
])
def test_bad_input_raises_config_error(tmp_path, text, match):
    p = write(tmp_path, text)
    with pytest.raises(ConfigError, match=match) as info:
        load_experiment(p)
    assert "\n" not in str(info.value)


def test_unknown_name_and_missing_path(tmp_path):
    with pytest.raises(ConfigError, match="unknown experiment 'nope'; available"):
        load_experiment("nope")
    with pytest.raises(ConfigError, match="not found"):
        load_experiment(tmp_path / "missing.toml")


def test_parse_experiment_dict():
    exp = parse_experiment({"base": {"dx": 0.01, "t_end": 0.01}}, "inline")
    assert len(exp.runs) == 1 and exp.runs[0].label == "dry-bed-1"


@pytest.mark.parametrize("name", ["default", "resolution", "smagorinsky", "kernels", "paper", "ci"])
def test_shipped_experiments_load(name):
    assert (EXPERIMENTS_DIR / f"{name}.toml").is_file()
    exp = load_experiment(name)
    assert exp.name == name
    assert exp.runs and exp.description
    labels = [r.label for r in exp.runs]
    assert len(set(labels)) == len(labels), "labels must tell the runs apart"


def test_every_shipped_file_is_listed():
    assert set(available_experiments()) >= {"default", "resolution", "smagorinsky", "kernels",
                                             "paper", "ci", "3d", "3d-resolution",
                                             "paper-dry-bed-1"}


def test_shipped_contents():
    ci = load_experiment("ci")
    assert [r.cfg.dx for r in ci.runs] == [0.01, 0.005, 0.0025]
    assert all(r.cfg.t_end == 0.22 for r in ci.runs)
    assert ci.check["max_front_rms_Z_shifted"] > 0
    res = load_experiment("resolution")
    assert [r.cfg.dx for r in res.runs] == [0.01, 0.005, 0.004, 0.0025, 0.002, 0.00125, 0.001,
                                            0.0005]
    assert all(r.cfg.case == "dry-bed-1" and r.cfg.t_end == 0.25 for r in res.runs)
    # the halving sequence a/25 ... a/200 for the observed order at the finest spacings
    assert {0.004, 0.002, 0.001, 0.0005} <= {r.cfg.dx for r in res.runs}
    three_res = load_experiment("3d-resolution")
    # the column to 1.5 s: the paper's backflow onto the column comes after 1 s
    assert {(r.cfg.case, r.cfg.dx, r.cfg.t_end) for r in three_res.runs} == {
        (case, dx, t_end) for case, t_end in (("yeh-petroff-3d", 1.0), ("column-3d", 1.5))
        for dx in (0.04, 0.02, 0.01)}
    paper = load_experiment("paper")
    # the subsets share their runs' keys with the experiments they are part of
    keys = lambda exp: {r.key for r in exp.runs}  # noqa: E731
    paper_db1 = load_experiment("paper-dry-bed-1")
    assert {(r.cfg.case, r.cfg.dx, r.cfg.kernel) for r in paper_db1.runs} == {
        ("dry-bed-1", 0.001, "double-cosine"), ("dry-bed-1", 0.001, "wendland-c2")}
    assert keys(paper_db1) <= keys(paper)
    assert keys(paper_db1) & keys(res)  # the default run is resolution's a/100
    assert {r.key for r in three_res.runs if r.cfg.case == "column-3d" and r.cfg.dx == 0.01} \
        <= keys(paper)
    # the paper's spacings; the 2D centre-line section of the 3D case at the 3D spacing
    assert all(r.cfg.dx == (0.01 if r.cfg.dim == 3 or r.cfg.case == "column-3d-section"
                            else 0.001) for r in paper.runs)
    assert {r.cfg.case for r in paper.runs} == {"dry-bed-1", "dry-bed-2", "wet-bed", "hydrostatic-tank",
                                                "column-3d", "column-3d-section"}
    # Fig. 6: the wet bed in the paper's scheme with both of its kernels
    assert {r.cfg.kernel for r in paper.runs if r.cfg.case == "wet-bed"
            and r.cfg.density_diffusion == "none"} == {"double-cosine", "gaussian"}
    assert paper.report == "paper"
    three = load_experiment("3d")
    assert {r.cfg.case for r in three.runs} == {"column-3d", "yeh-petroff-3d"}
    assert any(r.cfg.kernel == "double-cosine" and r.cfg.density_diffusion == "none"
               for r in paper.runs)
    smag = load_experiment("smagorinsky")
    assert sorted({r.cfg.cs for r in smag.runs}) == [0.0, 0.06, 0.10, 0.12, 0.18, 0.24]
    kern = load_experiment("kernels")
    assert {r.cfg.kernel for r in kern.runs} == {"double-cosine", "gaussian", "wendland-c2"}

"""The configuration as plain data: every range lives in the field metadata and drives the
validation; config.py imports no physics."""

import ast
from pathlib import Path

import pytest

from sphval.solver.config import FIELDS, SimConfig, field_units
from sphval.solver.errors import ConfigError
from sphval.solver.setup import resolve

CONFIG = Path(__file__).resolve().parents[2] / "sphval" / "solver" / "config.py"
RANGED = [name for name, f in FIELDS.items() if "lo" in f.metadata and not f.metadata.get("only_dim")]


def test_config_imports_only_the_error_type():
    tree = ast.parse(CONFIG.read_text(encoding="utf-8"))
    local = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.level]
    assert local == ["errors"]


def _outside(meta, default):
    """Values just outside the field's range (both ends where there are two)."""
    lo, hi = meta["lo"], meta.get("hi")
    step = 1 if isinstance(default, int) else max(abs(lo), abs(hi or 0), 1.0) * 1e-6
    out = [lo if meta.get("lo_open") else lo - step]
    if hi is not None:
        out.append(hi if meta.get("hi_open") else hi + step)
    return out


@pytest.mark.parametrize("name", RANGED)
def test_every_ranged_field_rejects_values_outside_its_metadata_range(name):
    meta, default = FIELDS[name].metadata, FIELDS[name].default
    for bad in _outside(meta, default):
        value = (bad,) if isinstance(default, tuple) else bad
        extra = {"gate": "polynomial"} if name == "gate_coefficients" else {}
        with pytest.raises(ConfigError) as err:
            resolve("dry-bed-1", {"dx": 0.02, name: value, **extra})
        assert str(err.value).startswith(f"{name}=") and "out of range" in str(err.value)


# the closed ends of the ranges that the geometry and the run length do not narrow further
LIMITED = {"dx", "t_end", "column_width", "column_height", "tank_length", "downstream_depth",
           # the obstacle is 3D only and must lie in the tank (sphval.solver.checks)
           "obstacle_x0", "obstacle_x1", "obstacle_y0", "obstacle_y1", "obstacle_height",
           # the velocity probe must lie in the tank (config.check_consistency)
           "probe_x", "probe_y", "probe_z"}
CLOSED_ENDS = [(name, end) for name in RANGED if name not in LIMITED
               and not isinstance(FIELDS[name].default, tuple)
               for end, is_open in ((FIELDS[name].metadata["lo"], FIELDS[name].metadata.get("lo_open")),
                                    (FIELDS[name].metadata.get("hi"), FIELDS[name].metadata.get("hi_open")))
               if end is not None and not is_open and abs(end) <= 1e3]


@pytest.mark.parametrize(("name", "end"), CLOSED_ENDS)
def test_the_closed_range_ends_are_accepted(name, end):
    over = {"dx": 0.02, name: end}
    if name == "h_over_dx":  # at h = 0.5 dx the support holds ~3 lattice sites: the default
        over["front_min_neighbours"] = 3  # 4 is refused by its derived limit (solver.limits)
    resolve("dry-bed-1", over)  # raises ConfigError if refused


def test_a_three_dimensional_range_applies_in_three_dimensions_only():
    assert FIELDS["tank_width"].metadata["only_dim"] == 3
    assert resolve("dry-bed-1", {"dx": 0.02, "tank_width": 0.0}).tank_width == 0.0
    with pytest.raises(ConfigError, match=r"tank_width=0.0 is out of range; allowed \(0.0, 100.0\]"):
        resolve("hydrostatic-tank-3d", {"dx": 0.05, "tank_width": 0.0})


def test_units_are_si_names_and_lengths_are_metres():
    units = field_units()
    assert set(units) == {f.name for f in SimConfig.__dataclass_fields__.values()}
    for name in ("dx", "column_width", "tank_length", "probe_x"):
        assert units[name] == "m"
    assert units["t_end"] == "s" and units["rho0"] == "kg/m^3" and units["cs"] == ""

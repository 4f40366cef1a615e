"""Declarative experiments: a TOML file that expands into fully resolved runs.

Format (every key optional except that the file must produce at least one run)::

    name = "default"                 # defaults to the file's stem
    description = "..."
    [base]                           # SimConfig fields applied to every run
    case = "dry-bed-1"
    t_end = 0.25
    [[groups]]                       # runs of all groups are concatenated
    label = "resolution"
    base = { cs = 0.12 }             # the group's own overrides (on top of [base])
    product = { dx = [0.01, 0.005] } # cartesian product of the axes
    zip = { kernel = ["a", "b"], h_over_dx = [1.3, 1.5] }  # zipped, crossed with product
    # `scheme` ("default", "paper"; sphval.solver.setup.SCHEMES) may appear wherever a
    # field may: a named set of settings applied before the run's other values
    [check]                          # thresholds read by `sphval check` (free-form table)

Without ``[[groups]]`` the file may have top-level ``product`` / ``zip`` tables (one
implicit group). Everything is validated before anything runs: an unknown key, an axis
over a field that does not exist, an empty axis, zip axes of unequal length, and every
value the solver rejects raise :class:`~sphval.solver.config.ConfigError` with a one-line message.
Identical runs (same cache key) produced by two groups are run once.
"""

from __future__ import annotations

import itertools
import math
import sys
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

try:
    from importlib.resources.abc import Traversable
except ImportError:  # Python 3.10
    from importlib.abc import Traversable

from ..io.atomic import is_slug
from .layouts import DEFAULT_LAYOUT, LAYOUTS
from ..solver.config import FIELDS, ConfigError, SimConfig
from ..solver.setup import SCHEMES, resolve
from .cache import run_key

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: The shipped experiments: package data ``sphval/experiments/*.toml`` (see pyproject.toml),
#: read through importlib.resources so that an installed wheel finds them from any folder.
EXPERIMENTS_DIR: Traversable = resources.files("sphval").joinpath("experiments")

TOP_LEVEL_KEYS = ("name", "description", "report", "base", "groups", "product", "zip",
                  "check")
GROUP_KEYS = ("label", "description", "base", "product", "zip")
# [check] keys read by sphval.harness.check (value types)
CHECK_KEYS = {"max_escaped": int, "t_max_T": float, "n_grid": int,
              "max_front_rms_Z_shifted": float, "require_decreasing": bool}
# allowed ranges of the numeric [check] values (closed), checked when the file is loaded
CHECK_RANGES = {"max_escaped": (0, 10**9), "t_max_T": (1e-6, 1e3), "n_grid": (2, 10**6),
                "max_front_rms_Z_shifted": (1e-9, 1e3)}


@dataclass(frozen=True)
class RunSpec:
    """One run of an experiment."""

    cfg: SimConfig
    key: str  # cache key (sphval.harness.cache.run_key)
    label: str  # human-readable: the case and the swept parameters
    group: str  # the group's label ("" for the implicit group)
    params: dict = field(default_factory=dict)  # swept parameter -> value (config values)


@dataclass(frozen=True)
class Experiment:
    name: str
    description: str
    path: Traversable | None  # the TOML file (a Path on disk), None for an inline experiment
    runs: tuple  # of RunSpec, in file order, duplicates removed
    check: dict = field(default_factory=dict)
    # (group, number of its runs, earlier group) for a group every run of which repeats an
    # earlier group's: it has no runs of its own and its runs are listed under the earlier one
    repeated: tuple = ()
    report: str = DEFAULT_LAYOUT  # the report layout (sphval.report.layouts.LAYOUTS)

    @property
    def swept(self) -> list[str]:
        """Every parameter swept by some run, in first-seen order."""
        out: list[str] = []
        for r in self.runs:
            for k in r.params:
                if k not in out:
                    out.append(k)
        return out


# ----------------------------------------------------------------------------- helpers
def _fmt_value(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, (tuple, list)):
        return ",".join(_fmt_value(x) for x in v)
    return str(v)


# Refuse an experiment that declares more runs than this unless the limit is raised
# (``--max-runs`` / ``SPHVAL_MAX_RUNS``): the runs are counted from the axes' lengths before
# any is built, so a product of 10^6 is refused at once. The shipped experiments declare
# at most a few dozen.
DEFAULT_MAX_RUNS = 1000


def run_limit(value: int | None = None) -> int:
    """``value`` if given, else ``SPHVAL_MAX_RUNS``, else :data:`DEFAULT_MAX_RUNS`; either
    checked against the row ``max_runs`` of the bounds table (:mod:`sphval.solver.bounds`)."""
    import os

    from ..solver.bounds import check

    if value is not None:
        return int(check("max_runs", value))
    text = os.environ.get("SPHVAL_MAX_RUNS", "").strip()
    if not text:
        return DEFAULT_MAX_RUNS
    return int(check("max_runs", text, "SPHVAL_MAX_RUNS"))


def _check_table(where: str, value: Any) -> dict:
    if not isinstance(value, dict):
        raise ConfigError(f"{where}: expected a table, got {type(value).__name__}")
    return value


# keys an experiment may set besides the configuration fields
SCHEME_KEY = "scheme"


def _check_fields(where: str, table: dict) -> None:
    for key in table:
        if key not in FIELDS and key != SCHEME_KEY:
            raise ConfigError(f"{where}: unknown configuration key {key!r}; run `sphval list` "
                              "for the allowed keys")


def _axes(where: str, group: dict) -> tuple[dict, dict]:
    product = _check_table(f"{where}.product", group.get("product", {}))
    zipped = _check_table(f"{where}.zip", group.get("zip", {}))
    for kind, axes in (("product", product), ("zip", zipped)):
        for key, values in axes.items():
            if key not in FIELDS and key != SCHEME_KEY:
                raise ConfigError(f"{where}.{kind}: axis over unknown configuration key {key!r}; "
                                  "run `sphval list` for the allowed keys")
            if not isinstance(values, list):
                raise ConfigError(f"{where}.{kind}.{key}: an axis must be a list of values, "
                                  f"got {values!r}")
            if not values:
                raise ConfigError(f"{where}.{kind}.{key}: empty axis")
    both = set(product) & set(zipped)
    if both:
        raise ConfigError(f"{where}: {sorted(both)[0]!r} is both a product and a zip axis")
    lengths = {key: len(v) for key, v in zipped.items()}
    if len(set(lengths.values())) > 1:
        desc = ", ".join(f"{k} has {n}" for k, n in lengths.items())
        raise ConfigError(f"{where}.zip: zip axes must have equal lengths ({desc})")
    return product, zipped


def _expand(product: dict, zipped: dict) -> list[dict]:
    """The list of axis assignments: product axes crossed with the zipped rows."""
    p_keys = list(product)
    p_rows = [dict(zip(p_keys, combo)) for combo in itertools.product(*product.values())]
    if zipped:
        z_keys = list(zipped)
        z_rows = [dict(zip(z_keys, row)) for row in zip(*zipped.values())]
    else:
        z_rows = [{}]
    return [{**p, **z} for p in p_rows for z in z_rows]


# ----------------------------------------------------------------------------- parsing
def parse_experiment(data: dict, name: str, path: Path | None = None,
                     max_runs: int | None = None) -> Experiment:
    """Validate a parsed TOML document and expand it into resolved runs; refuse one that
    declares more than ``max_runs`` runs (:func:`run_limit`), counted before any is built."""

    where = name
    data = _check_table(where, data)
    for key in data:
        if key not in TOP_LEVEL_KEYS:
            raise ConfigError(f"{where}: unknown top-level key {key!r}; allowed: "
                              + ", ".join(TOP_LEVEL_KEYS))
    exp_name = data.get("name", name)
    if not isinstance(exp_name, str) or not exp_name.strip():
        raise ConfigError(f"{where}: 'name' must be a non-empty string")
    if not is_slug(exp_name):  # it names files: results/experiments/NAME.json, reports/NAME/
        raise ConfigError(f"{where}: name {exp_name!r} is not a valid experiment name: use "
                          "1-64 letters, digits, '-', '_' or '.', starting with a letter or "
                          "digit (no '/', '..' or spaces)" + ("" if "name" in data else
                                                              "; set name = \"...\" in the file"))
    description = data.get("description", "")
    layout = data.get("report", DEFAULT_LAYOUT)
    if layout not in LAYOUTS:
        raise ConfigError(f"{where}: report = {layout!r} is not a report layout; known: "
                          + ", ".join(LAYOUTS))
    if not isinstance(description, str):
        raise ConfigError(f"{where}: 'description' must be a string")
    base = _check_table(f"{where}.base", data.get("base", {}))
    _check_fields(f"{where}.base", base)
    check = _check_table(f"{where}.check", data.get("check", {}))
    for key, value in check.items():
        if key not in CHECK_KEYS:
            raise ConfigError(f"{where}.check: unknown key {key!r}; allowed: " + ", ".join(CHECK_KEYS))
        want = CHECK_KEYS[key]
        ok = isinstance(value, bool) if want is bool else (
            isinstance(value, (int, float)) and not isinstance(value, bool)
            and (want is float or float(value).is_integer()))
        if not ok:
            raise ConfigError(f"{where}.check.{key}={value!r} is not a valid {want.__name__}")
        if key in CHECK_RANGES:
            lo, hi = CHECK_RANGES[key]
            if not (math.isfinite(value) and lo <= value <= hi):
                raise ConfigError(f"{where}.check.{key}={value!r} is out of range; allowed "
                                  f"[{lo:g}, {hi:g}]")

    if "groups" in data:
        if "product" in data or "zip" in data:
            raise ConfigError(f"{where}: use either [[groups]] or top-level product/zip, not both")
        groups = data["groups"]
        if not isinstance(groups, list) or not groups:
            raise ConfigError(f"{where}.groups: expected a non-empty array of tables")
    else:
        groups = [{"product": data.get("product", {}), "zip": data.get("zip", {})}]

    # expand every group into (group label, overrides, swept keys)
    raw: list[tuple[str, dict, list]] = []
    limit, declared = run_limit(max_runs), 0
    for i, group in enumerate(groups):
        gwhere = f"{where}.groups[{i}]" if "groups" in data else where
        group = _check_table(gwhere, group)
        for key in group:
            if key not in GROUP_KEYS:
                raise ConfigError(f"{gwhere}: unknown group key {key!r}; allowed: "
                                  + ", ".join(GROUP_KEYS))
        glabel = group.get("label", "" if "groups" not in data else f"group{i + 1}")
        if not isinstance(glabel, str):
            raise ConfigError(f"{gwhere}: 'label' must be a string")
        gwhere = f"{where}[{glabel}]" if glabel else where
        gbase = _check_table(f"{gwhere}.base", group.get("base", {}))
        _check_fields(f"{gwhere}.base", gbase)
        product, zipped = _axes(gwhere, group)
        axis_keys = list(product) + list(zipped)
        declared += math.prod(len(v) for v in product.values()) * (
            len(next(iter(zipped.values()))) if zipped else 1)
        if declared > limit:
            raise ConfigError(f"{where}: declares {'at least ' if i + 1 < len(groups) else ''}"
                              f"{declared:,} runs, above the limit of {limit:,}; raise it with "
                              "--max-runs (or SPHVAL_MAX_RUNS)")
        for assignment in _expand(product, zipped):
            raw.append((glabel, {**base, **gbase, **assignment}, axis_keys, gwhere))

    # resolve every run (ConfigError from the solver's validation names the run)
    resolved = []
    for glabel, values, axis_keys, gwhere in raw:
        values = dict(values)
        if not values:  # no silent full default preset: a file must say what it runs
            raise ConfigError(f"{gwhere}: sets no configuration value, so it would run the "
                              "whole default preset; give [base] (e.g. case = \"dry-bed-1\", "
                              "dx, t_end) or axes")
        case = values.pop("case", FIELDS["case"].default)
        if not isinstance(case, str):
            raise ConfigError(f"{gwhere}: case={case!r} is not a case name")
        try:
            cfg = resolve(str(case), values)  # resolve applies values["scheme"], if any
        except ConfigError as exc:
            shown = " ".join(f"{k}={_fmt_value(values.get(k, case if k == 'case' else None))}"
                             for k in axis_keys)
            raise ConfigError(f"{gwhere}: run {case} {shown}".rstrip() + f": {exc}") from None
        resolved.append((glabel, cfg, axis_keys))
    if not resolved:
        raise ConfigError(f"{where}: the experiment has no runs")

    # parameters in the label: the axes of the run's group plus every field that differs
    # between runs of the experiment (e.g. a group's own base override)
    # a scheme stands for its settings (and dt): those are the run's parameters
    scheme_keys = [k for preset in SCHEMES.values() for k in preset] + ["dt"]

    def fields_of(keys):
        out = []
        for k in keys:
            for f in (scheme_keys if k == SCHEME_KEY else [k]):
                if f not in out:
                    out.append(f)
        return out

    # keys that stand in for a scheme axis only (shown only where they vary)
    explicit = {k for _, values, keys, _ in raw for k in list(values) + list(keys)}
    via_scheme = {k for k in scheme_keys if k not in explicit}
    resolved = [(glabel, cfg, fields_of(axis_keys)) for glabel, cfg, axis_keys in resolved]
    dicts = [cfg.to_dict() for _, cfg, _ in resolved]
    candidates: list[str] = []
    for _, _, axis_keys in resolved:
        for k in axis_keys:
            if k not in candidates:
                candidates.append(k)
    for glabel, values, axis_keys, _ in raw:
        for k in fields_of(values):
            if k not in candidates:
                candidates.append(k)
    varying = [k for k in candidates
               if k != "case" and len({repr(d[k]) for d in dicts}) > 1]

    runs: list[RunSpec] = []
    seen: dict[str, str] = {}  # key -> the group that listed it first
    repeated: dict[tuple[str, str], int] = {}
    for (glabel, cfg, axis_keys), d in zip(resolved, dicts):
        keys = [k for k in candidates if k != "case" and (k in axis_keys or k in varying)
                and (k not in via_scheme or k in varying)]
        params = {k: d[k] for k in keys}
        if "case" in axis_keys:
            params = {"case": cfg.case, **params}
        label = " ".join([cfg.case] + [f"{k}={_fmt_value(v)}" for k, v in params.items()
                                       if k != "case"])
        key = run_key(cfg)
        if key in seen:
            if seen[key] != glabel:
                repeated[(glabel, seen[key])] = repeated.get((glabel, seen[key]), 0) + 1
            continue
        seen[key] = glabel
        runs.append(RunSpec(cfg=cfg, key=key, label=label, group=glabel, params=params))
    # a group that shares some runs with an earlier one still shows; one whose every run
    # repeats earlier groups would vanish from the index and the report: that is said
    own = {r.group for r in runs}
    return Experiment(name=exp_name, description=description.strip(), path=path,
                      runs=tuple(runs), check=dict(check), report=layout,
                      repeated=tuple((g, n, first) for (g, first), n in repeated.items()
                                     if g not in own))


def available_experiments() -> list[str]:
    """Names of the shipped experiments (``sphval/experiments/NAME.toml``)."""
    if not EXPERIMENTS_DIR.is_dir():
        return []
    return sorted(p.name[:-len(".toml")] for p in EXPERIMENTS_DIR.iterdir()
                  if p.name.endswith(".toml") and p.is_file())


def find_experiment(name_or_path) -> Traversable:
    """A shipped experiment ``NAME`` (``sphval/experiments/NAME.toml``), or a path to a TOML
    file."""
    text = str(name_or_path)
    p = Path(text)
    if p.suffix == ".toml" or "/" in text or p.is_file():
        if not p.is_file():
            raise ConfigError(f"experiment file not found: {p}")
        return p
    candidate = EXPERIMENTS_DIR.joinpath(f"{text}.toml")
    if not candidate.is_file():
        names = ", ".join(available_experiments()) or "none"
        raise ConfigError(f"unknown experiment {text!r}; available: {names} (or give a .toml path)")
    return candidate


def load_experiment(name_or_path, max_runs: int | None = None) -> Experiment:
    """Load, validate and expand an experiment; raises ConfigError for any bad input
    (``max_runs``: :func:`parse_experiment`)."""
    path = find_experiment(name_or_path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML ({exc})") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML (not UTF-8 text: byte {exc.start})") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror})") from None
    return parse_experiment(data, Path(path.name).stem, path, max_runs)

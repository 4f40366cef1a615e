"""A scorecard file read and validated: its rows (variants), columns (targets) and
``[check]``, expanded into the runs of every cell.

Everything here runs before any simulation and takes well under a second for the shipped
cards (it resolves each cell's configurations, never runs one). A bad declaration is a
:class:`~sphval.solver.config.ConfigError`, one line naming the row, the target or the key;
the checks that tie rows to targets (what a target fixes, rows that contradict themselves,
a ``[check]`` that could run nothing, the run count) are in :mod:`.checks`.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from ...io.atomic import is_slug
from ...solver.bounds import check as check_number
from ...solver.cases import CASES
from ...solver.config import FIELDS, ConfigError, coerce
from ...solver.models import REGISTRIES
from ...solver.setup import resolve
from ..cache import run_key
from ..experiments import Experiment, RunSpec
from . import checks
from .metrics import metric_family

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: The shipped scorecards: package data ``sphval/scorecards/*.toml``.
SCORECARDS_DIR = resources.files("sphval").joinpath("scorecards")

TOP_KEYS = ("name", "description", "budget_cpu_s", "near_factor", "variants", "targets", "check")
VARIANT_KEYS = ("generate", "rows", "extra", "exclude", "settings")
TARGET_KEYS = ("name", "title", "case", "metric", "relative_to", "resolutions", "t_end", "set",
               "threshold", "source", "better")
CHECK_KEYS = ("variant", "fail_on")
SOUND_SPEED_FACTOR = "sound_speed_factor"  # a row key that is not a field: c = F x the case's c

WITHIN, NEAR, OUTSIDE, FAILED_V, MISSING, NA = "within", "near", "outside", "failed", "missing", "n/a"
VERDICTS = (WITHIN, NEAR, OUTSIDE, FAILED_V, MISSING, NA)


@dataclass(frozen=True)
class Variant:
    """One row: a named change of the default scheme."""

    name: str
    values: dict  # configuration values (and 'scheme'); sound_speed_factor kept apart
    factor: float | None = None  # sound speed = factor x the case's sound speed
    origin: str = "registry"  # 'scheme', 'registry' or 'declared'

    def overrides(self, case: str) -> dict:
        out = dict(self.values)
        if self.factor is not None:  # F x the sound speed the default resolves for the case
            base = resolve(case).sound_speed
            out["sound_speed_model"] = "fixed"
            out["sound_speed"] = self.factor * float(base)
        return out

    def keys(self) -> set:
        """The configuration keys the row sets (sound_speed and sound_speed_model for a
        sound_speed_factor row)."""
        return (set(self.values) - {"scheme"}) | ({"sound_speed", "sound_speed_model"}
                                                  if self.factor is not None else set())


@dataclass(frozen=True)
class Target:
    """One column: a metric of a case against an experiment, with its threshold."""

    name: str
    title: str
    case: str
    metric: str
    relative_to: Any  # key path, number or None
    resolutions: tuple  # dx [m], coarse to fine
    t_end: float
    values: dict  # other configuration values of the target's runs
    threshold: float
    source: str
    better: str = "lower"


@dataclass(frozen=True)
class CellRuns:
    """The runs of one cell, coarse to fine (None where the variant does not apply)."""

    variant: str
    target: str
    runs: tuple  # of RunSpec
    na_reason: str | None = None


@dataclass(frozen=True)
class Scorecard:
    name: str  # also the experiment name in the cache and the report folder
    description: str
    path: Any
    variants: tuple
    targets: tuple
    budget_cpu_s: float | None
    near_factor: float
    check: dict
    cells: dict  # (variant, target) -> CellRuns

    @property
    def experiment(self) -> Experiment:
        """Every run of the matrix as one experiment (duplicates once)."""
        runs, seen = [], set()
        for cell in self.cells.values():
            for r in cell.runs:
                if r.key not in seen:
                    seen.add(r.key)
                    runs.append(r)
        return Experiment(name=self.name, description=self.description, path=self.path,
                          runs=tuple(runs))

    def row_keys(self, variant: str) -> list[str]:
        out = []
        for t in self.targets:
            for r in self.cells[(variant, t.name)].runs:
                if r.key not in out:
                    out.append(r.key)
        return out


# ----------------------------------------------------------------------------- rows
def registry_variants() -> list[str]:
    """'paper', 'default' and FIELD=ENTRY for every registry entry that is not the default."""
    out = ["paper", "default"]
    for selector, (_, registry) in REGISTRIES.items():
        for entry in registry:
            if entry != FIELDS[selector].default:
                out.append(f"{selector}={entry}")
    return out


def _setting(name: str, key: str, value: Any) -> Any:
    """A row's setting ``key = value`` coerced to its field's type, a model name checked
    against its registry: ConfigError naming the row otherwise."""
    if key not in FIELDS:
        raise ConfigError(f"row {name!r}: unknown configuration key {key!r} in its settings")
    try:
        value = coerce(key, value)
    except ConfigError as exc:
        raise ConfigError(f"row {name!r}: {exc}") from None
    if key in REGISTRIES and value not in REGISTRIES[key][1]:
        raise ConfigError(f"row {name!r}: {key} has no entry {value!r}; allowed: "
                          + ", ".join(REGISTRIES[key][1]))
    return value


def parse_variant(name: Any, settings: dict | None = None, origin: str = "declared") -> Variant:
    """A row from its name: 'default', 'paper' or 'KEY=VALUE' (a configuration field, a
    registry entry for a selector field, or sound_speed_factor=F), or several KEY=VALUE
    joined by '+' (a combination of changes); ``settings``: the other values it needs.

    Refused (ConfigError naming the row): an unknown name, key, value or model; settings on
    'default' or 'paper' (the names promise the default and the paper's scheme: declare
    'paper+KEY=VALUE' instead); a setting of a key the row's name sets (the two cannot both
    hold)."""
    if not isinstance(name, str) or not name.strip():
        raise ConfigError(f"unknown variant {name!r}: expected 'default', 'paper' or KEY=VALUE")
    extra = {k: _setting(name, k, v) for k, v in (settings or {}).items()}
    if name in ("default", "paper") and extra:
        what = "the default scheme" if name == "default" else "the paper's scheme as written"
        raise ConfigError(f"row {name!r} is {what} and takes no settings (it was given "
                          f"{', '.join(sorted(extra))}); declare a row "
                          f"'{name + '+' if name == 'paper' else ''}KEY=VALUE' for a change")
    if name == "default":
        return Variant(name, {}, None, "scheme")
    if name == "paper":
        return Variant(name, {"scheme": "paper"}, None, "scheme")
    if "+" in name:  # several changes at once: KEY=VALUE+KEY=VALUE...
        merged: dict = {}
        for part in name.split("+"):
            one = parse_variant(part.strip(), None, origin)
            if one.factor is not None:
                raise ConfigError(f"unknown variant {name!r}: sound_speed_factor cannot be combined")
            for key in one.values:
                if key in merged:
                    raise ConfigError(f"unknown variant {name!r}: {key} is given twice")
            merged.update(one.values)
        checks.check_settings(name, merged, extra)
        return Variant(name, {**merged, **extra}, None, origin)
    if "=" not in name:
        raise ConfigError(f"unknown variant {name!r}: expected 'default', 'paper' or KEY=VALUE")
    key, text = (s.strip() for s in name.split("=", 1))
    if key == SOUND_SPEED_FACTOR:
        try:
            factor = float(check_number(SOUND_SPEED_FACTOR, text))
        except ConfigError as exc:
            raise ConfigError(f"unknown variant {name!r}: {exc}") from None
        checks.check_settings(name, {"sound_speed": factor}, extra)
        return Variant(name, extra, factor, origin)
    if key not in FIELDS:
        raise ConfigError(f"unknown variant {name!r}: {key!r} is not a configuration field")
    if key in REGISTRIES and text not in REGISTRIES[key][1]:
        raise ConfigError(f"unknown variant {name!r}: {key} has no entry {text!r}; allowed: "
                          + ", ".join(REGISTRIES[key][1]))
    try:
        value = coerce(key, text)
    except ConfigError as exc:
        raise ConfigError(f"unknown variant {name!r}: {exc}") from None
    checks.check_settings(name, {key: value}, extra)
    return Variant(name, {key: value, **extra}, None, origin)


def _table(where: str, value: Any) -> dict:
    if not isinstance(value, dict):
        raise ConfigError(f"{where}: expected a table, got {type(value).__name__}")
    return value


def _names(where: str, value: Any) -> list:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ConfigError(f"{where}: expected a list of variant names")
    return value


def _parse_variants(where: str, table: dict) -> list[Variant]:
    for key in table:
        if key not in VARIANT_KEYS:
            raise ConfigError(f"{where}: unknown key {key!r}; allowed: " + ", ".join(VARIANT_KEYS))
    settings = _table(f"{where}.settings", table.get("settings", {}))
    generate = table.get("generate", "rows" not in table)
    if not isinstance(generate, bool):
        raise ConfigError(f"{where}.generate must be true or false")
    if "rows" in table and generate:
        raise ConfigError(f"{where}: give either rows or generate = true, not both")
    names: list[tuple[str, str]] = []
    if generate:
        generated = registry_variants()
        exclude = _names(f"{where}.exclude", table.get("exclude", []))
        for name in exclude:
            if name not in generated:
                raise ConfigError(f"{where}.exclude: unknown variant {name!r}; generated: "
                                  + ", ".join(generated))
        names += [(n, "registry") for n in generated if n not in exclude]
    elif "exclude" in table:
        raise ConfigError(f"{where}.exclude applies to generated rows only (generate = true)")
    names += [(n, "declared") for n in _names(f"{where}.rows", table.get("rows", []))]
    names += [(n, "declared") for n in _names(f"{where}.extra", table.get("extra", []))]
    seen: set[str] = set()
    for name, _ in names:
        if name in seen:
            raise ConfigError(f"{where}: duplicate row {name!r}")
        seen.add(name)
    for name in settings:
        if name not in seen:
            raise ConfigError(f"{where}.settings: unknown variant {name!r} (not a row)")
    out = []
    for name, origin in names:
        extra = _table(f"{where}.settings.{name}", settings.get(name, {}))
        try:
            v = parse_variant(name, extra, origin if name not in ("default", "paper") else "scheme")
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from None
        out.append(v)
    if not out:
        raise ConfigError(f"{where}: the scorecard has no rows")
    return out


# ----------------------------------------------------------------------------- targets
def _parse_target(where: str, t: dict, names: set) -> Target:
    for key in t:
        if key not in TARGET_KEYS:
            raise ConfigError(f"{where}: unknown key {key!r}; allowed: " + ", ".join(TARGET_KEYS))
    name = t.get("name")
    if not isinstance(name, str) or not is_slug(name):
        raise ConfigError(f"{where}: name {name!r} is not a valid target name (letters, digits, "
                          "'-', '_', '.')")
    where = f"{where}[{name}]"
    if name in names:
        raise ConfigError(f"{where}: duplicate target {name!r}")
    case = t.get("case")
    if case not in CASES:
        raise ConfigError(f"{where}: unknown case {case!r}; allowed: {', '.join(CASES)}")
    metric = t.get("metric")
    if not isinstance(metric, str) or metric_family(metric) is None:
        raise ConfigError(f"{where}: unknown metric {metric!r}; a key path into metrics.json such "
                          "as summary.front_rms_Z (see sphval.harness.scorecard.METRIC_FAMILIES)")
    rel = t.get("relative_to")
    if rel is not None and not (isinstance(rel, str) and metric_family(rel) is not None):
        if isinstance(rel, str) or isinstance(rel, bool) or not isinstance(rel, (int, float)) \
                or rel == 0:
            raise ConfigError(f"{where}: relative_to={rel!r} is neither a metric key path nor a "
                              "non-zero number")
        rel = check_number("relative_to", rel, f"{where}.relative_to")  # finite, bounded
    res = t.get("resolutions")
    if not isinstance(res, list) or len(res) not in (2, 3):
        raise ConfigError(f"{where}: resolutions must list two or three dx values, coarse to fine")
    res = [float(check_number("dx", v, f"{where}.resolutions")) for v in res]
    if any(b >= a for a, b in zip(res, res[1:])):
        raise ConfigError(f"{where}: resolutions {res} must go from coarse to fine (decreasing dx)")
    if "t_end" not in t:
        raise ConfigError(f"{where}: no t_end")
    t_end = float(check_number("t_end", t["t_end"], f"{where}.t_end"))
    values = _table(f"{where}.set", t.get("set", {}))
    for key in values:
        if key not in FIELDS or key in checks.TARGET_FIXES:
            raise ConfigError(f"{where}.set: {key!r} is not a configuration key a target may set")
    if "threshold" not in t:
        raise ConfigError(f"{where}: no threshold")
    threshold = float(check_number("threshold", t["threshold"], f"{where}.threshold"))
    source = t.get("source")
    if not isinstance(source, str) or not source.strip():
        raise ConfigError(f"{where}: threshold {threshold:g} has no source; say where it comes "
                          "from (the experiment's own spread)")
    better = t.get("better", "lower")
    if better not in ("lower", "higher"):
        raise ConfigError(f"{where}: better={better!r}; allowed: lower, higher")
    title = t.get("title", name)
    if not isinstance(title, str):
        raise ConfigError(f"{where}: title must be a string")
    # does the metric apply to the case (with the target's own settings)?
    try:
        cfg = resolve(case, {**values, "dx": res[0], "t_end": t_end}).to_dict()
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    for path in [metric] + ([rel] if isinstance(rel, str) else []):
        applies, wording = metric_family(path)
        if not applies(CASES[case], cfg):
            raise ConfigError(f"{where}: metric {path!r} does not apply to case {case!r}; it "
                              f"needs {wording}")
    return Target(name, title, case, metric, rel, tuple(res), t_end, dict(values), threshold,
                  " ".join(source.split()), better)


# ----------------------------------------------------------------------------- cells
def _label(target: Target, dx: float, variant: Variant) -> str:
    return f"{target.case} dx={dx:g} [{variant.name}]"


def _cell(variant: Variant, target: Target, label_of=_label) -> CellRuns:
    runs = []
    for dx in target.resolutions:
        values = {**target.values, **variant.overrides(target.case), "dx": dx,
                  "t_end": target.t_end}
        try:
            cfg = resolve(target.case, values)
        except ConfigError as exc:
            return CellRuns(variant.name, target.name, (), str(exc))
        runs.append(RunSpec(cfg=cfg, key=run_key(cfg), label=label_of(target, dx, variant),
                            group=variant.name, params={"variant": variant.name,
                                                        "target_case": target.case, "dx": dx}))
    return CellRuns(variant.name, target.name, tuple(runs))


# ----------------------------------------------------------------------------- the file
def parse_scorecard(data: dict, name: str, path=None, max_runs: int | None = None) -> Scorecard:
    """Validate a parsed scorecard TOML document and expand it into its runs; refuse one
    that declares more than ``max_runs`` runs (``--max-runs``, ``SPHVAL_MAX_RUNS``, as
    ``sweep``), counted before any is resolved."""
    where = name
    data = _table(where, data)
    for key in data:
        if key not in TOP_KEYS:
            raise ConfigError(f"{where}: unknown top-level key {key!r}; allowed: " + ", ".join(TOP_KEYS))
    sc_name = data.get("name", name)
    if not isinstance(sc_name, str) or not is_slug(sc_name):
        raise ConfigError(f"{where}: name {sc_name!r} is not a valid scorecard name")
    if not sc_name.startswith("scorecard"):
        sc_name = f"scorecard-{sc_name}"
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ConfigError(f"{where}: description must be a string")
    budget = data.get("budget_cpu_s")
    budget = None if budget is None else float(check_number("budget_cpu_s", budget,
                                                            f"{where}.budget_cpu_s"))
    near = float(check_number("near_factor", data.get("near_factor", 2.0), f"{where}.near_factor"))
    variants = _parse_variants(f"{where}.variants", _table(f"{where}.variants",
                                                           data.get("variants", {})))
    targets_raw = data.get("targets")
    if not isinstance(targets_raw, list) or not targets_raw:
        raise ConfigError(f"{where}: [[targets]] must declare at least one target")
    targets: list[Target] = []
    for i, t in enumerate(targets_raw):
        targets.append(_parse_target(f"{where}.targets[{i}]", _table(f"{where}.targets[{i}]", t),
                                     {x.name for x in targets}))
    check = _table(f"{where}.check", data.get("check", {}))
    for key in check:
        if key not in CHECK_KEYS:
            raise ConfigError(f"{where}.check: unknown key {key!r}; allowed: " + ", ".join(CHECK_KEYS))
    check = {"variant": check.get("variant", "default"),
             "fail_on": check.get("fail_on", [FAILED_V, MISSING, OUTSIDE])}
    if check["variant"] not in {v.name for v in variants}:
        raise ConfigError(f"{where}.check: unknown variant {check['variant']!r} (not a row)")
    if not isinstance(check["fail_on"], list) or any(v not in VERDICTS for v in check["fail_on"]):
        raise ConfigError(f"{where}.check.fail_on: expected a list of verdicts among "
                          + ", ".join(VERDICTS))
    # what ties rows to targets, before any cell is resolved
    checks.check_fixed_keys(where, variants, targets)
    checks.check_run_count(where, variants, targets, max_runs)
    cells = {}
    for v in variants:
        for t in targets:
            cells[(v.name, t.name)] = _cell(v, t, _label)
    checks.check_rows(where, variants, targets, cells)  # before duplicates: it says why
    # two rows that run the same physics everywhere are one row twice
    seen: dict[tuple, str] = {}
    for v in variants:
        keys = tuple(r.key for t in targets for r in cells[(v.name, t.name)].runs)
        if keys and keys in seen:
            raise ConfigError(f"{where}: duplicate rows: {v.name!r} runs the same configurations "
                              f"as {seen[keys]!r}")
        seen[keys] = v.name
    checks.check_runnable(where, variants, targets, cells, check["variant"])
    return Scorecard(sc_name, description.strip(), path, tuple(variants), tuple(targets), budget,
                     near, check, cells)


def available_scorecards() -> list[str]:
    if not SCORECARDS_DIR.is_dir():
        return []
    return sorted(p.name[:-5] for p in SCORECARDS_DIR.iterdir() if p.name.endswith(".toml"))


def find_scorecard(name_or_path: str | None):
    """A shipped scorecard (NAME, or scorecard-NAME; none: 'scorecard') or a .toml path."""
    text = "scorecard" if name_or_path is None else str(name_or_path)
    p = Path(text)
    if p.suffix == ".toml" or "/" in text:
        if not p.is_file():
            raise ConfigError(f"scorecard file not found: {p}")
        return p
    for candidate in (text, f"scorecard-{text}"):
        f = SCORECARDS_DIR.joinpath(f"{candidate}.toml")
        if f.is_file():
            return f
    raise ConfigError(f"unknown scorecard {text!r}; available: "
                      f"{', '.join(available_scorecards()) or 'none'} (or give a .toml path)")


def load_scorecard(name_or_path: str | None = None, max_runs: int | None = None) -> Scorecard:
    """Read and validate a scorecard (:func:`find_scorecard`, :func:`parse_scorecard`)."""
    path = find_scorecard(name_or_path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: invalid TOML ({exc})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read ({exc})") from None
    return parse_scorecard(data, Path(path.name).stem, path, max_runs)

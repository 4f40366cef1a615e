"""The checks that tie a scorecard's rows to its targets, run when the file is loaded.

None runs a simulation: they compare the declarations, count the runs and resolve
configurations (a fraction of a millisecond each). Each refusal is one
:class:`~sphval.solver.config.ConfigError` that names the row, the target and the key:

* :func:`check_settings`: a row's settings may not set a key its name sets (the two
  values cannot both hold);
* :func:`check_fixed_keys`: a row may not set what a target fixes - its case, its
  resolutions (``dx``), its end time (``t_end``) or a key of its ``set`` table - or the CSV
  would label a value with a resolution it was not run at;
* :func:`check_run_count`: rows x resolutions, counted before any cell is resolved, against
  ``--max-runs`` / ``SPHVAL_MAX_RUNS`` (:func:`sphval.harness.experiments.run_limit`, as
  ``sweep``);
* :func:`check_rows`: a row that contradicts itself is refused, saying why, instead of
  becoming a row of "n/a" cells. The row is resolved on the default case
  (:data:`REFERENCE_CASE`, at its preset spacing): a row that fails there and in every
  target's case fails on its own values (a polynomial gate without coefficients, a sound
  speed given beside ``sound_speed_model = "ratio"``); a row with a value the row's models
  do not use (``dt`` with an adaptive step, ``delta`` without density diffusion) would run
  the same physics as a row without it. A row that fails only in some targets' cases (a
  gate on a wet bed) keeps its "n/a" cells there, with the solver's reason;
* :func:`check_runnable`: a target that no row can run, and a ``[check]`` row with no
  runnable cell (``--check`` would pass with nothing run), are refused.
"""

from __future__ import annotations

from ...solver.config import FIELDS, ConfigError, coerce
from ...solver.models import REGISTRIES
from ...solver.setup import resolve
from ..experiments import run_limit

#: What every target fixes: a row may not set these.
TARGET_FIXES = ("case", "dx", "t_end")
#: The case a row is resolved on to see whether it contradicts itself (the default case).
REFERENCE_CASE = FIELDS["case"].default


def check_settings(name: str, from_name: dict, settings: dict) -> None:
    """A row's ``settings`` may not set a key its name sets (``from_name``)."""
    both = sorted(set(from_name) & set(settings))
    if both:
        key = both[0]
        raise ConfigError(f"row {name!r}: its settings set {key} = {settings[key]!r}, which the "
                          f"row's name sets to {from_name[key]!r}; the two cannot both hold")


def _fixed(target, key: str) -> str:
    if key == "case":
        return f"its case {target.case!r}"
    if key == "dx":
        return "its resolutions dx = " + ", ".join(f"{r:g}" for r in target.resolutions)
    if key == "t_end":
        return f"its end time t_end = {target.t_end:g} s"
    return f"{key} = {target.values[key]!r} in its set table"


def check_fixed_keys(where: str, variants, targets) -> None:
    """Refuse a row that sets what a target fixes (:data:`TARGET_FIXES`, or a key of the
    target's ``set`` table)."""
    for v in variants:
        keys = v.keys()
        for t in targets:
            for key in sorted(keys):
                if key in TARGET_FIXES or key in t.values:
                    raise ConfigError(
                        f"{where}: row {v.name!r} sets {key}, which target {t.name!r} fixes "
                        f"({_fixed(t, key)}); a row changes the scheme, not what a target "
                        "measures")


def check_run_count(where: str, variants, targets, max_runs: int | None) -> None:
    """Refuse more declared runs (rows x every target's resolutions) than
    :func:`~sphval.harness.experiments.run_limit` allows, before any is resolved."""
    limit = run_limit(max_runs)
    per_row = sum(len(t.resolutions) for t in targets)
    declared = len(variants) * per_row
    if declared > limit:
        raise ConfigError(f"{where}: declares {declared:,} runs ({len(variants)} rows x "
                          f"{per_row} target resolutions), above the limit of {limit:,}; raise "
                          "it with --max-runs (or SPHVAL_MAX_RUNS)")


def _users(key: str) -> list[str]:
    """'selector=entry' of every registry entry that has ``key`` as a parameter."""
    return [f"{sel}={m.name}" for sel, (_, reg) in REGISTRIES.items() for m in reg.values()
            if key in m.params]


def row_problem(variant) -> str | None:
    """Why ``variant`` contradicts itself on the reference case, or None: the solver's
    refusal of its values, or a value its models do not use (it would change nothing)."""
    values = variant.overrides(REFERENCE_CASE)
    try:
        cfg = resolve(REFERENCE_CASE, values)
    except ConfigError as exc:
        return str(exc)
    for key, given in values.items():
        if key == "scheme" or (key == "sound_speed" and variant.factor is not None):
            continue
        if getattr(cfg, key) != coerce(key, given):
            users = _users(key)
            runs = ", ".join(f"{u.split('=')[0]}={getattr(cfg, u.split('=')[0])!r}"
                             for u in users[:1])
            return (f"{key}={given!r} has no effect: it is a parameter of "
                    f"{' or '.join(users) or 'another model'}, and the row runs {runs or 'none'}")
    return None


def check_rows(where: str, variants, targets, cells) -> None:
    """Refuse a row that contradicts itself (:func:`row_problem`): one whose values the
    solver refuses on the reference case and in every target's case, or one with a value
    that has no effect."""
    for v in variants:
        problem = row_problem(v)
        if problem is None:
            continue
        all_na = all(cells[(v.name, t.name)].na_reason is not None for t in targets)
        if all_na or "has no effect" in problem:
            raise ConfigError(f"{where}: row {v.name!r} contradicts itself: {problem} (give "
                              "the row what it needs in [variants.settings], or drop it)")


def check_runnable(where: str, variants, targets, cells, check_variant: str) -> None:
    """Refuse a target no row can run, and a [check] row that can run no target."""
    for t in targets:
        reasons = [cells[(v.name, t.name)].na_reason for v in variants]
        if all(r is not None for r in reasons):
            raise ConfigError(f"{where}: target {t.name!r}: no row can run it (row "
                              f"{variants[0].name!r}: {reasons[0]})")
    reasons = [cells[(check_variant, t.name)].na_reason for t in targets]
    if all(r is not None for r in reasons):
        raise ConfigError(f"{where}.check: row {check_variant!r} has no runnable cell (target "
                          f"{targets[0].name!r}: {reasons[0]}); --check would pass with "
                          "nothing run")

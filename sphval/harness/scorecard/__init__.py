"""The scorecard: every scheme variant against every validation target, in one matrix.

A scorecard file (``sphval/scorecards/NAME.toml``, or a path) declares

* **rows**, the scheme variants. By default they are generated from the model registries
  (:data:`sphval.solver.models.REGISTRIES`): ``paper`` (the paper as written,
  ``scheme = "paper"``), ``default``, and ``FIELD=ENTRY`` for every registry entry that
  is not the field's default, so a new registry entry is a new row without an edit here.
  ``[variants] extra`` adds single changes of other fields (``cs=0``, ``h_over_dx=1.3``)
  and ``sound_speed_factor=F`` (the case's sound speed times F); ``exclude`` drops
  generated rows; ``rows`` replaces the generated list; ``settings`` gives a row the
  other values it needs (``"gate=polynomial" = { gate_coefficients = [...] }``).
* **columns**, the validation targets (``[[targets]]``): a case, its two or three
  resolutions (dx, coarse to fine) and end time, the metric as a key path into the runs'
  ``metrics.json`` (:data:`METRIC_FAMILIES`), optionally ``relative_to`` (a key path or a
  number: the value becomes metric / reference - 1), and a ``threshold`` with its
  ``source``: the experiment's own spread.

Each cell is the metric at the finest resolution; its uncertainty is the change from the
next coarser one, with the observed order of convergence where three resolutions exist.
Verdict (``better = "lower"``, on |value|): *within* when |value| <= threshold, *near*
when |value| <= ``near_factor`` x threshold or |value| - uncertainty <= threshold,
*outside* otherwise (``better = "higher"``: the mirror image, value >= threshold, >=
threshold / near_factor). A run that failed gives the verdict *failed* with its reason and
no value; a variant that cannot be combined with a target's case (a gate on a wet bed)
gives *n/a* with the solver's reason.

The runs go through the sweep machinery (:func:`sphval.harness.sweep.run_sweep`) into the
same cache as every experiment, as the experiment ``scorecard-NAME``: every run that
already exists is reused. Everything is validated before anything runs; bad input raises
:class:`~sphval.solver.config.ConfigError` (one line, exit status 2).

The modules: :mod:`.metrics` (what can be scored), :mod:`.declarations` (the file read and
expanded into its cells), :mod:`.checks` (what ties rows to targets, checked at load),
:mod:`.scoring` (cells, rows, the CSV, ``--against``, the CI gate, from the cache) and
:mod:`.command` (``sphval scorecard``). Every public name is importable from here.
"""

from __future__ import annotations

from ...solver.config import FIELDS
from .checks import REFERENCE_CASE, TARGET_FIXES, row_problem
from .command import format_dry_run, report_dir, run_scorecard
from .declarations import (
    CHECK_KEYS,
    FAILED_V,
    MISSING,
    NA,
    NEAR,
    OUTSIDE,
    SCORECARDS_DIR,
    SOUND_SPEED_FACTOR,
    TARGET_KEYS,
    TOP_KEYS,
    VARIANT_KEYS,
    VERDICTS,
    WITHIN,
    CellRuns,
    Scorecard,
    Target,
    Variant,
    available_scorecards,
    find_scorecard,
    load_scorecard,
    parse_scorecard,
    parse_variant,
    registry_variants,
)
from .metrics import (
    AT_REST_SPEED_FRACTION,
    DERIVED,
    METRIC_FAMILIES,
    at_rest_speed_ratio,
    lookup,
    metric_family,
)
from .scoring import (
    CSV_COLUMNS,
    CellResult,
    RowResult,
    cell_value,
    check_row,
    compare_cells,
    csv_text,
    evaluate,
    find_other_csv,
    load_against,
    observed_order,
    read_cells_csv,
    verdict,
    write_csv,
)

__all__ = [
    "AT_REST_SPEED_FRACTION", "CHECK_KEYS", "CSV_COLUMNS", "DERIVED", "FAILED_V", "FIELDS",
    "METRIC_FAMILIES", "MISSING", "NA", "NEAR", "OUTSIDE", "REFERENCE_CASE", "SCORECARDS_DIR",
    "SOUND_SPEED_FACTOR", "TARGET_FIXES", "TARGET_KEYS", "TOP_KEYS", "VARIANT_KEYS", "VERDICTS",
    "WITHIN", "CellResult", "CellRuns", "RowResult", "Scorecard", "Target", "Variant",
    "at_rest_speed_ratio", "available_scorecards", "cell_value", "check_row", "compare_cells",
    "csv_text", "evaluate", "find_other_csv", "find_scorecard", "format_dry_run",
    "load_against", "load_scorecard", "lookup", "metric_family", "observed_order",
    "parse_scorecard", "parse_variant", "read_cells_csv", "registry_variants", "report_dir",
    "row_problem", "run_scorecard", "verdict", "write_csv",
]

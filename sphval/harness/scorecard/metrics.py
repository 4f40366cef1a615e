"""What a scorecard can score: the metric families and where each applies, and reading a
number out of a run's ``metrics.json`` (or deriving it from the run's files)."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from ...io import rundir


def _dry(case, values) -> bool:
    return float(values.get("downstream_depth", 0.0) or 0.0) == 0.0


# metric key path (regex) -> (when it applies: fn(Case, resolved config dict), wording)
METRIC_FAMILIES = (
    (r"summary\.(front_rms_Z|front_max_abs_Z|arrival_rms_T|best_shift_T|best_shift_s|"
     r"front_rms_Z_shifted|height_rms_H)|(front|height)\..+",
     lambda c, v: c.compare.martin_moyce and _dry(c, v), "a Martin & Moyce case on a dry bed"),
    (r"analytical\..+", lambda c, v: c.compare.analytical or not _dry(c, v),
     "a Ritter (dry bed II) or Stoker (wet bed) case"),
    (r"derived\.at_rest_speed_ratio", lambda c, v: c.compare.at_rest, "a tank at rest"),
    (r"summary\.p2_.+", lambda c, v: c.compare.pressure == "lobovsky-2014",
     "the Lobovsky case (lobovsky-2d)"),
    (r"summary\.(P\d|H\d)_.+", lambda c, v: c.compare.pressure == "spheric-test2",
     "the SPHERIC Test 2 case"),
    (r"summary\.(peak_|quasi_steady_|probe_rms_).+|impact\..+",
     lambda c, v: c.compare.impact == "yeh-petroff", "a Yeh & Petroff column case"),
    (r"pressure\..+", lambda c, v: c.compare.pressure is not None, "a case with pressure probes"),
    (r"summary\.(floor|wall)_gap_dx|gaps\..+",
     lambda c, v: float(v["column_width"]) < float(v["tank_length"]),
     "a case with a surface that is dry at the start (water not filling the tank)"),
)
AT_REST_SPEED_FRACTION = 0.02  # the hydrostatic test's limit: max late speed < 2 % sqrt(g H)


def metric_family(path: str):
    """(applies(case, config dict), wording) of the family a metric key path belongs to;
    None for a path no family knows."""
    for pattern, applies, wording in METRIC_FAMILIES:
        if re.fullmatch(pattern, path):
            return applies, wording
    return None


def at_rest_speed_ratio(run_dir: Path) -> float | None:
    """Water at rest: the largest speed in the second half of the run over 2 % of
    sqrt(g H) (the hydrostatic test's limit; < 1 passes)."""
    cfg = rundir.read_config(run_dir)
    ts = rundir.read_timeseries(run_dir)
    if rundir.SPEED_COLUMN not in ts.columns or not len(ts):
        return None
    t = ts[rundir.T_COLUMN].to_numpy(dtype=float)
    u = ts[rundir.SPEED_COLUMN].to_numpy(dtype=float)
    late = u[t >= 0.5 * t[-1]]
    if not np.isfinite(late).any():
        return None
    g, H = float(cfg["gravity"]), float(cfg["column_height"])
    return float(np.nanmax(late)) / (AT_REST_SPEED_FRACTION * math.sqrt(g * H))


DERIVED = {"at_rest_speed_ratio": at_rest_speed_ratio}


def lookup(metrics: dict, path: str, run_dir: Path | None = None) -> float | None:
    """The number at key path ``path`` ('summary.front_rms_Z'; '@default' stands for the
    run's default estimator; 'derived.NAME' is computed from the run's files), None when
    it is absent or not a finite number."""
    parts = path.split(".")
    if parts[0] == "derived":
        value = DERIVED[parts[1]](run_dir) if run_dir is not None else None
    else:
        value: Any = metrics
        for part in parts:
            if part == "@default":
                part = str(metrics.get("default_estimator"))
            if not isinstance(value, dict) or part not in value:
                return None
            value = value[part]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return float(value)

"""Bounds on every number a user can type, in one table.

A row (:class:`Bound`) gives a number's name, its type (``int`` or ``float``), its range
(``lo``, ``hi``; ``lo_open``/``hi_open`` for an open end), that it must be finite (every
row: NaN and inf are refused), the flags and environment variables that set it, and why
the range is what it is. :func:`table` is the whole table, in three parts:

* **configuration fields** (``--set KEY=VALUE``, ``run --dx``/``--cs``/``--t-end``, an
  experiment's or a scorecard's values, an API call's settings): the range is the field's
  own metadata in :mod:`sphval.solver.config` (written once, beside the field's
  documentation, and checked there by ``check_fields``); this module adds the reason
  (:data:`FIELD_REASONS`); the limits that depend on other fields are
  :data:`sphval.solver.limits.DERIVED` (checked by ``setup.validate`` after ``check_fields``);
* **options** (:data:`OPTIONS`): command-line flags and environment variables that are not
  configuration fields, and the API arguments that take the same values (``max_particles``,
  ``threads``, ``jobs``, ``max_runs``, ``bench``'s ``steps`` and ``repeat``);
* **scorecard numbers** (:data:`SCORECARD`): a scorecard file's thresholds, references and
  factors.

:func:`check` is the one function that checks an option or a scorecard number, whoever
gives it: the command line's argparse types (:func:`argtype`), the environment variables
and the Python API call it, so a value the command line refuses the API refuses with the
same words, before anything is written. A refusal is a :class:`ConfigError`: one line,
exit status 2 on the command line. ``python -m sphval.solver.bounds`` prints the table
(``docs/bounds.md``; tests/test_bounds.py checks that the page lists every row).
"""

from __future__ import annotations

import argparse
import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .config import FIELDS, ConfigError, _check_range
from .limits import DERIVED


@dataclass(frozen=True)
class Bound:
    """One row of the table: ``name`` must be a finite ``kind`` in the range ``lo``..``hi``
    (``lo_open``/``hi_open``: that end excluded)."""

    name: str
    kind: type  # int or float
    lo: float
    hi: float
    why: str
    lo_open: bool = False
    hi_open: bool = False
    flags: tuple = ()  # command-line flags and environment variables that set it
    part: str = "option"  # "field", "option" or "scorecard"
    finite: bool = True  # every row: NaN and inf are refused

    def interval(self) -> str:
        return f"{'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}{')' if self.hi_open else ']'}"

    def allowed(self) -> str:
        """What the row allows, in words: 'an integer in [1, 100]', 'a number in (0, 1]'."""
        return f"{'an integer' if self.kind is int else 'a number'} in {self.interval()}"


# ----------------------------------------------------------------------------- options
OPTIONS = (
    Bound("max_particles", int, 1, 10**12,
          "particles of one run (fluid + wall), estimated from the geometry before anything is "
          "allocated; 10^12 particles would need ~1.5 PB (the default limit, 4e6, ~6 GB)",
          flags=("--max-particles", "SPHVAL_MAX_PARTICLES")),
    Bound("max_runs", int, 1, 100_000,
          "runs an experiment or a scorecard may declare; each is resolved and keyed before "
          "the sweep starts (~0.3 ms each, so 10^5 runs take ~30 s to plan) and 10^5 runs at "
          "the shipped resolutions are CPU-years",
          flags=("--max-runs", "SPHVAL_MAX_RUNS")),
    Bound("jobs", int, 1, 1024,
          "local worker processes of a sweep or a scorecard; more than the runs to do are not "
          "started, and 1024 is more cores than one machine has", flags=("--jobs",)),
    Bound("threads", int, 0, 65536,
          "numba threads per run (0 = every core); a count above numba's limit "
          "(NUMBA_NUM_THREADS) is clamped to it with a warning, by run, sweep and bench alike",
          flags=("--threads", "SPHVAL_THREADS")),
    Bound("steps", int, 1, 100_000,
          "time steps bench times per run; 10^5 steps is a whole 1 mm dam break, and bench "
          "measures throughput, not a run", flags=("bench --steps",)),
    Bound("checkpoint_s", float, 0.0, 1e7,
          "wall seconds between a run's checkpoints (0 = never); 10^7 s is four months, longer "
          "than any run here, so a larger interval is a typo for 'never'",
          flags=("run --checkpoint-s", "SPHVAL_CHECKPOINT_S")),
    Bound("repeat", int, 1, 100,
          "interleaved repeats of every bench combination (medians are reported); each "
          "repeat runs every combination again, so more than 100 only takes longer",
          flags=("bench --repeat",)),
    Bound("session_hours", float, 0.25, 168.0,
          "the length of a working session [h]: a session keeps 15 % for its setup, the report "
          "and committing, and a run that spans sessions loses up to a checkpoint interval "
          "(default 5 min) at each end, so below 15 min it would barely advance; 168 h (a "
          "week) is longer than any batch-job limit", flags=("sweep --session-hours",)),
    Bound("batch", int, 1, 1000,
          "which batch of the session plan to run (1 = the next session's work); a plan has at "
          "most 1000 batches (sphval.harness.batches.MAX_SESSIONS)", flags=("sweep --batch",)),
)

SCORECARD = (
    Bound("threshold", float, 0.0, 1e9,
          "a target's threshold on |value| (or value, better = 'higher'); 0 or an infinite "
          "threshold would make every verdict the same", lo_open=True, part="scorecard"),
    Bound("relative_to", float, -1e9, 1e9,
          "a number the metric is divided by (value / relative_to - 1); non-zero, and an "
          "infinite one would make every value -1", part="scorecard"),
    Bound("near_factor", float, 1.0, 1000.0,
          "'near' reaches near_factor x threshold; below 1 'near' would be tighter than "
          "'within'", part="scorecard"),
    Bound("budget_cpu_s", float, 0.0, 1e12,
          "the CPU seconds a scorecard's runs to do may need (estimated before any runs)",
          lo_open=True, part="scorecard"),
    Bound("sound_speed_factor", float, 0.0, 100.0,
          "a row's sound speed as a multiple of the case's; c x 100 shrinks the time step "
          "100-fold", lo_open=True, part="scorecard"),
)

_BY_NAME = {b.name: b for b in OPTIONS + SCORECARD}


# ----------------------------------------------------------------------------- fields
_LENGTH = ("a length of the tank or the water [m]: the shipped tanks are at most 3.22 m "
           "long (SPHERIC Test 2); 100 m bounds a typo, not a physical limit")
_POSITION = ("a position in the tank [m], within the 100 m a tank may measure; the geometry "
             "checks (sphval.solver.checks) then place it against the tank itself")
_CFL = "a stability number of the time step: above 1 the step outruns the limit it enforces"
FIELD_REASONS = {
    "dim": "the solver's two geometries: 2D (x, z) and 3D (x, y, z)",
    "column_width": _LENGTH, "column_height": _LENGTH, "tank_length": _LENGTH,
    "tank_height": _LENGTH, "tank_width": _LENGTH,
    "downstream_depth": _LENGTH + "; 0 = a dry bed",
    "obstacle_x0": _POSITION, "obstacle_x1": _POSITION, "obstacle_y0": _POSITION,
    "obstacle_y1": _POSITION, "obstacle_height": _LENGTH + "; 0 = as tall as the walls",
    "dx": "particle spacing [m]: positive; 1 m is coarser than any tank resolves (the "
          "smallest water body also needs 4 particles across)",
    "h_over_dx": "smoothing length over dx: below 0.5 a particle has no neighbour inside its "
                 "support, above 4 the cost grows as (h/dx)^dim for no accuracy",
    "gaussian_cutoff": "the Gaussian kernel's truncation radius in h: below 2 it loses ~2 % "
                       "of its mass (e^-4 in 2D), beyond 6 (e^-36) nothing is left to keep",
    "wall_layers": "dummy wall layers: at least one; 6 layers (6 dx) hold twice the usual "
                   "support (2 h = 3 dx at h/dx = 1.5)",
    "rho0": "reference density [kg/m^3]: positive, at most 100 x water's",
    "sound_speed": "the numerical sound speed [m/s]: positive; 10^4 m/s is ~7x water's real "
                   "one and shrinks the time step accordingly",
    "sound_speed_ratio": "c / sqrt(g H1): positive; 1000 is 100x the usual 10-20",
    "sound_speed_flow_factor": "c / sqrt(2 g H) of the 'flow' sound speed model: positive, "
                               "at most 1000 (the Mach bound also asks for at least 1 / "
                               "FLOW_MACH_LIMIT = 5, checked with the other fields)",
    "viscosity": "dynamic viscosity [Pa s]: 0 (inviscid) to 10^6 x water's",
    "gravity": "gravitational acceleration [m/s^2]: 0 (none) to ~10 g",
    "cs": "the Smagorinsky coefficient: 0 (no eddy viscosity) to 1 (usual values 0.1-0.2)",
    "ci": "Yoshizawa's isotropic constant: 0 to 1 (usual 0.0066)",
    "delta": "the delta-SPH coefficient: 0 (none) to 1 (usual 0.1)",
    "av_alpha": "Monaghan's artificial viscosity coefficient: 0 to 1 (usual 0.01-0.1)",
    "gate_speed": "the gate's lift speed [m/s]: 0 (closed) to 100",
    "gate_acceleration": "the gate's lift acceleration [m/s^2]: positive, at most ~1000 g",
    "gate_coefficients": "polynomial lift coefficients [m/s^k]: each within +-10^6 (the "
                         "gate's bottom edge must also stay above the bed, checked exactly)",
    "dt": "a fixed time step [s]: positive, at most 1 s (then checked against the stability "
          "limits of the flow it will meet)",
    "cfl": _CFL, "force_cfl": _CFL, "viscous_cfl": _CFL,
    "start_damping_time": "the damped start's window [s]: positive, at most t_end's bound (and below t_end)",
    "t_end": "physical end time [s]: positive, at most 10^4 s (hours of flow)",
    "skin": "Verlet skin in h: 0 (rebuild every step) to 2 (beyond, the list holds mostly "
            "pairs outside the support)",
    "sample_interval": "time between diagnostic samples [s]: positive, at most t_end's bound",
    "snapshot_times": "snapshot times [s]: within t_end's bound (and then inside [0, t_end])",
    "front_min_neighbours": "fluid neighbours a front particle must have: at most what its "
                            "kernel support holds (see the derived limit below), and never "
                            "more than 10^5 (a Gaussian cut at 6 h with h/dx = 4 in 3D holds "
                            "~5.8e4 lattice sites)",
    "density_error_limit": "the largest |rho/rho0 - 1| a run may reach: positive, at most 10",
    "probe_x": _POSITION + "; negative = no velocity probe", "probe_y": _POSITION,
    "probe_z": _POSITION,
    "probe_rate": "probes.csv sampling rate [Hz]: positive, at most 10^7 (the samples are "
                  "also counted before the run: at most 10^7 values)",
    "pressure_probe_offset": "how far into the fluid a wall probe is evaluated, in h: 0 to 4",
    "pressure_sensor_size": "a wall sensor's face [m]: 0 (a point) to 1 m (then checked "
                            "against the wall face it sits on)",
    "probe_min_fill": "the kernel fill below which a probe reads 'missing': in (0, 1]",
}


def _field_bound(name: str) -> Bound | None:
    f = FIELDS[name]
    meta, default = f.metadata, f.default
    if isinstance(default, bool) or not isinstance(default, (int, float, tuple)):
        return None
    kind = int if isinstance(default, int) else float
    if "one_of" in meta:
        lo, hi = min(meta["one_of"]), max(meta["one_of"])
    elif "lo" in meta and meta.get("hi") is not None:
        lo, hi = meta["lo"], meta["hi"]
    else:
        lo, hi = meta.get("lo", -math.inf), math.inf  # no range: tests/test_bounds.py fails
    return Bound(name, kind, lo, hi, FIELD_REASONS.get(name, ""), meta.get("lo_open", False),
                 meta.get("hi_open", False), flags=(f"--set {name}=...",), part="field")


def table() -> list[Bound]:
    """Every row: the configuration fields (from their metadata), the options, the
    scorecard numbers."""
    fields = [b for b in (_field_bound(n) for n in FIELDS) if b is not None]
    return fields + list(OPTIONS) + list(SCORECARD)


def bound(name: str) -> Bound:
    """The row of an option, a scorecard number or a configuration field."""
    if name in _BY_NAME:
        return _BY_NAME[name]
    b = _field_bound(name) if name in FIELDS else None
    if b is None:
        raise KeyError(name)
    return b


# ----------------------------------------------------------------------------- checking
def _parse(b: Bound, value: Any, shown: str) -> int | float:
    """``value`` as the row's type: an int (not a bool; a text of digits) or a float (any
    real number; a text that parses), else ConfigError."""
    what = "an integer" if b.kind is int else "a number"
    if isinstance(value, str):
        text = value.strip()
        if "_" in text:  # Python reads "1_0" as 10: digit grouping is no number here
            raise ConfigError(f"{shown}={value!r} is not {what} (no '_' in numbers)")
        try:
            return int(text) if b.kind is int else float(text)
        except ValueError:
            raise ConfigError(f"{shown}={value!r} is not {what}") from None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{shown}={value!r} is not {what}")
    if b.kind is int:
        if not isinstance(value, numbers.Integral):
            raise ConfigError(f"{shown}={value!r} is not an integer")
        return int(value)
    return float(value)


def check(name: str, value: Any, shown: str | None = None) -> int | float:
    """``value`` checked against the row ``name`` (:func:`bound`) and returned as its type;
    ConfigError (one line: ``SHOWN=VALUE is ...; allowed ...``) when it is not a finite
    number of that type inside the range. ``shown`` is how the user wrote the name (a flag,
    an environment variable; default the name itself)."""
    b = bound(name)
    shown = shown or name
    number = _parse(b, value, shown)
    if not math.isfinite(number):
        raise ConfigError(f"{shown}={value!r} is not a finite number; allowed {b.allowed()}")
    _check_range(shown, number, {"lo": b.lo, "hi": b.hi, "lo_open": b.lo_open,
                                 "hi_open": b.hi_open})
    return number


def check_optional(name: str, value: Any, shown: str | None = None) -> int | float | None:
    """:func:`check`, with None (not given) passed through."""
    return None if value is None else check(name, value, shown)


def argtype(name: str) -> Callable[[str], int | float]:
    """The argparse ``type`` of a flag: the text checked by :func:`check`; a refusal reads
    ``argument --FLAG: expected an integer in [LO, HI], got 'TEXT'``."""
    b = bound(name)

    def parse(text: str) -> int | float:
        try:
            return check(name, text)
        except ConfigError:
            raise argparse.ArgumentTypeError(f"expected {b.allowed()}, got {text!r}") from None
    parse.__name__ = name  # argparse names the type in some of its messages
    return parse


# ----------------------------------------------------------------------------- the page
def markdown() -> str:
    """The table as ``docs/bounds.md`` holds it (``python -m sphval.solver.bounds``)."""
    parts = (("field", "Configuration fields (`--set KEY=VALUE`, experiment and scorecard "
                       "values, the API's settings)"),
             ("option", "Options: flags, environment variables and API arguments"),
             ("scorecard", "Scorecard numbers"))
    lines = ["# Bounds on every number (generated from `sphval/solver/bounds.py`; do not "
             "edit by hand)", "",
             "Every number a user can type is checked against one row of this table before "
             "anything runs or is written, by the command line and the Python API alike: it "
             "must be a finite number (NaN and inf are refused) of the row's type inside the "
             "row's range; anything else is one line, `sphval: error: ...`, exit status 2. "
             "Regenerate with `python -m sphval.solver.bounds > docs/bounds.md`.", ""]
    rows = table()
    for part, title in parts:
        lines += [f"## {title}", "", "| name | type | range | set by | why |",
                  "|---|---|---|---|---|"]
        for b in rows:
            if b.part == part:
                flags = ", ".join(f"`{f}`" for f in b.flags) or "-"
                lines.append(f"| `{b.name}` | {b.kind.__name__} | {b.interval()} | {flags} | "
                             f"{b.why} |")
        lines.append("")
    lines += ["## Limits that depend on other fields", "", "| name | at most |", "|---|---|"]
    lines += [f"| `{name}` | {wording} |" for name, (_, wording) in DERIVED.items()]
    lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    print(markdown(), end="")

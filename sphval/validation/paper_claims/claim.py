"""The result type of a paper claim, the shared thresholds, and the checks of the inputs.

Every threshold below is argued from the raster (:mod:`sphval.io.frames`) or from
the physics of the flow, never from a run's result; ``docs/paper-claims.md`` restates them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...io.frames import Frame
from ...solver.errors import ConfigError
from ..compare import jsonable

# --- raster thresholds (in cells of the frames, i.e. of the run's dx) ---------------------
# The smallest vertical gap that is air. ``frames.rasterize`` closes the occupied cells by one
# cell (dilation then erosion by a 3^dim block); that closing fills every gap of one *or two*
# cells between water (tests/validation/test_paper_claims.py checks it on close_one_cell), so
# a gap of three cells is the smallest a rasterized frame can show at all. The dummy-particle
# walls also hold the water up to about 2 dx off the floor (sphval/solver/fronts.py), so a
# gap of one or two cells between the floor and the water is that stand-off, not air.
MIN_AIR_CELLS = 3
# Cells against a wall (the floor, the end wall, a face of the column) where the water of a
# wet wall stands: the dummy walls' stand-off of up to 2 dx plus the cell the water is in.
WALL_CELLS = 3
# A measure over a sequence of frames needs this many usable frames to say anything.
MIN_FRAMES = 3
# The heights of two runs' water surfaces are each known to half a cell (the surface lies in
# the top wet cell or half a cell beyond it): two heights differ when they differ by more than
# the sum of the two half cells.
HEIGHT_RESOLUTION_CELLS = 1.0

PAPER_GIVES_NO_VALUE = "the paper gives no value (its figure shows snapshots only)"

VERDICTS = ("pass", "fail", "n/a")


class ClaimInputError(ConfigError):
    """Bad input to a claim measure (not a Frame, frames of mixed shapes, a configuration
    without a key it needs, series of different lengths). A
    :class:`~sphval.solver.errors.ConfigError`, so the API's ``input_errors`` turns it into a
    one-line :class:`~sphval.api.errors.SphvalError`."""


@dataclass(frozen=True)
class Claim:
    """One of the paper's qualitative claims as a measured statement with a verdict.

    ``value`` is the measured number in ``unit`` (None when it could not be measured);
    ``verdict`` is ``"pass"``, ``"fail"`` or ``"n/a"`` (the data cannot decide) and
    ``reason`` says why, with the numbers; ``criterion`` is the threshold in words and why it
    is that threshold. ``paper_value`` is the paper's own number where its figure gives one
    (it gives none for any of these claims: ``paper_note`` says so). ``detail`` holds the
    intermediate numbers (per-frame values) for the report; it is plain JSON (floats, ints,
    strings, lists, dicts, None).
    """

    key: str
    figure: str
    statement: str
    measure: str
    value: float | None
    unit: str
    criterion: str
    verdict: str
    reason: str
    paper_value: float | None = None
    paper_note: str = PAPER_GIVES_NO_VALUE
    detail: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"Claim.verdict must be one of {VERDICTS}, got {self.verdict!r}")
        for name in ("value", "paper_value"):
            v = getattr(self, name)
            if v is not None:
                v = float(v)
                if not math.isfinite(v):
                    raise ValueError(f"Claim.{name} must be finite or None")
                object.__setattr__(self, name, v)  # a plain float, not a numpy scalar

    def as_dict(self) -> dict:
        """The claim as plain JSON-ready data."""
        return {
            "key": self.key, "figure": self.figure, "statement": self.statement,
            "measure": self.measure, "value": self.value, "unit": self.unit,
            "criterion": self.criterion, "verdict": self.verdict, "reason": self.reason,
            "paper_value": self.paper_value, "paper_note": self.paper_note,
            "detail": jsonable(self.detail),
        }


def number(v: float | None) -> float | None:
    """A float, or None when ``v`` is None or not finite."""
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


# --- input checks --------------------------------------------------------------------------
def config_value(config: Mapping[str, Any], key: str, *, zero_ok: bool = False) -> float:
    """``config[key]`` as a finite float > 0 (>= 0 with ``zero_ok``), else ClaimInputError."""
    if not isinstance(config, Mapping):
        raise ClaimInputError(f"paper claims: config must be a mapping (config.json), got "
                              f"{type(config).__name__}")
    if key not in config:
        raise ClaimInputError(f"paper claims: config has no {key!r}")
    raw = config[key]
    try:
        if isinstance(raw, bool):
            raise TypeError
        value = float(raw)
    except (TypeError, ValueError):
        raise ClaimInputError(f"paper claims: config {key}={raw!r} is not a number") from None
    if not math.isfinite(value) or value < 0.0 or (value == 0.0 and not zero_ok):
        bound = ">= 0" if zero_ok else "> 0"
        raise ClaimInputError(f"paper claims: config {key}={raw!r} must be finite and {bound}")
    return value


def check_frames(frames: Sequence[Frame], dim: int) -> list[Frame]:
    """``frames`` as a list sorted by time, all :class:`Frame` of dimension ``dim`` with one
    cell size and one raster shape; ClaimInputError otherwise. An empty sequence is allowed
    (the claims then say "n/a")."""
    if isinstance(frames, Frame) or not isinstance(frames, Sequence):
        raise ClaimInputError("paper claims: frames must be a sequence of Frame")
    out = list(frames)
    for f in out:
        if not isinstance(f, Frame):
            raise ClaimInputError(f"paper claims: frames must be Frame objects, got "
                                  f"{type(f).__name__}")
        if f.dim != dim:
            raise ClaimInputError(f"paper claims: a {f.dim}D frame where {dim}D frames are needed")
        if not math.isfinite(f.t):
            raise ClaimInputError(f"paper claims: a frame with time {f.t!r}")
    if out:
        cell, shape, origin = out[0].cell, out[0].wet.shape, out[0].origin
        for f in out[1:]:
            if f.cell != cell or f.wet.shape != shape or tuple(f.origin) != tuple(origin):
                raise ClaimInputError("paper claims: frames of one run must share one cell size, "
                                      "raster shape and origin")
    ts = [f.t for f in out]
    if len(set(ts)) != len(ts):
        raise ClaimInputError("paper claims: two frames with the same time")
    return sorted(out, key=lambda f: f.t)


def check_series(t: Any, y: Any, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Two 1D arrays of one length (non-finite samples dropped), sorted by time."""
    try:
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float)
    except (TypeError, ValueError):
        raise ClaimInputError(f"paper claims: {name} must be numeric arrays") from None
    if t.ndim != 1 or y.ndim != 1 or t.shape != y.shape:
        raise ClaimInputError(f"paper claims: {name}: t and values must be 1D of one length, got "
                              f"{t.shape} and {y.shape}")
    ok = np.isfinite(t) & np.isfinite(y)
    order = np.argsort(t[ok], kind="stable")
    return t[ok][order], y[ok][order]

"""The paper's qualitative claims as measured statements with verdicts (issue 29).

Yang & Peng describe their figures in words: the dry bed's front runs along the floor with
no roll-up and no splash (Fig. 5); the wet bed's front rolls up, more clearly with the
Gaussian kernel, whose second roll-up is higher (Fig. 6); the 3D flow is like the 2D one
before the column, splashes at the column, passes on both sides, meets at the end wall and
flows back onto the column (Figs. 8-9). Each function here turns one figure's words into
:class:`Claim` objects: a measure defined on :class:`~sphval.io.frames.Frame`
sequences (and on time series where the claim is about a force or a front), a number, a
criterion argued from the raster or the physics (never from a run), and a verdict
("pass", "fail", or "n/a" when the data cannot decide). ``docs/paper-claims.md`` lists them.

Entry points (each returns a list of :class:`Claim`, or one :class:`Claim`):

* :func:`dry_bed_claims` (frames, config): Fig. 5.
* :func:`wet_bed_claims` (frames, config): Fig. 6, one run: first and second roll-up.
* :func:`kernel_comparison_claims` ((frames, config) double cosine, (frames, config)
  Gaussian): Fig. 6a against 6b.
* :func:`column_3d_claims` (frames, config, section_t=, section_front=, force_t=, force_x=):
  Figs. 8-9, or one at a time: :func:`like_2d_claim`, :func:`splash_claim`,
  :func:`both_sides_claim`, :func:`streams_meet_claim`, :func:`backflow_claim`.

Bad input raises :class:`ClaimInputError` (a ``ConfigError``; ``sphval.api.errors.input_errors``
makes it a one-line ``SphvalError``).
"""

from .claim import (
    HEIGHT_RESOLUTION_CELLS,
    MIN_AIR_CELLS,
    MIN_FRAMES,
    PAPER_GIVES_NO_VALUE,
    WALL_CELLS,
    Claim,
    ClaimInputError,
)
from .column import (
    BACKFLOW_HOLD_S,
    BOTH_SIDES_RATIO,
    CENTRE_BAND_CELLS,
    FRONT_AGREEMENT_FRACTION,
    FRONT_RESOLUTION_CELLS,
    SPLASH_RATIO,
    ColumnRun,
    backflow_claim,
    backflow_reaches_claim,
    both_sides_claim,
    column_3d_claims,
    column_run,
    like_2d_claim,
    splash_claim,
    streams_meet_claim,
)
from .janosi import (
    BORE_MARGIN_CELLS,
    RollUp,
    dry_bed_claims,
    kernel_comparison_claims,
    roll_ups,
    surge_frames,
    wet_bed_claims,
)
from .raster import AirPocket, air_pockets, air_runs, main_body

__all__ = [
    "BACKFLOW_HOLD_S", "BORE_MARGIN_CELLS", "BOTH_SIDES_RATIO", "CENTRE_BAND_CELLS",
    "FRONT_AGREEMENT_FRACTION", "FRONT_RESOLUTION_CELLS", "HEIGHT_RESOLUTION_CELLS",
    "MIN_AIR_CELLS", "MIN_FRAMES", "PAPER_GIVES_NO_VALUE", "SPLASH_RATIO", "WALL_CELLS",
    "AirPocket", "Claim", "ClaimInputError", "ColumnRun", "RollUp", "air_pockets", "air_runs",
    "backflow_claim", "backflow_reaches_claim", "both_sides_claim", "column_3d_claims", "column_run", "dry_bed_claims",
    "kernel_comparison_claims", "like_2d_claim", "main_body", "roll_ups", "splash_claim",
    "streams_meet_claim", "surge_frames", "wet_bed_claims",
]

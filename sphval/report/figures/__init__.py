"""Report figures by family: PNG for the page plus SVG beside each for papers.

``common`` holds the palette, rc settings and :class:`FigureWriter`; one module per family
(fronts and heights, convergence, effects of a swept parameter, 2D and 3D snapshots, 3D
impact, diagnostics). Nondimensional axes come from :mod:`sphval.validation.nondim`, exact
solutions from :mod:`sphval.validation.analytical`.
"""

from .common import OKABE_ITO, Figure, FigureWriter
from .convergence import convergence_figure
from .diagnostics import diagnostics_figure
from .effects import PARAM_METRICS, parameter_figure
from .fronts import front_panels, height_panels
from .impact_3d import (
    FORCE_REFERENCE,
    VELOCITY_REFERENCE,
    force_history_figure,
    impact_comparison_figure,
)
from .snapshots import GIF_MAX_FRAMES, snapshot_figure, snapshot_gif
from .snapshots_3d import obstacle_box, snapshot_views_3d

__all__ = [
    "FORCE_REFERENCE",
    "GIF_MAX_FRAMES",
    "OKABE_ITO",
    "PARAM_METRICS",
    "VELOCITY_REFERENCE",
    "Figure",
    "FigureWriter",
    "convergence_figure",
    "diagnostics_figure",
    "force_history_figure",
    "front_panels",
    "height_panels",
    "impact_comparison_figure",
    "obstacle_box",
    "parameter_figure",
    "snapshot_figure",
    "snapshot_gif",
    "snapshot_views_3d",
]

"""A run's time series on the validation axes: one place that turns columns into curves.

Used by ``compare`` (metrics), ``check`` (the CI gate) and the report, so that all three
read the same front and height curves from the same columns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..io import rundir
from ..io.rundir import RunDirError
from .nondim import (
    G_DEFAULT,
    aspect_ratio_n2,
    front_position,
    height_time,
    martin_moyce_time,
    residual_height,
)

__all__ = ["ColumnGeometry", "column_geometry", "front_curve", "height_curve", "finite"]


@dataclass(frozen=True)
class ColumnGeometry:
    """The water column a dam break starts from: width a, height H0, gravity g [SI]."""

    a: float
    H0: float
    g: float

    @property
    def n2(self) -> float:
        return aspect_ratio_n2(self.H0, self.a)


def column_geometry(cfg: dict, where="config.json") -> ColumnGeometry:
    """The column of a run's configuration; :class:`RunDirError` for missing or bad values."""
    a = rundir.require_float(cfg, "column_width", where)
    H0 = rundir.require_float(cfg, "column_height", where)
    g = rundir.require_float(cfg, "gravity", where) if "gravity" in cfg else G_DEFAULT
    if a <= 0 or H0 <= 0 or g <= 0:
        raise RunDirError(f"{where}: column_width, column_height and gravity must be > 0")
    return ColumnGeometry(a, H0, g)


def front_curve(geom: ColumnGeometry, ts: pd.DataFrame, estimator: str | None = None):
    """(T, Z) of the surge front: T = n t sqrt(g/a), Z = x_front/a.

    ``estimator=None`` takes the default estimator's column (``x_front_m``); None when the
    column is absent.
    """
    col = rundir.FRONT_COLUMN if estimator is None else rundir.front_column(estimator)
    if col not in ts.columns:
        return None
    t = ts[rundir.T_COLUMN].to_numpy(dtype=float)
    x = ts[col].to_numpy(dtype=float)
    return (np.asarray(martin_moyce_time(t, geom.a, geom.n2, geom.g), dtype=float),
            np.asarray(front_position(x, geom.a), dtype=float))


def height_curve(geom: ColumnGeometry, ts: pd.DataFrame):
    """(tau, H) of the residual column height: tau = t sqrt(g/a), H = eta/H0; None when
    the run has no column-height record."""
    if rundir.HEIGHT_COLUMN not in ts.columns:
        return None
    t = ts[rundir.T_COLUMN].to_numpy(dtype=float)
    eta = ts[rundir.HEIGHT_COLUMN].to_numpy(dtype=float)
    return (np.asarray(height_time(t, geom.a, geom.g), dtype=float),
            np.asarray(residual_height(eta, geom.H0), dtype=float))


def finite(x, y):
    """The points of a curve where both coordinates are finite."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y)
    return x[ok], y[ok]

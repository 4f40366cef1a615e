"""Equation of state, Yang & Peng eq. (15), in both directions."""

from __future__ import annotations

import numpy as np


def pressure_from_density(rho, rho0: float, c: float):
    """Linear weakly-compressible EOS, eq. (15): P = c^2 (rho - rho0)."""
    return c * c * (np.asarray(rho) - rho0)


def density_from_pressure(p, rho0: float, c: float):
    """Inverse of eq. (15): rho = rho0 + P / c^2."""
    return rho0 + np.asarray(p) / (c * c)

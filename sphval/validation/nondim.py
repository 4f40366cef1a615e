"""Nondimensionalisation of dam-break quantities (Martin & Moyce 1952 conventions).

Every conversion between SI quantities and the dimensionless axes of the reference data
goes through one of the named functions below; nothing else in the package should write
``sqrt(g/a)`` by hand.

Conventions (a = initial column width, H0 = initial column height, n^2 = H0/a):

* front time      T   = n * t * sqrt(g/a)        (:func:`martin_moyce_time`)
* front position  Z   = z / a                    (:func:`front_position`)
* height time     tau = t * sqrt(g/a)            (:func:`height_time`, no factor n)
* residual height H   = eta / H0                 (:func:`residual_height`)
* impact time     T   = t * sqrt(g/H0)           (:func:`impact_time`, Lobovsky et al. 2014)
* impact pressure P   = p / (rho g H0)           (:func:`impact_pressure`)

All functions accept scalars or numpy arrays and return floats or float arrays.
"""

from __future__ import annotations

import numpy as np

G_DEFAULT = 9.81  # m/s^2

__all__ = [
    "G_DEFAULT",
    "aspect_ratio_n2",
    "front_position",
    "front_position_to_metres",
    "height_time",
    "height_time_to_seconds",
    "impact_pressure",
    "impact_pressure_to_pascal",
    "impact_time",
    "impact_time_to_seconds",
    "martin_moyce_time",
    "martin_moyce_time_to_seconds",
    "residual_height",
    "residual_height_to_metres",
]


def positive(name: str, value: float, what: str = "number") -> float:
    """``value`` as a float; ValueError naming ``name`` unless it is finite and > 0 (the
    check every length, depth and gravity of this package goes through)."""
    value = float(value)
    if not np.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be a positive finite {what}, got {value!r}")
    return value


def _asfloat(x):
    arr = np.asarray(x, dtype=float)
    return arr if arr.ndim else float(arr)


def aspect_ratio_n2(column_height: float, column_width: float) -> float:
    """Aspect ratio n^2 = H0 / a of the initial water column.

    ``column_height`` is H0 [m], ``column_width`` is a [m].
    """
    return positive("column_height", column_height) / positive("column_width", column_width)


def martin_moyce_time(t, a: float, n2: float, g: float = G_DEFAULT):
    """Martin & Moyce front time T = n * t * sqrt(g / a), with n = sqrt(n^2).

    Equivalently T = t * sqrt(g * H0) / a.  ``t`` in s, ``a`` in m, ``g`` in m/s^2.
    """
    a = positive("a", a)
    n = np.sqrt(positive("n2", n2))
    g = positive("g", g)
    return _asfloat(n * np.asarray(t, dtype=float) * np.sqrt(g / a))


def martin_moyce_time_to_seconds(T, a: float, n2: float, g: float = G_DEFAULT):
    """Inverse of :func:`martin_moyce_time`: t = T / (n * sqrt(g / a)) [s]."""
    a = positive("a", a)
    n = np.sqrt(positive("n2", n2))
    g = positive("g", g)
    return _asfloat(np.asarray(T, dtype=float) / (n * np.sqrt(g / a)))


def front_position(z, a: float):
    """Dimensionless front position Z = z / a (z measured from the back wall, in m)."""
    a = positive("a", a)
    return _asfloat(np.asarray(z, dtype=float) / a)


def front_position_to_metres(Z, a: float):
    """Inverse of :func:`front_position`: z = Z * a [m]."""
    a = positive("a", a)
    return _asfloat(np.asarray(Z, dtype=float) * a)


def height_time(t, a: float, g: float = G_DEFAULT):
    """Martin & Moyce residual-height time tau = t * sqrt(g / a) (no factor n)."""
    a = positive("a", a)
    g = positive("g", g)
    return _asfloat(np.asarray(t, dtype=float) * np.sqrt(g / a))


def height_time_to_seconds(tau, a: float, g: float = G_DEFAULT):
    """Inverse of :func:`height_time`: t = tau / sqrt(g / a) [s]."""
    a = positive("a", a)
    g = positive("g", g)
    return _asfloat(np.asarray(tau, dtype=float) / np.sqrt(g / a))


def residual_height(eta, H0: float):
    """Dimensionless residual column height H = eta / H0 (eta = height at the back wall)."""
    H0 = positive("H0", H0)
    return _asfloat(np.asarray(eta, dtype=float) / H0)


def residual_height_to_metres(H, H0: float):
    """Inverse of :func:`residual_height`: eta = H * H0 [m]."""
    H0 = positive("H0", H0)
    return _asfloat(np.asarray(H, dtype=float) * H0)


# --- impact pressures (Lobovsky et al. 2014 conventions: H = initial water height) --------
def impact_time(t, H: float, g: float = G_DEFAULT):
    """Impact time T = t * sqrt(g / H) (Lobovsky et al. 2014; H the initial water height)."""
    H = positive("H", H)
    g = positive("g", g)
    return _asfloat(np.asarray(t, dtype=float) * np.sqrt(g / H))


def impact_time_to_seconds(T, H: float, g: float = G_DEFAULT):
    """Inverse of :func:`impact_time`: t = T / sqrt(g / H) [s]."""
    H = positive("H", H)
    g = positive("g", g)
    return _asfloat(np.asarray(T, dtype=float) / np.sqrt(g / H))


def impact_pressure(p, rho: float, H: float, g: float = G_DEFAULT):
    """Dimensionless pressure p / (rho g H) (``p`` in Pa, gauge)."""
    rho = positive("rho", rho)
    H = positive("H", H)
    g = positive("g", g)
    return _asfloat(np.asarray(p, dtype=float) / (rho * g * H))


def impact_pressure_to_pascal(P, rho: float, H: float, g: float = G_DEFAULT):
    """Inverse of :func:`impact_pressure`: p = P rho g H [Pa]."""
    rho = positive("rho", rho)
    H = positive("H", H)
    g = positive("g", g)
    return _asfloat(np.asarray(P, dtype=float) * rho * g * H)

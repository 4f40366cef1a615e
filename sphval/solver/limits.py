"""Limits of a configuration field that depend on other fields (a row of the bounds table,
:mod:`sphval.solver.bounds`, whose maximum is not a constant).

:func:`check_derived` is called by :func:`sphval.solver.setup.validate`, after every
field's own range, so every resolved configuration passes through it. Kept apart from the
table so that the configuration module and the table do not import each other.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from .errors import ConfigError


def support_sites(cfg) -> float:
    """Lattice sites (at the rest spacing dx) inside the kernel support of radius R:
    pi (R/dx)^2 in 2D, 4/3 pi (R/dx)^3 in 3D."""
    from .kernels import make_kernel  # physics is imported only when a limit is checked

    support = make_kernel(cfg.kernel, cfg.dim,
                          cfg.gaussian_cutoff if cfg.kernel == "gaussian" else None).support
    q = support * cfg.h_over_dx
    return math.pi * q**2 if cfg.dim == 2 else 4.0 / 3.0 * math.pi * q**3


# name -> (the largest allowed value for a configuration, its wording)
DERIVED: dict[str, tuple[Callable[[Any], float], str]] = {
    "front_min_neighbours": (
        support_sites,
        "the lattice sites inside the kernel support (pi (R/dx)^2 in 2D, 4/3 pi (R/dx)^3 "
        "in 3D, R = support x h): more would make no particle a front particle"),
}


def check_derived(cfg) -> None:
    """The limits that depend on other fields (:data:`DERIVED`); ConfigError naming the
    value, the limit and why."""
    for name, (limit, wording) in DERIVED.items():
        value, most = getattr(cfg, name), limit(cfg)
        if value > most:
            raise ConfigError(f"{name}={value!r} is out of range for kernel={cfg.kernel!r}, "
                              f"h_over_dx={cfg.h_over_dx:g}, dim={cfg.dim}; allowed <= "
                              f"{math.floor(most)}: {wording}")

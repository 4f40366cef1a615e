"""The two backends behind one interface, chosen by :class:`~sphval.solver.execution.Execution`.

A backend builds and refreshes the neighbour list and evaluates the two right-hand sides
the integrator needs (:mod:`sphval.solver.simulation`):

* ``build_pairs(position, previous=None)`` / ``needs_rebuild(pairs, position)``;
* ``compute_rates(pairs, position, velocity, density)`` -> Rates (eqs. (11)-(15));
* ``density_rate(rates, velocity)`` -> d rho/dt (eq. (10) [+ delta-SPH]).

All arrays passed in and out are in the original particle order. ``numpy`` is
:mod:`sphval.solver.rhs` and :mod:`sphval.solver.neighbours` unchanged (bit for bit the
solver before backends existed); ``numba`` is :mod:`sphval.solver.fast`.
"""

from __future__ import annotations

import time

from .config import ConfigError, SimConfig
from .execution import Execution, PhaseClock
from .models import NUMBA_MODELS, REGISTRIES, numba_implements  # noqa: F401 (re-exported)
from .neighbours import build_pairs, needs_rebuild
from .rhs import compute_rates, density_rate, staggered_rates

# NUMBA_MODELS (defined beside the registries in sphval.solver.models, which generates
# docs/models.md from it) is the single list of the model entries the Numba backend
# implements; a setting missing from it runs on the NumPy backend (numba_missing).


def numba_missing(cfg: SimConfig) -> str | None:
    """The first model setting of ``cfg`` the Numba backend does not implement, or None."""
    for field in REGISTRIES:
        if not numba_implements(field, getattr(cfg, field)):
            return f"{field}={getattr(cfg, field)}"
    return None


class NumpyBackend:
    """The readable reference: vectorised pair arrays from cKDTree, one core."""

    name = "numpy"

    def __init__(self, cfg: SimConfig, kernel, mass, n_fluid: int, walls=None,
                 n_fixed: int | None = None):
        self.cfg, self.kernel, self.mass, self.nf = cfg, kernel, mass, n_fluid
        self.walls = walls  # the wall models' fixed inputs (sphval.solver.walls.WallContext)
        self.n_fixed = n_fixed  # fluid + fixed walls; the rest (the gate) moves
        self.skin = cfg.skin * cfg.h
        self.radius = kernel.support * cfg.h + self.skin
        self.jit_s = 0.0
        self.threads = 1
        self.threading = None  # one core, no thread pool
        self.fallback: str | None = None  # why the NumPy backend runs where numba was asked for
        self.clock = PhaseClock()

    def build_pairs(self, position, previous=None):
        t = time.perf_counter()
        moving = self.n_fixed if self.n_fixed is not None and self.n_fixed < position.shape[1] else None
        if previous is None:
            pairs = build_pairs(position, self.nf, self.radius, n_fixed=moving)
        else:
            pairs = build_pairs(position, self.nf, self.radius, previous.n_builds + 1,
                                previous.wall_tree, n_fixed=moving)
        self.clock.add("neighbours", t)
        return pairs

    def needs_rebuild(self, pairs, position) -> bool:
        t = time.perf_counter()
        out = needs_rebuild(pairs, position, self.skin)
        self.clock.add("neighbours", t)
        return out

    def compute_rates(self, pairs, position, velocity, density):
        t = time.perf_counter()
        rates = compute_rates(self.cfg, self.kernel, pairs, position, velocity, density,
                              self.mass, self.nf, self.walls)
        self.clock.add("rates", t)
        return rates

    def density_rate(self, rates, velocity):
        t = time.perf_counter()
        out = density_rate(self.cfg, rates, velocity, self.mass, self.nf)
        self.clock.add("density", t)
        return out

    def staggered_rates(self, pairs, position, velocity, density, dt):
        """:func:`sphval.solver.rhs.staggered_rates`: ``density`` advanced in place."""
        t = time.perf_counter()
        rates = staggered_rates(self.cfg, self.kernel, pairs, position, velocity, density,
                                self.mass, self.nf, self.walls, dt)
        self.clock.add("rates", t)
        return rates

    def remove_gate(self, mass, walls) -> None:
        """The gate was cut from the arrays: the particles that remain are all fixed."""
        self.mass, self.walls, self.n_fixed = mass, walls, None


def make_backend(cfg: SimConfig, kernel, mass, n_fluid: int, execution: Execution | None = None,
                 walls=None, n_fixed: int | None = None):
    """The backend ``execution`` names (default: :meth:`Execution.from_env`). ``walls`` and
    ``n_fixed``: the wall models' inputs (both backends) and the gate's first index (the
    NumPy backend's pair search needs it; the compiled list holds no wall-wall pairs at all).
    A configuration with a model the Numba backend does not implement (not in
    :data:`NUMBA_MODELS`) runs on the NumPy backend, and the run's execution record says so."""
    execution = execution or Execution.from_env()
    if execution.backend == "numpy":
        return NumpyBackend(cfg, kernel, mass, n_fluid, walls, n_fixed)
    missing = numba_missing(cfg)
    if missing:  # a model the compiled loops lack: the NumPy reference runs it (recorded)
        backend = NumpyBackend(cfg, kernel, mass, n_fluid, walls, n_fixed)
        backend.fallback = f"numba backend lacks {missing}"
        return backend
    try:  # imported on first use: numba loads its compiled kernels only for a numba run
        from .fast.backend import NumbaBackend
    except ImportError as exc:  # numba is a dependency; say so in one line
        raise ConfigError(f"backend 'numba' needs numba ({exc}); install it or use --backend numpy") from None
    return NumbaBackend(cfg, kernel, mass, n_fluid, execution.n_threads, walls)

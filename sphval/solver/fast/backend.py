"""The Numba backend: the interface of :class:`sphval.solver.backends.NumpyBackend` over
the compiled cell list (:mod:`.cells`) and gather loops (:mod:`.rates`).

The state stays in the original particle order (the integrator, the diagnostics, the
snapshots and any caller see exactly what the NumPy backend gives them); each pass copies
what it reads into the internal, cell-sorted order of the current neighbour list, and the
results are copied back. The copies are O(N) and cost a few percent of a step; in return
nothing outside this module knows that particles are reordered.

Per-particle quantities that are not pair sums - EOS (15), the wall-pressure clamp, P/rho^2
- are computed here with the NumPy expressions of :func:`sphval.solver.rhs.compute_rates`,
in the original order, before the pair passes. So is the wall model
(:meth:`NumbaBackend.wall_state`, :func:`sphval.solver.rhs.wall_pass`): the registry entry's
own combination (``WALL_MODELS[...].extra``), fed, where the entry needs them
(``compiled == 1``), with the sums of its wall rows from the compiled pass of :mod:`.walls`;
the free-slip rows of the gate likewise. Which term the loops run is read from the registry
entries' ``compiled`` codes (:mod:`sphval.solver.models`), never from model names.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numba
import numpy as np

from ..config import SimConfig
from ..eos import pressure_from_density
from ..execution import PhaseClock
from ..geometry import initial_state
from ..kernels import make_kernel
from ..models import (
    ARTIFICIAL_VISCOSITY,
    DENSITY_DIFFUSION,
    K_CLOSURES,
    TURBULENCE,
    WALL_MODELS,
    WALL_PRESSURE,
)
from ..setup import resolve
from ..wall_friction import bed_surface_rows
from ..walls import free_slip_from_sums
from . import rates as R
from . import wait_settings
from . import walls as W
from .cells import NeighbourList, build_neighbours, needs_rebuild
from .kernels import kernel_constants
from .schedule import new_counter


@dataclass
class FastRates:
    """What :class:`sphval.solver.rhs.Rates` holds (original order), plus the internal-order
    geometry and density of the pass, which the next density rate reuses."""

    acceleration: list  # per dimension, (N,)
    pressure: np.ndarray  # (N,)
    nu_t_max: float
    geometry: None  # the NumPy backend's PairGeometry; none here
    density: np.ndarray  # (N,) the density this pass used
    pairs: NeighbourList
    X: np.ndarray  # (dim, N) internal-order positions of this pass
    rho: np.ndarray  # (N,) internal-order density of this pass
    generation: int = 0  # which evaluation of pairs.F this pass left (see density_rate)
    velocity: np.ndarray | None = None  # (dim, N) the velocity the pair terms used (wall
    # rows: the wall model's), as Rates.velocity


def _set_threads(n: int) -> int:
    n = max(1, min(int(n), numba.config.NUMBA_NUM_THREADS))  # type: ignore[attr-defined]  # set from the environment when numba.config is imported
    numba.set_num_threads(n)
    return n


class NumbaBackend:
    name = "numba"
    _warm: set = set()  # dimensions compiled (or loaded from the disk cache) in this process

    def __init__(self, cfg: SimConfig, kernel, mass, n_fluid: int, threads: int, walls=None):
        self.cfg, self.kernel, self.nf = cfg, kernel, n_fluid
        self.walls = walls  # the wall models' fixed inputs (sphval.solver.walls.WallContext)
        self._set_mass(mass)
        self.dim = cfg.dim
        h = cfg.h
        self.skin = cfg.skin * h
        self.radius = kernel.support * h + self.skin
        reach = kernel.support * h
        self.reach2 = reach * reach  # pair_geometry keeps r^2 < reach * reach
        self.kid, self.kc = kernel_constants(kernel, h)
        # what the loops run, from the registry entries (sphval.solver.models)
        self.dd_code = DENSITY_DIFFUSION[cfg.density_diffusion].compiled
        self.dd_args = (cfg.delta, cfg.sound_speed, h, cfg.rho0, cfg.gravity)
        self.av_code = ARTIFICIAL_VISCOSITY[cfg.artificial_viscosity].compiled
        self.use_turb = TURBULENCE[cfg.turbulence].compiled == 1
        self.k_width = K_CLOSURES[cfg.k_closure].extra(cfg)  # the k closure's filter width
        self.wall_model = WALL_MODELS[cfg.wall_model]
        self._wall_sums: tuple | None = None  # the last wall pass's sums (wall_state)
        self.wall_clamp = WALL_PRESSURE[cfg.wall_pressure].apply  # every clamp entry has apply
        self.ncomp = self.dim * (self.dim + 1) // 2
        self.dim_tag = (0,) * self.dim  # selects the passes compiled for this dimension
        self.threads = _set_threads(threads)
        # how the threads run and wait (speed only; recorded in meta.json)
        self.threading = {"layer": numba.threading_layer(), **wait_settings()}
        t0 = time.perf_counter()
        if self.dim not in NumbaBackend._warm:
            warm_up_checked(self.dim)
        self.jit_s = time.perf_counter() - t0
        self.clock = PhaseClock()
        self._counter = new_counter()  # the passes' shared chunk counter (.schedule)

    def _set_mass(self, mass) -> None:
        self.mass = np.ascontiguousarray(mass, dtype=float)
        self.uniform_mass = bool(np.all(self.mass == self.mass.flat[0]))
        self._mass_internal = np.empty(0)  # the mass in pair order, gathered by _mass_of
        self._mass_order: np.ndarray | None = None

    def remove_gate(self, mass, walls) -> None:
        """The gate was cut from the arrays (its rows were the last ones): the particles
        that remain are all fixed; the next list is built on the shorter arrays."""
        self._set_mass(mass)
        self.walls = walls

    # ------------------------------------------------------------------ neighbours
    def build_pairs(self, position, previous: NeighbourList | None = None) -> NeighbourList:
        t = time.perf_counter()
        n_builds = 1 if previous is None else previous.n_builds + 1
        pairs = build_neighbours(position, self.nf, self.radius, n_builds)
        self.clock.add("neighbours", t)
        return pairs

    def needs_rebuild(self, pairs: NeighbourList, position) -> bool:
        t = time.perf_counter()
        out = needs_rebuild(pairs, position, self.skin)
        self.clock.add("neighbours", t)
        return out

    def _mass_of(self, pairs: NeighbourList) -> np.ndarray:
        if self.uniform_mass:
            return self.mass
        if self._mass_order is not pairs.order:
            out = np.empty_like(self.mass)
            R.gather_scalar(self.mass, pairs.order, out)
            self._mass_internal, self._mass_order = out, pairs.order
        return self._mass_internal

    def _schedule(self, pairs: NeighbourList) -> tuple[np.ndarray, np.ndarray, int]:
        """(chunk bounds, chunk counter, workers) of a pass over ``pairs``
        (:mod:`.schedule`)."""
        threads = numba.get_num_threads()
        return pairs.chunks(threads), self._counter, threads

    # ------------------------------------------------------------------ right-hand sides
    def _needs_wall_sums(self) -> bool:
        ctx = self.walls
        return self.wall_model.compiled == 1 or (
            ctx is not None and ctx.free_slip is not None and ctx.free_slip.size > 0)

    def wall_state(self, pairs: NeighbourList, position, velocity, density, pressure):
        """The wall model's (pressure, density, velocity), original order, as
        :func:`sphval.solver.rhs.wall_pass` gives them (``pressure``: EOS (15) of every row;
        the wall-pressure clamp is applied by the caller, after this, as there)."""
        cfg, ctx = self.cfg, self.walls
        sums = None
        if self._needs_wall_sums():
            dim, n = position.shape
            nw = n - self.nf
            sums = (np.zeros(nw), np.zeros(nw), np.zeros((dim, nw)), np.zeros((dim, nw)))
            W.wall_sums(pairs.row_start, pairs.nbr, pairs.order, np.ascontiguousarray(position),
                        np.ascontiguousarray(velocity), np.ascontiguousarray(density),
                        np.ascontiguousarray(pressure), self.nf, self.kid, self.kc, self.reach2,
                        *sums)
        self._wall_sums = sums  # the bed friction's weights use sum_w (bed_friction)
        ws = self.wall_model.extra(cfg, ctx, sums if self.wall_model.compiled == 1 else None,
                                   velocity, density, pressure)
        if sums is None:
            return ws.pressure, ws.density, ws.velocity
        return ws.pressure, ws.density, np.asarray(free_slip_from_sums(ctx, sums, ws.velocity))

    def compute_rates(self, pairs: NeighbourList, position, velocity, density) -> FastRates:
        cfg, nf = self.cfg, self.nf
        dim, n = position.shape
        t = time.perf_counter()
        pressure = pressure_from_density(density, cfg.rho0, cfg.sound_speed)  # eq. (15)
        t = self.clock.add("per-particle", t)
        pressure, density, velocity = self.wall_state(pairs, position, velocity, density,
                                                      pressure)
        t = self.clock.add("walls", t)  # the wall model (fast/walls.py)
        pressure[nf:] = self.wall_clamp(pressure[nf:])  # type: ignore[misc]  # every clamp entry has apply
        p_over_rho2 = pressure / (density * density)
        order = pairs.order
        X = np.empty((dim, n))
        U = np.empty((dim, n))
        rho = np.empty(n)
        pr2 = np.empty(n)
        if self.use_turb:  # the strain pass's volumes m/rho
            volume = self.mass / density
            uniform_volume = bool(np.all(volume == volume.flat[0]))
            vol = np.empty(n)
        else:
            volume = vol = np.empty(0)
        R.gather_state(np.ascontiguousarray(position), np.ascontiguousarray(velocity),
                       np.ascontiguousarray(density), p_over_rho2, volume, order, X, U, rho,
                       pr2, vol, self.use_turb)
        mass = self._mass_of(pairs)
        # the first pass on this geometry evaluates F over the full rows and keeps the
        # in-support slots; the passes after it read those compacted rows
        F, nbr_in, len_in = pairs.support_buffers()
        full_len, full_nbr = pairs.full_rows()
        pairs.F_generation += 1
        nu_t_max = 0.0
        t = self.clock.add("per-particle", t)  # EOS, clamp, internal-order copies
        if self.use_turb:
            Rr = np.zeros((self.ncomp, n))
            nu_t = np.zeros(n)
            R.strain_pass(pairs.row_start, full_len, full_nbr, X, U, rho, vol, uniform_volume,
                          nf, self.kid, self.kc, self.reach2, cfg.cs, cfg.h, cfg.ci, self.k_width,
                          Rr, nu_t,
                          F, nbr_in, len_in, False, True, self.dim_tag, *self._schedule(pairs))
            nu_t_max = float(nu_t[:nf].max(initial=0.0))
            t = self.clock.add("strain", t)
        else:
            Rr = np.zeros((1, 1))
        acc = np.empty((dim, n))  # written in the original order by the pass
        row_len, nbr = (len_in, nbr_in) if self.use_turb else (full_len, full_nbr)
        R.force_pass(pairs.row_start, row_len, nbr, X, U, rho, pr2, mass, self.uniform_mass, nf,
                     self.kid, self.kc, self.reach2, cfg.viscosity, cfg.h, self.av_code,
                     cfg.av_alpha, cfg.sound_speed, self.use_turb, Rr,
                     cfg.gravity, order, acc, F, nbr_in, len_in, self.use_turb,
                     not self.use_turb, self.dim_tag, *self._schedule(pairs))
        t = self.clock.add("force", t)
        friction = self.bed_friction(pairs, position, velocity)
        if friction is not None:  # the wall model's bed friction law (sphval.solver.wall_friction)
            for d in range(dim):
                acc[d, :nf] += friction[d]
            self.clock.add("walls", t)
        return FastRates(list(acc), pressure, nu_t_max, None, density.copy(), pairs, X, rho,
                         pairs.F_generation, velocity)

    def bed_friction(self, pairs: NeighbourList, position, velocity) -> list | None:
        """:func:`sphval.solver.rhs.bed_friction_term` on this pass's wall sums: the weights
        S_a from :func:`.walls.bed_weights`, then the wall model's own law (None where it
        has none)."""
        law = self.wall_model.extra.bed_friction
        if law is None or self.walls is None:
            return None
        cfg, nf = self.cfg, self.nf
        assert self._wall_sums is not None  # the model needs sums: wall_state gathered them
        sum_w = self._wall_sums[0]
        nw = len(sum_w)
        is_surface = np.zeros(nw, dtype=np.bool_)
        is_surface[bed_surface_rows(position[:, nf:], self.walls.bed, cfg.dx)] = True
        weight = np.zeros(nf)
        W.bed_weights(pairs.row_start, pairs.nbr, pairs.order, np.ascontiguousarray(position),
                      nf, is_surface, sum_w, self.kid, self.kc, self.reach2, cfg.dx, weight)
        return law(cfg, position, velocity, nf, weight)

    def staggered_rates(self, pairs: NeighbourList, position, velocity, density,
                        dt: float) -> FastRates:
        """The staggered step's two passes (:func:`sphval.solver.rhs.staggered_rates`):
        :func:`.rates.density_strain_pass` at (x^{n+1}, U^{n+1/2}, rho^n) - the density rate
        and the strain rate over one walk of the rows - advances ``density`` in place to
        rho^{n+1}; then :func:`.rates.force_pass` at rho^{n+1} on the compacted rows."""
        cfg, nf = self.cfg, self.nf
        dim, n = position.shape
        t = time.perf_counter()
        pressure = pressure_from_density(density, cfg.rho0, cfg.sound_speed)  # eq. (15)
        # the wall state at rho^n (the integrator admits only wall models that need no
        # fluid sums: their velocity is the state's)
        _, rho_w, vel_w = self.wall_state(pairs, position, velocity, density, pressure)
        order = pairs.order
        X = np.empty((dim, n))
        U = np.empty((dim, n))
        rho = np.empty(n)
        rho_w = np.ascontiguousarray(rho_w)
        spare = np.empty(n)  # gather_state's P/rho^2 slot: the first pass needs no pressure
        R.gather_state(np.ascontiguousarray(position), np.ascontiguousarray(vel_w), rho_w,
                       rho_w, rho_w, order, X, U, rho, spare, spare, False)
        mass = self._mass_of(pairs)
        volume = mass / rho  # m/rho^n, internal order: delta-SPH's and the strain rate's
        uniform_volume = bool(np.all(volume == volume[0]))
        F, nbr_in, len_in = pairs.support_buffers()
        full_len, full_nbr = pairs.full_rows()
        pairs.F_generation += 1
        Rr = np.zeros((self.ncomp, n)) if self.use_turb else np.zeros((1, 1))
        nu_t = np.zeros(n)
        drho = np.empty(n)  # written in the original order by the pass
        t = self.clock.add("per-particle", t)
        R.density_strain_pass(pairs.row_start, full_len, full_nbr, X, U, rho, mass, volume,
                              self.uniform_mass, uniform_volume, nf, self.kid, self.kc,
                              self.reach2, self.dd_code, self.dd_args, cfg.cs, cfg.h, cfg.ci,
                              self.k_width, self.use_turb, order, drho, Rr, nu_t, F, nbr_in,
                              len_in, self.dim_tag, *self._schedule(pairs))
        nu_t_max = float(nu_t[:nf].max(initial=0.0)) if self.use_turb else 0.0
        t = self.clock.add("density+strain", t)
        density += dt * drho
        # the force pass at rho^{n+1}
        pressure = pressure_from_density(density, cfg.rho0, cfg.sound_speed)  # eq. (15)
        pressure, dens, vel = self.wall_state(pairs, position, velocity, density, pressure)
        pressure[nf:] = self.wall_clamp(pressure[nf:])  # type: ignore[misc]  # every clamp entry has apply
        p_over_rho2 = pressure / (dens * dens)
        rho = np.empty(n)
        pr2 = np.empty(n)
        R.gather_scalars(np.ascontiguousarray(dens), p_over_rho2, order, rho, pr2)
        acc = np.empty((dim, n))
        t = self.clock.add("per-particle", t)
        R.force_pass(pairs.row_start, len_in, nbr_in, X, U, rho, pr2, mass, self.uniform_mass,
                     nf, self.kid, self.kc, self.reach2, cfg.viscosity, cfg.h, self.av_code,
                     cfg.av_alpha, cfg.sound_speed, self.use_turb, Rr, cfg.gravity, order, acc,
                     F, nbr_in, len_in, True, False, self.dim_tag, *self._schedule(pairs))
        self.clock.add("force", t)
        return FastRates(list(acc), pressure, nu_t_max, None, dens.copy(), pairs, X, rho,
                         pairs.F_generation, vel)

    def density_rate(self, rates: FastRates, velocity) -> np.ndarray:
        """eq. (10) [+ delta-SPH] on the geometry and density of ``rates``' pass."""
        t = time.perf_counter()
        pairs = rates.pairs
        dim, n = rates.X.shape
        U = np.empty((dim, n))
        R.gather_vector(np.ascontiguousarray(velocity), pairs.order, U)
        out = np.empty(n)  # written in the original order by the pass
        mass = self._mass_of(pairs)
        # F of this geometry is still in the list's buffer unless another force pass on
        # the same list has overwritten it since (then it is evaluated again)
        fresh = rates.generation == pairs.F_generation
        F, nbr_in, len_in = pairs.support_buffers()
        row_len, nbr = (len_in, nbr_in) if fresh else pairs.full_rows()
        R.density_pass(pairs.row_start, row_len, nbr, rates.X, U, rates.rho, mass,
                       mass / rates.rho, self.uniform_mass, self.nf, self.kid, self.kc,
                       self.reach2, self.dd_code, self.dd_args, pairs.order, out, F, nbr_in,
                       len_in,
                       fresh, False, self.dim_tag, *self._schedule(pairs))
        self.clock.add("density", t)
        return out


def _compiled_functions():
    """Every Numba dispatcher of the compiled backend's modules."""
    from . import cells, diagnostics, kernels, schedule, terms

    for module in (R, W, cells, diagnostics, kernels, schedule, terms):
        for value in vars(module).values():
            if isinstance(value, numba.core.dispatcher.Dispatcher):
                yield value


def _from_numba_cache(exc: BaseException) -> bool:
    """True when ``exc`` was raised while Numba read its on-disk cache."""
    tb = exc.__traceback__
    while tb is not None:
        if tb.tb_frame.f_code.co_filename.replace("\\", "/").endswith("numba/core/caching.py"):
            return True
        tb = tb.tb_next
    return False


def cache_folder() -> str:
    """The folder Numba caches this backend's compiled code in."""
    cache = getattr(R.force_pass, "_cache", None)
    return str(getattr(cache, "_cache_path", None) or numba.config.CACHE_DIR or "?")  # type: ignore[attr-defined]  # set from the environment when numba.config is imported


def warm_up_checked(dim: int = 2) -> float:
    """:func:`warm_up`; when Numba's on-disk cache cannot be read (a damaged or foreign
    file in its folder: an UnpicklingError, a truncated index), warn on stderr naming the
    folder, stop using the disk cache in this process and compile in memory. Nothing in the
    folder is deleted: clearing it restores the cache."""
    try:
        return warm_up(dim)
    except Exception as exc:  # noqa: BLE001 - only errors of the cache reader are handled
        if not _from_numba_cache(exc):
            raise
        import sys

        from numba.core.caching import NullCache

        folder = cache_folder()
        sys.stderr.write(f"sphval: warning: the Numba cache in {folder} is damaged "
                         f"({type(exc).__name__}); compiling without it (remove that folder "
                         "to cache the compiled code again)\n")
        for fn in _compiled_functions():
            fn._cache = NullCache()
        return warm_up(dim)


def warm_up(dim: int = 2) -> float:
    """Compile (or load from the on-disk cache) every compiled function of dimension ``dim``
    by running each once on a tiny problem; returns the seconds it took. The types match a
    real run's, so a run never compiles inside its time loop."""
    t0 = time.perf_counter()
    if dim == 3:
        cfg = resolve("hydrostatic-tank-3d", {"dx": 0.025, "column_width": 0.1, "tank_length": 0.1,
                                              "tank_width": 0.1})
    else:
        cfg = resolve("hydrostatic-tank", {"dx": 0.02, "column_width": 0.08,
                                           "column_height": 0.08, "tank_length": 0.08})
    init = initial_state(cfg)
    kernel = make_kernel(cfg.kernel, cfg.dim)
    b = NumbaBackend.__new__(NumbaBackend)
    NumbaBackend._warm.add(cfg.dim)  # the instance below must not recurse
    NumbaBackend.__init__(b, cfg, kernel, init.mass, init.n_fluid, numba.get_num_threads())
    pairs = b.build_pairs(init.position)
    vel = np.zeros_like(init.position)
    rates = b.compute_rates(pairs, init.position, vel, init.density)
    b.density_rate(rates, vel)
    b.staggered_rates(pairs, init.position, vel, init.density.copy(), 1e-6)  # its fused pass
    nw = init.position.shape[1] - init.n_fluid  # the wall models' sums (adami, a free-slip gate)
    W.wall_sums(pairs.row_start, pairs.nbr, pairs.order, np.ascontiguousarray(init.position),
                np.ascontiguousarray(vel), np.ascontiguousarray(init.density),
                np.ascontiguousarray(rates.pressure), init.n_fluid, b.kid, b.kc, b.reach2,
                np.zeros(nw), np.zeros(nw), np.zeros((cfg.dim, nw)), np.zeros((cfg.dim, nw)))
    b.needs_rebuild(pairs, init.position)
    _ = pairs.i  # compiles the (i < j) pairs, for callers that want PairList's arrays
    pairs.fluid_sums(init.position, kernel, cfg.h, rates.pressure, init.mass / init.density,
                     init.n_fluid, 1.0)  # the diagnostics' sums
    return time.perf_counter() - t0

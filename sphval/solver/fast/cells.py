"""O(N) cell-linked list giving a full (directed) CSR neighbour list, compiled with Numba.

The domain's bounding box is cut into cubic cells no smaller than the search radius
``support * h + skin``, so every neighbour of a particle lies in its own cell or one of the
3^d cells around it. Each rebuild

1. orders the fluid particles by cell (a stable counting sort: x-major cell index), so that
   particles that interact sit close together in memory (walls are fixed and keep their
   lattice order, which is already local); ``order[k]`` is the original index of the
   particle held in internal slot k, fluid slots first, then the walls, so the
   fluid-first convention (fluid index < n_fluid) holds in both orders;
2. bins every particle into its cell (counting sort, stable);
3. counts, then fills, the neighbours of every particle within the search radius in a
   parallel loop over particles (one row per particle, written by one thread; the only
   atomic is the counter that hands out chunks of rows): row a lists every b
   with |r_a - r_b| <= radius except a itself, and no wall-wall pair (fixed walls do not
   interact). Within a row the order is fixed (neighbour cells in x-major order, then
   the cell's members in slot order), so the list, and every sum over it, is the same
   for any number of threads. The scan skips the neighbour cells whose box lies beyond the
   radius and, in a wall row, a cell's wall members (they come after its fluid members);
   the rows stay those of the plain scan (``tests/solver/test_cell_rows.py``). Both loops
   take rows in chunks from a shared counter (:mod:`.schedule`): the costly fluid rows come
   first in the internal order, and a static split of rows left one thread with nearly all
   of them (3D column at 0.01 m, 2 threads: a rebuild 0.91 s -> 0.38 s).

The pair set equals the cKDTree reference's (:mod:`sphval.solver.neighbours`), both ways
round; ``tests/solver/test_fast_backend.py`` checks it on random and lattice states.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np
from numba import njit, prange

from .diagnostics import fluid_sums
from .kernels import kernel_constants
from .rates import gather_vector
from .schedule import CHUNKS_PER_THREAD, chunk_bounds, new_counter, next_chunk

# at most this many cells per particle (plus a constant): a particle thrown far out of the
# tank grows the bounding box, and the cells then grow instead of their number
MAX_CELLS_PER_PARTICLE = 4
# a neighbour cell is skipped when its box, widened by this many cells on every side, lies
# farther than the search radius from the particle: far above the rounding of the binning
# (a few ulps of the coordinate, so safe while |x| / cell < ~1e9), far below a cell
BOX_MARGIN = 1e-6
# the neighbour count's chunks per thread (equal runs of rows: the fluid rows, first, are the
# costly ones, so the runs must be short enough for the threads to share them)
COUNT_CHUNKS_PER_THREAD = 64


@njit(cache=True, error_model="numpy")
def _cell_coords(X, n, lo, cell, ncell):
    """Integer cell coordinates (dim, n) of internal positions X."""
    dim = X.shape[0]
    c = np.empty((dim, n), dtype=np.int64)
    for d in range(dim):
        inv = 1.0 / cell
        top = ncell[d] - 1
        for a in range(n):
            k = int((X[d, a] - lo[d]) * inv)
            c[d, a] = 0 if k < 0 else (top if k > top else k)
    return c


@njit(cache=True, error_model="numpy")
def _linear(c, ncell, a):
    dim = c.shape[0]
    key = c[0, a]
    for d in range(1, dim):
        key = key * ncell[d] + c[d, a]
    return key


@njit(cache=True, error_model="numpy")
def _counting_sort(keys, n_keys):
    """Stable counting sort: (permutation, start offsets of each key (n_keys + 1))."""
    n = keys.shape[0]
    start = np.zeros(n_keys + 1, dtype=np.int64)
    for a in range(n):
        start[keys[a] + 1] += 1
    for k in range(n_keys):
        start[k + 1] += start[k]
    fill = start[:-1].copy()
    perm = np.empty(n, dtype=np.int64)
    for a in range(n):
        k = keys[a]
        perm[fill[k]] = a
        fill[k] += 1
    return perm, start


@njit(cache=True, error_model="numpy")
def fluid_order(position, n_fluid, lo, cell, ncell):
    """Internal order: fluid sorted by cell (stable), then the walls in their own order."""
    n = position.shape[1]
    c = _cell_coords(position[:, :n_fluid], n_fluid, lo, cell, ncell)
    total = 1
    for d in range(ncell.shape[0]):
        total *= ncell[d]
    keys = np.empty(n_fluid, dtype=np.int64)
    for a in range(n_fluid):
        keys[a] = _linear(c, ncell, a)
    perm, _ = _counting_sort(keys, total)
    order = np.empty(n, dtype=np.int64)
    for k in range(n_fluid):
        order[k] = perm[k]
    for k in range(n_fluid, n):
        order[k] = k
    return order


@njit(cache=True, error_model="numpy", parallel=True)
def _scan_rows(X, n_fluid, cc, ncell, cell_start, cell_fluid_end, cell_items, lo, cell,
               radius2, row_start, out, write, dim_tag, bounds, counter, n_workers):
    """Every row of the list: with ``write`` row a is written at
    ``out[row_start[a]:row_start[a + 1]]``, else its length is stored in ``out[a]``
    (``row_start`` unused). Rows are taken in chunks from ``counter`` (:mod:`.schedule`),
    as the passes take them: the fluid rows, first in the internal order, cost far more
    than the wall rows, so equal static halves would leave one thread nearly all the work."""
    counter[0] = 0
    n_chunks = bounds.shape[0] - 1
    for _ in prange(n_workers):
        c = next_chunk(counter)
        while c < n_chunks:
            for a in range(bounds[c], bounds[c + 1]):
                if write:
                    _scan_row(X, n_fluid, cc, ncell, cell_start, cell_fluid_end, cell_items,
                              lo, cell, radius2, a, out, row_start[a], True, dim_tag)
                else:
                    out[a] = _scan_row(X, n_fluid, cc, ncell, cell_start, cell_fluid_end,
                                       cell_items, lo, cell, radius2, a, out, 0, False, dim_tag)
            c = next_chunk(counter)


@njit(cache=True, error_model="numpy", inline="always")
def _gap(x, lo_edge, hi_edge):
    """Distance along one axis from coordinate x to the interval [lo_edge, hi_edge]."""
    if x < lo_edge:
        return lo_edge - x
    if x > hi_edge:
        return x - hi_edge
    return 0.0


@njit(cache=True, error_model="numpy", inline="always")
def _scan_row(X, n_fluid, cc, ncell, cell_start, cell_fluid_end, cell_items, lo, cell,
              radius2, a, out, at, write, dim_tag):
    """Neighbours of internal particle a within the radius; counts, or writes them at ``at``.
    ``dim_tag`` (a tuple of dim zeros) makes the dimension a compile-time constant, as in the
    passes of :mod:`.rates`: the 2D scan has no z loop or branch left.

    Two shortcuts leave the row (its members and their order) as a scan of every member of
    the 3^d cells gives it: a neighbour cell whose box lies farther than the radius from
    particle a is not visited (its box widened by ``BOX_MARGIN`` cells, so that no rounding
    of the binning can hide a neighbour), and a wall row visits only a cell's fluid members
    (``cell_fluid_end``: the binning is stable over the fluid-first internal order, so a
    cell's fluid members come before its walls; fixed walls do not interact)."""
    dim = len(dim_tag)
    wall_a = a >= n_fluid
    count = 0
    xa0 = X[0, a]
    xa1 = X[1, a]
    xa2 = X[2, a] if dim == 3 else 0.0
    c0 = cc[0, a]
    c1 = cc[1, a]
    c2 = cc[2, a] if dim == 3 else 0
    n0, n1 = ncell[0], ncell[1]
    n2 = ncell[2] if dim == 3 else 1
    margin = BOX_MARGIN * cell
    for i0 in range(max(c0 - 1, 0), min(c0 + 2, n0)):
        g0 = _gap(xa0, lo[0] + i0 * cell - margin, lo[0] + (i0 + 1) * cell + margin)
        g0 = g0 * g0
        if g0 > radius2:
            continue
        for i1 in range(max(c1 - 1, 0), min(c1 + 2, n1)):
            g1 = _gap(xa1, lo[1] + i1 * cell - margin, lo[1] + (i1 + 1) * cell + margin)
            g01 = g0 + g1 * g1
            if g01 > radius2:
                continue
            lo2 = max(c2 - 1, 0) if dim == 3 else 0
            hi2 = min(c2 + 2, n2) if dim == 3 else 1
            for i2 in range(lo2, hi2):
                if dim == 3:
                    g2 = _gap(xa2, lo[2] + i2 * cell - margin, lo[2] + (i2 + 1) * cell + margin)
                    if g01 + g2 * g2 > radius2:
                        continue
                key = (i0 * n1 + i1) * n2 + i2 if dim == 3 else i0 * n1 + i1
                end = cell_fluid_end[key] if wall_a else cell_start[key + 1]
                for m in range(cell_start[key], end):
                    b = cell_items[m]
                    if b == a:
                        continue
                    d0 = xa0 - X[0, b]
                    d1 = xa1 - X[1, b]
                    r2 = d0 * d0 + d1 * d1
                    if dim == 3:
                        d2 = xa2 - X[2, b]
                        r2 += d2 * d2
                    if r2 <= radius2:
                        if write:
                            out[at + count] = b
                        count += 1
    return count


@njit(cache=True, error_model="numpy")
def _fluid_ends(cell_start, cell_items, n_fluid):
    """Per cell, the end of its fluid members in ``cell_items`` (they come first)."""
    n_cells = cell_start.shape[0] - 1
    end = np.empty(n_cells, dtype=np.int64)
    for key in range(n_cells):
        m = cell_start[key]
        stop = cell_start[key + 1]
        while m < stop and cell_items[m] < n_fluid:
            m += 1
        end[key] = m
    return end


@dataclass
class NeighbourList:
    """A CSR neighbour list over the internal (cell-sorted) order.

    ``row_start[a]:row_start[a+1]`` are the rows' slots in ``nbr`` (internal indices);
    ``order[k]`` is the original index of internal slot k; ``position_at_build`` (original
    order) decides the next rebuild. ``i``/``j``: the unique pairs (i < j) in original
    indices, sorted, as :class:`sphval.solver.neighbours.PairList` holds them (built on
    first use: the diagnostics need them at each sample, the time step does not).
    """

    row_start: np.ndarray
    nbr: np.ndarray
    order: np.ndarray
    radius: float
    position_at_build: np.ndarray
    n_builds: int = 1
    _pairs: tuple | None = None
    _F: np.ndarray | None = None  # F_ab per slot of the in-support rows (below)
    F_generation: int = 0  # bumped by every force evaluation that rewrites the buffers
    _row_len: np.ndarray | None = None  # slots per row of nbr
    _nbr_in: np.ndarray | None = None  # per row, the neighbours inside the kernel support
    _len_in: np.ndarray | None = None  # ... and how many, at the current geometry
    _chunks: dict = field(default_factory=dict)  # threads -> chunk bounds (schedule)

    def full_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """(slots per row, neighbours): every neighbour within the search radius."""
        if self._row_len is None:
            self._row_len = np.diff(self.row_start)
        return self._row_len, self.nbr

    def chunks(self, threads: int) -> np.ndarray:
        """The passes' chunk boundaries for ``threads`` threads: CHUNKS_PER_THREAD chunks
        per thread, balanced on the full rows' slots (:mod:`.schedule`)."""
        bounds = self._chunks.get(threads)
        if bounds is None:
            bounds = chunk_bounds(self.full_rows()[0], CHUNKS_PER_THREAD * threads)
            self._chunks[threads] = bounds
        return bounds

    def support_buffers(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(F, neighbours, count per row) of the in-support rows: the first pass on a
        geometry writes them (row a at ``row_start[a]``, skin slots dropped), later passes
        on the same positions read them. Allocated once per list."""
        if self._F is None:
            self._F = np.empty(len(self.nbr))
            self._nbr_in = np.empty(len(self.nbr), dtype=self.nbr.dtype)
            self._len_in = np.zeros(len(self.row_start) - 1, dtype=np.int64)
        return self._F, self._nbr_in, self._len_in  # type: ignore[return-value]  # the three are allocated together above

    def __len__(self) -> int:
        """Unique pairs, as ``len(PairList)`` counts them (the CSR list holds every pair
        twice, once in each particle's row)."""
        return len(self.i)

    @property
    def n_directed(self) -> int:
        return int(self.row_start[-1])

    def fluid_sums(self, position, kernel, h, pressure, volume, n_fluid, scale):
        """(fluid neighbour counts, pressure noise) as
        :func:`sphval.solver.diagnostics.fluid_neighbour_counts` and ``pressure_noise``
        compute them, from the CSR rows."""
        kid, c = kernel_constants(kernel, h)
        w0 = float(kernel.w(np.array(0.0), h))
        counts, num, den = fluid_sums(self, position, pressure, volume, kid, c,
                                      kernel.support * h, w0, n_fluid)
        p = pressure[:n_fluid]
        noise = float(np.sqrt(np.mean(((p - num / den) / scale) ** 2)))
        return counts, noise

    def _unique(self):
        if self._pairs is None:
            self._pairs = unique_pairs(self.row_start, self.nbr, self.order)
        return self._pairs

    @property
    def i(self) -> np.ndarray:
        return self._unique()[0]

    @property
    def j(self) -> np.ndarray:
        return self._unique()[1]


@njit(cache=True, error_model="numpy")
def _unique_pairs_keys(row_start, nbr, order):
    n = row_start.shape[0] - 1
    count = 0
    for a in range(n):
        oa = order[a]
        for m in range(row_start[a], row_start[a + 1]):
            if oa < order[nbr[m]]:
                count += 1
    keys = np.empty(count, dtype=np.int64)
    k = 0
    for a in range(n):
        oa = order[a]
        for m in range(row_start[a], row_start[a + 1]):
            ob = order[nbr[m]]
            if oa < ob:
                keys[k] = oa * n + ob
                k += 1
    return keys


def unique_pairs(row_start, nbr, order):
    """(i, j), i < j, in original indices, sorted by (i, j): the PairList convention."""
    n = len(row_start) - 1
    keys = np.sort(_unique_pairs_keys(row_start, nbr, order))
    return (np.ascontiguousarray(keys // n, dtype=np.intp),
            np.ascontiguousarray(keys % n, dtype=np.intp))


def grid_for(position: np.ndarray, radius: float):
    """Lower corner, cell size (>= radius) and cells per axis covering every particle."""
    if not np.all(np.isfinite(position)):
        # as cKDTree does: a blown-up state has no neighbour list
        raise ValueError("non-finite particle positions: no neighbour list can be built")
    lo = position.min(axis=1)
    hi = position.max(axis=1)
    n = position.shape[1]
    cell = radius
    span = np.maximum(hi - lo, 0.0)
    limit = MAX_CELLS_PER_PARTICLE * n + 1024
    while True:
        ncell = (np.floor(span / cell) + 1).astype(np.int64)
        if float(np.prod(ncell.astype(float))) <= limit:
            break
        cell *= 1.5
    return lo.astype(float), float(cell), ncell


def build_neighbours(position: np.ndarray, n_fluid: int, radius: float,
                     n_builds: int = 1) -> NeighbourList:
    """Reorder the fluid by cell and build the full CSR list within ``radius``."""
    if position.shape[0] not in (2, 3):
        raise ValueError("the compiled backend supports 2D and 3D only")
    position = np.ascontiguousarray(position, dtype=float)
    lo, cell, ncell = grid_for(position, radius)
    order = fluid_order(position, n_fluid, lo, cell, ncell)
    X = np.empty_like(position)
    gather_vector(position, order, X)
    n = X.shape[1]
    cc = _cell_coords(X, n, lo, cell, ncell)
    keys = np.empty(n, dtype=np.int64)
    _keys_of(cc, ncell, keys)
    cell_items, cell_start = _counting_sort(keys, int(np.prod(ncell)))
    fluid_end = _fluid_ends(cell_start, cell_items, n_fluid)
    counts = np.empty(n, dtype=np.int64)
    r2 = radius * radius
    dim_tag = (0,) * X.shape[0]
    threads = numba.get_num_threads()
    counter = new_counter()
    # the count: equal runs of rows, many per thread (a row's cost is not known yet)
    _scan_rows(X, n_fluid, cc, ncell, cell_start, fluid_end, cell_items, lo, cell, r2, counts,
               counts, False, dim_tag,
               chunk_bounds(np.zeros(n, dtype=np.int64), COUNT_CHUNKS_PER_THREAD * threads),
               counter, threads)
    row_start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=row_start[1:])
    nbr = np.empty(int(row_start[-1]), dtype=np.int32)
    # the fill: the passes' own chunks, balanced on the slots just counted (kept for them)
    pairs = NeighbourList(row_start, nbr, order, radius, position.copy(), n_builds)
    _scan_rows(X, n_fluid, cc, ncell, cell_start, fluid_end, cell_items, lo, cell, r2,
               row_start, nbr, True, dim_tag, pairs.chunks(threads), counter, threads)
    return pairs


@njit(cache=True, error_model="numpy")
def _keys_of(cc, ncell, keys):
    for a in range(keys.shape[0]):
        keys[a] = _linear(cc, ncell, a)


@njit(cache=True, error_model="numpy")
def max_displacement2(position, position_at_build, n):
    """max over particles of |x - x_build|^2."""
    dim = position.shape[0]
    best = 0.0
    for a in range(n):
        s = 0.0
        for d in range(dim):
            e = position[d, a] - position_at_build[d, a]
            s += e * e
        if s > best:
            best = s
    return best


def needs_rebuild(pairs: NeighbourList, position: np.ndarray, skin: float) -> bool:
    """True when some particle moved more than skin/2 since the list was built (the
    criterion of :func:`sphval.solver.neighbours.needs_rebuild`)."""
    return bool(max_displacement2(position, pairs.position_at_build, position.shape[1])
                > (0.5 * skin) ** 2)

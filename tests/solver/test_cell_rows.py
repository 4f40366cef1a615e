"""The compiled cell list's rows, slot for slot, against a plain scan of the 3^d cells.

The order within a row fixes the order of every pair sum, so the neighbour scan's shortcuts
(cells beyond reach skipped, wall rows visiting only fluid members) and its chunked,
multi-threaded count and fill must give exactly the rows of the plain scan described in
:mod:`sphval.solver.fast.cells`: neighbour cells in x-major order, each cell's members in
internal-slot order, b != a, no wall-wall pair, |r_ab| <= radius."""

import numba
import numpy as np
import pytest

from sphval.solver.fast.cells import build_neighbours, grid_for
from sphval.solver.geometry import initial_state
from sphval.solver.setup import resolve
from sphval.solver.simulation import kernel_for


def _cell_index(points, lo, cell, ncell):
    k = ((points - lo[:, None]) * (1.0 / cell)).astype(np.int64)
    return np.clip(k, 0, (ncell - 1)[:, None])


def _linear(c, ncell):
    key = c[0].copy()
    for d in range(1, len(ncell)):
        key = key * ncell[d] + c[d]
    return key


def plain_rows(position, n_fluid, radius):
    """(order, row_start, nbr) of the plain scan, in NumPy and Python loops."""
    dim, n = position.shape
    lo, cell, ncell = grid_for(position, radius)
    fluid_keys = _linear(_cell_index(position[:, :n_fluid], lo, cell, ncell), ncell)
    order = np.concatenate([np.argsort(fluid_keys, kind="stable"), np.arange(n_fluid, n)])
    X = position[:, order]
    cc = _cell_index(X, lo, cell, ncell)
    keys = _linear(cc, ncell)
    items = np.argsort(keys, kind="stable")
    starts = np.searchsorted(keys[items], np.arange(int(np.prod(ncell)) + 1))
    rows = []
    for a in range(n):
        ranges = [range(max(cc[d, a] - 1, 0), min(cc[d, a] + 2, ncell[d])) for d in range(dim)]
        row = []
        for idx in np.ndindex(*[len(r) for r in ranges]):  # x-major, as the compiled scan
            c = np.array([ranges[d][idx[d]] for d in range(dim)])
            key = int(_linear(c[:, None], ncell)[0])
            members = items[starts[key]:starts[key + 1]]
            r2 = np.sum((X[:, members] - X[:, [a]]) ** 2, axis=0)
            keep = (members != a) & (r2 <= radius * radius)
            if a >= n_fluid:
                keep &= members < n_fluid
            row.extend(members[keep].tolist())
        rows.append(row)
    row_start = np.concatenate([[0], np.cumsum([len(r) for r in rows])])
    return order, row_start, np.array([b for r in rows for b in r], dtype=np.int64)


def _states():
    rng = np.random.default_rng(11)
    out = []
    for case, dx, jitter in [("dry-bed-1", 0.02, 0.3), ("column-3d", 0.05, 0.4),
                             ("hydrostatic-tank-3d", 0.025, 0.0)]:
        over = {"dx": dx}
        if case == "hydrostatic-tank-3d":
            over.update(column_width=0.1, tank_length=0.2, tank_width=0.1)
        cfg = resolve(case, over)
        init = initial_state(cfg)
        pos = init.position.copy()
        pos[:, :init.n_fluid] += rng.normal(0.0, jitter * dx, (cfg.dim, init.n_fluid))
        radius = kernel_for(cfg).support * cfg.h + cfg.skin * cfg.h
        out.append((case, pos, init.n_fluid, radius))
    # a random cloud with coincident particles and one thrown far away (coarser cells)
    pos = rng.uniform(0.0, 1.0, (3, 1500))
    pos[:, :10] = pos[:, 10:20]
    pos[:, 30] = (40.0, 2.0, 1.0)
    out.append(("cloud", pos, 1000, 0.11))
    # a lattice whose points lie on the cell faces (the boxes' rounding margin)
    g = np.arange(0.0, 0.5001, 0.05)
    pos = np.array(np.meshgrid(g, g, indexing="ij")).reshape(2, -1)
    out.append(("faces", pos, pos.shape[1] // 2, 0.1))
    # points one ulp below the face of the cell they are binned into (0.3, 0.6, 0.7, ... of
    # k / 10 against k * 0.1): without the boxes' margin these rows lose neighbours
    g = np.arange(0, 41) / 10
    pos = np.array(np.meshgrid(g, g[:6], indexing="ij")).reshape(2, -1)
    out += [("ulp-edges-2d", pos, pos.shape[1] // 2, 0.1),
            ("ulp-edges-2d-all-fluid", pos, pos.shape[1], 0.1),
            ("ulp-edges-2d-no-fluid", pos, 0, 0.1)]
    pos3 = np.array(np.meshgrid(g[:21], g[:6], g[:5], indexing="ij")).reshape(3, -1)
    out.append(("ulp-edges-3d", pos3, pos3.shape[1] // 2, 0.1))
    # a cloud far from the origin (rounding of large coordinates)
    pos = rng.uniform(0.0, 1.0, (2, 1200)) + 1e5
    out.append(("offset-cloud", pos, 1199, 0.08))
    return out


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("state", _states(), ids=lambda s: s[0])
def test_rows_equal_the_plain_scan(state, threads):
    _, pos, n_fluid, radius = state
    order, row_start, nbr = plain_rows(pos, n_fluid, radius)
    before = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        fast = build_neighbours(pos, n_fluid, radius)
    finally:
        numba.set_num_threads(before)
    assert row_start[-1] > 0 or n_fluid == 0  # walls alone have no pairs
    assert np.array_equal(fast.order, order)
    assert np.array_equal(fast.row_start, row_start)
    assert np.array_equal(fast.nbr.astype(np.int64), nbr)

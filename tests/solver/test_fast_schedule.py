"""The compiled passes' dynamic schedule (sphval.solver.fast.schedule): chunks balanced on
neighbour slots cover every row once, and how the rows are chunked never changes a number."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from sphval.solver.fast.schedule import ROW_COST, chunk_bounds
from sphval.solver.setup import resolve


def test_chunk_bounds_cover_every_row_once_in_order():
    rng = np.random.default_rng(1)
    row_len = rng.integers(0, 60, size=1000)
    for n_chunks in (1, 2, 7, 32, 5000):
        b = chunk_bounds(row_len, n_chunks)
        assert b[0] == 0 and b[-1] == len(row_len)
        assert np.all(np.diff(b) > 0)  # no empty chunk, increasing
        assert len(b) - 1 <= min(n_chunks, len(row_len))


def test_chunk_bounds_balance_slots_not_rows():
    # the first half of the rows is ten times longer: equal-row chunks would give the first
    # chunk ~10x the work of the last
    row_len = np.r_[np.full(500, 100), np.full(500, 10)]
    b = chunk_bounds(row_len, 8)
    cost = np.add.reduceat(row_len + ROW_COST, b[:-1])
    assert cost.max() <= cost.mean() + (row_len.max() + ROW_COST)  # within one row of equal
    assert cost.max() / cost.min() < 1.2


def test_chunk_bounds_of_no_rows():
    assert chunk_bounds(np.zeros(0, dtype=np.int64), 4).tolist() == [0]


@pytest.mark.parametrize("case,over", [("dry-bed-1", {"dx": 0.01}),
                                       ("column-3d", {"dx": 0.05, "wall_model": "adami"})])
def test_the_chunking_changes_no_number(case, over):
    """The same pass with 1 chunk, 3 chunks and one chunk per row: bit-identical."""
    from sphval.solver.fast.backend import NumbaBackend
    from sphval.solver.geometry import initial_state
    from sphval.solver.simulation import kernel_for, wall_context

    cfg = resolve(case, dict(over, t_end=1.0))
    init = initial_state(cfg)
    backend = NumbaBackend(cfg, kernel_for(cfg), init.mass, init.n_fluid,
                           numba.config.NUMBA_NUM_THREADS, walls=wall_context(cfg, init))
    rng = np.random.default_rng(2)
    vel = np.zeros_like(init.position)
    vel[:, :init.n_fluid] = rng.normal(0.0, 0.5, (cfg.dim, init.n_fluid))
    outs = []
    for n_chunks in (1, 3, None):
        pairs = backend.build_pairs(init.position)
        row_len = pairs.full_rows()[0]
        n = len(row_len) if n_chunks is None else n_chunks
        pairs._chunks[numba.get_num_threads()] = chunk_bounds(row_len, n)
        rates = backend.compute_rates(pairs, init.position, vel, init.density)
        outs.append((np.array(rates.acceleration), rates.pressure,
                     backend.density_rate(rates, vel)))
    for other in outs[1:]:
        for x, y in zip(outs[0], other):
            assert np.array_equal(x, y)


@pytest.mark.parametrize("load,env,spin", [
    (0.1, {}, "300000"),                             # idle: a bounded spin
    (1.5, {}, None),                                 # loaded: never spin
    (0.1, {"OMP_WAIT_POLICY": "active"}, None),      # an explicit policy wins
    (0.1, {"GOMP_SPINCOUNT": "7"}, "7"),             # an explicit spin count wins
])
def test_idle_workers_spin_a_bounded_while_only_on_an_idle_machine(monkeypatch, load, env, spin):
    import os

    import sphval.solver.fast as fast

    monkeypatch.delenv("OMP_WAIT_POLICY", raising=False)
    monkeypatch.delenv("GOMP_SPINCOUNT", raising=False)
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    monkeypatch.setattr(os, "getloadavg", lambda: (load, load, load))
    fast._bounded_spin_where_idle()
    assert os.environ.get("GOMP_SPINCOUNT") == spin

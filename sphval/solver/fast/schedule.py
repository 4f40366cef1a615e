"""Dynamic scheduling of the compiled passes: many chunks per thread, balanced on neighbour
slots, handed out one at a time from a shared counter.

Numba's OpenMP layer gives each thread of a ``prange`` one static block (measured: with
``set_parallel_chunksize`` too, the blocks stay contiguous and equal in iterations). On a
2-core VM whose vCPUs run at different speeds, and with rows that differ in length, the
faster thread then waits for the slower one at every barrier. Here each pass runs a
``prange`` over its workers (one per thread); each worker takes the next chunk index from a
counter with an atomic fetch-and-add until none is left. A chunk is a range of rows whose
cost - neighbour slots plus a fixed cost per row - is an equal share of the pass's cost
(:func:`chunk_bounds`), ``CHUNKS_PER_THREAD`` of them per thread.

Which worker computes a row never changes the row's sum: each row is summed over its own
neighbours in a fixed order and written only to its own entries, so the results stay
bit-identical for any number of threads and any assignment of chunks (tested).
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

# chunks per thread: enough for a slow vCPU to shed work, few enough that the counter and
# the chunk switches cost nothing measurable (~8 rows' work per hand-out at 1 mm)
CHUNKS_PER_THREAD = 16
# a row's fixed cost in slots (its origin, its output writes), so that rows without
# neighbours (most wall rows) are not free
ROW_COST = 4


@intrinsic
def _fetch_add(typingctx, counter):
    """Atomically add 1 to ``counter[0]`` (an int64 array) and return its old value."""
    if not (isinstance(counter, types.Array) and counter.dtype == types.int64):
        return None
    sig = types.int64(counter)

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary,
                                       [context.get_constant(types.intp, 0)])
        one = ir.Constant(ir.IntType(64), 1)
        return builder.atomic_rmw("add", ptr, one, "monotonic")

    return sig, codegen


@njit(cache=True, error_model="numpy", inline="always")
def next_chunk(counter):
    """The next chunk index to compute (chunks are handed out in increasing order)."""
    return _fetch_add(counter)


def chunk_bounds(row_len: np.ndarray, n_chunks: int) -> np.ndarray:
    """Row boundaries (n_chunks + 1, int64) splitting the rows into ``n_chunks`` ranges of
    about equal cost, cost = slots + ROW_COST per row; empty ranges are dropped."""
    n = len(row_len)
    cost = np.cumsum(np.asarray(row_len, dtype=np.int64) + ROW_COST)
    total = int(cost[-1]) if n else 0
    targets = (np.arange(1, n_chunks, dtype=np.int64) * total) // max(n_chunks, 1)
    inner = np.searchsorted(cost, targets, side="right")
    bounds = np.unique(np.concatenate(([0], inner, [n]))).astype(np.int64)
    return bounds


def new_counter() -> np.ndarray:
    return np.zeros(1, dtype=np.int64)

"""Neighbour pairs from ``scipy.spatial.cKDTree``: each unique pair once, canonical order.

The pair list is built with a search radius ``support * h + skin`` and reused while no
particle has moved more than ``skin / 2`` since the build (then no pair that is closer
than ``support * h`` can be missing). Pairs are sorted by (i, j) with i < j, so that the
same positions always give the same list and the same floating-point sums. Pairs of two
wall particles are dropped: fixed walls do not interact with each other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


@dataclass
class PairList:
    i: np.ndarray  # (P,) int, i < j
    j: np.ndarray  # (P,) int
    radius: float  # search radius used (support*h + skin)
    position_at_build: np.ndarray  # (dim, N) copy
    n_builds: int = 1

    def __len__(self) -> int:
        return len(self.i)


def find_pairs(position: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """All unique pairs (i < j) closer than ``radius``, sorted by (i, j)."""
    tree = cKDTree(position.T)
    pairs = tree.query_pairs(radius, output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    i = np.minimum(pairs[:, 0], pairs[:, 1])
    j = np.maximum(pairs[:, 0], pairs[:, 1])
    order = np.lexsort((j, i))
    return np.ascontiguousarray(i[order]), np.ascontiguousarray(j[order])


def brute_force_pairs(position: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """O(N^2) reference for :func:`find_pairs` (tests only)."""
    diff = position[:, :, None] - position[:, None, :]
    r2 = np.einsum("dij,dij->ij", diff, diff)
    i, j = np.nonzero(np.triu(r2 < radius * radius, k=1))
    return i, j


def build_pairs(position: np.ndarray, n_fluid: int, radius: float, n_builds: int = 1) -> PairList:
    """Pairs with at least one fluid particle (fluid indices are < n_fluid)."""
    i, j = find_pairs(position, radius)
    keep = i < n_fluid  # i < j, so a pair has a fluid particle iff i is fluid
    return PairList(i[keep], j[keep], radius, position.copy(), n_builds)


def needs_rebuild(pairs: PairList, position: np.ndarray, skin: float) -> bool:
    """True when some particle moved more than skin/2 since the pairs were built."""
    disp2 = np.zeros(position.shape[1])
    for d in range(position.shape[0]):
        disp2 += (position[d] - pairs.position_at_build[d]) ** 2
    return bool(disp2.max(initial=0.0) > (0.5 * skin) ** 2)

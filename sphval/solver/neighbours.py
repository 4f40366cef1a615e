"""Neighbour pairs from ``scipy.spatial.cKDTree``: each unique pair once, canonical order.

The pair list is built with a search radius ``support * h + skin`` and reused while no
particle has moved more than ``skin / 2`` since the build (then no pair that is closer
than ``support * h`` can be missing). Pairs are sorted by (i, j) with i < j, so that the
same positions always give the same list and the same floating-point sums. Pairs of two
wall particles are never searched: fixed walls do not interact with each other. Fluid-fluid
pairs come from a tree of the fluid (rebuilt), fluid-wall pairs from querying it against a
tree of the fixed walls, which never move and so is built once per run; a moving wall (the
gate) gets its own tree at every rebuild.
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
    wall_tree: cKDTree | None = None  # tree of the fixed wall particles, reused by rebuilds

    def __len__(self) -> int:
        return len(self.i)


def find_pairs(position: np.ndarray, radius: float,
               tree: cKDTree | None = None) -> tuple[np.ndarray, np.ndarray]:
    """All unique pairs (i < j) closer than ``radius``, sorted by (i, j).

    ``tree``: a ``cKDTree`` of ``position`` already built by the caller.
    """
    tree = cKDTree(position.T) if tree is None else tree
    return _sorted(*_tree_pairs(tree, radius))


def _tree_pairs(tree: cKDTree, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """The unique pairs of one tree's points closer than ``radius``, as (i < j), unsorted."""
    pairs = tree.query_pairs(radius, output_type="ndarray")
    return np.minimum(pairs[:, 0], pairs[:, 1]), np.maximum(pairs[:, 0], pairs[:, 1])


def _sorted(i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs in (i, j) order: one sort of the combined key i (max j + 1) + j (several
    times faster than ``np.lexsort`` on two columns)."""
    if len(i) == 0:
        return i.astype(np.intp), j.astype(np.intp)
    stride = np.int64(j.max()) + 1
    key = np.sort(i.astype(np.int64) * stride + j)
    return np.ascontiguousarray(key // stride, dtype=np.intp), np.ascontiguousarray(key % stride, dtype=np.intp)


def brute_force_pairs(position: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """O(N^2) reference for :func:`find_pairs` (tests only)."""
    diff = position[:, :, None] - position[:, None, :]
    r2 = np.einsum("dij,dij->ij", diff, diff)
    i, j = np.nonzero(np.triu(r2 < radius * radius, k=1))
    return i, j


def build_pairs(position: np.ndarray, n_fluid: int, radius: float, n_builds: int = 1,
                wall_tree: cKDTree | None = None, n_fixed: int | None = None) -> PairList:
    """Pairs with at least one fluid particle (fluid indices are < n_fluid), sorted by (i, j).

    ``wall_tree`` is the tree of the fixed walls ``position[:, n_fluid:n_fixed]`` from an
    earlier build (they never move); it is built here when not given. Particles from
    ``n_fixed`` on (default: none) are moving walls (the gate): their tree is rebuilt at
    every build, since they move.
    """
    n = position.shape[1]
    n_fixed = n if n_fixed is None else n_fixed
    fluid = position[:, :n_fluid]
    fluid_tree = cKDTree(fluid.T)
    if n == n_fluid or n_fluid == 0:
        i, j = find_pairs(fluid, radius, fluid_tree)
        return PairList(i, j, radius, position.copy(), n_builds, None)
    wall_tree = cKDTree(position[:, n_fluid:n_fixed].T) if wall_tree is None else wall_tree
    ff_i, ff_j = _tree_pairs(fluid_tree, radius)
    fw = fluid_tree.sparse_distance_matrix(wall_tree, radius, output_type="ndarray")
    parts_i = [ff_i, fw["i"].astype(np.intp)]
    parts_j = [ff_j, fw["j"].astype(np.intp) + n_fluid]
    if n_fixed < n:
        moving = cKDTree(position[:, n_fixed:].T)
        fm = fluid_tree.sparse_distance_matrix(moving, radius, output_type="ndarray")
        parts_i.append(fm["i"].astype(np.intp))
        parts_j.append(fm["j"].astype(np.intp) + n_fixed)
    i, j = _sorted(np.concatenate(parts_i), np.concatenate(parts_j))
    return PairList(i, j, radius, position.copy(), n_builds, wall_tree)


def needs_rebuild(pairs: PairList, position: np.ndarray, skin: float) -> bool:
    """True when some particle moved more than skin/2 since the pairs were built."""
    disp2 = np.zeros(position.shape[1])
    for d in range(position.shape[0]):
        disp2 += (position[d] - pairs.position_at_build[d]) ** 2
    return bool(disp2.max(initial=0.0) > (0.5 * skin) ** 2)

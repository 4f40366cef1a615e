"""Shapes of the water in a :class:`~sphval.io.frames.Frame`: the main body, the air
under it, the air pockets of an overturning front, detached water, and the fronts.

Index conventions are the frame's: axis 0 is x (from the reservoir's back wall), the last
axis is the vertical, and in 3D axis 1 is y (from the side wall at y = 0). Cell ``i`` spans
``[origin + i cell, origin + (i + 1) cell)``. Connectivity is full (8 neighbours in 2D, 26 in
3D): water that touches at a corner is one body, since the raster's closing already joined
anything nearer than three cells.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ...io.frames import Frame
from .claim import MIN_AIR_CELLS


def components(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """Connected components of ``mask`` (full connectivity): labels (0 = not in mask), count."""
    labels, n = ndimage.label(mask, structure=np.ones((3,) * mask.ndim, dtype=bool))
    return labels, int(n)


def main_body(wet: np.ndarray) -> np.ndarray:
    """The largest connected component of the wet cells (the first one on a tie): the water
    that is not a detached splash or drop. All False for a dry raster."""
    labels, n = components(wet)
    if n == 0:
        return np.zeros_like(wet, dtype=bool)
    sizes = np.bincount(labels.ravel())[1:]
    return labels == (int(np.argmax(sizes)) + 1)


def air_runs(body: np.ndarray) -> np.ndarray:
    """For every cell that is not ``body`` and has ``body`` above it in its vertical column,
    the length (in cells) of its vertical run of such cells; 0 elsewhere.

    A run is bounded above by water and below by water or the floor (the raster's bottom
    row): in one column, water above dry cells above water or the floor, i.e. an overhang.
    Runs that reach the floor include the walls' stand-off (see ``MIN_AIR_CELLS``)."""
    above = np.flip(np.logical_or.accumulate(np.flip(body, -1), axis=-1), -1)
    strictly_above = np.zeros_like(body)
    strictly_above[..., :-1] = above[..., 1:]
    gap = ~body & strictly_above
    structure = np.zeros((3,) * body.ndim, dtype=bool)
    structure[(1,) * (body.ndim - 1) + (slice(None),)] = True  # vertical neighbours only
    labels, n = ndimage.label(gap, structure=structure)
    if n == 0:
        return np.zeros(body.shape, dtype=np.int64)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    return sizes[labels]


def body_top(frame: Frame, body: np.ndarray) -> np.ndarray:
    """Height above the floor [m] of the top of ``body`` over each column (0 where none)."""
    nz = body.shape[-1]
    top = np.max(np.where(body, np.arange(1, nz + 1), 0), axis=-1)
    return frame.origin[-1] + top * frame.cell


def right_edge(frame: Frame, columns: np.ndarray) -> float:
    """x [m] of the downstream edge of the furthest True entry of the 1D ``columns``; NaN if none."""
    idx = np.flatnonzero(columns)
    if idx.size == 0:
        return float("nan")
    return float(frame.origin[0] + (idx[-1] + 1) * frame.cell)


def body_front(frame: Frame, body: np.ndarray) -> float:
    """The main body's front [m]: the downstream edge of its furthest cell (any height)."""
    return right_edge(frame, np.asarray(body.reshape(body.shape[0], -1).any(axis=1)))


def bore_front(frame: Frame, body: np.ndarray, layer_depth: float, margin_cells: float) -> float:
    """The front of the water standing higher than ``layer_depth + margin_cells`` cells above
    the floor [m]: over a wet bed, where the body's own front is the still layer's end, the
    bore's front (NaN if no column is that high)."""
    top = body_top(frame, body)
    return right_edge(frame, top > layer_depth + margin_cells * frame.cell + 1e-12)


@dataclass(frozen=True)
class AirPocket:
    """Resolved air under the main body's own water (2D): a connected set of cells of
    vertical air runs of at least ``MIN_AIR_CELLS``.

    ``x0``, ``x1``: its streamwise extent [m] (``x1 - x0`` the length of the jet over it);
    ``area_cells``: its cells; ``boundary_cells``: its cells with a side neighbour outside it
    (where the raster's surface is uncertain); ``max_gap_cells``: its tallest run;
    ``crest_m``: the top of the main body over its columns, above the floor [m] (the crest of
    the overturning wave); ``on_floor``: whether it reaches the floor."""

    x0: float
    x1: float
    area_cells: int
    boundary_cells: int
    max_gap_cells: int
    crest_m: float
    on_floor: bool

    def as_dict(self) -> dict:
        return dict(x0_m=self.x0, x1_m=self.x1, length_m=self.x1 - self.x0,
                    area_cells=self.area_cells, boundary_cells=self.boundary_cells,
                    max_gap_cells=self.max_gap_cells, crest_m=self.crest_m,
                    on_floor=self.on_floor)


def air_pockets(frame: Frame, body: np.ndarray | None = None,
                min_air_cells: int = MIN_AIR_CELLS) -> list[AirPocket]:
    """The air pockets of a 2D frame's main body (:class:`AirPocket`), sorted by ``x0``."""
    if frame.dim != 2:
        raise ValueError("air_pockets: a 2D frame is needed")
    if body is None:
        body = main_body(frame.wet)
    runs = air_runs(body)
    air = runs >= min_air_cells
    labels, n = components(air)
    if n == 0:
        return []
    top = body_top(frame, body)
    padded = np.pad(air, 1, constant_values=False)
    inner = (padded[:-2, 1:-1] & padded[2:, 1:-1] & padded[1:-1, :-2] & padded[1:-1, 2:])
    boundary = air & ~inner
    out = []
    for sl, lab in zip(ndimage.find_objects(labels), range(1, n + 1), strict=True):
        cells = labels[sl] == lab
        i0, i1 = sl[0].start, sl[0].stop
        out.append(AirPocket(
            x0=float(frame.origin[0] + i0 * frame.cell),
            x1=float(frame.origin[0] + i1 * frame.cell),
            area_cells=int(cells.sum()),
            boundary_cells=int((boundary[sl] & cells).sum()),
            max_gap_cells=int(runs[sl][cells].max()),
            crest_m=float(top[i0:i1].max()),
            on_floor=bool(sl[1].start == 0),
        ))
    return sorted(out, key=lambda p: p.x0)


def detached_clearance(frame: Frame, body: np.ndarray, x_min: float) -> tuple[int, int]:
    """Water not in the main body, downstream of ``x_min``: (the largest clearance of a
    detached component, in cells: the number of cells between the floor and its lowest
    cell; the number of such components). (0, 0) when there is none."""
    detached = frame.wet & ~body
    detached[frame.centres(0) < x_min] = False
    labels, n = components(detached)
    if n == 0:
        return 0, 0
    best = 0
    for sl in ndimage.find_objects(labels):
        best = max(best, int(sl[-1].start))
    return best, n

"""Water frames: a particle snapshot turned into a wet/dry raster on the run's own grid.

The paper's figures and its qualitative claims are about the *shape* of the water (where it
is, whether its surface overturns, whether it splashes), not about single particles. A
:class:`Frame` holds that shape as a boolean raster with cells of the run's spacing Δx, the
vertical axis last (x, z in 2D; x, y, z in 3D), plus the mean fluid speed per cell for
colouring. Frames are what the paper report draws, what the claims
(:mod:`sphval.validation.paper_claims`) measure, and what the committed gallery stores
(:mod:`sphval.io.compact`): a few kB a frame instead of megabytes of particles.

How a cell is called wet (:func:`rasterize`): it holds at least one fluid particle centre,
after a morphological closing (dilation then erosion) by one cell, which fills the one-cell
holes that a disordered particle arrangement leaves inside the water without moving its
surface. It also bridges gaps of one and two cells between two bodies of water; gaps of
three cells or more (air under an overturning jet, a splash's separation) stay open, so
measures built on frames ask for ≥ 3 dry cells before calling them air
(:data:`sphval.validation.paper_claims.MIN_AIR_CELLS`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

FLUID_KIND = 0  # snapshot `kind` of fluid particles (docs/run-format.md)


@dataclass(frozen=True)
class Frame:
    """One instant of the water as a raster.

    ``wet[i, k]`` (2D) or ``wet[i, j, k]`` (3D) is True where the cell with lower corner
    ``origin + (i, [j,] k) * cell`` is water. ``speed`` is the mean fluid speed of the
    particles in the cell [m/s] (0 in dry cells and in cells filled by the closing), or
    None where it was not kept. ``outside`` counts fluid particles outside the raster
    (above the tank walls): a splash that leaves the box is counted, not drawn.
    """

    t: float  # physical time [s]
    cell: float  # cell size [m] (the run's dx)
    origin: tuple[float, ...]  # lower corner of cell 0 [m]: (x0, z0) or (x0, y0, z0)
    wet: np.ndarray  # bool (nx, nz) or (nx, ny, nz)
    speed: np.ndarray | None = None  # float32, same shape, or None
    outside: int = 0

    @property
    def dim(self) -> int:
        return self.wet.ndim

    def centres(self, axis: int) -> np.ndarray:
        """Cell centres [m] along ``axis`` (0 = x, last = vertical)."""
        return self.origin[axis] + (np.arange(self.wet.shape[axis]) + 0.5) * self.cell

    def height_map(self) -> np.ndarray:
        """Top of the water over each column [m above origin's vertical]: (nx,) in 2D,
        (nx, ny) in 3D; 0 where the column is dry."""
        nz = self.wet.shape[-1]
        idx = np.arange(1, nz + 1)
        top = np.max(np.where(self.wet, idx, 0), axis=-1)
        return top * self.cell

    def __post_init__(self) -> None:
        if self.wet.ndim not in (2, 3) or self.wet.dtype != bool:
            raise ValueError("Frame.wet must be a 2D or 3D boolean array")
        if len(self.origin) != self.wet.ndim:
            raise ValueError("Frame.origin must give one coordinate per raster axis")
        if not (self.cell > 0):
            raise ValueError("Frame.cell must be positive")
        if self.speed is not None and self.speed.shape != self.wet.shape:
            raise ValueError("Frame.speed must have the shape of Frame.wet")


def raster_shape(extent: tuple[float, ...], cell: float) -> tuple[int, ...]:
    """Cells covering [0, extent] on each axis (the tank's interior: length, [width,] height)."""
    return tuple(max(1, int(np.ceil(e / cell - 1e-9))) for e in extent)


def rasterize(t: float, position: np.ndarray, velocity: np.ndarray, kind: np.ndarray,
              cell: float, extent: tuple[float, ...]) -> Frame:
    """The fluid particles of a snapshot as a :class:`Frame`.

    ``position`` and ``velocity`` are (dim, N) [m, m/s] as in ``snapshot_NNNN.npz``;
    ``kind`` selects the fluid (0). ``extent`` is the raster's size from the origin (0, ...)
    along each axis [m], normally the tank's interior. Wet = at least one particle centre
    in the cell, closed by one cell (module docstring).
    """
    position = np.asarray(position, dtype=float)
    velocity = np.asarray(velocity, dtype=float)
    dim = position.shape[0]
    if dim not in (2, 3) or len(extent) != dim or velocity.shape != position.shape:
        raise ValueError("rasterize: position and velocity must be (dim, N) with one extent per axis")
    fluid = np.asarray(kind) == FLUID_KIND
    p = position[:, fluid]
    speed = np.sqrt(np.sum(velocity[:, fluid] ** 2, axis=0))
    shape = raster_shape(extent, cell)
    idx = np.floor(p / cell).astype(np.int64)
    inside = np.all((idx >= 0) & (idx < np.array(shape)[:, None]), axis=0)
    flat = np.ravel_multi_index(tuple(idx[:, inside]), shape)
    n_cells = int(np.prod(shape))
    count = np.bincount(flat, minlength=n_cells).reshape(shape)
    speed_sum = np.bincount(flat, weights=speed[inside], minlength=n_cells).reshape(shape)
    occupied = count > 0
    mean_speed = np.where(occupied, speed_sum / np.maximum(count, 1), 0.0).astype(np.float32)
    return Frame(t=float(t), cell=float(cell), origin=(0.0,) * dim, wet=close_one_cell(occupied),
                 speed=mean_speed, outside=int(np.count_nonzero(~inside)))


def close_one_cell(occupied: np.ndarray) -> np.ndarray:
    """Morphological closing by a 3^dim block, with the raster's edges continued outward
    (so water against a wall or the floor is not eroded at the border)."""
    structure = np.ones((3,) * occupied.ndim, dtype=bool)
    padded = np.pad(occupied, 1, mode="edge")
    closed = ndimage.binary_erosion(ndimage.binary_dilation(padded, structure), structure,
                                    border_value=1)
    core = tuple(slice(1, -1) for _ in range(occupied.ndim))
    return np.asarray(closed[core] | occupied, dtype=bool)

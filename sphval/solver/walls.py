"""Mirror reflection of fluid particles that cross a wall (the paper's last line of defence).

A fluid particle found behind a wall plane is put back by reflecting its position in
the plane, and the velocity component normal to the wall is reversed. Tank walls are
the planes of the interior box (open at the top); an obstacle (3D column) sends a particle
that entered it back out through the face it penetrated least.
"""

from __future__ import annotations

import numpy as np

from .geometry import TankGeometry


def reflect_tank(position, velocity, n_fluid: int, geom: TankGeometry) -> int:
    """Reflect fluid particles back into the tank box; returns the number of reflections."""
    count = 0
    hi = geom.interior_hi
    for d in range(geom.dim):
        x = position[d][:n_fluid]
        u = velocity[d][:n_fluid]
        low = x < 0.0
        if low.any():
            x[low] = -x[low]
            u[low] = -u[low]
            count += int(low.sum())
        if np.isfinite(hi[d]):
            high = x > hi[d]
            if high.any():
                x[high] = 2.0 * hi[d] - x[high]
                u[high] = -u[high]
                count += int(high.sum())
    return count


def reflect_obstacles(position, velocity, n_fluid: int, geom: TankGeometry) -> int:
    """Send fluid particles that entered an obstacle back through the nearest face."""
    count = 0
    for box in geom.obstacles:
        pos = position[:, :n_fluid]
        inside = np.nonzero(box.contains(pos))[0]
        if inside.size == 0:
            continue
        # penetration depth through each of the lateral faces, and through the top face of
        # an obstacle lower than the tank walls (a full-height column has no reachable top)
        depths = []
        for d in range(geom.dim - 1):
            depths.append(pos[d, inside] - box.lo[d])  # through the low face
            depths.append(box.hi[d] - pos[d, inside])  # through the high face
        if box.hi[-1] < geom.wall_height:
            depths.append(np.full(inside.size, np.inf))  # no exit through the floor
            depths.append(box.hi[-1] - pos[-1, inside])  # through the top face
        depths = np.stack(depths)
        face = np.argmin(depths, axis=0)
        for f in range(depths.shape[0]):
            sel = inside[face == f]
            if sel.size == 0:
                continue
            d, high = divmod(f, 2)
            plane = box.hi[d] if high else box.lo[d]
            position[d][sel] = 2.0 * plane - position[d][sel]
            velocity[d][sel] = -velocity[d][sel]
        count += int(inside.size)
    return count


def outside_count(position, n_fluid: int, geom: TankGeometry) -> int:
    """Fluid particles outside the tank interior or inside an obstacle (should be 0)."""
    pos = position[:, :n_fluid]
    hi = geom.interior_hi
    bad = np.zeros(n_fluid, dtype=bool)
    for d in range(geom.dim):
        bad |= (pos[d] < 0.0) | (pos[d] > hi[d])
    for box in geom.obstacles:
        bad |= box.contains(pos, pad=-1e-12)
    return int(bad.sum())

"""Walls: the dummy-particle wall models, the optional gate, and mirror reflection.

Wall models (registered in :mod:`sphval.solver.models` as ``WALL_MODELS``). The paper
(section 3) says only that fixed dummy particles, one layer on the wall and two outside it,
replace the wall; how their density and pressure are set is left open. Each model is a
*pass* over the fluid-wall pairs that runs BEFORE the pair-force pass and returns
per-particle arrays (:class:`WallState`): the pressure, the density and the velocity that
the pair terms of eqs. (11)-(13) consume. The fluid rows are the fluid's own (EOS (15) of
its density, its velocity); the models differ in the wall rows:

* ``continuity`` (:func:`continuity_wall_pass`): the wall's density is evolved by the
  continuity equation (10) like the fluid's, its pressure is EOS (15) of it (a "dynamic"
  wall; the default, and what the code always did);
* ``fixed-hydrostatic`` (:func:`fixed_hydrostatic_wall_pass`): the wall's pressure is the
  initial hydrostatic field rho0 g (eta - z) (0 where no water stood above it), never
  evolved; its density is EOS (15) inverted;
* ``adami`` (:func:`adami_wall_pass`): Adami, Hu & Adams (2012), eq. (27): the wall's
  pressure is extrapolated from its fluid neighbours f,
  p_w = [sum_f p_f W_wf + (g - a_w) . sum_f rho_f (r_w - r_f) W_wf] / sum_f W_wf,
  its density is EOS (15) inverted (their eq. (28) with the linear EOS), and its velocity
  in the viscous and strain-rate terms is mirrored for no-slip, u_w = 2 v_w - u~_w with
  u~_w = sum_f v_f W_wf / sum_f W_wf (their eqs. (22)-(23)). The continuity equation (10)
  sees the wall's prescribed velocity v_w (a wall does not move with the mirrored velocity).
  A wall particle without fluid neighbours has p = 0, rho = rho0, u = v_w.
* ``adami-free-slip`` (:func:`adami_free_slip_wall_pass`): the same pressure and density,
  with the wall's velocity in the viscous and strain-rate terms set to the fluid's own
  average there, u_w = u~_w, so the wall exerts no shear (the free-slip condition of the
  gate's rows; Adami et al. treat slip walls by leaving the wall out of the viscous term).
  A choice the paper leaves open: at the resolutions a dam break is run at, the floor's
  boundary layer is far thinner than dx, and mirroring for no-slip puts the whole
  wall-to-fluid velocity jump into one particle spacing, where the viscous and Smagorinsky
  terms read it as shear.
* ``adami-free-slip-bed`` (:func:`adami_free_slip_bed_wall_pass`): the same pressure and
  density, free slip on the bed and no slip on every other wall (the tank's end and side
  walls, obstacles): a slip condition per surface. The bed rows (:func:`bed_rows`) are the
  tank-wall particles under the floor (z < 0) within the tank's horizontal extent; the
  corner blocks under the floor and behind an end or side wall are no-slip, as that wall.
  The loads issue's hypothesis: with every wall free-slip the run-up on the end wall has no
  friction, and the water it lifts holds the post-impact pressure high; a no-slip end wall
  with a frictionless bed keeps the surge's speed and brakes the run-up.
* ``adami-log-law-bed`` (:func:`adami_log_law_bed_wall_pass`): as ``adami-free-slip-bed``
  (the bed free-slip, every other wall no-slip, in the viscous and strain-rate terms), and
  the bed's friction from the smooth-wall law of the wall as a traction on the fluid above
  it (:mod:`sphval.solver.wall_friction`): a wall shear stress that does not depend on dx,
  between the free-slip bed (none) and the no-slip mirror (one that grows as dx shrinks).

The gate (``gate`` != "none"): one slab of ``wall_layers`` columns of wall particles on the
downstream face x = d1 of the reservoir, from the bed to the top of the tank walls, lifted
by a prescribed motion z_b(t) (:func:`gate_lift`) and removed from the run once its bottom
edge is a kernel support above the highest fluid particle. While it stands, fluid that enters
the slab is mirrored back through the face it penetrated least (:func:`reflect_gate`).

Mirror reflection (the paper's last line of defence): a fluid particle found behind a wall
plane is put back by reflecting its position in the plane, and the velocity component normal
to the wall is reversed. Tank walls are the planes of the interior box (open at the top); an
obstacle (3D column) sends a particle that entered it back out through the face it
penetrated least.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .eos import density_from_pressure
from .geometry import TankGeometry
from .wall_friction import bed_acceleration


# ----------------------------------------------------------------------------- wall models
@dataclass
class WallContext:
    """What the wall passes need beyond the state (fixed per run, except the gate's motion).

    Arrays are over the wall particles only (index ``n_fluid`` onwards)."""

    n_fluid: int
    hydrostatic_pressure: np.ndarray  # initial rho0 g (eta - z) of every wall particle [Pa]
    wall_acceleration: list  # per dimension: prescribed acceleration a_w [m/s^2]
    gravity: tuple  # the gravity vector g [m/s^2]
    free_slip: np.ndarray | None = None  # wall rows (index from n_fluid) that are free-slip (the gate)
    bed: np.ndarray | None = None  # wall rows (index from n_fluid) of the bed (bed_rows)


@dataclass
class WallState:
    """The per-particle arrays the pair terms consume (fluid rows: the fluid's own)."""

    pressure: np.ndarray  # (N,) P in eq. (11)
    density: np.ndarray  # (N,) rho in eqs. (11)-(13)
    velocity: list  # per dimension (N,): U in the viscous term (12) and the strain rate


@dataclass(frozen=True)
class WallLaw:
    """What both backends take from a wall model's registry entry (its ``extra``):
    ``combine(cfg, ctx, sums, velocity, density, pressure) -> WallState``, called as the
    law itself, and the bed's friction law ``bed_friction(cfg, position, velocity, n_fluid,
    weight) -> acceleration`` (:func:`sphval.solver.wall_friction.bed_acceleration`) where
    the model has one (None: the SPH terms carry all the walls' shear)."""

    combine: Callable[..., WallState]
    bed_friction: Callable[..., list] | None = None

    def __call__(self, cfg, ctx, sums, velocity, density, pressure) -> WallState:
        return self.combine(cfg, ctx, sums, velocity, density, pressure)


# Each wall model is one combination of per-particle arrays, ``*_wall(cfg, ctx, sums,
# velocity, density, pressure) -> WallState``, where ``sums`` are the fluid sums of every
# wall row (:func:`wall_sums`; None for the models that need none). Both backends call the
# same combination: the NumPy pass below gathers the sums with np.bincount, the compiled
# backend with its own loop (sphval.solver.fast.walls), and the registry entry
# (sphval.solver.models.WALL_MODELS) says which combination runs and whether it needs sums.
def continuity_wall(cfg, ctx, sums, velocity, density, pressure) -> WallState:
    """Dynamic wall: density by continuity eq. (10) (evolved by the integrator), pressure by
    EOS (15) of it, as for the fluid (``pressure`` already holds EOS (15) for every row)."""
    return WallState(pressure, density, velocity)


def fixed_hydrostatic_wall(cfg, ctx, sums, velocity, density, pressure) -> WallState:
    """Wall pressure = the initial hydrostatic field rho0 g (eta - z), never evolved; wall
    density from EOS (15) inverted."""
    nf = ctx.n_fluid
    pressure = pressure.copy()
    pressure[nf:] = ctx.hydrostatic_pressure
    density = density.copy()
    density[nf:] = density_from_pressure(ctx.hydrostatic_pressure, cfg.rho0, cfg.sound_speed)
    return WallState(pressure, density, velocity)


def continuity_wall_pass(cfg, ctx, kernel, pg, velocity, density, pressure) -> WallState:
    """The NumPy pass of :func:`continuity_wall`."""
    return continuity_wall(cfg, ctx, None, velocity, density, pressure)


def fixed_hydrostatic_wall_pass(cfg, ctx, kernel, pg, velocity, density, pressure) -> WallState:
    """The NumPy pass of :func:`fixed_hydrostatic_wall`."""
    return fixed_hydrostatic_wall(cfg, ctx, None, velocity, density, pressure)


def adami_wall_pass(cfg, ctx, kernel, pg, velocity, density, pressure) -> WallState:
    """Adami, Hu & Adams (2012), eqs. (22)-(23), (27)-(28): wall pressure extrapolated from
    the fluid with the gravity and wall-acceleration term, density from EOS (15) inverted,
    velocity mirrored for no-slip (2 v_w - u~_w) for the viscous and strain-rate terms."""
    return adami_from_sums(cfg, ctx, wall_sums(cfg, ctx, kernel, pg, velocity, density, pressure),
                           velocity, density, pressure)


def wall_sums(cfg, ctx, kernel, pg, velocity, density, pressure):
    """The sums over each wall particle's fluid neighbours f that the Adami wall and the
    free-slip rows need: (sum_f W_wf, sum_f p_f W_wf, per component sum_f (r_w - r_f) rho_f
    W_wf, per component sum_f v_f W_wf), arrays over the wall rows (0 for a wall without
    fluid neighbours). The compiled backend gathers the same sums
    (:func:`sphval.solver.fast.walls.wall_sums`) and hands them to the functions below."""
    nf = ctx.n_fluid
    nw = len(density) - nf
    fw = np.flatnonzero(pg.j >= nf)  # fluid-wall pairs: i fluid (i < j), j wall
    f, w_idx = pg.i[fw], pg.j[fw] - nf
    wgt = kernel.w(np.sqrt(pg.r2[fw]), cfg.h)
    rho_w = density[f] * wgt
    sum_w = np.bincount(w_idx, wgt, nw)
    sum_p = np.bincount(w_idx, pressure[f] * wgt, nw)
    # r_w - r_f = -(r_f - r_w) = -rij
    sum_r = [np.bincount(w_idx, -pg.rij[d][fw] * rho_w, nw) for d in range(cfg.dim)]
    sum_u = [np.bincount(w_idx, velocity[d][f] * wgt, nw) for d in range(cfg.dim)]
    return sum_w, sum_p, sum_r, sum_u


def adami_free_slip_wall_pass(cfg, ctx, kernel, pg, velocity, density, pressure) -> WallState:
    """Adami et al. (2012) eqs. (27)-(28) for the wall's pressure and density, with the wall
    free-slip in the viscous and strain-rate terms (u_w = u~_w; module docstring)."""
    return adami_free_slip_from_sums(
        cfg, ctx, wall_sums(cfg, ctx, kernel, pg, velocity, density, pressure),
        velocity, density, pressure)


def adami_free_slip_from_sums(cfg, ctx, sums, velocity, density, pressure) -> WallState:
    """:func:`adami_from_sums` with u_w = u~_w = sum_f v_f W_wf / sum_f W_wf in place of the
    no-slip mirror 2 v_w - u~_w (v_w where the wall has no fluid neighbour)."""
    return adami_from_sums(cfg, ctx, sums, velocity, density, pressure, no_slip=False)


def adami_free_slip_bed_wall_pass(cfg, ctx, kernel, pg, velocity, density, pressure) -> WallState:
    """Adami et al. (2012) eqs. (27)-(28) for the wall's pressure and density; the bed
    free-slip (u_w = u~_w), every other wall no-slip (u_w = 2 v_w - u~_w) in the viscous and
    strain-rate terms (module docstring)."""
    return adami_free_slip_bed_from_sums(
        cfg, ctx, wall_sums(cfg, ctx, kernel, pg, velocity, density, pressure),
        velocity, density, pressure)


def adami_free_slip_bed_from_sums(cfg, ctx, sums, velocity, density, pressure) -> WallState:
    """:func:`adami_from_sums` with the no-slip mirror on every wall row but the bed's
    (``ctx.bed``), which take u_w = u~_w."""
    no_slip = np.ones(len(density) - ctx.n_fluid, dtype=bool)
    if ctx.bed is not None:
        no_slip[ctx.bed] = False
    return adami_from_sums(cfg, ctx, sums, velocity, density, pressure, no_slip=no_slip)


def adami_log_law_bed_wall_pass(cfg, ctx, kernel, pg, velocity, density, pressure) -> WallState:
    """The wall state of ``adami-log-law-bed``: that of :func:`adami_free_slip_bed_wall_pass`
    (the bed's friction is not in the SPH terms but a traction, added after the force pass:
    :func:`sphval.solver.rhs.bed_friction_term`)."""
    return adami_free_slip_bed_wall_pass(cfg, ctx, kernel, pg, velocity, density, pressure)


LOG_LAW_BED = WallLaw(adami_free_slip_bed_from_sums, bed_acceleration)


def bed_rows(wall_position: np.ndarray, wall_kind: np.ndarray, geom: TankGeometry,
             tank_kind: int) -> np.ndarray:
    """The wall rows (index from n_fluid) of the bed: tank-wall particles (``tank_kind``)
    under the floor (z < 0) and inside the tank's horizontal extent (0 < x < length, and
    0 < y < width in 3D). The corner blocks behind an end or side wall are not bed rows."""
    inside = (wall_kind == tank_kind) & (wall_position[-1] < 0.0)
    hi = geom.interior_hi
    for k in range(geom.dim - 1):
        inside &= (wall_position[k] > 0.0) & (wall_position[k] < hi[k])
    return np.flatnonzero(inside)


def adami_from_sums(cfg, ctx, sums, velocity, density, pressure,
                    no_slip: bool | np.ndarray = True) -> WallState:
    """The per-wall algebra of Adami et al. (2012) from :func:`wall_sums`:

    * eq. (27): p_w = [sum_f p_f W_wf + sum_d (g - a_w)_d sum_f (r_w - r_f)_d rho_f W_wf]
      / sum_f W_wf, 0 where the wall has no fluid neighbour;
    * eq. (28) with the linear EOS: rho_w = EOS (15) inverted of p_w;
    * eqs. (22)-(23): u_w = 2 v_w - u~_w, u~_w = sum_f v_f W_wf / sum_f W_wf (no-slip), v_w
      where the wall has no fluid neighbour (for the viscous and strain-rate terms only);
      with ``no_slip=False`` u_w = u~_w (free slip: no relative velocity, no shear);
      ``no_slip`` a boolean array over the wall rows chooses per row."""
    sum_w, sum_p, sum_r, sum_u = sums
    nf = ctx.n_fluid
    num = sum_p
    for d in range(cfg.dim):
        body = ctx.gravity[d] - ctx.wall_acceleration[d]
        num = num + body * sum_r[d]
    has = sum_w > 0.0
    safe = np.where(has, sum_w, 1.0)
    p_wall = np.where(has, num / safe, 0.0)
    pressure = pressure.copy()
    pressure[nf:] = p_wall
    density = density.copy()
    density[nf:] = density_from_pressure(p_wall, cfg.rho0, cfg.sound_speed)
    mirrored = []
    for d in range(cfg.dim):
        u_tilde = sum_u[d] / safe
        v_w = velocity[d][nf:]
        u = np.array(velocity[d], dtype=float)
        # the mirror where no_slip (per row, or for all), else u~_w
        u[nf:] = np.where(has, np.where(no_slip, 2.0 * v_w - u_tilde, u_tilde), v_w)
        mirrored.append(u)
    return WallState(pressure, density, mirrored)


def free_slip_velocity(cfg, ctx, kernel, pg, velocity: list) -> list:
    """Free-slip rows (``ctx.free_slip``, the gate by default): their velocity in the viscous
    and strain-rate terms is the Shepard average of their fluid neighbours' velocity,
    u_w = sum_f v_f W_wf / sum_f W_wf, so they exert no shear (a lifted gate slides past the
    water without dragging it). Their position keeps the prescribed motion; in continuity (10)
    only the components along the face take this average, the one across it (x, the gate's
    normal) keeps the gate's own motion (the integrator, sphval.solver.simulation). Unchanged
    when there are no free-slip rows."""
    if ctx is None or ctx.free_slip is None or ctx.free_slip.size == 0:
        return velocity
    density = np.zeros(len(velocity[0]))  # wall_sums' density and pressure sums are unused here
    return free_slip_from_sums(ctx, wall_sums(cfg, ctx, kernel, pg, velocity, density, density),
                               velocity)


def free_slip_from_sums(ctx, sums, velocity) -> list:
    """:func:`free_slip_velocity` from :func:`wall_sums`: the free-slip rows get
    sum_f v_f W_wf / sum_f W_wf (where they have fluid neighbours); the other rows keep
    ``velocity``."""
    if ctx is None or ctx.free_slip is None or ctx.free_slip.size == 0:
        return velocity
    sum_w_all, _, _, sum_u = sums
    nf = ctx.n_fluid
    sum_w = sum_w_all[ctx.free_slip]
    rows = nf + ctx.free_slip
    out = []
    for d in range(len(velocity)):
        u = np.array(velocity[d], dtype=float)
        avg = sum_u[d][ctx.free_slip]
        u[rows] = np.where(sum_w > 0, avg / np.where(sum_w > 0, sum_w, 1.0), u[rows])
        out.append(u)
    return out


def clamp_non_negative(p_wall: np.ndarray) -> np.ndarray:
    """Wall pressure clamped at 0: a dummy wall whose pressure fell below 0 (fluid receding
    from it) would pull fluid onto the wall and hold it there; clamped, walls only push."""
    return np.maximum(p_wall, 0.0)


# ----------------------------------------------------------------------------- the gate
def gate_lift(cfg, t: float) -> tuple[float, float, float]:
    """The gate's prescribed lift: height z_b(t) of its bottom edge above the bed [m], its
    speed [m/s] and acceleration [m/s^2].

    ``constant-speed``: z = V t; ``constant-acceleration``: z = a t^2 / 2 (from rest);
    ``polynomial``: z = sum_k c_k t^k, k = 1, 2, ... (``gate_coefficients`` = c_1, c_2, ...).
    """
    if cfg.gate == "constant-speed":
        return cfg.gate_speed * t, cfg.gate_speed, 0.0
    if cfg.gate == "constant-acceleration":
        a = cfg.gate_acceleration
        return 0.5 * a * t * t, a * t, a
    if cfg.gate == "polynomial":
        z = v = a = 0.0
        for k, c in enumerate(cfg.gate_coefficients, start=1):
            z += c * t**k
            v += k * c * t ** (k - 1)
            a += k * (k - 1) * c * t ** (k - 2) if k >= 2 else 0.0
        return z, v, a
    return 0.0, 0.0, 0.0


def gate_is_clear(cfg, z_bottom: float, position, n_fluid: int, support: float) -> bool:
    """True once the gate's bottom edge is a kernel support above every fluid particle."""
    top = float(position[-1][:n_fluid].max(initial=0.0))
    return z_bottom > top + support * cfg.h


def reflect_gate(position, velocity, n_fluid: int, x0: float, x1: float, z_bottom: float,
                 lift_speed: float) -> int:
    """Send fluid particles that entered the gate slab x0 < x < x1, z > z_bottom back out
    through the face they penetrated least: the upstream or downstream face (normal velocity
    reversed) or the gate's bottom edge (mirrored in the moving plane: w -> 2 V - w)."""
    x = position[0][:n_fluid]
    z = position[-1][:n_fluid]
    inside = np.flatnonzero((x > x0) & (x < x1) & (z > z_bottom))
    if inside.size == 0:
        return 0
    depths = np.stack([x[inside] - x0, x1 - x[inside], z[inside] - z_bottom])
    face = np.argmin(depths, axis=0)
    for f, plane in ((0, x0), (1, x1)):
        sel = inside[face == f]
        position[0][sel] = 2.0 * plane - position[0][sel]
        velocity[0][sel] = -velocity[0][sel]
    sel = inside[face == 2]
    position[-1][sel] = 2.0 * z_bottom - position[-1][sel]
    velocity[-1][sel] = 2.0 * lift_speed - velocity[-1][sel]
    return int(inside.size)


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
        faces = []
        for d in range(geom.dim - 1):
            faces.append(pos[d, inside] - box.lo[d])  # through the low face
            faces.append(box.hi[d] - pos[d, inside])  # through the high face
        if box.hi[-1] < geom.wall_height:
            faces.append(np.full(inside.size, np.inf))  # no exit through the floor
            faces.append(box.hi[-1] - pos[-1, inside])  # through the top face
        depths = np.stack(faces)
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

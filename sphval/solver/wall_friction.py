"""A wall-friction law for the bed: the smooth-wall law of the wall, applied as a traction.

Why (docs/results.md, "The plateau"): with Adami walls the bed's slip condition sets
Lobovsky's post-impact plateau. The no-slip mirror (u_w = 2 v_w - u~_w) puts the whole
wall-to-fluid velocity jump into one particle spacing, where the laminar and Smagorinsky
terms read it as a shear that grows as dx shrinks; a free-slip bed has no friction at
all. A dam-break surge over a smooth bed is a turbulent boundary layer far thinner than
any dx these runs afford, whose wall shear stress the law of the wall gives from the
velocity U at a distance y from the wall, whatever y is inside the layer:

    viscous sublayer (y+ = y u_tau / nu < 11.53):  U / u_tau = y+,
    log layer:                                     U / u_tau = ln(E y+) / kappa,

kappa = 0.41 and E = 9.8 for a smooth wall (Launder & Spalding 1974, the standard wall
function of RANS and LES codes); tau_w = rho u_tau^2. No constant here was fitted to
any run. The switch at y+ = 11.53 is where the two branches meet (y+ = ln(E y+) / kappa
for these constants), so the law is continuous.

How it enters the scheme (wall model ``adami-log-law-bed``, :mod:`sphval.solver.walls`):
the bed is free-slip in the viscous and strain-rate terms, as ``adami-free-slip-bed``,
so the SPH terms carry no bed shear; instead each bed-surface wall particle b (the top
layer of the bed's dummy particles, area A_b = dx^(d-1)) passes the traction
-tau_w A_b t (t the fluid's tangential direction) to its fluid neighbours a in proportion
to V_a W_ab, normalised by sum_f V_f W_bf:

    dU_a/dt += -u_tau(a)^2 t_a S_a,   S_a = (1/dx) sum_b W_ab / sum_f W_bf,

with V = dx^d and u_tau(a) from a's own velocity and its height above the bed, so the
total force on a fluid at uniform u_tau is -tau_w times the wetted bed area, the same at
every dx. Both backends call the elementwise functions below; only the sums S_a are
gathered by each (``np.bincount`` here, a compiled loop in sphval.solver.fast.walls).
"""

from __future__ import annotations

import numpy as np

KAPPA = 0.41  # von Karman constant
LOG_LAW_E = 9.8  # smooth-wall roughness constant E of U+ = ln(E y+) / kappa
Y_PLUS_SUBLAYER = 11.5301074  # y+ where U+ = y+ meets U+ = ln(E y+) / kappa (E, kappa above)
LOG_LAW_ITERATIONS = 12  # fixed-point steps (a contraction by ~1/ln(E y+) < 0.2 each)


def friction_velocity_squared(speed, y, nu):
    """u_tau^2 = tau_w / rho [m^2/s^2] of the smooth-wall law of the wall (module
    docstring) for the speed ``speed`` = |U| [m/s] parallel to the wall at the height
    ``y`` [m] above it, kinematic viscosity ``nu`` [m^2/s]. Elementwise; 0 where the speed
    is 0.

    Sublayer where sqrt(U y / nu) < 11.53 (then u_tau^2 = nu U / y exactly); else the log
    law solved by a fixed number of fixed-point steps u_tau <- kappa U / ln(E y u_tau / nu)
    from the sublayer's value clipped to the log layer (a fixed count, so that both
    backends do the same arithmetic)."""
    speed = np.asarray(speed, dtype=float)
    y = np.asarray(y, dtype=float)
    laminar = nu * speed / y  # u_tau^2 if the point lies in the viscous sublayer
    y_plus_lam = np.sqrt(laminar) * y / nu
    in_log = y_plus_lam >= Y_PLUS_SUBLAYER
    u_tau = np.maximum(np.sqrt(laminar), Y_PLUS_SUBLAYER * nu / y)
    for _ in range(LOG_LAW_ITERATIONS):
        u_tau = KAPPA * speed / np.log(LOG_LAW_E * y * np.maximum(u_tau, 1e-300) / nu)
    return np.where(in_log, u_tau * u_tau, laminar)


def bed_traction(u_tau2, weight, tangential) -> list:
    """The bed's traction per unit mass on each fluid particle [m/s^2], per component:
    -u_tau^2 S_a t_a, with ``weight`` = S_a [1/m] (the bed-surface Shepard sums,
    module docstring) and t_a = U_t / |U_t| the direction of ``tangential`` (a list of the
    components parallel to the bed); 0 where U_t = 0."""
    speed = np.sqrt(sum(u * u for u in tangential))
    scale = np.where(speed > 0.0, u_tau2 * weight / np.where(speed > 0.0, speed, 1.0), 0.0)
    return [-scale * u for u in tangential]


def bed_surface_rows(wall_position: np.ndarray, bed: np.ndarray | None, dx: float) -> np.ndarray:
    """The bed rows (index from n_fluid) of the top layer of dummy particles, z > -dx (at
    z = -dx/2): each stands for the bed area dx^(d-1) above it."""
    if bed is None or bed.size == 0:
        return np.zeros(0, dtype=np.int64)
    return bed[wall_position[-1][bed] > -dx]


def bed_acceleration(cfg, position, velocity, n_fluid: int, weight) -> list:
    """dU/dt of the bed friction on the fluid rows [m/s^2], per dimension (n_fluid,) (the
    vertical component 0): :func:`friction_velocity_squared` at each fluid particle's own
    speed along the bed and height above it (z, the bed at z = 0, kept >= 1e-3 dx), times
    :func:`bed_traction` with its weight S_a. Only the particles with bed-surface neighbours
    (S_a > 0, a few layers above the bed) are evaluated; the others get no traction."""
    nu = cfg.viscosity / cfg.rho0
    near = np.flatnonzero(weight > 0.0)
    tangential = [np.asarray(velocity[d][near], dtype=float) for d in range(cfg.dim - 1)]
    speed = np.sqrt(sum(u * u for u in tangential))
    height = np.maximum(position[-1][near], 1e-3 * cfg.dx)
    u_tau2 = friction_velocity_squared(speed, height, nu)
    acc = [np.zeros(n_fluid) for _ in range(cfg.dim)]
    for d, a in enumerate(bed_traction(u_tau2, weight[near], tangential)):
        acc[d][near] = a
    return acc


def bed_weights_from_pairs(cfg, n_fluid: int, kernel, pg, surface: np.ndarray,
                           sum_w: np.ndarray) -> np.ndarray:
    """S_a = (1/dx) sum_b W_ab / sum_f W_bf over the bed-surface rows b (``surface``,
    index from n_fluid) of the fluid-wall pairs of ``pg``, with ``sum_w`` the walls'
    Shepard sums (:func:`sphval.solver.walls.wall_sums`); the NumPy reference of
    :func:`sphval.solver.fast.walls.bed_weights`."""
    nw = len(sum_w)
    is_surface = np.zeros(nw, dtype=bool)
    is_surface[surface] = True
    fw = np.flatnonzero(pg.j >= n_fluid)
    w_idx = pg.j[fw] - n_fluid
    keep = fw[is_surface[w_idx]]
    w_keep = pg.j[keep] - n_fluid
    wgt = kernel.w(np.sqrt(pg.r2[keep]), cfg.h)
    share = wgt / np.where(sum_w[w_keep] > 0.0, sum_w[w_keep], 1.0)
    return np.bincount(pg.i[keep], share, n_fluid) / cfg.dx

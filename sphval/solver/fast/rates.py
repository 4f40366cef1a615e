"""The fused per-particle gather loops of the Numba backend: one pass per barrier.

Each pass is a parallel loop over particles; particle a sums the pair terms of
:mod:`sphval.solver.fast.terms` (the reference's own
elementwise functions, compiled) over its own CSR row in a fixed order, so there are no
atomics, no races, and the result does not depend on the number of threads (tested bit
for bit). A pass writes only particle a's entries.

*Chunks.* Each pass is one parallel region: a ``prange`` over ``n_workers`` workers (the
caller passes the thread count; reading it inside would stop Numba caching the code), each
taking chunks of rows one at a time from a shared counter until none is left
(:mod:`.schedule`: ``bounds`` are the chunks' row boundaries, balanced on neighbour slots,
several per thread). The passes write their results straight to the original particle order
(``out[order[a]]``), and one gather copies every input of a force pass to the internal order,
so a step has few parallel regions: each region wakes the idle threads, which spin a bounded
while and then sleep between regions (:mod:`sphval.solver.fast`). Which worker runs a chunk
does not change any number.

* :func:`density_pass` - eq. (10) plus the optional delta-SPH term, on the geometry of the
  last force pass and the velocity the integrator passes in
  (:func:`sphval.solver.rhs.density_rate`);
* :func:`strain_pass` - the difference-form strain rate S, then at the same particle the
  closure: nu_t (eq. (6)), Yoshizawa k and R/rho (eq. (5)) (:mod:`sphval.solver.turbulence`);
* :func:`force_pass` - eqs. (11), (12), (13) (and artificial viscosity), summed into
  eq. (14), gravity last (:func:`sphval.solver.rhs.compute_rates`).

The kernel factor F_ab is evaluated once per step, by the first pass on a geometry (strain,
or force without turbulence). That pass walks the full rows of the neighbour list (every
neighbour within the search radius, skin included), drops the slots outside the kernel
support (r^2 >= reach^2: the pairs the NumPy reference drops in ``pair_geometry``) and
writes each row's in-support neighbours and their F, compacted, at the row's start
(``nbr_in``, ``F_pairs``, ``len_in``). The other passes on the same positions - the force
pass and the next step's density pass - walk only those (``have_F``), as the NumPy
reference reuses its PairGeometry: about a sixth fewer slots than the full rows, and the
order within a row, hence every sum, is unchanged. ``have_F``/``store_F`` say which a
pass does.

Per-particle inputs (pressure over rho^2, velocity, density, R/rho) are arrays computed
*before* a pass, for fluid and wall particles alike: a wall model that sets the walls'
pressure or velocity in its own pass plugs in without touching these loops.

``dim_tag`` is a tuple of ``dim`` zeros. Numba compiles one machine-code version of a
function per argument type, and a tuple's length is part of its type: each pass is compiled
once for 2D and once for 3D with ``dim = len(dim_tag)`` a constant, so the z-component
branches vanish from the 2D loops (the 2D force pass ~12 % faster than with ``dim`` read
from the array's shape, interleaved A/B; the results are bit-identical).

Arrays are (dim, N) in the internal (cell-sorted) order. The NumPy reference multiplies a
uniform mass or volume after summing (``PairWeights``); these loops do the same
(``uniform_*`` flags), so both backends differ only in the order of each particle's sum.
"""

from __future__ import annotations

from numba import njit, prange

from .schedule import next_chunk
from .slots import (
    continuity_row,
    continuity_slot,
    row_origin,
    strain_closure,
    strain_slot,
    visit_slot,
)
from .terms import (
    artificial_viscosity_pair,
    laminar_viscosity_pair,
    pressure_pair,
    reynolds_stress_pair,
)


@njit(cache=True, error_model="numpy", parallel=True)
def density_pass(row_start, row_len, nbr, X, U, rho, mass, volume, uniform_mass, n_fluid, kid,
                 kc, reach2, dd_code, dd_args, order, out, F_pairs, nbr_in, len_in, have_F,
                 store_F, dim_tag, bounds, counter, n_workers):
    """d rho_a/dt = sum_b m_b U_ab . grad_a W_ab (eq. (10)) [+ sum_b V_b psi_ab, fluid-fluid],
    written to ``out`` in the original order (``out[order[a]]``). ``dd_code`` is the density
    diffusion entry's compiled code (0: none) and ``dd_args`` = (delta, c, h, rho0, g) its
    parameters (:func:`sphval.solver.fast.terms.density_diffusion_term`)."""
    dim = len(dim_tag)  # a compile-time constant (module docstring)
    m0 = mass[0]
    use_delta = dd_code != 0
    # one parallel region; its workers take chunks of rows from ``counter`` (module
    # docstring: chunks)
    counter[0] = 0
    n_chunks = bounds.shape[0] - 1
    for _ in prange(n_workers):
        c = next_chunk(counter)
        while c < n_chunks:
            for a in range(bounds[c], bounds[c + 1]):
                xa0, xa1, xa2, ua0, ua1, ua2 = row_origin(X, U, a, dim)
                rho_a = rho[a]
                fluid_a = a < n_fluid
                s = 0.0
                start = row_start[a]
                k = start
                for m in range(start, start + row_len[a]):
                    b, r0, r1, r2c, rr, F, inside, k = visit_slot(
                        X, xa0, xa1, xa2, nbr, m, dim, kid, kc, reach2, F_pairs, have_F, store_F,
                        nbr_in, k)
                    if not inside:
                        continue  # a skin slot: outside the support, the reference drops it
                    s = continuity_slot(s, U, ua0, ua1, ua2, b, r0, r1, r2c, rr, F, dim,
                                        use_delta, fluid_a, n_fluid, uniform_mass, m0, mass,
                                        rho_a, rho, volume, dd_code, dd_args)
                out[order[a]] = continuity_row(s, uniform_mass, use_delta, m0)
                if store_F:
                    len_in[a] = k - start
            c = next_chunk(counter)


@njit(cache=True, error_model="numpy", parallel=True)
def strain_pass(row_start, row_len, nbr, X, U, rho, volume, uniform_volume, n_fluid, kid, kc,
                reach2, cs, h, ci, k_width, R_over_rho, nu_t, F_pairs, nbr_in, len_in, have_F,
                store_F, dim_tag, bounds, counter, n_workers):
    """Strain rate S_kl = -sum_b V_b (U_ab)_(k (r_ab)_l) F at every fluid particle, then
    nu_t = (Cs h)^2 sqrt(2 S:S) (eq. (6)), k = C_I Delta^2 2 S:S (Yoshizawa; Delta =
    ``k_width``, the k closure's filter width), R = 2 nu_t S - 2/3 k I (eq. (5)), stored as
    R/rho (components (0,0), (0,1), [(0,2)], (1,1), [(1,2), (2,2)]). Wall rows are left as
    they are (zero: R is carried by fluid particles only)."""
    dim = len(dim_tag)  # a compile-time constant (module docstring)
    v0 = volume[0]
    # one parallel region; its workers take chunks of rows from ``counter`` (module
    # docstring: chunks); a wall row only stores its in-support list and F
    counter[0] = 0
    n_chunks = bounds.shape[0] - 1
    for _ in prange(n_workers):
        c = next_chunk(counter)
        while c < n_chunks:
            for a in range(bounds[c], bounds[c + 1]):
                if a >= n_fluid:
                    if store_F and not have_F:  # the in-support lists and F of a wall row
                        xa2 = X[2, a] if dim == 3 else 0.0
                        start = row_start[a]
                        k = start
                        for m in range(start, start + row_len[a]):
                            k = visit_slot(X, X[0, a], X[1, a], xa2, nbr, m, dim, kid, kc,
                                           reach2, F_pairs, False, True, nbr_in, k)[7]
                        len_in[a] = k - start
                    continue
                xa0, xa1, xa2, ua0, ua1, ua2 = row_origin(X, U, a, dim)
                S = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
                start = row_start[a]
                k = start
                for m in range(start, start + row_len[a]):
                    b, r0, r1, r2c, rr, F, inside, k = visit_slot(
                        X, xa0, xa1, xa2, nbr, m, dim, kid, kc, reach2, F_pairs, have_F, store_F,
                        nbr_in, k)
                    if not inside:
                        continue  # a skin slot: outside the support, the reference drops it
                    S = strain_slot(S, U, ua0, ua1, ua2, b, r0, r1, r2c, F, uniform_volume,
                                    volume, dim)
                if store_F:
                    len_in[a] = k - start
                strain_closure(a, S, uniform_volume, v0, cs, h, ci, k_width, rho[a], nu_t,
                               R_over_rho, dim)
            c = next_chunk(counter)


@njit(cache=True, error_model="numpy", parallel=True)
def density_strain_pass(row_start, row_len, nbr, X, U, rho, mass, volume, uniform_mass,
                        uniform_volume, n_fluid, kid, kc, reach2, dd_code, dd_args, cs, h, ci,
                        k_width, use_turb, order, out, R_over_rho, nu_t, F_pairs, nbr_in,
                        len_in, dim_tag, bounds, counter, n_workers):
    """The staggered integrator's first pass (:mod:`sphval.solver.integrators`): at each
    row, over one walk of its full neighbour row, the continuity sum (10) [+ density
    diffusion] of :func:`density_pass` into ``out`` (original order) and, at fluid rows with
    ``use_turb``, the strain rate and closure of :func:`strain_pass`; it evaluates F and
    writes the compacted in-support rows for the force pass that follows. Each sum adds the
    same terms in the same order as the single-sum passes."""
    dim = len(dim_tag)  # a compile-time constant (module docstring)
    m0 = mass[0]
    v0 = volume[0]
    use_delta = dd_code != 0
    counter[0] = 0
    n_chunks = bounds.shape[0] - 1
    for _ in prange(n_workers):
        c = next_chunk(counter)
        while c < n_chunks:
            for a in range(bounds[c], bounds[c + 1]):
                xa0, xa1, xa2, ua0, ua1, ua2 = row_origin(X, U, a, dim)
                rho_a = rho[a]
                fluid_a = a < n_fluid
                strain = use_turb and fluid_a
                s = 0.0
                S = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
                start = row_start[a]
                k = start
                for m in range(start, start + row_len[a]):
                    b, r0, r1, r2c, rr, F, inside, k = visit_slot(
                        X, xa0, xa1, xa2, nbr, m, dim, kid, kc, reach2, F_pairs, False, True,
                        nbr_in, k)
                    if not inside:
                        continue  # a skin slot: outside the support, the reference drops it
                    s = continuity_slot(s, U, ua0, ua1, ua2, b, r0, r1, r2c, rr, F, dim,
                                        use_delta, fluid_a, n_fluid, uniform_mass, m0, mass,
                                        rho_a, rho, volume, dd_code, dd_args)
                    if strain:
                        S = strain_slot(S, U, ua0, ua1, ua2, b, r0, r1, r2c, F,
                                        uniform_volume, volume, dim)
                out[order[a]] = continuity_row(s, uniform_mass, use_delta, m0)
                len_in[a] = k - start
                if strain:
                    strain_closure(a, S, uniform_volume, v0, cs, h, ci, k_width, rho_a, nu_t,
                                   R_over_rho, dim)
            c = next_chunk(counter)


@njit(cache=True, error_model="numpy", parallel=True)
def force_pass(row_start, row_len, nbr, X, U, rho, p_over_rho2, mass, uniform_mass, n_fluid,
               kid, kc, reach2, mu, h, av_code, av_alpha, sound, use_turb, R_over_rho, gravity,
               order, A, F_pairs, nbr_in, len_in, have_F, store_F, dim_tag, bounds, counter, n_workers):
    """dU_a/dt = sum_b m_b [eq. (11) + eq. (12) + eq. (13) (+ artificial viscosity)] - g,
    eq. (14), for every particle (walls too: their sum is the force the fluid exerts on
    them, which gives the force on an obstacle), written to ``A`` in the original order
    (``A[:, order[a]]``). ``av_code`` is the artificial-viscosity entry's compiled code
    (0: none, 1: Monaghan with ``av_alpha`` and sound speed ``sound``)."""
    dim = len(dim_tag)  # a compile-time constant (module docstring)
    m0 = mass[0]
    use_av = av_code == 1
    # one parallel region; its workers take chunks of rows from ``counter`` (module
    # docstring: chunks)
    counter[0] = 0
    n_chunks = bounds.shape[0] - 1
    for _ in prange(n_workers):
        c = next_chunk(counter)
        while c < n_chunks:
            for a in range(bounds[c], bounds[c + 1]):
                xa0, xa1, xa2, ua0, ua1, ua2 = row_origin(X, U, a, dim)
                rho_a = rho[a]
                pa = p_over_rho2[a]
                acc0 = 0.0
                acc1 = 0.0
                acc2 = 0.0
                start = row_start[a]
                k = start
                for m in range(start, start + row_len[a]):
                    b, r0, r1, r2c, rr, F, inside, k = visit_slot(
                        X, xa0, xa1, xa2, nbr, m, dim, kid, kc, reach2, F_pairs, have_F, store_F,
                        nbr_in, k)
                    if not inside:
                        continue  # a skin slot: outside the support, the reference drops it
                    u0 = ua0 - U[0, b]
                    u1 = ua1 - U[1, b]
                    u2 = ua2 - U[2, b] if dim == 3 else 0.0
                    rho_b = rho[b]
                    radial = pressure_pair(pa, p_over_rho2[b], F)
                    if use_av:
                        dot = u0 * r0
                        dot = dot + u1 * r1
                        if dim == 3:
                            dot = dot + u2 * r2c
                        radial = radial + artificial_viscosity_pair(dot, rho_a, rho_b, av_alpha,
                                                                    sound, h, rr, F)
                    visc = laminar_viscosity_pair(rho_a, rho_b, mu, h, rr, F)
                    q0 = radial * r0 + visc * u0
                    q1 = radial * r1 + visc * u1
                    q2 = radial * r2c + visc * u2 if dim == 3 else 0.0
                    if use_turb:
                        if dim == 2:
                            R00 = reynolds_stress_pair(R_over_rho[0, a], R_over_rho[0, b], F)
                            R01 = reynolds_stress_pair(R_over_rho[1, a], R_over_rho[1, b], F)
                            R11 = reynolds_stress_pair(R_over_rho[2, a], R_over_rho[2, b], F)
                            t0 = R00 * r0
                            t0 = t0 + R01 * r1
                            t1 = R01 * r0
                            t1 = t1 + R11 * r1
                            q0 = q0 + t0
                            q1 = q1 + t1
                        else:
                            R00 = reynolds_stress_pair(R_over_rho[0, a], R_over_rho[0, b], F)
                            R01 = reynolds_stress_pair(R_over_rho[1, a], R_over_rho[1, b], F)
                            R02 = reynolds_stress_pair(R_over_rho[2, a], R_over_rho[2, b], F)
                            R11 = reynolds_stress_pair(R_over_rho[3, a], R_over_rho[3, b], F)
                            R12 = reynolds_stress_pair(R_over_rho[4, a], R_over_rho[4, b], F)
                            R22 = reynolds_stress_pair(R_over_rho[5, a], R_over_rho[5, b], F)
                            # the accumulation order of turbulence.reynolds_stress_pair
                            t0 = R00 * r0
                            t0 = t0 + R01 * r1
                            t1 = R01 * r0
                            t0 = t0 + R02 * r2c
                            t2 = R02 * r0
                            t1 = t1 + R11 * r1
                            t1 = t1 + R12 * r2c
                            t2 = t2 + R12 * r1
                            t2 = t2 + R22 * r2c
                            q0 = q0 + t0
                            q1 = q1 + t1
                            q2 = q2 + t2
                    if uniform_mass:
                        acc0 += q0
                        acc1 += q1
                        acc2 += q2
                    else:
                        mb = mass[b]
                        acc0 += mb * q0
                        acc1 += mb * q1
                        acc2 += mb * q2
                if store_F:
                    len_in[a] = k - start
                if uniform_mass:
                    acc0 = m0 * acc0
                    acc1 = m0 * acc1
                    acc2 = m0 * acc2
                o = order[a]
                A[0, o] = acc0
                if dim == 2:
                    A[1, o] = acc1 - gravity
                else:
                    A[1, o] = acc1
                    A[2, o] = acc2 - gravity
            c = next_chunk(counter)


@njit(cache=True, error_model="numpy", parallel=True)
def gather_state(position, velocity, density, p_over_rho2, volume, order, X, U, rho, pr2, vol,
                 with_volume):
    """Internal-order copies of a force pass's inputs, in one parallel region:
    X[:, k] = position[:, order[k]], likewise velocity, density, P/rho^2 and (``with_volume``)
    the volume m/rho."""
    dim, n = position.shape
    for k in prange(n):
        o = order[k]
        for d in range(dim):
            X[d, k] = position[d, o]
            U[d, k] = velocity[d, o]
        rho[k] = density[o]
        pr2[k] = p_over_rho2[o]
        if with_volume:
            vol[k] = volume[o]


@njit(cache=True, error_model="numpy", parallel=True)
def gather_vector(src, order, out):
    dim, n = src.shape
    for k in prange(n):
        o = order[k]
        for d in range(dim):
            out[d, k] = src[d, o]


@njit(cache=True, error_model="numpy", parallel=True)
def gather_scalar(src, order, out):
    for k in prange(src.shape[0]):
        out[k] = src[order[k]]


@njit(cache=True, error_model="numpy", parallel=True)
def gather_scalars(src_a, src_b, order, out_a, out_b):
    """Two internal-order copies in one parallel region: out_x[k] = src_x[order[k]]."""
    for k in prange(src_a.shape[0]):
        o = order[k]
        out_a[k] = src_a[o]
        out_b[k] = src_b[o]

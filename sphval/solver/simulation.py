"""The time loop: kick-drift-kick leapfrog (velocity Verlet), one force evaluation per step.

Density is advanced like a position (it is the acoustic partner of the velocity):

    U^{n+1/2}   = U^n + dt/2 a^n
    rho^{n+1}   = rho^n + dt [eq. (10) at (x^n, U^{n+1/2}) + density diffusion at (x^n, rho^n)]
    x^{n+1}     = x^n + dt U^{n+1/2}       (then mirror reflection at the walls)
    a^{n+1}     = eqs. (11)-(14) at (x^{n+1}, rho^{n+1}, U^{n+1/2})
    U^{n+1}     = U^{n+1/2} + dt/2 a^{n+1}

For the acoustic pair (rho, U) this is the symplectic velocity Verlet scheme, stable up to
the CFL limit. (Advancing rho and U both with the rates of the same instant is forward
Euler for sound waves and grows a checkerboard within a few hundred steps.) The
continuity sum reuses the pair geometry of the last force pass, so each step evaluates the
kernel once. The viscous and turbulent terms see the half-step velocity U^{n+1/2}.

Walls: the wall model's pass (:mod:`sphval.solver.walls`) runs inside each force pass, before
the pair terms; its fixed inputs are built once (:func:`wall_context`). The wall model's wall
density is written back into the state after each pass (for the ``continuity`` model it is
the evolved density itself). An optional gate (``gate``) is moved to its prescribed height
after each drift (its velocity at the half step, as the fluid's), mirrors fluid back while it
stands, and is cut from the arrays (it is always last) once it is clear of the water.

Time step (``timestep = "adaptive"``, the default): the smallest of the acoustic limit
cfl h / (c + max|U|), the force limit force_cfl sqrt(h / max|a|) and the viscous limit
viscous_cfl h^2 / (mu/rho0 + max nu_t); the limit that set each step is counted.

Sanity: every step and every diagnostic row pass the physical sanity gate of
:mod:`sphval.solver.sanity` (energy budget, mass, largest speed, a fixed dt against the
limits); a run that breaks it ends as failed with the gate's reason.

Checkpoints (``checkpoints``, :mod:`sphval.solver.checkpoint`): at intervals of wall time the
whole loop state is written at the end of a step, and a run given a checkpoint's state
continues from it to the same final state, bit for bit.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

import numpy as np

from .backends import make_backend
from .cases import CASES
from .checkpoint import CheckpointError, Checkpoints, LoopState
from .config import SimConfig
from .diagnostics import sample
from .execution import Execution
from .geometry import GATE, WALL, initial_state, tank_geometry
from .kernels import make_kernel
from .models import INTEGRATORS, START
from .probes import ProbeSampler
from .sanity import SanityMonitor, stability_limits, state_maxima
from .walls import (
    WallContext,
    bed_rows,
    gate_is_clear,
    gate_lift,
    outside_count,
    reflect_gate,
    reflect_obstacles,
    reflect_tank,
)


@dataclass
class State:
    """The evolving state, owned by the integrator."""

    position: np.ndarray  # (dim, N)
    velocity: np.ndarray  # (dim, N); wall rows stay zero
    density: np.ndarray  # (N,)
    t: float = 0.0
    step: int = 0


@dataclass
class SimulationResult:
    config: SimConfig
    status: str  # "completed" or "failed"
    reason: str | None
    rows: list  # diagnostics rows
    n_fluid: int
    n_wall: int
    n_steps: int
    wall_time_s: float
    n_pair_builds: int
    dt_limit_counts: dict
    final_state: State
    mass: np.ndarray
    kind: np.ndarray
    snapshots_written: list = field(default_factory=list)
    gate_removed_at: float | None = None  # time the gate was cut from the run (None: no gate)
    execution: dict = field(default_factory=dict)  # backend, threads, jit_s (not physics)
    cpu_time_s: float = float("nan")  # process CPU time of the time loop (all threads)
    probes: ProbeSampler | None = None  # the rows of probes.csv
    sanity: dict = field(default_factory=dict)  # the sanity gate's record (sphval.solver.sanity)

    @property
    def particle_steps_per_s(self) -> float:
        n = self.n_fluid + self.n_wall
        return n * self.n_steps / self.wall_time_s if self.wall_time_s > 0 else float("nan")


def kernel_for(cfg: SimConfig):
    return make_kernel(cfg.kernel, cfg.dim, cfg.gaussian_cutoff if cfg.kernel == "gaussian" else None)


def wall_context(cfg: SimConfig, init, n: int | None = None) -> WallContext:
    """The wall models' fixed inputs: the initial hydrostatic wall pressure, the walls'
    prescribed acceleration (zero but for the gate) and the gravity vector."""
    nf = init.n_fluid
    n = init.position.shape[1] if n is None else n
    acc = [np.zeros(n - nf) for _ in range(cfg.dim)]
    slip = np.flatnonzero(init.kind[nf:n] == GATE) if cfg.gate_slip == "free-slip" else None
    bed = bed_rows(init.position[:, nf:n], init.kind[nf:n], tank_geometry(cfg), WALL)
    return WallContext(nf, init.pressure[nf:n].copy(), acc,
                       tuple([0.0] * (cfg.dim - 1) + [-cfg.gravity]), slip, bed)


def choose_dt(cfg: SimConfig, state: State, rates, n_fluid: int,
              wall_speed: float = 0.0) -> tuple[float, str]:
    """The adaptive (or fixed) time step and the name of the limit that set it.

    ``wall_speed``: the speed of a moving wall (the gate), which counts like a fluid speed
    in the acoustic limit."""
    if cfg.timestep == "fixed":
        return cfg.dt, "fixed"
    vmax, amax = state_maxima(state.velocity, rates.acceleration, n_fluid, cfg.dim)
    limits = stability_limits(cfg, max(vmax, wall_speed), amax, rates.nu_t_max)
    name = min(limits, key=limits.__getitem__)
    return limits[name], name


class Progress:
    """A one-line progress display with ETA on a terminal; silent otherwise."""

    def __init__(self, t_end: float, label: str, enabled: bool | None = None):
        self.t_end = t_end
        self.label = label
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.start = time.perf_counter()
        self.last = 0.0

    def update(self, t: float, step: int, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if not force and now - self.last < 0.5:
            return
        self.last = now
        elapsed = now - self.start
        frac = min(t / self.t_end, 1.0)
        eta = elapsed * (1 - frac) / frac if frac > 0 else float("nan")
        sys.stderr.write(f"\r{self.label}: t={t:.4f}/{self.t_end:g} s  step {step}  "
                         f"{100 * frac:5.1f}%  ETA {eta:6.0f} s ")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


def simulate(cfg: SimConfig, on_snapshot=None, progress: Progress | None = None,
             max_steps: int | None = None, execution: Execution | None = None,
             checkpoints: Checkpoints | None = None) -> SimulationResult:
    """Run ``cfg`` to ``t_end`` (or ``max_steps``); never raises on a blow-up.

    ``on_snapshot(index, state, pressure, kind)`` is called at each of ``snapshot_times``.
    ``execution`` picks the backend and threads (default: :meth:`Execution.from_env`); it
    changes the order of floating-point sums, not the equations. ``checkpoints``: where and
    how often the loop state is saved, and the state to resume from (its ``resume``).
    """
    kernel = kernel_for(cfg)
    geom = tank_geometry(cfg)
    init = initial_state(cfg)
    nf = init.n_fluid
    n = init.position.shape[1]
    mass = init.mass
    kind = init.kind
    state = State(init.position.copy(), np.zeros_like(init.position), init.density.copy())
    walls = wall_context(cfg, init)
    # the gate: its particles are the last ones; n_fixed = fluid + fixed walls
    gate = np.flatnonzero(kind == GATE)
    n_fixed = n - gate.size
    gate_z0 = state.position[-1][gate].copy()
    gate_x = (cfg.column_width, cfg.column_width + cfg.wall_layers * cfg.dx)
    gate_removed_at = None
    if gate.size:
        _, _, a0 = gate_lift(cfg, 0.0)
        walls.wall_acceleration[-1][gate - nf] = a0
    execution = execution or Execution.from_env()
    resume = checkpoints.resume if checkpoints is not None else None
    if resume is not None:  # the loop state of a checkpoint (sphval.solver.checkpoint)
        walls, gate, n_fixed, mass, kind = (resume.walls, resume.gate, resume.n_fixed,
                                            resume.mass, resume.kind)
        gate_removed_at = resume.gate_removed_at
    backend = make_backend(cfg, kernel, mass, nf, execution, walls=walls, n_fixed=n_fixed)
    integrator = INTEGRATORS[cfg.integrator].extra  # the step's hooks (sphval.solver.integrators)
    start = START[cfg.start].extra  # damp(...) after each step (sphval.solver.start)
    if resume is None:
        pairs = backend.build_pairs(state.position)
        rates = backend.compute_rates(pairs, state.position, state.velocity, state.density)
        state.density[nf:] = rates.density[nf:]
        probes = ProbeSampler(cfg, geom, kernel, mass)
        # the physical sanity gate (sphval.solver.sanity): energy, mass, speed, fixed dt
        sanity = SanityMonitor(cfg, CASES[cfg.case].sanity, state, rates, mass, kind, nf)
    else:
        state, pairs, rates = _resume_pass(resume, backend)
        probes, sanity = resume.probes, resume.sanity

    rows = []
    reflections = 0
    dt, dt_limit = choose_dt(cfg, state, rates, nf)
    counts: dict[str, int] = {}
    snap_times = sorted(cfg.snapshot_times)
    snap_next = 0
    next_sample = 0.0
    status, reason = "completed", None
    backend.clock.reset()  # the profile covers the time loop only, as wall_time_s does
    t0 = time.perf_counter()
    c0 = time.process_time()
    eps_t = 1e-9 * cfg.t_end
    if resume is not None:  # the bookkeeping goes on; the clocks count every segment
        rows, reflections, counts = resume.rows, resume.reflections, resume.counts
        dt, dt_limit, snap_next, next_sample = (resume.dt, resume.dt_limit, resume.snap_next,
                                                resume.next_sample)
        t0, c0 = t0 - resume.wall_s, c0 - resume.cpu_s
        backend.clock.seconds.update(resume.phase_s)

    def record():
        rows.append(sample(cfg, kernel, geom, pairs, state, rates, mass, kind, nf, reflections, dt,
                           dt_limit, outside_count(state.position, nf, geom)))
        sanity.check_row(rows[-1])

    def snapshots():
        nonlocal snap_next
        while snap_next < len(snap_times) and state.t >= snap_times[snap_next] - eps_t:
            if on_snapshot is not None:
                on_snapshot(snap_next, state, rates.pressure, kind)
            snap_next += 1

    if resume is None:
        record()
        next_sample += cfg.sample_interval
        snapshots()
    while state.t < cfg.t_end - eps_t:
        if max_steps is not None and state.step >= max_steps:
            break
        dt, dt_limit = choose_dt(cfg, state, rates, nf,
                                 abs(gate_lift(cfg, state.t)[1]) if gate.size else 0.0)
        if state.t + dt > cfg.t_end:
            dt, dt_limit = cfg.t_end - state.t, "output"
        counts[dt_limit] = counts.get(dt_limit, 0) + 1
        probes.observe(state.t, dt, state.position, state.density, rates.pressure, kind,
                       rates.acceleration)
        half = 0.5 * dt
        pos, vel, rho = state.position, state.velocity, state.density
        for d in range(cfg.dim):  # kick (fluid only: walls are fixed)
            vel[d][:nf] += half * rates.acceleration[d][:nf]
        if gate.size:  # the gate's velocity at the half step, as the fluid's
            vel[-1][gate] = gate_lift(cfg, state.t + half)[1]
            if walls.free_slip is not None:  # a free-slip gate slides: continuity (10) sees
                # its neighbours' mean velocity along its face (z, and y in 3D) and its own
                # motion across it (x: the gate does not move in x, so 0)
                for d in range(1, cfg.dim):
                    vel[d][gate] = rates.velocity[d][gate]
        integrator.density_before_drift(backend, rates, vel, rho, dt)
        for d in range(cfg.dim):  # drift
            pos[d][:nf] += dt * vel[d][:nf]
        reflections += reflect_tank(pos, vel, nf, geom)
        if geom.obstacles:
            reflections += reflect_obstacles(pos, vel, nf, geom)
        if gate.size:
            z_b, v_b, a_b = gate_lift(cfg, state.t + dt)
            pos[-1][gate] = gate_z0 + z_b
            walls.wall_acceleration[-1][gate - nf] = a_b
            reflections += reflect_gate(pos, vel, nf, *gate_x, z_b, v_b)
            if gate_is_clear(cfg, z_b, pos, nf, kernel.support):
                # removed: cut the gate's rows (they are the last ones) and rebuild the pairs
                state.position = pos = np.ascontiguousarray(pos[:, :n_fixed])
                state.velocity = vel = np.ascontiguousarray(vel[:, :n_fixed])
                state.density = rho = rho[:n_fixed].copy()
                mass, kind = mass[:n_fixed], kind[:n_fixed]
                walls = wall_context(cfg, init, n_fixed)
                backend.remove_gate(mass, walls)
                probes.mass = mass
                gate = gate[:0]
                gate_removed_at = state.t + dt
                pairs = backend.build_pairs(pos, pairs)
        if backend.needs_rebuild(pairs, pos):
            pairs = backend.build_pairs(pos, pairs)
        keep = (checkpoints is not None and dt_limit != "output"
                and checkpoints.due(state.step + 1))
        pass_in = (vel.copy(), rho.copy()) if keep else None  # a checkpoint redoes this pass
        rates = integrator.rates_after_drift(backend, pairs, pos, vel, rho, dt)
        rho[nf:] = rates.density[nf:]
        for d in range(cfg.dim):  # second kick
            vel[d][:nf] += half * rates.acceleration[d][:nf]
        # the start model (sphval.solver.start): a damped start's work enters the budget
        sanity.add_work(-start.damp(cfg, state.t, dt, vel, mass, nf))
        state.t += dt
        state.step += 1

        bad = _blow_up(cfg, state, nf)
        if bad or sanity.after_step(dt, state, rates, mass, kind):
            status, reason = ("failed", f"step {state.step}, t = {state.t:.6g} s: {bad}" if bad
                              else sanity.failure)
            record()
            break
        if state.t >= next_sample - eps_t:
            record()
            next_sample += cfg.sample_interval
        snapshots()
        if progress is not None:
            progress.update(state.t, state.step)
        if pass_in is not None and checkpoints is not None:
            checkpoints.save(LoopState(
                state, mass, kind, walls, gate, n_fixed, gate_removed_at,
                pairs.position_at_build, pairs.n_builds, *pass_in,
                np.asarray(rates.acceleration), rates.pressure, rates.density,
                rates.nu_t_max, probes, sanity, rows, reflections, counts, dt, dt_limit,
                snap_next, next_sample, time.perf_counter() - t0, time.process_time() - c0,
                dict(backend.clock.seconds), backend.name))
    if status == "completed" and rows[-1]["step"] != state.step:
        record()
    if status == "completed" and sanity.failure:  # a row's check failed (sanity gate)
        status, reason = "failed", sanity.failure
    probes.finish(state.t, state.position, state.density, rates.pressure, kind)
    if progress is not None:
        progress.update(state.t, state.step, force=True)
        progress.close()
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    return SimulationResult(cfg, status, reason, rows, nf, n - nf, state.step, wall,
                            pairs.n_builds, counts, state, mass, kind,
                            gate_removed_at=gate_removed_at,
                            execution={**execution.to_dict(), "threads": backend.threads,
                                       "jit_s": backend.jit_s,
                                       # the sources the compiled loops inline, hashed
                                       # (the Numba cache's key; sphval.solver.fast.source_key)
                                       **({"source_key": _compiled_source_key()}
                                          if backend.name == "numba" else {}),
                                       # threading layer and idle-wait settings (speed only)
                                       **({"threading": backend.threading}
                                          if backend.threading else {}),
                                       # wall seconds of the time loop per phase (profile)
                                       "phase_s": {k: round(v, 6) for k, v in
                                                   backend.clock.seconds.items()},
                                       **({"backend": backend.name,
                                           "fallback": backend.fallback}
                                          if getattr(backend, "fallback", None) else {}),
                                       **({"checkpoints": checkpoints.record()}
                                          if checkpoints is not None else {})},
                            cpu_time_s=cpu, probes=probes, sanity=sanity.record())


def _resume_pass(resume: LoopState, backend):
    """(state, pairs, rates) to continue ``resume``: the neighbour list rebuilt where it
    was built, and the last force pass evaluated again on its inputs, into the arrays that
    then take the end-of-step velocity and density (what the rates share with their inputs
    is shared as in the uninterrupted run). Its outputs must equal the checkpoint's."""
    if backend.name != resume.backend:
        raise CheckpointError(f"the checkpoint was written by the {resume.backend} backend, "
                              f"this run uses {backend.name}")
    end = resume.state
    if resume.gate.size == 0 and resume.gate_removed_at is not None:
        backend.remove_gate(resume.mass, resume.walls)
    pairs = backend.build_pairs(resume.position_at_build)
    pairs.n_builds = resume.n_builds
    vel, rho = resume.pass_velocity, resume.pass_density
    integrator = INTEGRATORS[backend.cfg.integrator].extra
    rates = integrator.rates_after_drift(backend, pairs, end.position, vel, rho, resume.dt)
    vel[...] = end.velocity
    rho[...] = end.density
    same = (np.array_equal(np.asarray(rates.acceleration), resume.acceleration, equal_nan=True)
            and np.array_equal(rates.pressure, resume.pressure, equal_nan=True)
            and np.array_equal(rates.density, resume.rate_density, equal_nan=True)
            and rates.nu_t_max == resume.nu_t_max)
    if not same:
        raise CheckpointError("the checkpoint's last force pass does not come out the same "
                              "when evaluated again; it cannot be resumed bit for bit")
    return State(end.position, vel, rho, end.t, end.step), pairs, rates


def _compiled_source_key() -> str:
    from .fast.source_key import source_key

    return source_key()


def _blow_up(cfg: SimConfig, state: State, nf: int) -> str | None:
    """A message when the state is not finite or the density error passed its bound."""
    rho = state.density
    if not np.all(np.isfinite(rho)) or not all(np.all(np.isfinite(v[:nf])) for v in state.velocity):
        return "non-finite density or velocity (NaN/inf)"
    err = float(np.max(np.abs(rho[:nf] / cfg.rho0 - 1.0)))
    if err > cfg.density_error_limit:
        return (f"density error max|rho/rho0 - 1| = {err:.3g} exceeds density_error_limit = "
                f"{cfg.density_error_limit:g}")
    return None

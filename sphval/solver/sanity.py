"""The physical sanity gate: a run that breaks what the physics allows is failed, not completed.

The gate watches six things on every run and records each with its margin in
``meta.json`` (``sanity``). Its bounds are declared per case (:class:`SanityBounds`, the
``sanity`` field of :class:`sphval.solver.cases.Case`), each with the reason for its value.

Energy budget
    E(t) = KE + PE of the fluid, KE = sum_a m_a |U_a|^2 / 2, PE = g sum_a m_a z_a (z from the
    bed). Nothing in the tank adds energy but the gate: fixed walls have U = 0 and do no
    work, viscosity, turbulence and density diffusion only remove it. The gate's work on the
    fluid is W(t) = -int sum_b m_b (a_b,z + g) V_b dt over its wall particles b, where
    m_b (a_b + g) is the pair force the fluid exerts on particle b (the force pass sums it
    for wall rows too) and V_b its prescribed lift speed; it is integrated per step with the
    trapezoidal rule. The gate fails a run whose excess
    (E(t) - E(0) - W(t)) / E(0) exceeds ``energy_gain`` at a diagnostic sample.

Mass
    Every particle keeps its mass, so the fluid's mass changes only by particles that left
    the domain (outside the tank box or inside an obstacle, ``escaped`` of the diagnostics).
    The lost fraction escaped / n_fluid must not exceed ``mass_loss``.

Largest speed
    A dam break converts potential energy into motion: the front of the ideal dam break
    moves at 2 sqrt(g H) (Ritter 1892), and a particle falling the whole depth H reaches
    sqrt(2 g H). max |U| over the fluid must stay below ``speed_factor`` sqrt(2 g H), H the
    highest initial water surface.

Mach number
    A weakly compressible scheme is incompressible only where the flow is slow against the
    numerical sound speed c: its density varies by about Ma^2 = (|U| / c)^2 (Monaghan 1994,
    "Simulating free surface flows with SPH", sec. 3). max |U| / c over the fluid must stay
    at most ``mach_limit``: a run whose c is below the flow's speed is compressible flow,
    not the dam break the case describes, and is failed, whatever its density error.

Density error
    max |rho/rho0 - 1| over the fluid, the compressibility the scheme actually shows, against
    the run's ``density_error_limit`` (a configuration field: the integrator stops a run at
    the step that passes it; the gate checks it at every diagnostic sample and records the
    margin, as for the other checks).

Time step
    The stability limits of the leapfrog (:func:`stability_limits`): acoustic
    cfl h / (c + max|U|), force force_cfl sqrt(h / max|a|), viscous
    viscous_cfl h^2 / (mu/rho0 + max nu_t). A fixed dt is checked before the run against
    the limits of the flow it will meet (:func:`fixed_dt_problem`: speed 2 sqrt(g H),
    acceleration g, nu_t = 0) and, during the run, at every step against the limits of the
    state the step starts from; a step whose dt exceeds a limit times ``dt_factor`` fails
    the run. An adaptive dt is the smallest limit by construction.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .eos import flow_speed_scale, mach_number, water_depth
from .geometry import GATE


@dataclass(frozen=True)
class SanityBounds:
    """What a case's run may do before the sanity gate fails it, with the reasons."""

    energy_gain: float = 0.05  # allowed (E - E0 - W) / E0
    energy_reason: str = (
        "only a gate adds energy; the budget counts mechanical energy, not the elastic energy "
        "of the compressed start and of the dynamic wall particles: measured excess <= 0.15 % "
        "without a gate, up to 2.0 % with a gate at dx = 0.01 (0.03 % at dx = 0.0025); "
        "docs/sanity.md")
    speed_factor: float = 2.5  # max |U| <= speed_factor sqrt(2 g H)
    speed_reason: str = (
        "the Ritter front speed 2 sqrt(g H) is 1.41 sqrt(2 g H); run-up and jets at walls and "
        "obstacles go faster: measured up to 1.68 sqrt(2 g H) (dry-bed-2); docs/sanity.md")
    mass_loss: float = 0.0  # allowed fraction of fluid particles outside the domain
    mass_reason: str = ("mirror reflection keeps every particle in the tank: one that "
                        "stays outside is a lost particle")
    mach_limit: float = 0.3  # max |U| / c
    mach_reason: str = (
        "a weakly compressible scheme's density error grows as ~Ma^2 (Monaghan 1994): "
        "Ma = 0.3 gives ~9 %, the default density_error_limit of 0.1; the shipped runs "
        "reach Ma <= 0.14 (docs/sanity.md)")
    density_reason: str = (
        "the run's density_error_limit (a configuration field, default 0.1): the "
        "compressibility the weakly compressible scheme may show")
    dt_factor: float = 1.0  # a fixed dt may exceed a step's stability limit by this factor
    dt_reason: str = ("the limits already carry their safety factors (cfl, force_cfl, "
                      "viscous_cfl); a fixed dt above them is outside the documented range")

    def to_dict(self) -> dict:
        return asdict(self)


def stability_limits(cfg, speed_max: float, accel_max: float, nu_t_max: float) -> dict:
    """The leapfrog's time-step limits [s] for the given maxima over the fluid:
    acoustic cfl h / (c + max|U|); force force_cfl sqrt(h / max|a|) (absent when
    max|a| = 0); viscous viscous_cfl h^2 / (mu/rho0 + max nu_t) (absent when both are 0)."""
    h = cfg.h
    limits = {"acoustic": cfg.cfl * h / (cfg.sound_speed + speed_max)}
    if accel_max > 0:
        limits["force"] = cfg.force_cfl * math.sqrt(h / accel_max)
    nu = cfg.viscosity / cfg.rho0 + nu_t_max
    if nu > 0:
        limits["viscous"] = cfg.viscous_cfl * h * h / nu
    return limits


def state_maxima(velocity, acceleration, n_fluid: int, dim: int) -> tuple[float, float]:
    """(max |U|, max |a|) over the fluid rows."""
    speed2 = velocity[0][:n_fluid] ** 2
    acc2 = acceleration[0][:n_fluid] ** 2
    for d in range(1, dim):
        speed2 = speed2 + velocity[d][:n_fluid] ** 2
        acc2 = acc2 + acceleration[d][:n_fluid] ** 2
    return (math.sqrt(float(speed2.max(initial=0.0))), math.sqrt(float(acc2.max(initial=0.0))))


def fixed_dt_problem(cfg) -> str | None:
    """For ``timestep = "fixed"``: a one-line message when dt exceeds a stability limit of
    the flow it will meet (speed 2 sqrt(g H), acceleration g, no turbulence); else None."""
    if cfg.timestep != "fixed":
        return None
    speed = 2.0 * math.sqrt(cfg.gravity * water_depth(cfg))
    limits = stability_limits(cfg, speed, cfg.gravity, 0.0)
    name = min(limits, key=limits.__getitem__)
    if cfg.dt <= limits[name]:
        return None
    return (f"dt={cfg.dt:g} s is above the {name} stability limit {limits[name]:.3g} s of "
            f"this run (h = {cfg.h:g} m, c = {cfg.sound_speed:g} m/s, flow speed "
            f"2 sqrt(g H) = {speed:.3g} m/s); allowed dt <= {limits[name]:.3g}")


def gate_power(cfg, t: float, rates, mass, rows) -> float:
    """Power the gate delivers to the fluid [W]: -sum_b m_b (a_b,z + g) V(t) over the gate's
    wall particles b (``rows``, indices of kind GATE; V its prescribed lift speed); 0
    without a gate."""
    from .walls import gate_lift  # the walls module imports the geometry, as this one

    if rows.size == 0:
        return 0.0
    force_z = float(np.sum(mass[rows] * (rates.acceleration[-1][rows] + cfg.gravity)))
    return -force_z * gate_lift(cfg, t)[1]


class SanityMonitor:
    """Follows a run for the sanity gate (module docstring). The integrator calls
    :meth:`after_step` after every step and :meth:`check_row` on every diagnostic row;
    ``failure`` holds the first violation (None while the run is sane)."""

    def __init__(self, cfg, bounds: SanityBounds, state, rates, mass, kind, n_fluid: int):
        self.cfg = cfg
        self.bounds = bounds
        self.nf = n_fluid
        m = mass[:n_fluid]
        speed2 = sum(state.velocity[d][:n_fluid] ** 2 for d in range(cfg.dim))
        self.e0 = float(0.5 * np.sum(m * speed2) + cfg.gravity * np.sum(m * state.position[-1][:n_fluid]))
        self.speed_bound = bounds.speed_factor * flow_speed_scale(cfg.gravity, water_depth(cfg))
        self.work = 0.0
        self._kind, self._gate = kind, np.flatnonzero(kind == GATE)
        self.power = gate_power(cfg, state.t, rates, mass, self._gate)
        self.limits = self._limits(state, rates)
        self.failure: str | None = None
        self.energy_excess_max = 0.0
        self.energy_excess_t = 0.0
        self.speed_max = 0.0
        self.lost_max = 0.0
        self.mach_max = 0.0
        self.mach_t = 0.0
        self.density_error_max = 0.0
        self.density_error_t = 0.0
        self.dt_ratio_max = 0.0
        self.dt_ratio_limit = None

    def _limits(self, state, rates) -> dict | None:
        if self.cfg.timestep != "fixed":
            return None  # adaptive: dt is the smallest limit by construction
        speed, accel = state_maxima(state.velocity, rates.acceleration, self.nf, self.cfg.dim)
        return stability_limits(self.cfg, speed, accel, rates.nu_t_max)

    def _fail(self, message: str) -> str:
        if self.failure is None:
            self.failure = f"sanity: {message}"
        return self.failure

    def after_step(self, dt: float, state, rates, mass, kind) -> str | None:
        """Account a step of ``dt`` that ended in ``state``: the gate's work (trapezoidal
        rule) and the step's dt against the limits of the state it started from. Returns
        the failure message, if any."""
        if kind is not self._kind:  # the gate was cut from the arrays
            self._kind, self._gate = kind, np.flatnonzero(kind == GATE)
        power = gate_power(self.cfg, state.t, rates, mass, self._gate)
        self.work += 0.5 * dt * (self.power + power)
        self.power = power
        if self.limits is not None:
            name = min(self.limits, key=self.limits.__getitem__)
            ratio = dt / self.limits[name]
            if ratio > self.dt_ratio_max:
                self.dt_ratio_max, self.dt_ratio_limit = ratio, name
            if ratio > self.bounds.dt_factor:
                self._fail(f"step {state.step}, t = {state.t:.6g} s: fixed dt = {dt:.3g} s is "
                           f"{ratio:.3g} x the {name} stability limit {self.limits[name]:.3g} s "
                           f"(allowed {self.bounds.dt_factor:g} x)")
            self.limits = self._limits(state, rates)
        return self.failure

    def add_work(self, joules: float) -> None:
        """Add work done on the fluid by something other than the gate to the energy budget
        W (negative: the damped start's removed kinetic energy, sphval.solver.start)."""
        self.work += joules

    def check_row(self, row: dict) -> str | None:
        """Check one diagnostic row (energy, mass, speed); returns the failure, if any."""
        b, t = self.bounds, row["t_s"]
        energy = row["kinetic_energy_J"] + row["potential_energy_J"]
        excess = (energy - self.e0 - self.work) / self.e0 if self.e0 > 0 else 0.0
        if excess > self.energy_excess_max:
            self.energy_excess_max, self.energy_excess_t = excess, t
        if excess > b.energy_gain:
            self._fail(f"t = {t:.6g} s: energy KE + PE = {energy:.4g} J exceeds the initial "
                       f"{self.e0:.4g} J plus the gate's work {self.work:.4g} J by "
                       f"{100 * excess:.3g} % (allowed {100 * b.energy_gain:g} %)")
        lost = row["escaped"] / self.nf if self.nf else 0.0
        self.lost_max = max(self.lost_max, lost)
        if lost > b.mass_loss:
            self._fail(f"t = {t:.6g} s: {row['escaped']} of {self.nf} fluid particles "
                       f"({100 * lost:.3g} % of the mass) are outside the tank or inside an "
                       f"obstacle (allowed {100 * b.mass_loss:g} %)")
        speed = row["max_speed_m_per_s"]
        self.speed_max = max(self.speed_max, speed)
        if speed > self.speed_bound:
            self._fail(f"t = {t:.6g} s: largest speed {speed:.3g} m/s exceeds "
                       f"{b.speed_factor:g} sqrt(2 g H) = {self.speed_bound:.3g} m/s")
        c = self.cfg.sound_speed
        mach = mach_number(speed, c)
        if mach > self.mach_max:
            self.mach_max, self.mach_t = mach, t
        if mach > b.mach_limit:
            self._fail(f"t = {t:.6g} s: Mach number {mach:.3g} (largest speed {speed:.3g} m/s, "
                       f"sound speed c = {c:.3g} m/s) exceeds {b.mach_limit:g}: the flow is "
                       f"not weakly compressible; allowed sound_speed >= "
                       f"{self.speed_bound / b.mach_limit:.3g} m/s (the largest speed the gate "
                       f"allows, {self.speed_bound:.3g} m/s, at Ma {b.mach_limit:g})")
        err = row["max_density_error"]
        if err > self.density_error_max:
            self.density_error_max, self.density_error_t = err, t
        if err > self.cfg.density_error_limit:
            self._fail(f"t = {t:.6g} s: density error max|rho/rho0 - 1| = {err:.3g} exceeds "
                       f"density_error_limit = {self.cfg.density_error_limit:g}")
        return self.failure

    def record(self) -> dict:
        """What meta.json holds under ``sanity``: the bounds with their reasons, the
        measured worst values and margins, and the failure (None when the run passed)."""
        out = {
            "passed": self.failure is None,
            "failure": self.failure,
            "bounds": self.bounds.to_dict(),
            "initial_energy_J": self.e0,
            "gate_work_J": self.work,
            "energy_excess_max": self.energy_excess_max,
            "energy_excess_at_s": self.energy_excess_t,
            "speed_max_m_per_s": self.speed_max,
            "speed_bound_m_per_s": self.speed_bound,
            "speed_over_bound": self.speed_max / self.speed_bound if self.speed_bound else 0.0,
            "mass_lost_max": self.lost_max,
            "mach_max": self.mach_max,
            "mach_max_at_s": self.mach_t,
            "mach_over_limit": self.mach_max / self.bounds.mach_limit,
            "density_error_max": self.density_error_max,
            "density_error_at_s": self.density_error_t,
            "density_error_limit": self.cfg.density_error_limit,
            "density_error_over_limit": self.density_error_max / self.cfg.density_error_limit,
        }
        if self.cfg.timestep == "fixed":
            out["dt_over_limit_max"] = self.dt_ratio_max
            out["dt_over_limit_by"] = self.dt_ratio_limit
        return out

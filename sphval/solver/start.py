"""How a run starts: the registry ``start`` (:data:`sphval.solver.models.START`).

The initial state (:mod:`sphval.solver.geometry`) is hydrostatic, but not the discrete
equilibrium of the scheme: the kernel sums are truncated at the free surface, so at t = 0
the top fluid rows feel a net vertical force (about -0.09 g and +0.06 g on the two top rows
of the 3D tank at rest at dx = 0.02 m, the same with every wall model: measured,
docs/results.md, "The start and the 3D tank at rest"). A start entry says what is done
about the motion that follows; both backends run it, because it acts in the shared Python
integrator (:mod:`sphval.solver.simulation`) only. (The Adami walls' failure of the 3D tank
at rest is not this transient but the wall-pressure clamp: docs/scheme.md.)

* :data:`RELEASED` (``none``, the default): nothing; the state evolves from t = 0 as set.
* :class:`DampedStart` (``damped``): for t < t_d = ``start_damping_time`` every fluid
  particle's velocity obeys, besides the scheme, dU/dt = -beta(t) U with

      beta(t) = beta_max (1 + cos(pi t / t_d)) / 2,   beta_max = 2 ln(10^3) / t_d,

  integrated exactly over each step (U <- U exp(-integral of beta over the step), after the
  second kick), so the damping never amplifies and is unconditionally stable at any dt.
  The integral of beta over [0, t_d] is ln(10^3): a free motion present at t = 0 is
  attenuated 1000 times by the end of the window, and beta falls smoothly to 0 at t_d (no
  jolt at the switch-off). The kinetic energy it removes, sum_a m_a |U_a|^2 (1 - f^2) / 2
  per step, is the damping's (negative) work, which the sanity gate's energy budget adds to
  the gate's (:meth:`sphval.solver.sanity.SanityMonitor.add_work`). It damps whatever moves
  in [0, t_d]: meant for water that should be at rest (a tank, a column held by a gate);
  a dam break released at t = 0 is held back by it, so t_d must be well below t_end there
  (t_d >= t_end is refused: :func:`sphval.solver.config.check_consistency`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

ATTENUATION = 1.0e3  # the factor by which the damping window attenuates a free motion


@dataclass(frozen=True)
class Released:
    """No start model: the fluid evolves from the initial state at t = 0."""

    def damp(self, cfg, t: float, dt: float, velocity, mass, n_fluid: int) -> float:
        """Act on the fluid's velocity over the step [t, t + dt]; the energy removed [J]."""
        return 0.0


@dataclass(frozen=True)
class DampedStart(Released):
    """Velocity damping over the first ``start_damping_time`` seconds (module docstring)."""

    def beta_integral(self, t_d: float, t0: float, t1: float) -> float:
        """The integral of beta(t) over [t0, t1] (beta = 0 past t_d), in closed form."""
        a, b = min(max(t0, 0.0), t_d), min(max(t1, 0.0), t_d)
        if b <= a:
            return 0.0
        beta_max = 2.0 * math.log(ATTENUATION) / t_d

        def primitive(t: float) -> float:
            return 0.5 * beta_max * (t + t_d / math.pi * math.sin(math.pi * t / t_d))

        return primitive(b) - primitive(a)

    def damp(self, cfg, t: float, dt: float, velocity, mass, n_fluid: int) -> float:
        """Damp the fluid's velocity (in place) over the step [t, t + dt]; return the
        kinetic energy removed [J] (0 past the window)."""
        s = self.beta_integral(cfg.start_damping_time, t, t + dt)
        if s <= 0.0:
            return 0.0
        f = math.exp(-s)
        speed2 = sum(velocity[d][:n_fluid] ** 2 for d in range(len(velocity)))
        removed = 0.5 * (1.0 - f * f) * float(np.sum(mass[:n_fluid] * speed2))
        for d in range(len(velocity)):
            velocity[d][:n_fluid] *= f
        return removed


RELEASED = Released()
DAMPED = DampedStart()


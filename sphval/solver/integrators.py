"""The time integrators: how one step advances (x, U, rho). The paper fixes none (it gives
the equations, not the scheme); each is a registry entry (``integrator``,
:data:`sphval.solver.models.INTEGRATORS`) that both backends run, and
``docs/scheme.md`` says what each changes against the leapfrog.

* :class:`Leapfrog` (the default) - kick-drift-kick with the density advanced like a
  position, three neighbour passes a step (density, strain, force):

      U^{n+1/2} = U^n + dt/2 a^n
      rho^{n+1} = rho^n + dt [eq. (10) at (x^n, U^{n+1/2}) + diffusion at (x^n, rho^n)]
      x^{n+1}   = x^n + dt U^{n+1/2}
      a^{n+1}   = eqs. (11)-(14) at (x^{n+1}, rho^{n+1}, U^{n+1/2})
      U^{n+1}   = U^{n+1/2} + dt/2 a^{n+1}

* :class:`Staggered` - the same kick-drift-kick, but the density rate is evaluated after
  the drift, at x^{n+1}, in the same neighbour pass as the strain rate; two passes a step:

      U^{n+1/2} = U^n + dt/2 a^n
      x^{n+1}   = x^n + dt U^{n+1/2}
      rho^{n+1} = rho^n + dt [eq. (10) at (x^{n+1}, U^{n+1/2}) + diffusion at (x^{n+1}, rho^n)]
      S         = the strain rate at (x^{n+1}, U^{n+1/2}), volumes m/rho^n
      a^{n+1}   = eqs. (11)-(14) at (x^{n+1}, rho^{n+1}, U^{n+1/2}), R/rho^n from S
      U^{n+1}   = U^{n+1/2} + dt/2 a^{n+1}

  For the acoustic pair (rho, U) it is still the symplectic velocity-Verlet structure
  (rho takes the half-step velocity, the force the new rho); what moves is the geometry of
  the continuity sum (x^{n+1} instead of x^n) and the density in the closure's volumes and
  in R/rho (rho^n instead of rho^{n+1}): O(dt) changes of terms that are O(dt) already.
  Its wall state in the first pass is the wall model's at rho^n: it admits only wall models
  whose wall state needs no sums over the fluid (not ``adami``, ``adami-free-slip``, nor a
  free-slip gate, whose wall velocity comes from such sums).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Leapfrog:
    """Three passes a step: the density pass before the drift (on the last force pass's
    geometry), then the strain and force passes at x^{n+1}."""

    passes: int = 3

    def density_before_drift(self, backend, rates, velocity, density, dt: float) -> None:
        density += dt * backend.density_rate(rates, velocity)

    def rates_after_drift(self, backend, pairs, position, velocity, density, dt: float):
        return backend.compute_rates(pairs, position, velocity, density)

    def cannot_honour(self, cfg, wall_needs_sums: bool) -> str | None:
        return None


@dataclass(frozen=True)
class Staggered:
    """Two passes a step, both at x^{n+1}: density and strain rates, then forces."""

    passes: int = 2

    def density_before_drift(self, backend, rates, velocity, density, dt: float) -> None:
        return None  # the density is advanced after the drift, in rates_after_drift

    def rates_after_drift(self, backend, pairs, position, velocity, density, dt: float):
        return backend.staggered_rates(pairs, position, velocity, density, dt)

    def cannot_honour(self, cfg, wall_needs_sums: bool) -> str | None:
        """Why ``cfg`` cannot run with this integrator, or None (``wall_needs_sums``: its
        wall model gathers sums over the fluid, ``WALL_MODELS[...].compiled == 1``)."""
        if wall_needs_sums:
            return (f"integrator='staggered' cannot honour wall_model={cfg.wall_model!r}: its "
                    "wall state is summed from the fluid at the pass's own density; use "
                    "wall_model='continuity' or 'fixed-hydrostatic', or integrator='leapfrog'")
        if cfg.gate != "none" and cfg.gate_slip == "free-slip":
            return ("integrator='staggered' cannot honour gate_slip='free-slip': the gate's "
                    "velocity is summed from the fluid; use gate_slip='no-slip' or "
                    "integrator='leapfrog'")
        return None


LEAPFROG = Leapfrog()
STAGGERED = Staggered()

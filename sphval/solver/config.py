"""The run configuration: one flat dataclass, every field documented, SI units.

A configuration is resolved in three layers: the field defaults below, then the case
preset (:mod:`sphval.solver.cases`), then the user's overrides (``--dx``, ``--set KEY=VALUE``,
an experiment file). Unknown keys and out-of-range values raise :class:`ConfigError`
with a one-line message naming the bad value and the allowed range.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field, fields
from typing import Any


class ConfigError(ValueError):
    """A configuration value is unknown or out of its allowed range."""


def _f(default, doc, **kw):
    return field(default=default, metadata={"doc": doc, **kw})


@dataclass(frozen=True)
class SimConfig:
    """Every setting of a run. ``to_dict()`` is what ``config.json`` holds."""

    # --- case and geometry (m); vertical axis is the last coordinate --------------------
    case: str = _f("dry-bed-1", "named case preset (see `sphval list`)")
    dim: int = _f(2, "spatial dimension, 2 or 3")
    column_width: float = _f(0.1, "d1: length of the water column behind the gate [m] (Martin-Moyce a)")
    column_height: float = _f(0.2, "H1: height of the water column [m]")
    tank_length: float = _f(1.0, "d1 + d2: inner length of the tank [m]")
    downstream_depth: float = _f(0.0, "H2: water depth downstream of the gate [m] (0 = dry bed)")
    tank_height: float = _f(0.4, "height of the dummy-particle side walls [m] (mirror planes are unbounded)")
    tank_width: float = _f(0.6, "3D only: inner width of the tank [m]")
    obstacle_x0: float = _f(0.0, "3D only: upstream face of a square column [m] (x0 = x1 = 0: no column)")
    obstacle_x1: float = _f(0.0, "3D only: downstream face of the column [m]")
    obstacle_y0: float = _f(0.0, "3D only: side face of the column nearer y = 0 [m]")
    obstacle_y1: float = _f(0.0, "3D only: other side face of the column [m]")

    # --- discretisation -----------------------------------------------------------------
    dx: float = _f(0.0025, "initial particle spacing [m] (paper: 0.001)")
    h_over_dx: float = _f(1.5, "smoothing length h over dx (the paper does not give it)")
    kernel: str = _f("wendland-c2", "smoothing kernel (see `sphval list`; the paper's is 'double-cosine')")
    gaussian_cutoff: float = _f(3.0, "truncation radius of the Gaussian kernel in units of h")
    wall_layers: int = _f(3, "layers of dummy wall particles (paper: 3, one on the wall, two outside)")

    # --- fluid (paper values) -----------------------------------------------------------
    rho0: float = _f(1000.0, "reference density [kg/m^3]")
    sound_speed: float = _f(35.0, "numerical speed of sound c in EOS (15) [m/s]")
    viscosity: float = _f(1.0e-3, "dynamic viscosity mu in eq. (12) [Pa s]")
    gravity: float = _f(9.81, "gravitational acceleration [m/s^2]")

    # --- turbulence -------------------------------------------------------------------------
    turbulence: str = _f("smagorinsky", "turbulence model (see `sphval list`)")
    cs: float = _f(0.12, "Smagorinsky coefficient Cs, mixing length l = Cs h, eq. (6) (paper: 0.12)")
    ci: float = _f(0.0066, "Yoshizawa constant C_I: k = C_I l^2 (2 S:S)")

    # --- remedies for the scheme as written (off = the paper exactly) -------------------
    density_diffusion: str = _f("delta-sph", "density diffusion: 'none' (paper as written) or 'delta-sph' (Molteni-Colagrossi)")
    delta: float = _f(0.1, "delta-SPH coefficient (used when density_diffusion = 'delta-sph')")
    wall_pressure: str = _f("non-negative", "dummy-wall pressure in eq. (11): 'eos' (EOS (15) of the wall's continuity density, can pull: the paper) or 'non-negative' (clamped at 0: walls push, never pull)")
    artificial_viscosity: float = _f(0.0, "Monaghan artificial viscosity alpha (0 = off, the paper)")

    # --- time integration -------------------------------------------------------------------
    integrator: str = _f("leapfrog", "time integrator (kick-drift-kick leapfrog, one force evaluation per step)")
    timestep: str = _f("adaptive", "'adaptive' (CFL, force and viscous limits) or 'fixed'")
    dt: float = _f(5.0e-6, "time step when timestep = 'fixed' [s] (paper: 5e-6 in 2D, 2e-5 in 3D)")
    cfl: float = _f(0.2, "acoustic CFL number: dt <= cfl h / (c + max|u|)")
    force_cfl: float = _f(0.25, "force limit: dt <= force_cfl sqrt(h / max|a|)")
    viscous_cfl: float = _f(0.125, "viscous limit: dt <= viscous_cfl h^2 / (nu + max nu_t)")
    t_end: float = _f(0.25, "physical end time [s]")

    # --- neighbours ---------------------------------------------------------------------------
    skin: float = _f(0.2, "Verlet skin in units of h: pairs are rebuilt when a particle moved skin/2")

    # --- output and diagnostics ---------------------------------------------------------
    sample_interval: float = _f(0.0025, "time between diagnostic samples [s]")
    snapshot_times: tuple = _f((), "times [s] at which particle snapshots are written")
    front_estimator: str = _f("main_body", "default surge-front estimator (see `sphval list`)")
    front_min_neighbours: int = _f(4, "main_body estimator: fluid neighbours a front particle must have")
    density_error_limit: float = _f(0.1, "stop the run when max |rho/rho0 - 1| exceeds this")
    probe_x: float = _f(-1.0, "velocity probe position x [m] (negative: no probe)")
    probe_y: float = _f(0.0, "velocity probe position y [m] (3D: across the tank; 2D: height)")
    probe_z: float = _f(0.0, "3D only: velocity probe height [m]")

    # -- derived quantities ---------------------------------------------------------------
    @property
    def h(self) -> float:
        return self.h_over_dx * self.dx

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["snapshot_times"] = list(self.snapshot_times)
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, sort_keys=True)


FIELDS = {f.name: f for f in fields(SimConfig)}


# The settings in which the default departs from Yang & Peng's scheme as written, with the
# paper's values (it gives no h/dx: 1.3 is the value the "as written" runs use) and why the
# default differs. Every run records all of them in config.json.
PAPER_AS_WRITTEN = {
    "kernel": "double-cosine",
    "h_over_dx": 1.3,
    "density_diffusion": "none",
    "wall_pressure": "eos",
    "artificial_viscosity": 0.0,
}
SCHEME_REASONS = {
    "kernel": "the double-cosine lattice rearranges under its own weight (at every h/dx "
              "tried); Wendland C2 keeps it",
    "h_over_dx": "not given by the paper; 1.5 is the usual choice with Wendland C2",
    "density_diffusion": "the smallest standard remedy for the pressure checkerboard of the "
                         "scheme as written",
    "wall_pressure": "EOS (15) gives a receding dummy wall a negative pressure that holds "
                     "fluid on the wall",
    "artificial_viscosity": "off in both: it slows the front",
}


def scheme_of(config: dict[str, Any]) -> str:
    """'paper as written', 'default', or 'custom: ...' (the settings that differ from the
    default) for a configuration's scheme settings (:data:`PAPER_AS_WRITTEN`)."""
    get = {k: config.get(k, FIELDS[k].default) for k in PAPER_AS_WRITTEN}
    if all(get[k] == v for k, v in PAPER_AS_WRITTEN.items()):
        return "paper as written"
    diff = [f"{k}={get[k]}" for k in PAPER_AS_WRITTEN if get[k] != FIELDS[k].default]
    return "default" if not diff else "custom: " + ", ".join(diff)


def field_docs() -> dict[str, str]:
    """Field name -> one-line description (for `sphval list` and the docs)."""
    return {name: f.metadata["doc"] for name, f in FIELDS.items()}


def coerce(key: str, value: Any) -> Any:
    """Convert a value (possibly a string from the command line) to the field's type."""
    if key not in FIELDS:
        raise ConfigError(f"unknown configuration key {key!r}; run `sphval list` for the allowed keys")
    default = FIELDS[key].default
    if isinstance(value, bool) and not isinstance(default, bool):
        # TOML `dx = true` would otherwise be taken as 1.0
        raise ConfigError(f"{key}={value!r} is not a valid {type(default).__name__}")
    try:
        if isinstance(default, bool):
            if isinstance(value, str):
                text = value.strip().lower()
                if text not in ("1", "true", "yes", "on", "0", "false", "no", "off"):
                    raise ValueError
                return text in ("1", "true", "yes", "on")
            if not isinstance(value, (bool, int)):
                raise ValueError
            return bool(value)
        if isinstance(default, int):
            if isinstance(value, float) and not value.is_integer():
                raise ValueError
            return int(value)
        if isinstance(default, float):
            return float(value)
        if isinstance(default, tuple):
            if isinstance(value, str):
                value = [v for v in value.replace(";", ",").split(",") if v.strip()]
            if not isinstance(value, (list, tuple)) or any(isinstance(v, bool) for v in value):
                raise ValueError
            return tuple(float(v) for v in value)
        if not isinstance(value, str):
            raise ValueError  # a name (kernel, case, ...) must be text
        return value
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f"{key}={value!r} is not a valid {type(default).__name__}") from None


def parse_set(items: list[str]) -> dict[str, Any]:
    """Parse ``KEY=VALUE`` strings from ``--set``."""
    out = {}
    for item in items or []:
        if "=" not in item:
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE")
        key, value = item.split("=", 1)
        out[key.strip()] = coerce(key.strip(), value.strip())
    return out


def _range(name, value, lo, hi, lo_open=False, hi_open=False):
    bad = (value < lo or (lo_open and value == lo) or value > hi or (hi_open and value == hi)
           or not math.isfinite(value))
    if bad:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        raise ConfigError(f"{name}={value!r} is out of range; allowed {lb}{lo}, {hi}{rb}")


def validate(cfg: SimConfig) -> SimConfig:
    """Check every field; return the config unchanged or raise ConfigError."""
    from .cases import CASES
    from .fronts import FRONT_ESTIMATORS
    from .kernels import KERNELS
    from .turbulence import TURBULENCE_MODELS

    def choice(name, value, allowed):
        if value not in allowed:
            raise ConfigError(f"{name}={value!r} is not known; allowed: {', '.join(allowed)}")

    for name, f in FIELDS.items():  # NaN or inf in any number (ranges are checked below)
        v = getattr(cfg, name)
        if isinstance(f.default, float) and not math.isfinite(v):
            raise ConfigError(f"{name}={v!r} is not a finite number")
    choice("case", cfg.case, CASES)
    choice("kernel", cfg.kernel, KERNELS)
    choice("turbulence", cfg.turbulence, TURBULENCE_MODELS)
    choice("density_diffusion", cfg.density_diffusion, ("none", "delta-sph"))
    choice("wall_pressure", cfg.wall_pressure, ("eos", "non-negative"))
    choice("integrator", cfg.integrator, ("leapfrog",))
    choice("timestep", cfg.timestep, ("adaptive", "fixed"))
    choice("front_estimator", cfg.front_estimator, FRONT_ESTIMATORS)
    if cfg.dim not in (2, 3):
        raise ConfigError(f"dim={cfg.dim!r} is out of range; allowed 2 or 3")
    _range("dx", cfg.dx, 0.0, 1.0, lo_open=True)
    _range("h_over_dx", cfg.h_over_dx, 0.5, 4.0)
    _range("gaussian_cutoff", cfg.gaussian_cutoff, 2.0, 6.0)
    if cfg.wall_layers < 1 or cfg.wall_layers > 6:
        raise ConfigError(f"wall_layers={cfg.wall_layers} is out of range; allowed [1, 6]")
    _range("cs", cfg.cs, 0.0, 1.0)
    _range("ci", cfg.ci, 0.0, 1.0)
    _range("rho0", cfg.rho0, 0.0, 1e5, lo_open=True)
    _range("sound_speed", cfg.sound_speed, 0.0, 1e4, lo_open=True)
    _range("viscosity", cfg.viscosity, 0.0, 1e3)
    _range("gravity", cfg.gravity, 0.0, 100.0)
    _range("delta", cfg.delta, 0.0, 1.0)
    _range("artificial_viscosity", cfg.artificial_viscosity, 0.0, 1.0)
    _range("dt", cfg.dt, 0.0, 1.0, lo_open=True)
    _range("cfl", cfg.cfl, 0.0, 1.0, lo_open=True)
    _range("force_cfl", cfg.force_cfl, 0.0, 1.0, lo_open=True)
    _range("viscous_cfl", cfg.viscous_cfl, 0.0, 1.0, lo_open=True)
    _range("t_end", cfg.t_end, 0.0, 1e4, lo_open=True)
    _range("skin", cfg.skin, 0.0, 2.0)
    _range("sample_interval", cfg.sample_interval, 0.0, 1e4, lo_open=True)
    _range("density_error_limit", cfg.density_error_limit, 0.0, 10.0, lo_open=True)
    if cfg.front_min_neighbours < 0:
        raise ConfigError(f"front_min_neighbours={cfg.front_min_neighbours} is out of range; allowed >= 0")
    if cfg.probe_x >= 0 and cfg.probe_x > cfg.tank_length:
        raise ConfigError(f"probe_x={cfg.probe_x} is outside the tank; allowed [0, {cfg.tank_length}]")
    for t in cfg.snapshot_times:
        _range("snapshot_times", t, 0.0, cfg.t_end)
    # geometry
    for name in ("column_width", "column_height", "tank_length", "tank_height"):
        _range(name, getattr(cfg, name), 0.0, 100.0, lo_open=True)
    _range("downstream_depth", cfg.downstream_depth, 0.0, 100.0)
    if cfg.column_width > cfg.tank_length:
        raise ConfigError(f"column_width={cfg.column_width} exceeds tank_length={cfg.tank_length}")
    if cfg.dim == 3:
        _range("tank_width", cfg.tank_width, 0.0, 100.0, lo_open=True)
    smallest = min([cfg.column_width, cfg.column_height]
                   + ([cfg.downstream_depth] if cfg.downstream_depth > 0 else [])
                   + ([cfg.tank_width] if cfg.dim == 3 else []))
    if smallest / cfg.dx < 4.0 - 1e-9:
        raise ConfigError(
            f"dx={cfg.dx} is too coarse: the smallest water body ({smallest} m) needs at least 4 "
            f"particles across; allowed dx <= {smallest / 4.0:g}")
    return cfg


def resolve(case: str, overrides: dict[str, Any] | None = None) -> SimConfig:
    """Field defaults, then the case preset, then ``overrides``; validated."""
    from .cases import CASES

    if case not in CASES:
        raise ConfigError(f"unknown case {case!r}; allowed: {', '.join(CASES)}")
    values = dict(CASES[case].defaults)
    values["case"] = case
    other = (overrides or {}).get("case", case)
    if other != case:
        # the geometry comes from the preset: a different `case` would relabel it
        raise ConfigError(f"case={other!r} cannot override the preset {case!r}: give the case "
                          "itself (`sphval run CASE`, or `case` in an experiment)")
    for key, value in (overrides or {}).items():
        values[key] = coerce(key, value)
    for key in values:
        if key not in FIELDS:
            raise ConfigError(f"unknown configuration key {key!r}")
    if "snapshot_times" not in (overrides or {}):
        # the preset's snapshot times that fall inside a shortened run
        t_end = values.get("t_end", FIELDS["t_end"].default)
        values["snapshot_times"] = tuple(t for t in values.get("snapshot_times", ()) if t <= t_end)
    return validate(SimConfig(**values))


def from_dict(d: dict[str, Any]) -> SimConfig:
    """Rebuild a config from ``config.json`` (keys must all be known)."""
    d = dict(d)
    values = {k: coerce(k, v) for k, v in d.items()}
    return validate(SimConfig(**values))

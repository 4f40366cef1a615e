"""The run configuration as plain data: one flat dataclass, every field documented, SI units.

Each field carries its metadata: ``doc`` (one line), ``unit`` (SI; absent for a
dimensionless number), and, where the field has one, its allowed range (``lo``, ``hi``,
``lo_open``, ``hi_open``; ``hi`` absent: no upper bound), its allowed values (``one_of``)
or the dimension it applies to (``only_dim``). :func:`check_fields` checks every field
against its metadata; :func:`check_consistency` checks the few rules that tie fields
together. This module imports no physics: the model names, cases and probes are checked
against their registries by :mod:`sphval.solver.setup`, which also resolves a
configuration from the field defaults, a case preset, a named scheme and the user's
overrides. Bad values raise :class:`ConfigError` with a one-line message naming the bad
value and the allowed range.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field, fields
from typing import Any

from .errors import ConfigError


def _f(default, doc, **meta):
    """A field with its default, its one-line ``doc`` and its unit and range (``meta``)."""
    return field(default=default, metadata={"doc": doc, **meta})


@dataclass(frozen=True)
class SimConfig:
    """Every setting of a run. ``to_dict()`` is what ``config.json`` holds."""

    # --- case and geometry (m); vertical axis is the last coordinate --------------------
    case: str = _f("dry-bed-1", "named case preset (see `sphval list`)")
    dim: int = _f(2, "spatial dimension, 2 or 3", one_of=(2, 3))
    column_width: float = _f(0.1, "d1: length of the water column behind the gate [m] (Martin-Moyce a)", unit="m", lo=0.0, hi=100.0, lo_open=True)
    column_height: float = _f(0.2, "H1: height of the water column [m]", unit="m", lo=0.0, hi=100.0, lo_open=True)
    tank_length: float = _f(1.0, "d1 + d2: inner length of the tank [m]", unit="m", lo=0.0, hi=100.0, lo_open=True)
    downstream_depth: float = _f(0.0, "H2: water depth downstream of the gate [m] (0 = dry bed)", unit="m", lo=0.0, hi=100.0)
    tank_height: float = _f(0.4, "height of the dummy-particle side walls [m] (mirror planes are unbounded)", unit="m", lo=0.0, hi=100.0, lo_open=True)
    tank_width: float = _f(0.6, "3D only: inner width of the tank [m]", unit="m", lo=0.0, hi=100.0, lo_open=True, only_dim=3)
    obstacle_x0: float = _f(0.0, "3D only: upstream face of a square column [m] (x0 = x1 = 0: no column)", unit="m", lo=0.0, hi=100.0)
    obstacle_x1: float = _f(0.0, "3D only: downstream face of the column [m]", unit="m", lo=0.0, hi=100.0)
    obstacle_y0: float = _f(0.0, "3D only: side face of the column nearer y = 0 [m]", unit="m", lo=0.0, hi=100.0)
    obstacle_y1: float = _f(0.0, "3D only: other side face of the column [m]", unit="m", lo=0.0, hi=100.0)
    obstacle_height: float = _f(0.0, "3D only: height of the obstacle's top face [m] (0 = as tall as the tank walls: a column)", unit="m", lo=0.0, hi=100.0)

    # --- discretisation -----------------------------------------------------------------
    dx: float = _f(0.0025, "initial particle spacing [m] (paper: 0.001)", unit="m", lo=0.0, hi=1.0, lo_open=True)
    h_over_dx: float = _f(1.5, "smoothing length h over dx (the paper does not give it)", lo=0.5, hi=4.0)
    kernel: str = _f("wendland-c2", "smoothing kernel (see `sphval list`; the paper's is 'double-cosine')")
    gaussian_cutoff: float = _f(3.0, "truncation radius of the Gaussian kernel in units of h", lo=2.0, hi=6.0)
    wall_layers: int = _f(3, "layers of dummy wall particles (paper: 3, one on the wall, two outside)", lo=1, hi=6)

    # --- fluid (paper values) -----------------------------------------------------------
    rho0: float = _f(1000.0, "reference density [kg/m^3]", unit="kg/m^3", lo=0.0, hi=1e5, lo_open=True)
    sound_speed: float = _f(35.0, "numerical speed of sound c in EOS (15) [m/s]", unit="m/s", lo=0.0, hi=1e4, lo_open=True)
    sound_speed_model: str = _f("fixed", "how c is set (see `sphval list`): 'fixed' (sound_speed as given) or 'ratio' (c = sound_speed_ratio * sqrt(g H1); the resolved sound_speed is the value used)")
    sound_speed_flow_factor: float = _f(10.0, "c / sqrt(2 g H) when sound_speed_model = 'flow' (H = max(H1, H2), the deepest initial water)", unit="-", lo=0.0, hi=1000.0, lo_open=True)
    sound_speed_ratio: float = _f(20.0, "c / sqrt(g H1) when sound_speed_model = 'ratio'", unit="-", lo=0.0, hi=1000.0, lo_open=True)
    viscosity: float = _f(1.0e-3, "dynamic viscosity mu in eq. (12) [Pa s]", unit="Pa s", lo=0.0, hi=1e3)
    gravity: float = _f(9.81, "gravitational acceleration [m/s^2]", unit="m/s^2", lo=0.0, hi=100.0)

    # --- turbulence -------------------------------------------------------------------------
    turbulence: str = _f("smagorinsky", "turbulence model (see `sphval list`)")
    cs: float = _f(0.12, "Smagorinsky coefficient Cs, mixing length l = Cs h, eq. (6) (paper: 0.12)", lo=0.0, hi=1.0)
    ci: float = _f(0.0066, "isotropic constant C_I of Yoshizawa's k = C_I Delta^2 (2 S:S)", lo=0.0, hi=1.0)
    k_closure: str = _f("mixing-length", "filter width Delta of the k closure: 'mixing-length' (Delta = Cs h) or 'dalrymple-rogers' (Delta = dx); see `sphval list`")

    # --- remedies for the scheme as written (off = the paper exactly) -------------------
    density_diffusion: str = _f("delta-sph", "density diffusion: 'none' (paper as written) or 'delta-sph' (Molteni-Colagrossi)")
    delta: float = _f(0.1, "delta-SPH coefficient (used when density_diffusion = 'delta-sph')", lo=0.0, hi=1.0)
    wall_model: str = _f("continuity", "how dummy-wall pressure is set (see `sphval list`): 'continuity' (dynamic wall), 'fixed-hydrostatic', 'adami' (Adami et al. 2012), 'adami-free-slip' or 'adami-free-slip-bed' (free slip on the bed only)")
    wall_pressure: str = _f("non-negative", "clamp on the wall model's pressure in eq. (11): 'eos' (none: can pull) or 'non-negative' (clamped at 0: walls push, never pull)")
    artificial_viscosity: str = _f("none", "artificial viscosity: 'none' (the paper) or 'monaghan' (coefficient av_alpha)")
    av_alpha: float = _f(0.01, "Monaghan artificial viscosity coefficient alpha (artificial_viscosity = 'monaghan')", lo=0.0, hi=1.0)

    # --- gate (optional; the paper's release is instantaneous) ---------------------------
    gate: str = _f("none", "gate at x = d1 lifted by a prescribed motion: 'none', 'constant-speed', 'constant-acceleration', 'polynomial'")
    gate_speed: float = _f(1.4, "gate lift speed V [m/s] (gate = 'constant-speed'; 0 = a gate that stays closed)", unit="m/s", lo=0.0, hi=100.0)
    gate_acceleration: float = _f(10.0, "gate lift acceleration a [m/s^2] (gate = 'constant-acceleration')", unit="m/s^2", lo=0.0, hi=1e4, lo_open=True)
    gate_coefficients: tuple = _f((), "gate lift z = sum_k c_k t^k, the coefficients c_1, c_2, ... [m/s^k] (gate = 'polynomial')", unit="m/s^k", lo=-1e6, hi=1e6)
    gate_slip: str = _f("free-slip", "the gate's wall condition: 'free-slip' (it slides past the water without dragging it) or 'no-slip' (its lift velocity enters the viscous and strain-rate terms)", one_of=("free-slip", "no-slip"))

    # --- time integration -------------------------------------------------------------------
    integrator: str = _f("leapfrog", "time integrator (see `sphval list`): 'leapfrog' (three neighbour passes a step) or 'staggered' (two: the density and strain rates in one pass at x^{n+1})")
    start: str = _f("none", "how the run leaves the initial state (see `sphval list`): 'none' (released at t = 0) or 'damped' (velocity damping over start_damping_time, its work in the energy budget)")
    start_damping_time: float = _f(0.1, "length t_d of the damped start's window [s] (start = 'damped'; must be below t_end)", unit="s", lo=0.0, hi=1e4, lo_open=True)
    timestep: str = _f("adaptive", "'adaptive' (CFL, force and viscous limits) or 'fixed'")
    dt: float = _f(5.0e-6, "time step when timestep = 'fixed' [s] (paper: 5e-6 in 2D at dx = 1 mm, 2e-5 in 3D at 0.01 m; the 'paper' scheme scales it with dx)", unit="s", lo=0.0, hi=1.0, lo_open=True)
    cfl: float = _f(0.2, "acoustic CFL number: dt <= cfl h / (c + max|u|)", lo=0.0, hi=1.0, lo_open=True)
    force_cfl: float = _f(0.25, "force limit: dt <= force_cfl sqrt(h / max|a|)", lo=0.0, hi=1.0, lo_open=True)
    viscous_cfl: float = _f(0.125, "viscous limit: dt <= viscous_cfl h^2 / (nu + max nu_t)", lo=0.0, hi=1.0, lo_open=True)
    t_end: float = _f(0.25, "physical end time [s]", unit="s", lo=0.0, hi=1e4, lo_open=True)

    # --- neighbours ---------------------------------------------------------------------------
    skin: float = _f(0.2, "Verlet skin in units of h: pairs are rebuilt when a particle moved skin/2", unit="h", lo=0.0, hi=2.0)

    # --- output and diagnostics ---------------------------------------------------------
    sample_interval: float = _f(0.0025, "time between diagnostic samples [s]", unit="s", lo=0.0, hi=1e4, lo_open=True)
    snapshot_times: tuple = _f((), "times [s] at which particle snapshots are written", unit="s", lo=0.0, hi=1e4)
    front_estimator: str = _f("main_body", "default surge-front estimator (see `sphval list`)")
    front_min_neighbours: int = _f(4, "main_body estimator: fluid neighbours a front particle must have", lo=0, hi=100_000)
    density_error_limit: float = _f(0.1, "stop the run when max |rho/rho0 - 1| exceeds this", lo=0.0, hi=10.0, lo_open=True)
    probe_x: float = _f(-1.0, "velocity probe position x [m] (negative: no probe)", unit="m", lo=-100.0, hi=100.0)
    probe_y: float = _f(0.0, "velocity probe position y [m] (3D: across the tank; 2D: height)", unit="m", lo=-100.0, hi=100.0)
    probe_z: float = _f(0.0, "3D only: velocity probe height [m]", unit="m", lo=-100.0, hi=100.0)
    pressure_probes: str = _f("", "pressure probes 'NAME:x:z,...' (2D) or 'NAME:x:y:z,...' (3D) [m], written to probes.csv (see sphval.solver.probes)", unit="m")
    level_probes: str = _f("", "water-level gauges 'x1,x2,...' (2D) or 'x:y,...' (3D) [m], written to probes.csv", unit="m")
    probe_rate: float = _f(2000.0, "sampling rate of probes.csv [Hz] (values linearly interpolated between the steps bracketing each sample time)", unit="Hz", lo=0.0, hi=1e7, lo_open=True)
    pressure_probe_offset: float = _f(1.0, "a pressure probe on a wall is evaluated this far into the fluid along the wall normal [units of h]", unit="h", lo=0.0, hi=4.0)
    pressure_sensor_size: float = _f(0.0, "diameter of a wall pressure sensor's face [m]: its pwall_ value is averaged over points across the face at most h/2 apart (0 = the probe point alone)", unit="m", lo=0.0, hi=1.0)
    probe_min_fill: float = _f(0.1, "a pressure probe is missing (empty) where the fluid fills less of its kernel support: sum over fluid of V_b W < this", lo=0.0, hi=1.0, lo_open=True)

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
    if isinstance(value, str) and "_" in value and isinstance(default, (int, float, tuple)):
        # Python reads "0_1" as 1: digit grouping is not a number on the command line
        raise ConfigError(f"{key}={value!r} is not a valid {type(default).__name__} (no '_' in numbers)")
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




def field_units() -> dict[str, str]:
    """Field name -> SI unit ("" for a dimensionless number or a name)."""
    return {name: f.metadata.get("unit", "") for name, f in FIELDS.items()}


def _check_range(name: str, value, meta) -> None:
    """Raise ConfigError unless ``value`` lies in the range of ``meta`` (``lo``, ``hi``,
    ``lo_open``, ``hi_open``) and is finite."""
    lo, hi = meta["lo"], meta.get("hi")
    lo_open, hi_open = meta.get("lo_open", False), meta.get("hi_open", False)
    if hi is None:
        if value < lo or (lo_open and value == lo):
            raise ConfigError(f"{name}={value} is out of range; allowed {'>' if lo_open else '>='} {lo}")
        return
    bad = (value < lo or (lo_open and value == lo) or value > hi or (hi_open and value == hi)
           or not math.isfinite(value))
    if bad:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        raise ConfigError(f"{name}={value!r} is out of range; allowed {lb}{lo}, {hi}{rb}")


def check_finite(cfg: SimConfig) -> None:
    """Raise ConfigError for NaN or inf in any number field."""
    for name, f in FIELDS.items():
        v = getattr(cfg, name)
        if isinstance(f.default, float) and not math.isfinite(v):
            raise ConfigError(f"{name}={v!r} is not a finite number")


def check_fields(cfg: SimConfig) -> None:
    """Check every field against its metadata (``one_of``, the range, ``only_dim``), in
    field order; a tuple field's range applies to each of its values."""
    for name, f in FIELDS.items():
        meta, value = f.metadata, getattr(cfg, name)
        if meta.get("only_dim", cfg.dim) != cfg.dim:
            continue
        if "one_of" in meta and value not in meta["one_of"]:
            allowed = meta["one_of"]
            if isinstance(f.default, str):
                raise ConfigError(f"{name}={value!r} is not known; allowed: {', '.join(allowed)}")
            raise ConfigError(f"{name}={value!r} is out of range; allowed "
                              + " or ".join(str(a) for a in allowed))
        if "lo" in meta:
            for v in (value if isinstance(value, tuple) else (value,)):
                _check_range(name, v, meta)


def check_consistency(cfg: SimConfig) -> None:
    """The rules that tie fields together: a polynomial gate has coefficients, a gate needs
    a dry bed, the velocity probe and the snapshot times lie inside the tank and the run,
    the column fits in the tank, and dx resolves the smallest water body with 4 particles."""
    if cfg.gate == "polynomial" and not cfg.gate_coefficients:
        raise ConfigError("gate_coefficients is empty; gate = 'polynomial' needs c_1, c_2, ...")
    if cfg.gate != "none" and cfg.downstream_depth > 0:
        raise ConfigError(f"gate={cfg.gate!r} with downstream_depth={cfg.downstream_depth}: "
                          "a gate needs a dry bed; allowed downstream_depth = 0")
    if cfg.probe_x >= 0 and cfg.probe_x > cfg.tank_length:
        raise ConfigError(f"probe_x={cfg.probe_x} is outside the tank; allowed [0, {cfg.tank_length}]")
    for t in cfg.snapshot_times:
        _check_range("snapshot_times", t, {"lo": 0.0, "hi": cfg.t_end})
    if cfg.start == "damped" and cfg.start_damping_time >= cfg.t_end:
        raise ConfigError(f"start_damping_time={cfg.start_damping_time!r} is not below "
                          f"t_end={cfg.t_end!r}; the damped start must end before the run does")
    if cfg.column_width > cfg.tank_length:
        raise ConfigError(f"column_width={cfg.column_width} exceeds tank_length={cfg.tank_length}")
    smallest = min([cfg.column_width, cfg.column_height]
                   + ([cfg.downstream_depth] if cfg.downstream_depth > 0 else [])
                   + ([cfg.tank_width] if cfg.dim == 3 else []))
    if smallest / cfg.dx < 4.0 - 1e-9:
        raise ConfigError(
            f"dx={cfg.dx} is too coarse: the smallest water body ({smallest} m) needs at least 4 "
            f"particles across; allowed dx <= {smallest / 4.0:g}")

"""A run's configuration resolved and validated: the named schemes, the registry checks.

:func:`resolve` builds a :class:`~sphval.solver.config.SimConfig` in layers: the field
defaults, then the case preset (:mod:`sphval.solver.cases`), then the named scheme
(:data:`SCHEMES`), then the user's overrides (``--dx``, ``--set KEY=VALUE``, an experiment
file). :func:`validate` checks the fields (:mod:`sphval.solver.config`) and every model,
case, front estimator and probe name against its registry. Unknown keys and out-of-range
values raise :class:`ConfigError` with a one-line message naming the bad value and the
allowed range.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from .cases import CASES
from .checks import check_geometry
from .config import (
    FIELDS,
    SimConfig,
    check_consistency,
    check_fields,
    check_finite,
    coerce,
)
from .eos import check_flow_mach, sound_speed_for_flow, sound_speed_for_ratio
from .errors import ConfigError
from .fronts import FRONT_ESTIMATORS
from .limits import check_derived
from .models import REGISTRIES, canonical_parameters
from .probes import check_probes

# The paper's scheme as one named scheme (``--scheme paper``, ``scheme = "paper"`` in an
# experiment): the settings in which it differs from the default, or which the paper leaves
# open and we had to choose, with the paper's value where it gives one. Every run records all
# of them in config.json. ``timestep = "fixed"`` comes with dt from :func:`paper_dt`.
PAPER_AS_WRITTEN = {
    "kernel": "double-cosine",
    "h_over_dx": 1.3,
    "density_diffusion": "none",
    "wall_pressure": "eos",
    "artificial_viscosity": "none",
    "timestep": "fixed",
    "wall_model": "continuity",
    "k_closure": "mixing-length",
}
# what the paper says about each setting: "specified" (its value is the paper's) or
# "open" (the paper does not say; the value is our choice, named in SCHEME_REASONS)
PAPER_SPECIFIES = {
    "kernel": "specified", "h_over_dx": "open", "density_diffusion": "specified",
    "wall_pressure": "open", "artificial_viscosity": "specified", "timestep": "specified",
    "wall_model": "open", "k_closure": "open",
}
SCHEME_REASONS = {
    "kernel": "the double-cosine lattice rearranges under its own weight (at every h/dx "
              "tried); Wendland C2 keeps it",
    "h_over_dx": "not given by the paper; 1.3 for the paper's scheme, 1.5 is the usual choice "
                 "with Wendland C2",
    "density_diffusion": "the smallest standard remedy for the pressure checkerboard of the "
                         "scheme as written",
    "wall_pressure": "not given by the paper; EOS (15) gives a receding dummy wall a negative "
                     "pressure that holds fluid on the wall, the default clamps it at 0",
    "artificial_viscosity": "off in both: it slows the front",
    "timestep": "the paper's fixed dt (5e-6 s at dx = 1 mm in 2D, 2e-5 s at 0.01 m in 3D), "
                "scaled with dx at other spacings (a choice: constant c dt / dx); the default "
                "adapts dt to the CFL, force and viscous limits",
    "wall_model": "not given by the paper (dummy particles only): both use the dynamic wall "
                  "(density by continuity, pressure by EOS (15)); 'fixed-hydrostatic', "
                  "'adami', 'adami-free-slip' and 'adami-free-slip-bed' are the alternatives",
    "k_closure": "the paper's k = -R_ii/2 is circular: both use k = C_I (Cs h)^2 2S:S; "
                 "'dalrymple-rogers' (k = C_I dx^2 2S:S) is the alternative",
}
SCHEMES = {"default": {}, "paper": PAPER_AS_WRITTEN}


# the sound-speed entries that compute c from the case: their parameter and c(parameter, g, depth)
_SOUND_SPEED_RULES = {
    "ratio": ("sound_speed_ratio", sound_speed_for_ratio),
    "flow": ("sound_speed_flow_factor", sound_speed_for_flow),
}


def resolve_sound_speed(values: dict, overrides: dict) -> None:
    """Set ``values['sound_speed']`` from the case where ``sound_speed_model`` computes it
    ('ratio': from H1; 'flow': from the deepest initial water): the sound speed recorded in
    config.json is the one the run uses. A sound speed given alone selects 'fixed' (it is the
    one used); given beside a model that computes it, it is refused (one of them would be
    silently dropped)."""
    if "sound_speed" in overrides and "sound_speed_model" not in overrides:
        values["sound_speed_model"] = "fixed"  # a sound speed given alone is the one used
        return
    model = values.get("sound_speed_model", FIELDS["sound_speed_model"].default)
    if model not in _SOUND_SPEED_RULES:
        return
    param, rule = _SOUND_SPEED_RULES[model]
    if "sound_speed" in overrides:
        raise ConfigError(f"sound_speed_model={model} sets sound_speed from {param}; "
                          "give one of them, not both (or sound_speed_model=fixed)")
    factor = values.get(param, FIELDS[param].default)
    g = values.get("gravity", FIELDS["gravity"].default)
    h1 = values.get("column_height", FIELDS["column_height"].default)
    h2 = values.get("downstream_depth", FIELDS["downstream_depth"].default)
    numbers = all(isinstance(v, (int, float)) and math.isfinite(v) for v in (factor, g, h1, h2))
    if numbers and factor > 0 and g >= 0 and h1 > 0:  # else the field checks say what is wrong
        depth = h1 if model == "ratio" else max(h1, h2)
        values["sound_speed"] = rule(factor, g, depth)


def paper_dt(case: str, dx: float) -> float:
    """The paper's fixed time step at spacing ``dx``: ``Case.paper_dt`` at ``Case.paper_dx``
    (5e-6 s at 1 mm in 2D, 2e-5 s at 0.01 m in 3D), scaled linearly with dx at other
    spacings. A choice (the paper ran one dx per case): it keeps the acoustic Courant number
    c dt / dx the paper's (0.175 in 2D, 0.07 in 3D)."""
    c = CASES[case]
    return c.paper_dt * dx / c.paper_dx


def scheme_of(config: dict[str, Any]) -> str:
    """'paper as written', 'default', or 'custom: ...' (the settings that differ from the
    default) for a configuration's scheme settings (:data:`PAPER_AS_WRITTEN`; the paper's
    scheme also needs the dt of :func:`paper_dt`)."""
    get = {k: config.get(k, FIELDS[k].default) for k in PAPER_AS_WRITTEN}
    if all(get[k] == v for k, v in PAPER_AS_WRITTEN.items()):
        case, dx = config.get("case", FIELDS["case"].default), config.get("dx", FIELDS["dx"].default)
        dt = config.get("dt", FIELDS["dt"].default)
        try:
            want = paper_dt(case, dx)
        except KeyError:
            want = None
        if want is not None and math.isclose(dt, want, rel_tol=1e-9):
            return "paper as written"
        return f"custom: paper's settings with dt={dt:g}"
    diff = [f"{k}={get[k]}" for k in PAPER_AS_WRITTEN if get[k] != FIELDS[k].default]
    return "default" if not diff else "custom: " + ", ".join(diff)


def validate(cfg: SimConfig) -> SimConfig:
    """Check every field; return the config unchanged or raise ConfigError. The numbers are
    checked against the field metadata of :mod:`sphval.solver.config`; the case, the model
    names (the registries of :mod:`sphval.solver.models`), the front estimator and the
    probe lists against what the solver knows."""
    def choice(name, value, allowed, hint=""):
        if value not in allowed:
            raise ConfigError(f"{name}={value!r} is not known; allowed: {', '.join(allowed)}{hint}")

    check_finite(cfg)  # NaN or inf in any number (ranges are checked below)
    choice("case", cfg.case, CASES)
    for selector, (_, registry) in REGISTRIES.items():
        hint = (" (alpha is now av_alpha: set artificial_viscosity=monaghan av_alpha=VALUE)"
                if selector == "artificial_viscosity" else "")
        choice(selector, getattr(cfg, selector), registry, hint)
    choice("front_estimator", cfg.front_estimator, FRONT_ESTIMATORS)
    check_fields(cfg)
    check_derived(cfg)  # the limits that depend on other fields (sphval.solver.limits)
    check_probes(cfg)  # the probe lists parse and every point lies in the tank
    check_consistency(cfg)
    check_flow_mach(cfg)  # the Mach bound of the sound speed (sphval.solver.eos)
    wall_needs_sums = REGISTRIES["wall_model"][1][cfg.wall_model].compiled == 1
    problem = REGISTRIES["integrator"][1][cfg.integrator].extra.cannot_honour(cfg, wall_needs_sums)
    if problem:  # a setting the selected integrator cannot run (sphval.solver.integrators)
        raise ConfigError(problem)
    check_geometry(cfg)  # every position against the whole geometry (sphval.solver.checks)
    return cfg


def canonical(cfg: SimConfig) -> SimConfig:
    """The parameters of every model that is not selected (e.g. ``cs`` with ``turbulence =
    "none"``, ``delta`` with ``density_diffusion = "none"``, ``dt`` with an adaptive step) set
    to their field defaults: two configurations that run the same physics get the same
    config.json and the same cache key."""
    values = {f: getattr(cfg, f) for f in FIELDS}
    return dataclasses.replace(cfg, **canonical_parameters(
        values, {f: FIELDS[f].default for f in FIELDS}))


def resolve(case: str, overrides: dict[str, Any] | None = None,
            scheme: str | None = None) -> SimConfig:
    """Field defaults, then the case preset, then the named ``scheme`` (:data:`SCHEMES`;
    ``overrides`` may name it as ``"scheme"``), then ``overrides``; validated and
    canonicalised (:func:`canonical`)."""
    if case not in CASES:
        raise ConfigError(f"unknown case {case!r}; allowed: {', '.join(CASES)}")
    overrides = dict(overrides or {})
    scheme = overrides.pop("scheme", None) if scheme is None else scheme
    overrides.pop("scheme", None)
    scheme = "default" if scheme is None else str(scheme)
    if scheme not in SCHEMES:
        raise ConfigError(f"scheme={scheme!r} is not known; allowed: {', '.join(SCHEMES)}")
    values = dict(CASES[case].defaults)
    values["case"] = case
    other = overrides.get("case", case)
    if other != case:
        # the geometry comes from the preset: a different `case` would relabel it
        raise ConfigError(f"case={other!r} cannot override the preset {case!r}: give the case "
                          "itself (`sphval run CASE`, or `case` in an experiment)")
    preset = {k: v for k, v in SCHEMES[scheme].items() if k not in overrides}
    values.update(preset)
    for key, value in overrides.items():
        values[key] = coerce(key, value)
    for key in values:
        if key not in FIELDS:
            raise ConfigError(f"unknown configuration key {key!r}")
    resolve_sound_speed(values, overrides)
    if preset.get("timestep") == "fixed" and "dt" not in overrides:
        values["dt"] = paper_dt(case, values.get("dx", FIELDS["dx"].default))
    if "snapshot_times" not in overrides:
        # the preset's snapshot times that fall inside a shortened run
        t_end = values.get("t_end", FIELDS["t_end"].default)
        values["snapshot_times"] = tuple(t for t in values.get("snapshot_times", ()) if t <= t_end)
    return canonical(validate(SimConfig(**values)))


def _legacy(d: dict[str, Any]) -> dict[str, Any]:
    """Read a config.json written before the model registries: ``artificial_viscosity`` was
    the coefficient alpha (0 = off)."""
    av = d.get("artificial_viscosity")
    if isinstance(av, (int, float)) and not isinstance(av, bool):
        d["artificial_viscosity"] = "monaghan" if av > 0 else "none"
        if av > 0:
            d["av_alpha"] = float(av)
    return d


def from_dict(d: dict[str, Any]) -> SimConfig:
    """Rebuild a config from ``config.json`` (keys must all be known)."""
    d = _legacy(dict(d))
    values = {k: coerce(k, v) for k, v in d.items()}
    return canonical(validate(SimConfig(**values)))

"""Where the probes are, and whether the geometry allows them there, at every dx.

The probe lists of a configuration parse into :class:`PressureProbe` and :class:`LevelProbe`
(:func:`build_probes`, used by the sampler of :mod:`sphval.solver.probes` and by the checks
before a run). Every rule below is geometric: it compares the positions with the tank's
planes and the obstacle boxes, to :data:`POSITION_EPS_M` (the rounding of typed
coordinates), never with a distance in dx, so that a configuration means the same at every
resolution.

Pressure probe
    Must lie in the tank and not inside an obstacle: a point strictly inside a box (deeper
    than :data:`POSITION_EPS_M` past every face; the bed under it is no face) is refused,
    however thin the box and however coarse dx. A probe *on* a wall face - a tank wall, the
    floor, a side or the top of a box - is a wall sensor: it gets that face's unit normal
    into the fluid, is evaluated ``pressure_probe_offset * h`` along it, and is also read
    on the face itself (``pwall_`` / ``pwallg_`` columns). A probe anywhere else is a point
    probe in the water, evaluated where it is.

Level gauge
    A vertical line at a horizontal position. It must lie strictly inside the tank and at
    least :data:`GAUGE_WALL_MARGIN_H` h from every vertical wall - the tank's walls and the
    sides of every obstacle (horizontal distance to the box's footprint) - and not on an
    obstacle: within h of a wall the kernel sum of the fluid fraction misses the wall's side
    of its support (nothing is mirrored there), so the level reads too low and the
    integrated depth up to half (on the wall itself, with the default Wendland kernel, the
    level reads 0 under 0.3 m of water and the depth half of it; at h from the wall the
    level is within 0.04 dx and the depth within 2.5 %, on a lattice at rest with h = 1, 1.5
    or 2 dx: ``tests/solver/test_probe_placement.py``, docs/pressure.md).

:func:`check_placement` adds the rules that need the evaluation points and the sensors'
faces (called by :func:`sphval.solver.checks.check_geometry`, so every resolved
configuration passes through it): an evaluation point inside an obstacle or outside the
tank, a wall sensor's face (``pressure_sensor_size`` across) past the edge of its wall face
or into an obstacle, the velocity probe outside the tank or inside an obstacle. Each refusal
is one line (:class:`ProbeError`, a :class:`~sphval.solver.errors.ConfigError`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError
from .geometry import Box, TankGeometry, tank_geometry

#: positions closer than this [m] are the same (a probe typed on a face is on it)
POSITION_EPS_M = 1e-9
#: a level gauge keeps at least this many smoothing lengths h from every vertical wall
GAUGE_WALL_MARGIN_H = 1.0


class ProbeError(ConfigError):
    """A probe list does not parse or names a point the geometry does not allow."""


@dataclass(frozen=True)
class PressureProbe:
    name: str
    point: tuple  # where it was asked for [m]
    normal: tuple  # unit normal into the fluid of the wall it sits on (zeros: not on a wall)
    eval_point: tuple  # point + offset * normal [m]

    @property
    def on_wall(self) -> bool:
        """A probe on a wall is also read as the experiment's sensor (module docstring)."""
        return any(self.normal)


@dataclass(frozen=True)
class LevelProbe:
    index: int  # 1, 2, ... in the order given
    horizontal: tuple  # (x,) in 2D, (x, y) in 3D [m]


def _fmt(point) -> str:
    return "(" + ", ".join(f"{v:g}" for v in point) + ")"


def _floats(parts, text):
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise ProbeError(f"probe {text!r}: coordinates must be numbers") from None
    if not all(math.isfinite(v) for v in values):
        raise ProbeError(f"probe {text!r}: coordinates must be finite")
    return values


def parse_pressure_probes(text: str, dim: int) -> list[tuple[str, tuple]]:
    """``"NAME:x:z,..."`` (2D) or ``"NAME:x:y:z,..."`` (3D) -> [(name, coords)]."""
    out: list[tuple[str, tuple]] = []
    for item in (s.strip() for s in text.split(",")):
        if not item:
            continue
        parts = item.split(":")
        if len(parts) != dim + 1 or not parts[0].strip():
            form = "NAME:x:z" if dim == 2 else "NAME:x:y:z"
            raise ProbeError(f"pressure probe {item!r}: expected {form}")
        name = parts[0].strip()
        if not all(c.isalnum() or c in "_-" for c in name):
            raise ProbeError(f"pressure probe name {name!r}: use letters, digits, '_' or '-'")
        if name in (n for n, _ in out):
            raise ProbeError(f"pressure probe name {name!r} is given twice")
        out.append((name, _floats(parts[1:], item)))
    return out


def parse_level_probes(text: str, dim: int) -> list[tuple]:
    """``"x1,x2,..."`` (2D) or ``"x:y,..."`` (3D) -> [horizontal coords]."""
    out = []
    for item in (s.strip() for s in text.split(",")):
        if not item:
            continue
        parts = item.split(":")
        if len(parts) != dim - 1:
            form = "x" if dim == 2 else "x:y"
            raise ProbeError(f"level probe {item!r}: expected {form}")
        out.append(_floats(parts, item))
    return out


def _surfaces(geom: TankGeometry):
    """Every wall surface as (axis, plane value, unit normal sign into the fluid, box the
    face spans in the other axes or None for an unbounded tank plane)."""
    d = geom.dim
    out = [(0, 0.0, +1.0, None), (0, geom.length, -1.0, None), (d - 1, 0.0, +1.0, None)]
    if d == 3:
        out += [(1, 0.0, +1.0, None), (1, geom.width, -1.0, None)]
    for box in geom.obstacles:
        for k in range(d - 1):
            out += [(k, box.lo[k], -1.0, box), (k, box.hi[k], +1.0, box)]
        if box.hi[-1] < geom.wall_height:  # the top face of a box lower than the walls
            out.append((d - 1, box.hi[-1], +1.0, box))
    return out


def wall_normal(point, geom: TankGeometry, tol: float = POSITION_EPS_M) -> np.ndarray:
    """Unit normal into the fluid of the wall surface nearest ``point`` when that surface
    is within ``tol``; zeros when the point is farther than ``tol`` from every wall."""
    p = np.asarray(point, dtype=float)
    best, normal = np.inf, np.zeros(geom.dim)
    for axis, plane, sign, box in _surfaces(geom):
        if box is not None:  # the face exists only over the box's extent in the other axes
            others = [k for k in range(geom.dim) if k != axis]
            if any(p[k] < box.lo[k] - tol or p[k] > box.hi[k] + tol for k in others):
                continue
        dist = abs(p[axis] - plane)
        if dist <= tol and dist < best:
            best = dist
            normal = np.zeros(geom.dim)
            normal[axis] = sign
    return normal


#: the wall sensor's two estimators, in the order of their probes.csv columns: the column
#: prefix of each, by the name of the signal the validation stage scores it as
WALL_SENSOR_PREFIXES = {"wall": "pwall_",  # extrapolated with the fluid's acceleration a_f
                        "wall_fixed": "pwallg_"}  # Adami's form with the wall's a_w = 0


def probe_columns(pressure: list[PressureProbe], levels: list[LevelProbe]) -> list[str]:
    """The columns of probes.csv, in order: the time, each point probe, each gauge's level
    and then its integrated depth, and every wall sensor's estimators
    (:data:`WALL_SENSOR_PREFIXES`)."""
    sensors = [p for p in pressure if p.on_wall]
    return (["t_s"] + [f"p_{p.name}_Pa" for p in pressure]
            + [f"level_{g.index}_m" for g in levels] + [f"depth_{g.index}_m" for g in levels]
            + [f"{prefix}{p.name}_Pa" for prefix in WALL_SENSOR_PREFIXES.values()
               for p in sensors])


def wall_face_extent(point, normal, geom: TankGeometry,
                     tol: float = POSITION_EPS_M) -> list[tuple[int, float, float]]:
    """The extent of the wall face a probe on a wall sits on, as (axis, lo, hi) for each axis
    along the face (a tank wall spans the tank up to the walls' height, a box face the
    box); [] for a probe not on a wall (``normal`` all zero)."""
    p = np.asarray(point, dtype=float)
    n = np.asarray(normal, dtype=float)
    d = geom.dim
    tank_hi = [geom.length] + ([geom.width] if d == 3 else []) + [geom.wall_height]
    for axis, plane, sign, box in _surfaces(geom):
        if n[axis] != sign or abs(p[axis] - plane) > tol:
            continue
        others = [k for k in range(d) if k != axis]
        if box is None:
            return [(k, 0.0, float(tank_hi[k])) for k in others]
        if all(box.lo[k] - tol <= p[k] <= box.hi[k] + tol for k in others):
            return [(k, float(box.lo[k]), float(box.hi[k])) for k in others]
    return []


def inside_box(point, box: Box, depth: float = POSITION_EPS_M) -> bool:
    """True when ``point`` lies inside ``box`` deeper than ``depth`` from every face (the
    bed z = 0 under an obstacle is no face)."""
    d = len(point)
    for k in range(d):
        lo = box.lo[k] + depth if k < d - 1 else box.lo[k]
        if not (lo < point[k] < box.hi[k] - depth):
            return False
    return True


def obstacle_containing(point, geom: TankGeometry) -> Box | None:
    """The obstacle box ``point`` lies strictly inside (past every face by more than
    :data:`POSITION_EPS_M`), or None: decided from the boxes alone, at every dx."""
    return next((box for box in geom.obstacles if inside_box(point, box)), None)


def _box_text(box: Box) -> str:
    return f"x {box.lo[0]:g}..{box.hi[0]:g}, y {box.lo[1]:g}..{box.hi[1]:g}, z 0..{box.hi[-1]:g}"


def _inside_tank(p, geom: TankGeometry, tol: float = POSITION_EPS_M) -> bool:
    hi = geom.interior_hi
    return all(-tol <= p[k] <= hi[k] + tol for k in range(geom.dim))


def gauge_walls(hz, geom: TankGeometry) -> list[tuple[float, str]]:
    """(horizontal distance [m], what) from a level gauge's vertical line at ``hz`` to every
    vertical wall: the tank's walls and each obstacle's footprint (0 on or over it)."""
    names = ("x", "y")
    hi = [geom.length] + ([geom.width] if geom.dim == 3 else [])
    out = []
    for k, top in enumerate(hi):
        out.append((hz[k], f"the wall {names[k]} = 0"))
        out.append((top - hz[k], f"the wall {names[k]} = {top:g}"))
    for box in geom.obstacles:
        gap = [max(box.lo[k] - hz[k], 0.0, hz[k] - box.hi[k]) for k in range(geom.dim - 1)]
        out.append((math.hypot(*gap), f"the obstacle {_box_text(box)}"))
    return out


def _check_gauge(k: int, hz, geom: TankGeometry, h: float) -> None:
    """A level gauge strictly inside the tank, off every obstacle and at least
    :data:`GAUGE_WALL_MARGIN_H` h from every vertical wall (module docstring)."""
    if not _inside_tank(tuple(hz) + (0.0,), geom):
        raise ProbeError(f"level probe {k} at {_fmt(hz)} is outside the tank")
    for box in geom.obstacles:
        if all(box.lo[i] + POSITION_EPS_M < hz[i] < box.hi[i] - POSITION_EPS_M
               for i in range(geom.dim - 1)):
            raise ProbeError(f"level probe {k} at {_fmt(hz)} stands on the obstacle "
                             f"{_box_text(box)}: its vertical line passes through the solid; "
                             "move it into the water")
    margin = GAUGE_WALL_MARGIN_H * h
    dist, what = min(gauge_walls(hz, geom))
    if dist < margin - POSITION_EPS_M:
        hi = [geom.length] + ([geom.width] if geom.dim == 3 else [])
        allowed = ", ".join(f"{'xy'[i]} in [{margin:.4g}, {hi[i] - margin:.4g}]"
                            for i in range(geom.dim - 1))
        raise ProbeError(f"level probe {k} at {_fmt(hz)} is {dist:.4g} m from {what}: a gauge "
                         f"must be at least h = {margin:.4g} m from every wall (nearer, its "
                         f"kernel sum misses the wall's side and reads too little water); "
                         f"allowed {allowed}, and h from every obstacle")


def build_probes(cfg, geom: TankGeometry) -> tuple[list[PressureProbe], list[LevelProbe]]:
    """The configured probes with their wall normals and evaluation points; ProbeError for a
    pressure probe outside the tank or inside an obstacle and for a level gauge the rules
    of the module docstring refuse."""
    pressure = []
    for name, point in parse_pressure_probes(cfg.pressure_probes, cfg.dim):
        if not _inside_tank(point, geom):
            raise ProbeError(f"pressure probe {name} at {_fmt(point)} is outside the tank")
        box = obstacle_containing(point, geom)
        if box is not None:
            raise ProbeError(f"pressure probe {name} at {_fmt(point)} is inside the obstacle "
                             f"{_box_text(box)}; put it on a face or in the water")
        n = wall_normal(point, geom)
        ev = np.asarray(point) + cfg.pressure_probe_offset * cfg.h * n
        pressure.append(PressureProbe(name, tuple(point), tuple(float(v) for v in n),
                                      tuple(float(v) for v in ev)))
    levels = []
    for k, hz in enumerate(parse_level_probes(cfg.level_probes, cfg.dim), start=1):
        _check_gauge(k, hz, geom, cfg.h)
        levels.append(LevelProbe(k, tuple(hz)))
    return pressure, levels


def check_probes(cfg) -> None:
    """Raise :class:`ProbeError` (a ConfigError) when a probe list is malformed or names a
    point :func:`build_probes` refuses (used by validate)."""
    build_probes(cfg, tank_geometry(cfg))


def _check_sensor_face(cfg, geom, probe: PressureProbe) -> None:
    """A wall sensor's face (``pressure_sensor_size`` across, centred on the probe) must lie on
    its wall face: not past an edge of it (into the floor, off a box) nor into an obstacle."""
    if not probe.on_wall or cfg.pressure_sensor_size <= 0:
        return  # a probe off every wall, or a sensor of no size, is a point: it has no face
    radius = 0.5 * cfg.pressure_sensor_size
    axes = "xyz" if cfg.dim == 3 else "xz"
    eps = POSITION_EPS_M
    for k, lo, hi in wall_face_extent(probe.point, probe.normal, geom):
        c = probe.point[k]
        reach = c - radius if c - radius < lo - eps else c + radius
        if reach < lo - eps or reach > hi + eps:
            raise ProbeError(
                f"pressure sensor {probe.name} at {_fmt(probe.point)}: its face "
                f"(pressure_sensor_size = {cfg.pressure_sensor_size:g} m across) reaches "
                f"{axes[k]} = {reach:g} m, past its wall face ({axes[k]} {lo:g}..{hi:g} m); "
                f"allowed pressure_sensor_size <= {2.0 * min(c - lo, hi - c):.4g} m")
        for sign in (-1.0, 1.0):  # the face's extreme points along this axis, a hair into
            edge = list(probe.point)  # the fluid (a floor face under a box is in the box)
            edge[k] = c + sign * radius
            nudged = [v + 1e-6 * n for v, n in zip(edge, probe.normal, strict=True)]
            for box in geom.obstacles:
                if inside_box(nudged, box, 0.0):
                    raise ProbeError(
                        f"pressure sensor {probe.name} at {_fmt(probe.point)}: its face "
                        f"(pressure_sensor_size = {cfg.pressure_sensor_size:g} m across) reaches "
                        f"{_fmt(edge)}, inside the obstacle x {box.lo[0]}..{box.hi[0]}; lower "
                        "pressure_sensor_size or move the sensor")


def check_placement(cfg, geom: TankGeometry) -> None:
    """Every probe against the whole geometry (module docstring): :func:`build_probes`'s
    rules, the evaluation points, the sensors' faces and the velocity probe."""
    for probe in build_probes(cfg, geom)[0]:
        box = obstacle_containing(probe.eval_point, geom)
        if box is not None:
            raise ProbeError(f"pressure probe {probe.name} at {_fmt(probe.point)} is "
                             f"evaluated at {_fmt(probe.eval_point)}, inside the obstacle "
                             f"{_box_text(box)}; put it on a face or in the water")
        if not _inside_tank(probe.eval_point, geom):
            raise ProbeError(f"pressure probe {probe.name} at {_fmt(probe.point)} is evaluated "
                             f"at {_fmt(probe.eval_point)}, outside the tank")
        _check_sensor_face(cfg, geom, probe)
    if cfg.probe_x >= 0:
        point = (cfg.probe_x, cfg.probe_y) + ((cfg.probe_z,) if cfg.dim == 3 else ())
        if not _inside_tank(point, geom):
            raise ProbeError(f"velocity probe (probe_x, probe_y{', probe_z' if cfg.dim == 3 else ''})"
                             f" = {_fmt(point)} is outside the tank")
        box = obstacle_containing(point, geom)
        if box is not None:
            raise ProbeError(f"velocity probe {_fmt(point)} is inside the obstacle x "
                             f"{box.lo[0]}..{box.hi[0]}, y {box.lo[1]}..{box.hi[1]}")

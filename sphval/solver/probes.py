"""Pressure probes and water-level gauges, sampled at a fixed physical rate into ``probes.csv``.

Both are interpolations from the fluid particles; the sampler reads nothing but the state
(positions, densities, pressures, kinds) and the constant particle masses, so it works with
any backend that produces that state.

Where the probes may be, and which of them are on a wall, is decided from the geometry
alone in :mod:`sphval.solver.probe_placement` (parsing, wall normals, the placement rules).

Pressure probe (``pressure_probes = "NAME:x:z,..."`` in 2D, ``"NAME:x:y:z,..."`` in 3D)
    A probe on a wall surface (a tank wall, the floor, or a face of an obstacle) is moved
    ``pressure_probe_offset * h`` (default h) into the fluid along that surface's normal, to
    the point x_s; a probe anywhere else is evaluated where it is. The pressure there is the Shepard-normalised kernel sum over fluid particles b

        p(x_s) = sum_b V_b p_b W(x_s - x_b, h) / sum_b V_b W(x_s - x_b, h),   V_b = m_b / rho_b,

    (Shepard 1968; the SPH form of e.g. Monaghan 2005, eq. (2.12) with the normalisation of
    Randles & Libersky 1996). It is *missing* (NaN, written as an empty field) where the
    fluid fills less than ``probe_min_fill`` (default 0.1) of the support, i.e.
    sum_b V_b W < probe_min_fill. No hydrostatic correction is added for the offset: on a
    vertical wall the offset is horizontal and changes nothing at rest; on a horizontal face
    (a box top) the value is that of the point h above it.

Level gauge (``level_probes = "x1,x2,..."`` in 2D, ``"x:y,..."`` in 3D)
    The kernel fluid fraction phi(z) = sum_b V_b W(x - x_b, h) over fluid particles b and
    their mirror images in the floor z = 0 is evaluated on the vertical line through the
    gauge at spacing dx/8; the level is the highest z where phi >= 0.5, the crossing located
    by linear interpolation between the two samples around it. 0 where phi < 0.5 everywhere
    (dry: with the mirror images a layer as thin as about h still reads its depth). A water
    body at rest reads its depth to a small fraction of dx (its particles' volumes fill up
    to the surface, where phi = 1/2).

Wall pressure sensor (the same probes, column ``pwall_NAME_Pa``)
    A pressure probe on a wall is also read as the experiment's sensor is: on the wall face
    itself, with the pressure extrapolated from the fluid to the face point x_s as Adami, Hu
    & Adams (2012, eq. (27)) extrapolate it to a wall particle,

        p_s = sum_f [p_f + rho_f (g - a_f) . (x_s - x_f)] W(x_s - x_f, h) / sum_f W(x_s - x_f, h),

    with a_f the fluid particle's acceleration; missing where sum_f V_f W < probe_min_fill.
    Column ``pwallg_NAME_Pa`` is the same sum in Adami et al.'s own form, with the *wall's*
    acceleration a_w in place of a_f (zero for the fixed walls the sensors sit on), so only
    the hydrostatic term g . (x_s - x_f) extrapolates: it is the pressure the ``adami`` wall
    model itself puts on its wall particles (``walls.py``). The two differ by
    sum_f rho_f a_f . (x_f - x_s) W / sum_f W, which during an impact is the decelerating
    fluid's (noisy) acceleration times a distance of up to a kernel support.
    With ``pressure_sensor_size`` > 0 (the sensor's diameter [m]) the value is averaged over
    points across the face at most h/2 apart (2D: a segment along the wall; 3D: a disc), so a
    sensor larger than h reads the mean over its face. Each sample is the time average over
    its interval [t_k - T/2, t_k + T/2), T = 1/probe_rate, of the values at every step inside
    it (weighted by each step's share of the interval), not a point value: what lies above
    the sampling rate is averaged out instead of folded into the band (no aliasing).

Integrated level (column ``depth_N_m``)
    The depth of the gauge's water column as the integral of the fluid fraction over the
    vertical line, d = integral_0^top phi(z) dz (trapezoidal on the dx/8 grid, mirror
    images in the floor included): a droplet or splash overhead adds its volume, not its
    height, so it cannot fake a level. Reported beside the highest-crossing level, whose
    spread from it is the estimators' disagreement.

Sampling at a fixed rate with an adaptive time step
    Sample times are k / probe_rate (k = 0, 1, ...). The probes are evaluated at the start
    and at the end of every step that crosses a sample time (the two step ends bracketing
    it), and the sample is the linear interpolation in time between those two evaluations;
    a step that crosses several sample times (dt > 1/probe_rate) fills all of them from the
    same two evaluations. A missing bracket makes the sample missing.
"""

from __future__ import annotations

import numpy as np

from .geometry import FLUID, TankGeometry
from .probe_placement import (  # the probes' placement, re-exported for existing callers
    WALL_SENSOR_PREFIXES,
    LevelProbe,
    PressureProbe,
    ProbeError,
    build_probes,
    check_probes,
    parse_level_probes,
    parse_pressure_probes,
    probe_columns,
    wall_face_extent,
    wall_normal,
)

__all__ = ["WALL_SENSOR_PREFIXES", "LevelProbe", "PressureProbe", "ProbeError", "ProbeSampler",
           "build_probes", "check_probes", "integrated_depth", "parse_level_probes",
           "parse_pressure_probes", "pressure_at", "probe_columns", "sensor_face_points",
           "wall_face_extent", "wall_normal", "wall_pressure_at", "wall_pressures_at",
           "water_level"]



def pressure_at(point, position, pressure, volume, kernel, h: float, min_fill: float) -> float:
    """Shepard-normalised kernel sum of the fluid pressure at ``point`` (see the module
    docstring); NaN where sum_b V_b W < ``min_fill``. Arrays hold fluid particles only."""
    dim = position.shape[0]
    r2 = (position[0] - point[0]) ** 2
    for d in range(1, dim):
        r2 = r2 + (position[d] - point[d]) ** 2
    near = np.flatnonzero(r2 < (kernel.support * h) ** 2)
    if near.size == 0:
        return float("nan")
    w = kernel.w(np.sqrt(r2[near]), h) * volume[near]
    fill = float(w.sum())
    if fill < min_fill:
        return float("nan")
    return float(np.dot(w, pressure[near]) / fill)


def wall_pressures_at(point, position, pressure, density, acceleration, volume, kernel,
                      h: float, gravity: float, min_fill: float) -> tuple[float, float]:
    """The sensor pressure on the wall at ``point``, extrapolated from the fluid as Adami et
    al. (2012) eq. (27) extrapolate it to a wall particle (module docstring), in its two
    forms: (with the fluid's acceleration a_f, with the wall's a_w = 0: the hydrostatic term
    only); (NaN, NaN) where sum_f V_f W < ``min_fill``. Arrays hold fluid particles only;
    ``acceleration`` (dim, n) is the fluid's, ``gravity`` the magnitude of g (along -z)."""
    dim = position.shape[0]
    r = [point[d] - position[d] for d in range(dim)]  # x_s - x_f
    r2 = r[0] * r[0]
    for d in range(1, dim):
        r2 = r2 + r[d] * r[d]
    near = np.flatnonzero(r2 < (kernel.support * h) ** 2)
    if near.size == 0:
        return float("nan"), float("nan")
    w = kernel.w(np.sqrt(r2[near]), h)
    if float(np.dot(w, volume[near])) < min_fill:
        return float("nan"), float("nan")
    hydrostatic = -gravity * r[dim - 1][near]  # g . (x_s - x_f), g = (0, ..., -g)
    inertial = -acceleration[0][near] * r[0][near]  # -a_f . (x_s - x_f)
    for d in range(1, dim):
        inertial = inertial - acceleration[d][near] * r[d][near]
    rho, total = density[near], w.sum()
    fixed_wall = float(np.dot(w, pressure[near] + rho * hydrostatic) / total)
    fluid = float(np.dot(w, pressure[near] + rho * (hydrostatic + inertial)) / total)
    return fluid, fixed_wall


def wall_pressure_at(point, position, pressure, density, acceleration, volume, kernel, h: float,
                     gravity: float, min_fill: float) -> float:
    """The wall sensor's ``pwall_`` value at ``point``: :func:`wall_pressures_at` with the
    fluid's acceleration a_f (the form the issue of the loads work specifies)."""
    return wall_pressures_at(point, position, pressure, density, acceleration, volume, kernel,
                             h, gravity, min_fill)[0]


def sensor_face_points(probe: PressureProbe, size: float, h: float) -> list[tuple]:
    """Points across a sensor's face of diameter ``size`` [m] on its wall, at most h/2 apart
    (the probe point alone for size <= h/2 or a probe not on a wall)."""
    normal = np.asarray(probe.normal)
    centre = np.asarray(probe.point, dtype=float)
    if size <= 0.5 * h or not normal.any():
        return [tuple(centre)]
    tangents = [np.eye(len(normal))[k] for k in range(len(normal)) if normal[k] == 0.0]
    n = int(np.ceil(size / (0.5 * h))) + 1
    offsets = np.linspace(-0.5 * size, 0.5 * size, n)
    points = []
    if len(tangents) == 1:
        for s in offsets:
            points.append(tuple(centre + s * tangents[0]))
    else:
        for s in offsets:
            for q in offsets:
                if s * s + q * q <= 0.25 * size * size + 1e-15:
                    points.append(tuple(centre + s * tangents[0] + q * tangents[1]))
    return points


def _fluid_fraction_column(horizontal, position, volume, kernel, h: float, dx: float):
    """(z grid at dx/8, fluid fraction phi(z) with the floor's mirror images) on the vertical
    line through ``horizontal``; None where no fluid is within the support."""
    dim = position.shape[0]
    R = kernel.support * h
    q2 = np.zeros(position.shape[1])
    for d in range(dim - 1):
        q2 = q2 + (position[d] - horizontal[d]) ** 2
    near = np.flatnonzero(q2 < R * R)
    if near.size == 0:
        return None
    z = position[-1][near]
    zs = np.arange(0.0, float(z.max()) + R + dx / 8, dx / 8)
    dz = zs[:, None] - z[None, :]
    dzm = zs[:, None] + z[None, :]  # distance to the mirror image at -z
    qq = q2[near][None, :]
    vol = volume[near][None, :]
    phi = (kernel.w(np.sqrt(qq + dz * dz), h) * vol).sum(axis=1) \
        + (kernel.w(np.sqrt(qq + dzm * dzm), h) * vol).sum(axis=1)
    return zs, phi


def integrated_depth(horizontal, position, volume, kernel, h: float, dx: float) -> float:
    """Depth of the water column under a gauge as integral phi(z) dz (module docstring)."""
    column = _fluid_fraction_column(horizontal, position, volume, kernel, h, dx)
    if column is None:
        return 0.0
    zs, phi = column
    return float(np.sum(0.5 * (phi[1:] + phi[:-1]) * np.diff(zs)))


def water_level(horizontal, position, volume, kernel, h: float, dx: float) -> float:
    """Highest z on the vertical line through ``horizontal`` where the fluid fraction
    (fluid particles and their mirror images in the floor) is at least 1/2; 0 if none."""
    column = _fluid_fraction_column(horizontal, position, volume, kernel, h, dx)
    if column is None:
        return 0.0
    zs, phi = column
    wet = np.flatnonzero(phi >= 0.5)
    if wet.size == 0:
        return 0.0
    k = int(wet[-1])
    if k + 1 >= zs.size:
        return float(zs[k])
    a, b = phi[k], phi[k + 1]  # a >= 0.5 > b
    return float(zs[k] + (a - 0.5) / (a - b) * (zs[k + 1] - zs[k]))


class ProbeSampler:
    """Evaluates the configured probes and keeps the rows of ``probes.csv``.

    Call :meth:`observe` once per step, before the step, with the state at its start and
    the step's dt; call :meth:`finish` with the final state after the last step.
    """

    def __init__(self, cfg, geom: TankGeometry, kernel, mass):
        self.pressure, self.levels = build_probes(cfg, geom)
        self.kernel = kernel
        self.h = cfg.h
        self.dx = cfg.dx
        self.min_fill = cfg.probe_min_fill
        self.gravity = cfg.gravity
        self.interval = 1.0 / cfg.probe_rate
        self.t_end = cfg.t_end
        self.mass = mass
        self.sensors = [p for p in self.pressure if p.on_wall]
        self.faces = [sensor_face_points(p, cfg.pressure_sensor_size, cfg.h) for p in self.sensors]
        self.columns = probe_columns(self.pressure, self.levels)
        self.rows: list[list[float]] = []
        self._k = 0  # index of the next sample time
        self._last: tuple[float, np.ndarray] | None = None  # (t, values) of the last evaluation
        self._eps = 1e-9 * cfg.t_end
        self._window: dict[int, list] = {}  # sample index -> [sum of value * dt, sum of dt]
        self._kind = None  # the kind array the fluid rows below were found in
        self._fluid_rows = np.empty(0, dtype=int)

    @property
    def active(self) -> bool:
        return bool(self.pressure or self.levels)

    def _next_time(self) -> float:
        return self._k * self.interval

    def _fluid(self, position, density, kind):
        # the fluid rows change only when the gate is cut from the arrays (a new ``kind``);
        # the wall sensors read them every step, so they are found once per ``kind``
        if kind is not self._kind:
            self._kind, self._fluid_rows = kind, np.flatnonzero(kind == FLUID)
        fluid = self._fluid_rows
        return fluid, position[:, fluid], self.mass[fluid] / density[fluid]

    def evaluate(self, position, density, pressure, kind) -> np.ndarray:
        """Every point probe's value at the given state (pressure [Pa], then levels and
        integrated depths [m])."""
        fluid, pos, vol = self._fluid(position, density, kind)
        p = pressure[fluid]
        out = [pressure_at(pr.eval_point, pos, p, vol, self.kernel, self.h, self.min_fill)
               for pr in self.pressure]
        out += [water_level(g.horizontal, pos, vol, self.kernel, self.h, self.dx) for g in self.levels]
        out += [integrated_depth(g.horizontal, pos, vol, self.kernel, self.h, self.dx)
                for g in self.levels]
        return np.array(out, dtype=float)

    def sensor_values(self, position, density, pressure, kind, acceleration) -> np.ndarray:
        """Every wall sensor's face-averaged extrapolated pressure [Pa] at the given state:
        the ``pwall_`` values (the fluid's acceleration), then the ``pwallg_`` values (the
        wall's, i.e. the hydrostatic term only), one per sensor each."""
        fluid, pos, vol = self._fluid(position, density, kind)
        p, rho = pressure[fluid], density[fluid]
        acc = [np.asarray(a)[fluid] for a in acceleration]
        with_fluid, fixed_wall = [], []
        for face in self.faces:
            vals = np.array([wall_pressures_at(x, pos, p, rho, acc, vol, self.kernel, self.h,
                                               self.gravity, self.min_fill) for x in face])
            whole = bool(np.all(np.isfinite(vals)))  # a face partly dry is missing
            with_fluid.append(float(vals[:, 0].mean()) if whole else float("nan"))
            fixed_wall.append(float(vals[:, 1].mean()) if whole else float("nan"))
        return np.array(with_fluid + fixed_wall, dtype=float)

    def _emit_until(self, t: float, values: np.ndarray) -> None:
        while self._next_time() <= t + self._eps and self._next_time() <= self.t_end + self._eps:
            s = self._next_time()
            if self._last is None or s >= t - self._eps:
                v = values
            else:
                ta, va = self._last
                v = va + (values - va) * ((s - ta) / (t - ta))
            self.rows.append([s] + list(v))
            self._k += 1
        self._last = (t, values)

    def _accumulate(self, t: float, dt: float, values: np.ndarray) -> None:
        """Add the step [t, t + dt) with ``values`` to the sample windows it overlaps."""
        T = self.interval
        a, b = t, min(t + dt, self.t_end + 0.5 * T)
        while a < b - self._eps:
            k = int(np.floor((a + 0.5 * T) / T + 1e-9))
            end = min(b, (k + 0.5) * T)
            win = self._window.setdefault(k, [np.zeros(len(values)), np.zeros(len(values))])
            ok = np.isfinite(values)
            win[0][ok] += values[ok] * (end - a)
            win[1][ok] += end - a
            a = end

    def observe(self, t: float, dt: float, position, density, pressure, kind,
                acceleration=None) -> None:
        """The state at time ``t``, before a step of ``dt``: the point probes are evaluated
        only when it brackets a sample time (this step crosses one, or the last step did);
        the wall sensors (given the fluid's ``acceleration``) at every step."""
        if not self.active:
            return
        pending = self._last is not None and self._next_time() <= t + self._eps
        crosses = self._next_time() <= t + dt + self._eps
        if pending or crosses or self._last is None:
            self._emit_until(t, self.evaluate(position, density, pressure, kind))
        if self.sensors and acceleration is not None and dt > 0:
            self._accumulate(t, dt, self.sensor_values(position, density, pressure, kind,
                                                       acceleration))

    def finish(self, t: float, position, density, pressure, kind) -> None:
        """The final state: fill the sample times up to ``t``."""
        if self.active and (self._last is None or self._last[0] < t):
            self._emit_until(t, self.evaluate(position, density, pressure, kind))

    def table(self) -> np.ndarray:
        """The rows of probes.csv: the point samples, then each wall sensor's interval mean
        (NaN where no step with a value fell inside the interval)."""
        n_sensor_columns = len(WALL_SENSOR_PREFIXES) * len(self.sensors)
        point = np.array(self.rows, dtype=float).reshape(-1, len(self.columns) - n_sensor_columns)
        if not self.sensors:
            return point
        means = np.full((point.shape[0], n_sensor_columns), np.nan)
        for row, t in enumerate(point[:, 0]):
            win = self._window.get(int(round(t / self.interval)))
            if win is not None:
                with np.errstate(invalid="ignore", divide="ignore"):
                    means[row] = np.where(win[1] > 0, win[0] / win[1], np.nan)
        return np.hstack([point, means])

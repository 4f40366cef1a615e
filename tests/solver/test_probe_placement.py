"""Probe placement against the geometry at every dx (issue 30, item 5), and a sensor without
samples: no band fraction, impulse or peak (None, said in the report)."""

import numpy as np
import pandas as pd
import pytest

from sphval.solver.config import ConfigError
from sphval.solver.geometry import tank_geometry
from sphval.solver.kernels import make_kernel
from sphval.solver.probe_placement import (
    GAUGE_WALL_MARGIN_H,
    ProbeError,
    build_probes,
    probe_columns,
)
from sphval.solver.probes import integrated_depth, water_level
from sphval.solver.setup import resolve
from sphval.validation import compare as C
from sphval.validation.pressure import NO_SAMPLES

# ----------------------------------------------------------------------------- level gauges


@pytest.mark.parametrize("dx", [0.024, 0.012, 0.006])
def test_a_gauge_on_the_end_wall_is_refused_at_every_dx(dx):
    """The issue's gauge: on Lobovsky's end wall x = 1.61 it read 0 m under 0.3 m of water."""
    with pytest.raises(ConfigError) as exc:
        resolve("lobovsky-2d", {"dx": dx, "level_probes": "1.61"})
    msg = str(exc.value)
    assert "level probe 1 at (1.61) is 0 m from the wall x = 1.61" in msg and "\n" not in msg
    h = 1.5 * dx
    assert f"at least h = {h:.4g} m" in msg and f"x in [{h:.4g}, {1.61 - h:.4g}]" in msg


def test_the_margin_is_h_from_every_wall_and_every_obstacle_side():
    cfg = resolve("lobovsky-2d", {})
    h = GAUGE_WALL_MARGIN_H * cfg.h
    L = cfg.tank_length
    for x in (h, L - h, 0.5 * L):
        assert resolve("lobovsky-2d", {"level_probes": f"{x!r}"}).level_probes
    for x in (0.99 * h, L - 0.99 * h, 0.0, L, -0.001, L + 0.001):
        with pytest.raises(ConfigError, match="level probe 1"):
            resolve("lobovsky-2d", {"level_probes": f"{x!r}"})
    # 3D: the side walls y = 0, B and the obstacle's sides (horizontal distance to its
    # footprint, corners included) count as walls too
    s = resolve("spheric-test2-3d", {})
    h3, x0, y0 = s.h, s.obstacle_x0, s.obstacle_y0
    assert resolve("spheric-test2-3d", {"level_probes": f"1.0:{h3!r}"}).level_probes
    assert resolve("spheric-test2-3d", {"level_probes": f"{x0 - h3!r}:0.5"}).level_probes
    for at, what in ((f"1.0:{0.99 * h3!r}", "the wall y = 0"),
                     (f"{x0 - 0.99 * h3!r}:0.5", "the obstacle x 2.3955..2.5565"),
                     (f"{x0 - 0.6 * h3!r}:{y0 - 0.6 * h3!r}", "the obstacle"),  # 0.85 h diagonally
                     ("2.45:0.5", "stands on the obstacle")):
        with pytest.raises(ConfigError, match="level probe 1") as exc:
            resolve("spheric-test2-3d", {"level_probes": at})
        assert what in str(exc.value), str(exc.value)
    # a corner 1.1 h away diagonally is far enough though each axis alone is nearer than h
    corner = f"{x0 - 0.78 * h3!r}:{y0 - 0.78 * h3!r}"
    assert resolve("spheric-test2-3d", {"level_probes": corner}).level_probes


def test_every_shipped_gauge_passes_at_the_coarsest_shipped_settings():
    """SPHERIC's gauges at the loads experiment's coarsest dx with h = 2 dx (the largest h
    shipped): H2 and H3 are 0.1675 m from the box, h = 0.122 m."""
    assert resolve("spheric-test2-3d", {"dx": 0.0611, "h_over_dx": 2.0}).level_probes


@pytest.mark.parametrize("h_over_dx", [1.0, 1.5, 2.0])
def test_why_the_margin_is_h(h_over_dx):
    """A water body at rest (a lattice 0.3 m deep): on the wall the gauge misses the wall's
    half of its support (the level reads 0, the integrated depth half the water); at h from
    it both read the depth (level within 0.04 dx, depth within 2.5 %)."""
    cfg = resolve("hydrostatic-tank", {"dx": 0.01, "h_over_dx": h_over_dx})
    kernel = make_kernel(cfg.kernel, 2)
    dx, h, L, D = cfg.dx, cfg.h, 0.5, 0.3
    X, Z = np.meshgrid(np.arange(dx / 2, L, dx), np.arange(dx / 2, D, dx))
    pos = np.vstack([X.ravel(), Z.ravel()])
    vol = np.full(pos.shape[1], dx * dx)
    on_wall = ((L,), pos, vol, kernel, h, dx)
    assert abs(water_level(*on_wall) - D) > 0.5 * D
    assert integrated_depth(*on_wall) == pytest.approx(0.5 * D, rel=0.02)
    at_h = ((L - h,), pos, vol, kernel, h, dx)
    assert abs(water_level(*at_h) - D) < 0.04 * dx
    assert abs(integrated_depth(*at_h) - D) < 0.025 * D


# ----------------------------------------------------------------------------- inside an obstacle
THIN = dict(obstacle_x0=0.9, obstacle_x1=0.91)  # a plate 1 cm thick across part of the tank


@pytest.mark.parametrize("dx", [0.04, 0.01])
def test_a_point_inside_a_thin_obstacle_is_refused_at_every_dx(dx):
    """Inside a box a quarter of dx thick (dx = 0.04): no point is deeper than dx from its
    faces, which is how 'inside' used to be decided, so this probe became a wall sensor."""
    base = dict(THIN, dx=dx)
    with pytest.raises(ConfigError, match=r"pressure probe p at \(0.905, 0.3, 0.1\) is inside "
                                          r"the obstacle x 0.9..0.91"):
        resolve("column-3d", dict(base, pressure_probes="p:0.905:0.3:0.1"))
    with pytest.raises(ConfigError, match="velocity probe .* inside the obstacle"):
        resolve("column-3d", dict(base, probe_x=0.905, probe_y=0.3, probe_z=0.1))
    # the sampler's own reading of the probes refuses it too: it never becomes a sensor
    cfg = resolve("column-3d", base)
    bad = cfg.__class__(**{**cfg.to_dict(), "pressure_probes": "p:0.905:0.3:0.1",
                           "snapshot_times": tuple(cfg.snapshot_times)})
    with pytest.raises(ProbeError, match="inside the obstacle"):
        build_probes(bad, tank_geometry(bad))


def test_on_a_face_is_a_wall_sensor_and_off_it_a_point_probe_at_every_dx():
    """Which probes are wall sensors is decided from the faces alone: the same columns at
    every dx (a probe 5 mm in front of the face used to be a wall sensor at dx = 0.04 and a
    point probe at 0.004)."""
    layouts = []
    for dx in (0.04, 0.01, 0.004):
        cfg = resolve("column-3d", dict(THIN, dx=dx, pressure_probes="face:0.9:0.3:0.1,"
                                        "near:0.895:0.3:0.1,back:0.91:0.3:0.2"))
        pressure, levels = build_probes(cfg, tank_geometry(cfg))
        normals = {p.name: p.normal for p in pressure}
        assert normals == {"face": (-1.0, 0.0, 0.0), "near": (0.0, 0.0, 0.0),
                           "back": (1.0, 0.0, 0.0)}
        near = next(p for p in pressure if p.name == "near")
        assert near.eval_point == near.point  # evaluated where it is
        layouts.append(probe_columns(pressure, levels))
    assert layouts[0] == layouts[1] == layouts[2]
    assert "pwall_face_Pa" in layouts[0] and "pwall_near_Pa" not in layouts[0]


# ----------------------------------------------------------------------------- no samples
def _run_dir(tmp_path, case, frame):
    cfg = resolve(case, {})
    d = tmp_path / "run"
    d.mkdir()
    (d / "config.json").write_text(cfg.to_json())
    pd.DataFrame({"t_s": frame.t_s, "x_front_m": np.nan}).to_csv(d / "timeseries.csv", index=False)
    frame.to_csv(d / "probes.csv", index=False)
    return d, cfg


def _probe_frame(cfg, dry: str, t_end: float) -> pd.DataFrame:
    """probes.csv of ``cfg`` at 2 kHz: every pressure column a pulse, the ``dry`` sensor's
    columns (point and wall estimators) missing throughout, levels 0."""
    pressure, levels = build_probes(cfg, tank_geometry(cfg))
    t = np.arange(0.0, t_end, 1 / 2000)
    pulse = 3000.0 * np.exp(-((t - 0.6) / 0.02) ** 2) + 500.0 * (t > 0.5)
    data = {"t_s": t}
    for col in probe_columns(pressure, levels)[1:]:
        data[col] = np.zeros_like(t) if col.startswith(("level_", "depth_")) else pulse
        if col.endswith(f"_{dry}_Pa"):
            data[col] = np.full_like(t, np.nan)
    return pd.DataFrame(data)


def test_a_lobovsky_sensor_without_samples_has_no_band_impulse_or_peak(tmp_path):
    from sphval.validation.targets import lobovsky

    cfg = resolve("lobovsky-2d", {})
    d, _ = _run_dir(tmp_path, "lobovsky-2d", _probe_frame(cfg, "sensor2", 1.25))
    m = C.compare_run(d)
    s2 = m["pressure"]["sensors"]["sensor2"]
    assert s2["missing_fraction"] == 1.0 and s2["wall_missing_fraction"] == 1.0
    for kind in ("raw", "filtered", "wall", "wall_fixed"):
        b = s2[kind]
        assert b["band"]["fraction"] is None and b["band"]["reason"] == NO_SAMPLES, kind
        assert b["peak"] is None and b["onset"] is None and b["impulse"] is None
        assert b["reason"] == NO_SAMPLES and b["peak_diff"] is None
    assert m["summary"]["p2_band_fraction"] is None and m["summary"]["p2_peak"] is None
    # the sensors with samples are scored as before
    assert m["pressure"]["sensors"]["sensor1"]["raw"]["peak"] is not None
    text = "\n".join(lobovsky.lines(m))
    assert "missing (dry) samples: 100.0%" in text and f"note: {NO_SAMPLES}" in text
    from sphval.report.sections.pressure import _missing_cell

    assert "no samples, no metrics" in _missing_cell(1.0) and _missing_cell(0.25) == "25.0%"


def test_a_spheric_sensor_without_samples_has_no_peak_or_mean(tmp_path):
    cfg = resolve("spheric-test2-3d", {})
    d, _ = _run_dir(tmp_path, "spheric-test2-3d", _probe_frame(cfg, "P1", 2.0))
    p1 = C.compare_run(d)["pressure"]["sensors"]["P1"]
    for kind in ("raw", "filtered", "wall", "wall_fixed"):
        b = p1[kind]
        assert b["peak"] is None and b["onset"] is None and b["quasi_steady_mean"] is None
        assert b["reason"] == NO_SAMPLES and b["quasi_steady_reason"] == NO_SAMPLES, kind

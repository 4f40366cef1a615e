"""Front estimators and the residual column height on synthetic particle sets."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from sphval.solver.fronts import (
    FRONT_ESTIMATORS,
    PROBE_HEIGHT_DX,
    FrontContext,
    all_fronts,
    column_height,
    front_interpolated,
    front_main_body,
    front_max,
    last_crossing,
)
from sphval.solver.kernels import make_kernel

DX = 0.01
H_OVER_DX = 1.5


def _block(length, height, dx=DX, x0=0.0):
    """Particle centres of a lattice block [x0, x0+length] x [0, height] (cell-centred)."""
    xs = np.arange(x0 + dx / 2, x0 + length, dx)
    zs = np.arange(dx / 2, height, dx)
    X, Z = np.meshgrid(xs, zs, indexing="ij")
    return np.vstack([X.ravel(), Z.ravel()])


def _context(position, bed_level=0.0, min_neighbours=4, tank_length=2.0):
    kernel = make_kernel("wendland-c2", 2)
    h = H_OVER_DX * DX
    tree = cKDTree(position.T)
    counts = np.array([len(n) - 1 for n in tree.query_ball_point(position.T, kernel.support * h)])
    return FrontContext(position=position, volume=np.full(position.shape[1], DX * DX),
                        neighbours=counts, dx=DX, h=h, kernel=kernel,
                        min_neighbours=min_neighbours, tank_length=tank_length,
                        bed_level=bed_level)


def test_block_edges_agree_between_estimators():
    ctx = _context(_block(0.5, 0.2))
    fronts = all_fronts(ctx)
    assert set(fronts) == set(FRONT_ESTIMATORS)
    # particle estimators: outermost centre (0.495) + dx/2 = the block's edge 0.5
    assert fronts["max"] == pytest.approx(0.5, abs=1e-12)
    assert fronts["main_body"] == pytest.approx(0.5, abs=1e-12)
    # the interpolated edge is where the fluid fraction crosses 0.5: within a quarter cell
    assert fronts["interpolated"] == pytest.approx(0.5, abs=0.25 * DX)


def test_a_stray_droplet_moves_max_but_not_main_body_or_interpolated():
    pos = np.hstack([_block(0.5, 0.2), [[0.9], [0.005]]])
    ctx = _context(pos)
    assert front_max(ctx) == pytest.approx(0.9 + DX / 2)
    assert front_main_body(ctx) == pytest.approx(0.5, abs=1e-12)
    assert front_interpolated(ctx) == pytest.approx(0.5, abs=0.25 * DX)


def test_wet_bed_layer_is_not_the_front():
    # a reservoir 0.3 m high to x = 0.4 and a still 0.05 m layer to the end of the tank
    layer = _block(1.5, 0.05, x0=0.4)
    pos = np.hstack([_block(0.4, 0.3), layer])
    ctx_dry = _context(pos, bed_level=0.0)
    ctx_wet = _context(pos, bed_level=0.05)
    assert front_main_body(ctx_dry) == pytest.approx(1.9, abs=1e-9)  # reads the layer's end
    assert front_main_body(ctx_wet) == pytest.approx(0.4, abs=1e-9)  # the reservoir above it
    assert front_interpolated(ctx_wet) == pytest.approx(0.4, abs=0.5 * DX)


def test_empty_candidates_give_nan():
    ctx = _context(_block(0.5, 0.04), bed_level=0.05)  # everything below the layer surface
    assert np.isnan(front_max(ctx)) and np.isnan(front_main_body(ctx))


def test_column_height_of_a_block():
    ctx = _context(_block(0.3, 0.2))
    assert column_height(ctx) == pytest.approx(0.2, abs=0.5 * DX)


def test_last_crossing_interpolates_linearly():
    coord = np.array([0.0, 1.0, 2.0, 3.0])
    phi = np.array([1.0, 0.8, 0.2, 0.0])
    assert last_crossing(coord, phi) == pytest.approx(1.5)
    assert np.isnan(last_crossing(coord, np.zeros(4)))
    assert last_crossing(coord, np.ones(4)) == 3.0


def test_interpolated_description_names_the_probe_height():
    assert f"{PROBE_HEIGHT_DX:g} dx" in FRONT_ESTIMATORS["interpolated"][1]

"""output.contact_tolerance in 3D: open bottom nodes hovering less than tol above the substrate count
as contact in contact(time, x), contact_length, contact_area and scratch_contact (as in 2D); 0 gives
the raw status; tracked_status keeps the raw status.

A 4 x 2 x 2 block of 1 mm cubes: the bottom is 5 columns (x = -2 .. 2 mm) of 3 nodes (y = -1, 0,
1 mm), 8 faces of 1 mm^2; tol = 0.05 x 1 mm = 0.05 mm. The synthetic state puts the columns at
heights z = 0, 0, 0.02, 0.15, 0.5 mm with status stick, slip, open, open, open: the x = 0 column
hovers below tol, the others above.
"""
import numpy as np
import pytest

import detachwave as dw
from detachwave.run.frames import FrameSampler
from detachwave.run.setup import build

H = 1e-3                                                     # m, element size
Z_COL = np.array([0.0, 0.0, 0.02, 0.15, 0.5]) * 1e-3         # m, column heights
STATUS_COL = np.array([1, 2, 0, 0, 0])                       # stick, slip, open x 3


def block_setup(tolerance: float):
    config = dw.load_config(overrides=[
        "geometry.kind='block'", "geometry.width=4e-3", "geometry.depth=2e-3", "geometry.height=2e-3",
        f"geometry.element_size_contact={H}", f"geometry.element_size_far={H}",
        "output.kymograph_spacing=5e-4", f"output.contact_tolerance={tolerance}"])
    return build(config)


def set_state(setup, z_col, status_col):
    """u = (0, 0, z of the node's column) on the bottom, 0 elsewhere; status by column."""
    ig, X = setup.integrator, setup.mesh.nodes
    col = np.rint((X[setup.bottom, 0] + 2e-3) / H).astype(int)
    ig.u[:] = 0.0
    ig.u[setup.bottom, 2] = z_col[col]
    ig.status[:] = status_col[col]


def face(dz_mm: float) -> float:
    """Area (m^2) of a 1 mm x 1 mm bottom face whose two edges along y differ in height by dz (mm)."""
    return 1e-6 * np.sqrt(1.0 + dz_mm ** 2)


@pytest.fixture(scope="module", params=[0.05, 0.0], ids=["tol=0.05", "tol=0"])
def sampled(request):
    setup = block_setup(request.param)
    set_state(setup, Z_COL, STATUS_COL)
    status_before = setup.integrator.status.copy()
    sampler = FrameSampler(setup)
    record = sampler()
    return request.param, setup, sampler, record, status_before


def test_tolerance_is_a_fraction_of_the_contact_element_size(sampled):
    tolerance, _, sampler, _, _ = sampled
    assert sampler.tol == pytest.approx(tolerance * H, rel=1e-15)     # 5e-5 m or 0


def test_contact_area_counts_the_hovering_column_only_with_tol(sampled):
    tolerance, _, _, record, _ = sampled
    # 2 faces (y) per column pair, weighted by the mean corner indicator
    if tolerance > 0:     # c = 1, 1, 1, 0, 0 -> 2 (A(0) + A(0.02) + A(0.13) / 2) = 5.00882 mm^2
        expected = 2 * (face(0.0) + face(0.02) + 0.5 * face(0.13))
    else:                 # c = 1, 1, 0, 0, 0 -> 2 (A(0) + A(0.02) / 2) = 3.00020 mm^2
        expected = 2 * (face(0.0) + 0.5 * face(0.02))
    assert record["contact_area"] == pytest.approx(expected, rel=1e-12)
    assert record["contact_area"] == pytest.approx(5.00882e-6 if tolerance > 0 else 3.00020e-6, rel=1e-5)


def test_centre_line_kymograph_and_length(sampled):
    tolerance, setup, sampler, record, _ = sampled
    assert np.allclose(setup.grid, np.arange(-4, 5) * 5e-4, rtol=0, atol=1e-15)
    if tolerance > 0:
        expected = [1, 1, 1, 1, 1, 0.5, 0, 0, 0]
        gap0, gap05 = 0.0, 0.5 * 0.15e-3                                   # x = 0, 0.5 mm
        length = 1e-3 * (1 + np.sqrt(1 + 0.02 ** 2) + 0.5 * np.sqrt(1 + 0.13 ** 2))   # 2.50441 mm
    else:
        expected = [1, 1, 1, 0.5, 0, 0, 0, 0, 0]
        gap0, gap05 = 0.02e-3, 0.5 * (0.02e-3 + 0.15e-3)
        length = 1e-3 * (1 + 0.5 * np.sqrt(1 + 0.02 ** 2))                             # 1.50010 mm
    assert np.allclose(sampler.contact, expected, rtol=0, atol=1e-12)
    assert sampler.gap[4] == pytest.approx(gap0, abs=1e-18)
    assert sampler.gap[5] == pytest.approx(gap05, rel=1e-12)
    assert record["contact_length"] == pytest.approx(length, rel=1e-12)


def test_scratch_band_and_raw_status(sampled):
    tolerance, setup, sampler, record, status_before = sampled
    # band |x| <= 0.5 mm: weights of the x = -1, 0, 1 mm columns 1/8, 3/4, 1/8 of the band area
    col = np.rint((setup.mesh.nodes[setup.bottom, 0] + 2e-3) / H).astype(int)
    w = np.bincount(col, weights=sampler.scratch_weights, minlength=5)
    assert np.allclose(w, np.array([0, 0.25, 1.5, 0.25, 0]) * 1e-6, rtol=1e-12, atol=1e-20)
    assert record["scratch_contact"] == pytest.approx(0.875 if tolerance > 0 else 0.125, rel=1e-12)
    # the raw status is untouched: the tracked node (x = y = 0) hovers open
    assert record["tracked_status"] == 0.0
    assert np.array_equal(setup.integrator.status, status_before)
    assert np.array_equal(sampler.line_state()[0], [1, 2, 0, 0, 0])


@pytest.mark.parametrize("tolerance", [0.05, 0.0])
def test_zero_tolerance_is_exactly_the_raw_status(tolerance):
    """Every bottom node open and 0.1 um below the substrate: tol = 0 sees no contact at all,
    tol > 0 sees the whole 8 mm^2 bottom in contact."""
    setup = block_setup(tolerance)
    set_state(setup, np.full(5, -1e-7), np.zeros(5, np.int64))
    sampler = FrameSampler(setup)
    record = sampler()
    on = 1.0 if tolerance > 0 else 0.0
    assert record["contact_area"] == pytest.approx(on * 8e-6, rel=1e-12, abs=0.0)
    assert record["contact_length"] == pytest.approx(on * 4e-3, rel=1e-12, abs=0.0)
    assert record["scratch_contact"] == on
    assert np.all(sampler.contact == on)

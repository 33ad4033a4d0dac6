"""The paper's 2D body: the full half-disk (R = 20 mm, anchored along its diameter) meshed as a
graded Q4 O-grid (detachwave.mesh.generate.half_disk), and mesh/quality.py on known elements.

Truths: the scaled Jacobian of a square (1) and of a parallelogram of angle theta (sin theta); the
exact area of the inscribed polygonal domain (the half-disk less its circular segments); Hertz's
half-width for a cylinder on a rigid flat, b = sqrt(4 P' R / (pi E*)), E* = E / (1 - nu^2); and
global equilibrium (the anchored diameter's vertical reaction equals the contact load).
"""
from __future__ import annotations

import numpy as np
import pytest

import detachwave
from detachwave.errors import UserInputError
from detachwave.kernels import step as K
from detachwave.mesh.generate import arc_angles, half_disk
from detachwave.mesh.mesh import Mesh
from detachwave.mesh.quality import element_quality, mesh_quality
from detachwave.run.setup import build
from hertz_fit import half_widths

R = 0.020


# ---------------------------------------------------------------- quality on known elements
def test_quality_of_a_square_and_a_parallelogram():
    theta = np.deg2rad(60.0)
    nodes = np.array([[0, 0], [1, 0], [1, 1], [0, 1],                                   # unit square
                      [2, 0], [4, 0], [4 + np.cos(theta), np.sin(theta)], [2 + np.cos(theta), np.sin(theta)]])
    elements = np.array([[0, 1, 2, 3], [4, 5, 6, 7]])                                    # 2 x 1 parallelogram
    scaled, aspect = element_quality(nodes, elements)
    assert scaled == pytest.approx([1.0, np.sin(theta)], abs=1e-14)
    assert aspect == pytest.approx([1.0, 2.0], abs=1e-14)
    q = mesh_quality(Mesh(nodes, elements))
    assert q["min_scaled_jacobian"] == pytest.approx(np.sin(theta)) and q["max_aspect_ratio"] == pytest.approx(2.0)
    inverted = np.array([[0, 3, 2, 1]])                                                  # clockwise: inside out
    assert element_quality(nodes, inverted)[0][0] == pytest.approx(-1.0)


def test_quality_of_a_cube_and_a_sheared_hex():
    cube = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                     [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
    shear = np.deg2rad(30.0)
    sheared = cube.copy()
    sheared[:, 0] += np.tan(shear) * sheared[:, 2]                 # corner angle 90 - 30 deg in the xz plane
    scaled, aspect = element_quality(np.concatenate([cube, sheared]), np.array([np.arange(8), np.arange(8, 16)]))
    assert scaled == pytest.approx([1.0, np.cos(shear)], abs=1e-14)
    assert aspect == pytest.approx([1.0, 1.0 / np.cos(shear)], abs=1e-14)


# ---------------------------------------------------------------- the mesh
@pytest.fixture(scope="module")
def disk():
    """The default 2D body (defaults.toml): h = 0.1 mm over |x| <= 12 mm, 1 mm far away."""
    return half_disk(R, 1e-4, 1e-3, 0.024, 1.15)


@pytest.mark.parametrize("sizes", [(1e-4, 1e-3, 0.024), (2e-4, 1e-3, 0.024), (5e-5, 1e-3, 0.012),
                                   (4e-4, 2e-3, 0.010), (1e-3, 2e-3, 0.0)])
def test_quality_bounds(sizes):
    """No degenerate or sliver element over the range of sizes: min scaled Jacobian >= 0.7 (the
    O-grid's floor is sin 135 deg = 0.707, the ring elements at the core's corners) and aspect ratio
    <= 1.6 h_far / h_contact + 3 (the structured core carries the fine arc columns, 0.64 h_contact
    wide, up to rows of up to 0.64 x 1.5 h_far, the last graded size; 11.4 at the defaults)."""
    h, far, fine = sizes
    m = half_disk(R, h, far, fine, 1.15)
    q = mesh_quality(m)
    assert q["min_scaled_jacobian"] >= 0.7
    assert q["max_aspect_ratio"] <= 1.6 * far / h + 3
    assert m.check()["min_corner_jacobian"] > 0


def test_default_mesh_figures(disk):
    """The defaults' mesh: the figures the module docstring and the report quote."""
    q = mesh_quality(disk)
    assert q["n_elements"] < 12_000
    assert q["min_scaled_jacobian"] == pytest.approx(np.sin(0.75 * np.pi), abs=1e-9)   # the core's corners
    scaled, _ = element_quality(disk.nodes, disk.elements)
    assert np.sum(scaled < 0.8) < 40 and q["max_aspect_ratio"] < 12
    assert disk.quality()["min_element_size"] > 0.6e-4            # the time step's element: >= 0.64 h_contact


def test_node_sets(disk):
    X = disk.nodes
    b, t = disk.boundary("bottom"), disk.boundary("top")
    assert np.array_equal(b, disk.boundary("contact"))
    assert np.allclose(np.hypot(X[b, 0], X[b, 1] - R), R, atol=1e-15)                  # on the arc
    assert np.all(np.diff(X[b, 0]) > 0)                                                 # sorted along it
    assert np.allclose(X[b[[0, -1]]], [[-R, R], [R, R]], atol=1e-15)                    # from x = -R to +R
    assert np.any(np.all(np.abs(X[b]) < 1e-15, axis=1))                                 # a node at the lowest point
    assert np.allclose(X[t, 1], R, atol=1e-15) and np.all(np.diff(X[t, 0]) > 0)         # the diameter
    assert np.isclose(X[t, 0].min(), -R) and np.isclose(X[t, 0].max(), R)
    assert np.array_equal(disk.boundary("left"), b[:1]) and np.array_equal(disk.boundary("right"), b[-1:])
    # the boundary of the mesh (edges of one element) is exactly the arc and the diameter
    edges = np.sort(disk.elements[:, [[0, 1], [1, 2], [2, 3], [3, 0]]].reshape(-1, 2), axis=1)
    uniq, count = np.unique(edges, axis=0, return_counts=True)
    assert count.max() == 2
    assert np.array_equal(np.unique(uniq[count == 1]), np.union1d(b, t))


def test_arc_spacing_resolves_the_contact_zone(disk):
    """Arc segments are h_contact (within the +-3 % that fits a node at 45 degrees) over
    |x| <= fine_zone_width/2 and grow by at most the grading beyond, up to h_far (the last one
    takes the remainder: up to 1.5 h_far)."""
    X = disk.nodes[disk.boundary("bottom")]
    seg = np.hypot(*np.diff(X, axis=0).T)
    mid = 0.5 * (X[1:, 0] + X[:-1, 0])
    assert np.all(np.abs(seg[np.abs(mid) <= 0.012] - 1e-4) <= 0.03e-4)
    assert seg.max() <= 1.5e-3 * 1.03
    assert np.all(seg[1:] / seg[:-1] <= 1.15 * 1.03 + 1e-9) and np.all(seg[:-1] / seg[1:] <= 1.15 * 1.03 + 1e-9)
    phi = arc_angles(R, 1e-4, 1e-3, 0.024, 1.15)
    assert np.any(np.isclose(phi, np.pi / 4, atol=1e-14)) and np.isclose(phi[-1], np.pi / 2)


def test_area_is_the_inscribed_polygons(disk):
    """The mesh is the half-disk less the circular segments cut by its arc chords: area
    pi R^2 / 2 - sum R^2 (d - sin d) / 2 over the arc segments' angles d, to round-off (the
    discretisation error, ~ sum h^3 / (12 R), is 2e-4 of the area here)."""
    x = disk.nodes[disk.elements]
    area = 0.5 * np.sum(x[..., 0] * np.roll(x[..., 1], -1, axis=1) - np.roll(x[..., 0], -1, axis=1) * x[..., 1], axis=1)
    assert np.all(area > 0)
    b = disk.nodes[disk.boundary("bottom")]
    d = np.diff(np.arctan2(b[:, 0], R - b[:, 1]))
    exact = 0.5 * np.pi * R ** 2 - np.sum(0.5 * R ** 2 * (d - np.sin(d)))
    assert area.sum() == pytest.approx(exact, rel=1e-12)
    assert 0 < 0.5 * np.pi * R ** 2 - area.sum() < 1.01 * np.sum((R * d) ** 3) / (12 * R)


def test_config_kinds():
    """half_disk is the full body and ignores width/height; half_disk_cap keeps the cap."""
    full = detachwave.load_config(overrides=["geometry.width=0.5", "geometry.height=0.5"])
    assert full.geometry.kind == "half_disk" and full.geometry.full_body and full.geometry.dimension == 2
    cap = detachwave.load_config(overrides=["geometry.kind='half_disk_cap'"])
    assert not cap.geometry.full_body and cap.geometry.dimension == 2
    with pytest.raises(UserInputError):
        detachwave.load_config(overrides=["geometry.kind='half_disk_cap'", "geometry.height=0.5"])
    with pytest.raises(UserInputError):
        detachwave.load_config(overrides=["geometry.element_size_contact=0.004"])


# ---------------------------------------------------------------- Hertz on the full half-disk
HERTZ = ["geometry.element_size_far=1e-3", "geometry.fine_zone_width=0.006", "loading.indentation_depth=1e-4",
         "loading.indentation_time=2e-3", "loading.hold_time=1.5e-3", "loading.sliding_velocity=0",
         "contact.static_friction=0", "contact.kinetic_friction=0", "output.frame_interval=1e-5"]


def full_disk_indentation(h, extra=()):
    """Frictionless indentation of the full half-disk by 0.1 mm (b/R ~ 0.06), damped hold
    (``extra``: more overrides).
    Returns P' (N/m, the contact load averaged over the last 0.2 ms), Hertz b from P', b from the
    gap of the first open node (m), the last contact node's x (m) and the anchored diameter's
    vertical reaction (N/m, same average)."""
    setup = build(detachwave.load_config(overrides=HERTZ + [f"geometry.element_size_contact={h}", *extra]))
    ig, top = setup.integrator, setup.mesh.boundary("top")
    ig.advance_to(setup.schedule.end - 2e-4)
    fn, reaction = [], []
    for _ in range(10):
        ig.advance_to(ig.time + 2e-5)
        fn.append(ig.acc[K.A_FN])
        reaction.append(-np.sum(ig.f_int[top, 1]))       # the support's force on the top nodes, static
    P = float(np.mean(fn))
    b_hertz, b_gap, x_last = half_widths(setup, P)
    return P, b_hertz, b_gap, x_last, float(np.mean(reaction))


def test_hertz_half_width_coarse():
    """h = 0.4 mm, 3 elements across b = 1.08 mm: b from the surface gap within 4 % of Hertz's b
    from the load. Linear Hertz is good to O(b/R) ~ 1 %; the rest is how the first open node falls
    against b: fitting b to one node's ~1-2 um gap is not monotone in h (measured +0.8 % at
    h = 0.4 mm, +2.1 % at 0.2 mm, +0.09 % at 0.1 mm). The last contact node within h/2 of b, and
    the diameter's vertical reaction equal to the contact load within 1 % (measured -0.2 % to
    -0.5 %: the damped hold leaves inertia and damping forces of a few 1e-3 of the load)."""
    h = 4e-4
    P, b_h, b_gap, x_last, reaction = full_disk_indentation(h)
    assert b_gap == pytest.approx(b_h, rel=0.04)
    assert abs(x_last - b_h) < 0.5 * h
    assert reaction == pytest.approx(P, rel=0.01)


def test_hertz_half_width_full_half_disk():
    """h = 0.1 mm, 11 elements across b: b within 2 % of Hertz (measured +0.09 %; linear Hertz
    O(b/R) ~ 1 %), the last contact node within h/2 of b, reaction = load within 1 % (-0.5 %).
    ~13 s."""
    h = 1e-4
    P, b_h, b_gap, x_last, reaction = full_disk_indentation(h)
    assert b_gap == pytest.approx(b_h, rel=0.02)
    assert abs(x_last - b_h) < 0.5 * h
    assert reaction == pytest.approx(P, rel=0.01)


def test_short_run_samples_the_whole_arc(tmp_path):
    """A coarse full half-disk through the run loop: the kymograph grid spans -R .. R, and at the
    start the sampled gap is, over the whole arc (steep ends included), the linear interpolation
    in x of the arc nodes' heights (numpy's interp as the reference; float32 storage; nodes within
    output.contact_gap count as in contact, at height 0); it completes, in contact at the
    centre, energy balanced."""
    cfg = detachwave.load_config(overrides=[
        "geometry.element_size_contact=5e-4", "geometry.element_size_far=2e-3", "geometry.fine_zone_width=0.006",
        "loading.indentation_time=4e-4", "loading.hold_time=2e-4", "loading.sliding_time=3e-4",
        "loading.indentation_depth=5e-4", "output.frame_interval=1e-5", "output.kymograph_spacing=2e-4"])
    ds = detachwave.simulate(cfg, tmp_path / "r", progress=False, analyze=False)
    assert ds.attrs["termination"] == "completed"
    x = ds.x.values
    assert x.min() == pytest.approx(-R) and x.max() == pytest.approx(R)
    mesh = half_disk(R, 5e-4, 2e-3, 0.006, cfg.geometry.grading)
    arc = mesh.nodes[mesh.boundary("bottom")]
    tol = cfg.output.contact_threshold(5e-4)                 # nodes this close count as contact: gap 0
    expected = np.interp(x, arc[:, 0], np.where(arc[:, 1] < tol, 0.0, arc[:, 1]))
    gap0 = ds.gap.isel(time=0).values
    assert np.allclose(gap0, expected, rtol=1e-6, atol=1e-9)
    assert float(ds.contact.isel(time=-1).sel(x=0.0, method="nearest")) == 1.0
    assert abs(float(ds.ETOTAL[-1])) < 0.01 * float(ds.ALLWK[-1])

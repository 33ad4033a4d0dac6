"""The paper's 3D body: the full hemisphere (40 mm diameter, anchored on its flat face), meshed as
a graded H8 O-grid (cube-sphere ring + core, detachwave.mesh.generate3d.hemisphere).

Truths: the O-grid's geometric floor of the scaled Jacobian (1/sqrt(3), three faces meeting at a
cube corner); the hemisphere's volume 2 pi R^3 / 3 bracketed by the inscribed mesh's (bilinear
surface patches lie in the convex hull of their corners, which lie on the sphere: inside, by at
most the patch's sag); the named sets from the geometry; a short run through the run loop.
"""
from __future__ import annotations

import numpy as np
import pytest

import detachwave as dw
from detachwave.mesh.generate3d import hemisphere
from detachwave.mesh.quality import element_quality, mesh_quality
from detachwave.model3d import h8_geometry
from detachwave.mesh.body import surface_quads as bottom_faces
from detachwave.mesh.mesh import HEX_FACES as FACES

R = 0.020


@pytest.fixture(scope="module")
def sphere():
    return hemisphere(R, 4e-4, 1.5e-3, 0.0108, 1.15)


@pytest.mark.parametrize("sizes", [(4e-4, 1.5e-3, 0.0108), (1e-3, 2e-3, 0.0), (6e-4, 2e-3, 0.0108),
                                   (5e-4, 1.5e-3, 0.006)])
def test_quality_bounds(sizes):
    """Min scaled Jacobian: 1/sqrt(3) = 0.577 exactly, at the eight corners where three ring blocks
    meet a corner of the core (the cube-sphere's floor), nowhere below; aspect ratio <= 1.6
    h_far / h_contact + 3 as in 2D (the core carries the fine columns; 8.6 at h = 0.4 mm)."""
    h, far, fine = sizes
    m = hemisphere(R, h, far, fine, 1.15)
    q = mesh_quality(m)
    assert q["min_scaled_jacobian"] == pytest.approx(1 / np.sqrt(3), abs=1e-9)
    assert q["max_aspect_ratio"] <= 1.6 * far / h + 3
    scaled, _ = element_quality(m.nodes, m.elements)
    assert np.mean(scaled < 0.7) < 0.02
    assert m.check()["min_corner_jacobian"] > 0


def test_node_sets(sphere):
    X = sphere.nodes
    b, t = sphere.boundary("bottom"), sphere.boundary("top")
    assert np.array_equal(b, sphere.boundary("contact"))
    assert np.allclose(np.linalg.norm(X[b] - [0, 0, R], axis=1), R, atol=1e-15)          # on the sphere
    assert np.all(X[b, 2] <= R + 1e-15)
    assert np.all(np.diff(X[b, 0]) >= 0)                                               # sorted by x (then y)
    assert np.allclose(X[t, 2], R) and np.hypot(X[t, 0], X[t, 1]).max() == pytest.approx(R)
    assert sphere.boundary("side").size == 0                                          # no lateral face
    line, scratch = sphere.boundary("centre_line"), sphere.boundary("scratch_line")
    assert np.all(np.abs(X[line, 1]) < 1e-15) and np.all(np.diff(X[line, 0]) > 0)
    assert np.allclose(X[line[[0, -1]]], [[-R, 0, R], [R, 0, R]], atol=1e-15)         # the whole great circle
    assert np.all(np.abs(X[scratch, 0]) < 1e-15) and np.allclose(X[scratch[[0, -1]], 1], [-R, R])
    assert np.any(np.all(np.abs(X[b]) < 1e-15, axis=1))                              # a node at the lowest point
    # the faces of one element are exactly those on the sphere and those on the flat face
    faces = np.sort(sphere.elements[:, FACES].reshape(-1, 4), axis=1)
    uniq, count = np.unique(faces, axis=0, return_counts=True)
    assert count.max() == 2
    outer = uniq[count == 1]
    on_top = np.all(np.isin(outer, t), axis=1)
    on_bottom = np.all(np.isin(outer, b), axis=1)
    assert np.all(on_top | on_bottom)
    assert np.sum(on_bottom) == bottom_faces(sphere.elements, b, sphere.n_nodes).shape[0]


def test_volume_brackets_the_hemisphere(sphere):
    """2x2x2 Gauss volumes are exact for trilinear hexes. The mesh lies inside the hemisphere,
    short of it by at most sum over the surface patches of area x sag (sag <= d^2 / (8 R), d the
    patch's longer diagonal)."""
    _, volume, _, _ = h8_geometry(sphere.nodes, sphere.elements)
    assert np.all(volume > 0)
    exact = 2 * np.pi * R ** 3 / 3
    b = sphere.boundary("bottom")
    x = sphere.nodes[b[bottom_faces(sphere.elements, b, sphere.n_nodes)]]                # (n_f, 4, 3)
    area = 0.5 * np.linalg.norm(np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 1]), axis=1)
    diag = np.maximum(np.linalg.norm(x[:, 2] - x[:, 0], axis=1), np.linalg.norm(x[:, 3] - x[:, 1], axis=1))
    bound = np.sum(area * diag ** 2 / (8 * R))
    assert area.sum() == pytest.approx(2 * np.pi * R ** 2, rel=2e-3)                  # the curved surface
    assert 0 < exact - volume.sum() <= bound
    assert exact - volume.sum() < 2e-3 * exact


def test_contact_zone_spacing(sphere):
    """Along the centre line, surface segments are h_contact (+-1 %) over |x| <= fine_zone_width/2."""
    X = sphere.nodes[sphere.boundary("centre_line")]
    seg = np.linalg.norm(np.diff(X, axis=0), axis=1)
    mid = 0.5 * (X[1:, 0] + X[:-1, 0])
    assert np.all(np.abs(seg[np.abs(mid) <= 0.0054] - 4e-4) <= 0.01 * 4e-4)


def test_config_kinds():
    full = dw.load_config(overrides=["geometry.kind='hemisphere'", "geometry.width=0.5", "geometry.height=0.5"])
    assert full.geometry.full_body and full.geometry.dimension == 3
    cap = dw.load_config(overrides=["geometry.kind='hemisphere_cap'"])
    assert not cap.geometry.full_body and cap.geometry.dimension == 3


def test_short_run_on_the_full_hemisphere(tmp_path):
    """A coarse full hemisphere through the run loop: the centre-line kymograph spans the whole
    great circle (-R .. R) and samples the surface there: at the start the gap is the linear
    interpolation in x of the centre-line nodes' heights (numpy's interp as the reference; nodes
    within output.contact_gap count as in contact, at height 0); it
    completes, in contact at the centre, with a positive normal force and energy balance."""
    cfg = dw.load_config(overrides=[
        "geometry.kind='hemisphere'", "geometry.element_size_contact=1e-3", "geometry.element_size_far=2e-3",
        "geometry.fine_zone_width=0.006", "loading.indentation_time=4e-4", "loading.hold_time=2e-4",
        "loading.sliding_time=2e-4", "loading.indentation_depth=5e-4", "output.frame_interval=1e-5",
        "output.kymograph_spacing=5e-4", "output.contact_map_interval=0"])
    ds = dw.simulate(cfg, tmp_path / "r", progress=False, analyze=False)
    assert ds.attrs["termination"] == "completed" and ds.attrs["dimension"] == 3
    x = ds.x.values
    assert x.min() == pytest.approx(-R) and x.max() == pytest.approx(R)
    mesh = hemisphere(R, 1e-3, 2e-3, 0.006, cfg.geometry.grading)
    line = mesh.nodes[mesh.boundary("centre_line")]
    tol = cfg.output.contact_threshold(1e-3)                 # nodes this close count as contact: gap 0
    expected = np.interp(x, line[:, 0], np.where(line[:, 2] < tol, 0.0, line[:, 2]))
    gap0 = ds.gap.isel(time=0).values
    assert np.allclose(gap0, expected, rtol=1e-6, atol=1e-9)
    assert float(ds.contact.isel(time=-1).sel(x=0.0, method="nearest")) == 1.0
    assert float(ds.normal_force[-1]) > 0
    assert abs(float(ds.ETOTAL[-1])) < 0.01 * float(ds.ALLWK[-1])


# ---------------------------------------------------------------- Hertz on the full hemisphere
def hertz_gap_3d(r, a, R):
    """Hertz (sphere of radius R on a rigid flat) separation outside the contact, r > a (m):
    r^2 / (2R) - a^2 / R + u_z(r), u_z the surface displacement of the Hertz pressure
    (Johnson, Contact Mechanics, eq. 3.42b, with p0 = 2 a E* / (pi R))."""
    return (r * r / (2 * R) - a * a / R
            + ((2 * a * a - r * r) * np.arcsin(a / r) + a * np.sqrt(r * r - a * a)) / (np.pi * R))


@pytest.mark.slow
def test_hertz_contact_radius_full_hemisphere():
    """Frictionless quasi-static indentation of the full hemisphere by 0.3 mm (a/R ~ 0.13),
    damped hold: the contact radius against Hertz's a = (3 F R / (4 E*))^(1/3) from the load
    (E* = E / (1 - nu^2)). Mesh: h = 0.6 mm over the 6 mm fine square, graded to 3 mm: 16,500
    hexes, ~4 elements across a (the cap test's 0.15 mm over the default 10.8 mm zone would be
    486k hexes on the full body). The cheapest of the ladder in docs/bodies.md (section 3).

    a is measured from the surface outside the contact, as in 2D (tests/core/test_full_half_disk):
    every open bottom node of the first ring (r < r_last + 1.5 h) gives the a for which Hertz's
    separation there equals its height; their median is within 2 % of Hertz (measured +1.36 %;
    +0.42 % to +0.99 % at h = 0.2-0.5 mm). The last contact node lies within h/2 of a (measured
    +156 um). The contact area of the raw node status (faces weighted by their corners in contact)
    (``contact_area`` with output.contact_tolerance = 0) reads a larger radius, by 0.3-0.5 h at
    every mesh of the ladder (+11 % here, +3.8 % at h = 0.2 mm): it converges as O(h) and would
    need a / h ~ 25 for 2 %; not asserted.
    sqrt(R d) from the top's depth is no truth for this body: the clamped flat face at 20 mm makes
    it stiffer than Hertz's half-space, a_Hertz(F) is 2.6 % above sqrt(R d). The flat face's
    vertical reaction (time average over the last 0.2 ms, every step) equals the contact load
    within 3 % (measured -1.4 %): the hold's mass damping makes the settling overdamped and the
    body is still moving at the end of the hold (dP_z/dt = +2.2 % of F). With the body's momentum
    booked, F - reaction - alpha P_z - dP_z/dt is within 1 % of F as in the 2D reaction test
    (measured -0.64 %; the rest was not traced).
    Measured: the test 10 s (numba cache warm) on a shared, loaded core, 2026-12-18."""
    from scipy.integrate import trapezoid
    from scipy.optimize import brentq

    from detachwave.config.load import load_config
    from detachwave.kernels.step import A_FN
    from detachwave.run.setup import build

    h = 6e-4
    cfg = load_config(base={
        "geometry": {"kind": "hemisphere", "element_size_contact": h, "element_size_far": 3e-3,
                     "fine_zone_width": 0.006},
        "contact": {"static_friction": 0.0, "kinetic_friction": 0.0},
        "loading": {"indentation_depth": 0.3e-3, "indentation_time": 2e-3, "hold_time": 1.5e-3,
                    "sliding_velocity": 0.0},
    })
    setup = build(cfg)
    assert setup.mesh.elements.shape[0] == 16500
    ig, top = setup.integrator, setup.mesh.boundary("top")
    ig.advance_to(setup.schedule.end - 2e-4)
    mass = setup.model.mass
    t, fn, reaction, momentum = [], [], [], []
    while ig.time < setup.schedule.end:                      # the last 0.2 ms, every step
        ig.advance_to(setup.schedule.end, max_steps=1)       # one step
        t.append(ig.time)
        fn.append(ig.acc[A_FN])
        reaction.append(-np.sum(ig.f_int[top, 2]))           # the support's force on the flat face
        momentum.append(np.sum(mass * ig.v[:, 2]))           # P_z, N s (the top's nodes are at rest)
    t, fn, reaction, momentum = (np.array(v) for v in (t, fn, reaction, momentum))
    assert np.all(np.diff(t) > 0) and t.size > 50
    mean = lambda y: trapezoid(y, t) / (t[-1] - t[0])       # noqa: E731  time average over the window
    F, R = float(mean(fn)), cfg.geometry.radius
    a_hertz = (3 * F * R / (4 * setup.model.material.plane_strain_modulus)) ** (1 / 3)

    b = setup.bottom
    x = setup.mesh.nodes[b] + ig.u[b]
    r, z, on = np.hypot(x[:, 0], x[:, 1]), x[:, 2], ig.status > 0
    r_last = r[on].max()
    ring = (~on) & (r < r_last + 1.5 * h)
    a_nodes = np.array([brentq(lambda a: hertz_gap_3d(rk, a, R) - zk, 0.3 * rk, rk * (1 - 1e-12))
                        for rk, zk in zip(r[ring], z[ring])])
    assert a_nodes.size >= 32                                # the whole first ring, all round
    assert np.median(a_nodes) == pytest.approx(a_hertz, rel=0.02)
    assert abs(r_last - a_hertz) < 0.5 * h
    # the body's vertical momentum balance, dP/dt = F - reaction - alpha P (alpha: the hold's
    # mass-proportional damping): the hold ends before the overdamped settling does
    alpha = cfg.loading.indentation_damping
    dpdt = (momentum[-1] - momentum[0]) / (t[-1] - t[0])
    residual = F - mean(reaction) - alpha * mean(momentum) - dpdt
    print(f"F {F:.5g} N, a_hertz {a_hertz * 1e3:.4f} mm, a_gap {np.median(a_nodes) * 1e3:.4f} mm "
          f"({a_nodes.size} nodes), r_last {r_last * 1e3:.4f} mm, "
          f"reaction {mean(reaction):.5g} N, alpha P {alpha * mean(momentum):.4g} N, dP/dt {dpdt:.4g} N, "
          f"residual {residual / F:.2e} F")
    assert mean(reaction) == pytest.approx(F, rel=0.03)
    assert abs(residual) < 0.01 * F

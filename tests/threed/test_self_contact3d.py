"""Self-contact of the free surface (3D, H8 faces split in triangles): a flat cavity closed under
compression does not let its faces cross, the force pairs balance and the energy balance closes."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import LinearNDInterpolator

from detachwave.integrate.explicit import Explicit, Prescribed
from detachwave.kernels import self_contact as SC
from detachwave.material.neo_hookean import NeoHookean
from detachwave.mesh.generate3d import block3d
from detachwave.mesh.mesh import Mesh
from detachwave.model import build_model

RUBBER = NeoHookean.from_inputs(1.1e6, 1150.0, bulk_to_shear_ratio=20.0)
H = 5e-4                                  # m, element size
W, D, HT = 0.008, 0.004, 0.005            # m, block width (x), depth (y), height (z): walls >= 2 elements
Z_LO, Z_HI, CX, CY = 2.5e-3, 3.0e-3, 2.5e-3, 1.0e-3    # the cavity: z in [2.5, 3] mm, |x| <= CX, |y| <= CY


def slotted_block3d() -> Mesh:
    """An 8 x 4 x 5 mm block (h = 0.5 mm) holding a flat cavity one element high (5 x 2 mm):
    its faces z = 2.5 mm and z = 3 mm close under compression (its rim is concave, so the
    faces meet without the convex-edge sliding of node-to-face contact)."""
    m = block3d(W, D, HT, H)
    c = m.nodes[m.elements].mean(axis=1)
    cavity = (c[:, 2] > Z_LO) & (c[:, 2] < Z_HI) & (np.abs(c[:, 0]) < CX) & (np.abs(c[:, 1]) < CY)
    return Mesh(m.nodes, m.elements[~cavity], dict(m.boundaries))


def faces(mesh: Mesh):
    X = mesh.nodes
    on = (np.abs(X[:, 0]) <= CX + 1e-12) & (np.abs(X[:, 1]) <= CY + 1e-12)
    return np.flatnonzero(on & np.isclose(X[:, 2], Z_LO)), np.flatnonzero(on & np.isclose(X[:, 2], Z_HI))


def crossing(x, lower, upper) -> float:
    """Deepest crossing (m) of the two faces from the positions alone: each face as the piecewise
    linear interpolant z(x, y) of its nodes, evaluated at the other face's nodes."""
    lo = LinearNDInterpolator(x[lower, :2], x[lower, 2])
    up = LinearNDInterpolator(x[upper, :2], x[upper, 2])
    d = np.concatenate([lo(x[upper, :2]) - x[upper, 2], x[lower, 2] - up(x[lower, :2])])
    return float(np.nanmax(d))


def compress(self_contact: bool, squeeze=1.0e-3, T=2.0e-3, every=10):
    mesh = slotted_block3d()
    model = build_model(mesh, RUBBER, 0.05)
    beta = 0.2 * model.length.min() / model.dilatational_speed
    dt_el = model.stable_time_step(0.06, beta)
    top, bottom = mesh.boundary("top"), mesh.boundary("bottom")
    presc = (Prescribed.of(top, 0, 0.0) + Prescribed.of(top, 1, 0.0)
             + Prescribed.of(top, 2, -squeeze, kind=0, t0=0.0, t1=T)
             + Prescribed.of(bottom, 0, 0.0) + Prescribed.of(bottom, 1, 0.0) + Prescribed.of(bottom, 2, 0.0))
    sc = SC.SelfContact(mesh.nodes, mesh.elements, model.mass, dt_el, exclude=np.concatenate([top, bottom]),
                        enabled=self_contact)
    ig = Explicit(model, 0.9 * dt_el / np.sqrt(1 + sc.ratio), presc, None, stiffness_damping_time=beta)
    ig.set_self_contact(sc)
    lower, upper = faces(mesh)
    worst = -np.inf
    while ig.time < 1.5 * T:
        assert ig.advance_to(np.inf, max_steps=every) == every
        worst = max(worst, crossing(mesh.nodes + ig.u, lower, upper))
    return ig, sc, worst


@pytest.fixture(scope="module")
def closed_slot3d():
    return compress(True)


def test_cavity3d_kernel_on_a_pressed_state():
    """Fast variant (no time stepping): the cavity's upper face moved 1.05 h down, i.e. 0.05 h into
    the lower face. Every node of either face away from the rim pairs with the other face with
    the exact gap -0.05 h; the forces sum to zero with no moment; the potential is
    sum k_s (offset - g)^2 / 2 and its central difference is the force on a slave."""
    mesh = slotted_block3d()
    model = build_model(mesh, RUBBER, 0.05)
    sc = SC.SelfContact(mesh.nodes, mesh.elements, model.mass, model.stable_time_step(0.06, 0.0),
                        exclude=np.concatenate([mesh.boundary("top"), mesh.boundary("bottom")]))
    lower, upper = faces(mesh)
    u = np.zeros_like(mesh.nodes)
    u[upper, 2] = -1.05 * H
    f = np.zeros_like(u)
    SC.forces_at(mesh.nodes, u, sc.arrays(), f)
    loc = np.full(mesh.n_nodes, -1)
    loc[sc.nodes] = np.arange(sc.nodes.size)
    X = mesh.nodes
    inner = lambda n: n[(np.abs(X[n, 0]) < CX - 1e-9) & (np.abs(X[n, 1]) < CY - 1e-9)]   # noqa: E731
    for n in (inner(lower), inner(upper)):
        s = loc[n]
        assert np.all(sc.facet[s] >= 0)
        assert np.allclose(sc.gap[s], -0.05 * H, rtol=1e-9, atol=1e-15)
    scale = np.abs(f).sum()
    assert np.abs(f.sum(axis=0)).max() < 1e-12 * scale
    assert np.abs(np.cross(X + u, f).sum(axis=0)).max() < 1e-12 * scale * W
    on = sc.facet >= 0
    k = sc.par[SC.C_OMEGA2] / (2 * (sc.inv_m + sc.inv_m_near))
    pen = SC.OFFSET * sc.hs - sc.gap
    assert sc.state[SC.S_ENERGY] == pytest.approx(0.5 * np.sum((k * pen * pen)[on]), rel=1e-12)
    i, e = inner(upper)[3], 1e-10
    energy = []
    for sgn in (1, -1):
        w = u.copy()
        w[i, 2] += sgn * e
        SC.forces_at(X, w, sc.arrays(), np.zeros_like(u))
        energy.append(sc.state[SC.S_ENERGY])
    assert f[i, 2] == pytest.approx(-(energy[0] - energy[1]) / (2 * e), rel=1e-5)


@pytest.mark.slow
def test_cavity3d_faces_do_not_cross_and_forces_balance(closed_slot3d):
    """The faces stay apart to within 0.15 h (checked every 10 steps on the interpolated faces;
    without self-contact they cross by more than 0.3 h, measured 0.57 h); the self-contact
    forces (the kernel alone on a zero vector) sum to zero and have no moment to round-off;
    |ETOTAL| < 1 % of ALLWK (measured 0.036 %; crossing 0.006 h) with the penalty potential a visible part of ALLIE."""
    ig, sc, worst = closed_slot3d
    assert sc.state[SC.S_ACTIVE] > 50                        # the cavity closed over its area
    assert worst < 0.15 * H and sc.state[SC.S_MAX_PEN] < 0.15 * H
    mesh = ig.model.mesh
    f = np.zeros_like(ig.u)
    SC.forces_at(mesh.nodes, ig.u, sc.arrays(), f)
    scale = np.abs(f).sum()
    assert scale > 0
    assert np.abs(f.sum(axis=0)).max() < 1e-12 * scale
    moment = np.cross(mesh.nodes + ig.u, f).sum(axis=0)
    assert np.abs(moment).max() < 1e-12 * scale * W
    e = ig.energies()
    assert abs(e["ETOTAL"]) < 0.01 * e["ALLWK"]
    assert ig.self_contact_energy > 0.002 * e["ALLIE"]              # measured 0.33 %
    _, _, worst_off = compress(False, every=40)
    assert worst_off > 0.3 * H                                       # measured 0.57 h

"""Self-contact of the free surface (2D): a slot closed under compression does not let its faces
cross, the force pairs balance, the energy balance closes, and two cylinders of one mesh pressed
together touch with the Hertz half-width."""
from __future__ import annotations

import numpy as np
import pytest

from detachwave.integrate.explicit import Explicit, Prescribed
from detachwave.kernels import self_contact as SC
from detachwave.material.neo_hookean import NeoHookean
from detachwave.mesh.generate import block
from detachwave.mesh.mesh import Mesh
from detachwave.model import build_model

RUBBER = NeoHookean.from_inputs(1.1e6, 1150.0, bulk_to_shear_ratio=20.0)
H = 5e-4                        # m, element size of the slotted block
SLOT_ROW, SLOT_COLS = 5, 11     # the slot: element row 5 (y in [2.5, 3] mm), columns 0..10 (x in [0, 5.5] mm)


def slotted_block() -> Mesh:
    """An 8 x 5 mm block (h = 0.5 mm) with a slot one element high cut in from its left side: a
    C shape whose two faces y = 2.5 mm and y = 3 mm (x <= 5.5 mm) close under compression."""
    m = block(0.008, 0.005, H)
    nx = 16
    e = np.arange(m.n_elements)
    keep = ~((e // nx == SLOT_ROW) & (e % nx < SLOT_COLS))
    return Mesh(m.nodes, m.elements[keep], dict(m.boundaries))


def slot_faces(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """(lower face, upper face) node ids of the slot, sorted by x."""
    X = mesh.nodes
    on = X[:, 0] <= SLOT_COLS * H + 1e-12
    lower = np.flatnonzero(on & np.isclose(X[:, 1], SLOT_ROW * H))
    upper = np.flatnonzero(on & np.isclose(X[:, 1], (SLOT_ROW + 1) * H))
    return lower[np.argsort(X[lower, 0])], upper[np.argsort(X[upper, 0])]


def crossing(x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """Deepest crossing (m) of the two faces, from the positions alone: how far a node of either
    face is beyond the other face's polyline (upper below lower), > 0 when they interpenetrate."""
    lo, up = x[lower], x[upper]
    depth = np.interp(up[:, 0], lo[:, 0], lo[:, 1], left=np.nan, right=np.nan) - up[:, 1]
    depth2 = lo[:, 1] - np.interp(lo[:, 0], up[:, 0], up[:, 1], left=np.nan, right=np.nan)
    return float(np.nanmax(np.concatenate([depth, depth2])))


def compress_slot(self_contact: bool, squeeze=1.0e-3, T=2.0e-3, every=1):
    """Compress the slotted block by ``squeeze`` (m, smooth step over T, then held T/2): top and
    bottom held in x, the bottom fixed. Returns (integrator, self-contact, deepest crossing seen
    (m), the time step)."""
    mesh = slotted_block()
    model = build_model(mesh, RUBBER, 0.05)
    beta = 0.2 * model.length.min() / model.dilatational_speed
    dt_el = model.stable_time_step(0.06, beta)
    top, bottom = mesh.boundary("top"), mesh.boundary("bottom")
    presc = (Prescribed.of(top, 0, 0.0) + Prescribed.of(top, 1, -squeeze, kind=0, t0=0.0, t1=T)
             + Prescribed.of(bottom, 0, 0.0) + Prescribed.of(bottom, 1, 0.0))
    sc = SC.SelfContact(mesh.nodes, mesh.elements, model.mass, dt_el, exclude=np.concatenate([top, bottom]),
                        enabled=self_contact)
    dt = 0.9 * dt_el / np.sqrt(1.0 + sc.ratio)
    ig = Explicit(model, dt, presc, None, stiffness_damping_time=beta)
    ig.set_self_contact(sc)
    lower, upper = slot_faces(mesh)
    worst = -np.inf
    while ig.time < 1.5 * T:
        assert ig.advance_to(np.inf, max_steps=every) == every
        worst = max(worst, crossing(mesh.nodes + ig.u, lower, upper))
    return ig, sc, worst, dt


@pytest.fixture(scope="module")
def closed_slot():
    return compress_slot(True)


def test_slot_faces_do_not_cross(closed_slot):
    """At every step the slot's faces stay apart to within 0.15 h (measured 0.09 h; the penalty
    lets the nodes in by p / k, p ~ 0.35 E* here), where without self-contact they pass through
    each other by more than an element (so the check can fail)."""
    ig, sc, worst, _ = closed_slot
    assert sc.state[SC.S_ACTIVE] > 10                         # the slot closed along its length
    assert worst < 0.15 * H
    assert sc.state[SC.S_MAX_PEN] < 0.15 * H
    _, _, worst_off, _ = compress_slot(False, every=20)
    assert worst_off > H


def test_slot_force_pairs_balance(closed_slot):
    """The self-contact forces of the closed slot (the kernel alone, on a zero force vector) sum
    to zero and have no moment, to round-off of their magnitude."""
    ig, sc, _, _ = closed_slot
    mesh = ig.model.mesh
    f = np.zeros_like(ig.u)
    SC.forces_at(mesh.nodes, ig.u, sc.arrays(), f)
    scale = np.abs(f).sum()
    assert scale > 0 and sc.state[SC.S_ACTIVE] > 10
    assert np.abs(f.sum(axis=0)).max() < 1e-12 * scale
    x = mesh.nodes + ig.u
    moment = np.sum(x[:, 0] * f[:, 1] - x[:, 1] * f[:, 0])
    assert abs(moment) < 1e-12 * scale * 0.008


def test_slot_energy_balance(closed_slot):
    """ETOTAL with the self-contact potential in ALLIE closes to < 1 % of ALLWK (measured 0.05 %)
    and the potential is a visible part of ALLIE (so the check is not trivial)."""
    ig, sc, _, _ = closed_slot
    e = ig.energies()
    assert abs(e["ETOTAL"]) < 0.01 * e["ALLWK"]
    assert ig.self_contact_energy > 0.01 * e["ALLIE"]


def test_automatic_stiffness_step_rule(closed_slot):
    """The automatic stiffness adds at most r w^2 (w = 2 / dt_el, r = 0.1) to the highest
    eigenvalue, so the stable step is dt_el / sqrt(1 + r) (4.7 % below dt_el). Checked on the
    closed slot: the largest eigenvalue of M^-1/2 K_c M^-1/2, K_c the tangent of the self-contact
    forces by central differences, is below r w^2."""
    ig, sc, _, dt = closed_slot
    mesh, mass = ig.model.mesh, ig.model.mass
    dt_el = dt * np.sqrt(1 + sc.ratio) / 0.9
    assert sc.omega2() == pytest.approx(SC.AUTO_RATIO * (2 / dt_el) ** 2, rel=1e-12)
    dofs = [(i, d) for i in sc.nodes for d in range(2)]
    Kc = np.zeros((len(dofs), len(dofs)))
    eps = 1e-9
    for col, (i, d) in enumerate(dofs):
        out = []
        for sgn in (1, -1):
            u = ig.u.copy()
            u[i, d] += sgn * eps
            f = np.zeros_like(u)
            SC.forces_at(mesh.nodes, u, sc.arrays(), f)
            out.append(np.array([f[j, e] for j, e in dofs]))
        Kc[:, col] = -(out[0] - out[1]) / (2 * eps)
    m = np.array([mass[i] for i, _ in dofs])
    A = Kc / np.sqrt(np.outer(m, m))
    lam = np.linalg.eigvals(A).real.max()
    assert lam > 0.2 * sc.omega2()                       # the springs are there and not negligible
    assert lam <= sc.omega2() * (1 + 1e-6)


# ------------------------------------------------------------------ Hertz: two cylinders of one mesh
R, HALF_W, HEIGHT, HH = 0.020, 0.005, 0.008, 1.0e-4       # m: radius, half width, height, element size


def cap(sign: float, gap: float) -> Mesh:
    """A cap of the disk of radius R, |x| <= HALF_W, HEIGHT tall (uniform mapped mesh, size HH):
    sign = +1 its arc at the bottom with the lowest point at y = gap / 2; -1 mirrored below."""
    b = block(2 * HALF_W, HEIGHT, HH, origin=(-HALF_W, 0.0))
    x, s = b.nodes[:, 0], b.nodes[:, 1] / HEIGHT
    arc = R - np.sqrt(R * R - x * x)
    y = arc + s * (HEIGHT - arc) + 0.5 * gap
    el = b.elements if sign > 0 else b.elements[:, ::-1]         # keep them counter-clockwise
    return Mesh(np.column_stack([x, sign * y]), el, {"far": b.boundary("top")})


def two_cylinders(gap: float) -> tuple[Mesh, np.ndarray, np.ndarray]:
    """One mesh holding both caps (disjoint: ``gap`` between their lowest points); returns it with
    the far (anchored) edges of the upper and lower caps."""
    up, lo = cap(+1, gap), cap(-1, gap)
    n = up.n_nodes
    mesh = Mesh(np.vstack([up.nodes, lo.nodes]), np.vstack([up.elements, lo.elements + n]))
    return mesh, up.boundary("far"), lo.boundary("far") + n


def hertz_two_cylinders(squeeze=1.0e-4, gap=1e-5):
    """Press the two caps together by ``squeeze`` (m, smooth step over 1 ms with mass damping,
    then a damped 1.5 ms hold); returns (P' N/m on the upper cap from the self-contact forces,
    b (m) from the second moment of its nodal contact forces, Hertz b (m))."""
    mesh, far_up, far_lo = two_cylinders(gap)
    model = build_model(mesh, RUBBER, 0.05)
    beta = 0.2 * model.length.min() / model.dilatational_speed
    dt_el = model.stable_time_step(0.06, beta)
    squeeze, T, hold = squeeze + gap, 1.0e-3, 1.5e-3
    presc = (Prescribed.of(far_up, 0, 0.0) + Prescribed.of(far_up, 1, -squeeze, kind=0, t0=0.0, t1=T)
             + Prescribed.of(far_lo, 0, 0.0) + Prescribed.of(far_lo, 1, 0.0))
    sc = SC.SelfContact(mesh.nodes, mesh.elements, model.mass, dt_el, exclude=np.concatenate([far_up, far_lo]))
    ig = Explicit(model, 0.9 * dt_el / np.sqrt(1 + sc.ratio), presc, None, damping=6000.0,
                  damping_until=T + hold, stiffness_damping_time=beta)
    ig.set_self_contact(sc)
    ig.advance_to(T + hold)
    f = np.zeros_like(ig.u)
    SC.forces_at(mesh.nodes, ig.u, sc.arrays(), f)
    upper = np.arange(mesh.n_nodes) < mesh.n_nodes // 2
    F = f[upper, 1]
    P = F.sum()                                   # the lower cap pushes the upper one up
    x = (mesh.nodes + ig.u)[upper, 0]
    b = 2.0 * np.sqrt(np.sum(np.abs(F) * x * x) / np.sum(np.abs(F)))
    e_star = RUBBER.plane_strain_modulus / 2.0
    b_hertz = np.sqrt(4.0 * P * (R / 2.0) / (np.pi * e_star))
    return P, b, b_hertz


def test_hertz_two_cylinders():
    """Two equal cylinders (plane strain) of one mesh pressed together by 0.2 mm touch only
    through self-contact (no substrate); half-width b = sqrt(4 P' R* / (pi E*)), 1/R* = 2/R,
    1/E* = 2 (1 - nu^2)/E, within 5 %. b from the second moment of the nodal contact forces
    (sum F x^2 / sum F = b^2 / 4 for the Hertz pressure), so it is resolved below the element
    size. Linear Hertz is good to O(b/R), b/R = 0.063 here. Measured: P' = 90.4 N/m, b = 1.265 mm
    against 1.273 mm (-0.6 %; at 0.1 mm: 39.8 N/m, +0.5 %)."""
    P, b, b_hertz = hertz_two_cylinders(2.0e-4)
    assert b / HH > 8                             # resolved
    assert b == pytest.approx(b_hertz, rel=0.05), (P, b, b_hertz)


def test_kymograph_sees_the_lowest_surface_point_where_the_surface_folds():
    """The sampled surface folds back (x not monotone along it): P0 (-3, 0.4) -> P1 (1, 0.4) ->
    P2 (-1, 0.1) -> P3 (3, 0) mm, P3 in contact. Each kymograph x takes the lowest branch (the one
    seen through the substrate): contact and gap from the linear interpolation on that segment."""
    from detachwave.kernels.surface import sample_line

    X = 1e-3 * np.array([[-3.0, 0.4], [1.0, 0.4], [-1.0, 0.1], [3.0, 0.0]])
    status = np.array([0, 0, 0, 1])
    grid = 1e-3 * np.array([-2.5, -0.5, 0.0, 0.5, 2.0])
    contact, gap = np.zeros(grid.size), np.zeros(grid.size)
    sample_line(X, np.zeros_like(X), status, np.arange(4), grid, 0.0, contact, gap)
    # x = -2.5: only the upper branch P0-P1 covers it (0.4 mm, open)
    assert contact[0] == 0.0 and gap[0] == pytest.approx(0.4e-3, rel=1e-12)
    for k, xg in enumerate(grid[1:4], start=1):     # the lowest branch P2-P3
        w = (xg - X[2, 0]) / (X[3, 0] - X[2, 0])
        assert contact[k] == pytest.approx(w, rel=1e-12)
        assert gap[k] == pytest.approx((1 - w) * 0.1e-3, rel=1e-12)
    w = (grid[4] - X[2, 0]) / (X[3, 0] - X[2, 0])   # x = 2: only P2-P3
    assert contact[4] == pytest.approx(w, rel=1e-12)

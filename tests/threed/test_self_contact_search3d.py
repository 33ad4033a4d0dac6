"""The 3D self-contact search (triangle facets) finds the pairs and forces of its rule against a
brute-force reference (every slave against every facet, in numpy), with the candidate list kept
from step to step, the smooth pairs left out of it, and the list rebuilt when the surface moves or
turns; and the smooth-pair exclusion's bounds hold (a facet turned by theta_t or more asks for a
rebuild, one turned by less does not).

Two H8 blocks of one mesh are pressed into each other, sheared, bent and shaken through 30 states;
at each the kernel's ``apply`` (the step loop's call, with its stored list) must give the
reference's active facet for every surface node and its forces.
"""
from __future__ import annotations

import numpy as np

from detachwave.kernels import self_contact as SC
from detachwave.mesh.generate3d import block3d
from self_contact_rule import force_error, slave_rule

H = 5e-4                                   # m, element size
RHO = 1150.0                               # kg/m^3
DT_EL = 2.0e-7                             # s, the elastic stable step of the automatic stiffness
NZ = 2                                     # elements through each block's height


def blocks():
    """Two 4 x 3 x 2-element blocks: one on z in [0, 2 H], the other above it, shifted by
    (1.5 H, 0.5 H) in x, y (so that nodes land inside the other's facets)."""
    a = block3d(4 * H, 3 * H, NZ * H, H, origin=(0.0, 0.0, 0.0))
    X = np.vstack([a.nodes, a.nodes + [1.5 * H, 0.5 * H, NZ * H]])
    el = np.vstack([a.elements, a.elements + a.nodes.shape[0]])
    mass = np.zeros(X.shape[0])
    np.add.at(mass, el.ravel(), RHO * H ** 3 / 8)
    return X, el, mass


def reference(X, u, sc, mass):
    """The pairing rule of the module docstring, brute force: (active facet per slave, forces)."""
    x = X + u
    fa = sc.facets
    e0, e1 = x[fa[:, 1]] - x[fa[:, 0]], x[fa[:, 2]] - x[fa[:, 0]]
    cr = np.cross(e0, e1)
    area = 0.5 * np.linalg.norm(cr, axis=1)
    fn = cr / (2 * area[:, None])
    X0 = X[fa]
    hf = np.sqrt(np.linalg.norm(np.cross(X0[:, 1] - X0[:, 0], X0[:, 2] - X0[:, 0]), axis=1))
    omega2 = SC.AUTO_RATIO * (2 / DT_EL) ** 2
    f = np.zeros_like(X)
    best_of = np.full(sc.nodes.size, -1)
    for s, i in enumerate(sc.nodes):
        ring, hs, nn, inv_near = slave_rule(fa, i, area, fn, hf, mass)
        ok = ~np.isin(fa, ring).any(axis=1) & (fn @ nn < SC.FACING)
        d = x[i] - x[fa[:, 0]]
        a11, a12, a22 = (e0 * e0).sum(1), (e0 * e1).sum(1), (e1 * e1).sum(1)
        b1, b2 = (d * e0).sum(1), (d * e1).sum(1)
        det = a11 * a22 - a12 * a12
        s1, s2 = (a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det
        N = np.column_stack([1 - s1 - s2, s1, s2])
        g = (d * fn).sum(1)
        ok &= (N >= -SC.EPS).all(axis=1) & (g < SC.OFFSET * hs) & (g > -SC.DEPTH * hs)
        if not ok.any():
            continue
        q = np.flatnonzero(ok)
        best = q[np.lexsort((q, np.abs(g[q])))[0]]
        best_of[s] = best
        p = omega2 / (2 * (1 / mass[i] + inv_near)) * (SC.OFFSET * hs - g[best])
        f[i] += p * fn[best]
        for a in range(3):
            f[fa[best, a]] -= N[best, a] * p * fn[best]
    return best_of, f


def test_pairs_and_forces_match_the_brute_force_rule_with_the_list_kept():
    X, el, mass = blocks()
    sc = SC.SelfContact(X, el, mass, DT_EL)
    a = sc.arrays()
    rng = np.random.default_rng(11)
    n_lower = X.shape[0] // 2
    upper = np.arange(X.shape[0]) >= n_lower
    lists, fresh = SC.load_lists(a)
    n_states, n_active, worst = 30, 0, 0.0
    for k in range(n_states):
        s = k / (n_states - 1)
        u = np.zeros_like(X)
        zu = X[upper, 2] - NZ * H                       # height in the upper block
        u[upper, 2] = -0.6 * H * s                      # pressed in by up to 0.6 H
        u[upper, 0] = 0.5 * H * s * zu / (NZ * H)       # sheared
        xl = X[~upper, 0] / (4 * H)
        u[~upper, 2] = 0.4 * H * s * np.sin(np.pi * xl) * X[~upper, 2] / (NZ * H)   # the lower block bent
        u += 0.08 * H * rng.standard_normal(u.shape) * s    # shaken
        f = np.zeros_like(X)
        lists = SC.apply(X, u, f, 0.0, a, lists, fresh and k == 0)
        best, f_ref = reference(X, u, sc, mass)
        worst = max(worst, force_error(sc, f, best, f_ref))
        n_active += int(sc.state[SC.S_ACTIVE])
    assert worst < 1e-12
    assert n_active > 100                               # the check saw many pairs
    assert sc.state[SC.S_BUILDS] < n_states             # and the list was kept between some states


def test_the_smooth_neighbours_are_left_out_of_the_list():
    """At rest, a node in the middle of a flat face (4 elements from the block's edges, beyond the
    list's reach of about 2.6 h) has no candidate: its neighbours beyond the 1-ring lie in its
    plane (normals 0 degrees apart, within theta_0); with the exclusion off (facing outside
    [0, 1)) the same node has the ring of facets that the distance test lets through."""
    m = block3d(8 * H, 8 * H, 6 * H, H, origin=(0.0, 0.0, 0.0))
    mass = np.zeros(m.nodes.shape[0])
    np.add.at(mass, m.elements.ravel(), RHO * H ** 3 / 8)
    sc = SC.SelfContact(m.nodes, m.elements, mass, DT_EL)
    s = int(np.flatnonzero(np.all(np.isclose(m.nodes[sc.nodes], [4 * H, 4 * H, 6 * H]), axis=1))[0])
    u0 = np.zeros_like(m.nodes)
    ptr = SC.rebuild(m.nodes, u0, sc.arrays())[0]
    assert ptr[s + 1] - ptr[s] == 0
    sc.par[SC.C_FACING] = -0.5
    ptr = SC.rebuild(m.nodes, u0, sc.arrays())[0]
    assert ptr[s + 1] - ptr[s] >= 10


def _rotated(X, angle):
    """Displacements of the rigid rotation by ``angle`` (rad) about the x axis: the facets with
    normals along y or z turn by ``angle``, those along x not at all."""
    c, s = np.cos(angle), np.sin(angle)
    R = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    return X @ R.T - X


def test_a_facet_turned_by_theta_t_asks_for_a_rebuild():
    """theta_0 = smooth phi, theta_t = (1 - smooth) phi / 2 with phi = arccos(facing) (so that
    theta_0 + 2 theta_t = phi); none outside facing in [0, 1) or smooth in (0, 1); and ``turned``
    is true exactly beyond theta_t (a rigid rotation turns the y and z facets by its angle)."""
    for smooth in (SC.SMOOTH, 0.5, 0.2):
        c0, ct = SC.smooth_cosines(0.0, smooth)
        assert abs(np.degrees(np.arccos(c0)) - 90.0 * smooth) < 1e-9
        assert abs(np.degrees(np.arccos(ct)) - 45.0 * (1.0 - smooth)) < 1e-9
    c0, ct = SC.smooth_cosines(0.5, 0.5)                 # phi = 60 degrees
    assert abs(np.degrees(np.arccos(c0)) - 30.0) < 1e-9 and abs(np.degrees(np.arccos(ct)) - 15.0) < 1e-9
    for facing, smooth in ((-0.1, 0.5), (1.0, 0.5), (0.0, 0.0), (0.0, 1.0)):
        assert SC.smooth_cosines(facing, smooth) == (2.0, 2.0)
    X, el, mass = blocks()
    sc = SC.SelfContact(X, el, mass, DT_EL)
    u0 = np.zeros_like(X)
    SC.rebuild(X, u0, sc.arrays())
    sm = sc.par[SC.C_SMOOTH]
    t = 45.0 * (1.0 - sm)                                # degrees
    assert not SC.turned(X, u0, sc.facets, sc.bwork, 0.0, sm)
    assert not SC.turned(X, _rotated(X, np.radians(t - 0.1)), sc.facets, sc.bwork, 0.0, sm)
    assert SC.turned(X, _rotated(X, np.radians(t + 0.1)), sc.facets, sc.bwork, 0.0, sm)
    assert SC.turned(X, _rotated(X, np.radians(-t - 0.1)), sc.facets, sc.bwork, 0.0, sm)
    assert not SC.turned(X, _rotated(X, np.radians(60.0)), sc.facets, sc.bwork, -0.1, sm)   # no exclusion
    collapsed = np.zeros_like(X)
    fa = sc.facets[0]
    collapsed[fa[1]] = X[fa[0]] - X[fa[1]]            # a facet of zero size: its normal is lost
    assert SC.turned(X, collapsed, sc.facets, sc.bwork, 0.0, sm)

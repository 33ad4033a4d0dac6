"""The self-contact search finds the pairs of its rule, and the forces of its rule, against a
brute-force reference (every slave against every facet, in Python), while the candidate list is
kept from step to step and rebuilt only when the surface has moved enough.

Two blocks of one mesh are pressed into each other, sheared and shaken (random node motions of
a tenth of an element), through 40 states; at each the kernel's ``apply`` (the step loop's call,
with its stored list) must give the reference's active facet for every surface node and its forces.
"""
from __future__ import annotations

import numpy as np

from detachwave.kernels import self_contact as SC
from self_contact_rule import force_error, slave_rule

H = 2.5e-4                                 # m, element size
RHO = 1150.0                               # kg/m^3


def blocks(nx=8, ny=3):
    """Two nx x ny blocks of H-squares: [0, nx H] x [0, ny H] and the same shifted by (1.5 H, ny H)."""
    xs, ys = np.meshgrid(np.arange(nx + 1) * H, np.arange(ny + 1) * H)
    X1 = np.column_stack([xs.ravel(), ys.ravel()])
    e = []
    for j in range(ny):
        for i in range(nx):
            a = j * (nx + 1) + i
            e.append([a, a + 1, a + nx + 2, a + nx + 1])
    e = np.array(e)
    n1 = X1.shape[0]
    X = np.vstack([X1, X1 + [1.5 * H, ny * H]])
    elements = np.vstack([e, e + n1])
    mass = np.zeros(X.shape[0])
    np.add.at(mass, elements.ravel(), RHO * H * H / 4)
    return X, elements, mass


def reference(X, u, sc, mass):
    """The pairing rule, brute force: (active facet per slave, forces (n_nodes, 2))."""
    x = X + u
    facets = sc.facets
    t = x[facets[:, 1]] - x[facets[:, 0]]
    L = np.linalg.norm(t, axis=1)
    fn = np.column_stack([t[:, 1], -t[:, 0]]) / L[:, None]
    L0 = np.linalg.norm(X[facets[:, 1]] - X[facets[:, 0]], axis=1)
    omega2 = SC.AUTO_RATIO * (2 / DT_EL) ** 2
    f = np.zeros_like(X)
    best_of = np.full(sc.nodes.size, -1)
    for s, i in enumerate(sc.nodes):
        ring, hs, nn, inv_near = slave_rule(facets, i, L, fn, L0, mass)
        best, gbest, xib = -1, np.inf, 0.0
        for q in range(facets.shape[0]):
            if np.isin(facets[q], ring).any() or nn @ fn[q] >= SC.FACING:
                continue
            d = x[i] - x[facets[q, 0]]
            xi = d @ t[q] / (L[q] ** 2)
            if 1 - xi < -SC.EPS or xi < -SC.EPS:
                continue
            g = d @ fn[q]
            if g >= SC.OFFSET * hs or g <= -SC.DEPTH * hs:
                continue
            if abs(g) < abs(gbest) or (abs(g) == abs(gbest) and q < best):
                best, gbest, xib = q, g, xi
        best_of[s] = best
        if best >= 0:
            k = omega2 / (2 * (1 / mass[i] + inv_near))
            p = k * (SC.OFFSET * hs - gbest)
            f[i] += p * fn[best]
            f[facets[best, 0]] -= (1 - xib) * p * fn[best]
            f[facets[best, 1]] -= xib * p * fn[best]
    return best_of, f


DT_EL = 1.0e-7


def test_pairs_and_forces_match_the_brute_force_rule_with_the_list_kept():
    X, el, mass = blocks()
    sc = SC.SelfContact(X, el, mass, DT_EL)
    a = sc.arrays()
    rng = np.random.default_rng(7)
    upper = X[:, 1] > 3 * H + 1e-12
    upper |= np.isclose(X[:, 1], 3 * H) & (np.arange(X.shape[0]) >= X.shape[0] // 2)
    lists, fresh = SC.load_lists(a)
    n_states, n_active, worst = 40, 0, 0.0
    for k in range(n_states):
        s = k / (n_states - 1)
        u = np.zeros_like(X)
        u[upper, 1] = -0.7 * H * s                       # pressed in by up to 0.7 H
        u[upper, 0] = 0.6 * H * s * (X[upper, 1] - 3 * H) / (3 * H)    # and sheared
        u += 0.1 * H * rng.standard_normal(u.shape) * s  # shaken
        f = np.zeros_like(X)
        lists = SC.apply(X, u, f, 0.0, a, lists, fresh and k == 0)
        best, f_ref = reference(X, u, sc, mass)
        worst = max(worst, force_error(sc, f, best, f_ref))
        n_active += int(sc.state[SC.S_ACTIVE])
    assert worst < 1e-12
    assert n_active > 100                               # the check saw many pairs
    assert sc.state[SC.S_BUILDS] < n_states             # and the list was kept between some states

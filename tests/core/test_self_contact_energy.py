"""The self-contact energy booked in ALLIE is minus the work of the self-contact forces (trapezoidal
rule), so it stays in the balance when a pair is lost, and the lost energy is reported on its own.

Closed form: two blocks of one mesh, one pressed rigidly into the other by equal increments
delta along the normal. Two pairs engage (a corner of each square against the other's face),
each a linear spring k_s (offset h_s / 20 - g), so while they are held the trapezoid is exact,
booked = potential = 2 k_s pen^2 / 2; the step that takes them past the detection depth (one
element, g <= -h_s) books the first half of the last interval only: booked = 2 (k_s pen^2 / 2 +
k_s pen delta / 2) at the last held penetration pen, with nothing left in the potential.
"""
from __future__ import annotations

import numpy as np
import pytest

from detachwave.kernels import self_contact as SC

A = 1.0e-3                  # m, side of the squares
RHO = 1000.0                # kg/m^3
DT_EL = 1.0e-6              # s, the stable step of the automatic stiffness


def two_squares():
    """Block B [-A, A] x [0, A] (two elements, nodes 0-5) and the block [0.2 A, 1.2 A] x [A, 4 A]
    (one element, nodes 6-9; tall so that its top stays clear of B) resting on it, B's right face
    and the upper block's left face left out (``exclude``): two pairs act, corner 6 on B's top and
    corner 3 on the upper block's bottom, each with h_s = A and the slave's and facet's masses m."""
    X = np.array([[-A, 0], [0, 0], [A, 0], [A, A], [0, A], [-A, A],
                  [0.2 * A, A], [1.2 * A, A], [1.2 * A, 4 * A], [0.2 * A, 4 * A]], float)
    elements = np.array([[0, 1, 4, 5], [1, 2, 3, 4], [6, 7, 8, 9]])
    mass = np.zeros(len(X))
    np.add.at(mass, elements.ravel(), RHO * A * A / 4)             # m at corners, 2 m at B's middle nodes
    return X, elements, mass


EXCLUDE = [2, 3, 6, 9]


def k_pair(mass):
    """The automatic stiffness of both pairs (N/m per m): r (2 / dt_el)^2 / (2 (1/m + 1/m))."""
    m = mass[6]
    return SC.AUTO_RATIO * (2 / DT_EL) ** 2 / (2 * (2 / m))


def press(path_pen):
    """Step the self-contact of the two blocks through the states where the upper one sits at the
    penetrations ``path_pen`` (m, relative to first touch at the offset); returns the state after
    each call (booked, potential, lost, active) and the pair stiffness k_s (N/m per m)."""
    X, el, mass = two_squares()
    sc = SC.SelfContact(X, el, mass, DT_EL, exclude=EXCLUDE)
    a = sc.arrays()
    hs = A
    off = SC.OFFSET * hs
    lists, fresh = SC.load_lists(a)
    out = []
    for k, pen in enumerate(path_pen):
        u = np.zeros_like(X)
        u[6:, 1] = off - pen                       # gap g = offset - pen for both pairs
        f = np.zeros_like(X)
        lists = SC.apply(X, u, f, 0.0, a, lists, fresh and k == 0)
        st = sc.state
        out.append((st[SC.S_ENERGY], st[SC.S_POTENTIAL], st[SC.S_LOST], st[SC.S_ACTIVE]))
    return np.array(out), k_pair(mass), sc


def test_booked_energy_equals_potential_while_held_and_keeps_a_lost_pair():
    delta = A / 50
    pens = delta * np.arange(0, 54)               # 52 delta = 1.04 A held (g = -0.99 A), 53 delta lost
    out, ks, sc = press(pens)
    booked, potential, lost, active = out.T
    held = np.flatnonzero(active == 2)
    assert held[0] <= 1 and held[-1] == 52 and active[53] == 0     # (pen = 0 may round to held)
    held = held[held >= 1]
    exact = 2 * 0.5 * ks * pens ** 2
    np.testing.assert_allclose(potential[held], exact[held], rtol=1e-9)
    np.testing.assert_allclose(booked[held], exact[held], rtol=1e-9)      # the trapezoid is exact here
    assert np.all(np.abs(lost[held]) <= 1e-9 * exact[held])
    last = pens[52]
    expect = 2 * (0.5 * ks * last ** 2 + 0.5 * ks * last * delta)
    assert potential[53] == 0.0
    assert booked[53] == pytest.approx(expect, rel=1e-9)
    assert lost[53] == pytest.approx(expect, rel=1e-9)
    assert sc.energies()["lost"] == pytest.approx(expect, rel=1e-9)


def test_static_evaluation_books_the_potential():
    """forces_at (a check, no history) sets the booked energy to the potential at u."""
    X, el, mass = two_squares()
    sc = SC.SelfContact(X, el, mass, DT_EL, exclude=EXCLUDE)
    u = np.zeros_like(X)
    pen = 0.3 * A
    u[6:, 1] = SC.OFFSET * A - pen
    f = np.zeros_like(X)
    SC.forces_at(X, u, sc.arrays(), f)
    ks = k_pair(mass)
    assert sc.state[SC.S_ACTIVE] == 2
    assert sc.state[SC.S_ENERGY] == pytest.approx(ks * pen ** 2, rel=1e-12)
    assert sc.state[SC.S_LOST] == 0.0
    # equal and opposite: each corner gets k pen along the other face's normal, and 0.2 of the
    # other pair's reaction (it is the node of weight N = 0.2 of the face the other corner projects on)
    assert abs(f.sum(axis=0)).max() < 1e-12 * abs(f).max()
    assert f[6, 1] == pytest.approx(1.2 * ks * pen, rel=1e-12) and f[3, 1] == pytest.approx(-1.2 * ks * pen, rel=1e-12)

"""The per-slave quantities of the self-contact pairing rule (module docstring of
:mod:`detachwave.kernels.self_contact`), computed the plain way for the brute-force references of
the 2D and 3D search tests (tests/core/test_self_contact_search.py,
tests/threed/test_self_contact_search3d.py)."""
from __future__ import annotations

import numpy as np


def slave_rule(facets, i, size_now, fn, size_ref, mass):
    """(1-ring nodes, h_s, unit node normal, largest 1/m over the nodes of its facets) of surface
    node i: the facets that hold it, their nodes, the mean reference size of those facets and their
    normals ``fn`` weighted by their current sizes ``size_now`` (length in 2D, area in 3D)."""
    mine = np.flatnonzero((facets == i).any(axis=1))
    nn = (size_now[mine, None] * fn[mine]).sum(axis=0)
    return (np.unique(facets[mine]), size_ref[mine].mean(), nn / np.linalg.norm(nn),
            max(1 / mass[j] for j in facets[mine].ravel()))


def force_error(sc, f, best, f_ref) -> float:
    """Check one state of ``apply`` against the reference: the active facets equal; returns the
    largest force difference over the reference's scale (``apply`` adds the forces to f_int, sign
    -1), or 0 with ``f`` untouched to the bit when nothing is active."""
    np.testing.assert_array_equal(sc.facet, best)
    scale = np.abs(f_ref).max()
    if scale > 0:
        return float(np.abs(-f - f_ref).max() / scale)
    assert not f.any()
    return 0.0

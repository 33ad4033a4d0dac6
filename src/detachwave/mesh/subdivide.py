"""Nested refinement of a Q4 or H8 mesh: every element split into ``n`` parts along each edge.

A mesh-convergence study is cleanest on a *nested* family: the mesh of level k + 1 is the mesh of
level k with every element split, so that each level contains the previous one, every element's
aspect ratio and shape stay as they were, and the whole body (not only the contact zone) is
refined by the same ratio. Re-meshing at a smaller ``element_size_contact`` gives none of this
(the graded zones' depth and the element shapes change with the size, and ``element_size_far``
stays put); :func:`subdivide` gives all of it.

The new nodes are the images of a regular ``(n + 1)^dim`` grid of the unit square (cube) under
each element's bilinear (trilinear) map. A new node shared by neighbouring elements is recognised
exactly, without coordinates: it is identified by its nonzero interpolation weights on the parent
nodes (integers ``prod(i or n - i)`` over ``n^dim``), which are the same from every element that
holds it. A new node belongs to a named node set when every parent node it interpolates between
does (a node on an edge between two contact nodes is a contact node); sets that were sorted by x
(then y), or by y, stay so.

Straight-sided elements cannot follow a curved surface: a new node on a chord of the half-disk's
arc lies up to ``h^2 / (8 R)`` inside it (6 nm at h = 0.1 mm, R = 20 mm: 6 % of the 100 nm TIR
depth that counts as contact). ``project`` moves the new nodes of a named set back onto the
analytic surface (:func:`onto_sphere`, :func:`onto_cylinder`); the parent's nodes are not moved,
so the subdivided mesh keeps them bit for bit.
"""
from __future__ import annotations

from typing import Callable, Mapping

import numpy as np

from detachwave.mesh.mesh import Mesh

# corners of the unit square (Q4, counter-clockwise) and cube (H8, the numbering of kernels.h8)
_CORNERS = {
    2: np.array([[0, 0], [1, 0], [1, 1], [0, 1]]),
    3: np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]]),
}

Projection = Callable[[np.ndarray], np.ndarray]


def _grid(n: int, dim: int) -> np.ndarray:
    """Integer grid points (m, dim) of {0..n}^dim, the first axis fastest."""
    axes = np.meshgrid(*([np.arange(n + 1)] * dim), indexing="ij")
    return np.stack([a.ravel(order="F") for a in axes], axis=1)


def _weights(n: int, dim: int) -> np.ndarray:
    """Integer interpolation weights (m, 2^dim) of the grid points on the corners (sum n^dim)."""
    g = _grid(n, dim)[:, None, :]                                  # (m, 1, dim)
    c = _CORNERS[dim][None, :, :]                                  # (1, corners, dim)
    return np.prod(np.where(c == 1, g, n - g), axis=2)            # (m, corners)


def _children(n: int, dim: int) -> np.ndarray:
    """Local grid-point indices (n^dim, 2^dim) of the child elements, in the parent's node order."""
    stride = (n + 1) ** np.arange(dim)
    cells = _grid(n - 1, dim)                                      # lower corner of each child
    return (cells[:, None, :] + _CORNERS[dim][None, :, :]) @ stride


def _lex(X: np.ndarray, first: int) -> np.ndarray:
    """Order of the points X (k, dim) by coordinate ``first``, then the others in turn."""
    axes = [first] + [d for d in range(X.shape[1]) if d != first]
    return np.lexsort(tuple(X[:, d] for d in reversed(axes)))


def _ordered(ids: np.ndarray, parent: np.ndarray, nodes: np.ndarray, parent_nodes: np.ndarray) -> np.ndarray:
    """``ids`` sorted as the parent set was: by x (then y, z), by y (then x, z), or else by id."""
    for first in (0, 1):
        if np.array_equal(_lex(parent_nodes[parent], first), np.arange(parent.size)):
            return ids[_lex(nodes[ids], first)]
    return np.sort(ids)


def subdivide(mesh: Mesh, n: int, project: Mapping[str, Projection] | None = None) -> Mesh:
    """The mesh with every element split into ``n`` parts along each edge (``n^dim`` children).

    Parameters
    ----------
    mesh : Mesh
        Q4 (2D) or H8 (3D).
    n : int
        Parts per edge, >= 1 (1 returns ``mesh`` itself).
    project : mapping set name -> function (k, dim) -> (k, dim), optional
        Moves the *new* nodes of that named set onto the analytic surface they approximate (m).

    Returns
    -------
    Mesh
        Nodes: the parent's first, in their order and bit for bit, then the new ones. Elements:
        the children of parent element e are ``n^dim * e`` to ``n^dim * (e + 1) - 1``, with the
        parent's orientation. Named sets: see the module docstring.
    """
    if int(n) != n or n < 1:
        raise ValueError(f"n = {n!r}: a whole number of parts per edge >= 1 is needed")
    n = int(n)
    if n == 1:
        return mesh
    dim, el = mesh.dim, mesh.elements
    per = 2 ** dim
    if el.shape[1] != per:
        raise ValueError(f"subdivide needs Q4 or H8 elements; this mesh has {el.shape[1]} nodes per element in {dim}D")
    W = _weights(n, dim)                                           # (m, per) integers
    m = W.shape[0]
    ne = el.shape[0]
    n_old = mesh.n_nodes
    # each grid point of each element as its sorted (parent node, weight) pairs, padded with
    # (n_old, 0): one past the last node id, so that the padding sorts last
    ids = np.broadcast_to(el[:, None, :], (ne, m, per))
    w = np.broadcast_to(W[None, :, :], (ne, m, per))
    node_key = np.where(w > 0, ids, n_old)
    order = np.argsort(node_key, axis=2, kind="stable")
    node_key = np.take_along_axis(node_key, order, axis=2)
    w_key = np.take_along_axis(np.where(w > 0, w, 0), order, axis=2)
    keys = np.concatenate([node_key, w_key], axis=2).reshape(ne * m, 2 * per)
    unique, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    # coordinates of each distinct point from its first occurrence
    e_first, g_first = np.divmod(first, m)
    X = np.einsum("kc,kcd->kd", W[g_first].astype(np.float64) / n ** dim, mesh.nodes[el[e_first]])
    # the parent's vertices keep their ids (and coordinates); new points follow in key order
    is_vertex = W[g_first].max(axis=1) == n ** dim                # a vertex's key: (its node, n^dim)
    new_id = np.empty(unique.shape[0], np.int64)
    new_id[is_vertex] = unique[is_vertex, 0]
    n_new = int(np.count_nonzero(~is_vertex))
    new_id[~is_vertex] = n_old + np.arange(n_new)
    nodes = np.empty((n_old + n_new, dim))
    nodes[:n_old] = mesh.nodes
    nodes[new_id[~is_vertex]] = X[~is_vertex]
    point_ids = new_id[inverse].reshape(ne, m)
    elements = point_ids[:, _children(n, dim)].reshape(ne * n ** dim, per)
    # named sets: a new node is in a set when all the parent nodes it interpolates between are
    parents = unique[~is_vertex, :per]                                # (n_new, per), n_old padded
    new_nodes = new_id[~is_vertex]
    sets = {}
    for name, members in mesh.boundaries.items():
        inside = np.zeros(n_old + 1, bool)                           # last slot: the padding
        inside[members] = True
        inside[n_old] = True
        added = new_nodes[np.all(inside[parents], axis=1)]
        if project and name in project and added.size:
            nodes[added] = project[name](nodes[added])
        sets[name] = np.concatenate([members, added])
    # sorted once every projection has moved its nodes (a 3D cap's rim nodes are in two sets)
    sets = {name: _ordered(ids_, mesh.boundaries[name], nodes, mesh.nodes) for name, ids_ in sets.items()}
    return Mesh(nodes, elements, sets)


def onto_sphere(centre, radius: float) -> Projection:
    """Radial projection onto the circle (2D) or sphere (3D) of ``radius`` (m) about ``centre``."""
    c = np.asarray(centre, np.float64)

    def project(X: np.ndarray) -> np.ndarray:
        d = X - c
        return c + radius * d / np.linalg.norm(d, axis=1, keepdims=True)
    return project


def onto_cylinder(radius: float) -> Projection:
    """Radial projection onto the vertical cylinder x^2 + y^2 = radius^2 (m), z kept (3D caps' sides)."""
    def project(X: np.ndarray) -> np.ndarray:
        out = X.copy()
        r = np.hypot(X[:, 0], X[:, 1])
        out[:, :2] *= (radius / np.maximum(r, 1e-300))[:, None]
        return out
    return project

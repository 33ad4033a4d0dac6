"""Nested refinement (detachwave.mesh.subdivide, geometry.subdivide, converge --refine split).

Truths: a block split n times per edge is the block meshed at h / n (the same nodes and sets); the
children of a bilinear (trilinear) element tile it exactly, because its iso-parametric lines
(surfaces) are straight (bilinear), so their areas (volumes) sum to the parent's; a chord of angle
theta leaves a circular segment of area R^2 (theta - sin theta) / 2, so splitting every arc chord in
two and putting the new node on the arc divides the area the polygon misses by 4 (1 + O(theta^2));
and Hertz's half-width b = sqrt(4 P' R / (pi E*)) on the split mesh as on a meshed one.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

import detachwave
from detachwave.config.load import default_config
from detachwave.errors import UserInputError
from detachwave.mesh import generate, generate3d
from detachwave.mesh.body import build_body
from detachwave.mesh.subdivide import onto_sphere, subdivide
from detachwave.run.estimate import mesh_counts

R = 0.020


def _same_points(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    """The point sets a and b are the same within tol (m), one to one."""
    if a.shape != b.shape:
        return False
    d, i = cKDTree(b).query(a)
    return bool(d.max() < tol and np.unique(i).size == a.shape[0])


def _areas(nodes: np.ndarray, elements: np.ndarray) -> np.ndarray:
    x = nodes[elements]
    return 0.5 * np.sum(x[..., 0] * np.roll(x[..., 1], -1, axis=1) - np.roll(x[..., 0], -1, axis=1) * x[..., 1],
                        axis=1)


def _hex_volumes(nodes: np.ndarray, elements: np.ndarray) -> np.ndarray:
    """Volumes of trilinear hexes by 2x2x2 Gauss quadrature (exact: det J is a polynomial of
    degree 2 in each direction)."""
    g = np.array([-1.0, 1.0]) / np.sqrt(3.0)
    corners = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                        [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], float)
    x = nodes[elements]                                              # (ne, 8, 3)
    vol = np.zeros(elements.shape[0])
    for a in g:
        for b in g:
            for c in g:
                p = np.array([a, b, c])
                dN = np.empty((8, 3))
                for k in range(3):
                    others = [d for d in range(3) if d != k]
                    dN[:, k] = corners[:, k] / 8 * np.prod(1 + corners[:, others] * p[others], axis=1)
                J = np.einsum("eni,nj->eij", x, dN)
                vol += np.linalg.det(J)
    return vol


# ---------------------------------------------------------------- the operation itself
@pytest.mark.parametrize("n", [2, 3])
def test_split_block_is_the_block_meshed_at_the_smaller_size(n):
    h = 0.3e-3
    coarse = generate.block(1.8e-3, 0.9e-3, h)
    split = subdivide(coarse, n)
    fine = generate.block(1.8e-3, 0.9e-3, h / n)
    assert split.n_elements == fine.n_elements == coarse.n_elements * n ** 2
    assert _same_points(split.nodes, fine.nodes, 1e-9 * h)
    for name, ids in fine.boundaries.items():
        assert np.allclose(split.nodes[split.boundaries[name]], fine.nodes[ids], atol=1e-9 * h, rtol=0)
    assert _areas(split.nodes, split.elements) == pytest.approx(np.full(split.n_elements, (h / n) ** 2), rel=1e-9)


def test_split_block3d_is_the_block3d_meshed_at_the_smaller_size():
    h = 0.4e-3
    split = subdivide(generate3d.block3d(1.6e-3, 0.8e-3, 0.8e-3, h), 2)
    fine = generate3d.block3d(1.6e-3, 0.8e-3, 0.8e-3, h / 2)
    assert split.n_elements == fine.n_elements
    assert _same_points(split.nodes, fine.nodes, 1e-9 * h)
    for name, ids in fine.boundaries.items():
        assert _same_points(split.nodes[split.boundaries[name]], fine.nodes[ids], 1e-9 * h), name
    assert _hex_volumes(split.nodes, split.elements) == pytest.approx(np.full(split.n_elements, (h / 2) ** 3),
                                                                       rel=1e-9)


@pytest.mark.parametrize("n", [2, 3])
def test_children_tile_their_parent_and_keep_its_nodes_and_orientation(n):
    parent = generate.half_disk(R, 4e-4, 2e-3, 0.006)
    split = subdivide(parent, n)                                      # no projection: exact tiling
    assert np.array_equal(split.nodes[:parent.n_nodes], parent.nodes)
    children = _areas(split.nodes, split.elements).reshape(parent.n_elements, n ** 2)
    assert children.min() > 0                                          # counter-clockwise, as the parent
    assert children.sum(axis=1) == pytest.approx(_areas(parent.nodes, parent.elements), rel=1e-10)
    assert split.quality()["max_aspect_ratio"] == pytest.approx(parent.quality()["max_aspect_ratio"], rel=1e-9)


def test_hex_children_tile_their_parent():
    parent = generate3d.hemisphere(R, 1.6e-3, 4e-3, 0.008)
    split = subdivide(parent, 2)
    children = _hex_volumes(split.nodes, split.elements).reshape(parent.n_elements, 8)
    assert children.min() > 0
    assert children.sum(axis=1) == pytest.approx(_hex_volumes(parent.nodes, parent.elements), rel=1e-10)


@pytest.mark.parametrize("n", [2, 3])
def test_new_arc_nodes_lie_on_the_arc_and_the_missed_area_falls_by_n_squared(n):
    parent = generate.half_disk(R, 4e-4, 2e-3, 0.006)
    split = subdivide(parent, n, {"bottom": onto_sphere((0.0, R), R)})
    arc = split.boundaries["bottom"]
    assert arc.size == n * (parent.boundaries["bottom"].size - 1) + 1
    assert np.all(np.diff(split.nodes[arc, 0]) > 0)                   # still sorted along the arc
    assert np.abs(np.hypot(split.nodes[arc, 0], split.nodes[arc, 1] - R) - R).max() < 1e-12 * R
    half = np.pi * R ** 2 / 2
    missed = [half - _areas(m.nodes, m.elements).sum() for m in (parent, split)]
    assert missed[0] / missed[1] == pytest.approx(n ** 2, rel=0.01)
    assert split.quality()["min_jacobian_ratio"] > 0.5
    for name in ("top", "left", "right"):
        ids = split.boundaries[name]
        assert ids.size == n * (parent.boundaries[name].size - 1) + 1
        assert np.all(np.diff(split.nodes[ids, 0]) >= 0)


def test_hemisphere_split_keeps_its_lines_and_sphere():
    parent = generate3d.hemisphere(R, 1.6e-3, 4e-3, 0.008)
    split = subdivide(parent, 2, {"bottom": onto_sphere((0.0, 0.0, R), R)})
    bottom = split.boundaries["bottom"]
    assert np.abs(np.linalg.norm(split.nodes[bottom] - [0.0, 0.0, R], axis=1) - R).max() < 1e-12 * R
    centre, scratch = split.boundaries["centre_line"], split.boundaries["scratch_line"]
    assert centre.size == 2 * parent.boundaries["centre_line"].size - 1
    assert np.all(np.diff(split.nodes[centre, 0]) > 0) and np.abs(split.nodes[centre, 1]).max() < 1e-12 * R
    assert np.all(np.diff(split.nodes[scratch, 1]) > 0) and np.abs(split.nodes[scratch, 0]).max() < 1e-12 * R
    assert np.isin(centre, bottom).all() and np.isin(scratch, bottom).all()


def test_split_refuses_what_it_cannot_split():
    with pytest.raises(ValueError, match="whole number"):
        subdivide(generate.block(1e-3, 1e-3, 5e-4), 1.5)
    block = generate.block(1e-3, 1e-3, 5e-4)
    assert subdivide(block, 1) is block


# ---------------------------------------------------------------- geometry.subdivide
def test_geometry_subdivide_splits_the_mesh_built_at_the_larger_sizes():
    g = default_config().geometry.model_copy(update={"element_size_contact": 2e-4, "element_size_far": 1e-3})
    base = build_body(g.model_copy(update={"element_size_contact": 4e-4, "element_size_far": 2e-3}))
    body = build_body(g.model_copy(update={"subdivide": 2}))
    assert body.mesh.n_elements == 4 * base.mesh.n_elements
    assert np.array_equal(body.mesh.nodes[:base.mesh.n_nodes], base.mesh.nodes)
    assert body.contact.size == 2 * base.contact.size - 1
    assert np.allclose(body.mesh.nodes[body.tracked], [0.0, 0.0])
    lowest = np.sort(np.abs(body.mesh.nodes[body.contact, 0]))
    assert lowest[1] == pytest.approx(2e-4, rel=1e-3)                 # the contact's element size, as asked
    config = default_config().model_copy(update={"geometry": g.model_copy(update={"subdivide": 2})})
    assert mesh_counts(config)[0] == body.mesh.n_elements


@pytest.mark.parametrize("kind, h, far", [("half_disk_cap", 2e-4, 1e-3), ("hemisphere_cap", 8e-4, 2e-3)])
def test_split_bodies_have_the_parts_a_run_needs(kind, h, far):
    """The body of a split cap (2D and 3D): contact faces n^(dim-1) times the parent's, the
    kymograph and scratch lines and the anchor refined along them, the 3D cap's new side nodes
    on its cylinder, and the shortest element length (the stable step's) about halved (exactly
    for parallelograms; measured 0.498 and 0.471)."""
    from detachwave.material import material_from_config
    from detachwave.model import build_model

    bodies, lengths = [], []
    for n in (1, 2):
        c = detachwave.load_config(overrides=[f"geometry.kind={kind}", f"geometry.element_size_contact={h / n}",
                                              f"geometry.element_size_far={far / n}", f"geometry.subdivide={n}"])
        bodies.append(build_body(c.geometry))
        lengths.append(float(build_model(bodies[-1].mesh, material_from_config(c.material)).length.min()))
    coarse, fine = bodies
    dim = fine.dim
    assert fine.contact_faces.shape[0] == 2 ** (dim - 1) * coarse.contact_faces.shape[0]
    assert fine.line.size == 2 * coarse.line.size - 1
    if dim == 3:
        assert fine.scratch_line.size == 2 * coarse.scratch_line.size - 1
        side = fine.mesh.boundaries["side"]
        assert np.abs(np.hypot(*fine.mesh.nodes[side, :2].T) - c.geometry.width / 2).max() < 1e-12
    assert np.all(np.diff(fine.mesh.nodes[fine.line, 0]) > 0)
    assert np.isin(coarse.anchor, fine.anchor).all() and fine.anchor.size > coarse.anchor.size
    assert 0.45 < lengths[1] / lengths[0] <= 0.5 + 1e-9


@pytest.mark.parametrize("overrides, match", [
    (["geometry.subdivide=0"], "subdivide"),
    (["geometry.subdivide=2", "geometry.element_size_contact=2e-3", "geometry.element_size_far=2e-3"],
     "smaller subdivide"),
    (["geometry.kind=mesh", "geometry.mesh_file=part.msh", "geometry.subdivide=2"], "refine the file itself"),
])
def test_bad_subdivide_is_refused(overrides, match):
    with pytest.raises(UserInputError, match=match):
        detachwave.load_config(overrides=overrides)


def test_hertz_half_width_on_a_split_mesh():
    """The 0.4 mm half-disk split in two (h = 0.2 mm at the contact, 5 elements across b): b from
    the gap within 4 % of Hertz's b from the load, the tolerance of the coarse meshed test (linear
    Hertz O(b/R) ~ 1 %, and one node's gap read against b; measured +2.63 %, the half-disk meshed at
    0.2 mm +2.58 %), the last contact node within h/2 of b, the diameter's reaction equal to the
    contact load within 1 % (measured -0.38 %). A new arc node left on its chord would sit up to
    0.25 um inside the arc, beside the ~1 um gaps the fit reads."""
    from test_full_half_disk import full_disk_indentation
    h = 2e-4
    P, b_h, b_gap, x_last, reaction = full_disk_indentation(h, ["geometry.subdivide=2"])
    assert b_gap == pytest.approx(b_h, rel=0.04)
    assert abs(x_last - b_h) < 0.5 * h
    assert reaction == pytest.approx(P, rel=0.01)

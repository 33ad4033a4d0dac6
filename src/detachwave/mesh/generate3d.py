"""3D mesh generators: structured hexahedral meshes (pure NumPy).

``hemisphere`` is the paper's body: the full hemisphere of radius R (the lower half of the sphere
centred at (0, 0, R)), anchored on its flat face ``z = R``, its lowest point at the origin. It is
the 3D analogue of the 2D O-grid (:mod:`detachwave.mesh.generate`): a cube core
``|x|, |y| <= a, R - a <= z <= R`` (``a = core_ratio R``) meshed as a tensor grid, and a ring of
hexes between the sphere and the core's five lower faces. The sphere's surface is the lower half
of an equi-angular cube-sphere: five patches (the bottom one, d ~ (tan ax, tan ay, -1), and four
sides, d ~ (1, tan a, tan b) rotated), their node angles taken from the 2D arc distribution
(:func:`~detachwave.mesh.generate.arc_angles`: uniform ``h_contact`` over the square
``|x|, |y| <= fine_zone_width/2`` of the bottom, graded to ``h_far``, block corners at 45 degrees).
Each surface node is joined to the matching core-boundary point by a straight line carrying the
layers (as in 2D). Quality: the minimum scaled Jacobian is 1/sqrt(3) = 0.577 exactly, at the core's
eight corner cells where three ring blocks meet (the cube-sphere's floor); aspect ratios are
~h_far / h_contact (the core's fine columns). The core carries the fine patch's columns up to the
flat face and the sides carry its strips up to the equator, so the full hemisphere has ~3-4 x the
hexes of the 24 x 9 mm cap at the same sizes (h = 0.4 / 1.5 mm: 70,000 against 22,176; 0.2 / 1 mm:
299,280 against 108,540) and its smallest element is 0.64 h_contact wide.

``hemisphere_cap`` is the truncated cap: the lower cap of the sphere for ``r <= width/2``, a
vertical free cylinder ``r = width/2`` and a flat anchored top at ``z = height``. The (x, y) disc is
an O-grid ("butterfly"): a uniform square core of element size ``h_contact`` plus four side blocks
graded out to the rim; the z-layers grow from ``h_contact`` at the bottom to ``h_far`` at the top.

Named node sets: ``bottom`` (= ``contact``; the whole curved surface, sorted by x then y), ``top``
(the anchored flat face), ``side`` (the cap's free lateral surface; empty for the full
hemisphere), ``centre_line`` (bottom nodes on y = 0, sorted by x: from -R to R on the full
hemisphere) and ``scratch_line`` (bottom nodes on x = 0, sorted by y). Both lines are node lines.
Hex numbering as in :mod:`detachwave.kernels.h8` (nodes 0-3 on the lower face).
"""
from __future__ import annotations

import numpy as np

from detachwave.mesh.generate import (RING_RADIAL_CAP, _merge, arc_angles, blended_positions,  # noqa: F401
                                      graded_sizes)
from detachwave.mesh.mesh import Mesh


def _grid_quads(n_i: int, n_j: int, offset: int) -> np.ndarray:
    """Counter-clockwise quads of an (n_j + 1, n_i + 1) grid numbered row by row (j rows, i columns)."""
    ids = offset + np.arange((n_i + 1) * (n_j + 1)).reshape(n_j + 1, n_i + 1)
    return np.stack([ids[:-1, :-1], ids[:-1, 1:], ids[1:, 1:], ids[1:, :-1]], axis=-1).reshape(-1, 4)


def disc_quads(rim_radius: float, core_half: float, h: float, h_far: float, growth: float):
    """O-grid quad mesh of the disc r <= rim_radius: nodes (n, 2) (m) and quads (n_q, 4)."""
    n_c = 2 * max(1, int(round(core_half / h)))
    t = np.linspace(-1.0, 1.0, n_c + 1)
    cx, cy = np.meshgrid(core_half * t, core_half * t)
    points, quads = [np.stack([cx.ravel(), cy.ravel()], axis=1)], [_grid_quads(n_c, n_c, 0)]
    h_radial = min(h_far, 0.5 * np.pi * rim_radius / n_c)
    sizes = graded_sizes(rim_radius - core_half, h, h_radial, growth)
    edge = np.stack([np.full(n_c + 1, core_half), core_half * t], axis=1)          # x = s, y in [-s, s]
    theta = 0.25 * np.pi * t
    rim = rim_radius * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    ray = rim - edge
    length = np.linalg.norm(ray, axis=1)
    d = blended_positions(sizes, length) / length[:, None]                         # (n_c + 1, n_r + 1)
    block = edge[:, None, :] + d[:, :, None] * ray[:, None, :]                     # rows j, columns k
    offset = points[0].shape[0]
    for quarter in range(4):
        c, s = np.cos(0.5 * np.pi * quarter), np.sin(0.5 * np.pi * quarter)
        rot = block @ np.array([[c, s], [-s, c]])
        points.append(rot.reshape(-1, 2))
        quads.append(_grid_quads(d.shape[1] - 1, n_c, offset))
        offset += rot.shape[0] * rot.shape[1]
    nodes, inverse = _merge(np.concatenate(points), 1e-9 * rim_radius)
    return nodes, inverse[np.concatenate(quads)]


def extrude(plane: np.ndarray, quads: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hexes between the node layers ``z`` (n_layers, n_plane) over the (x, y) ``plane`` nodes."""
    n_p, n_l = plane.shape[0], z.shape[0]
    nodes = np.concatenate([np.column_stack([plane, z[k]]) for k in range(n_l)])
    layers = np.arange(n_l - 1)[:, None, None] * n_p
    elements = np.concatenate([quads[None] + layers, quads[None] + layers + n_p], axis=2).reshape(-1, 8)
    return nodes, elements


def _named_sets(nodes: np.ndarray, bottom: np.ndarray, top: np.ndarray, side: np.ndarray, tol: float) -> dict:
    by_xy = lambda ids: ids[np.lexsort((nodes[ids, 1], nodes[ids, 0]))]          # noqa: E731
    bottom, top = by_xy(bottom), by_xy(top)
    line = bottom[np.abs(nodes[bottom, 1]) <= tol]
    scratch = bottom[np.abs(nodes[bottom, 0]) <= tol]
    return {"bottom": bottom, "contact": bottom, "top": top, "side": np.sort(side),
            "centre_line": line[np.argsort(nodes[line, 0])], "scratch_line": scratch[np.argsort(nodes[scratch, 1])]}


def hemisphere_cap(radius: float, width: float, height: float, h_contact: float, h_far: float,
               core_width: float | None = None, growth: float = 1.15) -> Mesh:
    """Graded mapped H8 mesh of the lower cap of a sphere (see the module docstring). Lengths in m;
    ``core_width`` is the side of the uniform square core (default 0.9 x the rim radius)."""
    rim = width / 2
    core_half = min(0.5 * (core_width or 0.9 * rim), 0.5 * rim)
    plane, quads = disc_quads(rim, core_half, h_contact, h_far, growth)
    r2 = np.sum(plane ** 2, axis=1)
    z_bottom = radius - np.sqrt(radius ** 2 - r2)
    sizes = graded_sizes(height, h_contact, h_far, growth)
    z = z_bottom[None, :] + blended_positions(sizes, height - z_bottom).T            # (n_layers, n_plane)
    z[-1] = height
    nodes, elements = extrude(plane, quads, z)
    n_p, n_l = plane.shape[0], z.shape[0]
    on_rim = np.flatnonzero(np.sqrt(r2) >= rim * (1 - 1e-9))
    side = (np.arange(n_l)[:, None] * n_p + on_rim[None, :]).ravel()
    sets = _named_sets(nodes, np.arange(n_p), np.arange(n_p) + (n_l - 1) * n_p, side, 1e-9 * rim)
    return Mesh(nodes, elements, sets)


def _sphere_patches(phi: np.ndarray, radius: float, core_half: float):
    """The five patches of the lower hemisphere's cube-sphere and the matching core-boundary points.

    Returns (surface points (n, 3), core points (n, 3), quads (n_q, 4)) before merging, m."""
    R, a, q4 = radius, core_half, 0.25 * np.pi
    pb = phi[np.abs(phi) <= q4 + 1e-12]                                   # bottom patch, both directions
    ps = phi[phi >= q4 - 1e-12]                                          # sides: pi/4 (bottom edge) .. pi/2
    centre = np.array([0.0, 0.0, R])
    ax, ay = np.meshgrid(pb, pb)                                         # rows j (y), columns i (x)
    d = np.stack([np.tan(ax), np.tan(ay), -np.ones_like(ax)], axis=-1)
    surf = [centre + R * d / np.linalg.norm(d, axis=-1, keepdims=True)]
    core = [np.stack([a * ax / q4, a * ay / q4, np.full_like(ax, R - a)], axis=-1)]
    quads = [_grid_quads(pb.size - 1, pb.size - 1, 0)]
    al, ph = np.meshgrid(pb, ps)                                         # rows k (up), columns j (along y)
    d = np.stack([np.ones_like(al), np.tan(al), np.tan(ph - 0.5 * np.pi)], axis=-1)
    side_s = centre + R * d / np.linalg.norm(d, axis=-1, keepdims=True)
    side_s[-1, :, 2] = R                                                 # the equator lies on the flat face
    side_c = np.stack([np.full_like(al, a), a * al / q4, R - a + a * (ph - q4) / (0.5 * np.pi - q4)], axis=-1)
    offset = surf[0].shape[0] * surf[0].shape[1]
    for m in range(4):
        c, s_ = np.cos(0.5 * np.pi * m), np.sin(0.5 * np.pi * m)
        rot = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])
        surf.append(side_s @ rot.T)
        core.append(side_c @ rot.T)
        quads.append(_grid_quads(pb.size - 1, ps.size - 1, offset))
        offset += side_s.shape[0] * side_s.shape[1]
    return (np.concatenate([x.reshape(-1, 3) for x in surf]), np.concatenate([x.reshape(-1, 3) for x in core]),
            np.concatenate(quads))


def hemisphere(radius: float, h_contact: float, h_far: float, fine_zone_width: float, growth: float = 1.15,
               core_ratio: float = 0.5) -> Mesh:
    """Graded H8 O-grid of the full hemisphere (see the module docstring). Lengths in m;
    ``core_ratio`` is the core cube's half-side over R (0.3 to 0.55: its corners stay inside the
    sphere, at 0.95 R from the centre at most)."""
    if not 0.3 <= core_ratio <= 0.55:
        raise ValueError(f"core_ratio = {core_ratio}: 0.3 to 0.55 allowed")
    R = radius
    tol = 1e-9 * R
    phi = arc_angles(R, h_contact, h_far, fine_zone_width, growth)
    surf, inner, quads = _sphere_patches(phi, R, core_ratio * R)
    surf_nodes, inv = _merge(surf, tol)
    first = np.zeros(surf_nodes.shape[0], np.int64)
    first[inv[::-1]] = np.arange(inv.size)[::-1]
    inner = inner[first]
    quads = inv[quads]
    n_s = surf_nodes.shape[0]
    ray = inner - surf_nodes
    length = np.linalg.norm(ray, axis=1)
    edges = np.linalg.norm(surf_nodes[quads] - surf_nodes[np.roll(quads, -1, axis=1)], axis=-1)
    h_loc = np.zeros(n_s)
    count = np.zeros(n_s)
    np.add.at(h_loc, quads, np.repeat(edges.mean(axis=1, keepdims=True), 4, axis=1))
    np.add.at(count, quads, 1.0)
    h_loc /= count
    sizes = graded_sizes(np.median(length), h_contact, min(h_far, RING_RADIAL_CAP * h_contact), growth)
    d = blended_positions(sizes, length) / length[:, None]
    w = np.clip((h_loc - h_contact) / max(h_far - h_contact, 1e-300), 0.0, 1.0)[:, None]
    d = (1.0 - w) * d + w * np.linspace(0.0, 1.0, d.shape[1])[None, :]
    n_l = d.shape[1]
    ring = surf_nodes[None, :, :] + d.T[:, :, None] * ray[None, :, :]                  # (n_l, n_s, 3)
    ring[-1] = inner
    layers = np.arange(n_l - 1)[:, None, None] * n_s
    ring_hex = np.concatenate([quads[None] + layers, quads[None] + layers + n_s], axis=2).reshape(-1, 8)
    q4 = 0.25 * np.pi
    pb, ps = phi[np.abs(phi) <= q4 + 1e-12], phi[phi >= q4 - 1e-12]
    a = core_ratio * R
    cx, cy = np.meshgrid(a * pb / q4, a * pb / q4)
    cz = R - a + a * (ps - q4) / (0.5 * np.pi - q4)
    core_nodes, core_hex = extrude(np.column_stack([cx.ravel(), cy.ravel()]), _grid_quads(pb.size - 1, pb.size - 1, 0),
                                   np.repeat(cz[:, None], cx.size, axis=1))
    points = np.concatenate([ring.reshape(-1, 3), core_nodes])
    elements = np.concatenate([ring_hex, core_hex + ring.shape[0] * n_s])
    nodes, inverse = _merge(points, tol)
    elements = inverse[elements]
    x0, x1, x3, x4 = (nodes[elements[:, k]] for k in (0, 1, 3, 4))
    det = np.einsum("ei,ei->e", x1 - x0, np.cross(x3 - x0, x4 - x0))         # corner 0's triple product
    flip = det < 0                                                         # patches numbered inside out
    elements[flip] = elements[flip][:, [0, 3, 2, 1, 4, 7, 6, 5]]
    bottom = inverse[np.arange(n_s)]
    top = np.flatnonzero(np.abs(nodes[:, 2] - R) <= tol)
    return Mesh(nodes, elements, _named_sets(nodes, bottom, top, np.zeros(0, np.int64), tol))


def block3d(width: float, depth: float, height: float, h: float,
            origin: tuple[float, float, float] | None = None) -> Mesh:
    """Uniform H8 mesh of [x0, x0 + width] x [y0, y0 + depth] x [z0, z0 + height], element size ~h
    (m); the default origin centres it on x = y = 0 with its bottom on z = 0. Sets as for the
    hemisphere plus ``left``/``right`` (x faces), ``front``/``back`` (y faces)."""
    x0, y0, z0 = origin if origin is not None else (-width / 2, -depth / 2, 0.0)
    nx, ny, nz = (max(1, int(round(s / h))) for s in (width, depth, height))
    plane_x, plane_y = np.meshgrid(x0 + np.linspace(0, width, nx + 1), y0 + np.linspace(0, depth, ny + 1))
    plane = np.column_stack([plane_x.ravel(), plane_y.ravel()])
    z = np.repeat(z0 + np.linspace(0, height, nz + 1)[:, None], plane.shape[0], axis=1)
    nodes, elements = extrude(plane, _grid_quads(nx, ny, 0), z)
    n_p = plane.shape[0]
    tol = 1e-9 * max(width, depth, height)
    face = lambda col, value: np.flatnonzero(np.abs(nodes[:, col] - value) <= tol)  # noqa: E731
    lateral = [face(0, x0), face(0, x0 + width), face(1, y0), face(1, y0 + depth)]
    sets = _named_sets(nodes, np.arange(n_p), np.arange(n_p) + nz * n_p, np.unique(np.concatenate(lateral)), tol)
    sets.update(left=lateral[0], right=lateral[1], front=lateral[2], back=lateral[3])
    return Mesh(nodes, elements, sets)

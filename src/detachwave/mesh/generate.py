"""Mesh generators: structured quadrilateral meshes, graded toward the contact (pure NumPy).

``half_disk`` is the paper's body: the full lower half of a disk of radius R, anchored along its
diameter (on top, at ``y = R``), its lowest point at the origin. A single mapped patch of the
half-disk degenerates at the two tangent corners where the diameter meets the arc; it is meshed
instead as a blocked O-grid:

* a rectangular core ``|x| <= a, R - a <= y <= R`` (``a = core_ratio * R``) with its top on the
  diameter, meshed as a tensor grid;
* one ring of quads wrapping the arc, between the arc and the core's left, bottom and right edges.
  The arc nodes are placed by arc length (:func:`arc_angles`): uniform ``h_contact`` over
  ``|x| <= fine_zone_width/2``, growing geometrically (``growth``) to ``h_far`` beyond, with a node
  at 45 degrees on either side, where the ring's lines meet the core's corners. Arc node k at angle
  ``phi_k`` (from the lowest point) is joined by a straight line to the core boundary point at the
  same fraction of its edge (``x = a phi / (pi/4)`` on the bottom edge, linearly in ``phi`` up the
  sides), within ~5 degrees of the arc normal everywhere. Along each line the nodes start at
  ``h_contact`` next to the arc and grow by ``growth`` inward up to ``RING_RADIAL_CAP h_contact``,
  the longer lines absorbing their extra length in their larger elements
  (:func:`blended_positions`); where the arc is coarse the layers blend toward uniform, so the
  elements under the far arc are not flat.

Every corner of every block is a proper corner (the diameter meets the arc at 90 degrees, the ring
lines meet the core's corners at 135 degrees), so nothing degenerates. Quality
(:mod:`detachwave.mesh.quality`; ``tests/core/test_full_half_disk.py``): the minimum scaled
Jacobian is sin 135 deg = 0.707 exactly, at the four elements touching the core's corners (the
O-grid's floor); the maximum aspect ratio is ~h_far / h_contact, in the core, which carries the fine
arc columns (0.64 h_contact wide at ``core_ratio`` 0.55) up to the diameter between rows of up to
~0.7 h_far (rectangles). The defaults (h = 0.1 mm over |x| <= 12 mm, 1 mm far): 11,354 elements,
min scaled Jacobian 0.707, max aspect ratio 10.1, smallest element 0.07 mm.

Why a NumPy O-grid rather than gmsh: deterministic to the bit, no new (binary) dependency, and the
defaults' mesh is built in ~40 ms. What it costs: a structured O-grid cannot coarsen along the arc
inward (no transition elements), so the core keeps the fine columns; that costs elements (2.5 x the
24 x 9 mm cap at the same sizes, still well inside the demo's budget) but hardly time step, since the
2D characteristic length of a thin element is its width.

``half_disk_cap`` is the truncated cap of the prototype (lower cap of the disk for
``|x| <= width/2``, vertical free sides, flat anchored top at ``y = height``).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from detachwave.mesh.mesh import Mesh


def graded_sizes(length: float, h_start: float, h_end: float, growth: float) -> np.ndarray:
    """Element sizes (m) that start at ``h_start``, grow by ``growth`` per element up to ``h_end``,
    and then stay at ``h_end``; scaled so that they sum exactly to ``length``."""
    if length <= 0:
        return np.zeros(0)
    sizes = []
    h, total = h_start, 0.0
    while total + h < length * (1 - 1e-9):
        sizes.append(h)
        total += h
        h = min(h * growth, h_end)
    remainder = length - total
    if remainder > 0.5 * (sizes[-1] if sizes else h_start) or not sizes:
        sizes.append(remainder)
    else:
        sizes[-1] += remainder
    sizes = np.asarray(sizes)
    return sizes * (length / sizes.sum())


def blended_positions(sizes: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Node distances (m, shape (m, n + 1)) along m lines of lengths ``lengths`` that follow the
    reference element ``sizes`` (n,) near 0 and absorb ``length - sum(sizes)`` in the large
    elements (weights sizes^2; proportional when that would thin an element below a quarter)."""
    d = np.concatenate([[0.0], np.cumsum(sizes)])
    delta = np.asarray(lengths, dtype=float)[:, None] - d[-1]
    for p in (2.0, 1.0):
        w = np.concatenate([[0.0], np.cumsum(sizes ** p)]) / np.sum(sizes ** p)
        thick = np.diff(d[None, :] + delta * w[None, :], axis=1)
        if p == 1.0 or np.all(thick >= 0.25 * sizes[None, :]):
            return d[None, :] + delta * w[None, :]


def _merge(points: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Merge coincident points: (unique points, index of each input point among them)."""
    rep = np.arange(points.shape[0])
    pairs = cKDTree(points).query_pairs(tol, output_type="ndarray")       # every pair of a cluster of
    if pairs.size:                                                          # coincident points, i < j
        np.minimum.at(rep, pairs[:, 1], pairs[:, 0])                        # -> each to its cluster's first
    keep, inverse = np.unique(rep, return_inverse=True)
    return points[keep], inverse


def _symmetric_columns(half_width: float, fine_half: float, h_fine: float, h_far: float,
                       growth: float) -> np.ndarray:
    """Node x positions (m), symmetric about 0: uniform ``h_fine`` in |x| <= fine_half, graded outside."""
    fine_half = min(fine_half, half_width)
    n_fine = max(1, int(round(fine_half / h_fine)))
    fine = np.linspace(0.0, fine_half, n_fine + 1)
    outer = graded_sizes(half_width - fine_half, h_fine * growth, h_far, growth)
    right = np.concatenate([fine, fine_half + np.cumsum(outer)]) if outer.size else fine
    right[-1] = half_width
    return np.concatenate([-right[:0:-1], right])


def _structured(xy: np.ndarray, nx: int, ny: int) -> Mesh:
    """Mesh from a (ny+1, nx+1, 2) grid of node positions (row j, column i)."""
    ids = np.arange((nx + 1) * (ny + 1)).reshape(ny + 1, nx + 1)
    elements = np.stack([ids[:-1, :-1], ids[:-1, 1:], ids[1:, 1:], ids[1:, :-1]], axis=-1).reshape(-1, 4)
    bottom = ids[0, :]
    return Mesh(xy.reshape(-1, 2), elements,
                {"bottom": bottom, "contact": bottom, "top": ids[-1, :],
                 "left": ids[:, 0], "right": ids[:, -1]})


def _graded_fit(length: float, h_start: float, h_end: float, growth: float) -> np.ndarray:
    """Sizes (m) h_start * growth^k capped at h_end, as many as best fill ``length``, all scaled by
    one factor to sum to it exactly (so successive ratios stay <= growth, unlike graded_sizes)."""
    if length <= 0:
        return np.zeros(0)
    n_max = int(np.ceil(length / h_start)) + 2
    sizes = np.minimum(h_start * growth ** np.arange(min(n_max, 10_000)), h_end)
    total = np.cumsum(sizes)
    n = int(np.argmin(np.abs(total - length))) + 1
    return sizes[:n] * (length / total[n - 1])


def arc_angles(radius: float, h_contact: float, h_far: float, fine_zone_width: float, growth: float) -> np.ndarray:
    """Angles (rad, from the lowest point, increasing with x) of the nodes on the half-circle of
    radius ``radius`` (m): spaced ``h_contact`` (m of arc length) over ``|x| <= fine_zone_width/2``,
    growing by ``growth`` per element up to ``h_far`` beyond, symmetric, with nodes at 0, +-pi/4
    (the O-grid's block corners) and +-pi/2 (the ends of the diameter). The node nearest 45 degrees
    is moved there by a smooth shift (zero slope at the fine zone's edge, at 45 degrees and at the
    end), which changes the graded sizes by a few per cent and leaves the fine zone's exact."""
    s_max = 0.5 * np.pi * radius
    s_fine = min(max(radius * np.arcsin(min(0.5 * fine_zone_width / radius, 1.0)), h_contact), s_max)
    n_fine = max(1, int(round(s_fine / h_contact)))
    if s_max - n_fine * h_contact < growth * h_contact:                 # no room for a graded element: all fine
        n_fine = max(2, int(round(s_max / h_contact)))
        s_fine = s_max
    else:
        s_fine = n_fine * h_contact
    fine = np.linspace(0.0, s_fine, n_fine + 1)
    outer = _graded_fit(s_max - s_fine, min(h_contact * growth, h_far), h_far, growth)
    s = np.concatenate([fine, s_fine + np.cumsum(outer)])
    s[-1] = s_max
    s_45 = 0.25 * np.pi * radius
    k = min(max(int(np.argmin(np.abs(s - s_45))), 1), s.size - 2)
    lo = s_fine if s_fine < s[k] * (1 - 1e-9) else 0.0
    shift = s_45 - s[k]
    w = np.zeros_like(s)
    up = (s > lo) & (s <= s[k])
    w[up] = np.sin(0.5 * np.pi * (s[up] - lo) / (s[k] - lo)) ** 2
    down = s > s[k]
    w[down] = np.cos(0.5 * np.pi * (s[down] - s[k]) / (s_max - s[k])) ** 2
    s = s + shift * w
    s[k] = s_45
    phi = s / radius
    return np.concatenate([-phi[:0:-1], phi])


def _ring_inner(phi: np.ndarray, radius: float, core_half: float) -> np.ndarray:
    """Points (n, 2) of the core boundary (left edge, bottom edge, right edge of the square
    ``|x| <= core_half``, ``y >= R - core_half``) at the arc angles ``phi`` (linear in the angle on each edge)."""
    a, q = core_half, 0.25 * np.pi
    y0 = radius - a
    t = np.clip((np.abs(phi) - q) / (0.5 * np.pi - q), 0.0, 1.0)       # up the sides
    x = np.where(np.abs(phi) <= q, a * phi / q, np.sign(phi) * a)
    y = np.where(np.abs(phi) <= q, y0, y0 + a * t)
    return np.stack([x, y], axis=1)


RING_RADIAL_CAP = 6.0   # ring elements grow inward to at most this x h_contact: the structured core carries the
#                         fine arc columns (~0.64 h_contact wide) up to the diameter, so larger radial sizes only
#                         stretch the elements next to it (aspect ratio ~ this / 0.64)


def half_disk(radius: float, h_contact: float, h_far: float, fine_zone_width: float, growth: float = 1.15,
              core_ratio: float = 0.55) -> Mesh:
    """Graded Q4 O-grid of the full half-disk (see the module docstring). Lengths in m;
    ``core_ratio`` is the core's half-side over R (0.3 to 0.65: its corners stay well inside the
    disk, at 0.92 R from the centre at most)."""
    if not 0.3 <= core_ratio <= 0.65:
        raise ValueError(f"core_ratio = {core_ratio}: 0.3 to 0.65 allowed")
    R = radius
    phi = arc_angles(R, h_contact, h_far, fine_zone_width, growth)
    n_arc = phi.size
    arc = np.stack([R * np.sin(phi), R - R * np.cos(phi)], axis=1)
    arc[0], arc[-1] = (-R, R), (R, R)
    a = core_ratio * R
    inner = _ring_inner(phi, R, a)
    ray = inner - arc
    length = np.linalg.norm(ray, axis=1)
    sizes = graded_sizes(np.median(length), h_contact, min(h_far, RING_RADIAL_CAP * h_contact), growth)
    d = blended_positions(sizes, length) / length[:, None]                      # (n_arc, n_r + 1)
    seg = np.diff(phi) * R
    h_arc = np.concatenate([[seg[0]], 0.5 * (seg[1:] + seg[:-1]), [seg[-1]]])
    w = np.clip((h_arc - h_contact) / max(h_far - h_contact, 1e-300), 0.0, 1.0)[:, None]
    d = (1.0 - w) * d + w * np.linspace(0.0, 1.0, d.shape[1])[None, :]         # coarse arc: uniform layers
    ring = arc[:, None, :] + d[:, :, None] * ray[:, None, :]                     # [k along the arc, l inward]
    ring[:, -1] = inner
    n_r = d.shape[1] - 1
    q = 0.25 * np.pi
    cx = inner[np.abs(phi) <= q + 1e-12, 0]                                     # core columns (bottom edge)
    cy = inner[phi >= q - 1e-12, 1]                                             # core rows (right edge), up
    CX, CY = np.meshgrid(cx, cy)
    core = np.stack([CX, CY], axis=-1)
    ring_ids = np.arange(n_arc * (n_r + 1)).reshape(n_arc, n_r + 1)
    core_ids = ring_ids.size + np.arange(core.shape[0] * core.shape[1]).reshape(core.shape[:2])
    quads = [np.stack([ring_ids[:-1, :-1], ring_ids[1:, :-1], ring_ids[1:, 1:], ring_ids[:-1, 1:]],
                      axis=-1).reshape(-1, 4),
             np.stack([core_ids[:-1, :-1], core_ids[:-1, 1:], core_ids[1:, 1:], core_ids[1:, :-1]],
                      axis=-1).reshape(-1, 4)]
    points = np.concatenate([ring.reshape(-1, 2), core.reshape(-1, 2)])
    nodes, inverse = _merge(points, 1e-9 * R)
    elements = inverse[np.concatenate(quads)]
    bottom = inverse[ring_ids[:, 0]]
    top = np.flatnonzero(np.abs(nodes[:, 1] - R) <= 1e-9 * R)
    top = top[np.argsort(nodes[top, 0])]
    return Mesh(nodes, elements, {"bottom": bottom, "contact": bottom, "top": top,
                                  "left": bottom[:1], "right": bottom[-1:]})


def half_disk_cap(radius: float, width: float, height: float, h_contact: float, h_far: float,
                  fine_zone_width: float, growth: float = 1.15) -> Mesh:
    """Graded mapped Q4 mesh of the lower cap of a disk (``|x| <= width/2``, vertical free
    sides, flat top at ``y = height``; see the module docstring). Lengths in m."""
    x = _symmetric_columns(width / 2, fine_zone_width / 2, h_contact, h_far, growth)
    rows = graded_sizes(height, h_contact, h_far, growth)
    s = np.concatenate([[0.0], np.cumsum(rows)]) / height       # 0 at the arc, 1 at the top
    y_arc = radius - np.sqrt(radius ** 2 - x ** 2)
    X = np.broadcast_to(x, (s.size, x.size))
    Y = y_arc[None, :] + s[:, None] * (height - y_arc[None, :])
    return _structured(np.stack([X, Y], axis=-1), x.size - 1, s.size - 1)


def block(width: float, height: float, h: float, origin: tuple[float, float] = (0.0, 0.0)) -> Mesh:
    """Uniform Q4 mesh of the rectangle [x0, x0 + width] x [y0, y0 + height] with element size ~h (m)."""
    nx, ny = max(1, int(round(width / h))), max(1, int(round(height / h)))
    x = origin[0] + np.linspace(0.0, width, nx + 1)
    y = origin[1] + np.linspace(0.0, height, ny + 1)
    X, Y = np.meshgrid(x, y)
    return _structured(np.stack([X, Y], axis=-1), nx, ny)

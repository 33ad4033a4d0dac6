"""Mesh generators: structured mapped quadrilateral meshes, graded toward the contact.

``half_disk`` is the lower cap of a disk of radius R: bottom arc ``y = R - sqrt(R^2 - x^2)`` for
``|x| <= width/2``, vertical free sides, flat anchored top at ``y = height``. The lowest point is at
the origin. (Meshing the full half-disk down to the tangent corners of the diameter gives degenerate
mapped elements there; the cap keeps every element well shaped and is the prototype's model.)
"""
from __future__ import annotations

import numpy as np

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


def half_disk(radius: float, width: float, height: float, h_contact: float, h_far: float,
              fine_zone_width: float, growth: float = 1.15) -> Mesh:
    """Graded mapped Q4 mesh of the lower cap of a disk (see the module docstring). Lengths in m."""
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


def from_config(geometry) -> Mesh:
    """The mesh a :class:`~detachwave.config.schema.Geometry` section asks for."""
    g = geometry
    if g.kind == "half_disk":
        return half_disk(g.radius, g.width, g.height, g.element_size_contact, g.element_size_far,
                         g.fine_zone_width, g.grading)
    if g.kind == "block":
        return block(g.width, g.height, g.element_size_contact, origin=(-g.width / 2, 0.0))
    raise ValueError(f"unknown geometry kind {g.kind!r}")

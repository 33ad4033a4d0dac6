"""Quality of hexahedral (H8) meshes: scaled corner Jacobians and aspect ratios.

The scaled Jacobian of a corner is the triple product of its three unit edge vectors (taken in the
right-handed order of the element numbering): 1 for a right angle, <= 0 for an inverted corner.
"""
from __future__ import annotations

import numpy as np

# for each corner: its neighbours along +xi, +eta, +zeta in a right-handed order
CORNER_EDGES = np.array([[1, 3, 4], [2, 0, 5], [3, 1, 6], [0, 2, 7],
                         [7, 5, 0], [4, 6, 1], [5, 7, 2], [6, 4, 3]])
EDGES = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4],
                  [0, 4], [1, 5], [2, 6], [3, 7]])


def corner_jacobians(nodes: np.ndarray, elements: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(corner triple products (ne, 8) in m^3, scaled corner Jacobians (ne, 8))."""
    x = nodes[elements]                                              # (ne, 8, 3)
    e = x[:, CORNER_EDGES] - x[:, :, None, :]                        # (ne, 8, 3 edges, 3)
    det = np.einsum("eci,eci->ec", e[:, :, 0], np.cross(e[:, :, 1], e[:, :, 2]))
    norms = np.prod(np.linalg.norm(e, axis=-1), axis=-1)
    return det, det / np.maximum(norms, 1e-300)


def hex_quality(nodes: np.ndarray, elements: np.ndarray) -> dict[str, float]:
    """Quality report with the keys of the 2D :meth:`Mesh.quality`.

    ``min_jacobian_ratio`` is the minimum scaled corner Jacobian (1 for a cuboid, <= 0 inverted),
    ``min_corner_jacobian`` the minimum corner triple product (m^3), ``max_aspect_ratio`` the
    largest longest-over-shortest edge ratio, element sizes from the edge lengths (m) and
    ``min_volume`` the smallest 8-corner-average volume estimate (m^3).
    """
    det, scaled = corner_jacobians(nodes, elements)
    x = nodes[elements]
    edge = np.linalg.norm(x[:, EDGES[:, 1]] - x[:, EDGES[:, 0]], axis=-1)   # (ne, 12)
    return {
        "min_jacobian_ratio": float(scaled.min()),
        "min_scaled_jacobian": float(scaled.min()),
        "min_corner_jacobian": float(det.min()),
        "max_aspect_ratio": float((edge.max(axis=1) / edge.min(axis=1)).max()),
        "min_element_size": float(edge.min()),
        "max_element_size": float(edge.max()),
        "min_volume": float(det.mean(axis=1).min()),
    }

"""The immutable finite element mesh with named boundary node sets."""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Mapping

import numpy as np

from detachwave.errors import UserInputError
from detachwave.mesh.quality3d import hex_quality


# the 6 faces of an H8 element (node order of :mod:`detachwave.kernels.h8`; outward normals by the
# right-hand rule)
HEX_FACES = np.array([[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]])


def _frozen(a: np.ndarray, dtype) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=dtype).copy()
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class Mesh:
    """A 2D quadrilateral (Q4) or 3D hexahedral (H8) mesh.

    Attributes
    ----------
    nodes : (n_nodes, dim) float64, m
        Reference coordinates. Read-only.
    elements : (n_elements, 4 or 8) int64
        Node indices, counter-clockwise for Q4::

            3 ---- 2
            |      |
            0 ---- 1
    boundaries : mapping str -> (k,) int64
        Named node sets (``top``, ``bottom`` (alias ``contact``), ``left``, ``right``), each sorted
        along the boundary (by x for top/bottom).
    """

    nodes: np.ndarray
    elements: np.ndarray
    boundaries: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "nodes", _frozen(self.nodes, np.float64))
        object.__setattr__(self, "elements", _frozen(self.elements, np.int64))
        object.__setattr__(self, "boundaries", MappingProxyType(
            {k: _frozen(v, np.int64) for k, v in dict(self.boundaries).items()}))

    @property
    def dim(self) -> int:
        return self.nodes.shape[1]

    @property
    def n_nodes(self) -> int:
        return self.nodes.shape[0]

    @property
    def n_elements(self) -> int:
        return self.elements.shape[0]

    def with_boundaries(self, **sets: np.ndarray) -> "Mesh":
        """A copy with more named node sets."""
        return replace(self, boundaries={**self.boundaries, **sets})

    def boundary(self, name: str) -> np.ndarray:
        if name not in self.boundaries:
            raise KeyError(f"no boundary '{name}'; this mesh has {sorted(self.boundaries)}")
        return self.boundaries[name]

    def quality(self) -> dict[str, float]:
        """Element quality: min corner Jacobian ratio (det J at the corners over the element's mean,
        1 for parallelograms, <= 0 inverted), max aspect ratio, min/max element size (m)."""
        if self.dim == 3:
            return hex_quality(self.nodes, self.elements)
        x = self.nodes[self.elements]                       # (ne, 4, 2)
        e_next = np.roll(x, -1, axis=1) - x                  # edge A -> A+1
        e_prev = x - np.roll(x, 1, axis=1)                  # edge A-1 -> A
        corner_det = e_prev[..., 0] * e_next[..., 1] - e_prev[..., 1] * e_next[..., 0]
        area = 0.5 * np.sum(x[..., 0] * np.roll(x[..., 1], -1, axis=1)
                            - np.roll(x[..., 0], -1, axis=1) * x[..., 1], axis=1)
        edge = np.linalg.norm(e_next, axis=2)
        jac_ratio = corner_det.min(axis=1) / np.maximum(corner_det.mean(axis=1), 1e-300)
        return {
            "min_jacobian_ratio": float(jac_ratio.min()),
            "min_corner_jacobian": float(corner_det.min()),
            "max_aspect_ratio": float((edge.max(axis=1) / edge.min(axis=1)).max()),
            "min_element_size": float(edge.min()),
            "max_element_size": float(edge.max()),
            "min_area": float(area.min()),
        }

    def check(self, max_aspect_ratio: float = 50.0) -> dict[str, float]:
        """Refuse inverted or degenerate elements; return the quality report."""
        q = self.quality()
        if q["min_corner_jacobian"] <= 0 or q["min_jacobian_ratio"] <= 0.05:
            raise UserInputError(f"the mesh has inverted or degenerate elements (min corner Jacobian ratio "
                                 f"{q['min_jacobian_ratio']:.3g}); check the geometry and element sizes")
        if q["max_aspect_ratio"] > max_aspect_ratio:
            raise UserInputError(f"the mesh has elements with aspect ratio {q['max_aspect_ratio']:.1f} > "
                                 f"{max_aspect_ratio}; lower element_size_far or raise element_size_contact")
        return q

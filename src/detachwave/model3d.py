"""The discrete 3D model: an H8 mesh + material + the per-element geometry the H8 kernels need (the
stable time step is :class:`~detachwave.model_base.StableStep`'s; the integrator applies the
safety factor).

Hourglass stiffness ``k_e = c mu V (B:B) / 3``: with it a slab of cubes with u independent of z
(plane strain) carries exactly the hourglass energy of the Q4 model (``k = c mu A (B:B)``) per unit
depth, so one coefficient means the same in 2D and 3D.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from detachwave.kernels.h8 import ETA, HG, XI, ZETA
from detachwave.material import NeoHookean
from detachwave.mesh.mesh import HEX_FACES, Mesh
from detachwave.model_base import ElementModel, node_slots

_GAUSS = np.array([-1.0, 1.0]) / np.sqrt(3.0)
FACES = HEX_FACES          # the 6 faces (outward normals by the right-hand rule)


@dataclass(frozen=True)
class Model3D(ElementModel):
    """An H8 model: the :class:`~detachwave.model_base.ElementModel` arrays (B (n_el, 3, 8) uniform
    gradients (1/V) int dN_A/dX_J dV; length 1 / sqrt(2 B:B) (m), h / sqrt(3) for a cube of side h,
    the thickness of a thin brick (see :func:`h8_geometry`); k_hg in N/m; mass in kg) and

    volume : (n_el,) reference volumes (m^3)
    hX : (n_el, 4, 3) hourglass projections sum_A HG[c, A] X[A, J] (m)
    """

    volume: np.ndarray
    hX: np.ndarray

    @property
    def area(self) -> np.ndarray:
        """Alias of :attr:`volume` (the 2D model's per-element measure)."""
        return self.volume


def _shape_gradients(xi: float, eta: float, zeta: float) -> np.ndarray:
    """dN_A/dxi_k (3, 8) of the trilinear hex at a point of the parent cube."""
    return 0.125 * np.stack([XI * (1 + eta * ETA) * (1 + zeta * ZETA),
                             ETA * (1 + xi * XI) * (1 + zeta * ZETA),
                             ZETA * (1 + xi * XI) * (1 + eta * ETA)])


def face_areas(x: np.ndarray) -> np.ndarray:
    """Areas (m^2) of the 6 faces of hexes with corner positions x (ne, 8, 3): (ne, 6)."""
    f = x[:, FACES]                                                    # (ne, 6, 4, 3)
    return 0.5 * np.linalg.norm(np.cross(f[:, :, 2] - f[:, :, 0], f[:, :, 3] - f[:, :, 1]), axis=-1)


def h8_geometry(nodes: np.ndarray, elements: np.ndarray):
    """Uniform gradients B (ne, 3, 8), volumes (ne,), hourglass projections hX (ne, 4, 3) and
    characteristic lengths (ne,). int dN/dX dV = int adj(J) dN/dxi dxi is a polynomial of degree
    <= 3 in each parent coordinate, so the 2x2x2 Gauss rule is exact.

    The characteristic length is ``L = 1 / sqrt(2 B:B)``, i.e. 1 / sqrt(1/a^2 + 1/b^2 + 1/c^2) for an
    a x b x c brick: its uniform dilatation mode u_A = (xi_A a, eta_A b, zeta_A c)/2 has the element's
    highest frequency, ~ 2 c_p / L for K >> mu, so L / c_p bounds the stable step (volume / largest
    face area, = h for a cube, overestimates it by up to sqrt(3) at K/mu = 20: measured unstable).
    """
    x = nodes[elements]                                                # (ne, 8, 3)
    integral = np.zeros((x.shape[0], 3, 8))
    volume = np.zeros(x.shape[0])
    for xi in _GAUSS:
        for eta in _GAUSS:
            for zeta in _GAUSS:
                dN = _shape_gradients(xi, eta, zeta)
                jac = np.einsum("ka,eaj->ekj", dN, x)                  # d x_j / d xi_k
                det = np.linalg.det(jac)
                adj = np.linalg.inv(jac) * det[:, None, None]          # det * jac^-1 (j, k)
                integral += np.einsum("ejk,ka->eja", adj, dN)
                volume += det
    B = integral / volume[:, None, None]
    hX = np.einsum("ca,eaj->ecj", HG, x)
    return B, volume, hX, 1.0 / np.sqrt(2.0 * np.einsum("eja,eja->e", B, B))


def lumped_mass_h8(nodes: np.ndarray, elements: np.ndarray, density: float) -> np.ndarray:
    """Row-sum lumped mass m_A = rho int N_A dV (kg), 2x2x2 Gauss."""
    x = nodes[elements]
    me = np.zeros(elements.shape)
    for xi in _GAUSS:
        for eta in _GAUSS:
            for zeta in _GAUSS:
                N = 0.125 * (1 + xi * XI) * (1 + eta * ETA) * (1 + zeta * ZETA)
                det = np.linalg.det(np.einsum("ka,eaj->ekj", _shape_gradients(xi, eta, zeta), x))
                me += density * det[:, None] * N[None, :]
    return np.bincount(elements.ravel(), weights=me.ravel(), minlength=nodes.shape[0])


def build_model_h8(mesh: Mesh, material: NeoHookean, hourglass_coefficient: float = 0.05) -> Model3D:
    """Precompute everything the H8 kernels need (refuses inverted elements)."""
    B, volume, hX, length = h8_geometry(mesh.nodes, mesh.elements)
    if not np.all(volume > 0):
        raise ValueError(f"{int(np.sum(volume <= 0))} hexahedra have non-positive volume (inverted)")
    k_hg = hourglass_coefficient * material.shear_modulus * volume * np.einsum("eja,eja->e", B, B) / 3.0
    mass = lumped_mass_h8(mesh.nodes, mesh.elements, material.density)
    ptr, slot = node_slots(mesh.elements, mesh.n_nodes)
    return Model3D(mesh=mesh, material=material, B=B, k_hg=k_hg, length=length, mass=mass, node_ptr=ptr,
                   node_slot=slot, hourglass_coefficient=hourglass_coefficient, volume=volume, hX=hX)

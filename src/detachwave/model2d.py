"""The discrete Q4 model (2D, plane strain): mesh + material + the per-element geometry the Q4
kernels need (SI units, per unit depth)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from detachwave.material import NeoHookean
from detachwave.mesh.mesh import Mesh
from detachwave.model_base import ElementModel, node_slots

_H = np.array([1.0, -1.0, 1.0, -1.0])                 # Q4 hourglass vector
_DN_DXI = 0.25 * np.array([[-1.0, 1.0, 1.0, -1.0],     # dN_A/dxi at the centroid
                           [-1.0, -1.0, 1.0, 1.0]])    # dN_A/deta


@dataclass(frozen=True)
class Model(ElementModel):
    """A Q4 model: the :class:`~detachwave.model_base.ElementModel` arrays (B (n_el, 2, 4) centroid
    gradients; length = area / longest diagonal (m); k_hg in N/m^2 per unit depth; mass in kg/m) and

    area : (n_el,) reference areas (m^2)
    gamma : (n_el, 4) hourglass base vectors (1)
    """

    area: np.ndarray
    gamma: np.ndarray


def q4_geometry(nodes: np.ndarray, elements: np.ndarray):
    """Centroid gradients B (ne,2,4), areas (ne,), hourglass vectors gamma (ne,4) and characteristic
    lengths (ne,) of Q4 elements in the reference configuration."""
    x = nodes[elements]                                    # (ne, 4, 2)
    jac = np.einsum("ka,eaj->ekj", _DN_DXI, x)             # d x_j / d xi_k
    det = jac[:, 0, 0] * jac[:, 1, 1] - jac[:, 0, 1] * jac[:, 1, 0]
    inv = np.empty_like(jac)
    inv[:, 0, 0], inv[:, 1, 1] = jac[:, 1, 1] / det, jac[:, 0, 0] / det
    inv[:, 0, 1], inv[:, 1, 0] = -jac[:, 0, 1] / det, -jac[:, 1, 0] / det
    B = np.einsum("ejk,ka->eja", inv, _DN_DXI)             # dN_A/dX_j
    area = 4.0 * det                                       # exact for bilinear quads
    hx = np.einsum("a,eaj->ej", _H, x)
    gamma = _H[None, :] - np.einsum("ej,eja->ea", hx, B)
    diag = np.maximum(np.linalg.norm(x[:, 2] - x[:, 0], axis=1), np.linalg.norm(x[:, 3] - x[:, 1], axis=1))
    return B, area, gamma, area / diag


def lumped_mass_q4(nodes: np.ndarray, elements: np.ndarray, density: float) -> np.ndarray:
    """Row-sum lumped mass m_A = rho int N_A dA (kg/m), 2x2 Gauss (exact for bilinear quads)."""
    g = 1.0 / np.sqrt(3.0)
    x = nodes[elements]
    m = np.zeros(nodes.shape[0])
    xi_a = np.array([-1.0, 1.0, 1.0, -1.0])
    eta_a = np.array([-1.0, -1.0, 1.0, 1.0])
    for xi, eta in ((-g, -g), (g, -g), (g, g), (-g, g)):
        N = 0.25 * (1 + xi * xi_a) * (1 + eta * eta_a)
        dxi = 0.25 * np.stack([xi_a * (1 + eta * eta_a), eta_a * (1 + xi * xi_a)])
        jac = np.einsum("ka,eaj->ekj", dxi, x)
        det = jac[:, 0, 0] * jac[:, 1, 1] - jac[:, 0, 1] * jac[:, 1, 0]
        np.add.at(m, elements, density * det[:, None] * N[None, :])
    return m


def build_model_q4(mesh: Mesh, material: NeoHookean, hourglass_coefficient: float = 0.05) -> Model:
    """Precompute everything the Q4 kernels need. Hourglass stiffness k_e = c mu A0 (B:B)."""
    B, area, gamma, length = q4_geometry(mesh.nodes, mesh.elements)
    k_hg = hourglass_coefficient * material.shear_modulus * area * np.einsum("eja,eja->e", B, B)
    mass = lumped_mass_q4(mesh.nodes, mesh.elements, material.density)
    ptr, slot = node_slots(mesh.elements, mesh.n_nodes)
    return Model(mesh=mesh, material=material, B=B, k_hg=k_hg, length=length, mass=mass, node_ptr=ptr,
                 node_slot=slot, hourglass_coefficient=hourglass_coefficient, area=area, gamma=gamma)

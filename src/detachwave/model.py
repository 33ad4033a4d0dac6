"""The discrete model: mesh + material + per-element geometry the kernels need, and the model's
own stable time step (the integrator applies the safety factor)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from detachwave.material import NeoHookean
from detachwave.mesh.mesh import Mesh

_H = np.array([1.0, -1.0, 1.0, -1.0])                 # Q4 hourglass vector
_DN_DXI = 0.25 * np.array([[-1.0, 1.0, 1.0, -1.0],     # dN_A/dxi at the centroid
                           [-1.0, -1.0, 1.0, 1.0]])    # dN_A/deta


class StableStep:
    """The model's own stable step, shared by the Q4 and H8 models (needs ``material`` and the
    per-element characteristic ``length`` (m))."""

    @property
    def dilatational_speed(self) -> float:
        return self.material.wave_speeds().longitudinal

    def stable_time_step(self, bulk_viscosity_linear: float = 0.0, stiffness_damping: float = 0.0) -> float:
        """min_e (L_e / c_d) (sqrt(1 + xi^2) - xi) (s), before any safety factor, with the damping
        ratio at the element's highest frequency xi = b1 + beta c_d / L_e."""
        cd = self.dilatational_speed
        xi = bulk_viscosity_linear + stiffness_damping * cd / self.length
        return float(np.min(self.length / cd * (np.sqrt(1 + xi * xi) - xi)))

    def critical_element(self) -> int:
        return int(np.argmin(self.length))


@dataclass(frozen=True)
class Model(StableStep):
    """Arrays of a Q4 model (SI units; per unit depth in 2D).

    Attributes
    ----------
    mesh : Mesh
    material : NeoHookean
    B : (n_el, 2, 4) centroid gradients dN_A/dX_J (1/m)
    area : (n_el,) reference areas (m^2)
    gamma : (n_el, 4) hourglass base vectors (1)
    k_hg : (n_el,) hourglass stiffness (N/m^2 per unit depth)
    length : (n_el,) characteristic length, area / longest diagonal (m)
    mass : (n_nodes,) lumped (row-sum) nodal mass (kg/m)
    node_ptr, node_slot : CSR lists of each node's element slots (e * 4 + a)
    """

    mesh: Mesh
    material: NeoHookean
    B: np.ndarray
    area: np.ndarray
    gamma: np.ndarray
    k_hg: np.ndarray
    length: np.ndarray
    mass: np.ndarray
    node_ptr: np.ndarray
    node_slot: np.ndarray
    hourglass_coefficient: float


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


def node_slots(elements: np.ndarray, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """CSR (node_ptr, node_slot): slots e * n_per + a of every element node, grouped by node in a
    fixed (element) order."""
    flat = elements.ravel()
    order = np.argsort(flat, kind="stable")
    counts = np.bincount(flat, minlength=n_nodes)
    ptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return ptr, order.astype(np.int64)


def build_model(mesh: Mesh, material: NeoHookean, hourglass_coefficient: float = 0.05) -> Model:
    """Precompute everything the Q4 kernels need. Hourglass stiffness k_e = c mu A0 (B:B)."""
    if mesh.elements.shape[1] == 8:
        from detachwave.model3d import build_model_h8
        return build_model_h8(mesh, material, hourglass_coefficient)
    B, area, gamma, length = q4_geometry(mesh.nodes, mesh.elements)
    k_hg = hourglass_coefficient * material.shear_modulus * area * np.einsum("eja,eja->e", B, B)
    mass = lumped_mass_q4(mesh.nodes, mesh.elements, material.density)
    ptr, slot = node_slots(mesh.elements, mesh.n_nodes)
    return Model(mesh, material, B, area, gamma, k_hg, length, mass, ptr, slot, hourglass_coefficient)

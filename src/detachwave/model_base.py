"""What the Q4 (:mod:`detachwave.model2d`) and H8 (:mod:`detachwave.model3d`) models share: the
model's own stable time step and the node -> element-slot lists of the assembly. Both element
families import this module; :func:`detachwave.model.build_model` chooses between them."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from detachwave.material import NeoHookean
from detachwave.mesh.mesh import Mesh


class StableStep:
    """The model's own stable step (needs ``mesh``, ``material`` and the per-element
    characteristic ``length`` (m))."""

    @property
    def dim(self) -> int:
        """2 (Q4) or 3 (H8): the mesh's dimension."""
        return self.mesh.dim

    @property
    def dilatational_speed(self) -> float:
        """c_p of the material (m/s), computed once with the material (:class:`~detachwave.material.NeoHookean`)."""
        return self.material.wave_speeds().longitudinal

    def stable_time_step(self, bulk_viscosity_linear: float = 0.0, stiffness_damping_time: float = 0.0) -> float:
        """min_e (L_e / c_d) (sqrt(1 + xi^2) - xi) (s), before any safety factor, with the damping
        ratio at the element's highest frequency xi = b1 + t_d c_d / L_e (``stiffness_damping_time``
        t_d in s: the Kelvin-Voigt stiffness-proportional damping)."""
        cd = self.dilatational_speed
        xi = bulk_viscosity_linear + stiffness_damping_time * cd / self.length
        return float(np.min(self.length / cd * (np.sqrt(1 + xi * xi) - xi)))


@dataclass(frozen=True)
class ElementModel(StableStep):
    """The arrays both element families carry (SI units; 2D quantities per unit depth).

    Attributes
    ----------
    mesh : Mesh
    material : NeoHookean (its wave speeds computed once, with it)
    B : (n_el, dim, n_per) gradients dN_A/dX_J (1/m)
    k_hg : (n_el,) hourglass stiffness (N/m^2 per unit depth in 2D, N/m in 3D)
    length : (n_el,) characteristic length (m) of the stable step
    mass : (n_nodes,) lumped (row-sum) nodal mass (kg/m in 2D, kg in 3D)
    node_ptr, node_slot : CSR lists of each node's element slots (e * n_per + a)
    hourglass_coefficient : the c of k_hg (1)
    """

    mesh: Mesh
    material: NeoHookean
    B: np.ndarray
    k_hg: np.ndarray
    length: np.ndarray
    mass: np.ndarray
    node_ptr: np.ndarray
    node_slot: np.ndarray
    hourglass_coefficient: float


def node_slots(elements: np.ndarray, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """CSR (node_ptr, node_slot): slots e * n_per + a of every element node, grouped by node in a
    fixed (element) order."""
    flat = elements.ravel()
    order = np.argsort(flat, kind="stable")
    counts = np.bincount(flat, minlength=n_nodes)
    ptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return ptr, order.astype(np.int64)

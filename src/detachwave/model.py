"""The discrete model of a mesh: :func:`build_model` picks the element family by the mesh's
dimension, Q4 (:mod:`detachwave.model2d`) or H8 (:mod:`detachwave.model3d`); both share
:mod:`detachwave.model_base` (the stable time step, the assembly's slot lists). The integrator
reads ``B``, ``area`` (H8: ``volume``), ``gamma`` (H8: ``hX``), ``k_hg``, ``length``, ``mass``,
``node_ptr``, ``node_slot``, ``material``, ``mesh`` and ``dilatational_speed``."""
from __future__ import annotations

from detachwave.material import NeoHookean
from detachwave.mesh.mesh import Mesh
from detachwave.model2d import Model, build_model_q4, lumped_mass_q4, q4_geometry
from detachwave.model3d import Model3D, build_model_h8
from detachwave.model_base import StableStep, node_slots

__all__ = ["Model", "Model3D", "StableStep", "build_model", "build_model_h8", "build_model_q4", "lumped_mass_q4",
           "node_slots", "q4_geometry"]

BUILDERS = {2: build_model_q4, 3: build_model_h8}


def build_model(mesh: Mesh, material: NeoHookean, hourglass_coefficient: float = 0.05) -> Model | Model3D:
    """Precompute everything the kernels need: the Q4 model of a 2D mesh, the H8 model of a 3D
    one (hourglass stiffness ``k_e = c mu A (B:B)`` in 2D, ``c mu V (B:B) / 3`` in 3D)."""
    return BUILDERS[mesh.dim](mesh, material, hourglass_coefficient)

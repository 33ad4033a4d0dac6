"""Helpers of the 3D tests (imported by name, ``from threed_helpers import ...``: this folder is on
sys.path as it is for its test modules; fixtures live in conftest.py): small H8 models, a
distorted block and rotations."""
from __future__ import annotations

import numpy as np

from detachwave.mesh.generate3d import block3d
from detachwave.mesh.mesh import Mesh
from detachwave.model3d import build_model_h8


def distorted_block(nx=3, ny=3, nz=3, h=1e-3, amount=0.2, seed=0) -> Mesh:
    """A block of nx x ny x nz hexes with its interior nodes moved randomly by amount * h."""
    mesh = block3d(nx * h, ny * h, nz * h, h)
    X = mesh.nodes.copy()
    lo, hi = X.min(axis=0), X.max(axis=0)
    interior = np.all((X > lo + 1e-12) & (X < hi - 1e-12), axis=1)
    rng = np.random.default_rng(seed)
    X[interior] += amount * h * rng.uniform(-1, 1, (int(interior.sum()), 3))
    return Mesh(X, mesh.elements, dict(mesh.boundaries))


def model_of(mesh, material, hourglass=0.05):
    return build_model_h8(mesh, material, hourglass)


def rotation(axis, angle) -> np.ndarray:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    Kx = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * Kx + (1 - np.cos(angle)) * Kx @ Kx

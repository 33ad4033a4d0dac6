"""Shared fixtures of the core verification ladder."""
from __future__ import annotations

import numpy as np
import pytest

from detachwave.material.neo_hookean import NeoHookean
from detachwave.mesh.generate import block
from detachwave.mesh.mesh import Mesh


def distorted_block(width=0.010, height=0.006, h=0.001, amount=0.25, seed=0) -> Mesh:
    """A block whose nodes are moved randomly by up to ``amount`` h: interior nodes in both
    directions, edge nodes along their edge (corners stay), so the outline is still the rectangle."""
    base = block(width, height, h)
    rng = np.random.default_rng(seed)
    x = base.nodes.copy()
    d = amount * h * rng.uniform(-1, 1, x.shape)
    on_x = np.isclose(x[:, 0], 0) | np.isclose(x[:, 0], width)
    on_y = np.isclose(x[:, 1], 0) | np.isclose(x[:, 1], height)
    d[on_x, 0] = 0.0
    d[on_y, 1] = 0.0
    return Mesh(x + d, base.elements, dict(base.boundaries))


@pytest.fixture(scope="session")
def rubber() -> NeoHookean:
    """Elite Double 16: E = 1.1 MPa, rho = 1150 kg/m^3, K/mu = 20."""
    return NeoHookean.from_inputs(1.1e6, 1150.0, bulk_to_shear_ratio=20.0)


@pytest.fixture(scope="session")
def distorted_mesh() -> Mesh:
    return distorted_block()


@pytest.fixture(scope="session")
def make_distorted_block():
    """The :func:`distorted_block` factory (test modules cannot import conftest by name: other
    test folders have their own conftest.py)."""
    return distorted_block

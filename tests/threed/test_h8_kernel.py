"""Element rung of the ladder in 3D: twin, bit-identical assemblies, patch test, rigid motion,
hourglass modes."""
from __future__ import annotations

import numpy as np
import pytest

from detachwave.kernels import h8
from detachwave.kernels.q4 import gather
from detachwave.mesh.generate3d import block3d

from conftest import distorted_block, model_of, rotation


def _forces(model, u, v=None, beta=0.0, b=(0.06, 1.2), serial=True):
    mesh, mat = model.mesh, model.material
    ne = mesh.n_elements
    v = np.zeros_like(u) if v is None else v
    J, es, eh, ev = np.ones(ne), np.zeros(ne), np.zeros(ne), np.zeros(ne)
    args = (u, v, mesh.elements, model.B, model.volume, model.hX, model.k_hg, model.length,
            mat.shear_modulus, mat.bulk_modulus, mat.density, model.dilatational_speed, b[0], b[1], beta, 1e-7, True)
    f = np.zeros_like(u)
    if serial:
        h8.element_forces_scatter(*args, f, J, es, eh, ev)
    else:
        fe = np.zeros((ne, 8, 3))
        h8.element_forces(*args, fe, J, es, eh, ev)
        gather(fe, model.node_ptr, model.node_slot, f)
    return f, dict(J=J, strain=es, hourglass=eh, viscous=ev)


@pytest.fixture(scope="module")
def distorted(material):
    return model_of(distorted_block(3, 3, 3, amount=0.25), material)


def test_kernel_matches_numpy_twin(distorted):
    m = distorted
    rng = np.random.default_rng(1)
    u = 1e-4 * rng.standard_normal((m.mesh.n_nodes, 3))
    v = 0.2 * rng.standard_normal((m.mesh.n_nodes, 3))
    f, _ = _forces(m, u, v, beta=2e-6)
    ref = h8.internal_forces_reference(u, v, m.mesh.elements, m.B, m.volume, m.hX, m.k_hg, m.length,
                                       m.material, m.dilatational_speed, 0.06, 1.2, beta=2e-6)
    assert np.abs(f - ref).max() <= 1e-12 * np.abs(ref).max()


def test_serial_and_parallel_assembly_are_bit_identical(distorted):
    rng = np.random.default_rng(2)
    u = 1e-4 * rng.standard_normal((distorted.mesh.n_nodes, 3))
    v = 0.1 * rng.standard_normal(u.shape)
    f1, r1 = _forces(distorted, u, v, serial=True)
    f2, r2 = _forces(distorted, u, v, serial=False)
    assert np.array_equal(f1, f2)
    assert all(np.array_equal(r1[k], r2[k]) for k in r1)


def test_patch_uniform_deformation(distorted):
    """A uniform F on a distorted mesh: every element sees exactly that F, interior forces vanish."""
    X = distorted.mesh.nodes
    F = np.array([[1.05, 0.02, -0.01], [0.03, 0.97, 0.04], [-0.02, 0.01, 1.02]])
    u = X @ (F - np.eye(3)).T
    f, r = _forces(distorted, u)
    assert np.allclose(r["J"], np.linalg.det(F), rtol=0, atol=1e-13)
    lo, hi = X.min(axis=0), X.max(axis=0)
    interior = np.all((X > lo + 1e-9) & (X < hi - 1e-9), axis=1)
    scale = np.abs(f).max()
    assert np.abs(f[interior]).max() <= 1e-11 * scale
    assert np.abs(r["hourglass"]).max() <= 1e-20
    psi = distorted.material.strain_energy(F)
    assert np.isclose(r["strain"].sum(), psi * distorted.volume.sum(), rtol=1e-12)


def test_rigid_rotation_gives_no_force(distorted):
    X = distorted.mesh.nodes
    R = rotation([1.0, 2.0, 0.5], 0.7)
    u = X @ R.T - X + np.array([1e-3, -2e-3, 5e-4])
    f, r = _forces(distorted, u)
    mu = distorted.material.shear_modulus
    assert np.abs(f).max() <= 1e-9 * mu * distorted.volume.mean() ** (2 / 3)
    assert np.abs(r["hourglass"]).max() <= 1e-9 * mu * distorted.volume.sum()


@pytest.mark.parametrize("mode", range(4))
def test_hourglass_modes_are_resisted(material, mode):
    """Each of the 4 hex hourglass modes is a zero-energy mode of the one-point element (no stress)
    and the FB stiffness resists it with a force along the mode."""
    mesh = block3d(1e-3, 1e-3, 1e-3, 1e-3)
    m = model_of(mesh, material)
    u = np.zeros((8, 3))
    u[mesh.elements[0], 0] = 1e-6 * h8.HG[mode]
    f, r = _forces(m, u, b=(0.0, 0.0))
    assert abs(r["strain"][0]) < 1e-12 * r["hourglass"][0]
    assert r["hourglass"][0] > 0
    assert np.dot(f[:, 0], u[:, 0]) > 0                          # restoring
    f0, r0 = _forces(model_of(mesh, material, hourglass=0.0), u, b=(0.0, 0.0))
    assert np.abs(f0).max() < 1e-12 * np.abs(f).max()

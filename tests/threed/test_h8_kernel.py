"""Element rung of the ladder in 3D: twin, bit-identical assemblies, patch test, rigid motion,
hourglass modes, the branch-free block path against the exact one, the booked viscous work."""
from __future__ import annotations

import numba
import numpy as np
import pytest

from detachwave.kernels import blocks, elements, h8
from detachwave.mesh.generate3d import block3d

from threed_helpers import distorted_block, model_of, rotation

B1, B2 = 0.06, 1.2


def compiled(model, u, v=None, beta=0.0, b=(B1, B2), serial=True, vis=None, dt=1e-7):
    """(f_int, per-element results, booked viscous power (W), viscous state (n_el, 21)) from the
    compiled kernels, starting from the viscous state ``vis`` (n_el, 21) (zeros by default)."""
    mesh, mat = model.mesh, model.material
    ne = mesh.n_elements
    v = np.zeros_like(u) if v is None else v
    J, es, eh, ev = np.ones(ne), np.zeros(ne), np.zeros(ne), np.zeros(ne)
    conn, geo = h8.pack(mesh.elements, model.B, model.hX, model.volume, model.k_hg, model.length)
    state = elements.vis_state(ne, 3) if vis is None else elements.vis_from_rows(vis)
    args = (u, v, conn, geo, mat.shear_modulus, mat.bulk_modulus, mat.density, model.dilatational_speed,
            b[0], b[1], beta, dt, True)
    f = np.zeros_like(u)
    if serial:
        work, inverted = elements.element_forces_scatter(*args, f, state, J, es, eh, ev, *elements.no_prony(), dt)
    else:
        fe = np.zeros((ne, 24))
        work, inverted = elements.element_forces(*args, fe, state, J, es, eh, ev, *elements.no_prony(), dt)
        elements.gather(fe, model.node_ptr, model.node_slot, f)
    assert inverted == int(np.sum(~(J > 0)))
    return f, dict(J=J, strain=es, hourglass=eh, viscous=ev / dt), work, elements.vis_rows(state, ne, 3)


def _forces(model, u, v=None, beta=0.0, b=(B1, B2), serial=True):
    f, r, _, _ = compiled(model, u, v, beta, b, serial)
    return f, r


def twin(model, u, v, beta=0.0, b=(B1, B2)):
    m = model
    return h8.internal_forces_reference(u, v, m.mesh.elements, m.B, m.volume, m.hX, m.k_hg, m.length,
                                        m.material, m.dilatational_speed, b[0], b[1], stiffness_damping_time=beta)


@pytest.fixture(scope="module")
def distorted(material):
    return model_of(distorted_block(3, 3, 3, amount=0.25), material)


@pytest.fixture(scope="module")
def two_blocks(material):
    """More than one block of elements (NB = 128), distorted (hX != 0)."""
    return model_of(distorted_block(8, 6, 5, amount=0.25, seed=2), material)


def test_kernel_matches_numpy_twin(distorted):
    m = distorted
    rng = np.random.default_rng(1)
    u = 1e-4 * rng.standard_normal((m.mesh.n_nodes, 3))
    v = 0.2 * rng.standard_normal((m.mesh.n_nodes, 3))
    f, _ = _forces(m, u, v, beta=2e-6)
    ref = twin(m, u, v, beta=2e-6)
    assert np.abs(f - ref).max() <= 1e-12 * np.abs(ref).max()
    # the viscous terms matter here (so the comparison tests them): switching them off moves f
    for b, beta in (((0.0, 0.0), 2e-6), ((B1, B2), 0.0)):
        assert np.abs(twin(m, u, v, beta, b) - ref).max() > 3e-4 * np.abs(ref).max()


@pytest.mark.parametrize("threads", [1, 2])
def test_serial_and_parallel_assembly_are_bit_identical(two_blocks, threads):
    rng = np.random.default_rng(2)
    u = 1e-4 * rng.standard_normal((two_blocks.mesh.n_nodes, 3))
    v = 0.1 * rng.standard_normal(u.shape)
    prev = 1e-3 * rng.standard_normal((two_blocks.mesh.n_elements, h8.N_VIS))
    assert two_blocks.mesh.n_elements > 1.5 * blocks.NB
    before = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        f1, r1, w1, s1 = compiled(two_blocks, u, v, beta=2e-6, serial=True, vis=prev)
        f2, r2, w2, s2 = compiled(two_blocks, u, v, beta=2e-6, serial=False, vis=prev)
    finally:
        numba.set_num_threads(before)
    assert np.array_equal(f1, f2)
    assert all(np.array_equal(r1[k], r2[k]) for k in r1)
    assert w1 == w2 and np.array_equal(s1, s2)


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


def test_hourglass_sums_match_the_base_vectors():
    """The butterflies of the kernel are HG . x and HG^T . Q."""
    rng = np.random.default_rng(7)
    x, Q = rng.standard_normal(8), rng.standard_normal(4)
    np.testing.assert_allclose(h8._hg_modes.py_func(*x), h8.HG @ x, rtol=0, atol=1e-14)
    np.testing.assert_allclose(h8._hg_nodes.py_func(*Q), h8.HG.T @ Q, rtol=0, atol=1e-14)


def test_elements_outside_the_cube_root_range_and_inverted_ones_follow_the_twin(distorted):
    """One block holds ordinary elements, strongly compressed ones (|J - 1| >= 0.25: the exact
    cube root path) and an inverted one (J <= 0: zero forces); all match the NumPy twin."""
    m = distorted
    X, conn = m.mesh.nodes, m.mesh.elements
    rng = np.random.default_rng(11)
    u = 2e-5 * rng.standard_normal(X.shape)
    v = 0.2 * rng.standard_normal(X.shape)
    squeeze, invert = conn[4], conn[22]
    centre = X[squeeze].mean(axis=0)
    u[squeeze] = (X[squeeze] - centre) * (0.7 - 1.0)              # J ~ 0.34 (and its neighbours stretched)
    u[invert[0]] = 2.5 * (X[invert[6]] - X[invert[0]])            # node 0 pushed past node 6: J < 0
    f, r, work, vis = compiled(m, u, v, beta=2e-6)
    J = r["J"]
    assert conn.shape[0] < blocks.NB                                   # all in one block
    assert np.any((J > 0) & (np.abs(J - 1) >= blocks.CBRT_RANGE)) and np.any(J <= 0)
    assert np.sum(np.abs(J - 1) < blocks.CBRT_RANGE) > 10              # and ordinary ones
    # the twin without the inverted element (whose forces the kernel sets to zero)
    ok = J > 0
    sub = m.mesh.elements[ok]
    ref = h8.internal_forces_reference(u, v, sub, m.B[ok], m.volume[ok], m.hX[ok], m.k_hg[ok], m.length[ok],
                                       m.material, m.dilatational_speed, B1, B2, stiffness_damping_time=2e-6)
    Jref = np.linalg.det(np.eye(3) + np.einsum("eai,eja->eij", u[conn], m.B))
    assert np.allclose(J, Jref, rtol=1e-12, atol=1e-14)
    assert np.abs(f - ref).max() <= 1e-12 * np.abs(ref).max()
    psi = np.array([m.material.strain_energy(np.eye(3) + u[c].T @ Be.T) for c, Be in zip(conn[ok], m.B[ok])])
    assert np.allclose(r["strain"][ok], psi * m.volume[ok], rtol=1e-10, atol=1e-12 * psi.max())
    assert np.all(vis[~ok] == 0.0) and np.all(r["strain"][~ok] == 0.0) and np.all(r["viscous"][~ok] == 0.0)
    f2, *_ = compiled(m, u, v, beta=2e-6, serial=False)
    assert np.array_equal(f, f2)


def _viscous_nodal_forces(model, vis):
    """f_v,Ai = V_iJ B_JA + d_ci gamma_cA assembled from the kernels' viscous state (n_el, 21)."""
    V, d = vis[:, :9].reshape(-1, 3, 3), vis[:, 9:].reshape(-1, 4, 3)
    gamma = h8.HG[None] - np.einsum("ecj,eja->eca", model.hX, model.B)
    fe = np.einsum("eij,eja->eai", V, model.B) + np.einsum("eci,eca->eai", d, gamma)
    f = np.zeros((model.mesh.n_nodes, 3))
    np.add.at(f, model.mesh.elements, fe)
    return f


@pytest.mark.parametrize("serial", [True, False])
def test_booked_viscous_work_is_that_of_the_viscous_nodal_forces(two_blocks, serial):
    """The element pass books (f_v,prev + f_v,now) . v with f_v,A = V B_A + d gamma_A held as
    (V, d) per element: (V, d) give the twin's viscous nodal forces; from rest (no previous stress)
    the booked power is f_v . v = the viscous power; repeated with the same state it is twice that;
    with the viscosity off it is zero."""
    m = two_blocks
    rng = np.random.default_rng(5)
    u = 1e-4 * rng.standard_normal((m.mesh.n_nodes, 3))
    v = 0.2 * rng.standard_normal(u.shape)
    beta = 2e-6
    f, r, work, vis = compiled(m, u, v, beta=beta, serial=serial)
    f_v = twin(m, u, v, beta) - twin(m, u, np.zeros_like(v), beta)         # the elastic part cancels
    assert np.abs(_viscous_nodal_forces(m, vis) - f_v).max() <= 1e-11 * np.abs(f_v).max()
    assert np.all(r["viscous"] >= 0.0)
    np.testing.assert_allclose(work, np.sum(f_v * v), rtol=1e-11)
    np.testing.assert_allclose(work, r["viscous"].sum(), rtol=1e-11)
    *_, work2, vis2 = compiled(m, u, v, beta=beta, serial=serial, vis=vis)
    np.testing.assert_allclose(work2, 2.0 * work, rtol=1e-12)
    np.testing.assert_array_equal(vis2, vis)
    # damping alone (no bulk viscosity) and bulk viscosity alone both enter the state
    for b, bt in (((0.0, 0.0), beta), ((B1, B2), 0.0)):
        *_, w1, s1 = compiled(m, u, v, beta=bt, b=b, serial=serial)
        assert 0.0 < w1 < work and np.any(s1 != 0.0)
    *_, work0, vis0 = compiled(m, u, v, beta=0.0, b=(0.0, 0.0), serial=serial)
    assert work0 == 0.0 and np.all(vis0 == 0.0)

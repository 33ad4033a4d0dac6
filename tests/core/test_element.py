"""Rung 2: the compiled Q4 kernels against the NumPy twin, patch test, rigid motion, hourglass."""
from __future__ import annotations

import numba
import numpy as np
import pytest

from detachwave.kernels import blocks, elements, q4
from detachwave.kernels import reference as ref
from detachwave.mesh.generate import block
from detachwave.model import build_model, lumped_mass_q4

B1, B2 = 0.06, 1.2
BETA = 2e-7          # s, stiffness-proportional damping time (lead's new option)


def compiled(model, u, v, b1=B1, b2=B2, beta=BETA, parallel=True, dt=1.0):
    """(f_int, J, strain energy, hourglass energy, viscous power) from the compiled kernels."""
    return compiled_with_viscous(model, u, v, b1, b2, beta, parallel, dt)[:5]


def compiled_with_viscous(model, u, v, b1=B1, b2=B2, beta=BETA, parallel=True, dt=1.0, vis=None):
    """As :func:`compiled`, plus the booked viscous work sum (W/m) and the updated viscous state
    (n_el, 6), starting from ``vis`` (the previous step's; zeros by default)."""
    m, mat = model, model.material
    ne, nn = m.mesh.n_elements, m.mesh.n_nodes
    f = np.zeros((nn, 2))
    fe, J = np.zeros((ne, 8)), np.zeros(ne)
    state = elements.vis_state(ne, 2) if vis is None else elements.vis_from_rows(vis)
    es, eh, vd = np.zeros(ne), np.zeros(ne), np.zeros(ne)
    conn, geo = q4.pack(m.mesh.elements, m.B, m.gamma, m.area, m.k_hg, m.length)
    args = (u, v, conn, geo, mat.shear_modulus, mat.bulk_modulus, mat.density, mat.wave_speeds().longitudinal,
            b1, b2, beta, dt, True)
    if parallel:
        work, _ = elements.element_forces(*args, fe, state, J, es, eh, vd, *elements.no_prony(), dt)
        elements.gather(fe, m.node_ptr, m.node_slot, f)
    else:
        work, _ = elements.element_forces_scatter(*args, f, state, J, es, eh, vd, *elements.no_prony(), dt)
    return f, J, es, eh, vd / dt, work, elements.vis_rows(state, ne, 2)


def random_state(model, seed=3, du=0.1, dv=1.0):
    rng = np.random.default_rng(seed)
    h = np.sqrt(model.area.mean())
    return du * h * rng.standard_normal(model.mesh.nodes.shape), dv * rng.standard_normal(model.mesh.nodes.shape)


@pytest.fixture(scope="module")
def model(distorted_mesh, rubber):
    return build_model(distorted_mesh, rubber, 0.05)


def test_geometry_against_the_isoparametric_map(model):
    X, conn = model.mesh.nodes, model.mesh.elements
    for e in range(conn.shape[0]):
        B, area = ref.shape_gradients(X[conn[e]])
        assert np.allclose(model.B[e], B, rtol=0, atol=1e-12 * np.abs(B).max())
        assert model.area[e] == pytest.approx(area, rel=1e-12)
        # gamma is orthogonal to constant and linear fields and gamma . h = 4 - (h . X) B . h
        assert abs(model.gamma[e].sum()) < 1e-12
        assert np.abs(model.gamma[e] @ X[conn[e]]).max() < 1e-12 * np.abs(X).max()
    total = model.mesh.nodes[:, 0].max() * model.mesh.nodes[:, 1].max()
    assert model.area.sum() == pytest.approx(total, rel=1e-12)
    assert model.mass.sum() == pytest.approx(model.material.density * total, rel=1e-12)
    # on a regular grid the row-sum mass of a corner node is rho A_e / 4
    sq = block(0.004, 0.002, 0.001)
    m = lumped_mass_q4(sq.nodes, sq.elements, 1000.0)
    assert m[0] == pytest.approx(1000.0 * 1e-6 / 4, rel=1e-12)


def test_kernel_matches_numpy_twin(model):
    u, v = random_state(model)
    f, J, es, eh, pv = compiled(model, u, v)
    f_ref, J_ref, es_ref, eh_ref, pv_ref = ref.internal_forces(model, u, v, B1, B2, BETA)
    assert np.all(J_ref > 0) and np.ptp(J_ref) > 0.1            # a real, non-uniform deformation
    assert np.abs(f - f_ref).max() <= 1e-12 * np.abs(f_ref).max()
    assert np.allclose(J, J_ref, rtol=1e-12, atol=0)
    assert np.allclose(es, es_ref, rtol=1e-11, atol=1e-12 * es_ref.max())   # psi: cancellation near 0
    assert np.allclose(eh, eh_ref, rtol=1e-12, atol=0)
    assert np.allclose(pv, pv_ref, rtol=1e-11, atol=1e-12 * np.abs(pv_ref).max())
    # the viscous terms matter here (so the comparison tests them): switching them off moves f
    for b1, b2, beta in ((0.0, 0.0, BETA), (B1, B2, 0.0)):
        f0, *_ = ref.internal_forces(model, u, v, b1, b2, beta)
        assert np.abs(f0 - f_ref).max() > 1e-3 * np.abs(f_ref).max()


@pytest.mark.parametrize("threads", [1, 2])
def test_serial_scatter_and_parallel_gather_are_bit_identical(model, threads):
    u, v = random_state(model, seed=5)
    before = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        a = compiled(model, u, v, parallel=True)
        b = compiled(model, u, v, parallel=False)
    finally:
        numba.set_num_threads(before)
    for x, y in zip(a, b):
        assert np.array_equal(x, y)


def boundary_load(nodes, edges_by_side, P):
    """sum over the boundary edges at each node of P N L / 2 (the exact f_a = int N_a P N dS)."""
    f = np.zeros((nodes.shape[0], 2))
    for side, normal in edges_by_side:
        for a, b in zip(side[:-1], side[1:]):
            L = np.linalg.norm(nodes[b] - nodes[a])
            t = P @ normal * L / 2
            f[a] += t
            f[b] += t
    return f


def test_patch_test_uniform_deformation_on_a_distorted_mesh(model):
    mesh, mat = model.mesh, model.material
    F2 = np.array([[1.12, 0.07], [-0.05, 0.93]])
    L2 = np.array([[3.0, -1.0], [2.0, -4.0]])                 # uniform velocity gradient (1/s)
    X = mesh.nodes
    u = X @ (F2 - np.eye(2)).T
    v = X @ L2.T
    f, J, es, eh, pv = compiled(model, u, v)
    # closed form of the uniform state
    F = ref.deformation_gradient_3d(F2)
    Jc = np.linalg.det(F)
    trD = np.trace(L2 @ np.linalg.inv(F2))
    Le = model.length[:, None]
    cd = mat.wave_speeds().longitudinal
    sig_v = mat.density * Le * (B1 * cd - B2 ** 2 * Le * min(0.0, trD)) * trD     # per element
    assert np.allclose(J, Jc, rtol=1e-14)
    assert np.allclose(eh, 0.0, atol=1e-30)                   # linear fields: no hourglass mode
    assert np.allclose(es, model.area * mat.strain_energy(F), rtol=1e-12)
    # bulk viscosity varies with L_e: switch it off for the exact boundary-load comparison
    f, *_ = compiled(model, u, v, b1=0.0, b2=0.0, beta=0.0)
    P = mat.first_piola(F)[:2, :2]
    b = mesh.boundaries
    sides = [(b["bottom"], np.array([0.0, -1.0])), (b["top"], np.array([0.0, 1.0])),
             (b["left"], np.array([-1.0, 0.0])), (b["right"], np.array([1.0, 0.0]))]
    f_exact = boundary_load(X, sides, P)
    scale = np.abs(f_exact).max()
    assert np.abs(f - f_exact).max() < 1e-12 * scale
    interior = np.setdiff1d(np.arange(mesh.n_nodes), np.concatenate([s for s, _ in sides]))
    assert interior.size > 20 and np.abs(f[interior]).max() < 1e-12 * scale
    assert np.abs(sig_v).max() > 0      # (the state above did exercise the viscous path)


def rotation(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def test_rigid_rotation_of_a_prestrained_state(model):
    X = model.mesh.nodes
    u, v = random_state(model, seed=7)
    f, J, es, eh, pv = compiled(model, u, v)
    Q = rotation(0.7)
    c = np.array([1e-3, -2e-3])
    x_rot = (X + u) @ Q.T + c
    f2, J2, es2, eh2, pv2 = compiled(model, x_rot - X, v @ Q.T)
    scale = np.abs(f).max()
    assert np.abs(f2 - f @ Q.T).max() < 1e-11 * scale        # f(Qx + c) = Q f(x)
    assert np.allclose(es2, es, rtol=1e-10, atol=1e-12 * es.max())
    assert np.allclose(eh2, eh, rtol=1e-10)
    assert np.allclose(pv2, pv, rtol=1e-10, atol=1e-12 * np.abs(pv).max())


def test_rigid_motion_alone_gives_zero_force(model):
    X = model.mesh.nodes
    Q = rotation(1.1)
    omega = 40.0                                              # rad/s, spin about z
    x = X @ Q.T + np.array([0.02, -0.01])
    u = x - X
    v = np.array([5.0, 3.0]) + omega * np.stack([-x[:, 1], x[:, 0]], axis=1)   # rigid velocity field
    f, J, es, eh, pv = compiled(model, u, v)
    # reference scale: the force of a 1 % strain on the same mesh
    f1, *_ = compiled(model, 0.01 * X, 0 * v)
    assert np.allclose(J, 1.0, rtol=1e-13)
    assert np.abs(f).max() < 1e-10 * np.abs(f1).max()
    assert np.abs(es).max() < 1e-10 * model.material.shear_modulus * model.area.max()
    assert np.abs(pv).max() < 1e-8 * model.material.density * model.length.max() * 10.0


def test_hourglass_mode_is_resisted(rubber):
    a = 1e-3
    mesh = block(a, a, a)                                     # one square element
    model = build_model(mesh, rubber, 0.05)
    assert model.k_hg[0] == pytest.approx(0.05 * rubber.shear_modulus * 2.0, rel=1e-12)  # c mu A (B:B), B:B = 2/a^2
    h = np.array([1.0, -1.0, 1.0, -1.0])
    s = 1e-6
    u = np.zeros((4, 2))
    u[mesh.elements[0], 0] = s * h                            # the x hourglass pattern
    f, J, es, eh, pv = compiled(model, u, np.zeros((4, 2)))
    q = 4.0 * s                                               # gamma = h on a square, gamma . h = 4
    assert eh[0] == pytest.approx(0.5 * model.k_hg[0] * q ** 2, rel=1e-9)
    # invisible to the one-point rule: F = I, no strain energy (round-off of psi(F ~ I) only)
    assert J[0] == pytest.approx(1.0, abs=1e-14) and abs(es[0]) < 1e-8 * eh[0]
    fx = f[mesh.elements[0], 0]
    assert np.allclose(fx, model.k_hg[0] * q * h, rtol=1e-9)  # f_a = k (gamma . x) gamma_a
    # y forces: only the round-off of K (J - 1) with J = 1 + O(eps): ~ K eps A0 |B| per node
    roundoff = 100 * np.finfo(float).eps * rubber.bulk_modulus * model.area[0] * np.abs(model.B[0]).max()
    assert np.abs(f[:, 1]).max() < roundoff < 1e-9 * np.abs(fx).max()
    assert fx @ u[mesh.elements[0], 0] > 0                    # restoring: f_int opposes the mode
    # without hourglass control the mode is a zero-energy mode (that is why it needs control)
    f0, *_ = compiled(build_model(mesh, rubber, 0.0), u, np.zeros((4, 2)))
    assert np.abs(f0).max() < roundoff


def test_booked_viscous_work_is_that_of_the_viscous_nodal_forces(model):
    """The element pass books (f_v,prev + f_v,now) . v with f_v,A = V B_A + d gamma_A held as
    (V, d) per element: from rest (no previous stress) that is the viscous power at v; repeated
    with the same state it is twice that; with the viscosity off it is zero and f is unchanged."""
    u, v = random_state(model)
    for parallel in (True, False):
        f, J, es, eh, power, work, vis = compiled_with_viscous(model, u, v, parallel=parallel)
        assert np.all(power >= 0.0)
        np.testing.assert_allclose(work, power.sum(), rtol=1e-11)
        *_, work2, vis2 = compiled_with_viscous(model, u, v, parallel=parallel, vis=vis)
        # the kept stress (blocks.VIS_DTYPE; float32 once): its rounding bounds the error
        np.testing.assert_allclose(work2, 2.0 * power.sum(), rtol=1e-7)
        np.testing.assert_array_equal(vis2, vis)
        f0, *_, work0, vis0 = compiled_with_viscous(model, u, v, b1=0.0, b2=0.0, beta=0.0, parallel=parallel)
        assert work0 == 0.0 and np.all(vis0 == 0.0)


def _ulps_from_exact_inverse_cube_root(y, J):
    """|y - J^(-1/3)| in units of the last place of y, from the exact rational residual
    r = y^3 J - 1 (y = J^(-1/3) (1 + e) gives r = 3 e + O(e^2)): no library cube root involved."""
    from fractions import Fraction
    r = np.array([float(Fraction(a) ** 3 * Fraction(b) - 1) for a, b in zip(y, J)])
    return np.abs(r) / 3.0 * y / np.spacing(y)


def test_branch_free_cube_root_is_exact_to_round_off_where_it_is_used():
    """inv_cbrt_poly (the SIMD loop's J^(-1/3)) against the exact J^(-1/3) on |J - 1| < 0.25.

    Bound: after two Newton steps the truncation error is < (2e-9)^2 (negligible); what is left is
    the rounding of the last step y (4 - J y^3) / 3, at most eight operations of <= 0.5 ulp each:
    4 ulp. Measured 2.1 ulp (Python and compiled, with and without FMA contraction)."""
    J = 1.0 + np.linspace(-blocks.CBRT_RANGE, blocks.CBRT_RANGE, 100_001)[1:-1][::97]
    y_python = np.array([blocks.inv_cbrt_poly.py_func(j) for j in J])
    y_compiled = _inv_cbrt_poly_compiled(J)
    assert _ulps_from_exact_inverse_cube_root(y_python, J).max() <= 4.0
    assert _ulps_from_exact_inverse_cube_root(y_compiled, J).max() <= 4.0


@numba.njit
def _inv_cbrt_poly_compiled(J):
    out = np.empty_like(J)
    for i in range(J.shape[0]):
        out[i] = blocks.inv_cbrt_poly(J[i])
    return out


def test_elements_outside_the_cube_root_range_and_inverted_ones_follow_the_twin(model):
    """One block holds ordinary elements, strongly compressed ones (|J - 1| >= 0.25: the exact
    cube root path) and inverted ones (J <= 0: zero forces); all match the NumPy twin."""
    u, v = random_state(model, seed=11, du=0.02)
    X, conn = model.mesh.nodes, model.mesh.elements
    squeeze, invert = conn[3], conn[17]
    centre = X[squeeze].mean(axis=0)
    u[squeeze] = (X[squeeze] - centre) * (0.75 - 1.0)          # J ~ 0.56 (and its neighbours stretched)
    u[invert[0]] = 2.5 * (X[invert[2]] - X[invert[0]])         # node 0 pushed past node 2: J < 0
    f, J, es, eh, pv, work, vis = compiled_with_viscous(model, u, v, parallel=False)
    f_ref, J_ref, es_ref, eh_ref, pv_ref = ref.internal_forces(model, u, v, B1, B2, BETA)
    assert np.any((J > 0) & (np.abs(J - 1) >= blocks.CBRT_RANGE)) and np.any(J <= 0)
    assert conn.shape[0] < blocks.NB                                # all in one block
    assert np.allclose(J, J_ref, rtol=1e-12, atol=1e-14)
    assert np.abs(f - f_ref).max() <= 1e-12 * np.abs(f_ref).max()
    assert np.allclose(es, es_ref, rtol=1e-11, atol=1e-12 * es_ref.max())
    assert np.allclose(pv, pv_ref, rtol=1e-11, atol=1e-12 * np.abs(pv_ref).max())
    assert np.all(vis[J <= 0] == 0.0) and np.all(es[J <= 0] == 0.0)
    f2, *_ = compiled_with_viscous(model, u, v, parallel=True)
    assert np.array_equal(f, f2)

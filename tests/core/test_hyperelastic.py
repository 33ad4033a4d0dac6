"""Mooney-Rivlin and Yeoh (Abaqus form) against calculus, the Neo-Hookean law, linear elasticity,
closed-form homogeneous tests and their compiled twins (detachwave.kernels.hyperelastic)."""
from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

from detachwave.errors import UserInputError
from detachwave.kernels import hyperelastic as hk
from detachwave.material.hyperelastic import (
    MooneyRivlin,
    Yeoh,
    abaqus_invariants,
    check_parameters,
    drucker_hessian,
    drucker_instabilities,
    kernel_law,
    neo_hookean_coefficients,
)
from detachwave.material.neo_hookean import NeoHookean, rayleigh_ratio

EPS = np.finfo(float).eps
RHO = 1150.0
# moderately compressible (K0/mu0 = 20, the package's default rubber) for the calculus tests
MR = MooneyRivlin(c10=0.30e6, c01=0.08e6, d1=2.0 / (20 * 0.76e6), density=RHO)
YE = Yeoh(c10=0.30e6, c20=-0.03e6, c30=0.006e6, d1=2.0 / (20 * 0.60e6), density=RHO)
LAWS = [MR, YE]
IDS = ["mooney_rivlin", "yeoh"]


def random_F(rng, plane=False, scale=0.3):
    """F = I + scale N(0, 1) with 0.7 <= det F <= 1.4 (rejection); plane strain: F33 = 1."""
    while True:
        F = np.eye(3) + scale * rng.standard_normal((3, 3))
        if plane:
            F[2, :2] = F[:2, 2] = 0.0
            F[2, 2] = 1.0
        if 0.7 <= np.linalg.det(F) <= 1.4:
            return F


def compiled_tau(mat, F, plane=None):
    """The compiled Kirchhoff stress (3, 3) and psi at one F (3, 3): the plane-strain function
    (:func:`hk.stress_2d`) when ``plane`` (default: when F is plane, F33 = 1 and no out-of-plane
    shear), else the 3D one."""
    law, cm = kernel_law(mat)
    if plane is None:
        plane = F[2, 2] == 1.0 and not F[2, :2].any() and not F[:2, 2].any()
    if plane:
        t, psi = hk.stress_2d(law, cm, F[None, :2, :2].copy())
        t11, t22, t33, t12 = t[0]
        return np.array([[t11, t12, 0.0], [t12, t22, 0.0], [0.0, 0.0, t33]]), psi[0]
    t, psi = hk.stress_3d(law, cm, F[None].copy())
    t11, t22, t33, t12, t13, t23 = t[0]
    return np.array([[t11, t12, t13], [t12, t22, t23], [t13, t23, t33]]), psi[0]


# --- 1. P = dpsi/dF --------------------------------------------------------------------------

@pytest.mark.parametrize("plane", [False, True], ids=["3d", "plane"])
@pytest.mark.parametrize("mat", LAWS, ids=IDS)
def test_first_piola_is_the_complex_step_derivative_of_the_energy(mat, plane):
    # complex step: dpsi/dF_ij = Im psi(F + i h E_ij) / h has truncation error h^2 |psi'''| / 6
    # (1e-60 relative at h = 1e-30) and no subtractive cancellation, so the difference is the
    # round-off of the two evaluations: a few tens of eps relative to |P|; asserted 1e-12
    rng = np.random.default_rng(11)
    h = 1e-30
    worst = 0.0
    for _ in range(20):
        F = random_F(rng, plane)
        P = mat.first_piola(F)
        dpsi = np.zeros((3, 3))
        for i in range(3):
            for j in range(3):
                dF = np.zeros((3, 3), complex)
                dF[i, j] = 1j * h
                dpsi[i, j] = mat.strain_energy(F + dF).imag / h
        worst = max(worst, np.abs(P - dpsi).max() / np.abs(P).max())
        # the compiled stress is the same P (pushed back: P = tau F^-T)
        tau_c, psi_c = compiled_tau(mat, F)
        assert np.abs(tau_c @ np.linalg.inv(F).T - dpsi).max() < 1e-12 * np.abs(P).max()
        assert psi_c == pytest.approx(mat.strain_energy(F), rel=1e-12)
    assert worst < 1e-12, worst


@pytest.mark.parametrize("mat", LAWS, ids=IDS)
def test_first_piola_by_central_differences(mat):
    # central differences: truncation h^2 |psi'''| / 6 ~ 1e-10 |P| and round-off eps |psi| / h ~
    # 2e-11 |P| at h = 1e-5 (|F| ~ 1, |psi| ~ |P|): asserted 1e-7, a safe margin over both
    rng = np.random.default_rng(12)
    h = 1e-5
    for _ in range(5):
        F = random_F(rng)
        P = mat.first_piola(F)
        d = np.zeros((3, 3))
        for i in range(3):
            for j in range(3):
                dF = np.zeros((3, 3))
                dF[i, j] = h
                d[i, j] = (mat.strain_energy(F + dF) - mat.strain_energy(F - dF)) / (2 * h)
        assert np.abs(P - d).max() < 1e-7 * np.abs(P).max()


def test_invariants_are_those_of_abaqus():
    # I1b, I2b of bbar = J^-2/3 F F^T from its principal stretches (a closed form): for
    # F = R diag(l) Q^T, I1b = sum lb_i^2 and I2b = sum_{i<j} lb_i^2 lb_j^2, lb = J^-1/3 l
    l = np.array([1.3, 0.8, 1.1])
    R, Q = Rotation.from_rotvec([0.3, -0.2, 0.5]).as_matrix(), Rotation.from_rotvec([0.1, 0.4, -0.3]).as_matrix()
    F = R @ np.diag(l) @ Q.T
    I1b, I2b, J = abaqus_invariants(F)
    lb2 = (l / np.prod(l) ** (1 / 3)) ** 2
    assert J == pytest.approx(np.prod(l), rel=1e-14)
    assert I1b == pytest.approx(lb2.sum(), rel=1e-14)
    assert I2b == pytest.approx(lb2[0] * lb2[1] + lb2[1] * lb2[2] + lb2[0] * lb2[2], rel=1e-14)


@pytest.mark.parametrize("mat", LAWS, ids=IDS)
def test_objectivity_and_zero_stress_at_identity(mat):
    rng = np.random.default_rng(13)
    for seed in range(3):
        F = random_F(rng)
        Q = Rotation.random(random_state=seed).as_matrix()
        tau, tauQ = mat.kirchhoff_stress(F), mat.kirchhoff_stress(Q @ F)
        assert np.abs(tauQ - Q @ tau @ Q.T).max() < 1e-12 * np.abs(tau).max()
        assert mat.strain_energy(Q @ F) == pytest.approx(mat.strain_energy(F), rel=1e-12)
    assert np.abs(mat.kirchhoff_stress(np.eye(3))).max() < 1e-9 * mat.shear_modulus
    assert abs(mat.strain_energy(np.eye(3))) < 1e-9 * mat.shear_modulus


# --- 2. the Neo-Hookean limit ----------------------------------------------------------------

def test_neo_hookean_limit_equals_the_package_law():
    # NeoHookean's docstring: psi = C10 (Ibar1 - 3) + (1/D1)(J - 1)^2 with mu = 2 C10, K = 2/D1
    nh = NeoHookean.from_inputs(1.1e6, RHO, bulk_to_shear_ratio=20.0)
    c10, d1 = neo_hookean_coefficients(nh)
    assert c10 == 0.5 * nh.shear_modulus and d1 == 2.0 / nh.bulk_modulus
    mr = MooneyRivlin(c10=c10, c01=0.0, d1=d1, density=RHO)
    ye = Yeoh(c10=c10, c20=0.0, c30=0.0, d1=d1, density=RHO)
    rng = np.random.default_rng(21)
    for plane in (False, True):
        for _ in range(10):
            F = random_F(rng, plane)
            ref = nh.kirchhoff_stress(F)
            # round-off: the same terms in another order, a few eps of max|tau| + K (the pressure
            # K J (J - 1) moves by eps K per ulp of J; see test_compiled_stress_equals_the_python_law)
            tol = 8 * EPS * (np.abs(ref).max() + nh.bulk_modulus)
            for m in (mr, ye):
                assert np.abs(m.kirchhoff_stress(F) - ref).max() < tol
                assert m.strain_energy(F) == pytest.approx(nh.strain_energy(F), rel=1e-13)
                assert np.abs(compiled_tau(m, F)[0] - ref).max() < tol
            assert np.abs(compiled_tau(nh, F)[0] - ref).max() < tol
    for m in (mr, ye):
        assert m.shear_modulus == nh.shear_modulus and m.bulk_modulus == pytest.approx(nh.bulk_modulus, rel=1e-15)
        assert m.wave_speeds() == nh.wave_speeds()


def test_neo_hookean_limit_is_bit_identical_in_the_compiled_functions():
    # law 2 with C20 = C30 = 0 (2D, 3D) and law 1 with C01 = 0 (3D) add exact zeros to law 0's
    # arithmetic: the same bits. The plane-strain Mooney-Rivlin function forms the deviator
    # another way (Cayley-Hamilton for the in-plane b^2): round-off, the scale of
    # test_compiled_stress_equals_the_python_law
    rng = np.random.default_rng(22)
    F3 = np.array([random_F(rng) for _ in range(200)])
    F2 = np.array([random_F(rng, True)[:2, :2] for _ in range(200)])
    cm = (0.55e6, 0.0, 0.0, 0.0, 22e6)
    for F, fn in ((F3, hk.stress_3d), (F2, hk.stress_2d)):
        t0, p0 = fn(hk.NEO_HOOKEAN, cm, F)
        for law in (hk.MOONEY_RIVLIN, hk.YEOH):
            t, p = fn(law, cm, F)
            if law == hk.MOONEY_RIVLIN and fn is hk.stress_2d:
                assert np.abs(t - t0).max() < 8 * EPS * (np.abs(t0).max() + cm[4])
            else:
                assert np.array_equal(t, t0)
            assert np.allclose(p, p0, rtol=1e-13, atol=0)


def _q4_stress(F2, mat_tuple):
    """The first Piola stress (2, 2) that the Q4 element kernel applies to the unit square under
    the affine displacement u = (F - I) X (v = 0): f_A = A0 P B_A with B_0 = (-1/2, -1/2),
    B_1 = (1/2, -1/2), t = 0, A0 = 1, no hourglass mode."""
    from detachwave.kernels import q4
    X = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    u = X @ (F2 - np.eye(2)).T
    r = q4.q4_element(tuple(u.ravel()), (0.0,) * 8, -0.5, 0.5, -0.5, -0.5, 0.0, 0.0, 1.0, 0.0, 1.0,
                      mat_tuple, (0.0,) * 6, True, 0)
    f0x, f0y, f1x, f1y = r[:4]
    return np.array([[f1x - f0x, -(f0x + f1x)], [f1y - f0y, -(f0y + f1y)]])


def _h8_stress(F, mat_tuple):
    """The first Piola stress (3, 3) that the H8 element kernel applies to the unit cube under
    u = (F - I) X: f_A = V0 P B_A (no hourglass mode), so sum_A f_Ai X_AK = V0 P_iK."""
    from detachwave.kernels import h8
    X = np.stack([(h8.XI + 1) / 2, (h8.ETA + 1) / 2, (h8.ZETA + 1) / 2], axis=1)
    B = np.stack([h8.XI / 4, h8.ETA / 4, h8.ZETA / 4])            # (J, A): exact for the cube
    u = X @ (F - np.eye(3)).T
    r = h8.h8_element(tuple(u.ravel()), (0.0,) * 24, tuple(B.ravel()), (0.0,) * 12, 1.0, 0.0, 1.0,
                      mat_tuple, (0.0,) * 21, True, 0)
    f = np.array(r[:24]).reshape(8, 3)
    return f.T @ X


@pytest.mark.parametrize("law", ["neo_hookean", "mooney_rivlin", "yeoh"])
def test_compiled_limit_equals_the_element_kernels_neo_hookean_stress(law):
    # the stress the Q4/H8 kernels compute for law 0 (inline Neo-Hookean, mat = (mu, K, rho, cd, b1,
    # b2, beta, C10, C01, C20, C30)) against this module's law with C01 = 0 / C20 = C30 = 0: round-off (the
    # kernel's P is recovered from nodal forces by sums of two or eight terms)
    nh = NeoHookean.from_inputs(1.1e6, RHO, bulk_to_shear_ratio=20.0)
    c10, d1 = neo_hookean_coefficients(nh)
    m = {"neo_hookean": nh, "mooney_rivlin": MooneyRivlin(c10, 0.0, d1, RHO),
         "yeoh": Yeoh(c10, 0.0, 0.0, d1, RHO)}[law]
    mat_tuple = (nh.shear_modulus, nh.bulk_modulus, RHO, 0.0, 0.0, 0.0, 0.0, c10, 0.0, 0.0, 0.0)
    rng = np.random.default_rng(23)
    worst = 0.0
    for _ in range(10):
        F = random_F(rng, plane=True, scale=0.15)
        tau, _ = compiled_tau(m, F)
        P = (tau @ np.linalg.inv(F).T)[:2, :2]
        Pk = _q4_stress(F[:2, :2], mat_tuple)
        worst = max(worst, np.abs(P - Pk).max() / (np.abs(Pk).max() + nh.bulk_modulus))
        F = random_F(rng, scale=0.15)
        tau, _ = compiled_tau(m, F)
        P = tau @ np.linalg.inv(F).T
        Pk = _h8_stress(F, mat_tuple)
        worst = max(worst, np.abs(P - Pk).max() / (np.abs(Pk).max() + nh.bulk_modulus))
    # the scale of round-off of test_compiled_stress_equals_the_python_law, plus the few roundings
    # of the recovery from the forces and of P = tau F^-T
    assert worst < 16 * EPS, worst / EPS


# --- 3. the small-strain limit ---------------------------------------------------------------

def _tangent(P_of_F, n=3, h=1e-6):
    """dP_iJ/dF_kL at F = I by central differences (truncation h^2 |P'''| ~ 1e-12 mu, round-off
    eps |P(I + h)| / h ~ eps K: both ~1e-12 of the moduli)."""
    A = np.zeros((n, n, n, n))
    for k in range(n):
        for L in range(n):
            dF = np.zeros((3, 3))
            dF[k, L] = h
            A[:, :, k, L] = ((P_of_F(np.eye(3) + dF) - P_of_F(np.eye(3) - dF)) / (2 * h))[:n, :n]
    return A


def _isotropic(mu, K, n=3):
    d = np.eye(3)
    A = (K * np.einsum("ij,kl->ijkl", d, d)
         + mu * (np.einsum("ik,jl->ijkl", d, d) + np.einsum("il,jk->ijkl", d, d)
                 - 2.0 / 3.0 * np.einsum("ij,kl->ijkl", d, d)))
    return A[:n, :n, :n, :n]


@pytest.mark.parametrize("mat", LAWS, ids=IDS)
def test_tangent_at_identity_is_isotropic_elasticity_with_mu0_K0(mat):
    mu0 = {"mooney_rivlin": 2 * (mat.c10 + mat.c01), "yeoh": 2 * mat.c10}[mat.law]
    K0 = 2.0 / mat.d1
    assert mat.shear_modulus == mu0 and mat.bulk_modulus == K0
    ref = _isotropic(mu0, K0)
    A = _tangent(mat.first_piola)
    assert np.abs(A - ref).max() < 1e-8 * K0
    # the compiled functions, 3D and plane strain (the in-plane block of the same tensor)
    A = _tangent(lambda F: compiled_tau(mat, F, plane=False)[0] @ np.linalg.inv(F).T)
    assert np.abs(A - ref).max() < 1e-8 * K0
    A2 = _tangent(lambda F: compiled_tau(mat, F, plane=True)[0] @ np.linalg.inv(F).T, n=2)
    assert np.abs(A2 - _isotropic(mu0, K0, 2)).max() < 1e-8 * K0


@pytest.mark.parametrize("mat", LAWS, ids=IDS)
def test_wave_speeds_from_the_small_strain_moduli(mat):
    mu0, K0 = mat.shear_modulus, mat.bulk_modulus
    ws = mat.wave_speeds()
    assert ws.shear == pytest.approx(np.sqrt(mu0 / RHO), rel=1e-15)
    assert ws.longitudinal == pytest.approx(np.sqrt((K0 + 4 * mu0 / 3) / RHO), rel=1e-15)
    assert ws.rayleigh == pytest.approx(ws.shear * rayleigh_ratio(K0 / mu0), rel=1e-15)
    # K0/mu0 = 20 here: c_R/c_s = 0.9522 (docs/paper.md's table, the Neo-Hookean test)
    assert ws.rayleigh / ws.shear == pytest.approx(0.9522, abs=5e-5)
    assert mat.youngs_modulus == pytest.approx(9 * K0 * mu0 / (3 * K0 + mu0), rel=1e-15)


# --- 4. closed forms -------------------------------------------------------------------------

def _nearly_incompressible(mat, ratio):
    """The same law with K0 / mu0 = ratio (D1 = 2 / (ratio mu0))."""
    d1 = 2.0 / (ratio * mat.shear_modulus)
    if mat.law == "mooney_rivlin":
        return MooneyRivlin(mat.c10, mat.c01, d1, RHO)
    return Yeoh(mat.c10, mat.c20, mat.c30, d1, RHO)


def _uniaxial_closed_form(mat, lam):
    """Incompressible uniaxial nominal stress (Pa): MR 2 (l - l^-2)(C10 + C01 / l), Yeoh
    2 (l - l^-2)(C10 + 2 C20 (I1 - 3) + 3 C30 (I1 - 3)^2), I1 = l^2 + 2 / l."""
    if mat.law == "mooney_rivlin":
        return 2 * (lam - lam ** -2) * (mat.c10 + mat.c01 / lam)
    x = lam ** 2 + 2 / lam - 3
    return 2 * (lam - lam ** -2) * (mat.c10 + 2 * mat.c20 * x + 3 * mat.c30 * x * x)


def _planar_closed_form(mat, lam):
    """Incompressible planar tension (pure shear, F33 = 1) nominal stress (Pa):
    2 (l - l^-3)(W1 + W2), I1 = I2 = l^2 + l^-2 + 1."""
    x = lam ** 2 + lam ** -2 - 2
    W1 = mat.c10 + 2 * mat.c20 * x + 3 * mat.c30 * x * x
    return 2 * (lam - lam ** -3) * (W1 + mat.c01)


def _uniaxial_numeric(mat, lam, compiled):
    """P11 of F = diag(lam, t, t) with t solving P22 = 0 (free lateral faces)."""
    def P(t):
        F = np.diag([lam, t, t])
        tau = compiled_tau(mat, F)[0] if compiled else mat.kirchhoff_stress(F)
        return tau @ np.linalg.inv(F).T
    t = brentq(lambda t: P(t)[1, 1], 0.5 * lam ** -0.5, 2.0 * lam ** -0.5, xtol=1e-15, rtol=4 * EPS)
    return P(t)[0, 0]


def _planar_numeric(mat, lam):
    """P11 of the plane-strain F = diag(lam, t) (compiled 2D stress) with t solving P22 = 0."""
    def P(t):
        F = np.diag([lam, t, 1.0])
        return compiled_tau(mat, F)[0] @ np.linalg.inv(F).T
    t = brentq(lambda t: P(t)[1, 1], 0.5 / lam, 2.0 / lam, xtol=1e-15, rtol=4 * EPS)
    return P(t)[0, 0]


@pytest.mark.parametrize("compiled", [False, True], ids=["python", "compiled"])
@pytest.mark.parametrize("mat", LAWS, ids=IDS)
def test_uniaxial_and_planar_tension_match_the_incompressible_closed_forms(mat, compiled):
    # Nearly incompressible, K0/mu0 = 1e4 and 1e5. Uniaxial: with lateral faces free,
    # P11 = (tau11 - tau22) / l depends on the isochoric stretch lb = J^(-1/3) l only, so
    # P11 = P_inc(lb) lb / l exactly and, with J - 1 = d = sigma / (3 K0) (sigma = l P the true
    # stress), P11 / P_inc(l) - 1 = -(d / 3)(1 + dlnP/dlnl) + O(d^2): the test asserts this first-
    # order prediction to 1 % (the O(d^2) remainder is ~ d ~ 1e-4 of it; brentq's 1e-15 on the lateral
    # stretch costs ~K0 1e-15 Pa, far below). Planar tension (plane strain, F33 = 1, the 2D
    # function): the volume change shifts the three isochoric stretches by d/3, first order in
    # |sigma| / K0 with an O(1) factor (0.35 to 1.4 for these laws): asserted 2 |sigma| / K0.
    lams = [0.5, 0.8, 1.2, 2.0, 3.0]
    errs = {}
    for ratio in (1e4, 1e5):
        m = _nearly_incompressible(mat, ratio)
        e = []
        for lam in lams:
            exact = _uniaxial_closed_form(m, lam)
            rel = _uniaxial_numeric(m, lam, compiled) / exact - 1.0
            h = 1e-6
            dlnP = (np.log(abs(_uniaxial_closed_form(m, lam * (1 + h))))
                    - np.log(abs(_uniaxial_closed_form(m, lam * (1 - h))))) / (2 * h)
            predicted = -(lam * exact / (9.0 * m.bulk_modulus)) * (1.0 + dlnP)
            assert rel / predicted == pytest.approx(1.0, abs=0.01), (lam, rel, predicted)
            e.append(abs(rel))
            if compiled:
                exact = _planar_closed_form(m, lam)
                rel = _planar_numeric(m, lam) / exact - 1.0
                assert abs(rel) <= 2.0 * abs(lam * exact) / m.bulk_modulus, (lam, rel)
        errs[ratio] = np.array(e)
    # the remainder is the compressibility: ten times stiffer in bulk, ten times smaller
    assert np.all((errs[1e4] / errs[1e5] > 9.5) & (errs[1e4] / errs[1e5] < 10.5)), errs


@pytest.mark.parametrize("mat", LAWS, ids=IDS)
def test_simple_shear_closed_form(mat):
    # F = I + g e1 (x) e2 has J = 1 exactly: no volume change whatever D1 (the compressibility
    # does not enter), I1 = I2 = 3 + g^2 and tau12 = 2 g (W1 + W2): MR 2 (C10 + C01) g exactly,
    # Yeoh 2 g (C10 + 2 C20 g^2 + 3 C30 g^4). Round-off only.
    for g in (0.05, 0.4, 1.0, 2.5):
        F = np.eye(3)
        F[0, 1] = g
        if mat.law == "mooney_rivlin":
            exact = 2 * (mat.c10 + mat.c01) * g
        else:
            exact = 2 * g * (mat.c10 + 2 * mat.c20 * g ** 2 + 3 * mat.c30 * g ** 4)
        for tau in (mat.kirchhoff_stress(F), compiled_tau(mat, F)[0]):      # compiled: plane strain
            assert tau[0, 1] == pytest.approx(exact, rel=1e-13)
        assert compiled_tau(mat, F, plane=False)[0][0, 1] == pytest.approx(exact, rel=1e-13)


# --- 5. compiled = Python --------------------------------------------------------------------

@pytest.mark.parametrize("plane", [False, True], ids=["3d", "plane"])
@pytest.mark.parametrize("mat", LAWS + [NeoHookean.from_inputs(1.1e6, RHO, bulk_to_shear_ratio=20.0)],
                         ids=IDS + ["neo_hookean"])
def test_compiled_stress_equals_the_python_law(mat, plane):
    # the same closed formulas evaluated in another order (NumPy matrix products, LU determinant
    # and traces vs scalar sums with FMA contraction, J^-2/3 from 1/cbrt vs J ** (-2/3)): each
    # component is a sum of ~10 rounded terms of size <= max|tau|, and the pressure K0 J (J - 1)
    # moves by eps K0 per ulp of J, so the scale of the round-off is eps (max|tau| + K0); measured
    # <= 3 of it over these 200 points, asserted 8
    rng = np.random.default_rng(51)
    worst = 0.0
    for _ in range(200):
        F = random_F(rng, plane)
        ref = mat.kirchhoff_stress(F)
        tau, psi = compiled_tau(mat, F)
        worst = max(worst, np.abs(tau - ref).max() / (np.abs(ref).max() + mat.bulk_modulus))
        assert psi == pytest.approx(mat.strain_energy(F), rel=1e-13)
    assert worst < 8 * EPS, worst / EPS


# --- 6. parameter checks ---------------------------------------------------------------------

def test_parameter_checks_refuse_bad_moduli_naming_the_key():
    with pytest.raises(UserInputError, match=r"material\.d1 = 0\.0"):
        check_parameters("yeoh", c10=0.3e6, d1=0.0)
    with pytest.raises(UserInputError, match=r"material\.d1 = -1e-07"):
        check_parameters("mooney_rivlin", c10=0.3e6, c01=0.1e6, d1=-1e-7)
    with pytest.raises(UserInputError, match=r"mu0 = 2 \(C10 \+ C01\) = -200000\.0 Pa"):
        check_parameters("mooney_rivlin", c10=0.1e6, c01=-0.2e6, d1=1e-7)
    with pytest.raises(UserInputError, match=r"mu0 = 2 C10"):
        check_parameters("yeoh", c10=0.0, c20=0.1e6, d1=1e-7)
    with pytest.raises(UserInputError, match=r"material\.c20 = 1000\.0 Pa, but the mooney_rivlin law"):
        check_parameters("mooney_rivlin", c10=0.3e6, c01=0.1e6, c20=1e3, d1=1e-7)
    with pytest.raises(UserInputError, match=r"rubber\.c10 = nan"):
        check_parameters("yeoh", c10=float("nan"), d1=1e-7, key="rubber")
    with pytest.raises(UserInputError, match=r"material\.law = 'ogden'"):
        check_parameters("ogden", c10=0.3e6, d1=1e-7)
    with pytest.raises(UserInputError, match=r"density"):
        check_parameters("yeoh", c10=0.3e6, d1=1e-7, density=-1.0)
    assert check_parameters("yeoh", c10=0.3e6, c20=0.02e6, c30=0.001e6, d1=1e-7, density=RHO) == []
    assert MR.check() == [] and YE.check() == []


def test_drucker_hessian_is_the_curvature_of_the_isochoric_energy():
    # second central differences of psi(diag(e^e1, e^e2, e^(-e1-e2))) (J = 1: the volumetric term
    # is zero), step 1e-4: truncation h^2 psi'''' ~ 1e-8 relative, round-off eps psi / h^2 ~ 1e-8
    for mat in LAWS:
        psi = lambda e1, e2: mat.strain_energy(np.diag(np.exp([e1, e2, -e1 - e2])))   # noqa: E731
        for e1, e2 in ((0.3, -0.1), (-0.5, 0.2), (1.0, 0.4)):
            h = 1e-4
            H11 = (psi(e1 + h, e2) - 2 * psi(e1, e2) + psi(e1 - h, e2)) / h ** 2
            H22 = (psi(e1, e2 + h) - 2 * psi(e1, e2) + psi(e1, e2 - h)) / h ** 2
            H12 = (psi(e1 + h, e2 + h) - psi(e1 + h, e2 - h) - psi(e1 - h, e2 + h) + psi(e1 - h, e2 - h)) / (4 * h * h)
            got = drucker_hessian(mat.c10, mat.c01, mat.c20, mat.c30, *np.exp([e1, e2, -e1 - e2]))
            scale = max(abs(H11), abs(H22))
            assert np.abs(np.array(got) - [H11, H12, H22]).max() < 1e-6 * scale


def test_drucker_instability_of_yeoh_is_found_and_named():
    # C20 < 0 large enough that W1 = C10 + 2 C20 (I1 - 3) reaches zero near I1 - 3 = 3: along the
    # uniaxial path the true stress s = 2 (l^2 - 1/l) W1 must then stop rising, and d s / d ln l <= 0
    # is a necessary sign of Drucker instability, so the check must report uniaxial tension at a
    # stretch no larger than the first such point (from the closed form, on a fine grid)
    c10, c20, c30 = 0.3e6, -0.05e6, 0.0
    lam = np.exp(np.linspace(0.0, np.log(11.0), 200001))[1:]
    x = lam ** 2 + 2 / lam - 3
    s = 2 * (lam ** 2 - 1 / lam) * (c10 + 2 * c20 * x + 3 * c30 * x * x)
    first_drop = lam[np.argmax(np.diff(s) <= 0)]
    bad = drucker_instabilities(c10, c20=c20, c30=c30)
    assert bad["uniaxial tension"] <= first_drop * (11.0 ** (1 / 2000))       # the check's grid step
    with pytest.raises(UserInputError, match=r"material\.c20 = -50000\.0 Pa.*uniaxial tension at stretch"):
        check_parameters("yeoh", c10=c10, c20=c20, d1=1e-7)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        msgs = check_parameters("yeoh", c10=c10, c20=c20, d1=1e-7, on_unstable="warn")
    assert len(msgs) == 1 and "material.c20" in msgs[0] and len(w) == 1
    # positive coefficients: W1 > 0, W11 >= 0 and the Hessian is positive definite everywhere
    assert drucker_instabilities(0.3e6, c20=0.01e6, c30=0.002e6, stretch_range=(0.01, 100.0)) == {}


def test_drucker_instability_of_mooney_rivlin_at_the_analytic_stretch():
    # equibiaxial l1 = l2 = l, l3 = l^-2: H11 + H12 = 4 C10 (l^2 + 2 l^-4) + 4 C01 (l^-2 + 2 l^4) (the
    # Hessian's eigenvalue along (1, 1)) changes sign at a root we find independently by brentq
    c10, c01 = 0.3e6, -0.05e6
    root = brentq(lambda l: c10 * (l ** 2 + 2 * l ** -4) + c01 * (l ** -2 + 2 * l ** 4), 1.0, 11.0, xtol=1e-14)
    bad = drucker_instabilities(c10, c01=c01)
    step = 11.0 ** (1 / 2000)
    assert root <= bad["equibiaxial tension"] <= root * step
    with pytest.raises(UserInputError, match=r"material\.c01 = -50000\.0 Pa"):
        check_parameters("mooney_rivlin", c10=c10, c01=c01, d1=1e-7)
    # narrowing the range below the onset accepts it
    assert check_parameters("mooney_rivlin", c10=c10, c01=c01, d1=1e-7, stretch_range=(0.95, 0.9 * root)) == []


def test_the_fitting_example_of_docs_materials_runs_and_recovers_the_law():
    # the python block of docs/materials.md, run as a newcomer would: its synthetic data come from
    # C10 = 0.30 MPa, C20 = -0.02 MPa, C30 = 4 kPa, which the linear least squares must return
    # to round-off (the data are exact, the fit is well conditioned)
    import contextlib
    import io
    import re
    from pathlib import Path
    text = (Path(__file__).resolve().parents[2] / "docs" / "materials.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) == 1
    ns: dict = {}
    with contextlib.redirect_stdout(io.StringIO()) as out:
        exec(compile(blocks[0], "docs/materials.md", "exec"), ns)
    assert "mu0 = 6e+05 Pa" in out.getvalue()
    assert ns["c10"] == pytest.approx(0.30e6, rel=1e-10)
    assert ns["c20"] == pytest.approx(-0.02e6, rel=1e-8)
    assert ns["c30"] == pytest.approx(0.004e6, rel=1e-8)
    assert ns["rubber"].wave_speeds().shear == pytest.approx(np.sqrt(0.6e6 / 1150.0), rel=1e-9)

r"""Compiled stress functions of the Abaqus polynomial rubbers: Neo-Hookean, Mooney-Rivlin, Yeoh.

Strain energy per unit reference volume (J/m^3), in the form and with the names Abaqus uses::

    psi = C10 (I1b - 3) + C01 (I2b - 3) + C20 (I1b - 3)^2 + C30 (I1b - 3)^3 + (1/D1) (J - 1)^2

    I1b = J^(-2/3) I1,  I2b = J^(-4/3) I2,  I1 = tr b,  I2 = (I1^2 - tr b^2) / 2,  b = F F^T

Neo-Hookean: C01 = C20 = C30 = 0; Mooney-Rivlin: C20 = C30 = 0; Yeoh: C01 = 0. With
W1 = dpsi/dI1b and W2 = dpsi/dI2b the Kirchhoff stress (Pa) is::

    tau = 2 dev[(W1 + I1b W2) bbar - W2 bbar^2] + K J (J - 1) I,    bbar = J^(-2/3) b,  K = 2/D1

(Cauchy sigma = tau / J, first Piola P = tau F^-T.) The NumPy reference is
:mod:`detachwave.material.hyperelastic`.

Calling convention (that of the Neo-Hookean stress written inline in
:func:`detachwave.kernels.q4.q4_element` and :func:`detachwave.kernels.h8._material`): the
element kernel has already formed J = det F, ``c`` = J^(-1/3) (from ``inv_cbrt`` or
``inv_cbrt_poly``, so the exact/branch-free choice stays the kernel's) and the components of the
unscaled left Cauchy-Green tensor b = F F^T; the functions return the elastic Kirchhoff stress
(Pa) and psi (J/m^3, per unit reference volume: the kernel multiplies by A0 or V0).

    kirchhoff_2d(law, cm, J, c, b11, b22, b12) -> (t11, t22, t33, t12, psi)      plane strain, b33 = 1
    kirchhoff_3d(law, cm, J, c, b11, b22, b33, b12, b13, b23) -> (t11, t22, t33, t12, t13, t23, psi)

``law`` is :data:`NEO_HOOKEAN`, :data:`MOONEY_RIVLIN` or :data:`YEOH`; ``cm`` = (C10, C01, C20,
C30, K) (Pa; K = 2/D1), a tuple or a float64 array of :data:`N_COEF`. The functions are inlined
and branch-free inside each law.

Vectorization: pass ``law`` as a constant, as the element kernels pass ``exact``: branch on the
law once, outside the element loop, and call the loop (inlined) with the literal law number in
each branch, so that every law gets its own SIMD loop. With a runtime ``law`` inside the loop the
compiler does not reliably unswitch it (measured, 3D: 130 packed arithmetic instructions for the
three laws together against 243 = 66 + 107 + 70 with the branch hoisted; the other laws' loops stay
scalar). ``benchmarks/bench_hyperelastic.py`` times it that way.
"""
from __future__ import annotations

import numpy as np
from numba import njit

# the element kernels' floating-point rules: FMA contraction only, no division checks
_FM = {"contract"}

NEO_HOOKEAN, MOONEY_RIVLIN, YEOH = 0, 1, 2
LAWS = {"neo_hookean": NEO_HOOKEAN, "mooney_rivlin": MOONEY_RIVLIN, "yeoh": YEOH}
# positions in ``cm``
C_10, C_01, C_20, C_30, C_K = 0, 1, 2, 3, 4
N_COEF = 5


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _nh_2d(cm, J, c, b11, b22, b12):
    C10, K = cm[C_10], cm[C_K]
    jm23 = c * c
    trb3 = (b11 + b22 + 1.0) * (1.0 / 3.0)
    mj = (2.0 * C10) * jm23
    pe = K * J * (J - 1.0)
    psi = C10 * (jm23 * 3.0 * trb3 - 3.0) + 0.5 * K * (J - 1.0) * (J - 1.0)
    return mj * (b11 - trb3) + pe, mj * (b22 - trb3) + pe, mj * (1.0 - trb3) + pe, mj * b12, psi


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _mr_2d(cm, J, c, b11, b22, b12):
    # plane strain: the in-plane block of b^2 is t2 b - d2 I (Cayley-Hamilton, t2 = b11 + b22,
    # d2 = det of the block = J^2), (b^2)33 = 1, so tr b^2 = t2^2 - 2 d2 + 1 and I2 = t2 + d2
    C10, C01, K = cm[C_10], cm[C_01], cm[C_K]
    jm23 = c * c
    jm43 = jm23 * jm23
    t2 = b11 + b22
    d2 = J * J
    I1b = jm23 * (t2 + 1.0)
    I2b = jm43 * (t2 + d2)
    a = 2.0 * (C10 + C01 * I1b) * jm23          # tau_dev = dev(a b - g b^2)
    g = (2.0 * C01) * jm43
    h = a - g * t2                              # a b - g b^2 = h b + g d2 I in the plane, a - g out of it
    gd = g * d2
    s11 = h * b11 + gd
    s22 = h * b22 + gd
    s33 = a - g
    m = (s11 + s22 + s33) * (1.0 / 3.0)
    pe = K * J * (J - 1.0)
    psi = C10 * (I1b - 3.0) + C01 * (I2b - 3.0) + 0.5 * K * (J - 1.0) * (J - 1.0)
    return s11 - m + pe, s22 - m + pe, s33 - m + pe, h * b12, psi


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _yeoh_2d(cm, J, c, b11, b22, b12):
    C10, C20, C30, K = cm[C_10], cm[C_20], cm[C_30], cm[C_K]
    jm23 = c * c
    I1 = b11 + b22 + 1.0
    trb3 = I1 * (1.0 / 3.0)
    x = jm23 * I1 - 3.0
    a = 2.0 * (C10 + x * (2.0 * C20 + x * (3.0 * C30))) * jm23
    pe = K * J * (J - 1.0)
    psi = x * (C10 + x * (C20 + x * C30)) + 0.5 * K * (J - 1.0) * (J - 1.0)
    return a * (b11 - trb3) + pe, a * (b22 - trb3) + pe, a * (1.0 - trb3) + pe, a * b12, psi


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def kirchhoff_2d(law, cm, J, c, b11, b22, b12):
    """Plane-strain elastic Kirchhoff stress (t11, t22, t33, t12) (Pa) and psi (J/m^3) of law
    ``law`` with coefficients ``cm`` from J = det F, c = J^(-1/3) and b = F F^T (b33 = 1)."""
    if law == MOONEY_RIVLIN:
        return _mr_2d(cm, J, c, b11, b22, b12)
    if law == YEOH:
        return _yeoh_2d(cm, J, c, b11, b22, b12)
    return _nh_2d(cm, J, c, b11, b22, b12)


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _nh_3d(cm, J, c, b11, b22, b33, b12, b13, b23):
    C10, K = cm[C_10], cm[C_K]
    jm23 = c * c
    trb3 = (b11 + b22 + b33) * (1.0 / 3.0)
    mj = (2.0 * C10) * jm23
    pe = K * J * (J - 1.0)
    psi = C10 * (jm23 * 3.0 * trb3 - 3.0) + 0.5 * K * (J - 1.0) * (J - 1.0)
    return (mj * (b11 - trb3) + pe, mj * (b22 - trb3) + pe, mj * (b33 - trb3) + pe,
            mj * b12, mj * b13, mj * b23, psi)


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _mr_3d(cm, J, c, b11, b22, b33, b12, b13, b23):
    C10, C01, K = cm[C_10], cm[C_01], cm[C_K]
    jm23 = c * c
    jm43 = jm23 * jm23
    I1 = b11 + b22 + b33
    trb3 = I1 * (1.0 / 3.0)
    q11 = b11 * b11 + b12 * b12 + b13 * b13     # b^2
    q22 = b12 * b12 + b22 * b22 + b23 * b23
    q33 = b13 * b13 + b23 * b23 + b33 * b33
    q12 = b11 * b12 + b12 * b22 + b13 * b23
    q13 = b11 * b13 + b12 * b23 + b13 * b33
    q23 = b12 * b13 + b22 * b23 + b23 * b33
    trq = q11 + q22 + q33
    trq3 = trq * (1.0 / 3.0)
    I1b = jm23 * I1
    I2b = jm43 * (0.5 * (I1 * I1 - trq))
    a = 2.0 * (C10 + C01 * I1b) * jm23
    g = (2.0 * C01) * jm43
    pe = K * J * (J - 1.0)
    psi = C10 * (I1b - 3.0) + C01 * (I2b - 3.0) + 0.5 * K * (J - 1.0) * (J - 1.0)
    return (a * (b11 - trb3) - g * (q11 - trq3) + pe, a * (b22 - trb3) - g * (q22 - trq3) + pe,
            a * (b33 - trb3) - g * (q33 - trq3) + pe,
            a * b12 - g * q12, a * b13 - g * q13, a * b23 - g * q23, psi)


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _yeoh_3d(cm, J, c, b11, b22, b33, b12, b13, b23):
    C10, C20, C30, K = cm[C_10], cm[C_20], cm[C_30], cm[C_K]
    jm23 = c * c
    I1 = b11 + b22 + b33
    trb3 = I1 * (1.0 / 3.0)
    x = jm23 * I1 - 3.0
    a = 2.0 * (C10 + x * (2.0 * C20 + x * (3.0 * C30))) * jm23
    pe = K * J * (J - 1.0)
    psi = x * (C10 + x * (C20 + x * C30)) + 0.5 * K * (J - 1.0) * (J - 1.0)
    return (a * (b11 - trb3) + pe, a * (b22 - trb3) + pe, a * (b33 - trb3) + pe,
            a * b12, a * b13, a * b23, psi)


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def kirchhoff_3d(law, cm, J, c, b11, b22, b33, b12, b13, b23):
    """3D elastic Kirchhoff stress (t11, t22, t33, t12, t13, t23) (Pa) and psi (J/m^3) of law
    ``law`` with coefficients ``cm`` from J = det F, c = J^(-1/3) and b = F F^T."""
    if law == MOONEY_RIVLIN:
        return _mr_3d(cm, J, c, b11, b22, b33, b12, b13, b23)
    if law == YEOH:
        return _yeoh_3d(cm, J, c, b11, b22, b33, b12, b13, b23)
    return _nh_3d(cm, J, c, b11, b22, b33, b12, b13, b23)


# ---------------------------------------------------------------------------------------------
# Batch forms (tests, benchmarks, diagnostics): F of many points at once, J^(-1/3) from the exact
# cube root, as the element kernels' exact path.

@njit(cache=True, inline="always")
def _inv_cbrt(J):
    return 1.0 / np.cbrt(J)


@njit(cache=True, fastmath=_FM, error_model="numpy")
def stress_2d(law, cm, F):
    """Kirchhoff stress (n, 4) = (t11, t22, t33, t12) (Pa) and psi (n,) (J/m^3) at the plane-strain
    deformation gradients ``F`` (n, 2, 2) (F33 = 1)."""
    n = F.shape[0]
    tau = np.empty((n, 4))
    psi = np.empty(n)
    for k in range(n):
        F11, F12, F21, F22 = F[k, 0, 0], F[k, 0, 1], F[k, 1, 0], F[k, 1, 1]
        J = F11 * F22 - F12 * F21
        b11 = F11 * F11 + F12 * F12
        b22 = F21 * F21 + F22 * F22
        b12 = F11 * F21 + F12 * F22
        r = kirchhoff_2d(law, cm, J, _inv_cbrt(J), b11, b22, b12)
        tau[k, 0], tau[k, 1], tau[k, 2], tau[k, 3], psi[k] = r
    return tau, psi


@njit(cache=True, fastmath=_FM, error_model="numpy")
def stress_3d(law, cm, F):
    """Kirchhoff stress (n, 6) = (t11, t22, t33, t12, t13, t23) (Pa) and psi (n,) (J/m^3) at the
    deformation gradients ``F`` (n, 3, 3)."""
    n = F.shape[0]
    tau = np.empty((n, 6))
    psi = np.empty(n)
    for k in range(n):
        F11, F12, F13 = F[k, 0, 0], F[k, 0, 1], F[k, 0, 2]
        F21, F22, F23 = F[k, 1, 0], F[k, 1, 1], F[k, 1, 2]
        F31, F32, F33 = F[k, 2, 0], F[k, 2, 1], F[k, 2, 2]
        J = F11 * (F22 * F33 - F23 * F32) - F12 * (F21 * F33 - F23 * F31) + F13 * (F21 * F32 - F22 * F31)
        b11 = F11 * F11 + F12 * F12 + F13 * F13
        b22 = F21 * F21 + F22 * F22 + F23 * F23
        b33 = F31 * F31 + F32 * F32 + F33 * F33
        b12 = F11 * F21 + F12 * F22 + F13 * F23
        b13 = F11 * F31 + F12 * F32 + F13 * F33
        b23 = F21 * F31 + F22 * F32 + F23 * F33
        r = kirchhoff_3d(law, cm, J, _inv_cbrt(J), b11, b22, b33, b12, b13, b23)
        tau[k, 0], tau[k, 1], tau[k, 2], tau[k, 3], tau[k, 4], tau[k, 5], psi[k] = r
    return tau, psi

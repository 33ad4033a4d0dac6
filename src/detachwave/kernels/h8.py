r"""Compiled 3D H8 kernels: one-point integration with the Flanagan-Belytschko uniform gradient,
total Lagrangian, compressible Neo-Hookean, stiffness hourglass control, bulk viscosity.

Local node numbering (counter-clockwise on the bottom face, then the top face)::

          7 -------- 6          node  xi  eta zeta
         /|         /|           0    -1   -1   -1
        4 -------- 5 |           1    +1   -1   -1
        | 3 -------|-2           2    +1   +1   -1
        |/         |/            3    -1   +1   -1
        0 -------- 1             4..7  as 0..3 with zeta = +1

    B[e, J, A] = (1/V) int dN_A/dX_J dV      uniform gradient (1/m), V0[e] reference volume (m^3)
    HG[c, A]   = (eta zeta, zeta xi, xi eta, xi eta zeta) at node A, the 4 hourglass base vectors
    hX[e, c, J] = sum_A HG[c, A] X[A, J]     (m)

The FB hourglass vectors gamma_cA = HG_cA - hX_cJ B_JA are never stored: the hourglass modes
``q_ci = gamma_cA u_Ai = HG_cA u_Ai - hX_cJ H_iJ`` use the displacement gradient H = du/dX that
the stress needs anyway, and the hourglass force ``k q_ci gamma_cA`` folds into the stress term:
``f_Ai = (V0 P_iJ - k q_ci hX_cJ) B_JA + k HG_cA q_ci``. Energy ``0.5 k sum_c |q_c|^2``.

Two assemblies give bit-identical nodal forces (N): a serial scatter and a parallel element pass
+ race-free node gather (:func:`detachwave.kernels.q4.gather`); both add a node's element
contributions in ascending element order. The NumPy twin is :func:`internal_forces_reference`.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from detachwave.kernels.q4 import inv_cbrt

XI = np.array([-1.0, 1.0, 1.0, -1.0, -1.0, 1.0, 1.0, -1.0])
ETA = np.array([-1.0, -1.0, 1.0, 1.0, -1.0, -1.0, 1.0, 1.0])
ZETA = np.array([-1.0, -1.0, -1.0, -1.0, 1.0, 1.0, 1.0, 1.0])
HG = np.stack([ETA * ZETA, ZETA * XI, XI * ETA, XI * ETA * ZETA])      # (4, 8)
# fused multiply-add contraction only (no reassociation): ~1.5x faster, and the serial and the
# parallel variants still run the same inlined arithmetic (a test checks they stay bit-identical)
_FM = {"contract"}


@njit(cache=True, inline="always", fastmath=_FM)
def _cofactor(H11, H12, H13, H21, H22, H23, H31, H32, H33):
    """F = I + H (9), its cofactor C = J F^-T (9, row-major) and J = det F."""
    F11, F12, F13 = 1.0 + H11, H12, H13
    F21, F22, F23 = H21, 1.0 + H22, H23
    F31, F32, F33 = H31, H32, 1.0 + H33
    C11, C12, C13 = F22 * F33 - F23 * F32, F23 * F31 - F21 * F33, F21 * F32 - F22 * F31
    C21, C22, C23 = F13 * F32 - F12 * F33, F11 * F33 - F13 * F31, F12 * F31 - F11 * F32
    C31, C32, C33 = F12 * F23 - F13 * F22, F13 * F21 - F11 * F23, F11 * F22 - F12 * F21
    J = F11 * C11 + F12 * C12 + F13 * C13
    return F11, F12, F13, F21, F22, F23, F31, F32, F33, C11, C12, C13, C21, C22, C23, C31, C32, C33, J


@njit(cache=True, inline="always", fastmath=_FM)
def _accumulate(s, u, v, n, bx, by, bz, s0, s1, s2, s3):
    """s + node n's contributions to H = du/dX, L = dv/dX (row-major), HG_c . u and HG_c . v
    (c-major): 42 sums."""
    ux, uy, uz = u[n, 0], u[n, 1], u[n, 2]
    vx, vy, vz = v[n, 0], v[n, 1], v[n, 2]
    return (s[0] + ux * bx, s[1] + ux * by, s[2] + ux * bz, s[3] + uy * bx, s[4] + uy * by, s[5] + uy * bz,
            s[6] + uz * bx, s[7] + uz * by, s[8] + uz * bz, s[9] + vx * bx, s[10] + vx * by, s[11] + vx * bz,
            s[12] + vy * bx, s[13] + vy * by, s[14] + vy * bz, s[15] + vz * bx, s[16] + vz * by, s[17] + vz * bz,
            s[18] + s0 * ux, s[19] + s0 * uy, s[20] + s0 * uz, s[21] + s1 * ux, s[22] + s1 * uy, s[23] + s1 * uz,
            s[24] + s2 * ux, s[25] + s2 * uy, s[26] + s2 * uz, s[27] + s3 * ux, s[28] + s3 * uy, s[29] + s3 * uz,
            s[30] + s0 * vx, s[31] + s0 * vy, s[32] + s0 * vz, s[33] + s1 * vx, s[34] + s1 * vy, s[35] + s1 * vz,
            s[36] + s2 * vx, s[37] + s2 * vy, s[38] + s2 * vz, s[39] + s3 * vx, s[40] + s3 * vy, s[41] + s3 * vz)


@njit(cache=True, inline="always", fastmath=_FM)
def h8_element(e, u, v, conn, B, V0, hX, k_hg, Le, mu, K, rho, cd, b1, b2, beta):
    """Stress and hourglass resultants of element e (scalar-in, scalar-out, inlined).

    Returns
    -------
    tuple of 25 floats: M_iJ (9, row-major, N/m: V0 P - k q hX), k q_ci (12, c-major, N),
    det F, strain energy (J), hourglass energy (J), viscous power (W) of the bulk viscosity and the
    stiffness-proportional damping sigma_d = beta (2 mu dev D + K tr D I) (and beta k dq/dt on the
    hourglass modes, as in 2D). All zero but det F when
    det F <= 0 (or NaN). Nodal forces follow from :func:`node_force`.
    """
    s = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
         0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    s = _accumulate(s, u, v, conn[e, 0], B[e, 0, 0], B[e, 1, 0], B[e, 2, 0], 1.0, 1.0, 1.0, -1.0)
    s = _accumulate(s, u, v, conn[e, 1], B[e, 0, 1], B[e, 1, 1], B[e, 2, 1], 1.0, -1.0, -1.0, 1.0)
    s = _accumulate(s, u, v, conn[e, 2], B[e, 0, 2], B[e, 1, 2], B[e, 2, 2], -1.0, -1.0, 1.0, -1.0)
    s = _accumulate(s, u, v, conn[e, 3], B[e, 0, 3], B[e, 1, 3], B[e, 2, 3], -1.0, 1.0, -1.0, 1.0)
    s = _accumulate(s, u, v, conn[e, 4], B[e, 0, 4], B[e, 1, 4], B[e, 2, 4], -1.0, -1.0, 1.0, 1.0)
    s = _accumulate(s, u, v, conn[e, 5], B[e, 0, 5], B[e, 1, 5], B[e, 2, 5], -1.0, 1.0, -1.0, -1.0)
    s = _accumulate(s, u, v, conn[e, 6], B[e, 0, 6], B[e, 1, 6], B[e, 2, 6], 1.0, 1.0, 1.0, 1.0)
    s = _accumulate(s, u, v, conn[e, 7], B[e, 0, 7], B[e, 1, 7], B[e, 2, 7], 1.0, -1.0, -1.0, -1.0)
    (H11, H12, H13, H21, H22, H23, H31, H32, H33, L11, L12, L13, L21, L22, L23, L31, L32, L33,
     a0x, a0y, a0z, a1x, a1y, a1z, a2x, a2y, a2z, a3x, a3y, a3z,
     w0x, w0y, w0z, w1x, w1y, w1z, w2x, w2y, w2z, w3x, w3y, w3z) = s
    (F11, F12, F13, F21, F22, F23, F31, F32, F33,
     C11, C12, C13, C21, C22, C23, C31, C32, C33, J) = _cofactor(H11, H12, H13, H21, H22, H23, H31, H32, H33)
    if not J > 0.0:
        return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                0.0, 0.0, 0.0, J, 0.0, 0.0, 0.0)
    c = inv_cbrt(J)
    jm23 = c * c
    iJ = 1.0 / J
    b11, b22, b33 = F11 * F11 + F12 * F12 + F13 * F13, F21 * F21 + F22 * F22 + F23 * F23, F31 * F31 + F32 * F32 + F33 * F33
    b12, b13, b23 = F11 * F21 + F12 * F22 + F13 * F23, F11 * F31 + F12 * F32 + F13 * F33, F21 * F31 + F22 * F32 + F23 * F33
    trb3 = (b11 + b22 + b33) * (1.0 / 3.0)
    # rate of deformation D = sym(Fdot F^-1), F^-1_kj = C_jk / J
    D11 = (L11 * C11 + L12 * C12 + L13 * C13) * iJ
    D22 = (L21 * C21 + L22 * C22 + L23 * C23) * iJ
    D33 = (L31 * C31 + L32 * C32 + L33 * C33) * iJ
    trD = D11 + D22 + D33
    Lc = Le[e]
    sig_v = rho * Lc * (b1 * cd - b2 * b2 * Lc * min(0.0, trD)) * trD
    p = K * J * (J - 1.0) + J * sig_v
    mj = mu * jm23
    t11, t22, t33 = mj * (b11 - trb3) + p, mj * (b22 - trb3) + p, mj * (b33 - trb3) + p
    t12, t13, t23 = mj * b12, mj * b13, mj * b23
    power = sig_v * trD * J * V0[e]
    if beta != 0.0:         # Kelvin-Voigt damping, Cauchy sigma_d = beta (2 mu dev D + K tr D I)
        D12 = 0.5 * ((L11 * C21 + L12 * C22 + L13 * C23) + (L21 * C11 + L22 * C12 + L23 * C13)) * iJ
        D13 = 0.5 * ((L11 * C31 + L12 * C32 + L13 * C33) + (L31 * C11 + L32 * C12 + L33 * C13)) * iJ
        D23 = 0.5 * ((L21 * C31 + L22 * C32 + L23 * C33) + (L31 * C21 + L32 * C22 + L33 * C23)) * iJ
        sv = beta * (K - 2.0 * mu / 3.0) * trD
        s11, s22, s33 = beta * 2.0 * mu * D11 + sv, beta * 2.0 * mu * D22 + sv, beta * 2.0 * mu * D33 + sv
        s12, s13, s23 = beta * 2.0 * mu * D12, beta * 2.0 * mu * D13, beta * 2.0 * mu * D23
        t11 += J * s11; t22 += J * s22; t33 += J * s33                     # noqa: E702
        t12 += J * s12; t13 += J * s13; t23 += J * s23                     # noqa: E702
        power += (s11 * D11 + s22 * D22 + s33 * D33 + 2.0 * (s12 * D12 + s13 * D13 + s23 * D23)) * J * V0[e]
    w = V0[e] * iJ                                     # V0 P = V0 tau C / J
    P11, P12, P13 = (t11 * C11 + t12 * C21 + t13 * C31) * w, (t11 * C12 + t12 * C22 + t13 * C32) * w, (t11 * C13 + t12 * C23 + t13 * C33) * w
    P21, P22, P23 = (t12 * C11 + t22 * C21 + t23 * C31) * w, (t12 * C12 + t22 * C22 + t23 * C32) * w, (t12 * C13 + t22 * C23 + t23 * C33) * w
    P31, P32, P33 = (t13 * C11 + t23 * C21 + t33 * C31) * w, (t13 * C12 + t23 * C22 + t33 * C32) * w, (t13 * C13 + t23 * C23 + t33 * C33) * w
    kh = k_hg[e]
    h0x, h0y, h0z, h1x, h1y, h1z = hX[e, 0, 0], hX[e, 0, 1], hX[e, 0, 2], hX[e, 1, 0], hX[e, 1, 1], hX[e, 1, 2]
    h2x, h2y, h2z, h3x, h3y, h3z = hX[e, 2, 0], hX[e, 2, 1], hX[e, 2, 2], hX[e, 3, 0], hX[e, 3, 1], hX[e, 3, 2]
    q0x, q0y, q0z = a0x - (h0x * H11 + h0y * H12 + h0z * H13), a0y - (h0x * H21 + h0y * H22 + h0z * H23), a0z - (h0x * H31 + h0y * H32 + h0z * H33)
    q1x, q1y, q1z = a1x - (h1x * H11 + h1y * H12 + h1z * H13), a1y - (h1x * H21 + h1y * H22 + h1z * H23), a1z - (h1x * H31 + h1y * H32 + h1z * H33)
    q2x, q2y, q2z = a2x - (h2x * H11 + h2y * H12 + h2z * H13), a2y - (h2x * H21 + h2y * H22 + h2z * H23), a2z - (h2x * H31 + h2y * H32 + h2z * H33)
    q3x, q3y, q3z = a3x - (h3x * H11 + h3y * H12 + h3z * H13), a3y - (h3x * H21 + h3y * H22 + h3z * H23), a3z - (h3x * H31 + h3y * H32 + h3z * H33)
    e_hg = 0.5 * kh * (q0x * q0x + q0y * q0y + q0z * q0z + q1x * q1x + q1y * q1y + q1z * q1z
                       + q2x * q2x + q2y * q2y + q2z * q2z + q3x * q3x + q3y * q3y + q3z * q3z)
    if beta != 0.0:         # the same Kelvin-Voigt damping on the hourglass modes: q += beta dq/dt
        w0x, w0y, w0z = w0x - (h0x * L11 + h0y * L12 + h0z * L13), w0y - (h0x * L21 + h0y * L22 + h0z * L23), w0z - (h0x * L31 + h0y * L32 + h0z * L33)
        w1x, w1y, w1z = w1x - (h1x * L11 + h1y * L12 + h1z * L13), w1y - (h1x * L21 + h1y * L22 + h1z * L23), w1z - (h1x * L31 + h1y * L32 + h1z * L33)
        w2x, w2y, w2z = w2x - (h2x * L11 + h2y * L12 + h2z * L13), w2y - (h2x * L21 + h2y * L22 + h2z * L23), w2z - (h2x * L31 + h2y * L32 + h2z * L33)
        w3x, w3y, w3z = w3x - (h3x * L11 + h3y * L12 + h3z * L13), w3y - (h3x * L21 + h3y * L22 + h3z * L23), w3z - (h3x * L31 + h3y * L32 + h3z * L33)
        power += beta * kh * (w0x * w0x + w0y * w0y + w0z * w0z + w1x * w1x + w1y * w1y + w1z * w1z
                              + w2x * w2x + w2y * w2y + w2z * w2z + w3x * w3x + w3y * w3y + w3z * w3z)
        q0x, q0y, q0z, q1x, q1y, q1z = q0x + beta * w0x, q0y + beta * w0y, q0z + beta * w0z, q1x + beta * w1x, q1y + beta * w1y, q1z + beta * w1z
        q2x, q2y, q2z, q3x, q3y, q3z = q2x + beta * w2x, q2y + beta * w2y, q2z + beta * w2z, q3x + beta * w3x, q3y + beta * w3y, q3z + beta * w3z
    q0x, q0y, q0z, q1x, q1y, q1z = kh * q0x, kh * q0y, kh * q0z, kh * q1x, kh * q1y, kh * q1z
    q2x, q2y, q2z, q3x, q3y, q3z = kh * q2x, kh * q2y, kh * q2z, kh * q3x, kh * q3y, kh * q3z
    psi = V0[e] * (0.5 * mu * (jm23 * 3.0 * trb3 - 3.0) + 0.5 * K * (J - 1.0) * (J - 1.0))
    return (P11 - (q0x * h0x + q1x * h1x + q2x * h2x + q3x * h3x), P12 - (q0x * h0y + q1x * h1y + q2x * h2y + q3x * h3y),
            P13 - (q0x * h0z + q1x * h1z + q2x * h2z + q3x * h3z), P21 - (q0y * h0x + q1y * h1x + q2y * h2x + q3y * h3x),
            P22 - (q0y * h0y + q1y * h1y + q2y * h2y + q3y * h3y), P23 - (q0y * h0z + q1y * h1z + q2y * h2z + q3y * h3z),
            P31 - (q0z * h0x + q1z * h1x + q2z * h2x + q3z * h3x), P32 - (q0z * h0y + q1z * h1y + q2z * h2y + q3z * h3y),
            P33 - (q0z * h0z + q1z * h1z + q2z * h2z + q3z * h3z),
            q0x, q0y, q0z, q1x, q1y, q1z, q2x, q2y, q2z, q3x, q3y, q3z, J, psi, e_hg, power)


@njit(cache=True, inline="always", fastmath=_FM)
def node_force(e, a, B, r, s0, s1, s2, s3):
    """Force (N) on local node a of element e from the resultants ``r`` of :func:`h8_element`;
    s0..s3 = HG[:, a] (passed as literals so that the compiler folds them)."""
    bx, by, bz = B[e, 0, a], B[e, 1, a], B[e, 2, a]
    fx = r[0] * bx + r[1] * by + r[2] * bz + (s0 * r[9] + s1 * r[12] + s2 * r[15] + s3 * r[18])
    fy = r[3] * bx + r[4] * by + r[5] * bz + (s0 * r[10] + s1 * r[13] + s2 * r[16] + s3 * r[19])
    fz = r[6] * bx + r[7] * by + r[8] * bz + (s0 * r[11] + s1 * r[14] + s2 * r[17] + s3 * r[20])
    return fx, fy, fz


CHUNK = 256         # elements per call of :func:`element_block`


@njit(cache=True, fastmath=_FM)
def element_block(e0, e1, u, v, conn, B, V0, hX, k_hg, Le, mu, K, rho, cd, b1, b2, beta, dt, with_energy,
                  fe, offset, J_el, e_strain, e_hg, e_vd):
    """Elements e0 <= e < e1 into ``fe[e - offset]`` (8, 3) (N); fills ``J_el[e]``, ``e_strain[e]``,
    ``e_hg[e]`` (when ``with_energy``), accumulates ``e_vd[e]`` += viscous work (J).

    Both assemblies call this one compiled function, so their element forces are the same bits.
    """
    for e in range(e0, e1):
        r = h8_element(e, u, v, conn, B, V0, hX, k_hg, Le, mu, K, rho, cd, b1, b2, beta)
        k = e - offset
        fe[k, 0, 0], fe[k, 0, 1], fe[k, 0, 2] = node_force(e, 0, B, r, 1.0, 1.0, 1.0, -1.0)
        fe[k, 1, 0], fe[k, 1, 1], fe[k, 1, 2] = node_force(e, 1, B, r, 1.0, -1.0, -1.0, 1.0)
        fe[k, 2, 0], fe[k, 2, 1], fe[k, 2, 2] = node_force(e, 2, B, r, -1.0, -1.0, 1.0, -1.0)
        fe[k, 3, 0], fe[k, 3, 1], fe[k, 3, 2] = node_force(e, 3, B, r, -1.0, 1.0, -1.0, 1.0)
        fe[k, 4, 0], fe[k, 4, 1], fe[k, 4, 2] = node_force(e, 4, B, r, -1.0, -1.0, 1.0, 1.0)
        fe[k, 5, 0], fe[k, 5, 1], fe[k, 5, 2] = node_force(e, 5, B, r, -1.0, 1.0, -1.0, -1.0)
        fe[k, 6, 0], fe[k, 6, 1], fe[k, 6, 2] = node_force(e, 6, B, r, 1.0, 1.0, 1.0, 1.0)
        fe[k, 7, 0], fe[k, 7, 1], fe[k, 7, 2] = node_force(e, 7, B, r, 1.0, -1.0, -1.0, -1.0)
        J_el[e] = r[21]
        e_vd[e] += r[24] * dt
        if with_energy:
            e_strain[e] = r[22]
            e_hg[e] = r[23]


@njit(cache=True, parallel=True)
def element_forces(u, v, conn, B, V0, hX, k_hg, Le, mu, K, rho, cd, b1, b2, beta, dt, with_energy,
                   fe, J_el, e_strain, e_hg, e_vd):
    """Parallel element pass (chunks of :data:`CHUNK` elements).

    Parameters
    ----------
    u, v : (n_nodes, 3) float64
        Displacements u_n (m) and velocities v_{n-1/2} (m/s).
    conn : (n_el, 8) int64; B : (n_el, 3, 8); V0, k_hg, Le : (n_el,); hX : (n_el, 4, 3)
        Connectivity, uniform gradients (1/m), volumes (m^3), hourglass stiffness (N/m),
        characteristic lengths (m), hourglass projections of the reference positions (m).
    mu, K, rho, cd, b1, b2, beta, dt : float
        Moduli (Pa), density (kg/m^3), dilatational speed (m/s), bulk viscosity (1),
        stiffness-proportional damping time (s), step (s).

    Fills ``fe`` (n_el, 8, 3) element nodal forces (N), ``J_el`` (n_el,) det F and, when
    ``with_energy``, ``e_strain``/``e_hg`` (n_el,) (J); accumulates ``e_vd`` += viscous work (J).
    """
    ne = conn.shape[0]
    for c in prange((ne + CHUNK - 1) // CHUNK):
        element_block(c * CHUNK, min(ne, (c + 1) * CHUNK), u, v, conn, B, V0, hX, k_hg, Le, mu, K, rho, cd,
                      b1, b2, beta, dt, with_energy, fe, 0, J_el, e_strain, e_hg, e_vd)


@njit(cache=True)
def element_forces_scatter(u, v, conn, B, V0, hX, k_hg, Le, mu, K, rho, cd, b1, b2, beta, dt, with_energy,
                           f_int, J_el, e_strain, e_hg, e_vd):
    """Serial twin of :func:`element_forces` + gather: each chunk's element forces go through a
    small buffer and are scattered into ``f_int`` (n_nodes, 3), zeroed first, in ascending element
    order (bit-identical to the gather)."""
    f_int[:] = 0.0
    ne = conn.shape[0]
    buf = np.empty((CHUNK, 8, 3))
    for e0 in range(0, ne, CHUNK):
        e1 = min(ne, e0 + CHUNK)
        element_block(e0, e1, u, v, conn, B, V0, hX, k_hg, Le, mu, K, rho, cd, b1, b2, beta, dt, with_energy,
                      buf, e0, J_el, e_strain, e_hg, e_vd)
        for e in range(e0, e1):
            for a in range(8):
                n = conn[e, a]
                f_int[n, 0] += buf[e - e0, a, 0]
                f_int[n, 1] += buf[e - e0, a, 1]
                f_int[n, 2] += buf[e - e0, a, 2]


def internal_forces_reference(u, v, conn, B, V0, hX, k_hg, Le, material, cd, b1, b2, beta=0.0):
    """Slow, obviously correct NumPy twin of the kernels: nodal forces (n_nodes, 3) in N.

    Per element: F = I + sum_A u_A B_A^T, P = tau F^-T from the pointwise
    :class:`~detachwave.material.NeoHookean` law plus the Cauchy viscous stress
    (sigma_v I + beta (2 mu dev D + K tr D I), D = sym(Fdot F^-1)) pulled back with J F^-T, and the
    FB hourglass force k gamma_c (gamma_c . (u + beta v)) with gamma_cA = HG_cA - hX_cJ B_JA.
    """
    mu, K, rho = material.shear_modulus, material.bulk_modulus, material.density
    ue, ve = u[conn], v[conn]                                    # (ne, 8, 3)
    F = np.eye(3) + np.einsum("eai,eja->eij", ue, B)
    Fdot = np.einsum("eai,eja->eij", ve, B)
    P = np.empty_like(F)
    for e in range(conn.shape[0]):
        J = np.linalg.det(F[e])
        Finv = np.linalg.inv(F[e])
        D = 0.5 * (Fdot[e] @ Finv + (Fdot[e] @ Finv).T)
        trD = np.trace(D)
        sig_v = rho * Le[e] * (b1 * cd - b2 * b2 * Le[e] * min(0.0, trD)) * trD
        sig_d = beta * (2 * mu * (D - trD / 3 * np.eye(3)) + K * trD * np.eye(3))
        P[e] = material.first_piola(F[e]) + J * (sig_v * np.eye(3) + sig_d) @ Finv.T
    gamma = HG[None] - np.einsum("ecj,eja->eca", hX, B)          # (ne, 4, 8)
    q = np.einsum("eca,eai->eci", gamma, ue) + beta * np.einsum("eca,eai->eci", gamma, ve)
    fe = V0[:, None, None] * np.einsum("eij,eja->eai", P, B) + \
        k_hg[:, None, None] * np.einsum("eca,eci->eai", gamma, q)
    f = np.zeros_like(u)
    np.add.at(f, conn, fe)
    return f

r"""Compiled 3D H8 kernels: one-point integration with the Flanagan-Belytschko uniform gradient,
total Lagrangian, compressible Neo-Hookean, Mooney-Rivlin or Yeoh rubber (Abaqus form,
:mod:`detachwave.kernels.hyperelastic`), stiffness hourglass control, bulk viscosity.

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

This module holds what is H8 about the element (as :mod:`detachwave.kernels.q4` for Q4): the
packed geometry (:func:`pack`, the blocked layout of :mod:`detachwave.kernels.blocks`), the element
arithmetic (:func:`h8_element`, :func:`h8_element_prony`), the loads of an element's inputs from
the block buffers and the Prony energy shift. The element
passes (blocks, exact redo, serial scatter and parallel pass + node gather, bit-identical) are the
shared ones of :mod:`detachwave.kernels.elements`. The NumPy twin is
:func:`internal_forces_reference`.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from detachwave.kernels import hyperelastic as hk
from detachwave.kernels import viscoelastic as ve
from detachwave.kernels.blocks import NB, RS, inv_cbrt, inv_cbrt_poly, to_blocks

XI = np.array([-1.0, 1.0, 1.0, -1.0, -1.0, 1.0, 1.0, -1.0])
ETA = np.array([-1.0, -1.0, 1.0, 1.0, -1.0, -1.0, 1.0, 1.0])
ZETA = np.array([-1.0, -1.0, -1.0, -1.0, 1.0, 1.0, 1.0, 1.0])
HG = np.stack([ETA * ZETA, ZETA * XI, XI * ETA, XI * ETA * ZETA])      # (4, 8)
# FMA contraction only (no reassociation), and no Python division-by-zero checks (error_model
# "numpy"): the element loop vectorizes (SIMD across elements), and the serial and the parallel
# assembly call the same compiled block, so their element forces are the same bits
_FM = {"contract"}

NPE, DIM = 8, 3     # nodes per element, components per node
# rows of the packed element data (see :func:`pack`)
G_B, G_HX, G_V0, G_KHG, G_LE = 0, 24, 36, 37, 38
N_GEO = 39
N_NOD = 48          # rows of the gathered nodal values: u_Ai at 3 A + i, v_Ai at 24 + 3 A + i
N_VIS = 21          # the generalized viscous stress kept per element: V_iJ (3 i + J), d_ci (9 + 3 c + i)
N_OUT = 24 + 5 + N_VIS  # h8_element's values: forces (24), J, psi, psi_hg, power, work, viscous stress
# Software prefetch of the block data (the element loop reads 60 rows at once, more streams than
# the hardware prefetcher follows): per element of the current block, PF_GEO cache lines of the
# next block's geo (in the gather) and PF_VIS lines of the vis of the block after it (in the
# scatter or copy loop), which spreads the memory traffic over the block's passes.
PF_GEO = (N_GEO * RS + 8 * NB - 1) // (8 * NB)
PF_VIS = (N_VIS * RS + 8 * NB - 1) // (8 * NB)


def pack(elements, B, hX, volume, k_hg, length):
    """The kernels' element layout: blocks of :data:`NB` elements, each block a structure of
    arrays, flattened (``geo[(c N_GEO + row) RS + k]`` for element c NB + k; flat 1D buffers with
    compile-time row offsets are what lets the compiler vectorize the element loop).

    Returns ``conn`` (n_el, 8) uint32 and ``geo`` (n_blocks N_GEO RS,) float64 with rows
    ``G_B + 8 J + A`` = B[e, J, A] (1/m), ``G_HX + 3 c + J`` = hX[e, c, J] (m), ``G_V0`` volume
    (m^3), ``G_KHG`` hourglass stiffness (N/m), ``G_LE`` characteristic length (m); the padding is
    zeros.
    """
    ne = elements.shape[0]
    if elements.size and elements.max() >= 2 ** 32:
        raise ValueError("more than 2^32 nodes")
    rows = np.zeros((N_GEO, ne))
    rows[G_B:G_B + 24] = B.reshape(ne, 24).T
    rows[G_HX:G_HX + 12] = hX.reshape(ne, 12).T
    rows[G_V0], rows[G_KHG], rows[G_LE] = volume, k_hg, length
    return np.ascontiguousarray(elements, dtype=np.uint32), to_blocks(rows.T)


@njit(cache=True, inline="always", fastmath=_FM)
def _hg_modes(x0, x1, x2, x3, x4, x5, x6, x7):
    """sum_A HG[c, A] x_A for c = 0..3: opposite corners (0, 6), (1, 7), (2, 4), (3, 5) carry the
    same sign in the three even modes and opposite signs in the odd one (18 additions)."""
    s06, s17, s24, s35 = x0 + x6, x1 + x7, x2 + x4, x3 + x5
    p, m = s06 + s17, s06 - s17
    r, t = s24 + s35, s24 - s35
    return p - r, m - t, m + t, ((x1 - x7) - (x0 - x6)) + ((x3 - x5) - (x2 - x4))


@njit(cache=True, inline="always", fastmath=_FM)
def _hg_nodes(Q0, Q1, Q2, Q3):
    """sum_c HG[c, A] Q_c for the 8 nodes A (the transpose of :func:`_hg_modes`)."""
    s, t = Q0 + Q1, Q0 - Q1
    E0, E1, E2, E3 = s + Q2, t - Q2, Q2 - s, -(t + Q2)
    return E0 - Q3, E1 + Q3, E2 - Q3, E3 + Q3, E2 + Q3, E3 - Q3, E0 + Q3, E1 - Q3


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _gradients(x, b):
    """The gradient G_iJ = x_Ai B_JA (9, row-major) and the hourglass sums a_ci = HG_cA x_Ai (12,
    c-major) of the nodal values ``x`` = (x0x, x0y, x0z, ..., x7z): 21 values."""
    (x0x, x0y, x0z, x1x, x1y, x1z, x2x, x2y, x2z, x3x, x3y, x3z,
     x4x, x4y, x4z, x5x, x5y, x5z, x6x, x6y, x6z, x7x, x7y, x7z) = x
    (bx0, bx1, bx2, bx3, bx4, bx5, bx6, bx7, by0, by1, by2, by3, by4, by5, by6, by7,
     bz0, bz1, bz2, bz3, bz4, bz5, bz6, bz7) = b
    G11 = x0x * bx0 + x1x * bx1 + x2x * bx2 + x3x * bx3 + x4x * bx4 + x5x * bx5 + x6x * bx6 + x7x * bx7
    G12 = x0x * by0 + x1x * by1 + x2x * by2 + x3x * by3 + x4x * by4 + x5x * by5 + x6x * by6 + x7x * by7
    G13 = x0x * bz0 + x1x * bz1 + x2x * bz2 + x3x * bz3 + x4x * bz4 + x5x * bz5 + x6x * bz6 + x7x * bz7
    G21 = x0y * bx0 + x1y * bx1 + x2y * bx2 + x3y * bx3 + x4y * bx4 + x5y * bx5 + x6y * bx6 + x7y * bx7
    G22 = x0y * by0 + x1y * by1 + x2y * by2 + x3y * by3 + x4y * by4 + x5y * by5 + x6y * by6 + x7y * by7
    G23 = x0y * bz0 + x1y * bz1 + x2y * bz2 + x3y * bz3 + x4y * bz4 + x5y * bz5 + x6y * bz6 + x7y * bz7
    G31 = x0z * bx0 + x1z * bx1 + x2z * bx2 + x3z * bx3 + x4z * bx4 + x5z * bx5 + x6z * bx6 + x7z * bx7
    G32 = x0z * by0 + x1z * by1 + x2z * by2 + x3z * by3 + x4z * by4 + x5z * by5 + x6z * by6 + x7z * by7
    G33 = x0z * bz0 + x1z * bz1 + x2z * bz2 + x3z * bz3 + x4z * bz4 + x5z * bz5 + x6z * bz6 + x7z * bz7
    a0x, a1x, a2x, a3x = _hg_modes(x0x, x1x, x2x, x3x, x4x, x5x, x6x, x7x)
    a0y, a1y, a2y, a3y = _hg_modes(x0y, x1y, x2y, x3y, x4y, x5y, x6y, x7y)
    a0z, a1z, a2z, a3z = _hg_modes(x0z, x1z, x2z, x3z, x4z, x5z, x6z, x7z)
    return (G11, G12, G13, G21, G22, G23, G31, G32, G33,
            a0x, a0y, a0z, a1x, a1y, a1z, a2x, a2y, a2z, a3x, a3y, a3z)


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _material(gu, gv, hx, V0, kh, Lc, mat, prev, exact, law):
    """Stress and hourglass resultants of one element from :func:`_gradients` of u (``gu``: H and
    the sums HG u) and of v (``gv``: L and HG v); arguments as in :func:`h8_element`.

    Returns 47 floats: M = V0 P - Q hX (9, row-major, N m), Q = k (q + td dq/dt) (12, c-major, N)
    (the nodal forces are f_Ai = M_iJ B_JA + HG_cA Q_ci, :func:`_node_forces`) and the values 25..50
    of :func:`h8_element`.
    """
    H11, H12, H13, H21, H22, H23, H31, H32, H33, a0x, a0y, a0z, a1x, a1y, a1z, a2x, a2y, a2z, a3x, a3y, a3z = gu
    L11, L12, L13, L21, L22, L23, L31, L32, L33, g0x, g0y, g0z, g1x, g1y, g1z, g2x, g2y, g2z, g3x, g3y, g3z = gv
    h0x, h0y, h0z, h1x, h1y, h1z, h2x, h2y, h2z, h3x, h3y, h3z = hx
    mu, K, rho, cd, b1, b2, td = mat[0], mat[1], mat[2], mat[3], mat[4], mat[5], mat[6]
    (p11, p12, p13, p21, p22, p23, p31, p32, p33,
     r0x, r0y, r0z, r1x, r1y, r1z, r2x, r2y, r2z, r3x, r3y, r3z) = prev
    # F = I + H, its cofactor C = J F^-T (row-major), J = det F
    F11, F22, F33 = 1.0 + H11, 1.0 + H22, 1.0 + H33
    C11, C12, C13 = F22 * F33 - H23 * H32, H23 * H31 - H21 * F33, H21 * H32 - F22 * H31
    C21, C22, C23 = H13 * H32 - H12 * F33, F11 * F33 - H13 * H31, H12 * H31 - F11 * H32
    C31, C32, C33 = H12 * H23 - H13 * F22, H13 * H21 - F11 * H23, F11 * F22 - H12 * H21
    J = F11 * C11 + H12 * C12 + H13 * C13
    if exact:
        if not J > 0.0:
            z = 0.0
            return (z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, J,
                    z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z, z)
        c = inv_cbrt(J)
    else:
        c = inv_cbrt_poly(J)
    # hourglass modes q_ci = HG_cA u_Ai - hX_cJ H_iJ and their rates w_ci (the same with v, L)
    q0x = a0x - (h0x * H11 + h0y * H12 + h0z * H13)
    q0y = a0y - (h0x * H21 + h0y * H22 + h0z * H23)
    q0z = a0z - (h0x * H31 + h0y * H32 + h0z * H33)
    q1x = a1x - (h1x * H11 + h1y * H12 + h1z * H13)
    q1y = a1y - (h1x * H21 + h1y * H22 + h1z * H23)
    q1z = a1z - (h1x * H31 + h1y * H32 + h1z * H33)
    q2x = a2x - (h2x * H11 + h2y * H12 + h2z * H13)
    q2y = a2y - (h2x * H21 + h2y * H22 + h2z * H23)
    q2z = a2z - (h2x * H31 + h2y * H32 + h2z * H33)
    q3x = a3x - (h3x * H11 + h3y * H12 + h3z * H13)
    q3y = a3y - (h3x * H21 + h3y * H22 + h3z * H23)
    q3z = a3z - (h3x * H31 + h3y * H32 + h3z * H33)
    w0x = g0x - (h0x * L11 + h0y * L12 + h0z * L13)
    w0y = g0y - (h0x * L21 + h0y * L22 + h0z * L23)
    w0z = g0z - (h0x * L31 + h0y * L32 + h0z * L33)
    w1x = g1x - (h1x * L11 + h1y * L12 + h1z * L13)
    w1y = g1y - (h1x * L21 + h1y * L22 + h1z * L23)
    w1z = g1z - (h1x * L31 + h1y * L32 + h1z * L33)
    w2x = g2x - (h2x * L11 + h2y * L12 + h2z * L13)
    w2y = g2y - (h2x * L21 + h2y * L22 + h2z * L23)
    w2z = g2z - (h2x * L31 + h2y * L32 + h2z * L33)
    w3x = g3x - (h3x * L11 + h3y * L12 + h3z * L13)
    w3y = g3y - (h3x * L21 + h3y * L22 + h3z * L23)
    w3z = g3z - (h3x * L31 + h3y * L32 + h3z * L33)
    e_hg = 0.5 * kh * (q0x * q0x + q0y * q0y + q0z * q0z + q1x * q1x + q1y * q1y + q1z * q1z
                       + q2x * q2x + q2y * q2y + q2z * q2z + q3x * q3x + q3y * q3y + q3z * q3z)
    kb = kh * td          # Kelvin-Voigt damping on the hourglass modes: k (q + td dq/dt)
    d0x, d0y, d0z, d1x, d1y, d1z = kb * w0x, kb * w0y, kb * w0z, kb * w1x, kb * w1y, kb * w1z
    d2x, d2y, d2z, d3x, d3y, d3z = kb * w2x, kb * w2y, kb * w2z, kb * w3x, kb * w3y, kb * w3z
    # power and booked work of the hourglass damping: d . w, (d + d_prev) . w
    power = (d0x * w0x + d0y * w0y + d0z * w0z + d1x * w1x + d1y * w1y + d1z * w1z
             + d2x * w2x + d2y * w2y + d2z * w2z + d3x * w3x + d3y * w3y + d3z * w3z)
    work = ((d0x + r0x) * w0x + (d0y + r0y) * w0y + (d0z + r0z) * w0z
            + (d1x + r1x) * w1x + (d1y + r1y) * w1y + (d1z + r1z) * w1z
            + (d2x + r2x) * w2x + (d2y + r2y) * w2y + (d2z + r2z) * w2z
            + (d3x + r3x) * w3x + (d3y + r3y) * w3y + (d3z + r3z) * w3z)
    Q0x, Q0y, Q0z = kh * q0x + d0x, kh * q0y + d0y, kh * q0z + d0z
    Q1x, Q1y, Q1z = kh * q1x + d1x, kh * q1y + d1y, kh * q1z + d1z
    Q2x, Q2y, Q2z = kh * q2x + d2x, kh * q2y + d2y, kh * q2z + d2z
    Q3x, Q3y, Q3z = kh * q3x + d3x, kh * q3y + d3y, kh * q3z + d3z
    jm23 = c * c
    iJ = 1.0 / J
    b11 = F11 * F11 + H12 * H12 + H13 * H13
    b22 = H21 * H21 + F22 * F22 + H23 * H23
    b33 = H31 * H31 + H32 * H32 + F33 * F33
    b12 = F11 * H21 + H12 * F22 + H13 * H23
    b13 = F11 * H31 + H12 * H32 + H13 * F33
    b23 = H21 * H31 + F22 * H32 + H23 * F33
    trb3 = (b11 + b22 + b33) * (1.0 / 3.0)
    # rate of deformation D = sym(Fdot F^-1), F^-1_kj = C_jk / J
    D11 = (L11 * C11 + L12 * C12 + L13 * C13) * iJ
    D22 = (L21 * C21 + L22 * C22 + L23 * C23) * iJ
    D33 = (L31 * C31 + L32 * C32 + L33 * C33) * iJ
    D12 = 0.5 * ((L11 * C21 + L12 * C22 + L13 * C23) + (L21 * C11 + L22 * C12 + L23 * C13)) * iJ
    D13 = 0.5 * ((L11 * C31 + L12 * C32 + L13 * C33) + (L31 * C11 + L32 * C12 + L33 * C13)) * iJ
    D23 = 0.5 * ((L21 * C31 + L22 * C32 + L23 * C33) + (L31 * C21 + L32 * C22 + L33 * C23)) * iJ
    trD = D11 + D22 + D33
    # bulk viscosity (Cauchy): sigma_v = rho L (b1 cd - b2^2 L min(0, tr D)) tr D, and the
    # Kelvin-Voigt damping sigma_d = td (2 mu dev D + K tr D I)
    sig_v = rho * Lc * (b1 * cd - b2 * b2 * Lc * min(0.0, trD)) * trD
    bm = td * 2.0 * mu
    sv = sig_v + td * (K - 2.0 * mu / 3.0) * trD
    s11, s22, s33 = bm * D11 + sv, bm * D22 + sv, bm * D33 + sv
    s12, s13, s23 = bm * D12, bm * D13, bm * D23
    power += (s11 * D11 + s22 * D22 + s33 * D33 + 2.0 * (s12 * D12 + s13 * D13 + s23 * D23)) * J * V0
    # V = V0 P_v = V0 tau_v F^-T = V0 sigma_visc C (tau_v = J sigma_visc): kept apart to book its work
    V11 = (s11 * C11 + s12 * C21 + s13 * C31) * V0
    V12 = (s11 * C12 + s12 * C22 + s13 * C32) * V0
    V13 = (s11 * C13 + s12 * C23 + s13 * C33) * V0
    V21 = (s12 * C11 + s22 * C21 + s23 * C31) * V0
    V22 = (s12 * C12 + s22 * C22 + s23 * C32) * V0
    V23 = (s12 * C13 + s22 * C23 + s23 * C33) * V0
    V31 = (s13 * C11 + s23 * C21 + s33 * C31) * V0
    V32 = (s13 * C12 + s23 * C22 + s33 * C32) * V0
    V33 = (s13 * C13 + s23 * C23 + s33 * C33) * V0
    # work of this step's and the previous step's viscous nodal forces on v_{n-1/2}:
    # f_v . v = V : L + d . w
    work += ((V11 + p11) * L11 + (V12 + p12) * L12 + (V13 + p13) * L13
             + (V21 + p21) * L21 + (V22 + p22) * L22 + (V23 + p23) * L23
             + (V31 + p31) * L31 + (V32 + p32) * L32 + (V33 + p33) * L33)
    # elastic Kirchhoff stress tau (Neo-Hookean: mu dev(J^-2/3 b) + K J (J - 1) I), V0 P_e = V0 tau C / J
    w = V0 * iJ
    if law == hk.NEO_HOOKEAN:               # the inline Neo-Hookean stress (its bits)
        mj = mu * jm23
        pe = K * J * (J - 1.0)
        t11, t22, t33 = mj * (b11 - trb3) + pe, mj * (b22 - trb3) + pe, mj * (b33 - trb3) + pe
        t12, t13, t23 = mj * b12, mj * b13, mj * b23
        psi = V0 * (0.5 * mu * (jm23 * 3.0 * trb3 - 3.0) + 0.5 * K * (J - 1.0) * (J - 1.0))
    else:                                   # Mooney-Rivlin, Yeoh (Abaqus form)
        t11, t22, t33, t12, t13, t23, psi_e = hk.kirchhoff_3d(law, (mat[7], mat[8], mat[9], mat[10], K),
                                                              J, c, b11, b22, b33, b12, b13, b23)
        psi = V0 * psi_e
    # M = V0 P - Q hX (the hourglass force folded into the stress term)
    M11 = ((t11 * C11 + t12 * C21 + t13 * C31) * w + V11) - (Q0x * h0x + Q1x * h1x + Q2x * h2x + Q3x * h3x)
    M12 = ((t11 * C12 + t12 * C22 + t13 * C32) * w + V12) - (Q0x * h0y + Q1x * h1y + Q2x * h2y + Q3x * h3y)
    M13 = ((t11 * C13 + t12 * C23 + t13 * C33) * w + V13) - (Q0x * h0z + Q1x * h1z + Q2x * h2z + Q3x * h3z)
    M21 = ((t12 * C11 + t22 * C21 + t23 * C31) * w + V21) - (Q0y * h0x + Q1y * h1x + Q2y * h2x + Q3y * h3x)
    M22 = ((t12 * C12 + t22 * C22 + t23 * C32) * w + V22) - (Q0y * h0y + Q1y * h1y + Q2y * h2y + Q3y * h3y)
    M23 = ((t12 * C13 + t22 * C23 + t23 * C33) * w + V23) - (Q0y * h0z + Q1y * h1z + Q2y * h2z + Q3y * h3z)
    M31 = ((t13 * C11 + t23 * C21 + t33 * C31) * w + V31) - (Q0z * h0x + Q1z * h1x + Q2z * h2x + Q3z * h3x)
    M32 = ((t13 * C12 + t23 * C22 + t33 * C32) * w + V32) - (Q0z * h0y + Q1z * h1y + Q2z * h2y + Q3z * h3y)
    M33 = ((t13 * C13 + t23 * C23 + t33 * C33) * w + V33) - (Q0z * h0z + Q1z * h1z + Q2z * h2z + Q3z * h3z)
    return (M11, M12, M13, M21, M22, M23, M31, M32, M33,
            Q0x, Q0y, Q0z, Q1x, Q1y, Q1z, Q2x, Q2y, Q2z, Q3x, Q3y, Q3z,
            J, psi, e_hg, power, work, V11, V12, V13, V21, V22, V23, V31, V32, V33,
            d0x, d0y, d0z, d1x, d1y, d1z, d2x, d2y, d2z, d3x, d3y, d3z)


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _node_forces(mq, b):
    """Nodal forces f_Ai = M_iJ B_JA + HG_cA Q_ci (24, N) from ``mq`` = (M (9), Q (12), ...) of
    :func:`_material` and B."""
    M11, M12, M13, M21, M22, M23, M31, M32, M33 = mq[0], mq[1], mq[2], mq[3], mq[4], mq[5], mq[6], mq[7], mq[8]
    Q0x, Q0y, Q0z, Q1x, Q1y, Q1z = mq[9], mq[10], mq[11], mq[12], mq[13], mq[14]
    Q2x, Q2y, Q2z, Q3x, Q3y, Q3z = mq[15], mq[16], mq[17], mq[18], mq[19], mq[20]
    (bx0, bx1, bx2, bx3, bx4, bx5, bx6, bx7, by0, by1, by2, by3, by4, by5, by6, by7,
     bz0, bz1, bz2, bz3, bz4, bz5, bz6, bz7) = b
    gx0, gx1, gx2, gx3, gx4, gx5, gx6, gx7 = _hg_nodes(Q0x, Q1x, Q2x, Q3x)
    gy0, gy1, gy2, gy3, gy4, gy5, gy6, gy7 = _hg_nodes(Q0y, Q1y, Q2y, Q3y)
    gz0, gz1, gz2, gz3, gz4, gz5, gz6, gz7 = _hg_nodes(Q0z, Q1z, Q2z, Q3z)
    return (M11 * bx0 + M12 * by0 + M13 * bz0 + gx0, M21 * bx0 + M22 * by0 + M23 * bz0 + gy0,
            M31 * bx0 + M32 * by0 + M33 * bz0 + gz0,
            M11 * bx1 + M12 * by1 + M13 * bz1 + gx1, M21 * bx1 + M22 * by1 + M23 * bz1 + gy1,
            M31 * bx1 + M32 * by1 + M33 * bz1 + gz1,
            M11 * bx2 + M12 * by2 + M13 * bz2 + gx2, M21 * bx2 + M22 * by2 + M23 * bz2 + gy2,
            M31 * bx2 + M32 * by2 + M33 * bz2 + gz2,
            M11 * bx3 + M12 * by3 + M13 * bz3 + gx3, M21 * bx3 + M22 * by3 + M23 * bz3 + gy3,
            M31 * bx3 + M32 * by3 + M33 * bz3 + gz3,
            M11 * bx4 + M12 * by4 + M13 * bz4 + gx4, M21 * bx4 + M22 * by4 + M23 * bz4 + gy4,
            M31 * bx4 + M32 * by4 + M33 * bz4 + gz4,
            M11 * bx5 + M12 * by5 + M13 * bz5 + gx5, M21 * bx5 + M22 * by5 + M23 * bz5 + gy5,
            M31 * bx5 + M32 * by5 + M33 * bz5 + gz5,
            M11 * bx6 + M12 * by6 + M13 * bz6 + gx6, M21 * bx6 + M22 * by6 + M23 * bz6 + gy6,
            M31 * bx6 + M32 * by6 + M33 * bz6 + gz6,
            M11 * bx7 + M12 * by7 + M13 * bz7 + gx7, M21 * bx7 + M22 * by7 + M23 * bz7 + gy7,
            M31 * bx7 + M32 * by7 + M33 * bz7 + gz7)


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def h8_element(ue, ve, b, hx, V0, kh, Lc, mat, prev, exact, law):
    """Internal forces of one element (tuples and scalars in, scalars out, inlined): the
    composition :func:`_gradients` -> :func:`_material` -> :func:`_node_forces`, which the block
    kernels run as three SIMD loops.

    ``ue`` = (u0x, u0y, u0z, ..., u7z) u_n (m) and ``ve`` v_{n-1/2} (m/s) at the 8 nodes, ``b`` =
    B[J, A] (24, J-major, 1/m), ``hx`` = hX[c, J] (12, m), V0 (m^3), k_hg (N/m), Le (m), ``mat`` =
    (mu, K, rho, cd, b1, b2, td, C10, C01, C20, C30) (td the stiffness-proportional damping time, s;
    mu, K the small-strain moduli; the C's in Pa, read by the rubbers other than Neo-Hookean) and
    the previous step's viscous stress ``prev`` (21).
    ``exact`` (a literal): True takes J^(-1/3) from :func:`inv_cbrt` (branches, any J > 0) and
    returns zeros but det F when det F <= 0; False from :func:`inv_cbrt_poly` (branch-free, for the
    SIMD loop; valid for |det F - 1| < :data:`CBRT_RANGE`). ``law`` the elastic law
    (:data:`detachwave.kernels.hyperelastic.NEO_HOOKEAN`, ``MOONEY_RIVLIN``, ``YEOH``; a literal in
    the SIMD loops): Neo-Hookean runs the lines it always ran (the same bits), the others
    :func:`detachwave.kernels.hyperelastic.kirchhoff_3d`; the damping terms use mu and K.

    Returns
    -------
    tuple of 50 floats: the nodal forces f_Ai (24, row 3 A + i, N), det F, strain energy (J),
    hourglass energy (J), viscous power at v_{n-1/2} (W), the power of this and of the previous
    step's viscous forces on v_{n-1/2} (W), and this step's generalized viscous stress V = V0 P_v
    (9, row-major, N m) and hourglass damping d = td k dq/dt (12, c-major, N): the viscous part of
    the nodal forces is ``f_v,Ai = V_iJ B_JA + d_ci gamma_cA``. The viscous stress is the bulk
    viscosity plus the stiffness-proportional damping sigma_d = td (2 mu dev D + K tr D I),
    D = sym(dF/dt F^-1), also on the hourglass modes (computed with td, no branch: td = 0
    gives exact zeros).

    Booking the viscous work exactly (as in 2D, :func:`detachwave.kernels.q4.q4_element`): the
    element pass of step n+1 sees v_{n+1/2} and both stresses, so it books
    ``(f_v,n + f_v,n+1) . v_{n+1/2} = (V + V_prev) : L + (d + d_prev) . w`` with L = dv/dX and the
    hourglass rates w_ci = gamma_cA v_Ai. The viscous stress and this work do not depend on
    J^(-1/3).
    """
    r = _material(_gradients(ue, b), _gradients(ve, b), hx, V0, kh, Lc, mat, prev, exact, law)
    return _node_forces(r, b) + r[21:]


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _loads(k, nod, geo, vis):
    """The inputs of :func:`h8_element` for element k of a block: ``nod``, ``geo`` and ``vis`` are
    the block's buffers (views that start at the block, so that every index is provably >= 0 and
    the compiler emits contiguous SIMD loads, not gathers). Returns (ue, ve, b, hx, V0, kh, Lc,
    prev)."""
    ue = (nod[k], nod[RS + k], nod[2 * RS + k], nod[3 * RS + k], nod[4 * RS + k], nod[5 * RS + k],
          nod[6 * RS + k], nod[7 * RS + k], nod[8 * RS + k], nod[9 * RS + k], nod[10 * RS + k], nod[11 * RS + k],
          nod[12 * RS + k], nod[13 * RS + k], nod[14 * RS + k], nod[15 * RS + k], nod[16 * RS + k], nod[17 * RS + k],
          nod[18 * RS + k], nod[19 * RS + k], nod[20 * RS + k], nod[21 * RS + k], nod[22 * RS + k], nod[23 * RS + k])
    ve = (nod[24 * RS + k], nod[25 * RS + k], nod[26 * RS + k], nod[27 * RS + k], nod[28 * RS + k], nod[29 * RS + k],
          nod[30 * RS + k], nod[31 * RS + k], nod[32 * RS + k], nod[33 * RS + k], nod[34 * RS + k], nod[35 * RS + k],
          nod[36 * RS + k], nod[37 * RS + k], nod[38 * RS + k], nod[39 * RS + k], nod[40 * RS + k], nod[41 * RS + k],
          nod[42 * RS + k], nod[43 * RS + k], nod[44 * RS + k], nod[45 * RS + k], nod[46 * RS + k], nod[47 * RS + k])
    b = (geo[k], geo[RS + k], geo[2 * RS + k], geo[3 * RS + k], geo[4 * RS + k], geo[5 * RS + k],
         geo[6 * RS + k], geo[7 * RS + k], geo[8 * RS + k], geo[9 * RS + k], geo[10 * RS + k], geo[11 * RS + k],
         geo[12 * RS + k], geo[13 * RS + k], geo[14 * RS + k], geo[15 * RS + k], geo[16 * RS + k], geo[17 * RS + k],
         geo[18 * RS + k], geo[19 * RS + k], geo[20 * RS + k], geo[21 * RS + k], geo[22 * RS + k], geo[23 * RS + k])
    hx = (geo[24 * RS + k], geo[25 * RS + k], geo[26 * RS + k], geo[27 * RS + k], geo[28 * RS + k], geo[29 * RS + k],
          geo[30 * RS + k], geo[31 * RS + k], geo[32 * RS + k], geo[33 * RS + k], geo[34 * RS + k], geo[35 * RS + k])
    prev = (vis[k], vis[RS + k], vis[2 * RS + k], vis[3 * RS + k], vis[4 * RS + k], vis[5 * RS + k],
            vis[6 * RS + k], vis[7 * RS + k], vis[8 * RS + k], vis[9 * RS + k], vis[10 * RS + k], vis[11 * RS + k],
            vis[12 * RS + k], vis[13 * RS + k], vis[14 * RS + k], vis[15 * RS + k], vis[16 * RS + k], vis[17 * RS + k],
            vis[18 * RS + k], vis[19 * RS + k], vis[20 * RS + k])
    return ue, ve, b, hx, geo[G_V0 * RS + k], geo[G_KHG * RS + k], geo[G_LE * RS + k], prev


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _element(k, nod, geo, mat, vis, exact, law):
    """:func:`h8_element` of element k of a block (the block's buffers, :func:`_loads`)."""
    ue, ve, b, hx, V0, kh, Lc, prev = _loads(k, nod, geo, vis)
    return h8_element(ue, ve, b, hx, V0, kh, Lc, mat, prev, exact, law)


def internal_forces_reference(u, v, conn, B, V0, hX, k_hg, Le, material, cd, b1, b2,
                              stiffness_damping_time=0.0):
    """Slow, obviously correct NumPy twin of the kernels: nodal forces (n_nodes, 3) in N.

    Per element: F = I + sum_A u_A B_A^T, P = tau F^-T from the pointwise
    :class:`~detachwave.material.NeoHookean` law plus the Cauchy viscous stress
    (sigma_v I + td (2 mu dev D + K tr D I), D = sym(Fdot F^-1)) pulled back with J F^-T, and the
    FB hourglass force k gamma_c (gamma_c . (u + td v)) with gamma_cA = HG_cA - hX_cJ B_JA.
    """
    mu, K, rho = material.shear_modulus, material.bulk_modulus, material.density
    td = stiffness_damping_time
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
        sig_d = td * (2 * mu * (D - trD / 3 * np.eye(3)) + K * trD * np.eye(3))
        P[e] = material.first_piola(F[e]) + J * (sig_v * np.eye(3) + sig_d) @ Finv.T
    gamma = HG[None] - np.einsum("ecj,eja->eca", hX, B)          # (ne, 4, 8)
    q = np.einsum("eca,eai->eci", gamma, ue) + td * np.einsum("eca,eai->eci", gamma, ve)
    fe = V0[:, None, None] * np.einsum("eij,eja->eai", P, B) + \
        k_hg[:, None, None] * np.einsum("eca,eci->eai", gamma, q)
    f = np.zeros_like(u)
    np.add.at(f, conn, fe)
    return f


# ---------------------------------------------------------------------------------------------
# Viscoelastic (Prony series) variant, on the Neo-Hookean law only (the config refuses the Prony series on
# the other rubbers; the model and the state: :mod:`detachwave.kernels.viscoelastic`).
# :func:`h8_element` is not touched: without Prony terms the element passes call it. This adds
# the Prony overstress to M = V0 P - Q hX and keeps it with the viscous stress V (so that its work
# is booked exactly, in ALLVD).

NC_PR = 7           # Prony stress components in 3D: S11, S22, S33, S12, S13, S23 (deviatoric PK2), p0
ND_PR = 6           # of which deviatoric
O_S0 = N_OUT        # rows of the Prony block's ``out``: h8_element's N_OUT, then S0 (NC_PR)
N_OUT_PR = O_S0 + NC_PR


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def h8_element_prony(ue, ve_, b, hx, V0, kh, Lc, mat, prev, exact, pa, cf):
    """:func:`h8_element` with the Prony overstress: ``pa`` = (A11, A22, A33, A12, A13, A23, A_p)
    the element's history (Pa), ``cf`` = (Gam - G, Gam_k - G_k). Returns h8_element's 50 values
    (the overstress in the forces, the powers and the kept viscous stress V), then this step's S0
    (S11, S22, S33, S12, S13, S23, p0; Pa) and F (9, row-major): 66 values (the first 57 are the
    rows of the Prony block's ``out``)."""
    gu = _gradients(ue, b)
    gv = _gradients(ve_, b)
    r = _material(gu, gv, hx, V0, kh, Lc, mat, prev, exact, hk.NEO_HOOKEAN)
    H11, H12, H13, H21, H22, H23, H31, H32, H33 = gu[0], gu[1], gu[2], gu[3], gu[4], gu[5], gu[6], gu[7], gu[8]
    L11, L12, L13, L21, L22, L23, L31, L32, L33 = gv[0], gv[1], gv[2], gv[3], gv[4], gv[5], gv[6], gv[7], gv[8]
    mu, K = mat[0], mat[1]
    a11, a22, a33, a12, a13, a23, ap = pa
    cg, ck = cf
    F11, F22, F33 = 1.0 + H11, 1.0 + H22, 1.0 + H33
    C11, C12, C13 = F22 * F33 - H23 * H32, H23 * H31 - H21 * F33, H21 * H32 - F22 * H31
    C21, C22, C23 = H13 * H32 - H12 * F33, F11 * F33 - H13 * H31, H12 * H31 - F11 * H32
    C31, C32, C33 = H12 * H23 - H13 * F22, H13 * H21 - F11 * H23, F11 * F22 - H12 * H21
    J = F11 * C11 + H12 * C12 + H13 * C13
    z = 0.0
    if exact:
        if not J > 0.0:
            return _node_forces(r, b) + r[21:] + (z, z, z, z, z, z, z, F11, H12, H13, H21, F22, H23, H31, H32, F33)
        c = inv_cbrt(J)
    else:
        c = inv_cbrt_poly(J)
    mj = mu * c * c
    b11 = F11 * F11 + H12 * H12 + H13 * H13
    b22 = H21 * H21 + F22 * F22 + H23 * H23
    b33 = H31 * H31 + H32 * H32 + F33 * F33
    b12 = F11 * H21 + H12 * F22 + H13 * H23
    b13 = F11 * H31 + H12 * H32 + H13 * F33
    b23 = H21 * H31 + F22 * H32 + H23 * F33
    trb3 = (b11 + b22 + b33) * (1.0 / 3.0)
    d11, d22, d33 = mj * (b11 - trb3), mj * (b22 - trb3), mj * (b33 - trb3)      # dev tau0
    d12, d13, d23 = mj * b12, mj * b13, mj * b23
    p0 = K * J * (J - 1.0)
    # X = F A F^T: Y = F A, X = Y F^T
    y11 = F11 * a11 + H12 * a12 + H13 * a13
    y12 = F11 * a12 + H12 * a22 + H13 * a23
    y13 = F11 * a13 + H12 * a23 + H13 * a33
    y21 = H21 * a11 + F22 * a12 + H23 * a13
    y22 = H21 * a12 + F22 * a22 + H23 * a23
    y23 = H21 * a13 + F22 * a23 + H23 * a33
    y31 = H31 * a11 + H32 * a12 + F33 * a13
    y32 = H31 * a12 + H32 * a22 + F33 * a23
    y33 = H31 * a13 + H32 * a23 + F33 * a33
    X11 = y11 * F11 + y12 * H12 + y13 * H13
    X22 = y21 * H21 + y22 * F22 + y23 * H23
    X33 = y31 * H31 + y32 * H32 + y33 * F33
    X12 = y11 * H21 + y12 * F22 + y13 * H23
    X13 = y11 * H31 + y12 * H32 + y13 * F33
    X23 = y21 * H31 + y22 * H32 + y23 * F33
    tr3 = (X11 + X22 + X33) * (1.0 / 3.0)
    pp = ck * p0 + ap - tr3
    s11, s22, s33 = cg * d11 + X11 + pp, cg * d22 + X22 + pp, cg * d33 + X33 + pp      # tau_pr (Pa)
    s12, s13, s23 = cg * d12 + X12, cg * d13 + X13, cg * d23 + X23
    iJ = 1.0 / J            # the elastic part's (one division)
    w = V0 * iJ             # V0 P_pr = V0 tau_pr C / J
    W11 = (s11 * C11 + s12 * C21 + s13 * C31) * w
    W12 = (s11 * C12 + s12 * C22 + s13 * C32) * w
    W13 = (s11 * C13 + s12 * C23 + s13 * C33) * w
    W21 = (s12 * C11 + s22 * C21 + s23 * C31) * w
    W22 = (s12 * C12 + s22 * C22 + s23 * C32) * w
    W23 = (s12 * C13 + s22 * C23 + s23 * C33) * w
    W31 = (s13 * C11 + s23 * C21 + s33 * C31) * w
    W32 = (s13 * C12 + s23 * C22 + s33 * C32) * w
    W33 = (s13 * C13 + s23 * C23 + s33 * C33) * w
    pw = (W11 * L11 + W12 * L12 + W13 * L13 + W21 * L21 + W22 * L22 + W23 * L23
          + W31 * L31 + W32 * L32 + W33 * L33)
    # S0 = F^-1 dev(tau0) F^-T = mu J^-2/3 (I - tr b / 3 C^-1), C^-1 = Cof^T Cof / J^2 (Cof = J F^-T)
    q = mj * trb3 * (iJ * iJ)
    S11 = mj - q * (C11 * C11 + C21 * C21 + C31 * C31)
    S22 = mj - q * (C12 * C12 + C22 * C22 + C32 * C32)
    S33 = mj - q * (C13 * C13 + C23 * C23 + C33 * C33)
    S12 = -q * (C11 * C12 + C21 * C22 + C31 * C32)
    S13 = -q * (C11 * C13 + C21 * C23 + C31 * C33)
    S23 = -q * (C12 * C13 + C22 * C23 + C32 * C33)
    rr = ((r[0] + W11, r[1] + W12, r[2] + W13, r[3] + W21, r[4] + W22, r[5] + W23, r[6] + W31, r[7] + W32,
           r[8] + W33) + r[9:24] + (r[24] + pw, r[25] + pw, r[26] + W11, r[27] + W12, r[28] + W13, r[29] + W21,
                                    r[30] + W22, r[31] + W23, r[32] + W31, r[33] + W32, r[34] + W33) + r[35:])
    return _node_forces(rr, b) + rr[21:] + (S11, S22, S33, S12, S13, S23, p0,
                                             F11, H12, H13, H21, F22, H23, H31, H32, F33)


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _element_prony(k, nod, geo, mat, vis, exact, pa, cf):
    """:func:`h8_element_prony` of element k of a block (``pa`` the block's history buffer)."""
    ue, vv, b, hx, V0, kh, Lc, prev = _loads(k, nod, geo, vis)
    hist = (pa[k], pa[RS + k], pa[2 * RS + k], pa[3 * RS + k], pa[4 * RS + k], pa[5 * RS + k], pa[6 * RS + k])
    return h8_element_prony(ue, vv, b, hx, V0, kh, Lc, mat, prev, exact, hist, cf)


@njit(cache=True, fastmath=_FM, error_model="numpy")
def _energy_shift(n, st, nc, nt, nod, out, geo, mat, ppar):
    """The energy shift (J) of the block's elements into the state's last row (energy steps); F
    from the gathered displacements ``nod`` and B (``out`` unused)."""
    mu, K = mat[0], mat[1]
    last, G, Gk = ve.shift_setup(st, nc, nt, ppar)
    for k in range(n):
        F11, F12, F13, F21, F22, F23, F31, F32, F33 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
        for A in range(8):
            ux, uy, uz = nod[(3 * A) * RS + k], nod[(3 * A + 1) * RS + k], nod[(3 * A + 2) * RS + k]
            bx, by, bz = geo[(G_B + A) * RS + k], geo[(G_B + 8 + A) * RS + k], geo[(G_B + 16 + A) * RS + k]
            F11, F12, F13 = F11 + ux * bx, F12 + ux * by, F13 + ux * bz
            F21, F22, F23 = F21 + uy * bx, F22 + uy * by, F23 + uy * bz
            F31, F32, F33 = F31 + uz * bx, F32 + uz * by, F33 + uz * bz
        J = F11 * (F22 * F33 - F23 * F32) - F12 * (F21 * F33 - F23 * F31) + F13 * (F21 * F32 - F22 * F31)
        if not J > 0.0:
            last[k] = 0.0
            continue
        c = inv_cbrt(J)
        I1 = F11 * F11 + F12 * F12 + F13 * F13 + F21 * F21 + F22 * F22 + F23 * F23 + F31 * F31 + F32 * F32 + F33 * F33
        s = G * 0.5 * mu * (c * c * I1 - 3.0) + Gk * 0.5 * K * (J - 1.0) * (J - 1.0)
        for i in range(nt):
            r0 = nc * (1 + i)
            a11, a22 = np.float64(st[r0 * RS + k]), np.float64(st[(r0 + 1) * RS + k])
            a33, a12 = np.float64(st[(r0 + 2) * RS + k]), np.float64(st[(r0 + 3) * RS + k])
            a13, a23 = np.float64(st[(r0 + 4) * RS + k]), np.float64(st[(r0 + 5) * RS + k])
            ap = np.float64(st[(r0 + 6) * RS + k]) if nc > 6 else 0.0
            y11 = F11 * a11 + F12 * a12 + F13 * a13
            y12 = F11 * a12 + F12 * a22 + F13 * a23
            y13 = F11 * a13 + F12 * a23 + F13 * a33
            y21 = F21 * a11 + F22 * a12 + F23 * a13
            y22 = F21 * a12 + F22 * a22 + F23 * a23
            y23 = F21 * a13 + F22 * a23 + F23 * a33
            y31 = F31 * a11 + F32 * a12 + F33 * a13
            y32 = F31 * a12 + F32 * a22 + F33 * a23
            y33 = F31 * a13 + F32 * a23 + F33 * a33
            X11 = y11 * F11 + y12 * F12 + y13 * F13
            X22 = y21 * F21 + y22 * F22 + y23 * F23
            X33 = y31 * F31 + y32 * F32 + y33 * F33
            X12 = y11 * F21 + y12 * F22 + y13 * F23
            X13 = y11 * F31 + y12 * F32 + y13 * F33
            X23 = y21 * F31 + y22 * F32 + y23 * F33
            tr = X11 + X22 + X33
            if ppar[0, i] > 0.0:
                s -= ((X11 * X11 + X22 * X22 + X33 * X33 + 2.0 * (X12 * X12 + X13 * X13 + X23 * X23) - tr * tr / 3.0)
                      / (4.0 * ppar[0, i] * mu))
            if ppar[1, i] > 0.0:
                s -= ap * ap / (2.0 * ppar[1, i] * K)
        last[k] = np.float32(s * geo[G_V0 * RS + k])


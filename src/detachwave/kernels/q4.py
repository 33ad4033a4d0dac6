r"""Compiled plane-strain Q4 element: one-point (reduced) integration, total Lagrangian,
compressible Neo-Hookean, Mooney-Rivlin or Yeoh rubber (Abaqus form,
:mod:`detachwave.kernels.hyperelastic`), Flanagan-Belytschko stiffness hourglass control, bulk
viscosity.

Local node numbering (counter-clockwise)::

    3 ---- 2
    |  e   |        B[e, J, A] = dN_A/dX_J at the centroid (1/m), A0[e] the reference area (m^2)
    0 ---- 1        gamma[e, A] = h_A - (h . X_J) B[e, J, A],  h = (1, -1, 1, -1)

Forces are per unit depth (N/m). This module holds what is Q4 about the element: the packed
geometry (:func:`pack`), the element arithmetic (:func:`q4_element`, :func:`q4_element_prony`), the
loads of an element's inputs from the block buffers (:func:`_loads`) and the Prony energy shift. The element passes (the element
contract shared with H8: blocks, exact redo, serial scatter and parallel pass + node gather) are in
:mod:`detachwave.kernels.elements`; the block layout in :mod:`detachwave.kernels.blocks`. The
NumPy twins live in :mod:`detachwave.kernels.reference`.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from detachwave.kernels import hyperelastic as hk
from detachwave.kernels import viscoelastic as ve
from detachwave.kernels.blocks import RS, inv_cbrt, inv_cbrt_poly, to_blocks

# FMA contraction only (no reassociation), and no Python division-by-zero checks (error_model
# "numpy"): the element loop then vectorizes (SIMD across elements); the serial and the parallel
# assembly call the same compiled block, so their element forces are the same bits.
_FM = {"contract"}

NPE, DIM = 4, 2     # nodes per element, components per node
# rows of the packed element data (see :func:`pack`)
G_BX, G_BY, G_T, G_A0, G_KHG, G_LE = 0, 2, 4, 6, 7, 8
N_GEO = 9
N_NOD = 16          # rows of the gathered nodal values: u_Ai at 2 A + i, v_Ai at 8 + 2 A + i
N_VIS = 6           # the generalized viscous stress kept per element (V11, V12, V21, V22, d1, d2)
N_OUT = 8 + 5 + N_VIS   # q4_element's values: forces (8), J, psi, psi_hg, power, work, viscous stress
PF_VIS = 0          # cache lines of ``vis`` prefetched per element (the H8 kernels need it, Q4 not)


def pack(elements, B, gamma, area, k_hg, length):
    """The kernels' element layout: the geometry in the blocked layout of
    :func:`detachwave.kernels.blocks.to_blocks` (``geo[(c N_GEO + row) RS + k]`` for element c NB + k).

    The centroid gradients of a bilinear quad satisfy B_2 = -B_0 and B_3 = -B_1 (exactly, also in
    floating point for :func:`detachwave.model.q4_geometry`), and then gamma = (1 - t0, -1 - t1,
    1 + t0, -1 + t1) with t_A = (h . X) . B_A: 9 numbers per element instead of 15.

    Returns ``conn`` (n_el, 4) uint32 (element-major, as H8) and ``geo`` (n_blocks N_GEO RS,)
    float64 with rows ``G_BX + A`` = dN_A/dX, ``G_BY + A`` = dN_A/dY for A = 0, 1 (1/m),
    ``G_T + A`` = t_A (1), ``G_A0`` area (m^2), ``G_KHG`` hourglass stiffness (N/m^2), ``G_LE`` characteristic length (m);
    the last block is padded with zeros.
    """
    ne = elements.shape[0]
    scale = np.abs(B).max() if ne else 1.0
    if ne and (np.abs(B[:, :, 2] + B[:, :, 0]).max() > 1e-12 * scale
               or np.abs(B[:, :, 3] + B[:, :, 1]).max() > 1e-12 * scale):
        raise ValueError("Q4 centroid gradients must satisfy B_2 = -B_0 and B_3 = -B_1 (bilinear quads)")
    if elements.size and elements.max() >= 2 ** 32:
        raise ValueError("more than 2^32 nodes")
    rows = np.zeros((N_GEO, ne))
    rows[G_BX:G_BX + 2] = B[:, 0, :2].T
    rows[G_BY:G_BY + 2] = B[:, 1, :2].T
    rows[G_T] = 0.5 * (gamma[:, 2] - gamma[:, 0])
    rows[G_T + 1] = 0.5 * (gamma[:, 3] - gamma[:, 1])
    rows[G_A0], rows[G_KHG], rows[G_LE] = area, k_hg, length
    return np.ascontiguousarray(elements, dtype=np.uint32), to_blocks(rows.T)


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _gradients(ue, ve, bx0, bx1, by0, by1):
    """The diagonals (a = u_0 - u_2, c = u_1 - u_3 and their rates), F = I + du/dX and L = dv/dX of
    an element (with B_2 = -B_0, B_3 = -B_1 the gradients see the two diagonals only): (ax, ay,
    cx, cy, avx, avy, cvx, cvy, F11, F12, F21, F22, L11, L12, L21, L22)."""
    u0x, u0y, u1x, u1y, u2x, u2y, u3x, u3y = ue
    v0x, v0y, v1x, v1y, v2x, v2y, v3x, v3y = ve
    ax, ay, cx, cy = u0x - u2x, u0y - u2y, u1x - u3x, u1y - u3y
    avx, avy, cvx, cvy = v0x - v2x, v0y - v2y, v1x - v3x, v1y - v3y
    F11 = 1.0 + (ax * bx0 + cx * bx1)
    F12 = ax * by0 + cx * by1
    F21 = ay * bx0 + cy * bx1
    F22 = 1.0 + (ay * by0 + cy * by1)
    L11 = avx * bx0 + cvx * bx1
    L12 = avx * by0 + cvx * by1
    L21 = avy * bx0 + cvy * bx1
    L22 = avy * by0 + cvy * by1
    return ax, ay, cx, cy, avx, avy, cvx, cvy, F11, F12, F21, F22, L11, L12, L21, L22


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def q4_element(ue, ve, bx0, bx1, by0, by1, t0, t1, A0, kh, Lc, mat, prev, exact, law):
    """Internal forces of one element from its nodal displacements ``ue`` = (u0x, u0y, ..., u3y)
    u_n (m) and velocities ``ve`` v_{n-1/2} (m/s), its geometry (B_0, B_1, t and A0, k_hg, Le as
    in :func:`pack`), ``mat`` = (mu, K, rho, cd, b1, b2, td, C10, C01, C20, C30) (td the
    stiffness-proportional damping time, s; mu, K the small-strain moduli; the C's in Pa, read by
    the rubbers other than Neo-Hookean) and the previous step's viscous
    stress ``prev`` (6) (tuples and scalars in, scalars out, inlined).

    ``exact`` (a literal): True takes J^(-1/3) from :func:`inv_cbrt` (branches, any J > 0) and
    returns zeros when det F <= 0; False from :func:`inv_cbrt_poly` (branch-free, for SIMD loops).
    ``law`` the elastic law (:data:`detachwave.kernels.hyperelastic.NEO_HOOKEAN`, ``MOONEY_RIVLIN``,
    ``YEOH``): a literal in the SIMD loops (one loop per law, :mod:`detachwave.kernels.elements`);
    Neo-Hookean runs the lines it always ran (the same bits), the others
    :func:`detachwave.kernels.hyperelastic.kirchhoff_2d`. The damping terms use mu and K.

    Returns
    -------
    tuple of 19 floats: the nodal internal forces f0x, f0y, ..., f3y (N/m), det F, strain energy
    (J/m), hourglass energy (J/m), viscous power at v_{n-1/2} (W/m), the power of this and of the
    previous step's viscous forces on v_{n-1/2} (W/m; see below), and this step's generalized
    viscous stress (V11, V12, V21, V22, d1, d2) = (A0 P_v, k td gamma . v): the viscous part of
    the nodal forces is ``f_v,A = V B_A + d gamma_A``. The viscous stress is the bulk viscosity plus
    the stiffness-proportional damping sigma_d = td (2 mu dev D + K tr D I), D = sym(dF/dt F^-1),
    also on the hourglass modes.

    F = I + H with H = du/dX (no cancellation against the reference positions) and the hourglass
    modes q = gamma . u (gamma . X = 0).

    Booking the viscous work exactly. The discrete dissipation of central differences is
    sum_n f_v,n . (du_{n-1/2} + du_{n+1/2}) / 2 = sum_k dt_k / 2 (f_v,k + f_v,k+1) . v_{k+1/2}:
    the element pass of step n+1 sees v_{n+1/2} and both stresses, so it books the interval
    [t_n, t_{n+1}] without any nodal array of viscous forces. The viscous stress and this work do
    not depend on J^(-1/3).
    """
    u0x, u0y, u1x, u1y, u2x, u2y, u3x, u3y = ue
    v0x, v0y, v1x, v1y, v2x, v2y, v3x, v3y = ve
    mu, K, rho, cd, b1, b2, td = mat[0], mat[1], mat[2], mat[3], mat[4], mat[5], mat[6]
    p0, p1, p2, p3, p4, p5 = prev
    # with B_2 = -B_0, B_3 = -B_1 the gradients see the two diagonals only
    ax, ay, cx, cy, avx, avy, cvx, cvy, F11, F12, F21, F22, L11, L12, L21, L22 = _gradients(ue, ve, bx0, bx1, by0, by1)
    # hourglass modes gamma . u with gamma = (1 - t0, -1 - t1, 1 + t0, -1 + t1)
    q1 = (u0x - u1x + u2x - u3x) - (t0 * ax + t1 * cx)
    q2 = (u0y - u1y + u2y - u3y) - (t0 * ay + t1 * cy)
    w1 = (v0x - v1x + v2x - v3x) - (t0 * avx + t1 * cvx)
    w2 = (v0y - v1y + v2y - v3y) - (t0 * avy + t1 * cvy)
    J = F11 * F22 - F12 * F21
    if exact:
        if not J > 0.0:
            z = 0.0
            return z, z, z, z, z, z, z, z, J, z, z, z, z, z, z, z, z, z, z
        c = inv_cbrt(J)
    else:
        c = inv_cbrt_poly(J)
    jm23 = c * c
    b11 = F11 * F11 + F12 * F12
    b22 = F21 * F21 + F22 * F22
    b12 = F11 * F21 + F12 * F22
    trb3 = (b11 + b22 + 1.0) * (1.0 / 3.0)
    # bulk viscosity (Cauchy): sigma_v = rho L (b1 cd - b2^2 L min(0, tr D)) tr D
    iJ1 = 1.0 / J
    D11 = (L11 * F22 - L12 * F21) * iJ1          # D = sym(Fdot F^-1)
    D22 = (L22 * F11 - L21 * F12) * iJ1
    D12 = 0.5 * ((L12 * F11 - L11 * F12) + (L21 * F22 - L22 * F21)) * iJ1
    trD = D11 + D22
    sig_v = rho * Lc * (b1 * cd - b2 * b2 * Lc * min(0.0, trD)) * trD
    # stiffness-proportional (Kelvin-Voigt) damping: sigma_d = td (2 mu dev D + K tr D I)
    s11 = td * (2.0 * mu * (D11 - trD / 3.0) + K * trD)
    s22 = td * (2.0 * mu * (D22 - trD / 3.0) + K * trD)
    s12 = td * 2.0 * mu * D12
    if law == hk.NEO_HOOKEAN:                   # the inline Neo-Hookean stress (its bits)
        p = K * J * (J - 1.0) + J * sig_v
        t11 = mu * jm23 * (b11 - trb3) + p + J * s11
        t22 = mu * jm23 * (b22 - trb3) + p + J * s22
        t12 = mu * jm23 * b12 + J * s12
        psi_e = 0.5 * mu * (jm23 * 3.0 * trb3 - 3.0) + 0.5 * K * (J - 1.0) * (J - 1.0)
    else:                                       # Mooney-Rivlin, Yeoh (Abaqus form)
        e11, e22, e33, e12, psi_e = hk.kirchhoff_2d(law, (mat[7], mat[8], mat[9], mat[10], K),
                                                    J, c, b11, b22, b12)
        pv = J * sig_v
        t11 = e11 + pv + J * s11
        t22 = e22 + pv + J * s22
        t12 = e12 + J * s12
    power = (sig_v * trD + s11 * D11 + s22 * D22 + 2.0 * s12 * D12) * J * A0
    iJ = A0 * iJ1
    # viscous Kirchhoff stress (bulk viscosity + Kelvin-Voigt), kept apart to book its work exactly
    v11 = J * (sig_v + s11)
    v22 = J * (sig_v + s22)
    v12 = J * s12
    V11 = (v11 * F22 - v12 * F12) * iJ          # A0 * P_v = A0 * tau_v F^-T
    V12 = (v12 * F11 - v11 * F21) * iJ
    V21 = (v12 * F22 - v22 * F12) * iJ
    V22 = (v22 * F11 - v12 * F21) * iJ
    P11 = (t11 * F22 - t12 * F12) * iJ          # A0 * P = A0 * tau F^-T (elastic + viscous)
    P12 = (t12 * F11 - t11 * F21) * iJ
    P21 = (t12 * F22 - t22 * F12) * iJ
    P22 = (t22 * F11 - t12 * F21) * iJ
    power += td * kh * (w1 * w1 + w2 * w2)     # the same Kelvin-Voigt damping on the hourglass modes
    psi_hg = 0.5 * kh * (q1 * q1 + q2 * q2)
    h1 = kh * (q1 + td * w1)
    h2 = kh * (q2 + td * w2)
    d1 = kh * td * w1
    d2 = kh * td * w2
    psi = A0 * psi_e
    # work of this step's and the previous step's viscous nodal forces on v_{n-1/2}:
    # f_v . v = A0 P_v : (v (x) B) + d . (gamma . v) = V : L + d . w
    work = ((V11 + p0) * L11 + (V12 + p1) * L12 + (V21 + p2) * L21 + (V22 + p3) * L22
            + (d1 + p4) * w1 + (d2 + p5) * w2)
    f0x, f0y = P11 * bx0 + P12 * by0, P21 * bx0 + P22 * by0         # A0 P . B_0 (= -A0 P . B_2)
    f1x, f1y = P11 * bx1 + P12 * by1, P21 * bx1 + P22 * by1
    g0, g1, g2, g3 = 1.0 - t0, -1.0 - t1, 1.0 + t0, -1.0 + t1
    return (f0x + g0 * h1, f0y + g0 * h2, f1x + g1 * h1, f1y + g1 * h2,
            g2 * h1 - f0x, g2 * h2 - f0y, g3 * h1 - f1x, g3 * h2 - f1y,
            J, psi, psi_hg, power, work, V11, V12, V21, V22, d1, d2)


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _loads(k, nod, geo, vis):
    """The inputs of :func:`q4_element` for element k of a block: ``nod``, ``geo`` and ``vis`` are
    the block's buffers (views that start at the block, so that every index is provably >= 0 and
    the compiler emits contiguous SIMD loads, not gathers). Returns (ue, ve, the geometry (bx0,
    bx1, by0, by1, t0, t1, A0, kh, Lc), prev)."""
    ue = (nod[k], nod[RS + k], nod[2 * RS + k], nod[3 * RS + k],
          nod[4 * RS + k], nod[5 * RS + k], nod[6 * RS + k], nod[7 * RS + k])
    ve_ = (nod[8 * RS + k], nod[9 * RS + k], nod[10 * RS + k], nod[11 * RS + k],
           nod[12 * RS + k], nod[13 * RS + k], nod[14 * RS + k], nod[15 * RS + k])
    g = (geo[k + G_BX * RS], geo[k + (G_BX + 1) * RS], geo[k + G_BY * RS], geo[k + (G_BY + 1) * RS],
         geo[k + G_T * RS], geo[k + (G_T + 1) * RS], geo[k + G_A0 * RS], geo[k + G_KHG * RS], geo[k + G_LE * RS])
    prev = (np.float64(vis[k]), np.float64(vis[k + RS]), np.float64(vis[k + 2 * RS]),
            np.float64(vis[k + 3 * RS]), np.float64(vis[k + 4 * RS]), np.float64(vis[k + 5 * RS]))
    return ue, ve_, g, prev


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _element(k, nod, geo, mat, vis, exact, law):
    """:func:`q4_element` of element k of a block (the block's buffers, :func:`_loads`)."""
    ue, vv, g, prev = _loads(k, nod, geo, vis)
    return q4_element(ue, vv, g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[7], g[8], mat, prev, exact, law)


# ---------------------------------------------------------------------------------------------
# Viscoelastic (Prony series) variant, on the Neo-Hookean law only (the config refuses the Prony series on
# the other rubbers): the model and the state are in
# :mod:`detachwave.kernels.viscoelastic`. :func:`q4_element` is not touched (without Prony terms the
# element passes call it, so they stay bit-identical and as fast); this adds the Prony overstress to
# its forces and keeps it with the viscous stress (``vis``), so that its work is booked exactly, in
# ALLVD.

NC_PR = 5           # Prony stress components in 2D: S11, S22, S33, S12 (deviatoric PK2) and p0
ND_PR = 4           # of which deviatoric
O_S0 = N_OUT        # rows of ``out`` with this step's S0 (NC_PR) and F (F11, F12, F21, F22)
O_F = O_S0 + NC_PR
N_OUT_PR = O_F + 4


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def q4_element_prony(ue, ve_, bx0, bx1, by0, by1, t0, t1, A0, kh, Lc, mat, prev, exact, pa, cf):
    """:func:`q4_element` with the Prony overstress (:mod:`detachwave.kernels.viscoelastic`):
    ``pa`` = (A11, A22, A33, A12, A_p) the history of the element (Pa), ``cf`` = (Gam - G,
    Gam_k - G_k) (1). Returns q4_element's 19 values with the overstress in the forces, the powers
    and the kept viscous stress, then this step's S0 (S11, S22, S33, S12, p0; Pa) and F (F11, F12,
    F21, F22)."""
    r = q4_element(ue, ve_, bx0, bx1, by0, by1, t0, t1, A0, kh, Lc, mat, prev, exact, hk.NEO_HOOKEAN)
    mu, K = mat[0], mat[1]
    a11, a22, a33, a12, ap = pa
    cg, ck = cf
    ax, ay, cx, cy, avx, avy, cvx, cvy, F11, F12, F21, F22, L11, L12, L21, L22 = _gradients(ue, ve_, bx0, bx1, by0, by1)
    J = F11 * F22 - F12 * F21
    if exact:
        if not J > 0.0:
            z = 0.0
            return r + (z, z, z, z, z, F11, F12, F21, F22)
        c = inv_cbrt(J)
    else:
        c = inv_cbrt_poly(J)
    mj = mu * c * c
    b11 = F11 * F11 + F12 * F12
    b22 = F21 * F21 + F22 * F22
    b12 = F11 * F21 + F12 * F22
    trb3 = (b11 + b22 + 1.0) * (1.0 / 3.0)
    d11, d22, d33, d12 = mj * (b11 - trb3), mj * (b22 - trb3), mj * (1.0 - trb3), mj * b12   # dev tau0
    p0 = K * J * (J - 1.0)
    # dev(F A F^T) (F33 = 1)
    y11, y12 = F11 * a11 + F12 * a12, F11 * a12 + F12 * a22
    y21, y22 = F21 * a11 + F22 * a12, F21 * a12 + F22 * a22
    X11, X22, X12 = y11 * F11 + y12 * F12, y21 * F21 + y22 * F22, y11 * F21 + y12 * F22
    tr3 = (X11 + X22 + a33) * (1.0 / 3.0)
    pp = ck * p0 + ap
    s11 = cg * d11 + (X11 - tr3) + pp          # the overstress tau_pr (Kirchhoff, Pa)
    s22 = cg * d22 + (X22 - tr3) + pp
    s12 = cg * d12 + X12
    iJ1 = 1.0 / J                               # the elastic part's (one division)
    iJ = A0 * iJ1
    W11 = (s11 * F22 - s12 * F12) * iJ          # A0 P_pr = A0 tau_pr F^-T
    W12 = (s12 * F11 - s11 * F21) * iJ
    W21 = (s12 * F22 - s22 * F12) * iJ
    W22 = (s22 * F11 - s12 * F21) * iJ
    pw = W11 * L11 + W12 * L12 + W21 * L21 + W22 * L22
    f0x, f0y = W11 * bx0 + W12 * by0, W21 * bx0 + W22 * by0
    f1x, f1y = W11 * bx1 + W12 * by1, W21 * bx1 + W22 * by1
    # S0 = F^-1 dev(tau0) F^-T = mu J^-2/3 (I - tr b / 3 C^-1), C^-1 = adj(F) adj(F)^T / J^2
    q = mj * trb3 * (iJ1 * iJ1)
    S11 = mj - q * (F22 * F22 + F12 * F12)
    S22 = mj - q * (F21 * F21 + F11 * F11)
    S12 = q * (F22 * F21 + F12 * F11)
    return (r[0] + f0x, r[1] + f0y, r[2] + f1x, r[3] + f1y, r[4] - f0x, r[5] - f0y, r[6] - f1x, r[7] - f1y,
            r[8], r[9], r[10], r[11] + pw, r[12] + pw, r[13] + W11, r[14] + W12, r[15] + W21, r[16] + W22,
            r[17], r[18], S11, S22, d33, S12, p0, F11, F12, F21, F22)


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _element_prony(k, nod, geo, mat, vis, exact, pa, cf):
    """:func:`q4_element_prony` of element k of a block (``pa`` the block's history buffer)."""
    ue, vv, g, prev = _loads(k, nod, geo, vis)
    hist = (pa[k], pa[RS + k], pa[2 * RS + k], pa[3 * RS + k], pa[4 * RS + k])
    return q4_element_prony(ue, vv, g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[7], g[8], mat, prev, exact,
                            hist, cf)


@njit(cache=True, fastmath=_FM, error_model="numpy")
def _energy_shift(n, st, nc, nt, nod, out, geo, mat, ppar):
    """The energy shift of the block's elements (:mod:`detachwave.kernels.viscoelastic`, J/m)
    into the state's last row, from this step's F (the rows O_F of ``out``; ``nod`` unused) and the
    updated h_i (energy steps only)."""
    mu, K = mat[0], mat[1]
    last, G, Gk = ve.shift_setup(st, nc, nt, ppar)
    for k in range(n):
        F11, F12 = out[O_F * RS + k], out[(O_F + 1) * RS + k]
        F21, F22 = out[(O_F + 2) * RS + k], out[(O_F + 3) * RS + k]
        J = F11 * F22 - F12 * F21
        if not J > 0.0:
            last[k] = 0.0
            continue
        c = inv_cbrt(J)
        psi_dev = 0.5 * mu * (c * c * (F11 * F11 + F12 * F12 + F21 * F21 + F22 * F22 + 1.0) - 3.0)
        psi_vol = 0.5 * K * (J - 1.0) * (J - 1.0)
        s = G * psi_dev + Gk * psi_vol
        for i in range(nt):
            r0 = nc * (1 + i)
            a11, a22 = np.float64(st[r0 * RS + k]), np.float64(st[(r0 + 1) * RS + k])
            a33, a12 = np.float64(st[(r0 + 2) * RS + k]), np.float64(st[(r0 + 3) * RS + k])
            ap = np.float64(st[(r0 + 4) * RS + k]) if nc > 4 else 0.0
            y11, y12 = F11 * a11 + F12 * a12, F11 * a12 + F12 * a22
            y21, y22 = F21 * a11 + F22 * a12, F21 * a12 + F22 * a22
            X11, X22, X12 = y11 * F11 + y12 * F12, y21 * F21 + y22 * F22, y11 * F21 + y12 * F22
            tr = X11 + X22 + a33
            if ppar[0, i] > 0.0:
                s -= (X11 * X11 + X22 * X22 + a33 * a33 + 2.0 * X12 * X12 - tr * tr / 3.0) / (4.0 * ppar[0, i] * mu)
            if ppar[1, i] > 0.0:
                s -= ap * ap / (2.0 * ppar[1, i] * K)
        last[k] = np.float32(s * geo[G_A0 * RS + k])


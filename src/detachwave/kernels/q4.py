r"""Compiled plane-strain Q4 kernels: one-point (reduced) integration, total Lagrangian,
compressible Neo-Hookean, Flanagan-Belytschko stiffness hourglass control, bulk viscosity.

Local node numbering (counter-clockwise)::

    3 ---- 2
    |  e   |        B[e, J, A] = dN_A/dX_J at the centroid (1/m), A0[e] the reference area (m^2)
    0 ---- 1        gamma[e, A] = h_A - (h . X_J) B[e, J, A],  h = (1, -1, 1, -1)

Forces are per unit depth (N/m). Two assemblies give bit-identical nodal forces: a serial scatter
(one thread, fastest here) and a parallel element pass + race-free node gather (several threads);
both add a node's element contributions in ascending element order. The NumPy twins live in
:mod:`detachwave.kernels.reference`.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, inline="always")
def inv_cbrt(J):
    """J^(-1/3) to round-off without libm's cbrt (~30 ns here).

    |J - 1| < 0.05 (the usual case for an elastomer): degree-5 Taylor guess (error < 2e-9) and one
    Newton step on y^-3 = J (quadratic: error < 1e-17). |J - 1| < 0.25: quadratic guess and three
    Newton steps. Elsewhere: the library cbrt.
    """
    d = J - 1.0
    if abs(d) < 0.05:
        d2 = d * d
        y = (1.0 - d * (1.0 / 3.0) + d2 * ((2.0 / 9.0) - d * (14.0 / 81.0))
             + d2 * d2 * ((35.0 / 243.0) - d * (91.0 / 729.0)))
        return y * (4.0 - J * y * y * y) * (1.0 / 3.0)
    if abs(d) < 0.25:
        y = 1.0 - d * (1.0 / 3.0) + d * d * (2.0 / 9.0)
        for _ in range(3):
            y = y * (4.0 - J * y * y * y) * (1.0 / 3.0)
        return y
    return 1.0 / np.cbrt(J)


@njit(cache=True, inline="always")
def q4_element(e, X, u, v, conn, B, A0, gamma, k_hg, Le, mu, K, rho, cd, b1, b2, beta, vis):
    """Internal forces of element e (scalar-in, scalar-out, inlined).

    Returns
    -------
    tuple of 19 floats: the nodal internal forces f0x, f0y, ..., f3y (N/m), det F, strain energy
    (J/m), hourglass energy (J/m), viscous power at v_{n-1/2} (W/m), the power of this and of the
    previous step's viscous forces on v_{n-1/2} (W/m; see below), and this step's generalized
    viscous stress (V11, V12, V21, V22, d1, d2) = (A0 P_v, k beta gamma . v): the viscous part of
    the nodal forces is ``f_v,A = V B_A + d gamma_A``. The viscous stress is the bulk viscosity plus
    the stiffness-proportional damping sigma_d = beta (2 mu dev D + K tr D I), D = sym(dF/dt F^-1),
    also on the hourglass modes. ``vis[e]`` holds the previous step's (V, d).

    Booking the viscous work exactly. The discrete dissipation of central differences is
    sum_n f_v,n . (du_{n-1/2} + du_{n+1/2}) / 2 = sum_k dt_k / 2 (f_v,k + f_v,k+1) . v_{k+1/2}:
    the element pass of step n+1 sees v_{n+1/2} and both stresses, so it books the interval
    [t_n, t_{n+1}] without any nodal array of viscous forces. Forces are zero when det F <= 0 (or NaN).
    """
    F11 = F12 = F21 = F22 = 0.0
    L11 = L12 = L21 = L22 = 0.0
    q1 = q2 = 0.0
    w1 = w2 = 0.0
    for a in range(4):
        n = np.uint64(conn[e, a])     # unsigned: no negative-index wraparound code
        x1 = X[n, 0] + u[n, 0]
        x2 = X[n, 1] + u[n, 1]
        bx = B[e, 0, a]
        by = B[e, 1, a]
        F11 += x1 * bx
        F12 += x1 * by
        F21 += x2 * bx
        F22 += x2 * by
        L11 += v[n, 0] * bx
        L12 += v[n, 0] * by
        L21 += v[n, 1] * bx
        L22 += v[n, 1] * by
        g = gamma[e, a]
        q1 += g * x1
        q2 += g * x2
        w1 += g * v[n, 0]
        w2 += g * v[n, 1]
    J = F11 * F22 - F12 * F21
    if not J > 0.0:
        z = 0.0
        return z, z, z, z, z, z, z, z, J, z, z, z, z, z, z, z, z, z, z
    c = inv_cbrt(J)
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
    Lc = Le[e]
    sig_v = rho * Lc * (b1 * cd - b2 * b2 * Lc * min(0.0, trD)) * trD
    # stiffness-proportional (Kelvin-Voigt) damping: sigma_d = beta (2 mu dev D + K tr D I)
    s11 = beta * (2.0 * mu * (D11 - trD / 3.0) + K * trD)
    s22 = beta * (2.0 * mu * (D22 - trD / 3.0) + K * trD)
    s12 = beta * 2.0 * mu * D12
    p = K * J * (J - 1.0) + J * sig_v
    t11 = mu * jm23 * (b11 - trb3) + p + J * s11
    t22 = mu * jm23 * (b22 - trb3) + p + J * s22
    t12 = mu * jm23 * b12 + J * s12
    power = (sig_v * trD + s11 * D11 + s22 * D22 + 2.0 * s12 * D12) * J * A0[e]
    iJ = A0[e] * iJ1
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
    kh = k_hg[e]
    power += beta * kh * (w1 * w1 + w2 * w2)     # the same Kelvin-Voigt damping on the hourglass modes
    psi_hg = 0.5 * kh * (q1 * q1 + q2 * q2)
    h1 = kh * (q1 + beta * w1)
    h2 = kh * (q2 + beta * w2)
    d1 = kh * beta * w1
    d2 = kh * beta * w2
    g0, g1, g2, g3 = gamma[e, 0], gamma[e, 1], gamma[e, 2], gamma[e, 3]
    b0x, b1x, b2x, b3x = B[e, 0, 0], B[e, 0, 1], B[e, 0, 2], B[e, 0, 3]
    b0y, b1y, b2y, b3y = B[e, 1, 0], B[e, 1, 1], B[e, 1, 2], B[e, 1, 3]
    psi = A0[e] * (0.5 * mu * (jm23 * 3.0 * trb3 - 3.0) + 0.5 * K * (J - 1.0) * (J - 1.0))
    # work of this step's and the previous step's viscous nodal forces on v_{n-1/2}:
    # f_v . v = A0 P_v : (v (x) B) + d . (gamma . v) = V : L + d . w
    work = ((V11 + vis[e, 0]) * L11 + (V12 + vis[e, 1]) * L12 + (V21 + vis[e, 2]) * L21
            + (V22 + vis[e, 3]) * L22 + (d1 + vis[e, 4]) * w1 + (d2 + vis[e, 5]) * w2)
    return (P11 * b0x + P12 * b0y + g0 * h1, P21 * b0x + P22 * b0y + g0 * h2,
            P11 * b1x + P12 * b1y + g1 * h1, P21 * b1x + P22 * b1y + g1 * h2,
            P11 * b2x + P12 * b2y + g2 * h1, P21 * b2x + P22 * b2y + g2 * h2,
            P11 * b3x + P12 * b3y + g3 * h1, P21 * b3x + P22 * b3y + g3 * h2,
            J, psi, psi_hg, power, work, V11, V12, V21, V22, d1, d2)


@njit(cache=True, parallel=True)
def element_forces(X, u, v, conn, B, A0, gamma, k_hg, Le, mu, K, rho, cd, b1, b2, beta, dt, with_energy,
                   fe, vis, e_work, J_el, e_strain, e_hg, e_vd):
    """Parallel element pass.

    Parameters
    ----------
    X, u, v : (n_nodes, 2) float64
        Reference positions (m), displacements u_n (m), velocities v_{n-1/2} (m/s).
    conn : (n_el, 4) int64; B : (n_el, 2, 4); A0, k_hg, Le : (n_el,); gamma : (n_el, 4)
        Connectivity, centroid gradients (1/m), areas (m^2), hourglass stiffness (N/m^2),
        characteristic lengths (m), hourglass base vectors (1).
    mu, K, rho, cd, b1, b2, beta, dt : float
        Moduli (Pa), density (kg/m^3), dilatational speed (m/s), bulk viscosity (1), stiffness-
        proportional damping time (s), step (s).

    Fills ``fe`` (n_el, 4, 2) element nodal forces (N/m), ``e_work`` (n_el,) the power of this and
    the previous step's viscous forces on v_{n-1/2} (W/m), ``J_el`` (n_el,) det F, and when
    ``with_energy`` ``e_strain``/``e_hg`` (n_el,) (J/m) and ``e_vd`` (n_el,) = viscous power at
    v_{n-1/2} x dt (J/m, a diagnostic). Updates ``vis`` (n_el, 6) to this step's viscous stress.
    """
    for e in prange(conn.shape[0]):
        r = q4_element(e, X, u, v, conn, B, A0, gamma, k_hg, Le, mu, K, rho, cd, b1, b2, beta, vis)
        fe[e, 0, 0], fe[e, 0, 1], fe[e, 1, 0], fe[e, 1, 1] = r[0], r[1], r[2], r[3]
        fe[e, 2, 0], fe[e, 2, 1], fe[e, 3, 0], fe[e, 3, 1] = r[4], r[5], r[6], r[7]
        J_el[e] = r[8]
        e_work[e] = r[12]
        vis[e, 0], vis[e, 1], vis[e, 2], vis[e, 3], vis[e, 4], vis[e, 5] = r[13], r[14], r[15], r[16], r[17], r[18]
        if with_energy:
            e_strain[e] = r[9]
            e_hg[e] = r[10]
            e_vd[e] = r[11] * dt


@njit(cache=True)
def element_forces_scatter(X, u, v, conn, B, A0, gamma, k_hg, Le, mu, K, rho, cd, b1, b2, beta, dt, with_energy,
                           f_int, vis, J_el, e_strain, e_hg, e_vd):
    """Serial twin of :func:`element_forces` + :func:`gather`: scatters straight into ``f_int``
    (n_nodes, 2), zeroed first, in ascending element order (bit-identical to the gather), and
    returns the sum over elements (ascending) of ``e_work`` (W/m)."""
    f_int[:] = 0.0
    work = 0.0
    for e in range(conn.shape[0]):
        r = q4_element(e, X, u, v, conn, B, A0, gamma, k_hg, Le, mu, K, rho, cd, b1, b2, beta, vis)
        n0, n1, n2, n3 = np.uint64(conn[e, 0]), np.uint64(conn[e, 1]), np.uint64(conn[e, 2]), np.uint64(conn[e, 3])
        f_int[n0, 0] += r[0]
        f_int[n0, 1] += r[1]
        f_int[n1, 0] += r[2]
        f_int[n1, 1] += r[3]
        f_int[n2, 0] += r[4]
        f_int[n2, 1] += r[5]
        f_int[n3, 0] += r[6]
        f_int[n3, 1] += r[7]
        J_el[e] = r[8]
        work += r[12]
        vis[e, 0], vis[e, 1], vis[e, 2], vis[e, 3], vis[e, 4], vis[e, 5] = r[13], r[14], r[15], r[16], r[17], r[18]
        if with_energy:
            e_strain[e] = r[9]
            e_hg[e] = r[10]
            e_vd[e] = r[11] * dt
    return work


@njit(cache=True, parallel=True)
def gather(fe, node_ptr, node_slot, f_int):
    """Race-free assembly: node n sums the slots ``node_slot[node_ptr[n]:node_ptr[n+1]]`` (flat
    indices e * n_per + a into ``fe``) in ascending element order.

    Fills ``f_int`` (n_nodes, dim), N/m.
    """
    flat = fe.reshape(-1, fe.shape[2])
    dim = fe.shape[2]
    for n in prange(f_int.shape[0]):
        for d in range(dim):
            s = 0.0
            for k in range(node_ptr[n], node_ptr[n + 1]):
                s += flat[node_slot[k], d]
            f_int[n, d] = s

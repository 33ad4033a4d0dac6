r"""NumPy twins of the compiled kernels: plainly written, obviously correct, slow. Tests only.

Q4 element (plane strain, total Lagrangian, one point at the centroid)::

    3 ---- 2      x_a = X_a + u_a (current positions of the 4 nodes, m)
    |  e   |      F = sum_a x_a (x) dN_a/dX  (2x2, embedded in 3x3 with F33 = 1)
    0 ---- 1      Fdot = sum_a v_a (x) dN_a/dX,  l = Fdot F^-1,  tr D = tr l

    tau  = mu dev(J^(-2/3) F F^T) + K J (J - 1) I + J (sigma_v I + sigma_d)   (Kirchhoff, Pa)
    sigma_v = rho L_e (b1 c_d - b2^2 L_e min(0, tr D)) tr D               (bulk viscosity, Pa)
    sigma_d = td (2 mu dev D + K tr D I),  D = sym l                    (stiffness damping, Pa)
    P    = tau F^-T                                                        (first Piola, Pa)
    f_a  = A0 P dN_a/dX + k_hg (gamma . x + td gamma . v) gamma_a        (N/m per unit depth)

Energies per element: strain A0 psi(F), hourglass 0.5 k_hg |gamma . x|^2 (J/m), viscous power
(sigma_v tr D + sigma_d : D) J A0 + td k_hg |gamma . v|^2 (W/m).

Contact with the rigid plane y = 0 moving at v_s along x (one node, see :func:`contact_node`).
"""
from __future__ import annotations

import numpy as np

from detachwave.material.neo_hookean import NeoHookean


def deformation_gradient_3d(F2: np.ndarray) -> np.ndarray:
    """(2, 2) in-plane F -> (3, 3) plane-strain F with F33 = 1."""
    F = np.eye(3)
    F[:2, :2] = F2
    return F


def q4_element_force(x_nodes, v_nodes, B, A0, gamma, k_hg, Le, material: NeoHookean,
                     b1=0.0, b2=0.0, td=0.0):
    """Internal nodal forces of one Q4 element.

    Parameters
    ----------
    x_nodes, v_nodes : (4, 2) current positions (m) and velocities (m/s) of the element nodes
    B : (2, 4) dN_a/dX_J at the centroid (1/m); A0 reference area (m^2)
    gamma : (4,) hourglass base vector; k_hg hourglass stiffness (N/m^2); Le length (m)
    material : NeoHookean; b1, b2 bulk viscosity coefficients (1); td the stiffness-proportional damping time (s)

    Returns
    -------
    f : (4, 2) nodal forces (N/m); J; strain energy (J/m); hourglass energy (J/m); viscous power (W/m)
    """
    F2 = x_nodes.T @ B.T                        # F_iJ = sum_a x_ai B_Ja
    Fdot2 = v_nodes.T @ B.T
    F = deformation_gradient_3d(F2)
    J = np.linalg.det(F)
    if not J > 0:
        return np.zeros((4, 2)), J, 0.0, 0.0, 0.0
    l = np.zeros((3, 3))
    l[:2, :2] = Fdot2 @ np.linalg.inv(F2)
    trD = np.trace(l)
    mu, K, rho = material.shear_modulus, material.bulk_modulus, material.density
    cd = material.wave_speeds().longitudinal
    sigma_v = rho * Le * (b1 * cd - b2 ** 2 * Le * min(0.0, trD)) * trD
    D = 0.5 * (l + l.T)
    sigma_d = td * (2.0 * mu * (D - trD / 3.0 * np.eye(3)) + K * trD * np.eye(3))
    tau = material.kirchhoff_stress(F) + J * (sigma_v * np.eye(3) + sigma_d)
    P = tau @ np.linalg.inv(F).T
    q = gamma @ x_nodes                         # (2,) hourglass mode amplitudes (m)
    qdot = gamma @ v_nodes                      # (2,) their rates (m/s)
    f = A0 * (P[:2, :2] @ B).T + k_hg * np.outer(gamma, q + td * qdot)
    power = (sigma_v * trD + np.sum(sigma_d * D)) * J * A0 + td * k_hg * qdot @ qdot
    return f, J, A0 * material.strain_energy(F), 0.5 * k_hg * q @ q, power


def internal_forces(model, u, v, b1=0.0, b2=0.0, td=0.0):
    """Assembled internal forces of a Q4 model, element by element in a Python loop.

    Returns f_int (n_nodes, 2) (N/m), J (n_el,), strain, hourglass energies (n_el,) (J/m) and
    viscous power (n_el,) (W/m).
    """
    X, conn = model.mesh.nodes, model.mesh.elements
    ne = conn.shape[0]
    f_int = np.zeros_like(X)
    J = np.zeros(ne)
    es, eh, pv = np.zeros(ne), np.zeros(ne), np.zeros(ne)
    for e in range(ne):
        nodes = conn[e]
        f, J[e], es[e], eh[e], pv[e] = q4_element_force(
            X[nodes] + u[nodes], v[nodes], model.B[e], model.area[e], model.gamma[e], model.k_hg[e],
            model.length[e], model.material, b1, b2, td)
        f_int[nodes] += f
    return f_int, J, es, eh, pv


def shape_gradients(x_nodes: np.ndarray):
    """dN_a/dX (2, 4) at the centroid and the area of a bilinear quad, from the isoparametric map
    written out directly (independent of :func:`detachwave.model.q4_geometry`)."""
    xi = np.array([-1.0, 1.0, 1.0, -1.0])
    eta = np.array([-1.0, -1.0, 1.0, 1.0])
    dN = 0.25 * np.vstack([xi, eta])            # dN/dxi, dN/deta at (0, 0)
    jac = dN @ x_nodes                          # [[dx/dxi, dy/dxi], [dx/deta, dy/deta]]
    B = np.linalg.solve(jac, dN)
    # shoelace area
    xs, ys = x_nodes[:, 0], x_nodes[:, 1]
    area = 0.5 * np.sum(xs * np.roll(ys, -1) - np.roll(xs, -1) * ys)
    return B, area


def contact_node(y_now, vx_trial, vy_trial, vs, m, dt, dt_avg, mu_s, mu_k, decay=0.0, k_pen=0.0):
    """The contact rule for one candidate node against the plane y = 0 moving at vs.

    Kinematic (k_pen == 0): if the predicted position y_now + dt vy_trial is below the plane, the
    normal force N = m dv / dt_avg puts it exactly on the plane. Penalty (k_pen > 0): N = -k_pen y_now
    for y_now < 0. With N > 0: the tangential force that makes the node move with the plane is
    T = -m (vx_trial - vs) / dt_avg; stick if |T| <= mu_s N, else slip with
    T = -sign(w) mu(|w|) N, mu = mu_k + (mu_s - mu_k) exp(-decay |w|), w = vx_trial - vs.

    Returns (vx, vy, status, N, T): corrected velocities (m/s), 0 open / 1 stick / 2 slip, forces (N/m).
    """
    vx, vy = vx_trial, vy_trial
    if k_pen > 0:
        N = -k_pen * y_now if y_now < 0 else 0.0
        vy = vy + N * dt_avg / m
    else:
        y_pred = y_now + dt * vy_trial
        N = 0.0
        if y_pred < 0:
            vy = -y_now / dt                    # lands exactly on y = 0
            N = m * (vy - vy_trial) / dt_avg
    if N <= 0:
        return vx_trial, vy, 0, 0.0, 0.0
    w = vx_trial - vs
    T = -m * w / dt_avg
    if abs(T) <= mu_s * N:
        return vs, vy, 1, N, T
    mu = mu_k if decay == 0 else mu_k + (mu_s - mu_k) * np.exp(-decay * abs(w))
    T = -np.sign(w) * mu * N
    return vx_trial + T * dt_avg / m, vy, 2, N, T


# --------------------------------------------------------------------------- Prony series (twin)
def _sym3(r):
    """3x3 symmetric tensor from (t11, t22, t33, t12[, t13, t23])."""
    t = np.diag([r[0], r[1], r[2]])
    t[0, 1] = t[1, 0] = r[3]
    if len(r) > 4:
        t[0, 2] = t[2, 0] = r[4]
        t[1, 2] = t[2, 1] = r[5]
    return t


def _comps(t, three_d):
    c = [t[0, 0], t[1, 1], t[2, 2], t[0, 1]]
    return c + [t[0, 2], t[1, 2]] if three_d else c


def _dev(t):
    return t - np.trace(t) / 3.0 * np.eye(3)


def prony_point(F, material: NeoHookean, st_row, ppar, dt, three_d=False):
    """The Prony series at one point, written directly from the hereditary form (Simo & Hughes
    1998, 10.3; docs/viscoelasticity.md): F (3, 3), ``st_row`` the element's state (S0^n, h_i^n,
    shift; the layout of :mod:`detachwave.kernels.viscoelastic`), ``ppar`` (3, nt), dt (s).

    Returns (tau_pr, new state row (float32-rounded, as the kernels store it), energy shift per
    unit reference volume (J/m^3)): tau_pr the overstress tau_ve - tau0 (Kirchhoff, Pa) with
    tau_ve = g_inf dev tau0 + dev(F H F^T) + (k_inf p0 + H_p) I, H = sum_i h_i^{n+1}.
    """
    g, k, tau = ppar
    nt = g.size
    nd = 6 if three_d else 4
    vol = bool(np.any(k > 0))                   # the pressure is kept only with bulk terms
    nc = nd + vol
    mu, K = material.shear_modulus, material.bulk_modulus
    J = np.linalg.det(F)
    tau0 = material.kirchhoff_stress(F)
    p0 = np.trace(tau0) / 3.0
    d0 = tau0 - p0 * np.eye(3)
    Fi = np.linalg.inv(F)
    S0 = Fi @ d0 @ Fi.T
    S0p, p0p = _sym3(st_row[:nd]), (st_row[nd] if vol else 0.0)
    H, Hp = np.zeros((3, 3)), 0.0
    new = np.zeros(len(st_row))
    new[:nd] = _comps(S0, three_d)
    if vol:
        new[nd] = p0
    shift = g.sum() * (0.5 * mu * (J ** (-2.0 / 3.0) * np.sum(F * F) - 3.0)) + k.sum() * 0.5 * K * (J - 1.0) ** 2
    for i in range(nt):
        r = st_row[nc * (1 + i):nc * (2 + i)]
        x = dt / tau[i]
        e = np.exp(-x)
        f = -np.expm1(-x) / x
        h = e * _sym3(r[:nd]) + g[i] * f * (S0 - S0p)
        hp = e * r[nd] + k[i] * f * (p0 - p0p) if vol else 0.0
        H, Hp = H + h, Hp + hp
        new[nc * (1 + i):nc * (1 + i) + nd] = _comps(h, three_d)
        if vol:
            new[nc * (1 + i) + nd] = hp
    new = new.astype(np.float32).astype(float)
    for i in range(nt):                          # branch energies from the stored (rounded) state
        r = new[nc * (1 + i):nc * (2 + i)]
        X = F @ _sym3(r[:nd]) @ F.T
        if g[i] > 0:
            shift -= np.sum(_dev(X) ** 2) / (4.0 * g[i] * mu)
        if k[i] > 0:
            shift -= r[nd] ** 2 / (2.0 * k[i] * K)
    tau_ve = (1.0 - g.sum()) * d0 + _dev(F @ H @ F.T) + ((1.0 - k.sum()) * p0 + Hp) * np.eye(3)
    return tau_ve - tau0, new, shift


def internal_forces_prony(model, u, v, st_rows, ppar, dt, b1=0.0, b2=0.0, td=0.0):
    """:func:`internal_forces` with the Prony series (Q4): the elastic-viscous forces of
    :func:`q4_element_force` plus A0 tau_pr F^-T B. ``st_rows`` (n_el, n_rows) the state before the
    step (:func:`detachwave.kernels.viscoelastic.rows`), dt = t_n - t_{n-1} (s).

    Returns f_int (n_nodes, 2) (N/m), the new state rows (the last column the energy shift, J/m) and
    the overstress's part A0 P_pr (n_el, 2, 2) (N/m) of the kept viscous stress.
    """
    X, conn = model.mesh.nodes, model.mesh.elements
    f_int, *_ = internal_forces(model, u, v, b1, b2, td)
    new_rows = np.zeros_like(st_rows)
    VP = np.zeros((conn.shape[0], 2, 2))
    for e in range(conn.shape[0]):
        nodes = conn[e]
        F = deformation_gradient_3d((X[nodes] + u[nodes]).T @ model.B[e].T)
        tau_pr, new, shift = prony_point(F, model.material, st_rows[e], ppar, dt)
        P = tau_pr @ np.linalg.inv(F).T
        VP[e] = model.area[e] * P[:2, :2]
        f_int[nodes] += (VP[e] @ model.B[e]).T
        new[-1] = np.float32(shift * model.area[e])
        new_rows[e] = new
    return f_int, new_rows, VP


def internal_forces_prony_h8(u, v, conn, B, V0, hX, k_hg, Le, material, cd, b1, b2, td, st_rows, ppar, dt):
    """The H8 twin with the Prony series: the forces of
    :func:`detachwave.kernels.h8.internal_forces_reference` plus V0 tau_pr F^-T B (N), ``st_rows``
    (n_el, n_rows) the state before the step, dt = t_n - t_{n-1} (s).

    Returns f_int (n_nodes, 3) (N) and the new state rows (the last column the energy shift, J).
    """
    from detachwave.kernels.h8 import internal_forces_reference

    f = internal_forces_reference(u, v, conn, B, V0, hX, k_hg, Le, material, cd, b1, b2, td)
    new_rows = np.zeros_like(st_rows)
    for e in range(conn.shape[0]):
        F = np.eye(3) + u[conn[e]].T @ B[e].T
        tau_pr, new, shift = prony_point(F, material, st_rows[e], ppar, dt, three_d=True)
        P = tau_pr @ np.linalg.inv(F).T
        f[conn[e]] += V0[e] * (P @ B[e]).T
        new[-1] = np.float32(shift * V0[e])
        new_rows[e] = new
    return f, new_rows

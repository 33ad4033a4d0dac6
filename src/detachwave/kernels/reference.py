r"""NumPy twins of the compiled kernels: plainly written, obviously correct, slow. Tests only.

Q4 element (plane strain, total Lagrangian, one point at the centroid)::

    3 ---- 2      x_a = X_a + u_a (current positions of the 4 nodes, m)
    |  e   |      F = sum_a x_a (x) dN_a/dX  (2x2, embedded in 3x3 with F33 = 1)
    0 ---- 1      Fdot = sum_a v_a (x) dN_a/dX,  l = Fdot F^-1,  tr D = tr l

    tau  = mu dev(J^(-2/3) F F^T) + K J (J - 1) I + J (sigma_v I + sigma_d)   (Kirchhoff, Pa)
    sigma_v = rho L_e (b1 c_d - b2^2 L_e min(0, tr D)) tr D               (bulk viscosity, Pa)
    sigma_d = beta (2 mu dev D + K tr D I),  D = sym l                    (stiffness damping, Pa)
    P    = tau F^-T                                                        (first Piola, Pa)
    f_a  = A0 P dN_a/dX + k_hg (gamma . x + beta gamma . v) gamma_a        (N/m per unit depth)

Energies per element: strain A0 psi(F), hourglass 0.5 k_hg |gamma . x|^2 (J/m), viscous power
(sigma_v tr D + sigma_d : D) J A0 + beta k_hg |gamma . v|^2 (W/m).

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
                     b1=0.0, b2=0.0, beta=0.0):
    """Internal nodal forces of one Q4 element.

    Parameters
    ----------
    x_nodes, v_nodes : (4, 2) current positions (m) and velocities (m/s) of the element nodes
    B : (2, 4) dN_a/dX_J at the centroid (1/m); A0 reference area (m^2)
    gamma : (4,) hourglass base vector; k_hg hourglass stiffness (N/m^2); Le length (m)
    material : NeoHookean; b1, b2 bulk viscosity coefficients (1); beta damping time (s)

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
    sigma_d = beta * (2.0 * mu * (D - trD / 3.0 * np.eye(3)) + K * trD * np.eye(3))
    tau = material.kirchhoff_stress(F) + J * (sigma_v * np.eye(3) + sigma_d)
    P = tau @ np.linalg.inv(F).T
    q = gamma @ x_nodes                         # (2,) hourglass mode amplitudes (m)
    qdot = gamma @ v_nodes                      # (2,) their rates (m/s)
    f = A0 * (P[:2, :2] @ B).T + k_hg * np.outer(gamma, q + beta * qdot)
    power = (sigma_v * trD + np.sum(sigma_d * D)) * J * A0 + beta * k_hg * qdot @ qdot
    return f, J, A0 * material.strain_energy(F), 0.5 * k_hg * q @ q, power


def internal_forces(model, u, v, b1=0.0, b2=0.0, beta=0.0):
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
            model.length[e], model.material, b1, b2, beta)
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

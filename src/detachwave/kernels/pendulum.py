r"""The pendulum arm of ``loading.mode = "pendulum"``: its compiled sub-steps inside the step loop
(:func:`detachwave.kernels.step.advance`), 2D and 3D alike.

The body's anchor nodes move rigidly with an arm that pivots about ``P`` in the plane (x, z) (z the
last axis: y in 2D, z in 3D; the rotation axis is y in 3D)::

    x_i(theta) = P + R(theta) (X_i - Q),   R(theta) (a, c) = (a cos theta + c sin theta, -a sin theta + c cos theta)

``Q`` the pivot in the reference configuration, ``P = Q - d e_z`` the actual pivot (the arc's
lowest point is ``d`` below first touch); theta > 0 moves the sample towards -x, so the substrate
moves along +x relative to the sample, as in the two-step procedure. d x_i / d theta =
(r_z, -r_x) with r = x_i - P, so the generalized force of nodal forces F_i is
tau = sum_i F_i . (r_z, -r_x) (N m / m in 2D, N m in 3D).

The arm with its anchor nodes is one rigid body about the pivot; its equation, with the same
central difference as the body (n the step, dt_avg = (dt + dt_prev)/2)::

    I_tot (omega_{n+1/2} - omega_{n-1/2}) / dt_avg = -m g l_c sin theta_n + tau_n
    theta_{n+1} = theta_n + dt omega_{n+1/2}

I_tot = I_arm + sum_anchor m_i |r_i|^2 (the anchor masses ride on the arm), tau_n the torque of the
forces the rest of the body exerts on the anchor nodes (-f_int + f_ext at u_n). The anchors are
then driven to x_i(theta_{n+1}) like prescribed displacements (:func:`prescribe`), which books the
work of the arm on the body in ALLWK: so the arm's energy enters the body's balance as external
work, and the arm's energy 0.5 I_arm omega_{n-1/2} omega_{n+1/2} + m g l_c (1 - cos theta_n) falls
by what the body gains (to O(dt^2)).

``arm`` (float64, indices ``R_*``): the state; ``apar`` (indices ``Q_*``): the parameters.
"""
from __future__ import annotations

import numpy as np
from numba import njit

# --- arm state (arm[...]) ---
R_THETA = 0          # rad, theta at the clock's time (t_{n+1} after a step)
R_OMEGA = 1          # rad/s, omega_{n+1/2} of the last step (before the first step: omega_{-1/2})
R_THETA_PREV = 2     # rad, theta_n: the angle at the start of the last step (the energies' time)
R_OMEGA_PREV = 3     # rad/s, omega_{n-1/2}
R_ALPHA = 4          # rad/s^2, the last step's angular acceleration
R_TORQUE = 5         # N m/m (2D) or N m (3D), torque of the body's forces on the anchors, last step
N_ARM = 6
# --- arm parameters (apar[...]) ---
Q_PX, Q_PZ = 0, 1          # m, the actual pivot P (x, z)
Q_QX, Q_QZ = 2, 3          # m, the pivot in the reference configuration Q (x, z)
Q_INERTIA = 4              # kg m^2/m (2D) or kg m^2 (3D), I_tot: the arm's and the anchor masses'
Q_GRAVITY_MOMENT = 5       # N m/m or N m: m g l_c, the arm's weight times its centre-of-mass distance
N_APAR = 6


@njit(cache=True)
def rigid_position(X, i, theta, apar, out):
    """x_i(theta) (the arm's rigid map) of reference node ``i`` into ``out`` (dim,)."""
    z = X.shape[1] - 1
    a = X[i, 0] - apar[Q_QX]
    c = X[i, z] - apar[Q_QZ]
    co, si = np.cos(theta), np.sin(theta)
    for d in range(X.shape[1]):
        out[d] = X[i, d]
    out[0] = apar[Q_PX] + a * co + c * si
    out[z] = apar[Q_PZ] - a * si + c * co


@njit(cache=True)
def arm_step(X, u, f_int, f_ext, an, arm, apar, dt, dt_avg):
    """The arm's angular update of one step: the torque at u_n, omega_{n+1/2} and theta_{n+1}."""
    z = X.shape[1] - 1
    ext = f_ext.shape[0] > 0
    tau = 0.0
    for k in range(an.shape[0]):
        i = an[k]
        rx = X[i, 0] + u[i, 0] - apar[Q_PX]
        rz = X[i, z] + u[i, z] - apar[Q_PZ]
        fx = -f_int[i, 0] + (f_ext[i, 0] if ext else 0.0)
        fz = -f_int[i, z] + (f_ext[i, z] if ext else 0.0)
        tau += fx * rz - fz * rx
    theta = arm[R_THETA]
    alpha = (tau - apar[Q_GRAVITY_MOMENT] * np.sin(theta)) / apar[Q_INERTIA]
    arm[R_OMEGA_PREV] = arm[R_OMEGA]
    arm[R_OMEGA] += dt_avg * alpha
    arm[R_THETA_PREV] = theta
    arm[R_THETA] = theta + dt * arm[R_OMEGA]
    arm[R_ALPHA] = alpha
    arm[R_TORQUE] = tau


@njit(cache=True)
def prescribe(X, u, v, vn, mass, an, arm, apar, dt, dt_prev, dt_avg):
    """The anchor nodes driven to x_i(theta_{n+1}) over the step (every component); returns the
    reaction's work (over (du_{n-1/2} + du_{n+1/2}) / 2) and its part over du_{n+1/2}, booked as
    :func:`detachwave.kernels.step._prescribe` books them."""
    dim = X.shape[1]
    target = np.empty(dim)
    theta = arm[R_THETA]
    wk = wk_ahead = 0.0
    for k in range(an.shape[0]):
        i = an[k]
        rigid_position(X, i, theta, apar, target)
        for d in range(dim):
            w = (target[d] - X[i, d] - u[i, d]) / dt
            reaction = mass[i] * (w - vn[i, d]) / dt_avg
            vn[i, d] = w
            wk += reaction * 0.5 * (dt_prev * v[i, d] + dt * w)
            wk_ahead += reaction * 0.5 * dt * w
    return wk, wk_ahead


def arm_energy(arm: np.ndarray, inertia_arm: float, gravity_moment: float) -> float:
    """The arm's energy at the start of the last step t_n (J/m in 2D, J in 3D): 0.5 I_arm
    omega_{n-1/2} omega_{n+1/2} + m g l_c (1 - cos theta_n), the product form of ALLKE."""
    return float(0.5 * inertia_arm * arm[R_OMEGA_PREV] * arm[R_OMEGA]
                 + gravity_moment * (1.0 - np.cos(arm[R_THETA_PREV])))


def rigid_motion(X: np.ndarray, apar: np.ndarray, theta: float) -> tuple[np.ndarray, np.ndarray]:
    """(x(theta), d x / d theta) of every reference position ``X`` (n, dim) on the arm's rigid
    map (m, m/rad): NumPy, for the setup and the recorder."""
    z = X.shape[1] - 1
    a, c = X[:, 0] - apar[Q_QX], X[:, z] - apar[Q_QZ]
    co, si = np.cos(theta), np.sin(theta)
    x = np.array(X, dtype=float)
    x[:, 0] = apar[Q_PX] + a * co + c * si
    x[:, z] = apar[Q_PZ] - a * si + c * co
    rate = np.zeros_like(x)
    rate[:, 0] = x[:, z] - apar[Q_PZ]
    rate[:, z] = -(x[:, 0] - apar[Q_PX])
    return x, rate

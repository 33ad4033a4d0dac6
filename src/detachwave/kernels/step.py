r"""Compiled central-difference time stepping with lumped mass, 2D (Q4, plane strain) and 3D (H8).

One step, n -> n+1, is made of named sub-steps::

    forces      f_int(u_n, v_{n-1/2})                       element pass (kernels.elements)
    predictor   v* = v_{n-1/2} + dt_avg (f_ext - f_int)/m   (mass damping alpha in step I)
    constraints prescribed displacements, then the contact correction on candidate nodes
                against the rigid plane normal to the last axis (y = 0 in 2D, z = 0 in 3D)
    update      u_{n+1} = u_n + dt v_{n+1/2}

The dimension is that of the arrays (``u.shape[1]``): one loop and one contact kernel serve both
element families (:mod:`detachwave.kernels.elements`). The substrate moves along +x; in 3D
friction is a vector in the plane (isotropic), with its y component in ``acc[A_FTY]``.

Energies use v_n = (v_{n-1/2} + v_{n+1/2}) / 2 and the work of each constraint force f_n over
(du_{n-1/2} + du_{n+1/2}) / 2, which closes the discrete balance to O(dt^2).

Scalar parameters travel in ``par`` (float64 array, indices ``P_*`` below) and accumulators in
``acc`` (indices ``A_*``), so the kernels stay pure functions of arrays and scalars.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from detachwave.kernels import friction as FR
from detachwave.kernels import pendulum as PD
from detachwave.kernels import self_contact
from detachwave.kernels.elements import element_forces, element_forces_scatter, gather

_FM = {"contract"}     # FMA contraction, no reassociation (see kernels.blocks)

# --- par indices ---
P_MU, P_BULK, P_RHO, P_CD, P_B1, P_B2 = 0, 1, 2, 3, 4, 5   # Pa, Pa, kg/m^3, m/s, 1, 1
P_MU_S, P_MU_K, P_DECAY = 6, 7, 8
P_V, P_T_SLIDE, P_RAMP = 9, 10, 11
P_ALPHA, P_T_ALPHA_END = 12, 13
P_PENALTY = 14                  # 0 = kinematic, 1 = penalty
P_STIFFNESS_DAMPING_TIME = 15   # s, the stiffness-proportional (Kelvin-Voigt) damping time
P_LAW = 16                      # friction law (kernels.friction.LAWS): 0 coulomb, 1 slip weakening
P_DC = 17                       # m, slip-weakening distance D_c
P_PC_LENGTH = 18                # m, Prakash-Clifton slip length L of the normal-force regularization (0 = off)
P_PC_VREF = 19                  # m/s, Prakash-Clifton reference velocity v*
P_MAT_LAW = 20                  # the elastic law (kernels.hyperelastic): 0 neo_hookean, 1 mooney_rivlin, 2 yeoh
P_C10, P_C01, P_C20, P_C30 = 21, 22, 23, 24     # Pa, its Abaqus coefficients (P_MU, P_BULK: mu0, K0)
N_PAR = 25
# --- acc indices ---
A_WK, A_FD, A_VD_DAMP, A_SUB_X, A_SUB_V, A_FN, A_FT = 0, 1, 2, 3, 4, 5, 6
A_WK_AHEAD, A_FD_AHEAD = 7, 8     # the parts of the last step's work booked over du_{n+1/2}
A_VD = 9                          # work of the viscous forces (bulk viscosity, Kelvin-Voigt), up to t_n
A_FTY = 10                        # 3D: the tangential contact force along y (N)
N_ACC = 11


@njit(cache=True)
def smooth_step(s):
    """Abaqus smooth step: 0 for s <= 0, 1 for s >= 1, s^3 (10 - 15 s + 6 s^2) between."""
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


@njit(cache=True)
def amplitude(kind, t0, t1, t):
    """kind 0: smooth step from t0 to t1; kind 1: raised-cosine pulse on [t0, t1]; 2: constant 1."""
    if kind == 0:
        return smooth_step((t - t0) / (t1 - t0))
    if kind == 1:
        if t <= t0 or t >= t1:
            return 0.0
        return 0.5 * (1.0 - np.cos(2.0 * np.pi * (t - t0) / (t1 - t0)))
    return 1.0


@njit(cache=True)
def substrate_velocity(par, t):
    return par[P_V] * smooth_step((t - par[P_T_SLIDE]) / par[P_RAMP])


@njit(cache=True, fastmath=_FM, error_model="numpy")
def _predict(f_int, f_ext, mass, v, vn, dt_avg, alpha):
    """vn = ((1 - alpha dt/2) v + dt (f_ext - f_int)/m) / (1 + alpha dt/2); subnormals flushed
    (|w| < 1e-200 -> 0; NaN stays NaN). Unrolled per dimension so that the node loop vectorizes;
    an all-zero ``f_ext`` may be passed as an empty (0, dim) array, which skips reading it (the
    same bits: dt/m (0 - f) = -dt/m f)."""
    c0 = 1.0 - 0.5 * alpha * dt_avg
    c1 = 1.0 / (1.0 + 0.5 * alpha * dt_avg)
    ext = f_ext.shape[0] > 0
    if v.shape[1] == 2:
        for i in range(v.shape[0]):
            s = dt_avg / mass[i]
            a0, a1 = (f_ext[i, 0], f_ext[i, 1]) if ext else (0.0, 0.0)
            w0 = (c0 * v[i, 0] + s * (a0 - f_int[i, 0])) * c1
            w1 = (c0 * v[i, 1] + s * (a1 - f_int[i, 1])) * c1
            vn[i, 0] = 0.0 if abs(w0) < 1e-200 else w0
            vn[i, 1] = 0.0 if abs(w1) < 1e-200 else w1
    else:
        for i in range(v.shape[0]):
            s = dt_avg / mass[i]
            a0, a1, a2 = (f_ext[i, 0], f_ext[i, 1], f_ext[i, 2]) if ext else (0.0, 0.0, 0.0)
            w0 = (c0 * v[i, 0] + s * (a0 - f_int[i, 0])) * c1
            w1 = (c0 * v[i, 1] + s * (a1 - f_int[i, 1])) * c1
            w2 = (c0 * v[i, 2] + s * (a2 - f_int[i, 2])) * c1
            vn[i, 0] = 0.0 if abs(w0) < 1e-200 else w0
            vn[i, 1] = 0.0 if abs(w1) < 1e-200 else w1
            vn[i, 2] = 0.0 if abs(w2) < 1e-200 else w2


@njit(cache=True)
def _prescribe(u, v, vn, mass, pn, pd, pscale, pkind, pt0, pt1, t_next, dt, dt_prev, dt_avg, acc):
    """Prescribed displacement u[pn, pd] = pscale * amplitude(t_next); books the reaction's work."""
    for k in range(pn.shape[0]):
        i, d = pn[k], pd[k]
        target = pscale[k] * amplitude(pkind[k], pt0[k], pt1[k], t_next)
        w = (target - u[i, d]) / dt
        reaction = mass[i] * (w - vn[i, d]) / dt_avg
        vn[i, d] = w
        acc[A_WK] += reaction * 0.5 * (dt_prev * v[i, d] + dt * w)
        acc[A_WK_AHEAD] += reaction * 0.5 * dt * w


@njit(cache=True)
def _contact(X, u, v, vn, mass, cand, k_pen, par, vs_prev, vs, dt, dt_prev, dt_avg, status, f_n, f_t, acc):
    """One contact correction with a fresh friction state (:func:`contact_with_state` with
    fr = 0): the contact rule of one step as the rule tests call it; the laws with a history
    (slip weakening, the regularization) need the loop's state."""
    fr = np.zeros((cand.shape[0], FR.N_STATE))
    contact_with_state(X, u, v, vn, mass, cand, k_pen, par, vs_prev, vs, dt, dt_prev, dt_avg, status, f_n, f_t,
                       acc, fr)


@njit(cache=True)
def contact_with_state(X, u, v, vn, mass, cand, k_pen, par, vs_prev, vs, dt, dt_prev, dt_avg, status, f_n, f_t,
                       acc, fr):
    """Contact correction against the rigid plane normal to the last axis (y = 0 in 2D, z = 0 in
    3D) moving at vs along x; the tangential components are the others (x; x and y).

    Kinematic (par[P_PENALTY] == 0): a candidate whose predicted position penetrates gets the
    normal force that puts it on the plane; penalty: N = k_pen * penetration at u_n. Friction from
    :func:`detachwave.kernels.friction.tangential` (law par[P_LAW], on the slip magnitude, the
    force against the trial slip): coulomb sticks while the force needed to keep the node moving
    with the plane is <= mu_s N, else slips with mu N, mu from the exponential-decay law (mu = mu_k
    when decay = 0); slip weakening uses mu(s) for both, s the slip since the last stick in ``fr``
    (n_c, N_STATE), which also holds the Prakash-Clifton N_eff (par[P_PC_LENGTH] > 0).
    Fills ``status`` (n_c,) (0 open, 1 stick, 2 slip), ``f_n`` (n_c,) and ``f_t`` (n_c, dim - 1)
    (N/m in 2D, N in 3D, on the elastomer); books the substrate's work (acc[A_WK]) and the
    frictional dissipation (acc[A_FD]) over (du_{n-1/2} + du_{n+1/2}) / 2, and the force sums.
    """
    a = u.shape[1] - 1                                  # the normal axis
    two = a == 2                                        # two tangential components
    mu_s, mu_k, decay = par[P_MU_S], par[P_MU_K], par[P_DECAY]
    law, d_c, pc_len, pc_vref = int(par[P_LAW]), par[P_DC], par[P_PC_LENGTH], par[P_PC_VREF]
    tracked = law != FR.LAW_COULOMB or pc_len > 0.0        # coulomb alone keeps no state
    penalty = par[P_PENALTY] > 0.5
    fn_sum = ftx_sum = fty_sum = 0.0
    for k in range(cand.shape[0]):
        i = cand[k]
        m = mass[i]
        z_now = X[i, a] + u[i, a]
        fn = 0.0
        if penalty:
            if z_now < 0.0:
                fn = -k_pen[k] * z_now
                vn[i, a] += fn * dt_avg / m
        elif z_now + dt * vn[i, a] < 0.0:
            dv = -(z_now + dt * vn[i, a]) / dt
            vn[i, a] += dv
            fn = m * dv / dt_avg
        rate = FR.slip_speed(v, i, vs_prev) if pc_len > 0.0 else 0.0   # the previous half step's (regularization)
        if fn <= 0.0:
            status[k] = 0
            f_n[k] = 0.0
            f_t[k, :] = 0.0
            if tracked:
                FR.open_node(fr, k, dt * FR.slip_speed(vn, i, vs), rate, pc_vref, pc_len, dt)
            continue
        fs = FR.friction_normal(fn, fr, k, rate, pc_vref, pc_len, dt)
        status[k], ftx, fty = FR.tangential(vn, i, m, fs, vs, dt, dt_avg, law, mu_s, mu_k, decay, d_c, fr, k, tracked)
        f_n[k] = fn
        f_t[k, 0] = ftx
        fn_sum += fn
        ftx_sum += ftx
        slip_x = 0.5 * (dt_prev * (v[i, 0] - vs_prev) + dt * (vn[i, 0] - vs))
        if two:
            f_t[k, 1] = fty
            fty_sum += fty
            slip_y = 0.5 * (dt_prev * v[i, 1] + dt * vn[i, 1])
            acc[A_FD] -= ftx * slip_x + fty * slip_y
            acc[A_FD_AHEAD] -= 0.5 * dt * (ftx * (vn[i, 0] - vs) + fty * vn[i, 1])
        else:                                           # one component: the 2D loop's arithmetic (its bits)
            acc[A_FD] -= ftx * slip_x
            acc[A_FD_AHEAD] -= ftx * 0.5 * dt * (vn[i, 0] - vs)
        acc[A_WK] += ftx * 0.5 * (dt_prev * vs_prev + dt * vs) + fn * 0.5 * (dt_prev * v[i, a] + dt * vn[i, a])
        acc[A_WK_AHEAD] += 0.5 * dt * (ftx * vs + fn * vn[i, a])
    acc[A_FN] = fn_sum
    acc[A_FT] = ftx_sum
    if two:
        acc[A_FTY] = fty_sum


@njit(cache=True, fastmath=_FM)
def _move(u, vn, dt):
    """u += dt vn (vn = v_{n+1/2}); the caller then swaps the roles of its v and vn arrays."""
    uf = u.reshape(-1)
    vf = vn.reshape(-1)
    for i in range(uf.shape[0]):
        uf[i] += dt * vf[i]


@njit(cache=True)
def restore_roles(v, vn, swapped):
    """After an odd number of role swaps the caller's ``v`` array holds v_{n-1/2}: swap the
    contents back so that ``v`` holds v_{n+1/2} and ``vn`` v_{n-1/2} again (``v``/``vn`` here are
    the loop's current references)."""
    if swapped:
        vf = v.reshape(-1)
        wf = vn.reshape(-1)
        for i in range(vf.shape[0]):
            a = vf[i]
            vf[i] = wf[i]
            wf[i] = a


@njit(cache=True)
def predict_and_prescribe(f_int, f_ext, mass, u, v, vn, pn, pd, pscale, pkind, pt0, pt1, par, acc,
                          t, dt, dt_prev, dt_avg):
    """The predictor (with step-I mass damping) and the prescribed displacements of one step;
    returns the substrate velocity at t + dt/2 for the contact correction (2D and 3D alike)."""
    acc[A_WK_AHEAD] = 0.0
    acc[A_FD_AHEAD] = 0.0
    alpha = par[P_ALPHA] if t < par[P_T_ALPHA_END] else 0.0
    _predict(f_int, f_ext, mass, v, vn, dt_avg, alpha)
    if alpha > 0.0:
        acc[A_VD_DAMP] += _damping_work(mass, v, vn, alpha, dt_avg)
    _prescribe(u, v, vn, mass, pn, pd, pscale, pkind, pt0, pt1, t + dt, dt, dt_prev, dt_avg, acc)
    return substrate_velocity(par, t + 0.5 * dt)


@njit(cache=True)
def finish_step(u, vn, vs, clock, acc):
    """Substrate bookkeeping, the position update u += dt v_{n+1/2} and the clock of one step (2D
    and 3D alike). The caller then swaps its ``v``/``vn`` references (no copy) and, before it
    returns, calls :func:`restore_roles`."""
    dt = clock[1]
    acc[A_SUB_X] += vs * dt
    acc[A_SUB_V] = vs
    _move(u, vn, dt)
    clock[0] += dt
    clock[2] = dt
    clock[3] += 1


@njit(cache=True)
def _damping_work(mass, v, vn, alpha, dt_avg):
    s = 0.0
    for i in range(v.shape[0]):
        for d in range(v.shape[1]):
            w = 0.5 * (v[i, d] + vn[i, d])
            s += mass[i] * w * w
    return alpha * s * dt_avg


@njit(cache=True)
def advance(t_stop, max_steps, serial, clock, X, u, v, vn, f_ext, f_int, vis, mass,
            conn, geo, fe, J_el, e_strain, e_hg, e_vd, node_ptr, node_slot,
            pn, pd, pscale, pkind, pt0, pt1, cand, k_pen, status, f_n, f_t, par, acc, sc, fr, prony, ppar,
            an, arm, apar, cm=()):
    """Step until clock[0] (time, s) >= t_stop or ``max_steps`` steps; returns the steps taken
    (-1 - steps when an element inverts: J <= 0 or NaN).

    Nodal arrays (n_nodes, dim), dim = 2 (Q4) or 3 (H8), SI (m, m/s, N/m in 2D or N in 3D).
    ``conn``, ``geo``: the element layout of the family's ``pack``; ``vis`` the last step's
    viscous stress (:func:`detachwave.kernels.elements.vis_state`); ``fe`` (n_el, nodes x dim)
    (parallel assembly only). ``serial`` selects the one-thread scatter assembly (else parallel
    elements + node gather; the two give bit-identical forces). ``ppar`` (3, nt) the Prony terms
    (g_i, k_i, tau_i) and ``prony`` their state (:mod:`detachwave.kernels.viscoelastic`); nt = 0
    runs the elastic element. ``f_t`` (n_c, dim - 1) and ``fr`` (n_c, kernels.friction.N_STATE)
    the friction forces and state of the candidates (:func:`contact_with_state`). ``an`` the anchor
    nodes of the pendulum arm (:mod:`detachwave.kernels.pendulum`; its state ``arm`` and parameters
    ``apar``), empty for the two-step procedure (then nothing of the arm runs). ``cm`` the elastic
    law's coefficients (:func:`detachwave.kernels.elements.law_coefficients`; () Neo-Hookean): their
    number is the law, so a run compiles its own law's element code only.
    ``clock`` = [t, dt, dt_prev, step]. On return ``v`` holds v_{n+1/2} of the last step and ``vn``
    v_{n-1/2} of it (so KE at the last time = 0.5 m |(v + vn)/2|^2) and e_strain/e_hg/e_vd hold the
    energies at the start of the last step. Inside the loop ``v`` and ``vn`` swap roles every step
    (no copy).
    """
    taken = 0
    swapped = False
    sc_lists, sc_fresh = self_contact.load_lists(sc)   # self-contact candidates of the last call
    mu, bulk, rho, cd, b1, b2 = par[P_MU], par[P_BULK], par[P_RHO], par[P_CD], par[P_B1], par[P_B2]
    stiffness_damping_time = par[P_STIFFNESS_DAMPING_TIME]
    while clock[0] < t_stop * (1.0 - 1e-12) and taken < max_steps:
        t, dt, dt_prev = clock[0], clock[1], clock[2]
        dt_avg = 0.5 * (dt + dt_prev)
        last = clock[0] + dt >= t_stop * (1.0 - 1e-12) or taken + 1 == max_steps
        if serial:
            work, inverted = element_forces_scatter(u, v, conn, geo, mu, bulk, rho, cd, b1, b2, stiffness_damping_time, dt_avg,
                                                    last, f_int, vis, J_el, e_strain, e_hg, e_vd, prony, ppar, dt_prev,
                                                    cm)
        else:
            work, inverted = element_forces(u, v, conn, geo, mu, bulk, rho, cd, b1, b2, stiffness_damping_time, dt_avg,
                                            last, fe, vis, J_el, e_strain, e_hg, e_vd, prony, ppar, dt_prev,
                                            cm)
            gather(fe, node_ptr, node_slot, f_int)
        if clock[3] > 0:                            # the interval [t_{n-1}, t_n] (none before step 0)
            acc[A_VD] += 0.5 * dt_prev * work
        if inverted > 0:
            restore_roles(v, vn, swapped)
            self_contact.store_lists(sc, sc_lists)
            return -1 - taken
        sc_lists = self_contact.apply(X, u, f_int, t, sc, sc_lists, sc_fresh and taken == 0)
        if an.shape[0] > 0:                         # the pendulum arm: omega_{n+1/2}, theta_{n+1}
            PD.arm_step(X, u, f_int, f_ext, an, arm, apar, dt, dt_avg)
        vs = predict_and_prescribe(f_int, f_ext, mass, u, v, vn, pn, pd, pscale, pkind, pt0, pt1, par, acc,
                                   t, dt, dt_prev, dt_avg)
        if an.shape[0] > 0:                         # the anchors ride on the arm
            wk, wk_ahead = PD.prescribe(X, u, v, vn, mass, an, arm, apar, dt, dt_prev, dt_avg)
            acc[A_WK] += wk
            acc[A_WK_AHEAD] += wk_ahead
        if cand.shape[0] > 0:
            contact_with_state(X, u, v, vn, mass, cand, k_pen, par, acc[A_SUB_V], vs, dt, dt_prev, dt_avg,
                               status, f_n, f_t, acc, fr)
        finish_step(u, vn, vs, clock, acc)
        v, vn = vn, v                               # roles swap, no copy (restored on return)
        swapped = not swapped
        taken += 1
    restore_roles(v, vn, swapped)
    self_contact.store_lists(sc, sc_lists)
    return taken

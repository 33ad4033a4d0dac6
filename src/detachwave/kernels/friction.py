r"""Friction laws of the contact against the rigid substrate, 2D and 3D alike (numba, pure functions).

The contact kernel (:func:`detachwave.kernels.step.contact_with_state`, 2D and 3D) finds the
normal force ``fn`` of a candidate node (N/m in 2D, N in 3D) and the trial slip velocity ``w`` (the node's predicted tangential velocity relative to
the substrate, m/s; two components in 3D). The functions here decide stick or slip and the
friction force. In 3D the law acts on the slip magnitude |w| and the force opposes the trial
slip direction (isotropic friction).

Laws (``contact.friction_law``, ``LAWS``):

``coulomb`` (:data:`LAW_COULOMB`, the paper's model)
    stick while the force that holds the node on the substrate is <= mu_s N; else slip with
    mu N against the trial slip, mu = mu_k + (mu_s - mu_k) exp(-decay |w|) (``friction_decay``,
    s/m; decay = 0 is plain static/kinetic Coulomb, mu = mu_k). No length or time scale.

``slip_weakening`` (:data:`LAW_SLIP_WEAKENING`)
    linear slip weakening, mu(s) = mu_s - (mu_s - mu_k) min(s, D_c) / D_c (Ida 1972; Andrews 1976;
    the law of the SCEC/USGS dynamic-rupture benchmarks, Harris et al. 2009, 2018), with D_c
    = ``slip_weakening_distance`` (m) and s the slip path length (m) since the node last stuck
    (see the healing rule). A node sticks while the holding force is <= mu(s) N, else
    slips with mu(s) N. Explicitly in time: mu is evaluated at the slip up to u_n, the position
    the step's forces are computed at, so the slip history is the central-difference (Stormer)
    solution of m x'' = T - mu(x) N and second-order accurate in dt.

    Healing rule (ours; the SCEC benchmarks rupture once and do not heal): *instantaneous
    healing on re-stick*. When a node sticks (status 1) its slip resets to s = 0, so the next
    time it slips it has to overcome mu_s N again and weakens over D_c again: the behaviour of
    the Coulomb law at every stick, to which the law tends as D_c -> 0. s is the tangential path
    of the node relative to the substrate since it last stuck, counted while it slips *and while
    it is open* (status 0): a node that lands again slips on with the strength its path gave it
    and heals when it next sticks. Explicit kinematic contact chatters (nodes open for single
    steps while the body rings): healing on separation, or freezing s while open, makes the law
    follow that chatter. A stiff block launched on the plane (the tests' sliding block, whose
    base nodes are open in 69 % of the steps under 2.3 kPa) stopped 33 % short of the rigid-block
    distance with D_c = 0.1 mm when separation healed and 20 % short with D_c = 0.3 mm when s was
    frozen while open; counting the path while open it follows the rigid block (see the tests).

Prakash-Clifton regularization (``contact.normal_stress_regularization`` L, m; 0 = off), for any
law: the friction strength mu N_eff uses an effective normal force that follows the normal force
N with a lag in slip (Prakash & Clifton 1993; Prakash 1998), in the simplified form of Cochard &
Rice 2000 and Ranjith & Rice 2001, who showed that it regularizes the ill-posed sliding of
dissimilar solids under Coulomb friction::

    d N_eff / dt = -(|v_slip| + v*) / L (N_eff - N)          v* = normal_stress_reference_velocity (m/s)

At small slip rates L / v* is a relaxation time. Each step integrates this exactly over dt with
N and |v_slip| (the slip rate of the previous half step) frozen:
N_eff <- N + (N_eff - N) exp(-(|v_slip| + v*) dt / L), before the stick/slip decision. An open
node has N = 0, so its N_eff relaxes toward 0 by the same law (a node open long enough lands with
no strength, which then builds over a slip L: the law's response to a normal-stress step); the
state starts at N_eff = 0. Without the regularization N_eff = N.

State: per candidate node, a row of the (n_candidates, :data:`N_STATE`) float64 array that the
integrators allocate (``fr_state``), checkpoints keep and the kernels update: ``[S_SLIP]`` the
slip path s (m) since the last stick, ``[S_NEFF]`` N_eff (N/m in 2D, N in 3D). The Coulomb law
without regularization neither reads nor writes it (its results are bit for bit those of the code
before the state existed).

Cohesive zone (:func:`cohesive_zone_length`): the quasi-static estimate of the length over which
a slip-weakening front's strength drops, which a mesh must resolve with N_c = Lambda / h >= 3-5
elements for converged fronts (Day et al. 2005).

References: Ida, J. Geophys. Res. 77 (1972) 3796; Andrews, J. Geophys. Res. 81 (1976) 5679;
Palmer & Rice, Proc. R. Soc. A 332 (1973) 527; Prakash & Clifton, ASME AMD 165 (1993) 33;
Prakash, J. Tribol. 120 (1998) 97; Cochard & Rice, J. Geophys. Res. 105 (2000) 25891;
Ranjith & Rice, J. Mech. Phys. Solids 49 (2001) 341; Day, Dalguer, Lapusta & Liu, J. Geophys.
Res. 110 (2005) B12307; Harris et al., Seismol. Res. Lett. 80 (2009) 119 and 89 (2018) 1146.
"""
from __future__ import annotations

import numpy as np
from numba import njit

LAW_COULOMB, LAW_SLIP_WEAKENING = 0, 1
LAWS = {"coulomb": LAW_COULOMB, "slip_weakening": LAW_SLIP_WEAKENING}

# --- columns of the per-candidate state array ---
S_SLIP = 0          # m, slip path length since the node last stuck (0 at the start)
S_NEFF = 1          # N/m (2D) or N (3D), Prakash-Clifton effective normal force
N_STATE = 2

# the minimum number of elements across the cohesive zone (Day et al. 2005: 3-5)
MIN_COHESIVE_ELEMENTS = 3.0


class CohesiveZoneWarning(UserWarning):
    """A slip-weakening run whose mesh resolves the cohesive zone with fewer than
    :data:`MIN_COHESIVE_ELEMENTS` elements (its fronts are not converged in the mesh)."""


@njit(cache=True)
def slip_weakening(mu_s, mu_k, d_c, s):
    """Linear slip weakening: mu_s - (mu_s - mu_k) s / D_c for s < D_c, mu_k from s = D_c on."""
    if s >= d_c:
        return mu_k
    return mu_s - (mu_s - mu_k) * s / d_c


@njit(cache=True)
def static_coefficient(law, mu_s, mu_k, d_c, s):
    """The coefficient of the stick test (a node sticks while |holding force| <= it x N):
    mu_s for coulomb, mu(s) for slip weakening."""
    if law == LAW_SLIP_WEAKENING:
        return slip_weakening(mu_s, mu_k, d_c, s)
    return mu_s


@njit(cache=True)
def sliding_coefficient(law, mu_s, mu_k, decay, d_c, s, rate):
    """The coefficient of a slipping node at slip s (m) and trial slip rate |w| = ``rate`` (m/s):
    mu(s) for slip weakening; for coulomb mu_k, or mu_k + (mu_s - mu_k) exp(-decay |w|) for decay > 0."""
    if law == LAW_SLIP_WEAKENING:
        return slip_weakening(mu_s, mu_k, d_c, s)
    return mu_k if decay <= 0.0 else mu_k + (mu_s - mu_k) * np.exp(-decay * rate)


@njit(cache=True)
def relax_normal(n_eff, n, rate, v_ref, length, dt):
    """Exact step over dt of d N_eff/dt = -(rate + v*)/L (N_eff - N) with N and rate frozen."""
    return n + (n_eff - n) * np.exp(-(rate + v_ref) * dt / length)


@njit(cache=True)
def friction_normal(fn, fr, k, rate, v_ref, length, dt):
    """The normal force the friction strength uses: fn itself, or with the Prakash-Clifton
    regularization (length > 0) N_eff advanced over the step from the previous half step's slip
    rate ``rate`` (m/s) and stored in fr[k, S_NEFF]."""
    if length <= 0.0:
        return fn
    n_eff = relax_normal(fr[k, S_NEFF], fn, rate, v_ref, length, dt)
    fr[k, S_NEFF] = n_eff
    return n_eff


@njit(cache=True)
def open_node(fr, k, increment, rate, v_ref, length, dt):
    """A node out of contact (N = 0): its slip path grows by ``increment`` = dt |v_{n+1/2} -
    v_substrate| (m); with the regularization (length > 0) N_eff relaxes toward 0 over the step
    at the previous half step's tangential rate ``rate`` (m/s)."""
    fr[k, S_SLIP] += increment
    if length > 0.0:
        fr[k, S_NEFF] = relax_normal(fr[k, S_NEFF], 0.0, rate, v_ref, length, dt)


@njit(cache=True)
def book_slip(fr, k, status, increment):
    """Instantaneous healing: a stuck node's slip resets to 0; a slipping node's grows by the
    step's slip ``increment`` = dt |v_{n+1/2} - v_substrate| (m)."""
    if status == 2:
        fr[k, S_SLIP] += increment
    else:
        fr[k, S_SLIP] = 0.0


@njit(cache=True, inline="always")
def slip_speed(w, i, vs):
    """|w_t - (vs, 0)| of node i: the tangential velocity (all components but the last, the normal:
    x in 2D, x and y in 3D) relative to the substrate moving at vs along x (m/s)."""
    if w.shape[1] == 2:
        return abs(w[i, 0] - vs)
    return np.sqrt((w[i, 0] - vs) ** 2 + w[i, 1] ** 2)


@njit(cache=True)
def tangential(vn, i, m, fn, vs, dt, dt_avg, law, mu_s, mu_k, decay, d_c, fr, k, tracked):
    """Stick or slip of node i (mass m: kg/m in 2D, kg in 3D) pressed with fn against the substrate
    moving at vs along x; the tangential components of ``vn`` are all but the last (x in 2D, x and
    y in 3D). Corrects them; returns (status 1 stick / 2 slip, ftx, fty), the friction force on the
    node (N/m or N; fty = 0 in 2D). The law acts on the slip magnitude; a slipping node's force
    opposes the trial slip velocity (isotropic). With one component the magnitude is |w| and the
    tests compare |f| (the arithmetic of the 2D law), with two they compare squares.
    ``tracked``: the law keeps a state (slip weakening or the regularization) in fr[k]."""
    two = vn.shape[1] == 3
    s = fr[k, S_SLIP] if tracked else 0.0
    wx = vn[i, 0] - vs
    wy = vn[i, 1] if two else 0.0
    ftx = -m * wx / dt_avg
    fty = -m * wy / dt_avg
    cap = static_coefficient(law, mu_s, mu_k, d_c, s) * fn
    if (ftx * ftx + fty * fty <= cap ** 2) if two else abs(ftx) <= cap:
        vn[i, 0] = vs
        if two:
            vn[i, 1] = 0.0
        status = 1
    elif two:
        w = np.sqrt(wx * wx + wy * wy)
        mu = sliding_coefficient(law, mu_s, mu_k, decay, d_c, s, w)
        ftx = -mu * fn * wx / w
        fty = -mu * fn * wy / w
        vn[i, 0] += ftx * dt_avg / m
        vn[i, 1] += fty * dt_avg / m
        status = 2
    else:
        mu = sliding_coefficient(law, mu_s, mu_k, decay, d_c, s, abs(wx))
        ftx = -np.sign(wx) * mu * fn
        vn[i, 0] += ftx * dt_avg / m
        status = 2
    if tracked:
        book_slip(fr, k, status, dt * slip_speed(vn, i, vs))
    return status, ftx, fty


# ---------------------------------------------------------------- Python side: parameters, estimates
def cohesive_zone_length(shear_modulus: float, poisson_ratio: float, static_friction: float,
                         kinetic_friction: float, slip_weakening_distance: float, normal_stress: float) -> float:
    """Quasi-static cohesive-zone length (m) of linear slip weakening (Palmer & Rice 1973, as used
    by Day et al. 2005 for N_c):

        Lambda_0 = (9 pi / 32) mu* D_c / ((mu_s - mu_k) sigma_n),   mu* = mu / (1 - nu)

    (mode II, in-plane sliding: plane strain in 2D, the sliding direction in 3D), ``shear_modulus``
    mu (Pa), ``normal_stress`` sigma_n (Pa, compressive > 0), D_c (m). A running front's zone
    contracts as it accelerates, so Lambda_0 is an upper bound of the dynamic one: hence the margin
    N_c >= 3-5. Infinite when mu_s = mu_k (no weakening) or sigma_n <= 0."""
    drop = (static_friction - kinetic_friction) * normal_stress
    if drop <= 0.0:
        return float("inf")
    return 9.0 * np.pi / 32.0 * shear_modulus / (1.0 - poisson_ratio) * slip_weakening_distance / drop


def mean_contact_pressure(f_n: np.ndarray, tributary: np.ndarray) -> float:
    """Mean normal pressure (Pa) of the nodes in contact: sum f_n / sum of their tributary lengths
    (2D, f_n in N/m) or areas (3D, f_n in N), over the frames of ``f_n`` ((n_c,) or (frames, n_c));
    0 when none touches."""
    f_n = np.atleast_2d(np.asarray(f_n, dtype=float))
    on = f_n > 0
    area = float(np.sum(np.where(on, np.asarray(tributary, dtype=float)[None, :], 0.0)))
    return float(np.sum(f_n[on]) / area) if area > 0 else 0.0


def cohesive_zone(contact, material, element_size: float, f_n: np.ndarray) -> dict:
    """The run's cohesive-zone estimate from the contact's normal forces ``f_n`` ((n_c,) or
    (frames, n_c): the last frames before sliding): {cohesive_zone_length (m),
    cohesive_zone_elements N_c = Lambda / h (1), cohesive_zone_normal_stress sigma_n (Pa, the mean
    contact pressure over the frames)}. Coulomb has no scale: Lambda = N_c = 0. No node in
    contact: NaN. ``contact`` a :class:`~detachwave.integrate.explicit.ContactSpec`."""
    sigma = mean_contact_pressure(f_n, contact.tributary) if contact.tributary.size else 0.0
    if contact.friction_law != "slip_weakening":
        length = 0.0
    elif sigma <= 0.0:
        length = float("nan")
    else:
        length = cohesive_zone_length(material.shear_modulus, material.poisson_ratio, contact.static_friction,
                                      contact.kinetic_friction, contact.slip_weakening_distance, sigma)
    return dict(cohesive_zone_length=length, cohesive_zone_elements=length / element_size,
                cohesive_zone_normal_stress=sigma)


def cohesive_zone_warning(estimate: dict, element_size: float) -> str | None:
    """The warning text when a slip-weakening run resolves its cohesive zone with fewer than
    :data:`MIN_COHESIVE_ELEMENTS` elements (None otherwise, and for coulomb)."""
    n_c, length = estimate["cohesive_zone_elements"], estimate["cohesive_zone_length"]
    if not length > 0.0 or not n_c < MIN_COHESIVE_ELEMENTS:
        return None
    return (f"the cohesive zone of the slip-weakening friction, Lambda = {length * 1e6:.4g} um at the mean "
            f"contact pressure {estimate['cohesive_zone_normal_stress'] * 1e-3:.4g} kPa, spans only "
            f"N_c = {n_c:.3g} elements of geometry.element_size_contact = {element_size * 1e6:.4g} um "
            f"(< {MIN_COHESIVE_ELEMENTS:g}; converged fronts need N_c >= 3-5, Day et al. 2005): raise "
            "contact.slip_weakening_distance or refine the mesh at the contact")

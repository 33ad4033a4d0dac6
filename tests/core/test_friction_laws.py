"""Friction laws with scales (kernels/friction.py) against closed forms.

A single degree of freedom: one node of mass m (kg/m in 2D, kg in 3D) resting on the rigid plane,
pressed with N by an external force, pulled tangentially with a force T held constant, stepped
by the project's contact kernel (``contact_with_state``) inside a central-difference loop that
does what :func:`detachwave.kernels.step.advance` does around it (predictor, contact, position
update). For linear slip weakening and x < D_c the motion obeys

    m x'' = T - mu(x) N = (T - mu_s N) + k_w x,        k_w = (mu_s - mu_k) N / D_c,

a linear ODE: x(t) = (a0 / w^2)(cosh w t - 1) + (V0 / w) sinh w t, a0 = (T - mu_s N)/m,
w^2 = k_w / m; from x = D_c on, m x'' = T - mu_k N (constant). The kernel evaluates mu at the slip
up to u_n, which makes the loop the Stormer-Verlet solution of the ODE: second order in dt, so
the tests assert the error and its fall by ~4x when dt halves.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from detachwave.kernels import friction as F
from detachwave.kernels import step as K

MU_S, MU_K, DC = 0.6, 0.4, 1.0e-4      # 1, 1, m
M, N = 1.0e-3, 1.0                     # kg(/m), N(/m)
W = np.sqrt((MU_S - MU_K) * N / (DC * M))       # 1/s, the weakening rate (1414 1/s)


def params(law="slip_weakening", d_c=DC, length=0.0, v_ref=0.0, decay=0.0, mu_s=MU_S, mu_k=MU_K):
    par = np.zeros(K.N_PAR)
    par[K.P_MU_S], par[K.P_MU_K], par[K.P_DECAY] = mu_s, mu_k, decay
    par[K.P_LAW], par[K.P_DC] = F.LAWS[law], d_c
    par[K.P_PC_LENGTH], par[K.P_PC_VREF] = length, v_ref
    return par


def sdof(par, dim, force, V0, dt, t_end, vs=0.0, hold_x=False, fr=None):
    """The node's history: dict of t (s, t_{n+1}), x (tangential u_{n+1}, m), ft (friction force),
    fn (normal force), status, slip and neff (the state after the step).

    ``force(t)`` -> (tangential force vector (dim - 1,), normal load N) at t; the node starts on
    the plane with velocity V0 (dim - 1,) (v_{-1/2} = V0 - dt/2 a_0 with a_0 the slipping
    acceleration at mu_s: second-order start). ``hold_x``: the node's tangential velocity is set
    to 0 before every step (it is held; the substrate slides under it at ``vs``)."""
    X = np.zeros((1, dim))
    u = np.zeros((1, dim))
    v = np.zeros((1, dim))
    vn = np.zeros((1, dim))
    mass = np.array([M])
    cand, k_pen = np.array([0]), np.zeros(1)
    status, f_n = np.zeros(1, np.int64), np.zeros(1)
    f_t = np.zeros((1, dim - 1))
    acc = np.zeros(K.N_ACC)
    fr = np.zeros((1, F.N_STATE)) if fr is None else fr
    T0, N0 = force(0.0)
    V0 = np.asarray(V0, float)
    speed = np.linalg.norm(V0)
    a0 = (np.linalg.norm(T0) - par[K.P_MU_S] * N0) / M
    pull = np.linalg.norm(T0)
    direction = V0 / speed if speed > 0 else (np.asarray(T0) / pull if pull > 0 else 0.0 * V0)
    v[0, :dim - 1] = V0 - 0.5 * dt * a0 * direction
    out = []
    t = 0.0
    for n in range(int(round(t_end / dt))):
        T, Nn = force(t)
        if hold_x:
            v[0, :dim - 1] = 0.0
        vn[0, :dim - 1] = v[0, :dim - 1] + dt * np.asarray(T) / M
        vn[0, dim - 1] = v[0, dim - 1] - dt * Nn / M
        K.contact_with_state(X, u, v, vn, mass, cand, k_pen, par, vs, vs, dt, dt, dt, status, f_n, f_t, acc, fr)
        u += dt * vn
        v[:] = vn
        t += dt
        out.append((t, *u[0, :dim - 1], *np.atleast_1d(f_t[0]), f_n[0], status[0], *fr[0]))
    a = np.array(out)
    d = dim - 1
    return dict(t=a[:, 0], x=a[:, 1:1 + d], ft=a[:, 1 + d:1 + 2 * d], fn=a[:, 1 + 2 * d],
                status=a[:, 2 + 2 * d].astype(int), slip=a[:, 3 + 2 * d], neff=a[:, 4 + 2 * d])


def closed_form(T, V0, t):
    """Slip x(t) (m) of the rigid SDOF under constant T from x = 0, x' = V0 > 0 or a0 > 0, while it
    slips forward (linear weakening up to D_c, constant mu_k after)."""
    a0 = (T - MU_S * N) / M
    a1 = (T - MU_K * N) / M

    def x_sw(s):
        return a0 / W ** 2 * (np.cosh(W * s) - 1) + V0 / W * np.sinh(W * s)

    tc = brentq(lambda s: x_sw(s) - DC, 0.0, 20.0 / W)
    vc = a0 / W * np.sinh(W * tc) + V0 * np.cosh(W * tc)
    return np.where(t < tc, x_sw(np.minimum(t, tc)), DC + vc * (t - tc) + 0.5 * a1 * (t - tc) ** 2), tc


# ---------------------------------------------------------------- the pure law
def test_linear_slip_weakening_law():
    mu = [F.slip_weakening(MU_S, MU_K, DC, s) for s in (0.0, 0.25 * DC, DC, 3 * DC)]
    assert mu == pytest.approx([MU_S, MU_S - 0.25 * (MU_S - MU_K), MU_K, MU_K], abs=1e-15)
    # coulomb: mu_s to stick, mu_k (or the exponential rate law) to slip, whatever the slip
    assert F.static_coefficient(F.LAW_COULOMB, MU_S, MU_K, DC, 5 * DC) == MU_S
    assert F.sliding_coefficient(F.LAW_COULOMB, MU_S, MU_K, 0.0, DC, 0.0, 1.0) == MU_K
    assert F.sliding_coefficient(F.LAW_COULOMB, MU_S, MU_K, 2.0, DC, 0.0, 0.5) == pytest.approx(
        MU_K + (MU_S - MU_K) * np.exp(-1.0), rel=1e-15)


# ---------------------------------------------------------------- 2D single degree of freedom
def _slip_error(dt, T, V0, t_end):
    """(max error of the slip before D_c, max error over the run (m), history, t at D_c)."""
    h = sdof(params(), 2, lambda t: ((T,), N), (V0,), dt, t_end)
    x_ref, tc = closed_form(T, V0, h["t"])
    assert np.all(h["status"] == 2)                      # slipping throughout
    err = np.abs(h["x"][:, 0] - x_ref)
    return err[h["t"] < tc].max(), err.max(), h, tc


def test_sdof_slip_weakening_pulled_above_mu_s_follows_cosh():
    """Released from rest with T = 0.62 N > mu_s N: x = (a0/w^2)(cosh w t - 1) up to D_c (2.2 ms),
    then constant acceleration (T - mu_k N)/m. Second order in dt: before D_c the error falls 4x
    when dt halves (measured 4.00); the kink of mu(s) at D_c is crossed at a different phase of a
    step at each dt, so over the whole run the fall varies (3.1 to 5.7 measured from dt = 40 to
    2.5 us): asserted > 2.5. At w dt = 0.014 the error is 8e-5 D_c (bound 2e-4 D_c)."""
    T = 0.62 * N
    pre1, e1, h, tc = _slip_error(1e-5, T, 0.0, 3.5e-3)
    pre2, e2, _, _ = _slip_error(0.5e-5, T, 0.0, 3.5e-3)
    assert tc < 3e-3 and h["x"][-1, 0] > 4 * DC                 # the run passes D_c
    assert 3.8 < pre1 / pre2 < 4.2
    assert e1 < 2e-4 * DC and e1 / e2 > 2.5
    # the friction force is mu(s_n) N: from mu_s N at rest down to mu_k N beyond D_c
    ft = -h["ft"][:, 0]
    assert ft[0] == pytest.approx(MU_S * N, rel=1e-12)
    assert ft[-1] == pytest.approx(MU_K * N, rel=1e-12)
    s_before = np.concatenate([[0.0], h["slip"][:-1]])           # slip at u_n, the one the law used
    assert np.allclose(ft, (MU_S - (MU_S - MU_K) * np.minimum(s_before, DC) / DC) * N, rtol=1e-12)
    assert np.allclose(h["slip"], h["x"][:, 0], rtol=1e-12, atol=1e-18)   # the state: slip since contact


def test_sdof_slip_weakening_launched_between_mu_k_and_mu_s():
    """Launched at V0 with mu_k N < T = 0.5 N < mu_s N: x = (a0/w^2)(cosh w t - 1) + (V0/w) sinh w t
    with a0 < 0; it stops at the maximum of that curve (tanh w t* = V0 w / -a0), below D_c, sticks
    and heals (s -> 0, strength back to mu_s N > T): it then stays put."""
    T, V0 = 0.5 * N, 0.05
    a0 = (T - MU_S * N) / M
    t_star = np.arctanh(V0 * W / -a0) / W
    x_max = a0 / W ** 2 * (np.cosh(W * t_star) - 1) + V0 / W * np.sinh(W * t_star)
    assert x_max < DC
    for dt in (1e-5, 0.5e-5):
        h = sdof(params(), 2, lambda t: ((T,), N), (V0,), dt, 3 * t_star)
        t, x = h["t"], h["x"][:, 0]
        slipping = t < 0.95 * t_star
        ref = a0 / W ** 2 * (np.cosh(W * t) - 1) + V0 / W * np.sinh(W * t)
        assert np.abs(x[slipping] - ref[slipping]).max() < 2e-3 * x_max
        assert np.all(h["status"][slipping] == 2)
        assert x[-1] == pytest.approx(x_max, rel=5e-3)                            # stops at x_max ...
        late = t > 1.2 * t_star
        assert np.all(h["status"][late] == 1) and np.all(h["slip"][late] == 0.0)   # ... sticks, healed
        assert np.ptp(x[late]) == 0.0


def test_sdof_healing_on_restick():
    """Launched fast with T = 0.3 N < mu_k N: weakens past D_c, decelerates at (mu_k N - T)/m and
    stops at D_c + V_c^2 / (2 (mu_k N - T)/m) (V_c from the cosh solution). It sticks and heals:
    then T = 0.5 N (between mu_k N and mu_s N) does not move it; without healing (s >= D_c,
    strength mu_k N) it would slide off at (T - mu_k N)/m."""
    T1, T2, V0, dt = 0.3 * N, 0.5 * N, 1.0, 2e-6
    a0, a1 = (T1 - MU_S * N) / M, (T1 - MU_K * N) / M
    tc = brentq(lambda s: a0 / W ** 2 * (np.cosh(W * s) - 1) + V0 / W * np.sinh(W * s) - DC, 0, 10 / W)
    vc = a0 / W * np.sinh(W * tc) + V0 * np.cosh(W * tc)
    x_stop = DC + vc ** 2 / (2 * -a1)
    t_stop = tc + vc / -a1
    h = sdof(params(), 2, lambda t: ((T1 if t < 1.2 * t_stop else T2,), N), (V0,), dt, 2.5 * t_stop)
    assert x_stop > 10 * DC
    t, x = h["t"], h["x"][:, 0]
    stopped = (t > 1.05 * t_stop) & (t < 1.2 * t_stop)
    assert x[stopped] == pytest.approx(np.full(stopped.sum(), x_stop), rel=1e-3)
    pulled = t > 1.2 * t_stop + dt
    assert np.all(h["status"][pulled] == 1) and np.all(h["slip"][pulled] == 0.0)
    assert np.ptp(x[pulled]) == 0.0                                     # T2 < mu_s N: healed, stuck
    assert -h["ft"][pulled, 0] == pytest.approx(np.full(pulled.sum(), T2), rel=1e-9)


def test_sdof_open_node_is_not_healed():
    """A node pulled off the plane is not healed (healing is on re-stick only): its slip path grows
    by its motion relative to the substrate while open; with the regularization its N_eff relaxes
    toward N = 0 at the rate (|v| + v*)/L."""
    L, v_ref, dt, V = 1e-5, 0.5, 1e-6, 0.1
    fr = np.array([[0.7 * DC, 2.0]])
    h = sdof(params(length=L, v_ref=v_ref), 2, lambda t: ((0.0,), -N), (V,), dt, 5e-6, fr=fr)
    # no tangential force: the node keeps the start's half-step velocity V - dt/2 a_0 (sdof)
    v_free = V - 0.5 * dt * (0.0 - MU_S * -N) / M
    assert np.all(h["status"] == 0)
    assert h["slip"] == pytest.approx(0.7 * DC + v_free * h["t"], rel=1e-12)
    expected = 2.0 * np.exp(-(v_free + v_ref) * h["t"] / L)
    assert h["neff"] == pytest.approx(expected, rel=1e-12)


# ---------------------------------------------------------------- 3D: one direction and at an angle
@pytest.mark.parametrize("angle", [0.0, 0.6], ids=["along_x", "at_0.6_rad"])
def test_sdof_3d_slip_weakening_acts_on_the_magnitude(angle):
    """The 3D kernel, pulled at T = 0.62 N along (cos a, sin a): the slip magnitude follows the 2D
    closed form and the node moves along the pull (isotropic law on |slip|)."""
    T, dt = 0.62 * N, 1e-5
    e = np.array([np.cos(angle), np.sin(angle)])
    h = sdof(params(), 3, lambda t: (T * e, N), (0.0, 0.0), dt, 3.5e-3)
    x, y = h["x"].T
    r = np.hypot(x, y)
    x_ref, _ = closed_form(T, 0.0, h["t"])
    assert np.abs(r - x_ref).max() < 1e-3 * DC
    h2 = sdof(params(), 2, lambda t: ((T,), N), (0.0,), dt, 3.5e-3)
    assert np.allclose(r, h2["x"][:, 0], rtol=1e-9, atol=1e-18)          # the same law as in 2D
    assert np.abs(np.arctan2(y, x) - angle).max() < 1e-9
    assert np.allclose(h["slip"], r, rtol=1e-9, atol=1e-18)               # state: slip magnitude
    assert np.all(h["status"] == 2)
    ft = np.hypot(*h["ft"].T)
    assert ft[-1] == pytest.approx(MU_K * N, rel=1e-12)


# ---------------------------------------------------------------- Prakash-Clifton
@pytest.mark.parametrize("dim", [2, 3])
def test_prakash_clifton_normal_step(dim):
    """The node is held while the substrate slides under it at V (slip rate V), pressed with N0,
    then N1 from t1 on. The strength mu_k N_eff follows dN_eff/dt = -(V + v*)/L (N_eff - N) from
    N_eff = 0 at touch-down: N_eff = N0 (1 - e^{-(V + v*) t / L}), then
    N1 + (N_eff(t1) - N1) e^{-(V + v*)(t - t1)/L}: an exponential approach in slip V t over L."""
    V, L, v_ref, N0, N1, dt = 2.0, 5e-6, 0.5, 1.0, 2.5, 1e-7
    t1 = 3e-6
    par = params("coulomb", length=L, v_ref=v_ref, mu_s=0.6, mu_k=0.4)
    h = sdof(par, dim, lambda t: ((0.0,) * (dim - 1), N0 if t < t1 - 0.5 * dt else N1), (0.0,) * (dim - 1),
             dt, 8e-6, vs=V, hold_x=True)
    t = h["t"]
    rate = (V + v_ref) / L
    before = t < t1 + 0.5 * dt               # steps that started before t1 (t is the step's end)
    n_eff = np.where(before, N0 * (1 - np.exp(-rate * t)),
                     N1 + (N0 * (1 - np.exp(-rate * t1)) - N1) * np.exp(-rate * (t - t1)))
    assert h["fn"] == pytest.approx(np.where(before, N0, N1), rel=1e-9)
    assert h["neff"] == pytest.approx(n_eff, rel=1e-9)
    assert np.all(h["status"] == 2)
    assert h["ft"][:, 0] == pytest.approx(0.4 * n_eff, rel=1e-9)      # friction mu_k N_eff along +x (vs)


def test_prakash_clifton_relaxes_at_rest_with_v_ref():
    """A stuck node (no slip): N_eff relaxes to N in the time L / v*."""
    L, v_ref, dt = 1e-5, 0.2, 1e-6
    par = params("coulomb", length=L, v_ref=v_ref)
    h = sdof(par, 2, lambda t: ((0.0,), N), (0.0,), dt, 2e-4, hold_x=True)
    assert np.all(h["status"] == 1)
    assert h["neff"] == pytest.approx(N * (1 - np.exp(-v_ref * h["t"] / L)), rel=1e-9)


# ---------------------------------------------------------------- coulomb is untouched by the state
def test_coulomb_neither_reads_nor_writes_the_state():
    """Coulomb without regularization: the same bits whatever the state holds, and the state stays."""
    par = params("coulomb")
    fr = np.full((1, F.N_STATE), 7.0)
    a = sdof(par, 2, lambda t: ((0.7 * N,), N), (0.0,), 1e-5, 1e-3, fr=fr)
    b = sdof(par, 2, lambda t: ((0.7 * N,), N), (0.0,), 1e-5, 1e-3)
    for key in ("x", "ft", "fn", "status"):
        assert np.array_equal(a[key], b[key])
    assert np.all(fr == 7.0)
    assert -a["ft"][-1, 0] == MU_K * N               # slip at mu_k N


# ---------------------------------------------------------------- cohesive zone
def test_cohesive_zone_length_formula():
    """(9 pi/32) mu/(1 - nu) D_c / ((mu_s - mu_k) sigma): the demo's VPS (mu = 0.373 MPa, nu = 0.475)
    at 0.2 MPa and D_c = 0.1 mm: 0.884 x 0.710 MPa x 0.1 mm / 0.1 MPa = 0.628 mm."""
    mu, nu = 1.1e6 / (2 * 1.475), 0.475
    lam = F.cohesive_zone_length(mu, nu, 1.5, 1.0, 1e-4, 2e5)
    assert lam == pytest.approx(9 * np.pi / 32 * mu / (1 - nu) * 1e-4 / 1e5, rel=1e-14)
    assert lam == pytest.approx(0.628e-3, rel=2e-3)
    assert F.cohesive_zone_length(mu, nu, 1.0, 1.0, 1e-4, 2e5) == np.inf


# ---------------------------------------------------------------- a small model: the sliding block
STIFF_E, G = 110e6, 1000.0          # Pa: a nearly rigid block (c_s = 180 m/s); m/s^2 pressing it (2.3 kPa)
SETTLE = 2e-4                       # s, damped settling under the load before the launch


def _rigid_slide(V0, mu_s, mu_k, d_c, t):
    """COM slip (m) of a rigid block launched at V0 on a slip-weakening plane (no tangential load):
    x'' = -mu(x) G, the cosh/sinh solution up to D_c, then deceleration mu_k G to the stop."""
    w = np.sqrt((mu_s - mu_k) * G / d_c)
    a0 = -mu_s * G

    def xs(s):
        return a0 / w ** 2 * (np.cosh(w * s) - 1) + V0 / w * np.sinh(w * s)

    tc = brentq(lambda s: xs(s) - d_c, 0, 10 / w)
    vc = a0 / w * np.sinh(w * tc) + V0 * np.cosh(w * tc)
    t_stop = tc + vc / (mu_k * G)
    tt = np.minimum(t, t_stop)
    x = np.where(tt < tc, xs(np.minimum(tt, tc)), d_c + vc * (tt - tc) - 0.5 * mu_k * G * (tt - tc) ** 2)
    return x, d_c + vc ** 2 / (2 * mu_k * G)


def _block(dim, law, d_c, **spec):
    from detachwave.integrate.explicit import ContactSpec, Explicit
    from detachwave.material.neo_hookean import NeoHookean
    from detachwave.mesh.generate import block
    from detachwave.mesh.generate3d import block3d
    from detachwave.model import build_model
    from detachwave.model3d import build_model_h8

    material = NeoHookean.from_inputs(STIFF_E, 1150.0, bulk_to_shear_ratio=20.0)
    if dim == 2:
        mesh = block(0.010, 0.002, 5e-4)
        model = build_model(mesh, material, 0.05)
    else:
        mesh = block3d(4e-3, 4e-3, 2e-3, 1e-3)
        model = build_model_h8(mesh, material, 0.05)
    beta = 0.2 * model.length.min() / model.dilatational_speed
    contact = ContactSpec(mesh.boundary("bottom"), 0.8, 0.5, 0.0, friction_law=law, slip_weakening_distance=d_c,
                          **spec)
    cls = Explicit
    ig = cls(model, 0.9 * model.stable_time_step(0.06, beta), contact=contact, bulk_viscosity=(0.06, 1.2),
             damping=3e5, damping_until=SETTLE, stiffness_damping_time=beta)
    ig.f_ext[:, dim - 1] = -model.mass * G
    ig.advance_to(SETTLE)
    assert np.all(ig.status == 1)
    return model, ig


def _launch(model, ig, V0, t_end, every=1e-5):
    """Give the settled block the velocity V0 (vector in the plane); COM slip history (t, (n, d))."""
    d = ig.u.shape[1] - 1
    ig.v[:, :d] += V0
    M = model.mass.sum()
    x0 = model.mass @ ig.u[:, :d] / M
    out = []
    while ig.time < SETTLE + t_end:
        ig.advance_to(ig.time + every)
        out.append((ig.time - SETTLE, *(model.mass @ ig.u[:, :d] / M - x0)))
    a = np.array(out)
    return a[:, 0], a[:, 1:]


def test_block_on_plane_slip_weakening_follows_the_rigid_block():
    """The 10 x 2 mm stiff block of tests/core/test_contact.py, launched at 1 m/s, integrated by the
    solver (Explicit, the compiled step loop and its friction state) with D_c = 0.3 mm: its COM
    follows the rigid block x'' = -mu(x) G (weakening over the first 0.34 ms) within 0.1 % of the
    stopping distance up to 0.8 ms (measured 0.055 %), and stops within 2 % of D_c + V_c^2/(2 mu_k G)
    (measured 1.4 %: stick fronts in the elastic block as it slows), 0.1 mm short of the Coulomb
    block's V0^2/(2 mu_k G)."""
    d_c = 3e-4
    model, ig = _block(2, "slip_weakening", d_c)
    t, x = _launch(model, ig, 1.0, 2.5e-3)
    ref, x_stop = _rigid_slide(1.0, 0.8, 0.5, d_c, t)
    early = t < 0.8e-3
    assert np.abs(x[early, 0] - ref[early]).max() < 1e-3 * x_stop
    assert x[-1, 0] == pytest.approx(x_stop, rel=0.02)
    assert 1.0 / (2 * 0.5 * G) - x_stop > 0.08e-3
    assert np.all(ig.fr_state[ig.status == 1, F.S_SLIP] == 0.0)      # stuck nodes healed


@pytest.mark.parametrize("angle", [0.0, 0.5236], ids=["along_x", "at_30_deg"])
def test_block_3d_slip_weakening_acts_on_the_slip_magnitude(angle):
    """The 3D block (Explicit3D) launched at 0.5 m/s along (cos a, sin a) with D_c = 0.05 mm: the
    COM slip magnitude follows the rigid block within 1 % of its stopping distance up to 70 % of
    the stop, and keeps its direction (the law acts on |slip|)."""
    d_c, V0 = 5e-5, 0.5
    model, ig = _block(3, "slip_weakening", d_c, penalty_stiffness=0.0,
                       tributary=np.full(4 * 4 + 2 * 4 + 1, 1e-6))
    e = np.array([np.cos(angle), np.sin(angle)])
    t, x = _launch(model, ig, V0 * e, 0.8e-3)
    ref, x_stop = _rigid_slide(V0, 0.8, 0.5, d_c, t)
    r = np.hypot(x[:, 0], x[:, 1])
    ok = ref < 0.7 * x_stop
    assert np.abs(r[ok] - ref[ok]).max() < 0.01 * x_stop
    assert np.abs(np.arctan2(x[5:, 1], x[5:, 0]) - angle).max() < 1e-2


def test_friction_state_is_checkpointed_and_resumes_bit_identical():
    """fr_state is one of the integrator's state arrays: a run split at a checkpoint (state_arrays
    -> load_state into a fresh integrator) continues bit for bit as the uninterrupted run."""
    d_c = 3e-4
    model, a = _block(2, "slip_weakening", d_c, normal_stress_regularization=2e-5,
                      normal_stress_reference_velocity=0.1)
    a.v[:, 0] += 1.0
    a.advance_to(SETTLE + 2e-4)
    saved = {k: v.copy() for k, v in a.state_arrays().items()}
    assert "fr_state" in saved and saved["fr_state"][:, F.S_SLIP].max() > 0.5 * d_c
    assert saved["fr_state"][:, F.S_NEFF].max() > 0
    _, b = _block(2, "slip_weakening", d_c, normal_stress_regularization=2e-5,
                  normal_stress_reference_velocity=0.1)
    b.load_state(saved)
    a.advance_to(SETTLE + 4e-4)
    b.advance_to(SETTLE + 4e-4)
    for name in ("u", "v", "fr_state", "f_t", "acc"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_mean_contact_pressure_over_frames():
    """sum f_n / sum of the touching nodes' tributaries, over all frames (2D lengths or 3D areas)."""
    f = np.array([[0.0, 2.0, 4.0], [1.0, 3.0, 0.0]])
    trib = np.array([0.5, 1.0, 2.0])
    assert F.mean_contact_pressure(f, trib) == (2 + 4 + 1 + 3) / (1.0 + 2.0 + 0.5 + 1.0)
    assert F.mean_contact_pressure(f[0], trib) == 6.0 / 3.0
    assert F.mean_contact_pressure(np.zeros((2, 3)), trib) == 0.0


# ---------------------------------------------------------------- a run reports the cohesive zone
SMALL = ["geometry.element_size_contact=4e-4", "loading.indentation_time=4e-4", "loading.hold_time=1e-3",
         "loading.sliding_time=1e-4", "output.frame_interval=2e-6"]


@pytest.mark.parametrize("law, d_c, warns", [("slip_weakening", 1e-5, True), ("slip_weakening", 1e-3, False),
                                             ("coulomb", 1e-4, False)])
def test_run_reports_the_cohesive_zone(tmp_path, law, d_c, warns):
    """result.nc carries Lambda = (9 pi/32) mu/(1 - nu) D_c / ((mu_s - mu_k) sigma_n) with sigma_n the
    mean contact pressure at the start of sliding (within 2 % of the end_of_indentation snapshot's
    sum f_n / sum of the touching nodes' tributary lengths: the estimate averages the last frames),
    N_c = Lambda / h, and warns when N_c < 3 (D_c = 10 um at h = 0.4 mm: N_c = 0.24); coulomb: 0."""
    import warnings

    import detachwave as dw
    from detachwave.mesh.body import tributary_lengths

    cfg = dw.load_config(None, overrides=SMALL + [f"contact.friction_law={law}",
                                                  f"contact.slip_weakening_distance={d_c}"])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ds = dw.simulate(cfg, tmp_path / "run", progress=False, analyze=False)
    ours = [w for w in caught if issubclass(w.category, F.CohesiveZoneWarning)]
    assert len(ours) == (1 if warns else 0)
    a = ds.attrs
    assert a["friction_law"] == law and a["slip_weakening_distance"] == d_c
    f = ds.node_normal_force.sel(snapshot="end_of_indentation").values
    trib = tributary_lengths(ds.node_x0.values)
    on = f > 0
    assert on.sum() > 5
    assert a["cohesive_zone_normal_stress"] == pytest.approx(f[on].sum() / trib[on].sum(), rel=0.02)
    mu, nu = a["youngs_modulus"] / (2 * (1 + a["poisson_ratio"])), a["poisson_ratio"]
    expected = 9 * np.pi / 32 * mu / (1 - nu) * d_c / (0.5 * a["cohesive_zone_normal_stress"])
    assert a["cohesive_zone_length"] == pytest.approx(expected if law == "slip_weakening" else 0.0, rel=1e-9)
    assert a["cohesive_zone_elements"] == pytest.approx(a["cohesive_zone_length"] / 4e-4, rel=1e-12)
    if warns:
        assert a["cohesive_zone_elements"] < 3 and "N_c = 0.24" in str(ours[0].message)
    assert float(ds["cohesive_zone_length"]) == a["cohesive_zone_length"]      # also a 0-d variable


@pytest.mark.slow
def test_run_3d_reports_the_cohesive_zone(tmp_path):
    """3D (the hemisphere, coarse): sigma_n is the mean pressure over the touching nodes' tributary
    areas (within 2 % of the end_of_indentation snapshot's; the estimate averages the last frames),
    Lambda the formula, and N_c = 1.6 < 3 warns (D_c = 0.1 mm at h = 0.6 mm). About 27 s."""
    import warnings

    import detachwave as dw
    from detachwave.run.procedure import build

    over = ["geometry.kind=hemisphere", "geometry.element_size_contact=6e-4", "geometry.element_size_far=2e-3",
            "loading.indentation_time=4e-4", "loading.hold_time=1e-3", "loading.sliding_time=1e-4",
            "output.frame_interval=4e-6", "output.contact_map_interval=0", "contact.friction_law=slip_weakening",
            "contact.slip_weakening_distance=1e-4"]
    cfg = dw.load_config(None, overrides=over)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ds = dw.simulate(cfg, tmp_path / "run", progress=False, analyze=False)
    assert sum(issubclass(w.category, F.CohesiveZoneWarning) for w in caught) == 1
    a = ds.attrs
    trib = build(cfg).integrator.contact.tributary                  # m^2, the bottom nodes' areas
    f = ds.node_normal_force.sel(snapshot="end_of_indentation").values
    on = f > 0
    assert on.sum() > 20
    assert a["cohesive_zone_normal_stress"] == pytest.approx(f[on].sum() / trib[on].sum(), rel=0.02)
    mu, nu = a["youngs_modulus"] / (2 * (1 + a["poisson_ratio"])), a["poisson_ratio"]
    expected = 9 * np.pi / 32 * mu / (1 - nu) * 1e-4 / (0.5 * a["cohesive_zone_normal_stress"])
    assert a["cohesive_zone_length"] == pytest.approx(expected, rel=1e-9)
    assert a["cohesive_zone_elements"] == pytest.approx(expected / 6e-4, rel=1e-9) and expected / 6e-4 < 3

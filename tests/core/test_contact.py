"""Rung 5: the contact rule, no penetration, Hertz, and the block on a plane."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import detachwave
from detachwave.integrate.explicit import ContactSpec, Explicit
from detachwave.kernels import reference as ref
from detachwave.kernels import step as K
from detachwave.material.neo_hookean import NeoHookean
from detachwave.mesh.generate import block
from detachwave.model import build_model
from detachwave.run.setup import build
from hertz_fit import half_widths

COULOMB_BUG = ("solver bug: with friction_decay = 0 ('plain Coulomb') step._contact slips with "
               "mu = mu_k + (mu_s - mu_k) exp(0) = mu_s instead of mu_k")


def compiled_contact(y_now, vx, vy, vs, m, dt, mu_s, mu_k, decay, k_pen):
    """Run step._contact on one node (X = 0, u = (0, y_now)), trial velocity (vx, vy)."""
    X = np.zeros((1, 2))
    u = np.array([[0.0, y_now]])
    v = np.zeros((1, 2))
    vn = np.array([[vx, vy]])
    par = np.zeros(K.N_PAR)
    par[K.P_MU_S], par[K.P_MU_K], par[K.P_DECAY] = mu_s, mu_k, decay
    par[K.P_PENALTY] = 1.0 if k_pen > 0 else 0.0
    status, f_n, f_t, acc = np.zeros(1, np.int64), np.zeros(1), np.zeros((1, 1)), np.zeros(K.N_ACC)
    K._contact(X, u, v, vn, np.array([m]), np.array([0]), np.array([k_pen]), par, vs, vs, dt, dt, dt,
               status, f_n, f_t, acc)
    return vn[0, 0], vn[0, 1], int(status[0]), f_n[0], f_t[0, 0]


def rule_cases(decay):
    rng = np.random.default_rng(11)
    for _ in range(400):
        y = rng.choice([-1e-7, 1e-7, 0.0]) * rng.uniform(0, 1)
        vx, vy, vs = rng.normal(0, 1.0), rng.normal(-0.05, 0.1), rng.normal(1.0, 1.0)
        m, dt = rng.uniform(1e-4, 1e-3), 1e-6
        k_pen = rng.choice([0.0, 1e6])
        yield y, vx, vy, vs, m, dt, 1.2, 0.6, decay, k_pen


def check_rule(decay):
    statuses = set()
    for case in rule_cases(decay):
        got = compiled_contact(*case)
        y, vx, vy, vs, m, dt, mu_s, mu_k, decay, k_pen = case
        want = ref.contact_node(y, vx, vy, vs, m, dt, dt, mu_s, mu_k, decay, k_pen)
        assert got[2] == want[2]
        assert np.allclose(got, want, rtol=1e-12, atol=1e-12 * max(1.0, abs(want[3]))), (case, got, want)
        statuses.add(got[2])
    assert statuses == {0, 1, 2}


def test_contact_rule_by_hand():
    """One node, kinematic: lands exactly on the plane; sticks below mu_s N, slips above."""
    m, dt = 1e-3, 1e-6
    # penetrating by 1e-7 m at the trial velocity: N = m (dv) / dt with dv = 1e-7 / dt
    vx, vy, st, N, T = compiled_contact(0.0, 0.0, -0.1, 0.0, m, dt, 1.0, 0.5, 1.0, 0.0)
    assert (st, vy) == (1, 0.0) and N == pytest.approx(m * 0.1 / dt, rel=1e-14)
    # stick: required T = m |w| / dt = 0.3 N <= mu_s N
    vx, vy, st, N, T = compiled_contact(0.0, 1.0 + 0.03, -0.1, 1.0, m, dt, 1.0, 0.5, 1.0, 0.0)
    assert st == 1 and vx == 1.0 and T == pytest.approx(-0.3 * N, rel=1e-12)
    # slip: required 3 N > mu_s N; exponential law at |w| = 0.3 m/s with d_c = 2 s/m
    vx, vy, st, N, T = compiled_contact(0.0, 1.3, -0.1, 1.0, m, dt, 1.0, 0.5, 2.0, 0.0)
    mu = 0.5 + 0.5 * np.exp(-2.0 * 0.3)
    assert st == 2 and T == pytest.approx(-mu * N, rel=1e-12)
    assert vx == pytest.approx(1.3 - mu * N * dt / m, rel=1e-12)
    # open: moving away
    assert compiled_contact(0.0, 1.3, 0.1, 1.0, m, dt, 1.0, 0.5, 2.0, 0.0)[2:] == (0, 0.0, 0.0)


def test_contact_rule_matches_twin_exponential_law():
    check_rule(decay=3.0)


def test_contact_rule_matches_twin_plain_coulomb():
    check_rule(decay=0.0)


# ---------------------------------------------------------------- the half-disk
SLIDING = ["geometry.kind='half_disk_cap'",
           "geometry.width=0.012", "geometry.height=0.005", "geometry.element_size_contact=2e-4",
           "geometry.element_size_far=1e-3", "geometry.fine_zone_width=0.008", "loading.indentation_depth=2e-4",
           "loading.indentation_time=5e-4", "loading.hold_time=3e-4", "loading.sliding_velocity=2.0",
           "loading.ramp_time=1e-4", "loading.sliding_time=1.5e-3", "output.frame_interval=5e-6"]


def test_no_penetration_with_kinematic_contact():
    """Every bottom node after every step of indentation + stick-slip sliding: y >= -1e-9 R."""
    setup = build(detachwave.load_config(overrides=SLIDING))
    ig, bottom = setup.integrator, setup.bottom
    R = setup.config.geometry.radius
    X = setup.mesh.nodes
    worst, slipped, opened = np.inf, 0, 0
    while ig.time < setup.schedule.end * (1 - 1e-12):
        ig.advance_to(np.inf, max_steps=1)
        worst = min(worst, float(np.min(X[bottom, 1] + ig.u[bottom, 1])))
        slipped += int(np.sum(ig.status == 2))
        opened += int(np.sum((ig.status == 0) & (np.abs(X[bottom, 0]) < 1e-3)))
    assert slipped > 100 and opened > 10                 # it did slip and detach near the centre
    assert worst >= -1e-9 * R


HERTZ = ["geometry.kind='half_disk_cap'",
         "geometry.radius=0.02", "geometry.height=0.014", "geometry.width=0.03",
         "geometry.element_size_far=1e-3", "geometry.fine_zone_width=0.006", "loading.indentation_depth=1e-4",
         "loading.indentation_time=2e-3", "loading.hold_time=1.5e-3", "loading.sliding_velocity=0",
         "contact.static_friction=0", "contact.kinetic_friction=0", "output.frame_interval=1e-5"]


def hertz_indentation(h, extra=()):
    """Quasi-static frictionless indentation (mass damping in the hold). Returns (P' N/m,
    Hertz b from P', b from the gap of the first open node, last contact node x, h) (m)."""
    setup = build(detachwave.load_config(overrides=HERTZ + [f"geometry.element_size_contact={h}", *extra]))
    ig = setup.integrator
    ig.advance_to(setup.schedule.end)
    fn = []
    for _ in range(10):                                 # P' averaged over the last 0.2 ms of the hold
        ig.advance_to(ig.time + 2e-5)
        fn.append(ig.acc[K.A_FN])
    P = float(np.mean(fn))
    b_hertz, b_gap, x_last = half_widths(setup, P)
    return P, b_hertz, b_gap, x_last


def test_hertz_half_width_kinematic_and_penalty():
    """b = sqrt(4 P' R / (pi E*)) at b/R ~ 0.06 with 6 elements across b (h = 0.2 mm).
    b from the measured surface: the Hertz separation of the first open node inverted for b
    (sub-element resolution); the last contact node must be within h/2 of it. 3 %: linear Hertz
    itself is good to O(b/R) ~ 1 % here; the finite body (height 14 mm = 12 b) to ~1 %."""
    h = 2e-4
    results = {}
    for name, extra in (("kinematic", ()), ("penalty", ('contact.enforcement="penalty"',))):
        P, b_h, b_gap, x_last = hertz_indentation(h, extra)
        assert b_gap == pytest.approx(b_h, rel=0.03), name       # measured -0.06 % (kinematic)
        assert abs(x_last - b_h) < 0.5 * h, name
        results[name] = (P, b_gap)
    (Pk, bk), (Pp, bp) = results["kinematic"], results["penalty"]
    assert Pp == pytest.approx(Pk, rel=0.03) and bp == pytest.approx(bk, rel=0.03)


@pytest.mark.slow
def test_hertz_half_width_with_mesh_size():
    """h = 0.2 and 0.1 mm: b (gap fit) -0.05 % and -0.15 %, P' 75.77 and 75.81 N/m: already
    mesh-converged at 6 elements across b, so no error trend is resolvable; assert both within
    3 % and agreeing with each other to 0.5 %. (The last contact node sits 0.17 h and 0.34 h
    beyond b: the same node at x = 1.2 mm, whose Hertz gap would be 0.3 um.)"""
    out = []
    for h in (2e-4, 1e-4):
        P, b_h, b_gap, x_last = hertz_indentation(h)
        assert b_gap == pytest.approx(b_h, rel=0.03)
        assert abs(x_last - b_h) < 0.5 * h
        out.append((P, b_gap))
    assert out[1][0] == pytest.approx(out[0][0], rel=0.005) and out[1][1] == pytest.approx(out[0][1], rel=0.005)


# ---------------------------------------------------------------- block on a plane
STIFF = NeoHookean.from_inputs(110e6, 1150.0, bulk_to_shear_ratio=20.0)   # rigid-ish: c_s = 180 m/s
G = 1000.0           # m/s^2, body force pressing the block (a 2 mm block: 2.3 kPa)
SETTLE = 2e-4        # s, damped settling under the normal load before the block is launched


RAMP = 2e-4         # s, linear ramp of the tangential body force (a step load makes the contact flicker)


def block_on_plane(gx, V0, mu_s, mu_k, decay, t_end):
    """A 10 x 2 mm stiff block under body forces (gx, -G) on the plane, settled at rest, then
    given a uniform velocity V0 and the tangential force ramped over RAMP. Kelvin-Voigt damping at
    the solver's default ratio 0.2. Returns times (s), COM velocities (V, Vy) at half steps (m/s)
    and COM displacement (m)."""
    mesh = block(0.010, 0.002, 5e-4)
    model = build_model(mesh, STIFF, 0.05)
    beta = 0.2 * model.length.min() / model.dilatational_speed
    ig = Explicit(model, 0.9 * model.stable_time_step(0.06, beta),
                  contact=ContactSpec(mesh.boundary("bottom"), mu_s, mu_k, decay),
                  bulk_viscosity=(0.06, 1.2), damping=3e5, damping_until=SETTLE, stiffness_damping_time=beta)
    ig.f_ext[:, 1] = -model.mass * G
    ig.advance_to(SETTLE)
    assert np.all(ig.status == 1)
    ig.v[:, 0] += V0
    M = model.mass.sum()
    x0 = model.mass @ ig.u[:, 0] / M
    rec = []
    while ig.time < SETTLE + t_end:
        ig.f_ext[:, 0] = model.mass * gx * min(1.0, (ig.time - SETTLE) / RAMP)
        ig.advance_to(np.inf, max_steps=1)
        rec.append((ig.time - 0.5 * ig.dt - SETTLE, model.mass @ ig.v[:, 0] / M, model.mass @ ig.v[:, 1] / M,
                    model.mass @ ig.u[:, 0] / M - x0))
    t, V, Vy, X = np.array(rec).T
    return t, V, Vy, X


def test_block_decelerates_with_mu_k_exactly():
    """Coulomb, every contact node slipping: M dV/dt = -mu_k sum N and M dVy/dt = sum N - M G, so
    V + mu_k Vy = V0 - mu_k G t (any bouncing included); it stops at V0 / (mu_k G). 1e-3 V0: the
    identity is exact while all nodes slip; a few nodes stick for a step now and then."""
    V0, mu_s, mu_k = 1.0, 0.8, 0.5
    t, V, Vy, X = block_on_plane(0.0, V0, mu_s, mu_k, 0.0, 3e-3)
    sliding = t < 0.9 * V0 / (mu_k * G)
    assert np.ptp((V + mu_k * Vy - (V0 - mu_k * G * t))[sliding]) < 1e-3 * V0
    assert X[-1] == pytest.approx(V0 ** 2 / (2 * mu_k * G), rel=0.02)   # stopping distance
    assert abs(V[-1]) < 0.01 * V0                                         # and it stays stuck


def test_block_sticks_below_mu_s():
    """Tangential body force 0.75 mu_s G = 0.6 G, above mu_k G: no sliding; the COM only moves
    elastically (free sliding with mu_k would carry it (0.6 - mu_k) G t^2 / 2 = 0.2 mm by 2 ms;
    measured 27 nm). At 0.8 mu_s the block unzips: the elastic block concentrates tangential
    traction at its edges (~1.25x the mean here), an edge node passes mu_s N, slips at mu_k < 0.64
    and the slip spreads (measured 0.24 mm), as it must for plain Coulomb on a deformable body."""
    mu_s, mu_k = 0.8, 0.5
    t, V, Vy, X = block_on_plane(0.75 * mu_s * G, 0.0, mu_s, mu_k, 0.0, 2e-3)
    assert np.abs(X).max() < 0.01 * 0.5 * (0.75 * mu_s - mu_k) * G * t[-1] ** 2


def test_block_slips_above_mu_s_with_mu_k():
    mu_s, mu_k = 0.8, 0.5
    gx = 1.2 * mu_s * G
    t, V, Vy, X = block_on_plane(gx, 0.0, mu_s, mu_k, 0.0, 1e-3)
    # after the ramp, while every node slips: M dV/dt = M gx - mu_k sum N, M dVy/dt = sum N - M G
    late = t > RAMP
    a = gx - mu_k * G
    drift = (V + mu_k * Vy - a * t)[late]
    assert np.ptp(drift) < 1e-3 * a * t[-1]


def test_block_decelerates_with_the_exponential_law():
    """mu = mu_k + (mu_s - mu_k) exp(-d_c |slip rate|): COM velocity against the rigid-block ODE
    dV/dt = -G mu(V). The launched block bounces (int sum N dt = M (G t + Vy)), so compare
    V + mu(V) Vy, which removes the bounce to first order; 2 % of V0 (measured 1.0 %, 3.6 %
    without the bounce term) covers the nodal slip rates differing from the COM velocity."""
    V0, mu_s, mu_k, dc = 1.0, 0.8, 0.5, 2.0
    t, V, Vy, X = block_on_plane(0.0, V0, mu_s, mu_k, dc, 1.5e-3)
    ode = solve_ivp(lambda _, y: [-G * (mu_k + (mu_s - mu_k) * np.exp(-dc * abs(y[0])))], (0, t[-1]), [V0],
                    dense_output=True, rtol=1e-10, atol=1e-12)
    ref_V = ode.sol(t)[0]
    ok = ref_V > 0.1 * V0
    mu = mu_k + (mu_s - mu_k) * np.exp(-dc * np.abs(V))
    assert np.abs(V + mu * Vy - ref_V)[ok].max() < 0.02 * V0
    assert V[ok][-1] < 0.25 * V0                 # it really decelerated through the law's range

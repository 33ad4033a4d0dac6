"""The Prony series (finite-strain viscoelasticity, kernels/viscoelastic.py) against independent
truths: the compiled Q4/H8 kernels against their NumPy twins, the closed-form relaxation of a
homogeneous block under a step strain held, the dispersion (speed and attenuation) of a plane shear
wave against the complex modulus, and the energy balance of a run with Prony terms."""
from __future__ import annotations

import numpy as np
import pytest

from detachwave.integrate.explicit import Explicit, Prescribed
from detachwave.kernels import blocks, elements, h8, q4
from detachwave.kernels import reference as ref
from detachwave.kernels import viscoelastic as ve
from detachwave.material import NeoHookean
from detachwave.mesh.generate import block
from detachwave.mesh.generate3d import block3d
from detachwave.mesh.mesh import Mesh
from detachwave.model import build_model
from detachwave.model3d import build_model_h8

MAT = NeoHookean.from_inputs(1.1e6, 1150.0, bulk_to_shear_ratio=20.0)
MU, KB = MAT.shear_modulus, MAT.bulk_modulus
CD = MAT.wave_speeds().longitudinal
PPAR = ve.prony_parameters([0.3, 0.2], [1e-6, 3e-5], [0.1, 0.05])


def g_R(t, ppar):
    g, _, tau = ppar
    return 1.0 - np.sum(g[:, None] * (1.0 - np.exp(-np.atleast_1d(t)[None] / tau[:, None])), axis=0)


def k_R(t, ppar):
    _, k, tau = ppar
    return 1.0 - np.sum(k[:, None] * (1.0 - np.exp(-np.atleast_1d(t)[None] / tau[:, None])), axis=0)


def _distorted(mesh, amount, seed, h):
    """``mesh`` with its interior nodes moved randomly by up to amount h (the outline kept)."""
    X = mesh.nodes.copy()
    lo, hi = X.min(axis=0), X.max(axis=0)
    interior = np.all((X > lo + 1e-12) & (X < hi - 1e-12), axis=1)
    X[interior] += amount * h * np.random.default_rng(seed).uniform(-1, 1, (int(interior.sum()), X.shape[1]))
    return Mesh(X, mesh.elements, dict(mesh.boundaries))


def _distorted_q4():
    return build_model(_distorted(block(0.010, 0.006, 0.001), 0.25, 0, 0.001), MAT, 0.05)


def _q4_call(m, u, v, st, vis, ppar, dt, parallel=False, b=(0.06, 1.2), beta=1e-7):
    ne, nn = m.mesh.n_elements, m.mesh.n_nodes
    conn, geo = q4.pack(m.mesh.elements, m.B, m.gamma, m.area, m.k_hg, m.length)
    f = np.zeros((nn, 2))
    J, ew, es, eh, evd = np.zeros(ne), np.zeros(ne), np.zeros(ne), np.zeros(ne), np.zeros(ne)
    args = (u, v, conn, geo, MU, KB, MAT.density, CD, b[0], b[1], beta, dt, True)
    if parallel:
        fe = np.zeros((ne, 8))
        elements.element_forces(*args, fe, vis, J, es, eh, evd, st, ppar, dt)
        elements.gather(fe, m.node_ptr, m.node_slot, f)
    else:
        elements.element_forces_scatter(*args, f, vis, J, es, eh, evd, st, ppar, dt)
    return f, J


# ----------------------------------------------------------------------------- twins
@pytest.mark.parametrize("ppar", [PPAR, ve.prony_parameters([0.3, 0.2], [1e-6, 3e-5])], ids=["bulk", "shear"])
def test_q4_kernel_matches_numpy_twin_over_steps(ppar):
    """Four steps of a growing random deformation (some elements past |J - 1| = 0.25, the exact
    cube-root path): forces to 1e-12 of the largest, the state (S0, h_i, energy shift) exactly
    (the twin rounds the stored state to float32 as the kernels do); serial and parallel assembly
    bit-identical. With bulk terms (state with p0) and without (no p0 kept)."""
    m = _distorted_q4()
    ne, nn = m.mesh.n_elements, m.mesh.n_nodes
    nt, nc = ppar.shape[1], ve.n_components(2, ppar)
    assert nc == (5 if ppar[1].any() else 4)
    st, st_par = ve.state(ne, nc, nt), ve.state(ne, nc, nt)
    vis, vis_par = elements.vis_state(ne, 2), elements.vis_state(ne, 2)
    rows = ve.rows(st, ne, nc, nt)
    rng = np.random.default_rng(0)
    h = np.sqrt(m.area.mean())
    dt = 2e-6
    for step in range(4):
        u = 0.05 * h * rng.standard_normal((nn, 2)) * (step + 1)
        v = rng.standard_normal((nn, 2))
        f, J = _q4_call(m, u, v, st, vis, ppar, dt)
        f_par, _ = _q4_call(m, u, v, st_par, vis_par, ppar, dt, parallel=True)
        f_ref, rows, _ = ref.internal_forces_prony(m, u, v, rows, ppar, dt, 0.06, 1.2, 1e-7)
        f_el, *_ = ref.internal_forces(m, u, v, 0.06, 1.2, 1e-7)
        assert np.all(J > 0)
        assert np.abs(f - f_ref).max() <= 1e-12 * np.abs(f_ref).max()
        assert np.abs(f_el - f_ref).max() > 1e-2 * np.abs(f_ref).max()        # the Prony terms matter
        assert np.array_equal(f, f_par) and np.array_equal(st, st_par)
        got = ve.rows(st, ne, nc, nt)
        assert np.abs(got - rows).max() <= 1e-12 * np.abs(rows).max()
    assert np.ptp(J) > 0.3 and np.abs(J - 1).max() > blocks.CBRT_RANGE
    assert np.abs(rows[:, -1]).max() > 0


def test_zero_weights_give_the_elastic_forces():
    """g_i = k_i = 0 runs the Prony variant with no overstress: the elastic kernel's forces (to round-off)."""
    m = _distorted_q4()
    ne, nn = m.mesh.n_elements, m.mesh.n_nodes
    zero = ve.prony_parameters([0.0], [1e-5], [0.0])
    rng = np.random.default_rng(1)
    u = 0.05 * np.sqrt(m.area.mean()) * rng.standard_normal((nn, 2))
    v = rng.standard_normal((nn, 2))
    f, _ = _q4_call(m, u, v, ve.state(ne, ve.n_components(2, zero), 1), elements.vis_state(ne, 2), zero, 1e-6)
    f_el, *_ = ref.internal_forces(m, u, v, 0.06, 1.2, 1e-7)
    assert np.abs(f - f_el).max() <= 1e-12 * np.abs(f_el).max()


@pytest.mark.parametrize("ppar", [PPAR, ve.prony_parameters([0.3, 0.2], [1e-6, 3e-5])], ids=["bulk", "shear"])
def test_h8_kernel_matches_numpy_twin_over_steps(ppar):
    m = build_model_h8(_distorted(block3d(0.008, 0.006, 0.005, 0.001), 0.25, 2, 0.001), MAT, 0.05)
    ne, nn = m.mesh.n_elements, m.mesh.n_nodes
    nt, nc = ppar.shape[1], ve.n_components(3, ppar)
    conn, geo = h8.pack(m.mesh.elements, m.B, m.hX, m.volume, m.k_hg, m.length)
    st, st_par = ve.state(ne, nc, nt), ve.state(ne, nc, nt)
    vis, vis_par = elements.vis_state(ne, 3), elements.vis_state(ne, 3)
    rows = ve.rows(st, ne, nc, nt)
    rng = np.random.default_rng(0)
    dt = 2e-6
    for step in range(4):
        u = 2e-4 * rng.standard_normal((nn, 3)) * (step + 1) / 4
        v = 0.2 * rng.standard_normal((nn, 3))
        J, es, eh, evd = np.ones(ne), np.zeros(ne), np.zeros(ne), np.zeros(ne)
        args = (u, v, conn, geo, MU, KB, MAT.density, m.dilatational_speed, 0.06, 1.2, 1e-7, dt, True)
        f = np.zeros((nn, 3))
        prev = elements.vis_rows(vis, ne, 3)
        work, _ = elements.element_forces_scatter(*args, f, vis, J, es, eh, evd, st, ppar, dt)
        # the booked work (V + V_prev) : L + (d + d_prev) . w from the kept states, independently;
        # also on the elements redone with the exact cube root (|J - 1| >= 0.25)
        new = elements.vis_rows(vis, ne, 3)
        L = np.einsum("eai,eja->eij", v[m.mesh.elements], m.B).reshape(ne, 9)
        gam = h8.HG[None] - np.einsum("ecj,eja->eca", m.hX, m.B)
        w = np.einsum("eca,eai->eci", gam, v[m.mesh.elements]).reshape(ne, 12)
        booked = np.sum((new[:, :9] + prev[:, :9]) * L) + np.sum((new[:, 9:] + prev[:, 9:]) * w)
        assert work == pytest.approx(booked, rel=1e-10)
        fe, f_par = np.zeros((ne, 24)), np.zeros((nn, 3))
        elements.element_forces(*args, fe, vis_par, J.copy(), es.copy(), eh.copy(), evd.copy(), st_par, ppar, dt)
        elements.gather(fe, m.node_ptr, m.node_slot, f_par)
        f_ref, rows = ref.internal_forces_prony_h8(u, v, m.mesh.elements, m.B, m.volume, m.hX, m.k_hg, m.length,
                                                   MAT, m.dilatational_speed, 0.06, 1.2, 1e-7, rows, ppar, dt)
        assert np.all(J > 0)
        assert np.abs(f - f_ref).max() <= 1e-12 * np.abs(f_ref).max()
        assert np.array_equal(f, f_par) and np.array_equal(st, st_par)
        got = ve.rows(st, ne, nc, nt)
        assert np.abs(got - rows).max() <= 1e-12 * np.abs(rows).max()
    assert np.abs(J - 1).max() > blocks.CBRT_RANGE


# ----------------------------------------------------------------------------- relaxation
def _relaxation_q4(F2, ppar, dt, n_steps):
    """Homogeneous block, u = (F - I) X applied in the first step and held; returns times (s,
    measured from the middle of the loading step) and the mean first Piola stress (Pa) from the
    nodal forces of the top edge (sum f / width) and of the right edge (sum f / height)."""
    mesh = block(0.004, 0.002, 0.001)
    m = build_model(mesh, MAT, 0.05)
    X = mesh.nodes
    ne = mesh.n_elements
    u = X @ (F2 - np.eye(2)).T
    st, vis = ve.state(ne, 5, ppar.shape[1]), elements.vis_state(ne, 2)
    v = np.zeros_like(u)
    top, right = np.isclose(X[:, 1], 0.002), np.isclose(X[:, 0], 0.004)
    out = []
    _q4_call(m, 0 * u, v, st, vis, ppar, dt, b=(0.0, 0.0), beta=0.0)          # t_0: unstrained
    for n in range(n_steps):
        f, _ = _q4_call(m, u, v, st, vis, ppar, dt, b=(0.0, 0.0), beta=0.0)  # t_1 .. : strained
        out.append(np.concatenate([f[top].sum(axis=0) / 0.004, f[right].sum(axis=0) / 0.002]))
    return dt * (np.arange(n_steps) + 0.5), np.array(out)


@pytest.mark.parametrize("gamma", [0.02, 0.3])
def test_q4_step_shear_relaxes_as_the_prony_series(gamma):
    """Simple shear gamma held: at fixed F the model gives dev tau = g_R(t) dev tau0 exactly (J = 1,
    so no pressure), i.e. P12 = g_R(t) mu gamma and P22 = -g_R(t) mu gamma^2 / 3 at any gamma. The
    discrete loading step is a linear ramp over one dt: against a step at its middle the recursion
    is off by sinh(x/2)/(x/2) - 1 ~ x^2/24 per term (x = dt/tau), plus the float32 state (~1e-7)."""
    dt = 2e-7
    t, P = _relaxation_q4(np.array([[1.0, gamma], [0.0, 1.0]]), PPAR, dt, 600)
    x = dt / PPAR[2].min()
    tol = (x * x / 24 * PPAR[0].sum() + 2e-6) * MU * gamma
    gr = g_R(t, PPAR)
    assert np.abs(P[:, 0] - gr * MU * gamma).max() <= tol
    assert np.abs(P[:, 1] - (-gr * MU * gamma ** 2 / 3)).max() <= tol
    assert P[-1, 0] < 0.6 * P[0, 0]                                         # it did relax: g_inf = 0.5
    assert t[-1] > 3 * PPAR[2].max()


def test_q4_dilatation_relaxes_with_the_bulk_terms():
    """Equibiaxial in-plane stretch held (plane strain, J = (1 + e)^2): tau = g_R dev tau0 + k_R p0 I,
    so P11 = (g_R d11 + k_R p0) / (1 + e) with d11 = mu J^(-2/3) ((1 + e)^2 - tr b / 3)."""
    e, dt = 0.01, 2e-7
    t, P = _relaxation_q4(np.eye(2) * (1 + e), PPAR, dt, 400)
    J = (1 + e) ** 2
    d11 = MU * J ** (-2 / 3) * ((1 + e) ** 2 - (2 * (1 + e) ** 2 + 1) / 3)
    p0 = KB * J * (J - 1)
    expect = (g_R(t, PPAR) * d11 + k_R(t, PPAR) * p0) / (1 + e)
    x = dt / PPAR[2].min()
    assert np.abs(P[:, 2] - expect).max() <= (x * x / 24 * 0.3 + 2e-6) * abs(p0)
    assert P[-1, 2] < (1 - 0.1) * P[0, 2]


def test_h8_step_shear_relaxes_as_the_prony_series():
    """The same in 3D: a block of H8 under simple shear gamma in the x-z plane, held."""
    gamma, dt, n_steps = 0.2, 2e-7, 400
    mesh = block3d(0.003, 0.002, 0.002, 0.001)
    m = build_model_h8(mesh, MAT, 0.05)
    X, ne = mesh.nodes, mesh.n_elements
    u = np.zeros_like(X)
    u[:, 0] = gamma * X[:, 2]
    conn, geo = h8.pack(mesh.elements, m.B, m.hX, m.volume, m.k_hg, m.length)
    st, vis = ve.state(ne, 7, PPAR.shape[1]), elements.vis_state(ne, 3)
    top = np.isclose(X[:, 2], X[:, 2].max())
    area = 0.003 * 0.002
    P13 = []
    for n in range(n_steps + 1):
        f = np.zeros_like(X)
        J, es, eh, evd = np.ones(ne), np.zeros(ne), np.zeros(ne), np.zeros(ne)
        elements.element_forces_scatter(u if n else 0 * u, 0 * u, conn, geo, MU, KB, MAT.density,
                                        m.dilatational_speed, 0.0, 0.0, 0.0, dt, False, f, vis, J, es, eh, evd,
                                        st, PPAR, dt)
        if n:
            P13.append(f[top, 0].sum() / area)
    t = dt * (np.arange(n_steps) + 0.5)
    x = dt / PPAR[2].min()
    assert np.abs(np.array(P13) - g_R(t, PPAR) * MU * gamma).max() <= (x * x / 24 * 0.5 + 2e-6) * MU * gamma
    assert P13[-1] < 0.6 * P13[0]


# ----------------------------------------------------------------------------- dispersion
def _periodic_chain(n_el, h):
    """A row of n_el square Q4 elements, periodic across its height (top nodes = bottom nodes):
    every field depends on x only, so the chain carries exact plane waves (no hourglass: gamma . u = 0).
    Returns the model of the open strip (its geometry), the remapped connectivity and lumped mass."""
    mesh = block(n_el * h, h, h)
    m = build_model(mesh, MAT, 0.05)
    X = mesh.nodes
    bottom = np.flatnonzero(np.isclose(X[:, 1], 0.0))
    bottom = bottom[np.argsort(X[bottom, 0])]
    remap = np.empty(mesh.n_nodes, np.int64)
    for i in range(mesh.n_nodes):
        remap[i] = bottom[np.argmin(np.abs(X[bottom, 0] - X[i, 0]))]
    conn = remap[mesh.elements]
    uniq = {int(b): j for j, b in enumerate(bottom)}
    conn = np.vectorize(uniq.get)(conn)
    mass = np.full(n_el + 1, MAT.density * h * h)
    mass[[0, -1]] *= 0.5
    return m, conn, mass, X[bottom, 0]


def _chain_wave(ppar, freq, amplitude=1e-6, per_wavelength=40, wavelengths=8, kelvin_voigt_time=0.0):
    """Drive u_y = a s(t) sin(w t) at x = 0 of the periodic chain (a plane S wave along x), record
    u_y at x1 = 1 and x2 = 2 wavelengths, and fit a sin(w t) + b cos(w t) over 3 periods of the
    steady part before the end's reflection returns. ``kelvin_voigt_time``: the kernels' Kelvin-Voigt
    t_d (s; the step is cut to its stable value). Returns (x, complex amplitudes)."""
    w = 2 * np.pi * freq
    cs = np.sqrt(MU / MAT.density)
    lam = cs / freq
    h = lam / per_wavelength
    n_el = per_wavelength * wavelengths
    m, conn, mass, xs = _periodic_chain(n_el, h)
    cq, geo = q4.pack(conn, m.B, m.gamma, m.area, m.k_hg, m.length)
    ne, nn = n_el, n_el + 1
    xi = kelvin_voigt_time * CD / m.length.min()
    dt = 0.5 * h / CD * (np.sqrt(1 + xi * xi) - xi)
    period = 1 / freq
    t_ramp = 2 * period
    stations = [per_wavelength, 2 * per_wavelength]
    t_fit0 = t_ramp + 2 * lam / (0.9 * cs) + period
    t_end = t_fit0 + 3 * period
    assert t_end < (2 * wavelengths - 2) * lam / (1.1 * cs)               # before the reflection
    u, v = np.zeros((nn, 2)), np.zeros((nn, 2))
    f = np.zeros((nn, 2))
    st, vis = ve.state(ne, ve.n_components(2, ppar), ppar.shape[1]), elements.vis_state(ne, 2)
    J, ew, es, eh, evd = (np.zeros(ne) for _ in range(5))
    rec, times = [], []
    t = 0.0
    while t < t_end:
        s = min(1.0, t / t_ramp)
        u[0, 1] = amplitude * s * s * (3 - 2 * s) * np.sin(w * t)
        if ppar.shape[1]:
            elements.element_forces_scatter(u, v, cq, geo, MU, KB, MAT.density, CD, 0.0, 0.0, kelvin_voigt_time, dt,
                                            False, f, vis, J, es, eh, evd, st, ppar, dt)
        else:
            elements.element_forces_scatter(u, v, cq, geo, MU, KB, MAT.density, CD, 0.0, 0.0, kelvin_voigt_time, dt,
                                            False, f, vis, J, es, eh, evd, *elements.no_prony(), dt)
        if t >= t_fit0:
            rec.append(u[stations, 1].copy())
            times.append(t)
        v[:, 1] -= dt * f[:, 1] / mass
        v[0, 1] = 0.0
        u[1:, 1] += dt * v[1:, 1]
        t += dt
    times, rec = np.array(times), np.array(rec)
    A = np.stack([np.sin(w * times), np.cos(w * times)], axis=1)
    coef, *_ = np.linalg.lstsq(A, rec, rcond=None)
    # u = Re(Z exp(i w t)) with Z = b - i a  (a sin + b cos)
    Z = coef[1] - 1j * coef[0]
    return xs[stations], Z


def _speed_and_attenuation(x, Z, w, k_guess):
    """(phase speed w / Re k (m/s), Im k (1/m)) between the two stations, the phase unwrapped about k_guess."""
    dx = x[1] - x[0]
    phase = -np.angle(Z[1] / Z[0])
    re_k = (phase + 2 * np.pi * np.round((k_guess * dx - phase) / (2 * np.pi))) / dx
    return w / re_k, -np.log(np.abs(Z[1] / Z[0])) / dx


def test_plane_shear_wave_speed_and_attenuation_follow_the_complex_modulus():
    """A harmonic plane S wave at w tau = 1 (the loss peak of the term): between two stations one
    wavelength apart the phase gives Re k and the amplitude ratio Im k, against
    k = w sqrt(rho / mu*), mu* = mu (1 - g) + mu g i w tau / (1 + i w tau) (u ~ exp(i (w t - k x))).
    Tolerances: the discretization error, second order in h (measured: speed -0.46 %, -0.11 %,
    -0.03 % and attenuation +1.4 %, +0.36 %, +0.09 % at 20, 40, 80 elements per wavelength); the
    elastic speed is 8 % away, so the test can tell."""
    freq = 2000.0
    w = 2 * np.pi * freq
    g, tau = 0.3, 1.0 / w
    ppar = ve.prony_parameters([g], [tau])
    x, Z = _chain_wave(ppar, freq)
    mu_star = MU * (1 - g) + MU * g * 1j * w * tau / (1 + 1j * w * tau)
    k = w * np.sqrt(MAT.density / mu_star)
    k = k.real - 1j * abs(k.imag)
    # the phase lag over the stations' distance is Re(k) dx ~ 2 pi (+ a little): unwrap about it
    c_meas, im_k = _speed_and_attenuation(x, Z, w, k.real)
    c_true = w / k.real
    assert c_meas == pytest.approx(c_true, rel=3e-3)
    assert im_k == pytest.approx(-k.imag, rel=1e-2)
    assert abs(w / k.real - np.sqrt(MU / MAT.density)) > 0.05 * np.sqrt(MU / MAT.density)


def test_elastic_chain_carries_the_wave_unattenuated():
    """The same chain without Prony terms: c = c_s (to the chain's dispersion) and no attenuation:
    the check of the measurement itself."""
    freq = 2000.0
    x, Z = _chain_wave(np.zeros((3, 0)), freq, per_wavelength=20, wavelengths=6)
    w, dx = 2 * np.pi * freq, x[1] - x[0]
    cs = np.sqrt(MU / MAT.density)
    c_meas, im_k = _speed_and_attenuation(x, Z, w, w / cs)
    assert c_meas == pytest.approx(cs, rel=5e-3)
    assert abs(im_k * dx) < 1e-2                   # |ln |Z1 / Z0||: no attenuation


def test_kelvin_voigt_shear_wave_follows_its_complex_modulus():
    """material.kelvin_voigt_time t_v: a harmonic plane S wave at w t_v = 0.15 against
    k = w sqrt(rho / mu*), mu* = mu (1 + i w t_v), at 20 and 40 elements per wavelength. The speed
    is taken relative to the elastic chain at the same resolution (the chain's own dispersion, -0.4 %
    and -0.1 %, cancels; what is left is the viscous term's half-step lag, O(w dt): measured +0.03 %
    and +0.007 %), so 0.1 % against the 0.84 % by which the viscous speed differs from the elastic
    one. The attenuation (a 37 % amplitude loss per wavelength) converges at second order in h:
    measured +1.2 % and +0.29 %, asserted within 2 % and 0.5 % and falling by at least 3x."""
    freq = 2000.0
    w = 2 * np.pi * freq
    t_v = 0.15 / w
    cs = np.sqrt(MU / MAT.density)
    k = w * np.sqrt(MAT.density / (MU * (1 + 1j * w * t_v)))
    k = k.real - 1j * abs(k.imag)
    assert abs((w / k.real) / cs - 1) > 8e-3
    errors = []
    for per_wavelength in (20, 40):
        x, Z = _chain_wave(np.zeros((3, 0)), freq, per_wavelength=per_wavelength, wavelengths=6,
                           kelvin_voigt_time=t_v)
        x0, Z0 = _chain_wave(np.zeros((3, 0)), freq, per_wavelength=per_wavelength, wavelengths=6)
        c_kv, att_kv = _speed_and_attenuation(x, Z, w, k.real)
        c_el, _ = _speed_and_attenuation(x0, Z0, w, w / cs)
        assert c_kv / c_el == pytest.approx((w / k.real) / cs, abs=1e-3)
        errors.append(abs(att_kv / -k.imag - 1))
    assert errors[0] < 0.02 and errors[1] < 0.005 and errors[0] > 3 * errors[1]


# ----------------------------------------------------------------------------- energy
def test_energy_balance_with_prony_terms_and_the_relaxed_energy():
    """A block sheared by its top edge (fast smooth step, then held; bottom fixed) with the Prony
    series: ETOTAL within 1 % of ALLWK throughout, ALLVD >= 0, and once relaxed and at rest the
    stored energy ALLIE is the long-term spring's, g_inf mu gamma^2 / 2 x area (the closed form
    of simple shear, 2 %: the hourglass and the residual motion) and ALLVD the rest of the work."""
    W, H, hsz, gamma = 0.004, 0.002, 0.0005, 0.05
    mesh = block(W, H, hsz)
    m = build_model(mesh, MAT, 0.05)
    ppar = ve.prony_parameters([0.3, 0.2], [2e-5, 2e-4])
    X = mesh.nodes
    top, bot = np.flatnonzero(np.isclose(X[:, 1], H)), np.flatnonzero(np.isclose(X[:, 1], 0.0))
    side = np.flatnonzero(np.isclose(X[:, 0], 0.0) | np.isclose(X[:, 0], W))
    side = np.setdiff1d(side, np.concatenate([top, bot]))
    presc = (Prescribed.of(bot, 0, 0.0) + Prescribed.of(bot, 1, 0.0) + Prescribed.of(top, 1, 0.0)
             + Prescribed.of(top, 0, gamma * H, kind=0, t0=0.0, t1=2e-5))
    # the sides follow simple shear too (a homogeneous field: the closed form applies)
    for n in side:
        presc = presc + Prescribed.of([n], 0, gamma * X[n, 1], kind=0, t0=0.0, t1=2e-5)
        presc = presc + Prescribed.of([n], 1, 0.0)
    dt = 0.5 * m.stable_time_step(0.06)
    ig = Explicit(m, dt, presc, bulk_viscosity=(0.06, 1.2), serial=True)
    ig.set_prony(ppar)
    worst, vd_min = 0.0, 0.0
    for t in np.linspace(2e-5, 3e-3, 60):
        ig.advance_to(t)
        e = ig.energies()
        worst = max(worst, abs(e["ETOTAL"]) / e["ALLWK"])
        vd_min = min(vd_min, e["ALLVD"] / e["ALLWK"])
    e = ig.energies()
    g_inf = 1 - ppar[0].sum()
    psi_inf = g_inf * 0.5 * MU * gamma ** 2 * W * H
    assert worst < 1e-2
    assert vd_min > -1e-3
    assert e["ALLKE"] < 1e-3 * e["ALLWK"]
    assert e["ALLIE"] == pytest.approx(psi_inf, rel=2e-2)
    assert e["ALLVD"] == pytest.approx(e["ALLWK"] - e["ALLIE"], rel=2e-2)
    assert e["ALLVD"] > 0.3 * e["ALLWK"]


def test_checkpoint_arrays_include_the_prony_state():
    m = build_model(block(0.002, 0.001, 0.0005), MAT, 0.05)
    ig = Explicit(m, 1e-8, serial=True)
    assert ig.state_arrays()["prony"].size == 0 and ig.prony_energy_shift == 0.0
    ig.set_prony(PPAR)
    assert ig.state_arrays()["prony"].shape == (blocks.n_blocks(m.mesh.n_elements) * ve.n_rows(5, 2) * blocks.RS,)


def test_bad_prony_input_is_refused():
    from detachwave.config.schema import Material
    for kw in ({"prony_g": [0.5, 0.6], "prony_tau": [1e-3, 1e-2]}, {"prony_g": [0.2], "prony_tau": []},
               {"prony_g": [0.2], "prony_tau": [0.0]}, {"prony_g": [0.2], "prony_tau": [1e-3], "prony_k": [-0.1]}):
        with pytest.raises(ValueError):
            Material(bulk_to_shear_ratio=20.0, **kw)
    Material(bulk_to_shear_ratio=20.0, prony_g=[0.2], prony_tau=[1e-3])


def test_state_round_trip_continues_bit_for_bit():
    """What a checkpoint does (state_arrays -> load_state into a fresh integrator): the run with
    Prony terms continues exactly as the uninterrupted one."""
    mesh = block(0.004, 0.002, 0.0005)
    m = build_model(mesh, MAT, 0.05)
    top, bot = mesh.boundary("top"), mesh.boundary("bottom")
    presc = Prescribed.of(bot, 1, 0.0) + Prescribed.of(top, 0, 1e-4, kind=0, t0=0.0, t1=2e-5)
    dt = 0.5 * m.stable_time_step(0.06)

    def fresh():
        ig = Explicit(m, dt, presc, serial=True)
        ig.set_prony(PPAR)
        return ig

    a = fresh()
    a.advance_to(4e-5)
    b = fresh()
    b.load_state({k: v.copy() for k, v in a.state_arrays().items()})
    a.advance_to(8e-5)
    b.advance_to(8e-5)
    assert np.array_equal(a.u, b.u) and np.array_equal(a.prony, b.prony)
    assert a.energies() == b.energies()


def test_a_run_with_the_vps_preset_closes_its_energy_balance(tmp_path):
    """The preset of docs/viscoelasticity.md through dw.simulate (coarse mesh, short times):
    |ETOTAL| below 1 % of ALLWK over the run (once ALLWK is 10 % of its final value; measured 0.4 %),
    and the Prony terms dissipate: ALLVD above the same run's without them by more than 1 % of
    ALLWK (measured 2.9 %; ALLVD of both is mostly the mass damping of the indentation step)."""
    import detachwave as dw
    base = ["solver.mesh_damping_ratio=0.0", "geometry.element_size_contact=4e-4", "geometry.element_size_far=1e-3",
            "loading.indentation_time=4e-4", "loading.hold_time=2e-4", "loading.sliding_time=6e-4",
            "output.frame_interval=2e-6"]
    prony = ["material.youngs_modulus=1.222e6", "material.prony_g=[0.1]", "material.prony_tau=[3e-6]"]
    res = dw.simulate(dw.load_config(overrides=base + prony), tmp_path / "run", progress=False, analyze=False)
    el = dw.simulate(dw.load_config(overrides=base), tmp_path / "elastic", progress=False, analyze=False)
    assert res.attrs["termination"] == "completed"
    wk = res["ALLWK"].values
    late = wk > 0.1 * wk.max()
    assert np.abs(res["ETOTAL"].values[late] / wk[late]).max() < 1e-2
    assert res["ALLVD"].values[-1] > el["ALLVD"].values[-1] + 1e-2 * wk[-1]

r"""Finite-strain viscoelasticity: a Prony series on the Neo-Hookean response (the parts the Q4 and
H8 kernels share; the element arithmetic is in :mod:`detachwave.kernels.q4` and
:mod:`detachwave.kernels.h8`, the NumPy twins in :mod:`detachwave.kernels.reference`).

The model (Simo 1987, Comput. Methods Appl. Mech. Eng. 60, 153; Simo & Hughes 1998,
"Computational Inelasticity", sections 10.2-10.3; the relaxation functions and the recursive update
are those of the Abaqus Theory Manual 4.8.2, "Finite-strain viscoelasticity")::

    g_R(t) = 1 - sum_i g_i (1 - exp(-t / tau_i))        shear relaxation modulus (normalized)
    k_R(t) = 1 - sum_i k_i (1 - exp(-t / tau_i))        bulk relaxation modulus (normalized)

    S0(t)  = F^-1 dev(tau0) F^-T                        instantaneous deviatoric PK2 (Pa), from the
                                                        Neo-Hookean tau0 = mu dev(Jm23 b) + p0 I
    p0(t)  = K J (J - 1)                                instantaneous Kirchhoff pressure (Pa)
    S_dev(t) = int_0^t g_R(t - s) dS0/ds ds = g_inf S0 + sum_i h_i          (g_inf = 1 - sum g_i)
    p(t)     = int_0^t k_R(t - s) dp0/ds ds = k_inf p0 + sum_i hp_i
    tau      = dev(F S_dev F^T) + p I               (Kirchhoff; dev: a spatial deviator, = F DEV[S] F^T
                                                     with Simo's Lagrangian DEV[S] = S - (S:C) C^-1 / 3)

The hereditary integral is taken on the PK2 stress (invariant under rigid rotations, so the model is
objective) and, with dS0/ds constant over a step, its recursive update is exact::

    h_i^{n+1} = e_i h_i^n + g_i (1 - e_i) / (dt / tau_i) (S0^{n+1} - S0^n),   e_i = exp(-dt / tau_i)

(and the same for hp_i with k_i and p0). The kernels split it: before the element pass,
``A = sum_i e_i h_i^n - Gam S0^n`` (Gam = sum_i g_i (1 - e_i) / (dt / tau_i)) from the state alone;
the element pass then needs A and the scalars only, ``sum_i h_i^{n+1} = A + Gam S0^{n+1}`` so that
the overstress (the Prony part of the Kirchhoff stress, beyond the instantaneous Neo-Hookean one) is

    tau_pr = (Gam - G) dev(tau0) + dev(F A F^T) + ((Gam_k - G_k) p0 + A_p) I,   G = sum g_i, G_k = sum k_i;

after it, the h_i and S0 are updated from the new S0 (:func:`update_state`).

Energy. The overstress is kept with the viscous stress of the element (``vis``), so its work is
booked exactly like the bulk viscosity's (trapezoidal over the step, see docs/numerics.md), in ALLVD;
the kernels' strain energy stays the instantaneous psi0. Beside it each element keeps, at the
energy steps, ``shift = G psi_dev + G_k psi_vol - sum_i (|dev(F h_i F^T)|^2 / (4 g_i mu) + hp_i^2 /
(2 k_i K)) V0``: the integrators report ALLIE - shift (the energy stored in the equilibrium spring
g_inf psi_dev + k_inf psi_vol and in the Maxwell branches) and ALLVD + shift (the dissipation), so the
balance closes exactly as before and ALLVD is the physical dissipation (exact in the relaxed
limit, to O(strain) in the instantaneous one, where the branch energies are the small-strain
quadratic forms).

State layout (float32: half the memory traffic of float64; the stress is then exact to ~6e-8 of
itself): blocks of NB elements, rows RS apart (the layout of ``geo``). NC components per
stress (2D: S11, S22, S33, S12, p0 = 5; 3D: S11, S22, S33, S12, S13, S23, p0 = 7; without bulk
terms, all k_i = 0, p0 is dropped: 4 and 6, :func:`n_components`): rows
``0..NC-1`` S0^n, rows ``NC (1 + i) + j`` h_i, row ``NC (1 + nt)`` the energy shift (J/m or J).

Parameters travel as ``ppar`` (3, nt) float64: rows g_i (1), k_i (1), tau_i (s). With nt = 0 the
kernels run their elastic paths, untouched (bit-identical to the model without viscoelasticity).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from detachwave.kernels.blocks import RS, from_blocks, n_blocks, prefetch

STATE_DTYPE = np.float32
NC_2D, NC_3D = 5, 7


def n_components(dim: int, ppar: np.ndarray) -> int:
    """Stress components the state keeps: the deviatoric PK2 (2D: 4, 3D: 6) and p0 only when some
    k_i > 0 (without bulk terms the pressure needs no history: 20 % less state)."""
    return (4 if dim == 2 else 6) + (1 if ppar.shape[1] and np.any(ppar[1] > 0) else 0)


@njit(cache=True)
def ncomp(nd, ppar):
    """:func:`n_components` in the kernels (``nd`` the deviatoric components)."""
    for i in range(ppar.shape[1]):
        if ppar[1, i] > 0.0:
            return nd + 1
    return nd


def n_rows(nc: int, nt: int) -> int:
    """Rows per block of the state: S0, the nt terms, the energy shift."""
    return nc * (1 + nt) + 1


def prony_parameters(g=(), tau=(), k=None) -> np.ndarray:
    """The (3, nt) ``ppar`` array (rows g, k, tau) from the config's lists; checked."""
    g = np.asarray(g, dtype=float).reshape(-1)
    tau = np.asarray(tau, dtype=float).reshape(-1)
    k = np.zeros_like(g) if k is None or len(k) == 0 else np.asarray(k, dtype=float).reshape(-1)
    if not (g.shape == tau.shape == k.shape):
        raise ValueError("prony_g, prony_tau and prony_k must have the same length")
    if g.size and (np.any(g < 0) or np.any(k < 0) or g.sum() >= 1.0 or k.sum() >= 1.0
                   or np.any(~np.isfinite(tau)) or np.any(tau <= 0)):
        raise ValueError("Prony terms need g_i, k_i >= 0, sum g_i < 1, sum k_i < 1 and tau_i > 0")
    return np.ascontiguousarray(np.vstack([g, k, tau]))


def state(n_el: int, nc: int, nt: int) -> np.ndarray:
    """Zeroed Prony state of ``n_el`` elements (the undeformed, unstressed body); empty when nt = 0."""
    if nt == 0:
        return np.zeros(0, STATE_DTYPE)
    return np.zeros(n_blocks(n_el) * n_rows(nc, nt) * RS, STATE_DTYPE)


def rows(st: np.ndarray, n_el: int, nc: int, nt: int) -> np.ndarray:
    """The state as (n_el, n_rows) float64 (a copy), for tests and diagnostics."""
    return from_blocks(st, n_el, n_rows(nc, nt))


def energy_shift(st: np.ndarray, n_el: int, nc: int, nt: int) -> float:
    """Sum over elements of the energy shift of the last energy step (J/m in 2D, J in 3D): 0 without
    Prony terms."""
    if nt == 0 or st.size == 0:
        return 0.0
    return float(rows(st, n_el, nc, nt)[:, n_rows(nc, nt) - 1].sum())


@njit(cache=True)
def coefficients(ppar, dt):
    """Per-term factors of one step ``dt`` (s): (e_i, g_i (1 - e_i) / x_i, k_i (1 - e_i) / x_i) with
    x_i = dt / tau_i, as (nt, 3), and the scalars (Gam - G, Gam_k - G_k, Gam, Gam_k)."""
    nt = ppar.shape[1]
    c = np.empty((nt, 3))
    gam = 0.0
    gamk = 0.0
    gs = 0.0
    ks = 0.0
    for i in range(nt):
        x = dt / ppar[2, i]
        e = math.exp(-x)
        f = -math.expm1(-x) / x if x > 0.0 else 1.0
        c[i, 0] = e
        c[i, 1] = ppar[0, i] * f
        c[i, 2] = ppar[1, i] * f
        gam += c[i, 1]
        gamk += c[i, 2]
        gs += ppar[0, i]
        ks += ppar[1, i]
    return c, (gam - gs, gamk - ks, gam, gamk)


@njit(cache=True, inline="always")
def shift_setup(st, nc, nt, ppar):
    """For the element families' energy shift: the state's last row (a view of the block ``st``)
    and the sums G = sum g_i, G_k = sum k_i."""
    G = 0.0
    Gk = 0.0
    for i in range(nt):
        G += ppar[0, i]
        Gk += ppar[1, i]
    return st[(nc * (1 + nt)) * RS:(nc * (1 + nt) + 1) * RS], G, Gk


@njit(cache=True)
def prefetch_next(st, c, nr, nb):
    """Prefetch the state of block c + 1 (``nr`` rows of RS float32, 16 per cache line) while block c
    is computed: more streams than the hardware prefetcher follows otherwise."""
    if c + 1 < nb:
        nxt = st[(c + 1) * nr * RS:(c + 2) * nr * RS]
        for j in range(0, nr * RS, 16):
            prefetch(nxt, j)


@njit(cache=True, fastmath={"contract"}, error_model="numpy")
def history(n, st, nc, nd, coef, sums, pa):
    """``pa[j RS + k]`` = A_j = sum_i e_i h_ij - Gam_j S0_j for the n elements of a block (``st``
    a view that starts at the block; j < nd deviatoric with Gam, j = nd (if nc > nd) the pressure
    with Gam_k). Loops over k innermost: SIMD."""
    nt = coef.shape[0]
    for j in range(nc):
        gm = sums[2] if j < nd else sums[3]
        pj = pa[j * RS:(j + 1) * RS]
        sj = st[j * RS:(j + 1) * RS]
        for k in range(n):
            pj[k] = -gm * np.float64(sj[k])
    for i in range(nt):
        e = coef[i, 0]
        for j in range(nc):
            pj = pa[j * RS:(j + 1) * RS]
            hj = st[(nc * (1 + i) + j) * RS:(nc * (1 + i) + j + 1) * RS]
            for k in range(n):
                pj[k] += e * np.float64(hj[k])


@njit(cache=True, fastmath={"contract"}, error_model="numpy")
def update_state(n, st, nc, nd, coef, out, row0):
    """After the element pass: h_i = e_i h_i + gam_i (S0_new - S0) and S0 = S0_new, with S0_new in
    ``out[(row0 + j) RS + k]`` (the element pass's outputs), stored as float32."""
    nt = coef.shape[0]
    for i in range(nt):
        e = coef[i, 0]
        for j in range(nc):
            gi = coef[i, 1] if j < nd else coef[i, 2]
            hj = st[(nc * (1 + i) + j) * RS:(nc * (1 + i) + j + 1) * RS]
            sj = st[j * RS:(j + 1) * RS]
            oj = out[(row0 + j) * RS:(row0 + j + 1) * RS]
            for k in range(n):
                hj[k] = np.float32(e * np.float64(hj[k]) + gi * (oj[k] - np.float64(sj[k])))
    for j in range(nc):
        sj = st[j * RS:(j + 1) * RS]
        oj = out[(row0 + j) * RS:(row0 + j + 1) * RS]
        for k in range(n):
            sj[k] = np.float32(oj[k])

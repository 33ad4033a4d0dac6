r"""The element passes: one contract for the Q4 (:mod:`detachwave.kernels.q4`) and the H8
(:mod:`detachwave.kernels.h8`) elements, with or without the Prony series
(:mod:`detachwave.kernels.viscoelastic`).

Contract. Both passes take the same arguments::

    element_forces(u, v, conn, geo, mu, K, rho, cd, b1, b2, stiffness_damping_time, dt,
                   with_energy, fe, vis, J_el, e_strain, e_hg, e_vd, st, ppar, dt_pr,
                   cm=()) -> (work, inverted)
    element_forces_scatter(..., f_int, vis, ...) -> (work, inverted)

``u``, ``v`` (n_nodes, dim) u_n (m) and v_{n-1/2} (m/s): dim = 2 runs the Q4 element, 3 the H8.
``conn`` (n_el, nodes per element) uint32 and ``geo`` the family's :func:`pack`; mu, K (Pa), rho
(kg/m^3), cd the dilatational speed (m/s), b1, b2 the bulk viscosity (1), ``stiffness_damping_time`` the
stiffness-proportional (Kelvin-Voigt) damping time (s), dt the step the energies use (s). ``vis``
the kept viscous stress (:func:`vis_state`), replaced by this step's. ``J_el`` (n_el,) det F and,
when ``with_energy``, ``e_strain``/``e_hg`` (J/m in 2D, J in 3D) and ``e_vd`` (viscous power at
v_{n-1/2} x dt). ``st``/``ppar`` (3, nt)/``dt_pr`` the Prony state, terms and the step since the
last call (s); nt = 0 runs the elastic element (the Prony code is not entered: its bits are those of
the element alone). ``cm`` the elastic law and its coefficients (Pa), :func:`law_coefficients`:
() Neo-Hookean (the default; C10 = mu / 2), (C10, C01) Mooney-Rivlin, (C10, C20, C30) Yeoh, with
mu, K its small-strain moduli (mu0 = 2 (C10 + C01), K0 = 2 / D1), which the damping terms and cd
use; the Prony series runs on the Neo-Hookean law only (with terms, ``cm`` is not read). Returns the power of this and the previous step's viscous forces on v_{n-1/2}
(W/m or W; summed per block, then over blocks in ascending order) and the number of elements with
det F <= 0 or NaN (inversion is counted here, the same way for both families).

Element forces. The parallel pass fills ``fe`` (n_el, nodes x dim), element-major, row e holding
f_Ai at column dim A + i (the layout of both families): the node gather (:func:`gather`) then
reads each element-node's dim forces from one cache line (Q4: one element is 64 bytes); the serial
pass adds them into ``f_int`` (n_nodes, dim), zeroed first. Both add a node's element contributions
in ascending element order and call the same compiled block, so their forces are the same bits.

Blocks. Each block of NB elements: gather the nodal values (indirect, scalar;
:func:`detachwave.kernels.blocks.gather_nodes`); the element arithmetic, branch-free on contiguous buffers (it runs in SIMD
lanes); redo, with the exact cube root, the (rare) elements with |det F - 1| >= CBRT_RANGE (forces
zero where det F <= 0; the viscous stress and booked work do not depend on the cube root); copy the
per-element results out. The rows of a block's result buffer ``out`` are the element's return
values, the same order for both families (nf = nodes x dim)::

    0 .. nf-1  nodal forces      nf J     nf+1 strain energy   nf+2 hourglass energy
    nf+3 viscous power           nf+4 booked work             nf+5 .. the viscous stress (N_VIS)
    then, with Prony terms, S0 (NC_PR) and (Q4) F

Dimension dispatch: a branch on ``u.shape[1]`` at block level (not in the element loops); both
families' arrays have the same numba types, so one compiled pass serves both (its first compile
builds both element kernels, then the cache holds them).

Law dispatch: a branch on the length of ``cm`` at block level too (:func:`_compute`), each branch
running the one element loop (:func:`_compute_law`, inlined) with the literal law number, so that
each law gets its own SIMD loop (a runtime law inside the loop is not reliably unswitched by the
compiler, :mod:`detachwave.kernels.hyperelastic`). The length is part of the tuple's numba type, so
numba drops the other laws' branches before compiling: a run, or a test, compiles its own law's
element code only (each law's first compile builds that loop, then the cache holds it).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from detachwave.kernels import h8, q4
from detachwave.kernels import viscoelastic as ve
from detachwave.kernels.hyperelastic import MOONEY_RIVLIN, NEO_HOOKEAN, YEOH
from detachwave.kernels.blocks import (CBRT_RANGE, NB, RS, VIS_DTYPE, from_blocks, gather_nodes, n_blocks, prefetch,
                                       put, to_blocks)

_FM = {"contract"}
RUNS = 64           # the parallel pass's runs of consecutive blocks (one scratch allocation each)


def family(dim: int):
    """The element module of a dimension: :mod:`~detachwave.kernels.q4` (2) or :mod:`~detachwave.kernels.h8` (3)."""
    return q4 if dim == 2 else h8


def vis_state(n_el: int, dim: int) -> np.ndarray:
    """Zeroed kept viscous stress of ``n_el`` elements of the family of ``dim`` (N_VIS values per
    element in the blocked layout, :data:`detachwave.kernels.blocks.VIS_DTYPE`)."""
    return np.zeros(n_blocks(n_el) * family(dim).N_VIS * RS, VIS_DTYPE)


def vis_rows(vis: np.ndarray, n_el: int, dim: int) -> np.ndarray:
    """The viscous state as (n_el, N_VIS) (a copy), for tests and diagnostics."""
    return from_blocks(vis, n_el, family(dim).N_VIS)


def vis_from_rows(rows: np.ndarray) -> np.ndarray:
    """Inverse of :func:`vis_rows`."""
    return to_blocks(rows, VIS_DTYPE)


def no_prony():
    """The Prony arguments (st, ppar) of an elastic material: an empty state and no terms."""
    return np.zeros(0, ve.STATE_DTYPE), np.zeros((3, 0))


@njit(cache=True)
def _scratch(dim, prony):
    """The block buffers ``nod``, ``out``, ``pa`` (the history of the Prony terms). Separate
    allocations: slices of one would be typed as arrays of any layout, whose runtime strides turn
    the SIMD loads into gathers."""
    if dim == 2:
        return np.empty(q4.N_NOD * RS), np.empty((q4.N_OUT_PR if prony else q4.N_OUT) * RS), np.zeros(q4.NC_PR * RS)
    return np.empty(h8.N_NOD * RS), np.empty((h8.N_OUT_PR if prony else h8.N_OUT) * RS), np.zeros(h8.NC_PR * RS)


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _compute_law(dim, law, n, nod, geo, mat, vis, out):
    """The elastic element loop of a block (SIMD lanes) for a literal ``law``: all the element's
    values into ``out``."""
    if dim == 2:
        for k in range(n):
            put(out, k, q4._element(k, nod, geo, mat, vis, False, law), 0, q4.N_OUT)
    else:
        for k in range(n):
            put(out, k, h8._element(k, nod, geo, mat, vis, False, law), 0, h8.N_OUT)


@njit(cache=True, fastmath=_FM, error_model="numpy")
def _compute(dim, cm, n, nod, geo, mat, vis, out):
    """The elastic element arithmetic of a block: :func:`_compute_law` with the law as a literal
    (one SIMD loop per law). The law is the length of ``cm`` (:func:`law_coefficients`), a
    property of its type: numba prunes the other laws' branches before compiling, so each law's
    compile builds its own loop only."""
    if len(cm) == 2:
        _compute_law(dim, MOONEY_RIVLIN, n, nod, geo, mat, vis, out)
    elif len(cm) == 3:
        _compute_law(dim, YEOH, n, nod, geo, mat, vis, out)
    else:
        _compute_law(dim, NEO_HOOKEAN, n, nod, geo, mat, vis, out)


@njit(cache=True, fastmath=_FM, error_model="numpy")
def _compute_prony(dim, n, nod, geo, mat, vis, out, pa, cf):
    """:func:`_compute` with the Prony overstress (``pa`` the block's history, ``cf`` its factors)."""
    if dim == 2:
        for k in range(n):
            put(out, k, q4._element_prony(k, nod, geo, mat, vis, False, pa, cf), 0, q4.N_OUT_PR)
    else:
        for k in range(n):
            put(out, k, h8._element_prony(k, nod, geo, mat, vis, False, pa, cf), 0, h8.N_OUT_PR)


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _put_redone(out, k, r, nf, hi):
    """An element redone with the exact cube root: its values ``r`` but det F (row nf) into the
    rows < ``hi`` of ``out``."""
    put(out, k, r, 0, nf)
    put(out, k, r, nf + 1, hi)


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _redo_exact_law(dim, prony, law, n, nod, geo, mat, vis, out, pa, cf):
    """The elements of a block with |det F - 1| >= CBRT_RANGE (or NaN) again, with the exact cube
    root (kept out of the SIMD loops: a separate function, or the compiler would compute it under a
    mask for every element). Without Prony terms the booked work and the viscous stress of the SIMD
    pass stand (they do not depend on the cube root), with them every value but det F is redone
    (the overstress does); zeros where det F <= 0. Returns the elements with det F <= 0 or NaN."""
    nf, n_vis = (8, q4.N_VIS) if dim == 2 else (24, h8.N_VIS)
    inverted = 0
    for k in range(n):
        J = out[nf * RS + k]
        if abs(J - 1.0) < CBRT_RANGE:
            continue
        if dim == 2 and prony:
            _put_redone(out, k, q4._element_prony(k, nod, geo, mat, vis, True, pa, cf), nf, q4.N_OUT_PR)
        elif dim == 2:
            _put_redone(out, k, q4._element(k, nod, geo, mat, vis, True, law), nf, nf + 4)
        elif prony:
            _put_redone(out, k, h8._element_prony(k, nod, geo, mat, vis, True, pa, cf), nf, h8.N_OUT_PR)
        else:
            _put_redone(out, k, h8._element(k, nod, geo, mat, vis, True, law), nf, nf + 4)
        if not J > 0.0:
            inverted += 1
            for i in range(nf + 4, nf + 5 + n_vis):      # the booked work and the viscous stress
                out[i * RS + k] = 0.0
    return inverted


@njit(cache=True, fastmath=_FM, error_model="numpy")
def _redo_exact(dim, prony, cm, n, nod, geo, mat, vis, out, pa, cf):
    """:func:`_redo_exact_law` with the law of ``cm`` as a literal (the element code, and so its
    rounding, that of the SIMD loop's law; the other laws pruned, as in :func:`_compute`)."""
    if len(cm) == 2:
        return _redo_exact_law(dim, prony, MOONEY_RIVLIN, n, nod, geo, mat, vis, out, pa, cf)
    if len(cm) == 3:
        return _redo_exact_law(dim, prony, YEOH, n, nod, geo, mat, vis, out, pa, cf)
    return _redo_exact_law(dim, prony, NEO_HOOKEAN, n, nod, geo, mat, vis, out, pa, cf)


@njit(cache=True, fastmath=_FM, error_model="numpy")
def _results(c, n, nf, n_vis, out, dt, with_energy, vis_c, J_el, e_strain, e_hg, e_vd):
    """Per-element values of block c from ``out``: this step's viscous stress into ``vis_c`` (the
    block's view), det F into ``J_el`` and, when ``with_energy``, the energies into ``e_strain``,
    ``e_hg`` and ``e_vd`` (viscous power x dt). Returns the block's booked work (ascending)."""
    e0 = c * NB
    for i in range(n_vis):
        vi = vis_c[i * RS:(i + 1) * RS]
        oi = out[(nf + 5 + i) * RS:(nf + 6 + i) * RS]
        for k in range(n):
            vi[k] = oi[k]
    J_c = J_el[e0:e0 + n]       # views that start at the block: indices provably >= 0 (SIMD)
    for k in range(n):
        J_c[k] = out[nf * RS + k]
    if with_energy:
        s_c, h_c, d_c = e_strain[e0:e0 + n], e_hg[e0:e0 + n], e_vd[e0:e0 + n]
        for k in range(n):
            s_c[k] = out[(nf + 1) * RS + k]
            h_c[k] = out[(nf + 2) * RS + k]
            d_c[k] = out[(nf + 3) * RS + k] * dt
    work = 0.0
    for k in range(n):
        work += out[(nf + 4) * RS + k]
    return work


@njit(cache=True, fastmath=_FM, error_model="numpy")
def element_block(c, ne, u, v, conn, geo, mat, cm, dt, with_energy, vis, J_el, e_strain, e_hg, e_vd,
                  nod, out, st, ppar, coef, sums, pa):
    """Elements of block c (c NB <= e < min(ne, (c + 1) NB)): their nodal forces into the rows
    0 .. nf-1 of ``out`` and the per-element results out (:func:`_results`); with Prony terms
    (``ppar.shape[1] > 0``; ``coef``/``sums`` this step's factors,
    :func:`detachwave.kernels.viscoelastic.coefficients`) the state ``st`` is updated to this step
    and, at energy steps, its energy shift. ``nod``, ``out``, ``pa`` are scratch (:func:`_scratch`);
    ``mat`` = (mu, K, rho, cd, b1, b2, stiffness_damping_time, C10, C01, C20, C30), ``cm`` the
    elastic law's coefficients (:func:`law_coefficients`: their number is the law, read without
    Prony terms only; only that law's code is compiled). Returns (elements in the block, elements
    with det F <= 0 or NaN, the block's booked work)."""
    dim = u.shape[1]
    n_geo, n_vis, nd = (q4.N_GEO, q4.N_VIS, q4.ND_PR) if dim == 2 else (h8.N_GEO, h8.N_VIS, h8.ND_PR)
    nf = 8 if dim == 2 else 24
    nt = ppar.shape[1]
    e0 = c * NB
    n = min(NB, ne - e0)
    geo_c = geo[c * (n_geo * RS):(c + 1) * (n_geo * RS)]
    vis_c = vis[c * (n_vis * RS):(c + 1) * (n_vis * RS)]
    geo_next = geo[(c + 1) * (n_geo * RS):]
    if dim == 2:
        gather_nodes(e0, n, u, v, conn, nod, geo_next, 4, 2, 0)
    else:
        gather_nodes(e0, n, u, v, conn, nod, geo_next, 8, 3, h8.PF_GEO)
    nc = nr = 0
    if nt == 0:
        _compute(dim, cm, n, nod, geo_c, mat, vis_c, out)
        cf = (0.0, 0.0)
        st_c = st
    else:
        nc = ve.ncomp(nd, ppar)            # NC_PR, or nd without bulk terms
        nr = nc * (1 + nt) + 1
        st_c = st[c * (nr * RS):(c + 1) * (nr * RS)]
        ve.prefetch_next(st, c, nr, n_blocks(ne))
        ve.history(n, st_c, nc, nd, coef, sums, pa)
        cf = (sums[0], sums[1])
        _compute_prony(dim, n, nod, geo_c, mat, vis_c, out, pa, cf)
    bad = 0
    for k in range(n):
        if not abs(out[nf * RS + k] - 1.0) < CBRT_RANGE:
            bad += 1
    inverted = 0
    if bad > 0:
        inverted = _redo_exact(dim, nt > 0, cm, n, nod, geo_c, mat, vis_c, out, pa, cf)
    work = _results(c, n, nf, n_vis, out, dt, with_energy, vis_c, J_el, e_strain, e_hg, e_vd)
    if nt > 0:
        ve.update_state(n, st_c, nc, nd, coef, out, nf + 5 + n_vis)
        if with_energy and dim == 2:
            q4._energy_shift(n, st_c, nc, nt, nod, out, geo_c, mat, ppar)
        elif with_energy:
            h8._energy_shift(n, st_c, nc, nt, nod, out, geo_c, mat, ppar)
    return n, inverted, work


@njit(cache=True, inline="always")
def _prefetch_vis(vis, c, k, n_vis, pf):
    """``pf`` cache lines of the viscous state of block c + 2 per element k (H8: the element loop
    reads more streams than the hardware prefetcher follows; Q4: pf = 0)."""
    nxt = vis[(c + 2) * (n_vis * RS):]
    for j in range(pf):
        prefetch(nxt, (pf * k + j) * 8)


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _store(c, n, out, fe, vis, n_vis, pf, npe, dim):
    """The parallel pass's copy of block c's forces into ``fe`` (n_el, npe dim) (constant npe, dim)."""
    fe_c = fe[c * NB:c * NB + n]
    for k in range(n):
        _prefetch_vis(vis, c, k, n_vis, pf)
        for i in range(npe * dim):
            fe_c[k, i] = out[i * RS + k]


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _scatter(c, n, conn, out, f_int, vis, n_vis, pf, npe, dim):
    """The serial pass's addition of block c's forces into ``f_int`` (constant npe, dim),
    ascending element order."""
    conn_c = conn[c * NB:c * NB + n]
    for k in range(n):
        _prefetch_vis(vis, c, k, n_vis, pf)
        for A in range(npe):
            a = np.uint64(conn_c[k, A])
            for i in range(dim):
                f_int[a, i] += out[(dim * A + i) * RS + k]


def law_coefficients(law: int, c10: float, c01: float, c20: float, c30: float) -> tuple[float, ...]:
    """The ``cm`` of the element passes for the elastic law number ``law``
    (:mod:`detachwave.kernels.hyperelastic`) with coefficients C10, C01, C20, C30 (Pa): () for
    Neo-Hookean (C10 = mu / 2 from the shear modulus), (C10, C01) for Mooney-Rivlin, (C10, C20, C30)
    for Yeoh. The tuple's length is the law: a property of its numba type, so a run compiles the
    element code of its own law only."""
    if law == MOONEY_RIVLIN:
        return (float(c10), float(c01))
    if law == YEOH:
        return (float(c10), float(c20), float(c30))
    if law != NEO_HOOKEAN:
        raise ValueError(f"unknown elastic law number {law!r}: allowed {NEO_HOOKEAN}, {MOONEY_RIVLIN}, {YEOH}")
    return ()


@njit(cache=True)
def _material(mu, K, rho, cd, b1, b2, stiffness_damping_time, cm):
    """The ``mat`` tuple of the element kernels: (mu, K, rho, cd, b1, b2, td, C10, C01, C20, C30)
    from :func:`law_coefficients`' ``cm`` (() gives Neo-Hookean's C10 = mu / 2)."""
    if len(cm) == 2:
        return (mu, K, rho, cd, b1, b2, stiffness_damping_time, np.float64(cm[0]), np.float64(cm[1]), 0.0, 0.0)
    if len(cm) == 3:
        return (mu, K, rho, cd, b1, b2, stiffness_damping_time, np.float64(cm[0]), 0.0, np.float64(cm[1]),
                np.float64(cm[2]))
    return (mu, K, rho, cd, b1, b2, stiffness_damping_time, 0.5 * mu, 0.0, 0.0, 0.0)


@njit(cache=True, parallel=True)
def element_forces(u, v, conn, geo, mu, K, rho, cd, b1, b2, stiffness_damping_time, dt,
                   with_energy, fe, vis, J_el, e_strain, e_hg, e_vd, st, ppar, dt_pr, cm=()):
    """Parallel element pass (runs of blocks, one scratch per run): ``fe`` (n_el, nodes x dim) and
    the per-element results; returns (booked work, inverted elements). See the module docstring."""
    dim = u.shape[1]
    ne = conn.shape[0]
    nb = n_blocks(ne)
    mat = _material(mu, K, rho, cd, b1, b2, stiffness_damping_time, cm)
    coef, sums = ve.coefficients(ppar, dt_pr)
    runs = min(nb, RUNS)
    work_c = np.zeros(nb)
    bad_r = np.zeros(max(runs, 1), np.int64)
    for r in prange(runs):
        nod, out, pa = _scratch(dim, ppar.shape[1] > 0)
        for c in range(r * nb // runs, (r + 1) * nb // runs):
            n, bad, wb = element_block(c, ne, u, v, conn, geo, mat, cm, dt, with_energy, vis, J_el, e_strain,
                                       e_hg, e_vd, nod, out, st, ppar, coef, sums, pa)
            bad_r[r] += bad
            work_c[c] = wb
            if dim == 2:
                _store(c, n, out, fe, vis, q4.N_VIS, q4.PF_VIS, 4, 2)
            else:
                _store(c, n, out, fe, vis, h8.N_VIS, h8.PF_VIS, 8, 3)
    work = 0.0
    for c in range(nb):                              # ascending: the same sum as the scatter's
        work += work_c[c]
    return work, bad_r.sum()


@njit(cache=True)
def element_forces_scatter(u, v, conn, geo, mu, K, rho, cd, b1, b2, stiffness_damping_time, dt, with_energy,
                           f_int, vis, J_el, e_strain, e_hg, e_vd, st, ppar, dt_pr, cm=()):
    """Serial twin of :func:`element_forces` + :func:`gather`: each block's forces are added into
    ``f_int`` (n_nodes, dim), zeroed first (bit-identical to the gather); returns what
    :func:`element_forces` returns."""
    dim = u.shape[1]
    f_int[:] = 0.0
    ne = conn.shape[0]
    mat = _material(mu, K, rho, cd, b1, b2, stiffness_damping_time, cm)
    coef, sums = ve.coefficients(ppar, dt_pr)
    nod, out, pa = _scratch(dim, ppar.shape[1] > 0)
    work = 0.0
    inverted = 0
    for c in range(n_blocks(ne)):
        n, bad, wb = element_block(c, ne, u, v, conn, geo, mat, cm, dt, with_energy, vis, J_el, e_strain, e_hg,
                                   e_vd, nod, out, st, ppar, coef, sums, pa)
        inverted += bad
        work += wb
        if dim == 2:
            _scatter(c, n, conn, out, f_int, vis, q4.N_VIS, q4.PF_VIS, 4, 2)
        else:
            _scatter(c, n, conn, out, f_int, vis, h8.N_VIS, h8.PF_VIS, 8, 3)
    return work, inverted


@njit(cache=True, inline="always")
def _gather_node(flat, node_ptr, node_slot, f_int, n, dim):
    """Node n's force (constant dim): the sum of its slots s = e npe + A, f_Ai at dim s + i of
    ``flat``, in ascending element order."""
    s0 = s1 = s2 = 0.0
    for k in range(node_ptr[n], node_ptr[n + 1]):
        j = np.uint64(dim * node_slot[k])
        s0 += flat[j]
        s1 += flat[j + np.uint64(1)]
        if dim == 3:
            s2 += flat[j + np.uint64(2)]
    f_int[n, 0] = s0
    f_int[n, 1] = s1
    if dim == 3:
        f_int[n, 2] = s2


@njit(cache=True, parallel=True)
def gather(fe, node_ptr, node_slot, f_int):
    """Race-free assembly of :func:`element_forces`' ``fe`` (n_el, nodes x dim): node n sums the
    slots ``node_slot[node_ptr[n]:node_ptr[n+1]]`` (e x nodes + A) in ascending element order.

    Fills ``f_int`` (n_nodes, dim) (N/m in 2D, N in 3D).
    """
    flat = fe.reshape(-1)
    if f_int.shape[1] == 2:
        for n in prange(f_int.shape[0]):
            _gather_node(flat, node_ptr, node_slot, f_int, n, 2)
    else:
        for n in prange(f_int.shape[0]):
            _gather_node(flat, node_ptr, node_slot, f_int, n, 3)

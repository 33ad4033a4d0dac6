"""The block machinery the element families share (:mod:`detachwave.kernels.q4`,
:mod:`detachwave.kernels.h8`, the Prony state of :mod:`detachwave.kernels.viscoelastic`, the element
passes of :mod:`detachwave.kernels.elements`): the block size and the row stride of the block
buffers, the blocked (structure of arrays) layout of per-element data, the software prefetch hint,
the branch-free and the exact J^(-1/3), and the stores of an element's results into a block buffer.

Layout. Per-element data (the packed geometry ``geo``, the kept viscous stress ``vis``, the Prony
state) is stored in blocks of :data:`NB` elements, each block a structure of arrays flattened into a
1D buffer: value ``r`` of element ``c NB + k`` at ``(c n_rows + r) RS + k``. Flat 1D buffers with
compile-time row offsets are what lets the compiler vectorize the element loop (with 2D arrays every
row is a pointer of runtime stride and the alias checks give up); RS = NB + 8 keeps the rows off
multiples of 4 KiB apart.

Its own module so that the element families and the Prony state import it without importing each
other.
"""
from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

NB = 128            # elements per block: the block's buffers stay in L1/L2 until scattered
RS = NB + 8         # row stride of the block buffers (doubles): not a multiple of 4 KiB apart
CBRT_RANGE = 0.25   # |det F - 1| below which :func:`inv_cbrt_poly` is exact to round-off
_FM = {"contract"}  # FMA contraction only, no reassociation (the element kernels' fastmath flags)

# The kept viscous stress (``vis``) of both families is float64 (Q4 kept it in float32 before, H8 in
# float64). It enters only the booked viscous work (ALLVD), never the forces; in float64 that work
# is exact to round-off in both families, as the H8 booking tests require (1e-12: a step repeated
# from the same state books twice the power), at the cost of 48 bytes per Q4 element and step more
# memory traffic (the benchmarks in benchmarks/ measure it). The Prony state stays float32
# (:data:`detachwave.kernels.viscoelastic.STATE_DTYPE`).
VIS_DTYPE = np.float64


@njit(cache=True)
def n_blocks(n_el):
    """Blocks of :data:`NB` elements that hold ``n_el`` elements."""
    return (n_el + NB - 1) // NB


def to_blocks(rows: np.ndarray, dtype=np.float64) -> np.ndarray:
    """Per-element rows (n_el, n_rows) -> the blocked flat layout (n_blocks n_rows RS,) of ``dtype``
    (padding zero)."""
    ne, nr = rows.shape
    nb = n_blocks(ne)
    flat = np.zeros((nb * NB, nr))
    flat[:ne] = rows
    full = np.zeros((nb, nr, RS), dtype)
    full[:, :, :NB] = flat.reshape(nb, NB, nr).transpose(0, 2, 1)
    return full.reshape(-1)


def from_blocks(buf: np.ndarray, n_el: int, n_rows: int) -> np.ndarray:
    """Inverse of :func:`to_blocks`: (n_el, n_rows) float64 (a copy)."""
    return buf.reshape(-1, n_rows, RS)[:, :, :NB].transpose(0, 2, 1).reshape(-1, n_rows)[:n_el].astype(float)


@intrinsic
def prefetch(typingctx, arr, idx):
    """Prefetch hint (read, into L2) for the cache line of element ``idx`` of the 1D array ``arr``:
    no bounds check, a prefetch never faults. ``llvm.prefetch.p0i8`` is the typed-pointer name
    (LLVM <= 14); newer LLVM remangles it to ``.p0``."""
    sig = types.void(arr, idx)

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        i8p, i32 = ir.IntType(8).as_pointer(), ir.IntType(32)
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]),
                                            "llvm.prefetch.p0i8")
        builder.call(fn, [builder.bitcast(builder.gep(ary.data, [args[1]]), i8p), i32(0), i32(2), i32(1)])
        return context.get_dummy_value()

    return sig, codegen


@njit(cache=True, inline="always")
def inv_cbrt(J):
    """J^(-1/3) to round-off without libm's cbrt (~30 ns here).

    |J - 1| < 0.05 (the usual case for an elastomer): degree-5 Taylor guess (error < 2e-9) and one
    Newton step on y^-3 = J (quadratic: error < 1e-17). |J - 1| < 0.25: quadratic guess and three
    Newton steps. Elsewhere: the library cbrt.
    """
    d = J - 1.0
    if abs(d) < 0.05:
        d2 = d * d
        y = (1.0 - d * (1.0 / 3.0) + d2 * ((2.0 / 9.0) - d * (14.0 / 81.0))
             + d2 * d2 * ((35.0 / 243.0) - d * (91.0 / 729.0)))
        return y * (4.0 - J * y * y * y) * (1.0 / 3.0)
    if abs(d) < 0.25:
        y = 1.0 - d * (1.0 / 3.0) + d * d * (2.0 / 9.0)
        for _ in range(3):
            y = y * (4.0 - J * y * y * y) * (1.0 / 3.0)
        return y
    return 1.0 / np.cbrt(J)


@njit(cache=True, inline="always", fastmath=_FM)
def inv_cbrt_poly(J):
    """J^(-1/3), branch-free (so that a loop over elements vectorizes): degree-5 Taylor guess in
    d = J - 1 (relative error < 3.2e-5 for |d| < 0.25) and two Newton steps on y^-3 = J (quadratic:
    < 2e-9, then round-off, measured 3.3e-16). Not valid for |d| >= :data:`CBRT_RANGE`; the
    element block redoes those elements with :func:`inv_cbrt`."""
    d = J - 1.0
    d2 = d * d
    y = (1.0 - d * (1.0 / 3.0) + d2 * ((2.0 / 9.0) - d * (14.0 / 81.0))
         + d2 * d2 * ((35.0 / 243.0) - d * (91.0 / 729.0)))
    y = y * (4.0 - J * y * y * y) * (1.0 / 3.0)
    return y * (4.0 - J * y * y * y) * (1.0 / 3.0)


@intrinsic
def put(typingctx, out, k, r, lo, hi):
    """``out[i RS + k] = r[i]`` for lo <= i < hi: element k's values ``r`` (a tuple of floats) into
    the rows of a block buffer, as one explicit store per tuple element under its test lo <= i < hi
    (constants at the call sites: the compiler folds the tests). A loop indexing the tuple compiles,
    but halved the throughput of the element loops (it stops them from vectorizing)."""
    sig = types.void(out, k, r, lo, hi)

    def codegen(context, builder, signature, args):
        aryty, kty, rty, loty, hity = signature.args
        ary = context.make_array(aryty)(context, builder, args[0])
        kv = context.cast(builder, args[1], kty, types.intp)
        lov = context.cast(builder, args[3], loty, types.intp)
        hiv = context.cast(builder, args[4], hity, types.intp)
        for i, ty in enumerate(rty.types):
            iv = context.get_constant(types.intp, i)
            inside = builder.and_(builder.icmp_signed("<=", lov, iv), builder.icmp_signed("<", iv, hiv))
            with builder.if_then(inside):
                val = context.cast(builder, builder.extract_value(args[2], i), ty, aryty.dtype)
                idx = builder.add(context.get_constant(types.intp, i * RS), kv)
                builder.store(val, builder.gep(ary.data, [idx]))
        return context.get_dummy_value()

    return sig, codegen


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def gather_nodes(e0, n, u, v, conn, nod, geo_next, npe, dim, pf):
    """The nodal displacements u_Ai (row dim A + i of ``nod``) and velocities v_Ai (row npe dim +
    dim A + i) of elements e0 .. e0 + n - 1 (``conn`` (n_el, npe); constant npe, dim: the loops
    unroll); ``pf`` cache lines of ``geo_next`` (the next block's geometry, a view that starts at
    it) prefetched per element on the way (the H8 element reads more streams than the hardware
    prefetcher follows; Q4: pf = 0)."""
    conn_c = conn[e0:e0 + n]        # a view that starts at the block: k >= 0, no wraparound code
    nf = npe * dim
    for k in range(n):
        for j in range(pf):
            prefetch(geo_next, (pf * k + j) * 8)
        for A in range(npe):
            a = np.uint64(conn_c[k, A])
            for i in range(dim):
                nod[(dim * A + i) * RS + k] = u[a, i]
                nod[(nf + dim * A + i) * RS + k] = v[a, i]

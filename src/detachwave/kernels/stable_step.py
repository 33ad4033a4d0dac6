"""The stable time step of the *deformed* mesh, Q4 (2D) and H8 (3D), compiled.

The model's stable step (:meth:`detachwave.model_base.StableStep.stable_time_step`) is computed
once on the undeformed mesh; sheared and creased contact elements have a smaller one. This pass
evaluates the same formula on the current positions x = X + u:

    dt_el(x) = min_e L_e(x) / c_d (sqrt(1 + xi_e^2) - xi_e),  xi_e = b1 + t_d c_d / L_e(x)

(b1 the linear bulk viscosity, t_d the stiffness-proportional damping time, s), with L_e(x) the
model's characteristic length on the current geometry: Q4 area / longest diagonal
(:func:`detachwave.model2d.q4_geometry`), H8 1 / sqrt(2 B:B) with B the uniform gradients
(1/V) int dN/dx dV (:func:`detachwave.model3d.h8_geometry`'s, here by the divergence theorem). The
function of L_e above increases with L_e, so the minimum is at the shortest element. The penalty
springs of the substrate and the self-contact add a frequency bound omega2_springs (1/s^2,
constant: it depends on nodal masses and stiffnesses only) exactly as the setup combines them for
the initial step (:func:`detachwave.run.setup.stable_steps`, :func:`~detachwave.run.setup.self_contact_of`):

    dt(x) = 2 / sqrt((2 / dt_el(x))^2 + omega2_springs)

An inverted or degenerate element (area or volume <= 0) has L_e = 0, so the step is 0. The
lengths are computed per element into an array (in parallel, or by the one-thread loop when numba
runs one thread: the parallel launch costs more than the pass there) and reduced serially
(deterministic: the same lengths either way).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

CHUNK = 512        # elements per parallel chunk of the H8 pass (its work arrays allocated once per chunk)


@njit(cache=True, inline="always")
def _q4_length(X, u, elements, e, out):
    """L_e(x) of Q4 element e into out[e] (see :func:`q4_lengths`)."""
    n0, n1, n2, n3 = elements[e, 0], elements[e, 1], elements[e, 2], elements[e, 3]
    x0, y0 = X[n0, 0] + u[n0, 0], X[n0, 1] + u[n0, 1]
    x1, y1 = X[n1, 0] + u[n1, 0], X[n1, 1] + u[n1, 1]
    x2, y2 = X[n2, 0] + u[n2, 0], X[n2, 1] + u[n2, 1]
    x3, y3 = X[n3, 0] + u[n3, 0], X[n3, 1] + u[n3, 1]
    area = 0.5 * ((x2 - x0) * (y3 - y1) - (x3 - x1) * (y2 - y0))    # exact for a bilinear quad
    d1 = (x2 - x0) ** 2 + (y2 - y0) ** 2
    d2 = (x3 - x1) ** 2 + (y3 - y1) ** 2
    diag = np.sqrt(max(d1, d2))
    out[e] = area / diag if area > 0.0 and diag > 0.0 else 0.0


@njit(cache=True, parallel=True)
def q4_lengths(X, u, elements, out):
    """L_e(x) = area / longest diagonal (m) of Q4 elements at x = X + u into ``out`` (n_el,); 0
    for a non-positive area. Parallel over elements."""
    for e in prange(elements.shape[0]):
        _q4_length(X, u, elements, e, out)


@njit(cache=True)
def q4_lengths_serial(X, u, elements, out):
    """:func:`q4_lengths` on one thread (no parallel launch: 3-4x faster at 11k elements there)."""
    for e in range(elements.shape[0]):
        _q4_length(X, u, elements, e, out)


@njit(cache=True, inline="always")
def _h8_chunk(X, u, elements, faces, out, lo, hi):
    """The lengths of elements lo..hi-1 (see :func:`h8_lengths`)."""
    si = (-1.0, 1.0, 1.0, -1.0)
    ti = (-1.0, -1.0, 1.0, 1.0)
    x = np.empty((8, 3))
    g = np.empty((8, 3))                          # V B_a = int N_a n dA summed over the faces
    for e in range(lo, hi):
        for q in range(8):
            n = elements[e, q]
            for j in range(3):
                x[q, j] = X[n, j] + u[n, j]
                g[q, j] = 0.0
        for f in range(6):
            p0, p1, p2, p3 = faces[f, 0], faces[f, 1], faces[f, 2], faces[f, 3]
            ax = 0.25 * (x[p1, 0] - x[p0, 0] + x[p2, 0] - x[p3, 0])
            ay = 0.25 * (x[p1, 1] - x[p0, 1] + x[p2, 1] - x[p3, 1])
            az = 0.25 * (x[p1, 2] - x[p0, 2] + x[p2, 2] - x[p3, 2])
            cx = 0.25 * (x[p3, 0] - x[p0, 0] + x[p2, 0] - x[p1, 0])
            cy = 0.25 * (x[p3, 1] - x[p0, 1] + x[p2, 1] - x[p1, 1])
            cz = 0.25 * (x[p3, 2] - x[p0, 2] + x[p2, 2] - x[p1, 2])
            bx = 0.25 * (x[p0, 0] - x[p1, 0] + x[p2, 0] - x[p3, 0])
            by = 0.25 * (x[p0, 1] - x[p1, 1] + x[p2, 1] - x[p3, 1])
            bz = 0.25 * (x[p0, 2] - x[p1, 2] + x[p2, 2] - x[p3, 2])
            n0x, n0y, n0z = ay * cz - az * cy, az * cx - ax * cz, ax * cy - ay * cx      # a x c
            n1x, n1y, n1z = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx      # a x b
            n2x, n2y, n2z = by * cz - bz * cy, bz * cx - bx * cz, bx * cy - by * cx      # b x c
            for k in range(4):
                q = faces[f, k]
                s3, t3 = si[k] / 3.0, ti[k] / 3.0
                g[q, 0] += n0x + n1x * s3 + n2x * t3
                g[q, 1] += n0y + n1y * s3 + n2y * t3
                g[q, 2] += n0z + n1z * s3 + n2z * t3
        vol = 0.0
        ss = 0.0
        for q in range(8):
            vol += x[q, 0] * g[q, 0] + x[q, 1] * g[q, 1] + x[q, 2] * g[q, 2]
            ss += g[q, 0] * g[q, 0] + g[q, 1] * g[q, 1] + g[q, 2] * g[q, 2]
        vol /= 3.0
        out[e] = vol / np.sqrt(2.0 * ss) if vol > 0.0 and ss > 0.0 else 0.0     # B = g / V


@njit(cache=True, parallel=True)
def h8_lengths(X, u, elements, faces, out):
    """L_e(x) = 1 / sqrt(2 B:B) (m) of H8 elements at x = X + u into ``out`` (n_el,), with the
    uniform gradients B_a = (1/V) int dN_a/dx dV = (1/V) sum_faces int N_a n dA (divergence
    theorem; ``faces`` (6, 4) the hex faces, outward by the right-hand rule,
    :data:`detachwave.mesh.mesh.HEX_FACES`) and V = (1/3) sum_a x_a . (V B_a). On a bilinear face
    x(s, t) = x0 + a s + c t + b s t the area vector x_s x x_t = a x c + (a x b) s + (b x c) t is
    linear, so int N_i n dA = a x c + (a x b) s_i / 3 + (b x c) t_i / 3 exactly: the same B as
    the 2x2x2 Gauss rule of :func:`detachwave.model3d.h8_geometry` (to round-off), at a fifth of
    the cost. 0 for V <= 0."""
    ne = elements.shape[0]
    n_chunks = (ne + CHUNK - 1) // CHUNK
    for ch in prange(n_chunks):                       # work arrays once per chunk, not per element
        _h8_chunk(X, u, elements, faces, out, ch * CHUNK, min(ne, (ch + 1) * CHUNK))


@njit(cache=True)
def h8_lengths_serial(X, u, elements, faces, out):
    """:func:`h8_lengths` on one thread."""
    _h8_chunk(X, u, elements, faces, out, 0, elements.shape[0])


@njit(cache=True)
def step_of_length(length, cd, b1, stiffness_damping_time, omega2_springs):
    """dt = 2 / sqrt((2 / dt_el)^2 + omega2_springs), dt_el = L / c_d (sqrt(1 + xi^2) - xi),
    xi = b1 + t_d c_d / L (s); 0 for L <= 0."""
    if length <= 0.0:
        return 0.0
    xi = b1 + stiffness_damping_time * cd / length
    dt_el = length / cd * (np.sqrt(1.0 + xi * xi) - xi)
    w = 2.0 / dt_el
    return 2.0 / np.sqrt(w * w + omega2_springs)


class DeformedStableStep:
    """The deformed mesh's stable step of one model (Q4 or H8): ``__call__(u)`` (s), before any
    safety factor. ``cd`` the dilatational speed (m/s), ``b1`` the linear bulk viscosity (1),
    ``stiffness_damping_time`` t_d (s), ``omega2_springs`` the penalty and self-contact springs'
    bound (1/s^2)."""

    def __init__(self, nodes: np.ndarray, elements: np.ndarray, cd: float, b1: float,
                 stiffness_damping_time: float = 0.0, omega2_springs: float = 0.0):
        self.X = np.ascontiguousarray(nodes, dtype=np.float64)
        self.elements = np.ascontiguousarray(elements, dtype=np.int64)
        self.dim = self.X.shape[1]
        self.cd, self.b1, self.td = float(cd), float(b1), float(stiffness_damping_time)
        self.omega2_springs = float(omega2_springs)
        self.lengths = np.zeros(self.elements.shape[0])
        from detachwave.mesh.mesh import HEX_FACES
        self.faces = np.ascontiguousarray(HEX_FACES, dtype=np.int64)

    def min_length(self, u: np.ndarray) -> float:
        """min_e L_e(X + u) (m); the per-element lengths stay in :attr:`lengths`."""
        import numba
        serial = numba.get_num_threads() == 1
        if self.dim == 2:
            (q4_lengths_serial if serial else q4_lengths)(self.X, u, self.elements, self.lengths)
        else:
            (h8_lengths_serial if serial else h8_lengths)(self.X, u, self.elements, self.faces, self.lengths)
        return float(self.lengths.min())

    def __call__(self, u: np.ndarray) -> float:
        return float(step_of_length(self.min_length(u), self.cd, self.b1, self.td, self.omega2_springs))

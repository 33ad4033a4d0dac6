"""Compiled per-frame sampling of the lower surface and energy sums, 2D and 3D (lab frame, SI
units; cheap enough to run every frame without slowing the step loop).

The substrate is the plane normal to the last axis (y = 0 in 2D, z = 0 in 3D). A node's contact
indicator is 1 when its status is stick or slip, or (``tol > 0``) when its height above the
substrate is below ``tol`` (m: ``output.contact_gap``, an absolute gap, by default the TIR
evanescent depth; older configs: ``output.contact_tolerance`` x the contact element size), else 0.
``tol = 0`` is the raw status exactly, in 2D and 3D alike (before, the 2D sampler also counted open
nodes below the plane at tol = 0). The kymograph line also gives the TIR-rendered brightness
exp(-h / depth) of the surface's height h above the substrate (:func:`sample_line`). The
kymograph line (:func:`sample_line`) is the bottom node line in 2D and the centre line y = 0 of the
bottom in 3D; the 3D additions are the surface sums (:func:`surface_sums`) and the contact map
(:func:`contact_map`) of the bottom faces ``faces`` (n_f, 4), whose entries index the bottom node
list (so that ``status[faces[f, a]]`` is a corner's contact status). The contact map takes the same
indicator (``tol``; 0 = the raw status).
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _indicator(status, z, tol):
    """Contact indicator (1.0 / 0.0) of a node of status ``status`` at height ``z`` (m)."""
    return 1.0 if status > 0 or (tol > 0.0 and z < tol) else 0.0


@njit(cache=True)
def sample_line(X, u, status, line, grid, tol, contact_out, gap_out, depth=1.0e-7, bright_out=None):
    """Contact fraction and gap along a node line of the bottom surface on the kymograph grid.

    Parameters
    ----------
    X, u : (n_nodes, dim) reference positions and displacements (m)
    status : (n_l,) contact status of the line nodes (0 open, 1 stick, 2 slip)
    line : (n_l,) node ids sorted along the surface
    grid : (n_x,) increasing lab-frame x positions (m)
    tol : float
        Gap (m) below which an open node counts as in contact; 0 = status only.
    depth : float
        Evanescent depth (m) of the brightness.
    bright_out : (n_x,) array or None
        Filled (when given) with the TIR-rendered brightness exp(-h / depth) (1), h = max(height, 0)
        of the surface interpolated linearly between the nodes (the true height: a node hovering
        below ``tol`` is counted as contact and has gap 0 but brightness exp(-h / depth)); 0 outside
        the body.

    Fills ``contact_out`` (n_x,) with the piecewise-linear interpolation of the nodes' contact
    indicator (0 outside the body) and ``gap_out`` (n_x,) with the height above the substrate (m;
    0 at nodes that count as contact, NaN outside the body). Where the line folds (x not monotone
    along it) a grid point takes the lowest point above it (the one seen through the substrate); so
    does the scratch point x = 0.

    Returns
    -------
    contact length along the line (m), contact fraction at x = 0 (1), min over segments of
    x_{k+1} - x_k (m) and its segment index (a non-positive minimum means the surface folds onto
    itself).
    """
    a = X.shape[1] - 1                  # the normal axis
    nl = line.shape[0]
    c = np.empty(nl)
    for k in range(nl):
        c[k] = _indicator(status[k], X[line[k], a] + u[line[k], a], tol)
    length, min_dx, k_min = 0.0, np.inf, -1
    for k in range(nl - 1):
        i, j = line[k], line[k + 1]
        dx = (X[j, 0] + u[j, 0]) - (X[i, 0] + u[i, 0])
        dz = (X[j, a] + u[j, a]) - (X[i, a] + u[i, a])
        length += np.sqrt(dx * dx + dz * dz) * 0.5 * (c[k] + c[k + 1])
        if dx < min_dx:
            min_dx, k_min = dx, k
    # the lowest surface point above each grid point (the one seen through the substrate; several
    # segments cover a grid point where the surface folds)
    for g in range(grid.shape[0]):
        contact_out[g], gap_out[g] = 0.0, np.nan
        if bright_out is not None:
            bright_out[g] = 0.0
    low = np.full(grid.shape[0], np.inf)
    scratch, low0 = 0.0, np.inf
    for k in range(nl - 1):
        i, j = line[k], line[k + 1]
        xi, xj = X[i, 0] + u[i, 0], X[j, 0] + u[j, 0]
        if xj == xi:
            continue
        zi, zj = X[i, a] + u[i, a], X[j, a] + u[j, a]
        ci, cj = c[k], c[k + 1]
        yi, yj = max(zi, 0.0) * (1.0 - ci), max(zj, 0.0) * (1.0 - cj)
        g0 = np.searchsorted(grid, min(xi, xj), side="left")
        g1 = np.searchsorted(grid, max(xi, xj), side="right")
        for g in range(g0, g1):
            w = (grid[g] - xi) / (xj - xi)
            z = (1.0 - w) * zi + w * zj
            if z < low[g]:
                low[g] = z
                contact_out[g] = (1.0 - w) * ci + w * cj
                gap_out[g] = (1.0 - w) * yi + w * yj
                if bright_out is not None:
                    bright_out[g] = np.exp(-((1.0 - w) * max(zi, 0.0) + w * max(zj, 0.0)) / depth)
        if min(xi, xj) <= 0.0 <= max(xi, xj):
            w = (0.0 - xi) / (xj - xi)
            z = (1.0 - w) * zi + w * zj
            if z < low0:
                low0 = z
                scratch = (1.0 - w) * ci + w * cj
    return length, scratch, min_dx, k_min


@njit(cache=True)
def energy_sums(mass, v, vn, e_strain, e_hg, e_vd):
    """(kinetic 0.5 m v_{n-1/2}.v_{n+1/2}, strain, hourglass, bulk-viscous) energies (J/m in 2D, J in 3D)."""
    ke = 0.0
    for i in range(v.shape[0]):
        s = 0.0
        for d in range(v.shape[1]):
            s += v[i, d] * vn[i, d]
        ke += 0.5 * mass[i] * s
    es = 0.0
    eh = 0.0
    ev = 0.0
    for e in range(e_strain.shape[0]):
        es += e_strain[e]
        eh += e_hg[e]
        ev += e_vd[e]
    return ke, es, eh, ev


@njit(cache=True)
def surface_sums(X, u, status, bottom, faces, weights, tol):
    """(contact area (m^2), weighted contact fraction) of the bottom surface.

    The area sums each face's current area times the mean indicator of its 4 corners; the
    fraction is sum_k weights[k] c_k / sum_k weights[k] over the bottom nodes (``weights`` (n_b,),
    e.g. the scratch band's quadrature weights). ``status`` (n_b,) is the bottom nodes' status and
    ``tol`` (m) the gap below which an open node counts as in contact (0 = status only).
    """
    nb = bottom.shape[0]
    ind = np.empty(nb)
    for k in range(nb):
        ind[k] = _indicator(status[k], X[bottom[k], 2] + u[bottom[k], 2], tol)
    area = 0.0
    for f in range(faces.shape[0]):
        a, b, c, d = bottom[faces[f, 0]], bottom[faces[f, 1]], bottom[faces[f, 2]], bottom[faces[f, 3]]
        p0, p1, p2 = (X[c, 0] + u[c, 0] - X[a, 0] - u[a, 0], X[c, 1] + u[c, 1] - X[a, 1] - u[a, 1],
                      X[c, 2] + u[c, 2] - X[a, 2] - u[a, 2])
        q0, q1, q2 = (X[d, 0] + u[d, 0] - X[b, 0] - u[b, 0], X[d, 1] + u[d, 1] - X[b, 1] - u[b, 1],
                      X[d, 2] + u[d, 2] - X[b, 2] - u[b, 2])
        cross = np.sqrt((p1 * q2 - p2 * q1) ** 2 + (p2 * q0 - p0 * q2) ** 2 + (p0 * q1 - p1 * q0) ** 2)
        n_in = ind[faces[f, 0]] + ind[faces[f, 1]] + ind[faces[f, 2]] + ind[faces[f, 3]]
        area += 0.5 * cross * 0.25 * n_in
    num = den = 0.0
    for k in range(weights.shape[0]):
        num += weights[k] * ind[k]
        den += weights[k]
    return area, num / den if den > 0 else 0.0


@njit(cache=True)
def _triangle(px, py, pc, xg, yg, out):
    """Rasterise one triangle (lab x, y corners px, py, indicators pc) onto the grid ``out``."""
    det = (px[1] - px[0]) * (py[2] - py[0]) - (px[2] - px[0]) * (py[1] - py[0])
    if det == 0.0:
        return
    dxg, dyg = xg[1] - xg[0], yg[1] - yg[0]
    i0 = max(0, int(np.ceil((min(px[0], px[1], px[2]) - xg[0]) / dxg)))
    i1 = min(xg.shape[0] - 1, int(np.floor((max(px[0], px[1], px[2]) - xg[0]) / dxg)))
    j0 = max(0, int(np.ceil((min(py[0], py[1], py[2]) - yg[0]) / dyg)))
    j1 = min(yg.shape[0] - 1, int(np.floor((max(py[0], py[1], py[2]) - yg[0]) / dyg)))
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            s = ((xg[i] - px[0]) * (py[2] - py[0]) - (px[2] - px[0]) * (yg[j] - py[0])) / det
            t = ((px[1] - px[0]) * (yg[j] - py[0]) - (xg[i] - px[0]) * (py[1] - py[0])) / det
            if s >= -1e-12 and t >= -1e-12 and s + t <= 1.0 + 1e-12:
                out[j, i] = (1.0 - s - t) * pc[0] + s * pc[1] + t * pc[2]


@njit(cache=True)
def contact_map(X, u, status, bottom, faces, xg, yg, out, tol=0.0):
    """Contact indicator of the bottom surface on the uniform lab grid ``xg`` (n_x,) x ``yg`` (n_y,)
    (m), linear on the two triangles of each face (``tol``: the gap (m) below which an open node
    counts as contact; 0 = the raw status). Fills ``out`` (n_y, n_x): 0..1, 0 outside."""
    out[:] = 0.0
    px, py, pc = np.empty(3), np.empty(3), np.empty(3)
    for f in range(faces.shape[0]):
        for tri in range(2):
            for r in range(3):
                a = faces[f, (0, 1, 2)[r]] if tri == 0 else faces[f, (0, 2, 3)[r]]
                n = bottom[a]
                px[r], py[r] = X[n, 0] + u[n, 0], X[n, 1] + u[n, 1]
                pc[r] = _indicator(status[a], X[n, 2] + u[n, 2], tol)
            _triangle(px, py, pc, xg, yg, out)

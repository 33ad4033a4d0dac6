r"""Self-contact of the free surface: frictionless penalty node-to-facet contact, 2D and 3D alike.

The free surface (every boundary facet of the mesh except those whose nodes are all anchored,
i.e. the prescribed top) is a set of linear simplex facets with outward orientation: segments
(2 nodes) in 2D, triangles (3 nodes; each boundary quad split in two) in 3D. Every surface node is
a slave against every facet (two-pass), except the facets that hold a node of its 1-ring (itself
and the nodes it shares a facet with): the facets it belongs to and their immediate neighbours.

One step (called after the element pass, before the predictor, from u_n, like the internal force)::

    facet normals n_f, node normals (area-weighted mean of the node's facet normals)
    for each slave s: among the candidate facets, the closest-point projection x_p = sum_a N_a x_a
        with N_a >= -eps, gap g = n_f . (x_s - x_p) in (-depth_s, offset_s), n_s . n_f < 0
        (they face each other), depth_s = h_s (a node may pair through a wall one element thick:
        the surface must be two elements thick wherever it can fold);
        the active facet is the one of smallest |g|
    p = k_s (offset_s - g) > 0:  f_s += p n_f,  f_a -= N_a p n_f        (added to f_ext - f_int)

The force is the exact gradient of the penalty potential psi = k_s (offset_s - g)^2 / 2 (for a
closest-point projection dg/dx_a = -N_a n_f; the normal's variation is orthogonal to x_s - x_p),
so it is conservative. The energy booked in ALLIE (:data:`S_ENERGY`, at u_n, the time of the
element energies; like Abaqus, whose strain energy holds the penalty contact energy) is minus the
work of the self-contact forces, by the trapezoidal rule per node,
E_n = E_{n-1} - (F_{n-1} + F_n) . (x_n - x_{n-1}) / 2: exact for a linear spring, so E = psi
(:data:`S_POTENTIAL`) while every pair is held, and ETOTAL still closes when a pair is lost with a
compressed spring (beyond the detection depth, off a facet's edge, no longer facing) or found
already penetrating; the difference E - psi is reported on its own (:data:`S_LOST`). The force
pair is equal and opposite (sum N_a = 1) and has no moment (x_s - x_p is along n_f).

Penalty stiffness (``par[C_K_AREA]`` = 0, automatic): per slave k_s = r w^2 / (2 (1/m_s + max_a 1/m_a)), a over
the nodes of the slave's own facets (the partner's masses, alike where two surfaces meet),
with w = 2 / dt_el (the elastic stable step) and r = :data:`AUTO_RATIO`: a Gershgorin bound of the
two-pass springs on a node (row sum <= 4 k / m for equal masses) adds at most r w^2 to the highest
eigenvalue, so the stable step becomes dt_el / sqrt(1 + r) (0.953 dt_el for r = 0.1) on any mesh.
For a uniform 2D mesh at K/mu = 20 with the default damping this is about 1.9 E*/h per unit length
and pass (penetration ~ 0.13 h under a pressure of 0.5 E*). A given
stiffness (Pa/m (2D: N/m per m of surface and per m of depth), Pa/m in 3D) instead gives
k = k_area * trib_s (trib_s: the node's reference tributary length / area).

Search: a Verlet list of candidate (slave, facet) pairs within reach = facet radius (1 + 2 eps) +
max(depth, offset) h_s + margin, found on a uniform grid of cells of about two surface element
sizes (the facets binned by their box, each slave scanning the cells within max(depth, offset)
h_s of it; only the surface, never all pairs), rebuilt when two surface nodes may have approached
each other by the margin since the last build (the two largest displacements relative to the
surface's mean motion add up to more than the margin), when a facet has turned by theta_t = 36
degrees since (below) and when no list is stored (first call, a checkpoint loaded). The list
leaves out the smooth pairs: a facet whose normal is within theta_0 = 18 degrees of the normals
of all the slave's facets at the build cannot face the slave (n_s . n_f < facing = 0) before
some facet has turned by theta_t (theta_0 + 2 theta_t = 90 degrees; the node normal is a positive
combination of its facets' normals), so these pairs, the neighbours beyond the 1-ring that pass
the distance test wherever the surface is smooth (24 per slave on a 3D hemisphere), are not tested
at every step (:func:`build_pairs`, :func:`turned`; the angles are ``smooth`` (0.2) of
phi = arccos(facing), :func:`smooth_cosines`). Each step visits only the slaves with candidates, tests a candidate only when
the slave is within reach of the facet's current centroid, and computes normals only for the
slaves and facets that pass. The result does not depend on when the list was built (the list is
a superset of the pairs in range; of two facets at the same |g| the lower index wins).
"""
from __future__ import annotations

import numpy as np
from numba import njit

# --- par indices (float64 array ``scpar``) ---
C_K_AREA = 0      # Pa/m, given penalty stiffness per unit surface; 0 = automatic
C_OMEGA2 = 1      # 1/s^2, r (2/dt_el)^2 of the automatic stiffness
C_OFFSET = 2      # 1, activation offset as a fraction of the facet's reference size
C_DEPTH = 3       # 1, deepest penetration still detected, fraction of the facet size
C_MARGIN = 4      # m, Verlet margin of the candidate list
C_EPS = 5         # 1, tolerance on the barycentric coordinates of the projection
C_CELL = 6        # m, search cell size
C_FACING = 7      # 1, a pair needs n_s . n_f below this (the surfaces face each other)
C_DEPTH_HELD = 8  # 1, deepest penetration still detected for a slave in contact at the last step
C_SMOOTH = 9      # 1, the smooth-pair angle theta_0 as a fraction of phi = arccos(facing) (smooth_cosines)
N_SCPAR = 10
# --- state indices (float64 array ``scstate``) ---
S_ENERGY = 0      # J/m (2D) or J: self-contact energy at u_n booked in ALLIE: -(work of the self-contact
                  # forces) since the start (trapezoidal); = the potential S_POTENTIAL while no pair is lost
S_ACTIVE = 1      # active pairs in the last step
S_MAX_PEN = 2     # m, deepest geometric penetration (-g) seen so far
S_FIRST_T = 3     # s, time of the first self-contact (-1: none yet)
S_FIRST_X = 4     # m, position of the first self-contact (x, y, z)
S_PEN_NOW = 7     # m, deepest geometric penetration in the last step
S_BUILDS = 8      # candidate list builds so far
S_PEN_REL = 9     # 1, deepest penetration seen so far over the facet size
S_LAST_X = 10     # m, position of the deepest active pair of the last step (x, y, z)
S_VALID = 13      # 1 when the stored candidate list (buffers of :meth:`SelfContact.arrays`) is current
S_NIDX, S_NSL, S_NFN = 14, 15, 16       # its lengths (candidates, slaves with candidates, facets needed)
S_NEED = 17       # candidates of the last list that did not fit the buffer (the integrator grows it)
S_POTENTIAL = 18  # J/m (2D) or J: penalty potential psi at u_n of the last step (the pairs held now)
S_LOST = 19       # J/m (2D) or J: S_ENERGY - S_POTENTIAL: energy of pairs lost while compressed (> 0)
                  # or found already penetrating (< 0), booked but no longer (or never) in psi
S_BOOKED = 20     # 1 once the work booking has a previous step (x_prev, f_prev below)
N_SCSTATE = 21
# after the N_SCSTATE scalars, ``state`` holds the previous step's surface positions x_prev and
# self-contact forces f_prev (n_s x dim each, row-major): the trapezoidal work booking, checkpointed
# with the state

AUTO_RATIO = 0.1      # r of the automatic stiffness (stable step x 1/sqrt(1 + r) = 0.953)
OFFSET = 0.05         # activation offset, fraction of the facet size
DEPTH = 1.0           # detection depth of a new contact, fraction of the slave's surface element size (0.5 let the
                      # side of the cap fold through the arc at its corner; a node may pair through a wall one element thick)
DEPTH_HELD = 1.0      # detection depth of a slave already in contact at the last step
FACING = 0.0          # n_s . n_f below this: the node and the facet face each other
EPS = 0.05            # barycentric tolerance
MARGIN = 0.75         # Verlet margin of the candidate list, fraction of the median surface element size
SMOOTH = 0.2          # theta_0 / phi of the smooth-pair exclusion: 18 degrees, and a rebuild once a facet turned by 36
                      # (3D hemisphere, h = 0.4 mm, sliding: 0.5 -> 0.18 builds per step, 0.2 -> 0.115; the build dominates)


# ---------------------------------------------------------------------------------- geometry
@njit(cache=True, inline="always")
def _pos(X, u, i, d):
    return X[i, d] + u[i, d]


@njit(cache=True)
def project(X, u, facets, f, i, fn):
    """Closest-point projection of node i on the plane of facet f: (g, N0, N1, N2) with the gap
    g = n_f . (x_i - x_p) (m) and the barycentric coordinates N_a of x_p (N2 = 0 in 2D)."""
    dim = facets.shape[1]
    a, b = facets[f, 0], facets[f, 1]
    if dim == 2:
        tx, ty = _pos(X, u, b, 0) - _pos(X, u, a, 0), _pos(X, u, b, 1) - _pos(X, u, a, 1)
        dx, dy = _pos(X, u, i, 0) - _pos(X, u, a, 0), _pos(X, u, i, 1) - _pos(X, u, a, 1)
        L2 = tx * tx + ty * ty
        xi = (dx * tx + dy * ty) / L2 if L2 > 0.0 else -1.0
        return dx * fn[f, 0] + dy * fn[f, 1], 1.0 - xi, xi, 0.0
    c = facets[f, 2]
    e0, e1, e2 = (_pos(X, u, b, 0) - _pos(X, u, a, 0), _pos(X, u, b, 1) - _pos(X, u, a, 1),
                  _pos(X, u, b, 2) - _pos(X, u, a, 2))
    g0, g1, g2 = (_pos(X, u, c, 0) - _pos(X, u, a, 0), _pos(X, u, c, 1) - _pos(X, u, a, 1),
                  _pos(X, u, c, 2) - _pos(X, u, a, 2))
    d0, d1, d2 = (_pos(X, u, i, 0) - _pos(X, u, a, 0), _pos(X, u, i, 1) - _pos(X, u, a, 1),
                  _pos(X, u, i, 2) - _pos(X, u, a, 2))
    a11 = e0 * e0 + e1 * e1 + e2 * e2
    a12 = e0 * g0 + e1 * g1 + e2 * g2
    a22 = g0 * g0 + g1 * g1 + g2 * g2
    b1 = d0 * e0 + d1 * e1 + d2 * e2
    b2 = d0 * g0 + d1 * g1 + d2 * g2
    det = a11 * a22 - a12 * a12
    if det <= 0.0:
        return 0.0, -1.0, -1.0, -1.0
    s1 = (a22 * b1 - a12 * b2) / det
    s2 = (a11 * b2 - a12 * b1) / det
    return d0 * fn[f, 0] + d1 * fn[f, 1] + d2 * fn[f, 2], 1.0 - s1 - s2, s1, s2


# ---------------------------------------------------------------------------------- search
@njit(cache=True)
def _in_ring(ring_ptr, ring_idx, s, node):
    for q in range(ring_ptr[s], ring_ptr[s + 1]):
        if ring_idx[q] == node:
            return True
    return False


@njit(cache=True)
def smooth_cosines(facing, smooth):
    """(cos theta_0, cos theta_t) of the smooth-pair exclusion for the facing threshold ``facing``
    (a pair needs n_s . n_f < facing, phi = arccos(facing)) and the fraction ``smooth``: a pair
    whose normals are within theta_0 = smooth phi of each other at the build is left out of the
    list, which is rebuilt once a facet has turned by theta_t = (1 - smooth) phi / 2 since (then no
    left-out pair can face: theta_0 + 2 theta_t = phi). (2, 2) when facing is outside [0, 1) or
    smooth outside (0, 1) (no exclusion)."""
    if not (0.0 <= facing < 1.0 and 0.0 < smooth < 1.0):
        return 2.0, 2.0
    phi = np.arccos(facing)
    return np.cos(smooth * phi), np.cos(0.5 * (1.0 - smooth) * phi)


@njit(cache=True)
def _build_normals(X, u, facets, nf_ptr, nf_idx, bwork):
    """The build's unit facet normals (``bwork`` rows 0 .. n_f dim - 1, zeros for a facet of zero
    size) and, per slave, its node normal and the cosine and sine of its cone (the largest angle
    between the node normal and the normals of its facets; cosine -2: no cone, a facet of zero
    size or no normal)."""
    nfac, dim = facets.shape[0], facets.shape[1]
    ns = nf_ptr.shape[0] - 1
    fnb = bwork[:nfac * dim].reshape((nfac, dim))
    nnb = bwork[nfac * dim:(nfac + ns) * dim].reshape((ns, dim))
    cone_c = bwork[(nfac + ns) * dim:(nfac + ns) * dim + ns]
    cone_s = bwork[(nfac + ns) * dim + ns:(nfac + ns) * dim + 2 * ns]
    area = np.empty(nfac)
    for f in range(nfac):
        _facet_normal(X, u, facets, f, fnb, area)
        if not area[f] > 0.0:
            for d in range(dim):
                fnb[f, d] = 0.0
    for s in range(ns):
        ok = True
        L = 0.0
        for d in range(dim):
            w = 0.0
            for q in range(nf_ptr[s], nf_ptr[s + 1]):
                f = nf_idx[q]
                ok = ok and area[f] > 0.0
                w += area[f] * fnb[f, d]
            nnb[s, d] = w
            L += w * w
        c = 1.0
        if ok and L > 0.0:
            L = np.sqrt(L)
            for d in range(dim):
                nnb[s, d] /= L
            for q in range(nf_ptr[s], nf_ptr[s + 1]):
                f = nf_idx[q]
                dot = 0.0
                for d in range(dim):
                    dot += nnb[s, d] * fnb[f, d]
                c = min(c, dot)
        else:
            c = -2.0
        cone_c[s] = c
        cone_s[s] = np.sqrt(max(0.0, 1.0 - c * c))


@njit(cache=True)
def turned(X, u, facets, bwork, facing, smooth):
    """True when a facet with a normal at the last build has turned by theta_t
    (:func:`smooth_cosines`) or more since, or lost its size: the smooth-pair exclusion of that
    build no longer holds."""
    ct = smooth_cosines(facing, smooth)[1]
    if ct > 1.0:
        return False
    nfac, dim = facets.shape[0], facets.shape[1]
    fnb = bwork[:nfac * dim].reshape((nfac, dim))
    lim = ct * (1.0 + 1e-12)
    for f in range(nfac):
        n0, n1, n2 = _normal_vector(X, u, facets, f)
        b0, b1 = fnb[f, 0], fnb[f, 1]
        b2 = fnb[f, 2] if dim == 3 else 0.0
        if b0 == 0.0 and b1 == 0.0 and b2 == 0.0:
            continue                                     # no normal at the build: in no exclusion
        dot = n0 * b0 + n1 * b1 + n2 * b2
        L2 = n0 * n0 + n1 * n1 + n2 * n2
        if not (dot > 0.0 and dot * dot >= lim * lim * L2):
            return True
    return False


@njit(cache=True)
def build_pairs(X, u, nodes, facets, ring_ptr, ring_idx, hs, scpar, x_build, nf_ptr, nf_idx, bwork):
    """Candidate list of the slaves from the current positions (stored in ``x_build``): CSR
    (ptr (n_s + 1,), facet ids), the slaves that have candidates and the facets whose normals
    the forces need (the candidates and the facets of those slaves). A pair is a candidate when
    the slave is within facet radius (1 + 2 eps) + max(depth, offset) h_s + margin of the facet's
    centroid, the facet holds no node of the slave's 1-ring, and the pair is not smooth: with
    ``facing`` in [0, 1), a pair whose facet normal is within theta_0 (:func:`smooth_cosines`; 18
    degrees by default) of every normal of the slave's facets is left out (bounded through the
    slave's cone: angle(n_f, n_s) + cone_s <= theta_0), because it cannot pass the facing test
    until a facet has turned by theta_t (:func:`turned` asks for a rebuild then): with every facet
    normal of the slave within theta_0 + 2 theta_t = phi of n_f, the node normal (a positive
    combination of them) has n_s . n_f >= cos(phi) = facing. On a smooth surface these are all the
    neighbours beyond the 1-ring that the distance test lets through. Facets are binned on a
    uniform grid by their centroid box inflated by radius (1 + 2 eps) + margin; a slave scans the
    cells within max(depth, offset) h_s of it. The build's normals and cones are kept in ``bwork``
    (:func:`_build_normals`)."""
    ns, nfac, dim = nodes.shape[0], facets.shape[0], facets.shape[1]
    eps, margin = scpar[C_EPS], scpar[C_MARGIN]
    dfrac = max(scpar[C_DEPTH], scpar[C_DEPTH_HELD], scpar[C_OFFSET])
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for s in range(ns):
        for d in range(dim):
            x = _pos(X, u, nodes[s], d)
            x_build[s, d] = x
            lo[d] = min(lo[d], x)
            hi[d] = max(hi[d], x)
    for d in range(dim, 3):
        lo[d], hi[d] = 0.0, 0.0
    c0 = smooth_cosines(scpar[C_FACING], scpar[C_SMOOTH])[0]
    _build_normals(X, u, facets, nf_ptr, nf_idx, bwork)
    fnb = bwork[:nfac * dim].reshape((nfac, dim))
    nnb = bwork[nfac * dim:(nfac + ns) * dim].reshape((ns, dim))
    cone_c = bwork[(nfac + ns) * dim:(nfac + ns) * dim + ns]
    cone_s = bwork[(nfac + ns) * dim + ns:(nfac + ns) * dim + 2 * ns]
    cell = scpar[C_CELL]
    ncell = np.ones(3, np.int64)
    limit = max(8 * ns, 4096)
    while True:
        total = 1
        for d in range(dim):
            ncell[d] = int((hi[d] - lo[d]) / cell) + 1
            total *= ncell[d]
        if total <= limit:
            break
        cell *= 1.5
    cen = np.zeros((nfac, 3))
    reach = np.empty(nfac)
    box = np.zeros((nfac, 6), np.int64)
    count = np.zeros(total + 1, np.int64)
    for f in range(nfac):
        _facet_reach(X, u, facets, f, cen, reach)
        reach[f] = reach[f] * (1.0 + 2.0 * eps) + margin
        for d in range(dim):
            box[f, 2 * d] = max(0, int((cen[f, d] - reach[f] - lo[d]) / cell))
            box[f, 2 * d + 1] = min(ncell[d] - 1, int((cen[f, d] + reach[f] - lo[d]) / cell))
        for i in range(box[f, 0], box[f, 1] + 1):
            for j in range(box[f, 2], box[f, 3] + 1):
                for k in range(box[f, 4], box[f, 5] + 1):
                    count[(i * ncell[1] + j) * ncell[2] + k + 1] += 1
    for c in range(total):
        count[c + 1] += count[c]
    fill = count[:-1].copy()
    cell_fac = np.empty(count[total], np.int64)
    for f in range(nfac):
        for i in range(box[f, 0], box[f, 1] + 1):
            for j in range(box[f, 2], box[f, 3] + 1):
                for k in range(box[f, 4], box[f, 5] + 1):
                    c = (i * ncell[1] + j) * ncell[2] + k
                    cell_fac[fill[c]] = f
                    fill[c] += 1
    ptr = np.zeros(ns + 1, np.int64)
    stamp = np.full(nfac, -1, np.int64)
    sbox = np.zeros(6, np.int64)
    idx = np.empty(max(64, 8 * ns), np.int64)
    n = 0
    for s in range(ns):
        rs = dfrac * hs[s]
        for d in range(dim):
            sbox[2 * d] = max(0, int((x_build[s, d] - rs - lo[d]) / cell))
            sbox[2 * d + 1] = min(ncell[d] - 1, int((x_build[s, d] + rs - lo[d]) / cell))
        for i in range(sbox[0], sbox[1] + 1):
            for j in range(sbox[2], sbox[3] + 1):
                for k in range(sbox[4], sbox[5] + 1):
                    c = (i * ncell[1] + j) * ncell[2] + k
                    for q in range(count[c], count[c + 1]):
                        f = cell_fac[q]
                        if stamp[f] == s:
                            continue
                        stamp[f] = s
                        r2 = 0.0
                        for d in range(dim):
                            w = x_build[s, d] - cen[f, d]
                            r2 += w * w
                        rr = reach[f] + rs
                        if r2 > rr * rr:
                            continue
                        if c0 <= 1.0 and cone_c[s] > 0.0:        # a smooth pair: left out (see above;
                            cb = 0.0                                # first: it is the cheaper test)
                            for d in range(dim):
                                cb += nnb[s, d] * fnb[f, d]
                            if cb > 0.0:
                                sb = np.sqrt(max(0.0, 1.0 - cb * cb))
                                if cone_c[s] * cb - cone_s[s] * sb >= c0 + 1e-12:
                                    continue
                        skip = False
                        for a in range(dim):
                            if _in_ring(ring_ptr, ring_idx, s, facets[f, a]):
                                skip = True
                        if skip:
                            continue
                        if n == idx.shape[0]:
                            grown = np.empty(2 * n, np.int64)
                            grown[:n] = idx
                            idx = grown
                        idx[n] = f
                        n += 1
        ptr[s + 1] = n
    return ptr, idx[:n].copy()


@njit(cache=True)
def work_lists(ptr, idx, nf_ptr, nf_idx, n_facets):
    """(slaves with candidates, facets whose normals the forces need) of a candidate list."""
    ns = ptr.shape[0] - 1
    nsl = 0
    for s in range(ns):
        if ptr[s + 1] > ptr[s]:
            nsl += 1
    slaves = np.empty(nsl, np.int64)
    need = np.zeros(n_facets, np.bool_)
    k = 0
    for s in range(ns):
        if ptr[s + 1] > ptr[s]:
            slaves[k] = s
            k += 1
            for q in range(ptr[s], ptr[s + 1]):
                need[idx[q]] = True
            for q in range(nf_ptr[s], nf_ptr[s + 1]):
                need[nf_idx[q]] = True
    return slaves, np.flatnonzero(need)


@njit(cache=True)
def needs_build(X, u, nodes, x_build, margin):
    """True when two surface nodes may have approached each other by the margin since the last
    build: |d_i - d_j| <= |d_i - c| + |d_j - c| <= r_1 + r_2, the two largest |d - c| over the
    surface, d the displacements since the build and c their mean (a common translation changes
    no distance)."""
    dim = x_build.shape[1]
    ns = nodes.shape[0]
    c = np.zeros(3)
    for s in range(ns):
        for d in range(dim):
            c[d] += _pos(X, u, nodes[s], d) - x_build[s, d]
    for d in range(dim):
        c[d] /= ns
    lim = margin * margin
    r1 = r2 = 0.0                      # the two largest squared distances from c
    for s in range(ns):
        r = 0.0
        for d in range(dim):
            w = _pos(X, u, nodes[s], d) - x_build[s, d] - c[d]
            r += w * w
        if r > r2:
            if r > r1:
                r1, r2 = r, r1
            else:
                r2 = r
            if r1 > lim or np.sqrt(r1) + np.sqrt(r2) > margin:
                return True
    return False


# ---------------------------------------------------------------------------------- forces
@njit(cache=True)
def _facet_normal(X, u, facets, f, fn, farea):
    """The unit outward normal ``fn[f]`` and current size ``farea[f]`` (length / area) of facet f."""
    dim = facets.shape[1]
    n0, n1, n2 = _normal_vector(X, u, facets, f)
    L = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    farea[f] = L if dim == 2 else 0.5 * L
    L = L if L > 0.0 else 1.0
    fn[f, 0], fn[f, 1] = n0 / L, n1 / L
    if dim == 3:
        fn[f, 2] = n2 / L


@njit(cache=True, inline="always")
def _normal_vector(X, u, facets, f):
    """The outward normal of facet f now, unnormalised: (t_y, -t_x, 0) of a segment (its length),
    the cross product of two edges of a triangle (twice its area)."""
    a, b = facets[f, 0], facets[f, 1]
    if facets.shape[1] == 2:
        tx, ty = _pos(X, u, b, 0) - _pos(X, u, a, 0), _pos(X, u, b, 1) - _pos(X, u, a, 1)
        return ty, -tx, 0.0
    c = facets[f, 2]
    e0, e1, e2 = (_pos(X, u, b, 0) - _pos(X, u, a, 0), _pos(X, u, b, 1) - _pos(X, u, a, 1),
                  _pos(X, u, b, 2) - _pos(X, u, a, 2))
    g0, g1, g2 = (_pos(X, u, c, 0) - _pos(X, u, a, 0), _pos(X, u, c, 1) - _pos(X, u, a, 1),
                  _pos(X, u, c, 2) - _pos(X, u, a, 2))
    return e1 * g2 - e2 * g1, e2 * g0 - e0 * g2, e0 * g1 - e1 * g0


@njit(cache=True)
def _facet_reach(X, u, facets, f, fcen, frad):
    """Centroid ``fcen[f]`` and radius ``frad[f]`` (largest node distance from it, m) of facet f now."""
    dim = facets.shape[1]
    for d in range(dim):
        c = 0.0
        for a in range(dim):
            c += _pos(X, u, facets[f, a], d)
        fcen[f, d] = c / dim
    r2 = 0.0
    for a in range(dim):
        q = 0.0
        for d in range(dim):
            w = _pos(X, u, facets[f, a], d) - fcen[f, d]
            q += w * w
        r2 = max(r2, q)
    frad[f] = np.sqrt(r2)


@njit(cache=True)
def _node_normal(X, u, facets, s, nf_ptr, nf_idx, fn, farea, nn, fstamp, tick):
    """The unit node normal ``nn[s]`` of slave s: the size-weighted mean of its facets' normals
    (those not yet computed at this ``tick`` computed first)."""
    dim = fn.shape[1]
    for q in range(nf_ptr[s], nf_ptr[s + 1]):
        f = nf_idx[q]
        if fstamp[f] != tick:
            _facet_normal(X, u, facets, f, fn, farea)
            fstamp[f] = tick
    for d in range(dim):
        nn[s, d] = 0.0
    for q in range(nf_ptr[s], nf_ptr[s + 1]):
        f = nf_idx[q]
        for d in range(dim):
            nn[s, d] += farea[f] * fn[f, d]
    L = 0.0
    for d in range(dim):
        L += nn[s, d] * nn[s, d]
    L = np.sqrt(L) if L > 0.0 else 1.0
    for d in range(dim):
        nn[s, d] /= L


@njit(cache=True)
def contact_forces(X, u, f, t, sc, ptr, idx, slaves, fneed, sign=1.0, book=False):
    """Add ``sign`` x the self-contact forces of the state u (n_nodes, dim) to ``f`` (N/m in 2D,
    N in 3D; the step loop passes f_int with sign -1, i.e. adds them as external forces) and fill
    the per-slave outputs and ``scstate``. ``sc`` is the tuple of :meth:`SelfContact.arrays`,
    ``(ptr, idx)`` the candidate list of :func:`build_pairs` and ``(slaves, fneed)`` its
    :func:`work_lists` (only those slaves can touch; the others' outputs stay as the build left them).

    A candidate is tested only when the slave is within r_f (1 + 4 eps) + max(depth, offset) h_s of
    the facet's current centroid (r_f its current radius): a pair with N_a >= -eps and |g| below
    that depth is (|x_p - c_f| <= r_f sum |N_a| <= r_f (1 + 4 eps), |x_s - x_p| = |g|), so the test
    drops no pair; the normals are computed only for the slaves and facets that pass it (the same
    arithmetic as computing them all, so the forces are the same to the bit).

    ``book``: the step loop's call. The energy booked in ALLIE (``state[S_ENERGY]``) is then minus
    the work of the self-contact forces, by the trapezoidal rule over [t_{n-1}, t_n],
    -(F_{n-1} + F_n) . (x_n - x_{n-1}) / 2 per node (exact for a linear spring, so equal to the
    potential psi while every pair is held), and ``state[S_LOST]`` = booked - psi: the energy of
    the pairs lost with a compressed spring (beyond the detection depth, off a facet's edge or no
    longer facing). Without ``book`` (a static evaluation, :func:`forces_at`) the booked energy is
    restarted at psi(u)."""
    (nodes, facets, nf_ptr, nf_idx, ring_ptr, ring_idx, hs, trib, inv_m, inv_m_near, x_build,
     fn, farea, nn, p_out, facet_out, gap_out, scpar, state, _lp, _li, _ls, _lf,
     lfac, iwork, fwork, _bwork) = sc
    dim = facets.shape[1]
    ns, nfac = nodes.shape[0], facets.shape[0]
    # work arrays (see SelfContact.__init__): stamps of the lazily computed facet reaches and normals
    # and node normals (iwork[0]: the calls so far), facet centroids and radii, position increments
    fstamp, rstamp, nstamp = iwork[1:1 + nfac], iwork[1 + nfac:1 + 2 * nfac], iwork[1 + 2 * nfac:]
    fcen = fwork[:nfac * dim].reshape((nfac, dim))
    frad = fwork[nfac * dim:nfac * (dim + 1)]
    dx = fwork[nfac * (dim + 1):].reshape((ns, dim))
    iwork[0] += 1
    tick = iwork[0]
    k_area, omega2 = scpar[C_K_AREA], scpar[C_OMEGA2]
    off_frac, eps, facing = scpar[C_OFFSET], scpar[C_EPS], scpar[C_FACING]
    dfrac = max(scpar[C_DEPTH], scpar[C_DEPTH_HELD], off_frac)
    grow = 1.0 + 4.0 * eps
    # the work booking: x_prev, f_prev after the scalars of the state
    x0 = N_SCSTATE
    f0 = N_SCSTATE + ns * dim
    held = state[S_BOOKED] > 0.5 and book
    booked = state[S_ENERGY] if held else 0.0
    for s in range(ns):
        i = nodes[s]
        for d in range(dim):
            x = _pos(X, u, i, d)
            w = x - state[x0 + s * dim + d] if held else 0.0
            dx[s, d] = w
            if held:
                booked -= 0.5 * state[f0 + s * dim + d] * w
            state[x0 + s * dim + d] = x
            state[f0 + s * dim + d] = 0.0
    energy = 0.0
    active = 0
    g_min = np.inf
    pen_rel = state[S_PEN_REL]
    s_deep = -1
    for js in range(slaves.shape[0]):
        s = slaves[js]
        i = nodes[s]
        depth_frac = scpar[C_DEPTH_HELD] if p_out[s] > 0.0 else scpar[C_DEPTH]
        best, g_best, n0b, n1b, n2b = -1, np.inf, 0.0, 0.0, 0.0
        rs = dfrac * hs[s]
        for q in range(ptr[s], ptr[s + 1]):
            fc = idx[q]
            if rstamp[fc] != tick:                   # the facet's centroid and radius now
                _facet_reach(X, u, facets, fc, fcen, frad)
                rstamp[fc] = tick
            r2 = 0.0
            for d in range(dim):
                w = _pos(X, u, i, d) - fcen[fc, d]
                r2 += w * w
            rr = frad[fc] * grow + rs
            if r2 > rr * rr * (1.0 + 1e-9):
                continue
            if nstamp[s] != tick:
                _node_normal(X, u, facets, s, nf_ptr, nf_idx, fn, farea, nn, fstamp, tick)
                nstamp[s] = tick
            if fstamp[fc] != tick:
                _facet_normal(X, u, facets, fc, fn, farea)
                fstamp[fc] = tick
            dot = 0.0
            for d in range(dim):
                dot += nn[s, d] * fn[fc, d]
            if dot >= facing:
                continue
            g, n0, n1, n2 = project(X, u, facets, fc, i, fn)
            if n0 < -eps or n1 < -eps or n2 < -eps:
                continue
            if g >= off_frac * hs[s] or g <= -depth_frac * hs[s]:
                continue
            if abs(g) < abs(g_best) or (abs(g) == abs(g_best) and fc < best):
                best, g_best, n0b, n1b, n2b = fc, g, n0, n1, n2
        facet_out[s] = best
        if best < 0:
            p_out[s] = 0.0
            gap_out[s] = np.inf
            continue
        gap_out[s] = g_best
        if k_area > 0.0:
            k = k_area * trib[s]
        else:
            k = omega2 / (2.0 * (inv_m[s] + inv_m_near[s]))
        pen = off_frac * hs[s] - g_best
        p = k * pen
        p_out[s] = p
        energy += 0.5 * k * pen * pen
        active += 1
        if g_best < g_min:
            g_min = g_best
            s_deep = s
        pen_rel = max(pen_rel, -g_best / hs[s])
        for d in range(dim):
            w = sign * p * fn[best, d]
            f[i, d] += w
            f[facets[best, 0], d] -= n0b * w
            f[facets[best, 1], d] -= n1b * w
            if dim == 3:
                f[facets[best, 2], d] -= n2b * w
            # the force on the body (external): p n_f on the slave, -N_a p n_f on the facet's nodes,
            # kept for the next step and booked over this step's increment (the trapezoid's 2nd half)
            w = p * fn[best, d]
            state[f0 + s * dim + d] += w
            booked -= 0.5 * w * dx[s, d]
            for a in range(dim):
                j = lfac[best, a]
                wa = (n0b if a == 0 else (n1b if a == 1 else n2b)) * w
                state[f0 + j * dim + d] -= wa
                booked += 0.5 * wa * dx[j, d]
    if not held:
        booked = energy                                 # the booking starts at the potential
    state[S_BOOKED] = 1.0 if book else 0.0
    pen_now = max(0.0, -g_min)
    state[S_ENERGY] = booked
    state[S_POTENTIAL] = energy
    state[S_LOST] = booked - energy
    state[S_ACTIVE] = active
    state[S_PEN_NOW] = pen_now
    state[S_MAX_PEN] = max(state[S_MAX_PEN], pen_now)
    state[S_PEN_REL] = pen_rel
    if s_deep >= 0:
        for d in range(dim):
            state[S_LAST_X + d] = _pos(X, u, nodes[s_deep], d)
        if state[S_FIRST_T] < 0.0:
            state[S_FIRST_T] = t
            for d in range(dim):
                state[S_FIRST_X + d] = state[S_LAST_X + d]


@njit(cache=True)
def rebuild(X, u, sc):
    """A fresh candidate list and its work lists (the outputs of slaves without candidates reset)."""
    ptr, idx = build_pairs(X, u, sc[0], sc[1], sc[4], sc[5], sc[6], sc[17], sc[10], sc[2], sc[3], sc[26])
    slaves, fneed = work_lists(ptr, idx, sc[2], sc[3], sc[1].shape[0])
    has = np.zeros(sc[0].shape[0], np.bool_)
    for js in range(slaves.shape[0]):
        has[slaves[js]] = True
    for s in range(has.shape[0]):       # the slaves without candidates are open (p: the last step's, kept)
        if not has[s]:
            sc[14][s] = 0.0
            sc[15][s] = -1
            sc[16][s] = np.inf
    sc[18][S_BUILDS] += 1
    return ptr, idx, slaves, fneed


@njit(cache=True)
def apply(X, u, f_int, t, sc, lists, fresh):
    """The self-contact call of one step of the 2D and 3D loops: rebuild the candidate list when
    ``fresh``, when the surface moved more than margin / 2 since the last build or when a facet
    turned by theta_t since (:func:`turned`), then subtract
    the self-contact forces from ``f_int`` (so that the predictor's f_ext - f_int holds them).
    ``lists`` = (ptr, idx, slaves, fneed) of the last build; returns the current ones."""
    nodes, scpar = sc[0], sc[17]
    if nodes.shape[0] == 0:
        return lists
    if fresh or needs_build(X, u, nodes, sc[10], scpar[C_MARGIN]) or \
            turned(X, u, sc[1], sc[26], scpar[C_FACING], scpar[C_SMOOTH]):
        lists = rebuild(X, u, sc)
    contact_forces(X, u, f_int, t, sc, lists[0], lists[1], lists[2], lists[3], -1.0, True)
    return lists


@njit(cache=True)
def forces_at(X, u, sc, f):
    """Add the self-contact forces of the state u to ``f`` (a fresh candidate list; for checks). A
    static evaluation: ``state[S_ENERGY]`` = the potential at u, and a step loop that goes on from
    this state books the work from there."""
    lists = rebuild(X, u, sc)
    contact_forces(X, u, f, 0.0, sc, lists[0], lists[1], lists[2], lists[3], 1.0, False)


@njit(cache=True)
def load_lists(sc):
    """The candidate and work lists stored by the last ``advance`` call, and whether the first step
    must rebuild them (none stored, or the state was loaded from a checkpoint)."""
    state = sc[18]
    if state[S_VALID] < 0.5:
        z = np.zeros(0, np.int64)
        return (np.zeros(1, np.int64), z, z, z), True
    ns = sc[0].shape[0]
    return (sc[19][:ns + 1], sc[20][:int(state[S_NIDX])], sc[21][:int(state[S_NSL])],
            sc[22][:int(state[S_NFN])]), False


@njit(cache=True)
def store_lists(sc, lists):
    """Keep the current lists for the next ``advance`` call (in the buffers of ``sc``); when the
    candidates do not fit, mark them not stored and ask for a larger buffer (``S_NEED``)."""
    state = sc[18]
    ptr, idx, slaves, fneed = lists
    ns = sc[0].shape[0]
    if ns == 0 or ptr.shape[0] != ns + 1:
        state[S_VALID] = 0.0
        return
    if ptr.ctypes.data == sc[19].ctypes.data and idx.shape[0] <= sc[20].shape[0] and \
            (idx.shape[0] == 0 or idx.ctypes.data == sc[20].ctypes.data):
        return                                  # the stored lists themselves (no rebuild in this call)
    if idx.shape[0] > sc[20].shape[0]:
        state[S_VALID] = 0.0
        state[S_NEED] = idx.shape[0]
        return
    sc[19][:ns + 1] = ptr
    sc[20][:idx.shape[0]] = idx
    sc[21][:slaves.shape[0]] = slaves
    sc[22][:fneed.shape[0]] = fneed
    state[S_NIDX], state[S_NSL], state[S_NFN] = idx.shape[0], slaves.shape[0], fneed.shape[0]
    state[S_VALID] = 1.0


# ---------------------------------------------------------------------------------- setup (Python)
_Q4_EDGES = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])


def boundary_facets(elements: np.ndarray) -> np.ndarray:
    """Boundary facets of a Q4 (segments (n, 2)) or H8 mesh (triangles (n, 3), each boundary
    quad split along its 0-2 diagonal), oriented with the outward normal (Q4 counter-clockwise;
    the H8 faces of :data:`detachwave.model3d.FACES`)."""
    if elements.shape[1] == 4:
        faces = elements[:, _Q4_EDGES].reshape(-1, 2)
    else:
        from detachwave.model3d import FACES
        faces = elements[:, FACES].reshape(-1, 4)
    key = np.sort(faces, axis=1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    faces = faces[cnt[inv.reshape(-1)] == 1]
    if faces.shape[1] == 2:
        return np.ascontiguousarray(faces, np.int64)
    return np.ascontiguousarray(np.concatenate([faces[:, [0, 1, 2]], faces[:, [0, 2, 3]]]), np.int64)


def _csr(rows: np.ndarray, cols: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    order = np.lexsort((cols, rows))
    rows, cols = rows[order], cols[order]
    keep = np.ones(rows.size, bool)
    keep[1:] = (rows[1:] != rows[:-1]) | (cols[1:] != cols[:-1])
    rows, cols = rows[keep], cols[keep]
    ptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n))]).astype(np.int64)
    return ptr, cols.astype(np.int64)


class SelfContact:
    """The self-contact data of one mesh: surface facets and slaves, 1-rings, stiffness data, work
    buffers and outputs (``p`` (n_s,) normal force per slave (N/m in 2D, N in 3D), ``facet``
    (n_s,) active facet or -1, ``gap`` (n_s,) m) and ``state`` (indices ``S_*``).

    ``exclude`` : node ids (the anchored top): facets whose nodes are all in it are left out.
    ``mass`` : lumped nodal masses; ``dt_el`` : the elastic stable step (s) of the automatic
    stiffness; ``stiffness`` : Pa/m (> 0 overrides the automatic rule)."""

    def __init__(self, nodes_xyz: np.ndarray, elements: np.ndarray, mass: np.ndarray, dt_el: float,
                 exclude=(), stiffness: float = 0.0, ratio: float = AUTO_RATIO, offset: float = OFFSET,
                 depth: float = DEPTH, eps: float = EPS, enabled: bool = True):
        dim = nodes_xyz.shape[1]
        facets = boundary_facets(elements) if enabled else np.zeros((0, dim), np.int64)
        if len(exclude):
            ex = np.zeros(nodes_xyz.shape[0], bool)
            ex[np.asarray(exclude, np.int64)] = True
            facets = facets[~ex[facets].all(axis=1)]
        self.facets = np.ascontiguousarray(facets, np.int64)
        self.nodes = np.unique(self.facets)
        ns, nf = self.nodes.size, self.facets.shape[0]
        local = np.full(nodes_xyz.shape[0], -1, np.int64)
        local[self.nodes] = np.arange(ns)
        lf = local[self.facets]                                       # (n_f, dim) slave indices
        rows = np.repeat(np.arange(nf), dim)
        self.nf_ptr, self.nf_idx = _csr(lf.ravel(), rows, ns)
        # 1-ring: the nodes sharing a facet with the slave (itself included)
        r = np.repeat(lf, dim, axis=1).ravel()
        c = np.tile(self.facets, (1, dim)).ravel()
        self.ring_ptr, self.ring_idx = _csr(r, c, ns)
        x = nodes_xyz[self.facets]
        if dim == 2:
            size = np.linalg.norm(x[:, 1] - x[:, 0], axis=1)
            area = size
        else:
            area = 0.5 * np.linalg.norm(np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]), axis=1)
            size = np.sqrt(2.0 * area)                                # the legs of a right triangle
        hf = size.astype(np.float64)
        self.trib = np.bincount(lf.ravel(), weights=np.repeat(area / dim, dim), minlength=ns) if nf else np.zeros(0)
        # per slave (so that the potential does not jump when a node passes from facet to facet): its
        # size h_s (mean size of its facets; offset and depth are fractions of it) and the largest
        # 1/m over the nodes of its facets (the partner's masses in the automatic stiffness)
        n_of = np.diff(self.nf_ptr)
        self.hs = np.add.reduceat(hf[self.nf_idx], self.nf_ptr[:-1]) / n_of if nf else np.zeros(0)
        self.inv_m = 1.0 / mass[self.nodes]
        inv_m_fac = (1.0 / mass[self.facets]).max(axis=1) if nf else np.zeros(0)
        self.inv_m_near = np.maximum.reduceat(inv_m_fac[self.nf_idx], self.nf_ptr[:-1]) if nf else np.zeros(0)
        self.x_build = np.zeros((ns, dim))
        self.fn, self.farea, self.nn = np.zeros((nf, dim)), np.zeros(nf), np.zeros((ns, dim))
        self.p, self.facet, self.gap = np.zeros(ns), np.full(ns, -1, np.int64), np.full(ns, np.inf)
        self.hf = hf
        self.par = np.zeros(N_SCPAR)
        self.ratio = ratio
        self.par[C_K_AREA] = stiffness
        self.par[C_OMEGA2] = ratio * (2.0 / dt_el) ** 2
        self.par[C_OFFSET], self.par[C_DEPTH], self.par[C_EPS] = offset, depth, eps
        self.par[C_FACING] = FACING
        self.par[C_DEPTH_HELD] = DEPTH_HELD
        self.par[C_SMOOTH] = SMOOTH
        h = float(np.median(hf)) if nf else 1.0
        self.par[C_MARGIN] = MARGIN * h
        self.par[C_CELL] = 2.0 * h
        self.state = np.zeros(N_SCSTATE + 2 * ns * dim)     # the scalars, then x_prev and f_prev (n_s, dim)
        self.state[S_FIRST_T] = -1.0
        # the candidate list kept between advance calls (grown when it does not fit)
        self.list_ptr, self.list_idx = np.zeros(ns + 1, np.int64), np.zeros(max(16, 8 * ns), np.int64)
        self.list_slaves, self.list_facets = np.zeros(ns, np.int64), np.zeros(nf, np.int64)
        # work arrays of contact_forces: the facets' slave indices; iwork = [calls so far, stamps of the
        # lazily computed facet normals (n_f), facet reaches (n_f), node normals (n_s)]; fwork =
        # [facet centroids (n_f x dim), facet radii (n_f), position increments (n_s x dim)]
        self.lfac = np.ascontiguousarray(lf, np.int64) if nf else np.zeros((0, dim), np.int64)
        self.iwork = np.zeros(1 + 2 * nf + ns, np.int64)
        self.fwork = np.zeros(nf * (dim + 1) + ns * dim)
        # the last build's facet normals (n_f x dim), node normals (n_s x dim) and slave cones
        # (cosines, sines: n_s each), for the smooth-pair exclusion (build_pairs, turned)
        self.bwork = np.zeros((nf + ns) * dim + 2 * ns)

    def after_advance(self) -> None:
        """Grow the stored candidate list's buffer when the last one did not fit (it is rebuilt at
        the next call's first step meanwhile)."""
        need = int(self.state[S_NEED])
        if need > self.list_idx.size:
            self.list_idx = np.zeros(2 * need, np.int64)
        self.state[S_NEED] = 0.0

    def energies(self) -> dict[str, float]:
        """The self-contact energies at u_n of the last step (J/m in 2D, J in 3D): ``booked`` (in
        ALLIE: minus the work of the self-contact forces), ``potential`` (the penalty potential of
        the pairs held) and ``lost`` = booked - potential (pairs lost while compressed add to it,
        pairs found already penetrating subtract from it)."""
        return {"booked": float(self.state[S_ENERGY]), "potential": float(self.state[S_POTENTIAL]),
                "lost": float(self.state[S_LOST])}

    def invalidate(self) -> None:
        """The stored candidate list no longer matches the state (a checkpoint was loaded)."""
        self.state[S_VALID] = 0.0

    @property
    def enabled(self) -> bool:
        return self.nodes.size > 0

    def arrays(self) -> tuple:
        """The tuple the compiled loops take (empty arrays when off)."""
        return (self.nodes, self.facets, self.nf_ptr, self.nf_idx, self.ring_ptr, self.ring_idx, self.hs,
                self.trib, self.inv_m, self.inv_m_near, self.x_build, self.fn, self.farea, self.nn,
                self.p, self.facet, self.gap, self.par, self.state,
                self.list_ptr, self.list_idx, self.list_slaves, self.list_facets,
                self.lfac, self.iwork, self.fwork, self.bwork)

    def omega2(self) -> float:
        """Upper bound (1/s^2) on what the self-contact springs add to the highest eigenvalue (see
        the module docstring): r (2/dt_el)^2 (automatic) or, for a given stiffness, the two-pass
        Gershgorin row sum 2 k_area trib_s (1/m_s + max 1/m over the node's facets)."""
        if not self.enabled:
            return 0.0
        if self.par[C_K_AREA] <= 0:
            return float(self.par[C_OMEGA2])
        return float(2.0 * self.par[C_K_AREA] * np.max(self.trib * (self.inv_m + self.inv_m_near)))

    @staticmethod
    def off(dim: int) -> "SelfContact":
        return SelfContact(np.zeros((0, dim)), np.zeros((0, 4 if dim == 2 else 8), np.int64), np.zeros(0), 1.0,
                           enabled=False)

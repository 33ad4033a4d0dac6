"""A user's mesh as a body: ``geometry.kind = "mesh"`` (gmsh, Abaqus, VTK... through meshio).

:func:`read_mesh` reads ``geometry.mesh_file`` with meshio (gmsh ``.msh`` v2/v4, Abaqus ``.inp``,
VTK ``.vtu``/``.vtk`` and whatever else meshio reads) and :func:`from_meshio` takes a
``meshio.Mesh`` already in memory; both return an :class:`ImportedMesh`, the arrays of the body
(:class:`detachwave.mesh.body.Body` is built from :meth:`ImportedMesh.body_fields`).

What is accepted
    2D: 4-node quadrilaterals (meshio ``quad``; points may be 3D with a constant z, which is
    dropped); 3D: 8-node hexahedra (``hexahedron``). Triangles, tetrahedra, wedges, pyramids and
    second-order elements are refused with a message that says how to recombine in gmsh. Lines,
    vertices (and in 3D quads on the hexes' faces) are kept only for the named sets.
Named sets
    From the file's physical groups (gmsh ``field_data`` + ``gmsh:physical``; meshio's
    ``cell_sets``) and node sets (Abaqus ``*NSET``, meshio ``point_sets``); each set is the set of
    nodes of its cells. Roles (``geometry.mesh_sets`` maps a role to the file's name; by default
    each role is looked up under its own name): ``contact`` (required: the surface that may touch
    the substrate, on the mesh's boundary), ``anchor`` (required: the nodes driven by the
    indentation and held during sliding), ``tracked`` (one contact node; default: among the
    lowest contact nodes, the one nearest their mean x (x, y in 3D)), ``line`` (3D: the kymograph
    line, default the contact nodes on y = 0) and ``scratch`` (3D: the scratch line, default the
    contact nodes on x = 0).
Placement
    Lengths are scaled by ``geometry.mesh_units`` (m, mm, um) to m. The substrate is the plane
    y = 0 (2D) / z = 0 (3D) under the body and slides along +x: the body is moved along y (z) so
    that its lowest contact node touches it; x (and y in 3D) are kept as in the file. No node may
    then lie below the substrate unless it is a contact node. In 2D the contact set must be one
    chain of boundary edges along which x increases (the kymograph and the nodes' tributary
    lengths follow it).
Checks
    Nodes in no element (orphans) are dropped (counted in the report); elements numbered clockwise
    (2D) or left-handed (3D) are renumbered (counted); an element whose corners do not all have a
    positive Jacobian after that (non-convex, bow-tie, collapsed or partly inverted) is refused,
    naming the element numbers (counted from 1 among the file's quads or hexes) and their centres.
    The quality (minimum scaled Jacobian, maximum aspect ratio: :mod:`detachwave.mesh.quality`) is
    in :attr:`ImportedMesh.report`.

Every problem of the file is a :class:`~detachwave.errors.UserInputError` of one paragraph
(``detachwave run`` exits with code 2). meshio is needed, gmsh is not.
"""
from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from detachwave.errors import UserInputError
from detachwave.mesh.mesh import Mesh
from detachwave.mesh.quality import mesh_quality, quad_scaled_jacobians
from detachwave.mesh.quality3d import corner_jacobians

UNITS = {"m": 1.0, "mm": 1.0e-3, "um": 1.0e-6}     # geometry.mesh_units -> m per file unit
ROLES = ("contact", "anchor", "tracked", "line", "scratch")
REQUIRED = ("contact", "anchor")

# topological dimension of meshio's cell types (those not listed are refused)
_TDIM = {"vertex": 0, "line": 1, "line3": 1, "triangle": 2, "triangle6": 2, "triangle7": 2, "quad": 2,
         "quad8": 2, "quad9": 2, "polygon": 2, "tetra": 3, "tetra10": 3, "hexahedron": 3, "hexahedron20": 3,
         "hexahedron24": 3, "hexahedron27": 3, "wedge": 3, "wedge15": 3, "wedge18": 3, "pyramid": 3,
         "pyramid13": 3, "pyramid14": 3, "polyhedron": 3}
_SOLID = {2: "quad", 3: "hexahedron"}
# the six faces of an H8 element (node order as kernels/h8.py), each a cycle of 4 corners
HEX_FACES = np.array([[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]])
_FLIP = {2: np.array([0, 3, 2, 1]), 3: np.array([0, 3, 2, 1, 4, 7, 6, 5])}

RECOMBINE_2D = ("In gmsh make quadrilaterals with gmsh.option.setNumber('Mesh.RecombineAll', 1) and "
                "gmsh.option.setNumber('Mesh.Algorithm', 8) (frontal-Delaunay for quads; 6, frontal-Delaunay, "
                "often recombines into better quads), and, where triangles "
                "remain, gmsh.option.setNumber('Mesh.SubdivisionAlgorithm', 1) (all quads; it halves the element "
                "size), with gmsh.option.setNumber('Mesh.ElementOrder', 1) (linear elements)")
RECOMBINE_3D = ("In gmsh make hexahedra from a recombined quad mesh: transfinite volumes "
                "(gmsh.model.mesh.setTransfiniteCurve/Surface/Volume with setRecombine on the surfaces), or an "
                "extrusion with recombine=True (gmsh.model.occ.extrude(..., numElements=[n], recombine=True)) of a "
                "quad mesh, or gmsh.option.setNumber('Mesh.SubdivisionAlgorithm', 2) (all hexes from tetrahedra, "
                "poor quality), with Mesh.ElementOrder = 1")


@dataclass(frozen=True)
class ImportReport:
    """What the import found and did (lengths in m)."""

    source: str
    dim: int
    n_nodes: int
    n_elements: int
    units: str
    reoriented: int                 # elements renumbered (clockwise quads, left-handed hexes)
    orphans_dropped: int            # nodes in no element, dropped
    shift: float                    # m, added to y (2D) / z (3D) so the lowest contact node is on the substrate
    contact_element_size: float     # m, shortest edge of the contact surface (what geometry.element_size_contact should be)
    contact_element_size_median: float   # m, median edge length of the contact surface
    min_scaled_jacobian: float      # 1 (mesh/quality.py)
    max_aspect_ratio: float         # 1
    sets: dict = field(default_factory=dict)     # role -> (the file's name, number of nodes)

    def summary(self) -> str:
        """One paragraph for logs and the CLI."""
        sets = ", ".join(f"{role} = '{name}' ({n} nodes)" for role, (name, n) in self.sets.items())
        return (f"{self.source}: {self.n_elements} {'Q4' if self.dim == 2 else 'H8'} elements, {self.n_nodes} nodes "
                f"({self.units}); {self.reoriented} elements renumbered, {self.orphans_dropped} orphan nodes dropped; "
                f"moved by {self.shift:.6g} m along {'y' if self.dim == 2 else 'z'} onto the substrate; contact "
                f"element size {self.contact_element_size:.4g} m (median {self.contact_element_size_median:.4g} m); min scaled Jacobian {self.min_scaled_jacobian:.3f}, "
                f"max aspect ratio {self.max_aspect_ratio:.2f}; sets: {sets}")


@dataclass(frozen=True)
class ImportedMesh:
    """The arrays of an imported body (node ids into ``mesh.nodes``, int64; positions in m).

    ``mesh`` carries the same sets under the generators' names (``bottom`` = ``contact``,
    ``top`` = ``anchor``, in 3D ``centre_line`` and ``scratch_line``), so anything that reads a
    generated mesh reads it too.
    """

    mesh: Mesh
    contact: np.ndarray             # sorted by x (3D: by x, then y)
    contact_faces: np.ndarray       # (n_f, 2) segments / (n_f, 4) quads, indices into contact
    anchor: np.ndarray              # sorted by x (then y, z)
    tracked: int
    line: np.ndarray                # kymograph line, sorted by x (2D: the contact chain)
    scratch_line: np.ndarray        # 3D scratch line sorted by y (empty in 2D)
    report: ImportReport

    @property
    def dim(self) -> int:
        return self.mesh.dim

    def body_fields(self) -> dict:
        """Keyword arguments of :class:`detachwave.mesh.body.Body` (all but ``kind``)."""
        return dict(mesh=self.mesh, contact=self.contact, contact_faces=self.contact_faces, anchor=self.anchor,
                    tracked=self.tracked, line=self.line, scratch_line=self.scratch_line,
                    self_contact_exclude=self.anchor)


# ---------------------------------------------------------------------------------------------- reading
def _fail(source: str, text: str):
    raise UserInputError(f"{source}: {text}")


def read_file(path: str | Path):
    """The meshio.Mesh of a file; a missing, unreadable, unknown or damaged file is a UserInputError."""
    import meshio

    p = Path(path)
    source = f"geometry.mesh_file = '{p}'"
    if not str(path):
        _fail("geometry.mesh_file", "is empty; geometry.kind = 'mesh' needs the path of a mesh file "
              "(gmsh .msh, Abaqus .inp, VTK .vtu/.vtk or any format meshio reads)")
    if not p.exists():
        _fail(source, "does not exist; give the path of a mesh file (gmsh .msh, Abaqus .inp, VTK .vtu/.vtk or "
              "any format meshio reads); a relative path in a config file is taken from the config file's folder")
    if not p.is_file():
        _fail(source, "is not a file; give the path of a mesh file (gmsh .msh, Abaqus .inp, VTK .vtu/.vtk)")
    try:
        return meshio.read(p)
    except meshio.ReadError as err:
        _fail(source, f"cannot be read as a mesh ({err}); meshio reads gmsh .msh (v2, v4), Abaqus .inp, VTK "
              ".vtu/.vtk and the formats listed by `meshio --help`, chosen by the file's extension")
    except (ValueError, IndexError, KeyError, EOFError, UnicodeDecodeError, OSError, TypeError,
            AssertionError, AttributeError, StopIteration) as err:
        _fail(source, f"is damaged or truncated: meshio stopped with {type(err).__name__}: {err}. Write the file "
              "again (in gmsh: gmsh.write('part.msh') after gmsh.model.mesh.generate)")
    except Exception as err:                      # noqa: BLE001 - meshio's readers raise many kinds
        if type(err).__name__ in ("error", "ParseError", "XMLSyntaxError", "BadZipFile"):
            _fail(source, f"is damaged or truncated: meshio stopped with {type(err).__name__}: {err}")
        raise


@functools.lru_cache(maxsize=16)
def _dimension_cached(path: str, mtime_ns: int, size: int) -> int:
    m = read_file(path)
    dims = [_TDIM.get(c.type, -1) for c in m.cells if c.data.size]
    return 3 if 3 in dims else 2


def file_dimension(path: str | Path) -> int:
    """2 or 3: the highest dimension of the file's elements (the file is read once per version)."""
    p = Path(path)
    if not p.is_file():
        read_file(p)                                  # raises the missing-file message
    st = p.stat()
    return _dimension_cached(str(p), st.st_mtime_ns, st.st_size)


def read_mesh(path: str | Path, units: str = "m", sets: Mapping[str, str] | None = None) -> ImportedMesh:
    """Read and check ``path`` (see the module docstring); ``sets`` maps roles to the file's set names."""
    return from_meshio(read_file(path), units=units, sets=sets, source=f"geometry.mesh_file = '{path}'")


def from_geometry(geometry, mesh=None) -> ImportedMesh:
    """The imported body of a ``[geometry]`` section with ``kind = "mesh"`` (``mesh``: a
    meshio.Mesh to use instead of reading ``geometry.mesh_file``)."""
    sets = dict(geometry.mesh_sets)
    if mesh is not None:
        imported = from_meshio(mesh, units=geometry.mesh_units, sets=sets)
    else:
        imported = read_mesh(geometry.mesh_file, units=geometry.mesh_units, sets=sets)
    r = imported.report
    h = geometry.element_size_contact
    if not 0.5 * r.contact_element_size <= h <= 2.0 * r.contact_element_size_median:
        warnings.warn(f"geometry.element_size_contact = {h:.4g} m but the contact edges of {r.source} are "
                      f"{r.contact_element_size:.4g} m (shortest) to {r.contact_element_size_median:.4g} m (median); "
                      "settings relative to the mesh size (output.contact_tolerance, older configs) use "
                      "geometry.element_size_contact (the penalty stiffness and the cost estimate measure the "
                      "mesh): set it to the mesh's shortest contact edge", stacklevel=2)
    return imported


# ---------------------------------------------------------------------------------------------- checks
def _element_list(ids: np.ndarray, centres: np.ndarray, unit: str, scale: float) -> str:
    shown = ", ".join(f"{i + 1} at ({', '.join(f'{c / scale:.6g}' for c in centres[i])}) {unit}" for i in ids[:8])
    return shown + (f" and {ids.size - 8} more" if ids.size > 8 else "")


def _orient(nodes: np.ndarray, elements: np.ndarray, dim: int, source: str, units: str, scale: float):
    """(elements with positive Jacobians at every corner, number renumbered); refuses the rest."""
    if dim == 2:
        corner = quad_scaled_jacobians(nodes, elements)
    else:
        corner = corner_jacobians(nodes, elements)[0]
    flip = np.all(corner < 0, axis=1)
    elements = elements.copy()
    elements[flip] = elements[flip][:, _FLIP[dim]]
    if flip.any():
        corner = quad_scaled_jacobians(nodes, elements) if dim == 2 else corner_jacobians(nodes, elements)[0]
    scale_j = (np.linalg.norm(np.ptp(nodes, axis=0)) ** (2 if dim == 2 else 3))
    tiny = 1e-12 if dim == 2 else 1e-12 * scale_j
    bad = np.flatnonzero(np.any(corner <= tiny, axis=1))
    if bad.size:
        kind = "quadrilaterals" if dim == 2 else "hexahedra"
        centres = nodes[elements].mean(axis=1)
        _fail(source, f"{bad.size} of its {elements.shape[0]} {kind} are inverted, non-convex or collapsed (a "
              "corner with a Jacobian <= 0, after renumbering the elements numbered "
              f"{'clockwise' if dim == 2 else 'left-handed'}): element {_element_list(bad, centres, units, scale)} "
              f"(counted from 1 among the file's {kind}). Remesh that region (in gmsh: smaller elements there, "
              "Mesh.Smoothing = 10, Mesh.Algorithm = 6 or 8 with Mesh.RecombinationAlgorithm = 1)")
    return elements, int(flip.sum())


def boundary_facets(elements: np.ndarray) -> np.ndarray:
    """Edges (2D, (n, 2)) or faces (3D, (n, 4)) of exactly one element, as node ids in the element's order."""
    if elements.shape[1] == 4:
        facets = elements[:, [[0, 1], [1, 2], [2, 3], [3, 0]]].reshape(-1, 2)
    else:
        facets = elements[:, HEX_FACES].reshape(-1, 4)
    key = np.sort(facets, axis=1)
    _, first, count = np.unique(key, axis=0, return_index=True, return_counts=True)
    return facets[np.sort(first[count == 1])]


def named_node_sets(m) -> dict[str, np.ndarray]:
    """{name: sorted unique node ids (the meshio.Mesh's numbering)} of every physical group, cell
    set, node set and integer point/cell-data mask of ``m``: what the roles are looked up in.

    To write a gmsh file as Abaqus .inp with its groups kept as ``*NSET`` (meshio writes a group of
    several curves as repeated ``*ELSET`` of one name, of which its reader keeps the last)::

        m = meshio.read("part.msh")
        m.point_sets, m.cell_sets = named_node_sets(m), {}
        meshio.write("part.inp", m)
    """
    return _named_sets(m)


def _named_sets(m) -> dict[str, np.ndarray]:
    """{name: sorted unique node ids (file numbering)} of every physical group / cell set / node set."""
    parts: dict[str, list] = {}
    phys = m.cell_data.get("gmsh:physical")
    if phys is not None:
        for name, value in (m.field_data or {}).items():
            value = np.asarray(value).ravel()
            if value.size < 2:
                continue
            tag, dim = int(value[0]), int(value[1])
            for block, tags in zip(m.cells, phys):
                if _TDIM.get(block.type) == dim:
                    sel = np.asarray(block.data)[np.asarray(tags) == tag]
                    parts.setdefault(name, []).append(sel.ravel())
    for name, per_block in (m.cell_sets or {}).items():
        if name.startswith("gmsh:"):
            continue
        for block, idx in zip(m.cells, per_block):
            if idx is None or len(idx) == 0:
                continue
            parts.setdefault(name, []).append(np.asarray(block.data)[np.asarray(idx, dtype=np.int64)].ravel())
    for name, ids in (m.point_sets or {}).items():
        parts.setdefault(name, []).append(np.asarray(ids, dtype=np.int64).ravel())
    # VTK/VTU files carry no named sets: an integer or boolean point-data (cell-data) array names
    # the nodes (cells) where it is non-zero
    for name, values in (m.point_data or {}).items():
        values = np.asarray(values)
        if not name.startswith("gmsh:") and values.ndim == 1 and (values.dtype.kind in "biu"):
            parts.setdefault(name, []).append(np.flatnonzero(values))
    for name, per_block in (m.cell_data or {}).items():
        if name.startswith("gmsh:") or name in ("vtkOriginalCellIds",):
            continue
        for block, values in zip(m.cells, per_block):
            values = np.asarray(values)
            if values.ndim == 1 and values.dtype.kind in "biu" and values.size == len(block.data):
                parts.setdefault(name, []).append(np.asarray(block.data)[values != 0].ravel())
    return {name: np.unique(np.concatenate(p).astype(np.int64)) for name, p in parts.items()}


def _solid_cells(m, source: str):
    """(dimension, solid elements (file node ids), the lower blocks' types) or a refusal."""
    types = {}
    for block in m.cells:
        if len(block.data):
            types[block.type] = types.get(block.type, 0) + len(block.data)
    unknown = [t for t in types if t not in _TDIM]
    if unknown:
        _fail(source, f"has elements of types {unknown} that detachwave does not know; it takes 4-node "
              f"quadrilaterals (2D) or 8-node hexahedra (3D). {RECOMBINE_2D}")
    if not types or max(_TDIM[t] for t in types) < 2:
        _fail(source, f"has no 2D or 3D elements (found: {types or 'none'}); it needs 4-node quadrilaterals (2D) "
              "or 8-node hexahedra (3D): in gmsh, gmsh.model.mesh.generate(2) or (3), and physical groups on the "
              "surface or volume too (gmsh saves only the elements of physical groups when there are any)")
    dim = max(_TDIM[t] for t in types)
    listed = ", ".join(f"{n} {t}" for t, n in types.items())
    wrong = [t for t in types if _TDIM[t] == dim and t != _SOLID[dim]]
    if wrong:
        hint = RECOMBINE_2D if dim == 2 else RECOMBINE_3D
        what = ("second-order elements" if any(t[-1].isdigit() for t in wrong) else
                "triangles" if dim == 2 else "elements other than hexahedra")
        _fail(source, f"has {what} ({listed}); detachwave takes 4-node quadrilaterals (2D) and 8-node hexahedra "
              f"(3D) only. {hint}")
    if dim == 3:
        faces2d = [t for t in types if _TDIM[t] == 2]
        if faces2d and any(t != "quad" for t in faces2d):
            _fail(source, f"mixes 2D and 3D elements ({listed}): a 3D body is hexahedra only (quads on their "
                  "faces may name sets). Remove the surface elements or remesh them as quads")
    solid = np.concatenate([np.asarray(b.data, np.int64) for b in m.cells if b.type == _SOLID[dim]])
    return dim, solid, types


def _check_faces_on_solid(m, solid: np.ndarray, source: str, listed: dict) -> None:
    """3D: quads in the file must be faces of its hexahedra (else it mixes 2D and 3D bodies)."""
    quads = [np.asarray(b.data, np.int64) for b in m.cells if b.type == "quad" and len(b.data)]
    if not quads:
        return
    faces = np.unique(np.sort(solid[:, HEX_FACES].reshape(-1, 4), axis=1), axis=0)
    q = np.unique(np.sort(np.concatenate(quads), axis=1), axis=0)
    stacked = np.concatenate([faces, q])
    _, count = np.unique(stacked, axis=0, return_counts=True)
    n_shared = int(np.sum(count == 2))
    if n_shared < q.shape[0]:
        _fail(source, f"mixes 2D and 3D elements: {q.shape[0] - n_shared} of its {q.shape[0]} quadrilaterals are "
              f"not faces of its hexahedra ({', '.join(f'{n} {t}' for t, n in listed.items())}). A body is either "
              "2D (quads only) or 3D (hexahedra; quads on their faces may name sets)")


def from_meshio(m, units: str = "m", sets: Mapping[str, str] | None = None,
                source: str = "the meshio.Mesh given") -> ImportedMesh:
    """Check a meshio.Mesh and make the body's arrays of it (see the module docstring).

    Parameters
    ----------
    m : meshio.Mesh
    units : "m", "mm" or "um"
        Unit of the file's coordinates.
    sets : mapping role -> the file's set name, optional
        Roles ``contact``, ``anchor``, ``tracked``, ``line``, ``scratch``; unmapped roles are looked
        up under their own name.
    source : str
        How messages name the mesh.
    """
    if units not in UNITS:
        raise UserInputError(f"geometry.mesh_units = {units!r} is not a known unit; allowed: "
                             f"{', '.join(UNITS)} (the unit of the mesh file's coordinates)")
    scale = UNITS[units]
    sets = dict(sets or {})
    unknown = [r for r in sets if r not in ROLES]
    if unknown:
        raise UserInputError(f"geometry.mesh_sets has unknown roles {unknown}; allowed roles: {', '.join(ROLES)} "
                             "(each mapped to a set name of the mesh file, e.g. {contact = \"bottom\", anchor = \"top\"})")
    points = np.asarray(m.points, dtype=np.float64)
    if points.ndim != 2 or points.shape[0] == 0:
        _fail(source, "has no nodes")
    dim, solid, types = _solid_cells(m, source)
    if solid.min() < 0 or solid.max() >= points.shape[0]:
        _fail(source, f"is damaged: its elements refer to node numbers up to {solid.max() + 1} but it has "
              f"{points.shape[0]} nodes")
    if not np.all(np.isfinite(points)):
        _fail(source, "has nodes with non-finite coordinates (nan or inf)")
    size = float(np.linalg.norm(np.ptp(points[np.unique(solid)], axis=0)))
    if dim == 2:
        if points.shape[1] == 3:
            z = points[np.unique(solid), 2]
            if np.ptp(z) > 1e-9 * max(size, 1e-300):
                _fail(source, f"has quadrilaterals that are not in a plane z = constant (z from {z.min():.6g} to "
                      f"{z.max():.6g}): a 2D body lies in the (x, y) plane, its y axis up; a surface in 3D is not a "
                      "body (mesh the volume with hexahedra)")
        points = points[:, :2]
    elif points.shape[1] != 3:
        _fail(source, "has hexahedra but 2D node coordinates")
    if dim == 3:
        _check_faces_on_solid(m, solid, source, types)
    named = _named_sets(m)

    # orphans: nodes in no element are dropped (and the sets' ids renumbered)
    used = np.zeros(points.shape[0], bool)
    used[solid.ravel()] = True
    new_id = np.cumsum(used) - 1
    nodes = points[used] * scale
    elements = new_id[solid]

    elements, reoriented = _orient(nodes, elements, dim, source, units, scale)

    def role_nodes(role: str, required: bool) -> tuple[str, np.ndarray | None]:
        name = sets.get(role, role)
        if name not in named:
            if not required and role not in sets:
                return name, None
            have = ", ".join(f"'{k}'" for k in sorted(named)) or "none"
            _fail(source, f"has no set named '{name}' for the {role} role (geometry.mesh_sets.{role}); its "
                  f"physical groups and node/element sets are: {have}. Name the groups 'contact' and 'anchor' (in "
                  "gmsh: gmsh.model.addPhysicalGroup(dim, tags, name='contact')) or map yours, e.g. "
                  "geometry.mesh_sets = {contact = \"bottom\", anchor = \"top\"}")
        ids = named[name]
        if np.any(ids >= used.size) or not np.all(used[ids]):
            _fail(source, f"set '{name}' ({role}) has {int(np.sum(~used[ids[ids < used.size]]) + np.sum(ids >= used.size))} "
                  "nodes that are in no element")
        return name, new_id[ids]

    report_sets = {}
    c_name, contact = role_nodes("contact", True)
    a_name, anchor = role_nodes("anchor", True)
    report_sets["contact"], report_sets["anchor"] = (c_name, contact.size), (a_name, anchor.size)
    facets = boundary_facets(elements)
    on_boundary = np.zeros(nodes.shape[0], bool)
    on_boundary[facets.ravel()] = True
    inside = contact[~on_boundary[contact]]
    if inside.size:
        _fail(source, f"set '{c_name}' (contact) has {inside.size} nodes inside the body, not on its boundary "
              f"(first at {tuple(float(f'{v / scale:.6g}') for v in nodes[inside[0]])} {units}); the contact set is "
              f"the surface that may touch the substrate: boundary {'lines' if dim == 2 else 'faces'} or their nodes")
    if contact.size < 2:
        _fail(source, f"set '{c_name}' (contact) has {contact.size} node; it needs the nodes of at least one "
              f"boundary {'edge' if dim == 2 else 'face'}")
    if np.intersect1d(contact, anchor).size == contact.size:
        _fail(source, f"sets '{c_name}' (contact) and '{a_name}' (anchor) are the same nodes; the anchor is the part "
              "driven by the indentation (e.g. the top face), away from the contact")

    # placement on the substrate: the lowest contact node on y = 0 (2D) / z = 0 (3D)
    up = dim - 1
    shift = 0.0 - float(nodes[contact, up].min())         # (0.0 - 0.0 is +0.0)
    if shift != 0.0:
        nodes = nodes.copy()
        nodes[:, up] += shift
    tol = 1e-9 * size * scale
    below = np.flatnonzero(nodes[:, up] < -tol)
    if below.size:
        _fail(source, f"has {below.size} nodes below its lowest contact node (the substrate, "
              f"{'y' if dim == 2 else 'z'} = 0 after placement), first at "
              f"{tuple(float(f'{v / scale:.6g}') for v in nodes[below[0]] - np.eye(dim)[up] * shift)} {units} in the "
              f"file; they could not touch the substrate. Put the whole lower surface in the '{c_name}' set, or turn the "
              f"part so that {'y' if dim == 2 else 'z'} points up, away from the substrate")

    order = (lambda ids: ids[np.lexsort((nodes[ids, 1], nodes[ids, 0]))]) if dim == 2 else \
        (lambda ids: ids[np.lexsort((nodes[ids, 2], nodes[ids, 1], nodes[ids, 0]))])   # noqa: E731
    contact, anchor = order(contact), order(anchor)
    k_of = np.full(nodes.shape[0], -1, np.int64)
    k_of[contact] = np.arange(contact.size)
    on_contact = np.all(k_of[facets] >= 0, axis=1)
    faces = k_of[facets[on_contact]]
    if dim == 2:
        pairs = np.sort(faces, axis=1)
        chain = np.column_stack([np.arange(contact.size - 1), np.arange(1, contact.size)])
        x = nodes[contact, 0]
        same = (pairs.shape[0] == chain.shape[0] and
                np.array_equal(np.unique(pairs, axis=0), chain) and np.all(np.diff(x) > tol))
        if not same:
            _fail(source, f"set '{c_name}' (contact) is not one chain of boundary edges along which x increases "
                  f"({contact.size} nodes, {pairs.shape[0]} boundary edges between them): the kymograph follows "
                  "the contact surface along x and the substrate slides along +x. Give one connected stretch of the "
                  "lower boundary (include the sides and the gaps between separate pads, tapered so that x "
                  "increases along it), or turn the part")
        faces = chain
        line, scratch = contact, np.zeros(0, np.int64)
    else:
        if faces.shape[0] == 0:
            _fail(source, f"set '{c_name}' (contact) contains no whole boundary face of the hexahedra; give the "
                  "surface that may touch the substrate as boundary faces (or all their nodes)")
        line, scratch = None, None

    # tracked node: given, or among the lowest contact nodes the one nearest their mean (x; x, y in 3D)
    t_name, t_ids = role_nodes("tracked", False)
    if t_ids is not None:
        if t_ids.size != 1 or k_of[t_ids[0]] < 0:
            _fail(source, f"set '{t_name}' (tracked) must be one node of the contact set (it has {t_ids.size} "
                  f"node{'s' if t_ids.size != 1 else ''}{'' if t_ids.size != 1 else ', not in the contact set'})")
        tracked = int(t_ids[0])
        report_sets["tracked"] = (t_name, 1)
    else:
        low = contact[nodes[contact, up] <= tol + 1e-6 * (nodes[contact, up].max() - nodes[contact, up].min())]
        centre = nodes[low, :up].mean(axis=0)
        tracked = int(contact[np.argmin(np.sum((nodes[contact, :up] - centre) ** 2, axis=1))])

    if dim == 3:
        for role, axis in (("line", 1), ("scratch", 0)):
            name, ids = role_nodes(role, False)
            if ids is None:
                ids = contact[np.abs(nodes[contact, axis]) <= tol]
            elif np.any(k_of[ids] < 0):
                _fail(source, f"set '{name}' ({role}) has nodes outside the contact set '{c_name}'; the "
                      f"{'kymograph' if role == 'line' else 'scratch'} line is a line of contact nodes")
            else:
                report_sets[role] = (name, ids.size)
            ids = ids[np.argsort(nodes[ids, 1 - axis], kind="stable")]
            if role == "line":
                if ids.size < 2:
                    _fail(source, f"has no line of contact nodes on y = 0 for the kymograph (found {ids.size}); put "
                          "a row of nodes on the plane y = 0 (a mesh symmetric about it), or name a line of contact "
                          "nodes along x (geometry.mesh_sets.line)")
                line = ids
            else:
                scratch = ids

    boundaries = {"bottom": contact, "contact": contact, "top": anchor, "anchor": anchor}
    if dim == 3:
        boundaries.update(centre_line=line, scratch_line=scratch)
    mesh = Mesh(nodes, elements, boundaries)
    q = mesh_quality(mesh)
    edge = contact_edges(nodes, contact, faces)
    report = ImportReport(source=source, dim=dim, n_nodes=mesh.n_nodes, n_elements=mesh.n_elements, units=units,
                          reoriented=reoriented, orphans_dropped=int(used.size - used.sum()), shift=shift,
                          contact_element_size=float(edge.min()), contact_element_size_median=float(np.median(edge)),
                          min_scaled_jacobian=q["min_scaled_jacobian"], max_aspect_ratio=q["max_aspect_ratio"],
                          sets=report_sets)
    return ImportedMesh(mesh=mesh, contact=contact, contact_faces=faces, anchor=anchor, tracked=tracked,
                        line=line, scratch_line=scratch, report=report)


def contact_edges(nodes: np.ndarray, contact: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The edge lengths (m) of the contact surface: its segments (2D, ``faces`` (n_f, 2)) or the
    edges of its quads (3D, (n_f, 4); shared edges counted twice), ``faces`` indexing ``contact``."""
    xc = nodes[contact]
    if faces.shape[1] == 2:
        return np.linalg.norm(xc[faces[:, 1]] - xc[faces[:, 0]], axis=1)
    return np.linalg.norm(xc[faces] - xc[np.roll(faces, -1, axis=1)], axis=2).ravel()


def contact_element_size(body) -> float:
    """The shortest contact edge (m) of a body (:class:`detachwave.mesh.body.Body`), measured on its
    mesh: what ``geometry.element_size_contact`` is for a built-in mesh, and what the penalty
    stiffness of an imported one uses (:func:`detachwave.run.setup.contact_spec`); the
    :class:`ImportReport`'s ``contact_element_size``."""
    return float(contact_edges(body.mesh.nodes, body.contact, body.contact_faces).min())


# ---------------------------------------------------------------------------------------------- writing
def to_meshio(mesh: Mesh, sets: Mapping[str, np.ndarray] | None = None):
    """A meshio.Mesh of a detachwave Mesh with its node sets (by default the mesh's ``bottom`` as
    ``contact`` and ``top`` as ``anchor``) as ``point_sets`` (written by meshio as Abaqus
    ``*NSET``) and as integer point-data masks (1 on the set's nodes; kept by VTK/VTU): what
    :func:`from_meshio` reads back to the same arrays."""
    import meshio

    if sets is None:
        sets = {"contact": mesh.boundary("bottom"), "anchor": mesh.boundary("top")}
    cell_type = "quad" if mesh.elements.shape[1] == 4 else "hexahedron"
    masks = {}
    for k, v in sets.items():
        masks[k] = np.zeros(mesh.n_nodes, np.int32)
        masks[k][np.asarray(v, np.int64)] = 1
    return meshio.Mesh(np.array(mesh.nodes), [(cell_type, np.array(mesh.elements))],
                       point_sets={k: np.asarray(v, np.int64) for k, v in sets.items()}, point_data=masks)


def to_meshio_groups(mesh: Mesh, sets: Mapping[str, np.ndarray] | None = None):
    """A meshio.Mesh of a detachwave Mesh with each node set as a gmsh physical group of the
    boundary edges (2D) / faces (3D) whose nodes are all in it (``field_data`` and
    ``gmsh:physical``, as gmsh writes them), the elements as the group ``body``: what a gmsh-made
    file holds. Every node of a set must lie on such a facet."""
    import meshio

    if sets is None:
        sets = {"contact": mesh.boundary("bottom"), "anchor": mesh.boundary("top")}
    dim = mesh.dim
    facets = boundary_facets(mesh.elements)
    facet_type, solid_type = ("line", "quad") if dim == 2 else ("quad", "hexahedron")
    cells, physical, field_data = [], [], {}
    for tag, (name, ids) in enumerate(sets.items(), start=1):
        inside = np.zeros(mesh.n_nodes, bool)
        inside[np.asarray(ids, np.int64)] = True
        block = facets[np.all(inside[facets], axis=1)]
        if not np.array_equal(np.unique(block), np.unique(ids)):
            raise ValueError(f"set {name!r} has nodes on no boundary facet of the set")
        cells.append((facet_type, block))
        physical.append(np.full(block.shape[0], tag, np.int32))
        field_data[name] = np.array([tag, dim - 1])
    body_tag = len(sets) + 1
    cells.append((solid_type, np.array(mesh.elements)))
    physical.append(np.full(mesh.n_elements, body_tag, np.int32))
    field_data["body"] = np.array([body_tag, dim])
    points = np.column_stack([mesh.nodes, np.zeros(mesh.n_nodes)]) if dim == 2 else np.array(mesh.nodes)
    return meshio.Mesh(points, cells, cell_data={"gmsh:physical": physical, "gmsh:geometrical": physical},
                       field_data=field_data)


def keep_in(config, mesh, out_dir, name: str = "mesh.inp"):
    """For ``simulate(config, out_dir, mesh=...)``: check the meshio.Mesh ``mesh`` now (with
    ``config.geometry``'s mesh_units and mesh_sets; UserInputError before any folder is made) and
    return ``write``, which keeps it in the run folder as ``name`` (Abaqus .inp: the file's
    coordinates to the last bit, its named sets as ``*NSET``) and returns the config with
    ``geometry.kind = "mesh"`` and ``geometry.mesh_file`` naming that copy, so that the run
    folder's config.toml runs again (and resumes) from the folder alone."""
    import meshio

    g = config.geometry
    from_meshio(mesh, units=g.mesh_units, sets=dict(g.mesh_sets))
    dim, solid, _ = _solid_cells(mesh, "the meshio.Mesh given")
    points = np.asarray(mesh.points, dtype=np.float64)
    sets = named_node_sets(mesh)
    path = (Path(out_dir) / name).resolve()

    def write():
        meshio.write(path, meshio.Mesh(points, [(_SOLID[dim], solid)], point_sets=sets), file_format="abaqus")
        geometry = g.model_copy(update={"kind": "mesh", "mesh_file": str(path)})
        return config.model_copy(update={"geometry": geometry})

    return write

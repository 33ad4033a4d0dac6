"""The geometry descriptor of a run: the mesh and the node sets the procedure needs, in 2D and 3D.

:func:`build_body` turns the ``[geometry]`` section into a :class:`Body` through one table,
``BUILDERS`` (``geometry.kind -> builder``); a new kind of body (a user's mesh, say) is one more
entry there. Everything above it (setup, frames, recorder) reads the body, never the kind.

Conventions (both dimensions): the substrate is the plane ``X[:, dim - 1] = 0`` (y = 0 in 2D,
z = 0 in 3D) under the body, sliding along +x; the anchor is indented along ``-(dim - 1)`` and
held in the other directions; lengths are in m.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from detachwave.errors import UserInputError
from detachwave.mesh import generate, generate3d
from detachwave.mesh.mesh import HEX_FACES, Mesh
from detachwave.mesh.subdivide import onto_cylinder, onto_sphere, subdivide


@dataclass(frozen=True)
class Body:
    """A meshed body and its named parts (node ids into ``mesh.nodes``, int64).

    Attributes
    ----------
    mesh : Mesh
        Q4 (2D) or H8 (3D) mesh.
    contact : (n_c,) node ids that may touch the substrate (the potential contact surface),
        sorted by reference x (3D: by x, then y).
    contact_faces : (n_f, 2) segments (2D) or (n_f, 4) quads (3D) of the contact surface, as
        indices into ``contact`` (2D: consecutive nodes).
    anchor : node ids driven by the indentation (along -y in 2D, -z in 3D) and held in the other
        directions during the whole run.
    tracked : node id of the contact node that starts nearest the contact centre (x = 0, y = 0).
    line : (n_l,) node ids of the kymograph line, sorted by x, a subset of ``contact`` (2D: the
        whole contact surface; 3D: the centre line y = 0).
    scratch_line : (n_s,) node ids of the 3D scratch line (x = 0, sorted by y); empty in 2D.
    self_contact_exclude : node ids whose facets are left out of the self-contact surface (the
        anchored face).
    kind : the ``geometry.kind`` it was built from.
    """

    mesh: Mesh
    contact: np.ndarray
    contact_faces: np.ndarray
    anchor: np.ndarray
    tracked: int
    line: np.ndarray
    scratch_line: np.ndarray
    self_contact_exclude: np.ndarray
    kind: str

    @property
    def dim(self) -> int:
        """2 or 3: the one test of the dimension above the mesh."""
        return self.mesh.dim

    @property
    def line_k(self) -> np.ndarray:
        """Positions of the kymograph line's nodes in ``contact`` (n_l,)."""
        return _positions(self.contact, self.line, self.mesh.n_nodes)

    def tributary(self) -> np.ndarray:
        """Reference tributary measure of each contact node (n_c,): in 2D half the x-extent of the
        two neighbouring segments (m, :func:`tributary_lengths`), in 3D a quarter of the area of
        each face to each of its corners (m^2)."""
        x = self.mesh.nodes[self.contact]
        if self.dim == 2:
            return tributary_lengths(x[:, 0])
        f = self.contact_faces
        area = 0.5 * np.linalg.norm(np.cross(x[f[:, 2]] - x[f[:, 0]], x[f[:, 3]] - x[f[:, 1]]), axis=1)
        trib = np.zeros(self.contact.size)
        np.add.at(trib, f, np.repeat(0.25 * area[:, None], 4, axis=1))
        return trib


def tributary_lengths(x: np.ndarray) -> np.ndarray:
    """Half the sum of the neighbouring segments' x-extents of boundary nodes at positions x (m)."""
    seg = np.abs(np.diff(x))
    trib = np.zeros(x.size)
    trib[:-1] += 0.5 * seg
    trib[1:] += 0.5 * seg
    return trib


def _positions(within: np.ndarray, ids: np.ndarray, n_nodes: int) -> np.ndarray:
    k_of = np.full(n_nodes, -1, np.int64)
    k_of[within] = np.arange(within.size)
    return k_of[ids]


def surface_quads(elements: np.ndarray, surface: np.ndarray, n_nodes: int) -> np.ndarray:
    """Quads (n_f, 4) of H8 element faces lying on the node set ``surface``, as indices into it."""
    k_of = np.full(n_nodes, -1, np.int64)
    k_of[surface] = np.arange(surface.size)
    faces = elements[:, HEX_FACES].reshape(-1, 4)                    # (ne * 6, 4) node ids
    on = np.all(k_of[faces] >= 0, axis=1)
    return k_of[faces[on]]


def body_from_mesh(mesh: Mesh, kind: str, contact: np.ndarray | None = None, anchor: np.ndarray | None = None,
                   line: np.ndarray | None = None, scratch_line: np.ndarray | None = None) -> Body:
    """The body of a mesh whose node sets are named as the generators name them: ``bottom`` (the
    contact surface), ``top`` (the anchor), in 3D ``centre_line`` and ``scratch_line``; each can
    be given instead. Refuses a 3D body without a kymograph line (UserInputError)."""
    contact = mesh.boundary("bottom") if contact is None else np.asarray(contact, np.int64)
    anchor = mesh.boundary("top") if anchor is None else np.asarray(anchor, np.int64)
    X = mesh.nodes[contact]
    if mesh.dim == 2:
        faces = np.column_stack([np.arange(contact.size - 1), np.arange(1, contact.size)])
        line = contact if line is None else line
        scratch_line = np.zeros(0, np.int64)
    else:
        faces = surface_quads(mesh.elements, contact, mesh.n_nodes)
        if line is None:
            line = mesh.boundaries.get("centre_line", np.zeros(0, np.int64))
        if scratch_line is None:
            scratch_line = mesh.boundaries.get("scratch_line", np.zeros(0, np.int64))
        if np.asarray(line).size < 2:
            raise UserInputError("the 3D mesh has no node line on y = 0 for the kymograph; use an even number of "
                                 "elements across (geometry.depth / geometry.element_size_contact even)")
    tracked = int(contact[np.argmin(np.sum(X[:, :mesh.dim - 1] ** 2, axis=1))])
    return Body(mesh=mesh, contact=contact, contact_faces=faces, anchor=anchor, tracked=tracked,
                line=np.asarray(line, np.int64), scratch_line=np.asarray(scratch_line, np.int64),
                self_contact_exclude=anchor, kind=kind)


def _sizes(g):
    return g.element_size_contact, g.element_size_far


# geometry.kind -> the mesh of an unsplit Geometry section (lengths in m; geometry.subdivide splits it)
MESHES: dict[str, Callable[..., Mesh]] = {
    "half_disk": lambda g: generate.half_disk(g.radius, *_sizes(g), g.fine_zone_width, g.grading),
    "half_disk_cap": lambda g: generate.half_disk_cap(g.radius, g.width, g.height, *_sizes(g),
                                                      g.fine_zone_width, g.grading),
    "hemisphere": lambda g: generate3d.hemisphere(g.radius, *_sizes(g), g.fine_zone_width, g.grading),
    "hemisphere_cap": lambda g: generate3d.hemisphere_cap(g.radius, g.width, g.height, *_sizes(g),
                                                          g.fine_zone_width, g.grading),
    "block": lambda g: (generate3d.block3d(g.width, g.depth, g.height, g.element_size_contact) if g.depth > 0
                        else generate.block(g.width, g.height, g.element_size_contact, origin=(-g.width / 2, 0.0))),
}

# geometry.kind -> the curved surfaces whose new nodes geometry.subdivide puts back on them
# (named node set -> projection); the flat faces and straight sides need none
SURFACES: dict[str, Callable[..., dict]] = {
    "half_disk": lambda g: {"bottom": onto_sphere((0.0, g.radius), g.radius)},
    "half_disk_cap": lambda g: {"bottom": onto_sphere((0.0, g.radius), g.radius)},
    "hemisphere": lambda g: {"bottom": onto_sphere((0.0, 0.0, g.radius), g.radius)},
    "hemisphere_cap": lambda g: {"bottom": onto_sphere((0.0, 0.0, g.radius), g.radius),
                                 "side": onto_cylinder(g.width / 2)},
    "block": lambda g: {},
}


def _mesh(g) -> Mesh:
    """The mesh of a built-in kind, split ``geometry.subdivide`` times per edge."""
    return subdivide(MESHES[g.kind](g.unsplit()), g.subdivide, SURFACES[g.kind](g))


# geometry.kind -> builder of the Body of a Geometry section
BUILDERS: dict[str, Callable[..., Body]] = {kind: (lambda g: body_from_mesh(_mesh(g), g.kind)) for kind in MESHES}



def imported_body(geometry, mesh=None) -> Body:
    """The body of a user's mesh (``geometry.kind = "mesh"``: ``geometry.mesh_file``, or the
    meshio.Mesh ``mesh``), checked and placed on the substrate by :mod:`detachwave.mesh.importer`."""
    from detachwave.mesh.importer import from_geometry
    return Body(**from_geometry(geometry, mesh).body_fields(), kind="mesh")


BUILDERS["mesh"] = imported_body


def build_body(geometry) -> Body:
    """The body a :class:`~detachwave.config.schema.Geometry` section asks for."""
    if geometry.kind not in BUILDERS:
        raise UserInputError(f"geometry.kind = {geometry.kind!r} is not a known body; allowed: {sorted(BUILDERS)}")
    return BUILDERS[geometry.kind](geometry)


def build_mesh(geometry) -> Mesh:
    """The mesh alone of a Geometry section (cost estimates, tests)."""
    if geometry.kind in MESHES:
        return _mesh(geometry)
    return build_body(geometry).mesh

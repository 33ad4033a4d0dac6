"""ParaView field output: ``fields.pvd`` (a time collection) + one ``fields_NNNNN.vtu`` per output
time, with displacement and velocity (m, m/s; 2D vectors padded to three components), the Cauchy
stress (Pa, cell data, 3x3 flattened to 9, at the element centroids) and the contact status of the
lower surface nodes (-1 not a contact candidate, 0 open, 1 stick, 2 slip). Q4 meshes are written as
``quad`` cells, H8 meshes as ``hexahedron`` cells (the H8 node order is VTK's)."""
from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import meshio
import numpy as np


def neo_hookean_cauchy(material, F: np.ndarray) -> np.ndarray:
    """Cauchy stress (Pa) of the compressible Neo-Hookean solid (Abaqus form) for deformation
    gradients F (n, 3, 3): ``sigma = tau / J``, ``tau = mu dev(J^-2/3 F F^T) + K J (J - 1) I``."""
    J = np.linalg.det(F)
    b = np.einsum("eik,ejk->eij", F, F) * J[:, None, None] ** (-2.0 / 3.0)
    dev = b - np.trace(b, axis1=1, axis2=2)[:, None, None] / 3.0 * np.eye(3)
    tau = material.shear_modulus * dev + (material.bulk_modulus * J * (J - 1.0))[:, None, None] * np.eye(3)
    return tau / J[:, None, None]


def cauchy_stress(model, u: np.ndarray) -> np.ndarray:
    """Cauchy stress (Pa) at the element centroids (n_el, 3, 3), from the one-point
    (uniform-gradient) deformation gradient ``F_ij = sum_A x_Ai B_jA`` the kernels use (exact for a
    homogeneous deformation); in 2D plane strain (F33 = 1).

    model : the Q4 or H8 model (:func:`detachwave.model.build_model`); u : (n_nodes, dim) displacements (m).
    """
    mesh, dim = model.mesh, model.dim
    x = (mesh.nodes + u)[mesh.elements]                          # (ne, n_per, dim)
    F = np.tile(np.eye(3), (mesh.n_elements, 1, 1))
    F[:, :dim, :dim] = np.einsum("eai,eja->eij", x, model.B)
    return neo_hookean_cauchy(model.material, F)


CELL_TYPES = {2: "quad", 3: "hexahedron"}        # VTK cells of the Q4 / H8 meshes (the H8 node order is VTK's)


def _pad3(a: np.ndarray) -> np.ndarray:
    return a if a.shape[1] == 3 else np.hstack([a, np.zeros((a.shape[0], 3 - a.shape[1]))])


class FieldWriter:
    """Writes the .vtu files and keeps ``fields.pvd`` up to date (valid after every write)."""

    def __init__(self, out_dir: Path, setup):
        self.out_dir = Path(out_dir)
        self.setup = setup
        self.entries: list[tuple[float, str]] = []
        self.points = _pad3(setup.mesh.nodes)
        self.cell_type = CELL_TYPES[setup.body.dim]

    def write(self) -> None:
        s, ig = self.setup, self.setup.integrator
        status = np.full(s.mesh.n_nodes, -1.0)
        status[s.bottom] = ig.status
        stress = cauchy_stress(s.model, ig.u)
        name = f"fields_{len(self.entries):05d}.vtu"
        meshio.Mesh(self.points, [(self.cell_type, s.mesh.elements)],
                    point_data={"displacement": _pad3(ig.u), "velocity": _pad3(ig.v), "contact_status": status},
                    cell_data={"cauchy_stress": [stress.reshape(-1, 9)]}).write(self.out_dir / name)
        self.entries.append((ig.time, name))
        self._write_pvd()

    def _write_pvd(self) -> None:
        rows = "\n".join(f'    <DataSet timestep="{t:.9e}" part="0" file={quoteattr(n)}/>' for t, n in self.entries)
        text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
                f"{rows}\n  </Collection>\n</VTKFile>\n")
        tmp = self.out_dir / "fields.pvd.tmp"
        tmp.write_text(text)
        tmp.replace(self.out_dir / "fields.pvd")

"""ParaView field output: ``fields.pvd`` (a time collection) + one ``fields_NNNNN.vtu`` per output
time, with displacement and velocity (2D vectors padded to three components), the Cauchy stress
(cell data, 3x3) and the contact status of the lower surface nodes (-1 not a contact candidate,
0 open, 1 stick, 2 slip)."""
from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import meshio
import numpy as np


def cauchy_stress_q4(model, u: np.ndarray) -> np.ndarray:
    """Cauchy stress (Pa) at the element centroids, (n_el, 3, 3), plane strain (F33 = 1)."""
    mesh, mat = model.mesh, model.material
    x = (mesh.nodes + u)[mesh.elements]                          # (ne, 4, 2)
    F = np.zeros((mesh.n_elements, 3, 3))
    F[:, :2, :2] = np.einsum("eai,eja->eij", x, model.B)
    F[:, 2, 2] = 1.0
    J = np.linalg.det(F)
    b = np.einsum("eik,ejk->eij", F, F) * J[:, None, None] ** (-2.0 / 3.0)
    dev = b - np.trace(b, axis1=1, axis2=2)[:, None, None] / 3.0 * np.eye(3)
    tau = mat.shear_modulus * dev + (mat.bulk_modulus * J * (J - 1.0))[:, None, None] * np.eye(3)
    return tau / J[:, None, None]


def _pad3(a: np.ndarray) -> np.ndarray:
    return a if a.shape[1] == 3 else np.hstack([a, np.zeros((a.shape[0], 3 - a.shape[1]))])


class FieldWriter:
    """Writes the .vtu files and keeps ``fields.pvd`` up to date (valid after every write)."""

    def __init__(self, out_dir: Path, setup):
        self.out_dir = Path(out_dir)
        self.setup = setup
        self.entries: list[tuple[float, str]] = []
        self.points = _pad3(setup.mesh.nodes)
        self.cell_type = "quad" if setup.mesh.elements.shape[1] == 4 else "hexahedron"

    def write(self) -> None:
        s, ig = self.setup, self.setup.integrator
        status = np.full(s.mesh.n_nodes, -1.0)
        status[s.bottom] = ig.status
        stress = s.stress_fn(ig.u) if hasattr(s, "stress_fn") else cauchy_stress_q4(s.model, ig.u)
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

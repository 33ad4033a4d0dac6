"""geometry.kind = "mesh" in 3D: hexahedral meshes read through meshio (detachwave.mesh.importer).

Truths: the built-in hemisphere's own arrays (written by meshio with its sets as gmsh physical
groups of boundary quads, read back: the same nodes, elements and body as the generator's); a
left-handed hex is the right-handed one mirrored in its numbering; and for a gmsh-made part
(the tread block extruded into hexes) the run's energy balance and the Coulomb bound
|F_t| <= mu_s F_n of a short indentation + sliding.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

meshio = pytest.importorskip("meshio")

import detachwave  # noqa: E402
from detachwave.errors import UserInputError  # noqa: E402
from detachwave.mesh import importer as I  # noqa: E402
from detachwave.mesh.generate3d import block3d, hemisphere  # noqa: E402

R = 0.020
PARTS = Path(__file__).resolve().parents[2] / "examples" / "parts"


def test_builtin_hemisphere_round_trip(tmp_path):
    """The coarse full hemisphere (2 mm at the contact) through a gmsh 2.2 file whose groups are
    boundary quads: the same arrays; the same body (contact, anchor, tracked node, kymograph and
    scratch lines; the contact faces as the same quads, their tributary areas to round-off)."""
    from detachwave.mesh.body import body_from_mesh, build_body
    hemi = hemisphere(R, 2e-3, 4e-3, 0.0108)
    path = tmp_path / "hemi.msh"
    meshio.write(path, I.to_meshio_groups(hemi), file_format="gmsh22", binary=False)
    cfg = detachwave.load_config(overrides=['geometry.kind="mesh"', f'geometry.mesh_file="{path}"',
                                            "geometry.element_size_contact=2e-3"])
    assert cfg.geometry.dimension == 3
    body, truth = build_body(cfg.geometry), body_from_mesh(hemi, "hemisphere")
    assert np.array_equal(body.mesh.nodes, hemi.nodes) and np.array_equal(body.mesh.elements, hemi.elements)
    for name in ("contact", "anchor", "line", "scratch_line"):
        assert np.array_equal(getattr(body, name), getattr(truth, name)), name
    assert body.tracked == truth.tracked and np.allclose(body.mesh.nodes[body.tracked], 0.0)
    quads = lambda b: np.unique(np.sort(b.contact[b.contact_faces], axis=1), axis=0)   # noqa: E731
    assert np.array_equal(quads(body), quads(truth))
    assert np.allclose(body.tributary(), truth.tributary(), rtol=1e-13, atol=0)


def test_left_handed_hexes_renumbered_and_line_required():
    """Mirrored numbering (the two faces' corners in reverse order) is renumbered and counted; a
    mesh without contact nodes on y = 0 (odd number of layers across) is refused."""
    b = block3d(4e-3, 2e-3, 2e-3, 1e-3)
    mirrored = b.elements.copy()
    mirrored[1::3] = mirrored[1::3][:, [0, 3, 2, 1, 4, 7, 6, 5]]
    sets = {"contact": b.boundary("bottom"), "anchor": b.boundary("top")}
    imp = I.from_meshio(meshio.Mesh(b.nodes, [("hexahedron", mirrored)], point_sets=sets))
    assert imp.report.reoriented == len(range(1, b.n_elements, 3))
    assert np.array_equal(imp.mesh.elements, b.elements)
    assert np.array_equal(imp.line, b.boundary("centre_line"))
    odd = block3d(4e-3, 3e-3, 2e-3, 1e-3)
    with pytest.raises(UserInputError, match="no line of contact nodes on y = 0"):
        I.from_meshio(meshio.Mesh(odd.nodes, [("hexahedron", odd.elements)],
                                  point_sets={"contact": odd.boundary("bottom"), "anchor": odd.boundary("top")}))


def test_refuses_a_partly_inverted_hex():
    b = block3d(2e-3, 2e-3, 2e-3, 1e-3)
    nodes = b.nodes.copy()
    e = b.elements[3]
    nodes[e[6]] = nodes[e[0]] + 0.25 * (nodes[e[6]] - nodes[e[0]])       # corner 6 pulled through the centre
    with pytest.raises(UserInputError) as err:
        I.from_meshio(meshio.Mesh(nodes, [("hexahedron", b.elements)],
                                  point_sets={"contact": b.boundary("bottom"), "anchor": b.boundary("top")}))
    assert "hexahedra are inverted" in str(err.value) and "element 4 at" in str(err.value)


def test_gmsh_tread_block_3d_slides(tmp_path):
    """The tread block extruded into hexes by gmsh (examples/parts/tread_block.py --3d --quick)
    through `detachwave run`: indentation and 0.8 ms of sliding complete, energy balanced within
    2 % of the work (measured 0.23 %), |F_t| <= mu_s F_n at every frame, the three ridge tips in
    contact on the centre line at the end of the hold. ~15 s."""
    try:
        import gmsh  # noqa: F401
    except (ImportError, OSError) as err:
        pytest.skip(f"gmsh cannot be imported here ({type(err).__name__}: {err}); pip install gmsh")
    done = subprocess.run([sys.executable, str(PARTS / "tread_block.py"), "-o", str(tmp_path), "--quick", "--3d"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    from detachwave.cli import main
    assert main(["run", str(tmp_path / "tread_block_3d.toml"), "-o", str(tmp_path / "run"), "--no-analysis"]) == 0
    import xarray as xr
    ds = xr.load_dataset(tmp_path / "run" / "result.nc")
    assert ds.attrs["termination"] == "completed" and ds.attrs["dimension"] == 3
    work = max(np.abs(ds.ALLWK.values).max(), (ds.ALLIE + ds.ALLKE).values.max())
    assert np.abs(ds.ETOTAL.values).max() <= 0.02 * work
    fn, ft = ds.normal_force.values, np.hypot(ds.tangential_force.values, ds.tangential_force_y.values)
    assert fn.max() > 0 and np.all(ft <= 1.5 * fn * (1 + 1e-6) + 1e-9 * fn.max())
    slide = ds.attrs["sliding_start_time"]
    phi = ds.contact.sel(time=slide, method="nearest").values
    x = ds.x.values
    for c in (-7e-3, 0.0, 7e-3):                                 # each ridge tip (3 mm wide) touches
        assert phi[np.abs(x - c) <= 1.0e-3].min() > 0.5
    assert phi[np.abs(x - 3.5e-3) <= 0.5e-3].max() == 0.0        # and the slab between them does not

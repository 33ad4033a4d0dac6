"""geometry.kind = "mesh": a user's mesh read through meshio (detachwave.mesh.importer).

Truths: the built-in half-disk's own arrays (its mesh written by meshio as gmsh 2.2, Abaqus .inp
and VTU and read back must give the same nodes, elements and sets bit for bit, hence the same
body); geometric identities (a clockwise quad is the counter-clockwise one reversed; a mm file
is the m file x 1000; a lifted body is put back by exactly its lift); and, for the refusals, that
each bad file gives one UserInputError paragraph naming the file and what is allowed, and exit
code 2 through the CLI. The importer needs meshio, not gmsh: every mesh here is built with numpy
and written by meshio.
"""
from __future__ import annotations

import numpy as np
import pytest

meshio = pytest.importorskip("meshio")

import detachwave  # noqa: E402
from detachwave.errors import UserInputError  # noqa: E402
from detachwave.mesh import importer as I  # noqa: E402
from detachwave.mesh.generate import block, half_disk  # noqa: E402

R = 0.020


@pytest.fixture(scope="module")
def disk():
    """A coarse built-in half-disk (0.4 mm at the contact): the truth of the round trips."""
    return half_disk(R, 4e-4, 2e-3, 0.006, 1.15)


def one_paragraph(err: pytest.ExceptionInfo) -> str:
    text = str(err.value)
    assert "\n" not in text and len(text) > 40
    return text


def mesh_config(path, *extra):
    return detachwave.load_config(overrides=['geometry.kind="mesh"', f'geometry.mesh_file="{path}"',
                                             "geometry.element_size_contact=4e-4", *extra])


# ---------------------------------------------------------------------------------------------- round trips
@pytest.mark.parametrize("fmt", ["msh", "inp", "vtu"])
def test_builtin_half_disk_round_trip(disk, fmt, tmp_path):
    """The built-in mesh written by meshio (gmsh 2.2 with physical groups of boundary lines,
    Abaqus *NSET, VTU point-data masks) and imported: the same arrays, and the same body as the
    generator's (contact surface and its segments, anchor, tracked node, kymograph line)."""
    path = tmp_path / f"disk.{fmt}"
    if fmt == "msh":
        meshio.write(path, I.to_meshio_groups(disk), file_format="gmsh22", binary=False)
    else:
        meshio.write(path, I.to_meshio(disk))
    imp = I.read_mesh(path)
    assert np.array_equal(imp.mesh.nodes, disk.nodes) and np.array_equal(imp.mesh.elements, disk.elements)
    assert np.array_equal(imp.contact, disk.boundary("bottom")) and np.array_equal(imp.anchor, disk.boundary("top"))
    assert imp.report.reoriented == 0 and imp.report.orphans_dropped == 0 and imp.report.shift == 0.0
    assert imp.report.min_scaled_jacobian == pytest.approx(np.sin(0.75 * np.pi), abs=1e-9)   # the O-grid's floor
    from detachwave.mesh.body import body_from_mesh, build_body
    truth = body_from_mesh(disk, "half_disk")
    body = build_body(mesh_config(path).geometry)
    assert body.kind == "mesh" and body.dim == 2
    for name in ("contact", "contact_faces", "anchor", "line", "scratch_line", "self_contact_exclude"):
        assert np.array_equal(getattr(body, name), getattr(truth, name)), name
    assert body.tracked == truth.tracked
    assert np.array_equal(body.tributary(), truth.tributary())


def test_units_z_plane_and_placement(disk, tmp_path):
    """A file in mm, its points 3D on z = 0 and the body lifted by 1.5 mm: scaled back to m, z
    dropped, put back on the substrate by exactly the lift (round-off of the x 1e-3 scaling)."""
    lift = 1.5
    points = np.column_stack([disk.nodes * 1e3, np.zeros(disk.n_nodes)])
    points[:, 1] += lift
    m = meshio.Mesh(points, [("quad", disk.elements)],
                    point_sets={"contact": disk.boundary("bottom"), "anchor": disk.boundary("top")})
    path = tmp_path / "disk_mm.inp"
    meshio.write(path, m)
    imp = I.read_mesh(path, units="mm")
    assert imp.report.shift == pytest.approx(-lift * 1e-3, rel=1e-12)
    assert np.allclose(imp.mesh.nodes, disk.nodes, rtol=0, atol=1e-15)
    assert np.array_equal(imp.contact, disk.boundary("bottom"))
    assert imp.mesh.nodes[imp.contact, 1].min() == 0.0


def test_clockwise_elements_renumbered_and_orphans_dropped(disk):
    """Every other quad numbered clockwise and three nodes in no element: the clockwise quads are
    renumbered (counted), the orphans dropped (counted), and the result is the original mesh."""
    elements = disk.elements.copy()
    elements[::2] = elements[::2, ::-1]                                   # clockwise: the same quad reversed
    orphans = np.array([[5.0, 5.0], [6.0, 6.0], [7.0, 7.0]])
    nodes = np.concatenate([orphans, disk.nodes])                        # orphans first: every id moves
    m = meshio.Mesh(nodes, [("quad", elements + 3)],
                    point_sets={"contact": disk.boundary("bottom") + 3, "anchor": disk.boundary("top") + 3})
    imp = I.from_meshio(m)
    assert imp.report.reoriented == (disk.n_elements + 1) // 2
    assert imp.report.orphans_dropped == 3
    assert np.array_equal(imp.mesh.nodes, disk.nodes)
    cyc = lambda e: np.sort(e, axis=1)                                   # noqa: E731
    assert np.array_equal(cyc(imp.mesh.elements), cyc(disk.elements))
    from detachwave.mesh.quality import quad_scaled_jacobians
    assert np.all(quad_scaled_jacobians(imp.mesh.nodes, imp.mesh.elements) > 0)
    assert np.array_equal(imp.contact, disk.boundary("bottom"))


def test_mapped_set_names_and_tracked_default(tmp_path):
    """Sets under other names through geometry.mesh_sets; a flat-bottomed block's tracked node is
    the lowest contact node nearest their mean x (here the block's centre, x = 0)."""
    b = block(0.010, 0.004, 5e-4, origin=(-0.005, 0.0))
    m = meshio.Mesh(b.nodes, [("quad", b.elements)],
                    point_sets={"sole": b.boundary("bottom"), "clamp": b.boundary("top")})
    imp = I.from_meshio(m, sets={"contact": "sole", "anchor": "clamp"})
    assert np.array_equal(imp.contact, b.boundary("bottom"))
    assert imp.mesh.nodes[imp.tracked].tolist() == [0.0, 0.0]
    assert imp.report.sets == {"contact": ("sole", 21), "anchor": ("clamp", 21)}
    with pytest.raises(UserInputError) as err:
        I.from_meshio(m)
    text = one_paragraph(err)
    assert "no set named 'contact'" in text and "'sole'" in text and "mesh_sets" in text


def test_config_keys():
    """kind = "mesh" needs mesh_file; units and roles are checked by the schema."""
    with pytest.raises(UserInputError, match="mesh_file"):
        detachwave.load_config(overrides=['geometry.kind="mesh"'])
    with pytest.raises(UserInputError, match="mesh_units"):
        detachwave.load_config(overrides=['geometry.kind="mesh"', 'geometry.mesh_file="x.msh"',
                                          'geometry.mesh_units="cm"'])
    with pytest.raises(UserInputError, match="unknown roles"):
        detachwave.load_config(overrides=['geometry.kind="mesh"', 'geometry.mesh_file="x.msh"',
                                          'geometry.mesh_sets={bottom="contact"}'])


def test_relative_mesh_file_is_taken_from_the_config_folder(disk, tmp_path):
    (tmp_path / "sub").mkdir()
    meshio.write(tmp_path / "sub" / "disk.inp", I.to_meshio(disk))
    (tmp_path / "sub" / "case.toml").write_text('[geometry]\nkind = "mesh"\nmesh_file = "disk.inp"\n')
    cfg = detachwave.load_config(tmp_path / "sub" / "case.toml")
    assert cfg.geometry.mesh_file == str((tmp_path / "sub" / "disk.inp").resolve())
    assert cfg.geometry.dimension == 2


# ---------------------------------------------------------------------------------------------- refusals
def _square_grid(n=4, h=1e-3):
    b = block(n * h, n * h, h, origin=(-n * h / 2, 0.0))
    return b, {"contact": b.boundary("bottom"), "anchor": b.boundary("top")}


def test_refuses_triangles_with_the_recombine_recipe():
    b, sets = _square_grid()
    tri = np.concatenate([b.elements[:, [0, 1, 2]], b.elements[:, [0, 2, 3]]])
    with pytest.raises(UserInputError) as err:
        I.from_meshio(meshio.Mesh(b.nodes, [("triangle", tri)], point_sets=sets))
    text = one_paragraph(err)
    assert "triangles" in text and "Mesh.RecombineAll" in text and "Mesh.Algorithm" in text
    assert "Mesh.SubdivisionAlgorithm" in text


def test_refuses_second_order_and_tetrahedra():
    b, sets = _square_grid()
    mid = np.zeros((b.n_elements, 4), np.int64)
    with pytest.raises(UserInputError) as err:
        I.from_meshio(meshio.Mesh(b.nodes, [("quad8", np.concatenate([b.elements, mid], axis=1))], point_sets=sets))
    assert "second-order" in one_paragraph(err) and "ElementOrder" in str(err.value)
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    with pytest.raises(UserInputError) as err:
        I.from_meshio(meshio.Mesh(pts, [("tetra", np.array([[0, 1, 2, 3]]))]))
    text = one_paragraph(err)
    assert "hexahedra" in text and "setTransfinite" in text and "recombine=True" in text


def test_refuses_inverted_elements_naming_them():
    """A bow-tie quad (two corners swapped) and a non-convex (dart) quad: refused, named by their
    number among the file's quads (from 1) and their centres in the file's unit."""
    b, sets = _square_grid()
    nodes = b.nodes.copy()
    elements = b.elements.copy()
    elements[5] = elements[5, [0, 2, 1, 3]]                                # bow tie
    centre = nodes[b.elements[10]].mean(axis=0)
    dart = elements[10].copy()
    nodes[dart[2]] = centre - 0.2e-3 * np.array([1.0, 1.0])               # corner 2 pushed inside: non-convex
    with pytest.raises(UserInputError) as err:
        I.from_meshio(meshio.Mesh(nodes * 1e3, [("quad", elements)], point_sets=sets), units="mm")
    text = one_paragraph(err)
    assert "inverted, non-convex or collapsed" in text
    assert "element 6 at" in text and "11 at" in text and " mm" in text


def test_refuses_mixed_2d_3d_and_a_curved_surface():
    from detachwave.mesh.generate3d import block3d
    h = block3d(2e-3, 2e-3, 2e-3, 1e-3)
    far_quad = np.array([[0, 1, 2, 3]]) + h.n_nodes
    pts = np.concatenate([h.nodes, [[1, 1, 1], [2, 1, 1], [2, 2, 1], [1, 2, 1.0]]])
    m = meshio.Mesh(pts, [("hexahedron", h.elements), ("quad", far_quad)],
                    point_sets={"contact": h.boundary("bottom"), "anchor": h.boundary("top")})
    with pytest.raises(UserInputError) as err:
        I.from_meshio(m)
    assert "mixes 2D and 3D" in one_paragraph(err)
    b, sets = _square_grid()
    curved = np.column_stack([b.nodes, 1e-3 * b.nodes[:, 0] ** 2 / 1e-3])
    with pytest.raises(UserInputError) as err:
        I.from_meshio(meshio.Mesh(curved, [("quad", b.elements)], point_sets=sets))
    assert "z = constant" in one_paragraph(err)


def test_refuses_bad_contact_sets():
    """Interior contact nodes; two separate pads (not one chain); nodes below the contact."""
    b, sets = _square_grid()
    interior = np.setdiff1d(np.arange(b.n_nodes), np.concatenate([b.boundary(k) for k in ("bottom", "top", "left", "right")]))
    with pytest.raises(UserInputError) as err:
        I.from_meshio(meshio.Mesh(b.nodes, [("quad", b.elements)],
                                  point_sets={"contact": np.concatenate([sets["contact"], interior[:1]]),
                                              "anchor": sets["anchor"]}))
    assert "inside the body" in one_paragraph(err)
    bottom = sets["contact"]
    with pytest.raises(UserInputError) as err:
        I.from_meshio(meshio.Mesh(b.nodes, [("quad", b.elements)],
                                  point_sets={"contact": np.delete(bottom, 2), "anchor": sets["anchor"]}))
    assert "not one chain" in one_paragraph(err)
    with pytest.raises(UserInputError) as err:
        I.from_meshio(meshio.Mesh(b.nodes, [("quad", b.elements)],
                                  point_sets={"contact": b.boundary("left")[1:], "anchor": sets["anchor"]}))
    assert "below its lowest contact node" in one_paragraph(err)


def test_refuses_unknown_units_and_roles():
    b, sets = _square_grid()
    m = meshio.Mesh(b.nodes, [("quad", b.elements)], point_sets=sets)
    with pytest.raises(UserInputError) as err:
        I.from_meshio(m, units="inch")
    assert "m, mm, um" in one_paragraph(err)
    with pytest.raises(UserInputError) as err:
        I.from_meshio(m, sets={"bottom": "contact"})
    assert "unknown roles" in one_paragraph(err)


def test_refuses_missing_truncated_and_unknown_files(disk, tmp_path):
    with pytest.raises(UserInputError) as err:
        I.read_mesh(tmp_path / "nowhere.msh")
    assert "does not exist" in one_paragraph(err)
    good = tmp_path / "disk.msh"
    meshio.write(good, I.to_meshio_groups(disk), file_format="gmsh22", binary=False)
    text = good.read_text()
    for k, cut in enumerate((0.5, 0.9)):
        bad = tmp_path / f"cut{k}.msh"
        bad.write_text(text[:int(cut * len(text))])
        with pytest.raises(UserInputError) as err:
            I.read_mesh(bad)
        assert "damaged or truncated" in one_paragraph(err) or "cannot be read" in str(err.value)
    other = tmp_path / "disk.xyz"
    other.write_text("1 2 3\n")
    with pytest.raises(UserInputError) as err:
        I.read_mesh(other)
    assert "cannot be read as a mesh" in one_paragraph(err)


@pytest.mark.parametrize("case", ["missing_group", "triangles", "inverted", "units", "truncated", "no_file", "mixed"])
def test_bad_mesh_files_exit_2_through_the_cli(case, disk, tmp_path, capsys):
    """Each bad mesh through `detachwave run`: exit code 2 and one paragraph naming the file."""
    from detachwave.cli import main
    path, units = tmp_path / "part.msh", "m"
    b, sets = _square_grid()
    if case == "missing_group":
        meshio.write(path, I.to_meshio_groups(disk, {"bottom": disk.boundary("bottom"), "top": disk.boundary("top")}),
                     file_format="gmsh22", binary=False)
    elif case == "triangles":
        tri = np.concatenate([b.elements[:, [0, 1, 2]], b.elements[:, [0, 2, 3]]])
        path = tmp_path / "part.inp"
        meshio.write(path, meshio.Mesh(b.nodes, [("triangle", tri)], point_sets=sets))
    elif case == "inverted":
        e = b.elements.copy()
        e[3] = e[3, [0, 2, 1, 3]]
        path = tmp_path / "part.inp"
        meshio.write(path, meshio.Mesh(b.nodes, [("quad", e)], point_sets=sets))
    elif case == "units":
        meshio.write(path, I.to_meshio_groups(disk), file_format="gmsh22", binary=False)
        units = "cm"
    elif case == "truncated":
        meshio.write(path, I.to_meshio_groups(disk), file_format="gmsh22", binary=False)
        path.write_text(path.read_text()[:len(path.read_text()) // 2])
    elif case == "mixed":
        from detachwave.mesh.generate3d import block3d
        h = block3d(2e-3, 2e-3, 2e-3, 1e-3)
        pts = np.concatenate([h.nodes, [[1, 1, 1], [2, 1, 1], [2, 2, 1], [1, 2, 1.0]]])
        path = tmp_path / "part.inp"
        meshio.write(path, meshio.Mesh(pts, [("hexahedron", h.elements), ("quad", np.array([[0, 1, 2, 3]]) + h.n_nodes)],
                                       point_sets={"contact": h.boundary("bottom"), "anchor": h.boundary("top")}))
    cfg = tmp_path / "case.toml"
    cfg.write_text(f'[geometry]\nkind = "mesh"\nmesh_file = "{path.name}"\nmesh_units = "{units}"\n'
                   'element_size_contact = 4e-4\n')
    code = main(["run", str(cfg), "-o", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert code == 2, err
    paragraph = " ".join(line.strip() for line in err.strip().splitlines())
    assert ("part." in paragraph or "mesh_units" in paragraph) and "Traceback" not in err
    assert not (tmp_path / "run").exists()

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

import os
import subprocess
import sys
from pathlib import Path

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


# ---------------------------------------------------------------------------------------------- Hertz
HERTZ = ["loading.indentation_depth=1e-4", "loading.indentation_time=2e-3", "loading.hold_time=1.5e-3",
         "loading.sliding_velocity=0", "contact.static_friction=0", "contact.kinetic_friction=0",
         "output.frame_interval=1e-5"]
BUILTIN = ["geometry.element_size_far=1e-3", "geometry.fine_zone_width=0.006"]


def indentation(config):
    """Frictionless indentation by 0.1 mm, damped hold (as tests/core/test_full_half_disk.py):
    (P' (N/m, the contact load averaged over the last 0.2 ms), Hertz b from P', b from the gap of
    the first open node (m), the displacements at the end)."""
    from detachwave.run.setup import build
    from hertz_fit import half_widths, settled_load
    setup = build(config)
    ig = setup.integrator
    P = settled_load(setup)
    b_hertz, b_gap, _ = half_widths(setup, P)
    return P, b_hertz, b_gap, ig.u.copy()


def gmsh_or_skip():
    try:
        import gmsh  # noqa: F401
    except (ImportError, OSError) as err:        # OSError: libgmsh's system libraries (libGLU, libXcursor...)
        pytest.skip(f"gmsh cannot be imported here ({type(err).__name__}: {err}); the example parts need it "
                    "(pip install gmsh)")


PARTS = Path(__file__).resolve().parents[2] / "examples" / "parts"


def make_part(script: str, out, *args) -> tuple[Path, Path]:
    """Run examples/parts/<script>.py as a user does; return (the .msh, the .toml)."""
    gmsh_or_skip()
    done = subprocess.run([sys.executable, str(PARTS / f"{script}.py"), "-o", str(out), *args],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    name = script + ("_3d" if "--3d" in args else "")
    return Path(out) / f"{name}.msh", Path(out) / f"{name}.toml"


def _hertz_case(h, tmp_path):
    """(built-in, the built-in written as .msh and read back, the gmsh-made mesh, the gmsh mesh as
    .inp) at contact element size h (m), the same size field (h over |x| <= 3 mm, 1 mm far)."""
    builtin = detachwave.load_config(overrides=HERTZ + BUILTIN + [f"geometry.element_size_contact={h}"])
    disk = half_disk(R, h, 1e-3, 0.006, 1.15)
    meshio.write(tmp_path / "builtin.msh", I.to_meshio_groups(disk), file_format="gmsh22", binary=False)
    written = mesh_config(tmp_path / "builtin.msh", *HERTZ, f"geometry.element_size_contact={h}")
    msh, toml = make_part("half_disk", tmp_path / "gmsh", "--h-contact", str(h * 1e3), "--h-far", "1",
                          "--fine-zone", "6")
    made = detachwave.load_config(toml, overrides=HERTZ)
    m = meshio.read(msh)
    m.point_sets, m.cell_sets = I.named_node_sets(m), {}         # the groups as *NSET (see named_node_sets)
    meshio.write(tmp_path / "gmsh.inp", m)
    as_inp = detachwave.load_config(toml, overrides=HERTZ + [f'geometry.mesh_file="{tmp_path / "gmsh.inp"}"'])
    return builtin, written, made, as_inp


def _check_hertz(h, tmp_path):
    builtin, written, made, as_inp = _hertz_case(h, tmp_path)
    P0, bh0, bg0, u0 = indentation(builtin)
    P1, bh1, bg1, u1 = indentation(written)
    assert np.array_equal(u1, u0) and P1 == P0                  # the same arrays: the same run, bit for bit
    from detachwave.mesh.body import build_body
    a, b = build_body(made.geometry), build_body(as_inp.geometry)
    assert np.array_equal(a.mesh.nodes, b.mesh.nodes) and np.array_equal(a.mesh.elements, b.mesh.elements)
    assert np.array_equal(a.contact, b.contact) and np.array_equal(a.anchor, b.anchor) and a.tracked == b.tracked
    P2, bh2, bg2, u2 = indentation(made)
    P3, bh3, bg3, u3 = indentation(as_inp)
    assert np.array_equal(u3, u2)                                # .inp of the gmsh mesh: the same run
    assert bh2 == pytest.approx(bh0, rel=0.01) and bg2 == pytest.approx(bg0, rel=0.01)
    assert bg2 == pytest.approx(bh2, rel=0.04)                   # and Hertz itself, as the built-in's tests
    return (bh0, bg0), (bh2, bg2)


def test_gmsh_half_disk_hertz_coarse(tmp_path):
    """h = 0.4 mm: the gmsh-made half-disk's Hertz half-width (from the load and from the gap)
    within 1 % of the built-in O-grid's at the same contact size (measured +0.27 % and +0.20 %:
    P' differs by +0.5 %, b ~ sqrt(P')); the built-in mesh written by meshio and the gmsh mesh
    written as Abaqus .inp give the same runs bit for bit."""
    _check_hertz(4e-4, tmp_path)


@pytest.mark.slow
def test_gmsh_half_disk_hertz(tmp_path):
    """h = 0.1 mm (11 elements across b): within 1 % (measured b from the load +0.04 %, from the
    gap +0.60 %; the gap fit of one node's ~1 um gap is what varies, see test_full_half_disk). ~40 s."""
    _check_hertz(1e-4, tmp_path)


# ---------------------------------------------------------------------------------------------- example parts
def _run_and_analyze(toml, out):
    """`detachwave run` (with its analysis) and `detachwave analyze`, in process; the result."""
    from detachwave.cli import main
    assert main(["run", str(toml), "-o", str(out / "run")]) == 0
    assert main(["analyze", str(out / "run" / "result.nc"), "-o", str(out / "analysis")]) == 0
    assert (out / "analysis" / "summary.json").exists() and (out / "run" / "fronts.csv").exists()
    import xarray as xr
    return xr.load_dataset(out / "run" / "result.nc")


def _check_run(ds, mu_s):
    """Completed, energy balanced, Coulomb: |F_t| <= mu_s F_n (every node's friction is)."""
    assert ds.attrs["termination"] == "completed"
    work = max(np.abs(ds.ALLWK.values).max(), (ds.ALLIE + ds.ALLKE).values.max())
    assert np.abs(ds.ETOTAL.values).max() <= 0.02 * work
    fn, ft = ds.normal_force.values, np.abs(ds.tangential_force.values)
    assert fn.max() > 0 and np.all(ft <= mu_s * fn * (1 + 1e-6) + 1e-9 * fn.max())


def test_example_half_disk_mesh(tmp_path):
    """The quick gmsh half-disk: Q4 only, the arc's nodes on the circle, the diameter on y = R, a
    node at the lowest point (the tracked one), area within the inscribed polygons' deficit."""
    msh, toml = make_part("half_disk", tmp_path, "--quick")
    imp = I.read_mesh(msh, units="mm")
    X = imp.mesh.nodes
    assert np.allclose(np.hypot(X[imp.contact, 0], X[imp.contact, 1] - R), R, rtol=0, atol=1e-12)
    assert np.allclose(X[imp.anchor, 1], R, atol=1e-12) and np.ptp(X[imp.anchor, 0]) == pytest.approx(2 * R)
    assert np.allclose(X[imp.tracked], 0.0, atol=1e-15) and imp.report.shift == 0.0
    x = X[imp.mesh.elements]
    area = 0.5 * np.sum(x[..., 0] * np.roll(x[..., 1], -1, axis=1) - np.roll(x[..., 0], -1, axis=1) * x[..., 1])
    seg = np.diff(np.arctan2(X[imp.contact, 0], R - X[imp.contact, 1]))
    assert area == pytest.approx(0.5 * np.pi * R ** 2 - np.sum(0.5 * R ** 2 * (seg - np.sin(seg))), rel=1e-9)
    assert imp.report.min_scaled_jacobian > 0.5 and imp.report.reoriented == 0


def test_example_tread_block_mesh(tmp_path):
    """The tread block: the contact nodes on y = 0 are exactly the three ridge tips (3 mm wide, 7 mm
    apart), the contact chain runs from x = -12 to 12 mm, the anchor is the slab's top (y = 7.5 mm)."""
    msh, _ = make_part("tread_block", tmp_path, "--quick")
    imp = I.read_mesh(msh, units="mm")
    X = imp.mesh.nodes * 1e3
    on = imp.contact[np.abs(X[imp.contact, 1]) < 1e-9]
    for c in (-7.0, 0.0, 7.0):
        near = X[on, 0][np.abs(X[on, 0] - c) < 3.5]
        assert near.min() == pytest.approx(c - 1.5, abs=1e-9) and near.max() == pytest.approx(c + 1.5, abs=1e-9)
    assert X[imp.contact[[0, -1]], 0].tolist() == pytest.approx([-12.0, 12.0])
    assert np.allclose(X[imp.anchor, 1], 7.5) and np.ptp(X[imp.anchor, 0]) == pytest.approx(24.0)
    assert abs(X[imp.tracked, 0]) < 0.6 and X[imp.tracked, 1] == 0.0
    assert imp.report.min_scaled_jacobian > 0.3


def test_example_wiper_lip_mesh(tmp_path):
    """The wiper lip: its lowest point (0, 0) is a node, tracked; the contact chain is the tip's
    arc (radius 0.1 mm about (0, 0.1 mm)) and the straight flanks up to y = 5.5 mm."""
    msh, _ = make_part("wiper_lip", tmp_path, "--quick")
    imp = I.read_mesh(msh, units="mm")
    X = imp.mesh.nodes * 1e3
    assert X[imp.tracked].tolist() == pytest.approx([0.0, 0.0], abs=1e-12)
    c = X[imp.contact]
    tip = c[c[:, 1] < 0.1]
    assert np.allclose(np.hypot(tip[:, 0], tip[:, 1] - 0.1), 0.1, atol=1e-9)
    assert c[:, 1].max() == pytest.approx(5.5) and np.allclose(X[imp.anchor, 1], 9.0)
    assert imp.report.min_scaled_jacobian > 0.15


@pytest.mark.parametrize("part", ["half_disk", "tread_block", "wiper_lip"])
def test_example_parts_run_and_analyze(part, tmp_path):
    """Each example part in its quick form through `detachwave run` and `detachwave analyze`:
    it completes, energy balanced within 2 % of the work (measured 0.07-0.3 %), the friction force
    within the Coulomb bound mu_s F_n."""
    _, toml = make_part(part, tmp_path, "--quick")
    ds = _run_and_analyze(toml, tmp_path)
    _check_run(ds, 1.5)
    assert ds.attrs["n_elements"] == I.read_mesh(tmp_path / f"{part}.msh", units="mm").mesh.n_elements


def test_simulate_takes_a_meshio_mesh(tmp_path):
    """dw.simulate(config, out, mesh=meshio.Mesh): the built-in coarse half-disk given in memory
    (its sets as point sets under other names) runs exactly as the built-in geometry (the same arrays: the
    same normal force and kymograph, bit for bit); the mesh is kept in the run folder as mesh.inp,
    which the folder's config.toml names, and that config loads again."""
    short = ["geometry.element_size_contact=5e-4", "geometry.element_size_far=2e-3", "geometry.fine_zone_width=0.006",
             "loading.indentation_time=4e-4", "loading.hold_time=2e-4", "loading.sliding_time=3e-4",
             "loading.indentation_depth=5e-4", "output.frame_interval=1e-5", "output.kymograph_spacing=5e-4"]
    from detachwave.run.procedure import simulate
    builtin = detachwave.load_config(overrides=short)
    truth = simulate(builtin, tmp_path / "builtin", progress=False, analyze=False)
    disk = half_disk(R, 5e-4, 2e-3, 0.006, 1.15)
    m = meshio.Mesh(disk.nodes, [("quad", disk.elements)],
                    point_sets={"sole": disk.boundary("bottom"), "top": disk.boundary("top")})
    cfg = detachwave.load_config(overrides=short + ['geometry.mesh_sets={contact="sole", anchor="top"}'])
    with pytest.raises(UserInputError, match="no set named 'contact'"):
        simulate(detachwave.load_config(overrides=short), tmp_path / "refused", progress=False, mesh=m)
    assert not (tmp_path / "refused").exists()
    ds = simulate(cfg, tmp_path / "given", progress=False, analyze=False, mesh=m)
    assert np.array_equal(ds.normal_force.values, truth.normal_force.values)
    assert np.array_equal(ds.contact.values, truth.contact.values)
    kept = detachwave.load_config(tmp_path / "given" / "config.toml")
    assert kept.geometry.kind == "mesh" and Path(kept.geometry.mesh_file) == (tmp_path / "given" / "mesh.inp").resolve()
    assert np.array_equal(I.from_geometry(kept.geometry).mesh.nodes, disk.nodes)


# ---------------------------------------------------------------------------------------------- docs/own-sample.md
DOC = Path(__file__).resolve().parents[2] / "docs" / "own-sample.md"


def doc_blocks() -> list[tuple[str, str, list[str]]]:
    """(language, text, files it creates) of the page's fenced blocks marked
    ``<!-- doctest: run [creates=A,B] -->`` (the marker of tests/test_docs_commands.py)."""
    lines, out = DOC.read_text().splitlines(), []
    for i, line in enumerate(lines):
        opts = line.strip()
        if not (opts.startswith("<!-- doctest:") and opts.endswith("-->")):
            continue
        opts = opts[len("<!-- doctest:"):-3].split()
        assert "run" in opts and lines[i + 1].strip().startswith("```"), f"own-sample.md:{i + 1}"
        lang = lines[i + 1].strip()[3:]
        end = next(j for j in range(i + 2, len(lines)) if lines[j].strip() == "```")
        creates = [p for o in opts if o.startswith("creates=") for p in o[len("creates="):].split(",")]
        indent = len(lines[i + 1]) - len(lines[i + 1].lstrip())            # blocks inside list items
        out.append((lang, "\n".join(x[indent:] for x in lines[i + 2:end]) + "\n", creates))
    return out


def _solves(text: str) -> bool:
    """Does a block run the solver or the analysis (not --dry-run)?"""
    return "simulate(" in text or "detachwave analyze" in text or \
        any(line.startswith("detachwave run") and "--dry-run" not in line for line in text.splitlines())


def run_page(tmp_path, solvers: bool) -> None:
    """Run the page's blocks (those that run the solver only with ``solvers``) in a scratch folder
    where its examples/ paths resolve: each exits 0 and leaves the files it names."""
    gmsh_or_skip()
    (tmp_path / "examples").symlink_to(PARTS.parent, target_is_directory=True)
    blocks = doc_blocks()
    assert [lang for lang, _, _ in blocks].count("bash") >= 4 and "../shared" not in DOC.read_text()
    env = {**os.environ, "PATH": os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])}
    for lang, text, creates in blocks:
        if _solves(text) and not solvers:
            continue
        cmd = ["bash", "-euo", "pipefail", "-c", text] if lang == "bash" else [sys.executable, "-c", text]
        done = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600, env=env)
        assert done.returncode == 0, f"{text}\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
        for name in creates:
            assert (tmp_path / name).exists(), f"{text}: no {name}"


def test_own_sample_page_meshes(tmp_path):
    """The page's commands that make the parts, check the cost (--dry-run) and convert the mesh to
    .inp: the .inp copy imports to the gmsh mesh's arrays, the 3D part is hexahedra. ~10 s."""
    run_page(tmp_path, solvers=False)
    a, b = (I.read_mesh(tmp_path / "my_part" / f"half_disk.{ext}", units="mm") for ext in ("msh", "inp"))
    assert np.array_equal(a.mesh.nodes, b.mesh.nodes) and np.array_equal(a.mesh.elements, b.mesh.elements)
    assert np.array_equal(a.contact, b.contact) and np.array_equal(a.anchor, b.anchor)
    assert I.read_mesh(tmp_path / "my_tread3d" / "tread_block_3d.msh", units="mm").dim == 3


@pytest.mark.slow
def test_own_sample_page(tmp_path):
    """All the page's commands, as a user runs them: the run completes within the Coulomb bound,
    and the Python run (simulate with the meshio.Mesh) gives the command line's run bit for bit.
    ~40 s with a warm numba cache."""
    run_page(tmp_path, solvers=True)
    import xarray as xr
    ds = xr.load_dataset(tmp_path / "my_part" / "run" / "result.nc")
    _check_run(ds, 1.5)
    py = xr.load_dataset(tmp_path / "my_python_run" / "result.nc")
    assert np.array_equal(py.normal_force.values, ds.normal_force.values)

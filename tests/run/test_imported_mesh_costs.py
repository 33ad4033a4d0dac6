"""An imported mesh (geometry.kind = "mesh") in the cost estimate and in the penalty stiffness:
the estimate takes the file's element and node counts and its real shortest characteristic
length (not geometry.element_size_contact), and the penalty stiffness 10 E*/h takes h from the
mesh's measured shortest contact edge. The quick demo's built-in mesh written by meshio (gmsh
.msh with physical groups, Abaqus .inp) runs bit for bit as the built-in one (slow)."""
from __future__ import annotations

import numpy as np
import pytest

meshio = pytest.importorskip("meshio")

import detachwave as dw  # noqa: E402
from detachwave.mesh import importer as I  # noqa: E402
from detachwave.mesh.generate import half_disk  # noqa: E402
from detachwave.run import estimate as es  # noqa: E402
from detachwave.run.procedure import build  # noqa: E402


@pytest.fixture(scope="module")
def disk_inp(tmp_path_factory):
    """A coarse built-in half-disk (0.4 mm at the contact) written as Abaqus .inp."""
    disk = half_disk(0.020, 4e-4, 2e-3, 0.006, 1.15)
    path = tmp_path_factory.mktemp("disk") / "disk.inp"
    meshio.write(path, I.to_meshio(disk))
    return disk, path


def _config(path, *extra):
    # element_size_contact deliberately ~3x the mesh's shortest contact edge: neither the estimate nor
    # the penalty may use it
    return dw.load_config(overrides=['geometry.kind="mesh"', f'geometry.mesh_file="{path}"',
                                     "geometry.element_size_contact=1.2e-3", *extra])


def test_estimate_counts_the_imported_mesh(disk_inp):
    disk, path = disk_inp
    cfg = _config(path)
    n_el, n_nodes, method = es.mesh_counts(cfg)
    assert (n_el, n_nodes) == (disk.n_elements, disk.n_nodes) and method == "the imported mesh"
    est = es.estimate(cfg)
    assert est.n_elements == disk.n_elements and est.dimension == 2
    # the time step: that of the real mesh (the setup's elastic stable step x safety), not of
    # element_size_contact (which would give a step ~3x too long here)
    setup = build(cfg)
    assert est.time_step == pytest.approx(cfg.solver.safety_factor * setup.stable_step, rel=1e-12)
    assert est.n_steps == int(np.ceil(setup.schedule.end / est.time_step))


def test_penalty_stiffness_uses_the_measured_contact_edge(disk_inp):
    disk, path = disk_inp
    cfg = _config(path, 'contact.enforcement="penalty"')
    setup = build(cfg)
    h = I.contact_element_size(setup.body)
    edges = np.linalg.norm(np.diff(disk.nodes[disk.boundary("bottom")], axis=0), axis=1)
    assert h == pytest.approx(edges.min(), rel=1e-12) and h < 0.5 * cfg.geometry.element_size_contact
    E_star = setup.model.material.plane_strain_modulus
    assert setup.integrator.contact.penalty_stiffness == pytest.approx(10.0 * E_star / h, rel=1e-12)
    # the built-in geometry keeps geometry.element_size_contact (its nominal size)
    builtin = dw.load_config(overrides=['contact.enforcement="penalty"', "geometry.element_size_contact=4e-4",
                                        "geometry.element_size_far=2e-3", "geometry.fine_zone_width=0.006"])
    k = build(builtin).integrator.contact.penalty_stiffness
    assert k == pytest.approx(10.0 * E_star / 4e-4, rel=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("fmt", ["msh", "inp"])
def test_quick_demo_mesh_round_trip_is_bit_identical(fmt, tmp_path):
    """`detachwave demo --quick`'s config on its built-in mesh, and on that mesh written by meshio
    and imported (kind = "mesh"): every result variable (contact, gap, forces, energies, time
    steps...) the same bits. ~1 min a run."""
    from detachwave.mesh.body import build_mesh
    from detachwave.run.demo import demo_base
    from detachwave.run.procedure import simulate
    base = demo_base(quick=True)
    cfg = dw.load_config(base=base)
    truth = simulate(cfg, tmp_path / "builtin", progress=False, analyze=False)
    mesh = build_mesh(cfg.geometry)
    path = tmp_path / f"demo.{fmt}"
    if fmt == "msh":
        meshio.write(path, I.to_meshio_groups(mesh), file_format="gmsh22", binary=False)
    else:
        meshio.write(path, I.to_meshio(mesh))
    other = dw.load_config(base=base, overrides=['geometry.kind="mesh"', f'geometry.mesh_file="{path}"',
                                                 f"geometry.element_size_contact={cfg.geometry.element_size_contact}"])
    ds = simulate(other, tmp_path / fmt, progress=False, analyze=False)
    compared = 0
    for name in truth.data_vars:
        if name == "wall_time":
            continue
        assert np.array_equal(truth[name].values, ds[name].values, equal_nan=truth[name].dtype.kind == "f"), name
        compared += 1
    assert compared > 20 and "contact" in truth.data_vars

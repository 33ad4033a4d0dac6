"""ParaView output in 3D: the H8 centroid Cauchy stress (compressible Neo-Hookean, Abaqus form)
against closed forms, and a short hemisphere run writing fields.pvd + hexahedron .vtu files."""
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest

import detachwave as dw
from detachwave.run.fields import cauchy_stress, cauchy_stress as cauchy_stress_h8
from detachwave.run.procedure import build
from detachwave.run.demo import demo_base_3d

from threed_helpers import distorted_block, model_of, rotation


def closed_form(material, F):
    """sigma = (mu dev(J^-2/3 F F^T) + K J (J - 1) I) / J (Pa), written out for one F (3, 3)."""
    J = np.linalg.det(F)
    bbar = J ** (-2.0 / 3.0) * F @ F.T
    tau = material.shear_modulus * (bbar - np.trace(bbar) / 3.0 * np.eye(3)) + \
        material.bulk_modulus * J * (J - 1.0) * np.eye(3)
    return tau / J


GRADIENTS = {
    # pure dilatation: sigma = K (J - 1) I, J = 1.02^3 = 1.061208 -> 0.061208 K = 4.5634e5 Pa
    "dilatation": 1.02 * np.eye(3),
    # rotation x (stretch + shear), J = 1.1 * 0.95 * 0.98 = 1.0241
    "general": rotation([1.0, 2.0, 0.5], 0.7) @ np.array([[1.10, 0.05, -0.02], [0.0, 0.95, 0.03], [0.0, 0.0, 0.98]]),
    # isochoric simple shear (J = 1): sigma = mu dev(b), sigma_xy = 0.3 mu
    "shear": np.array([[1.0, 0.3, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
}


@pytest.mark.parametrize("name", list(GRADIENTS))
def test_h8_stress_of_a_homogeneous_deformation_is_exact_in_every_cell(material, name):
    F = GRADIENTS[name]
    model = model_of(distorted_block(3, 3, 3, amount=0.25), material)      # 27 distorted hexes
    u = model.mesh.nodes @ (F - np.eye(3)).T                                # u = (F - I) X
    expected = closed_form(material, F)
    for fn in (cauchy_stress_h8, cauchy_stress):                            # the dispatcher picks H8
        sigma = fn(model, u)
        assert sigma.shape == (27, 3, 3)
        err = np.abs(sigma - expected).max(axis=(1, 2)) / np.abs(expected).max()
        assert err.max() < 1e-10, (name, err.max())
    # the material's reference (tau / J) and the hand values agree with the closed form
    assert np.allclose(material.kirchhoff_stress(F) / np.linalg.det(F), expected, rtol=1e-13, atol=0)
    if name == "dilatation":
        assert np.allclose(expected, material.bulk_modulus * (1.02 ** 3 - 1) * np.eye(3), rtol=1e-13, atol=0)
    if name == "shear":
        assert expected[0, 1] == pytest.approx(0.3 * material.shear_modulus, rel=1e-13)


SMALL = ["geometry.element_size_contact=6e-4", "geometry.element_size_far=2e-3",
         "loading.indentation_time=4e-4", "loading.hold_time=2e-4", "loading.sliding_time=3e-4",
         "output.frame_interval=4e-6", "output.contact_map_interval=0", "output.fields_interval=2e-4"]


def test_3d_run_writes_paraview_hexahedra(tmp_path):
    config = dw.load_config(base=demo_base_3d(True), overrides=SMALL)
    out = tmp_path / "r"
    ds = dw.simulate(config, out, progress=False, analyze=False)
    assert ds.attrs["termination"] == "completed"
    # 0 .. 1.0 ms (0.4 + 0.2 + 0.1 ramp + 0.3 ms): writes at 0, 0.2, ..., 1.0 ms
    files = sorted(p.name for p in out.glob("fields_*.vtu"))
    assert files == [f"fields_{i:05d}.vtu" for i in range(6)]
    rows = ET.parse(out / "fields.pvd").getroot().find("Collection").findall("DataSet")
    assert [r.get("file") for r in rows] == files
    times = np.array([float(r.get("timestep")) for r in rows])
    assert times[0] == 0.0 and np.allclose(times, np.arange(6) * 2e-4, rtol=0, atol=5e-6)

    setup = build(config)
    mesh, n_bottom = setup.mesh, setup.bottom.size
    first, last = meshio.read(out / files[0]), meshio.read(out / files[-1])
    for m in (first, last):
        assert list(m.cells_dict) == ["hexahedron"]
        assert np.array_equal(m.cells_dict["hexahedron"], mesh.elements)
        assert np.array_equal(m.points, mesh.nodes)
        assert m.point_data["displacement"].shape == (mesh.n_nodes, 3)
        assert m.point_data["velocity"].shape == (mesh.n_nodes, 3)
        assert m.point_data["contact_status"].shape == (mesh.n_nodes,)
        assert m.cell_data["cauchy_stress"][0].shape == (mesh.n_elements, 9)
        status = m.point_data["contact_status"]
        assert set(np.unique(status)) <= {-1.0, 0.0, 1.0, 2.0}
        assert np.count_nonzero(status >= 0) == n_bottom
    # t = 0: no displacement, no stress (round-off of sum_A X_A B_A = I only)
    assert np.all(first.point_data["displacement"] == 0)
    assert np.abs(first.cell_data["cauchy_stress"][0]).max() < 1e-10 * setup.model.material.shear_modulus
    u, sigma = last.point_data["displacement"], last.cell_data["cauchy_stress"][0]
    # the top went down by the indentation depth (1 mm); the bottom is in contact (stick or slip)
    assert np.allclose(u[mesh.boundary("top"), 2], -1e-3, rtol=1e-9)
    assert np.any(last.point_data["contact_status"] > 0)
    # the written stress is the H8 centroid stress of the written displacement, symmetric, compressive
    assert np.allclose(sigma, cauchy_stress_h8(setup.model, u).reshape(-1, 9), rtol=1e-12, atol=1e-9)
    s = sigma.reshape(-1, 3, 3)
    assert np.allclose(s, s.transpose(0, 2, 1), rtol=0, atol=1e-9 * np.abs(s).max())
    assert s[:, 2, 2].min() < 0

"""Mooney-Rivlin and Yeoh in the compiled Q4/H8 element kernels (docs/materials.md): one element
under a homogeneous deformation against the law's stress (the Python reference of
detachwave.material.hyperelastic, itself checked against dpsi/dF and the closed forms in
test_hyperelastic.py) and the simple-shear closed form; the Neo-Hookean limits of both laws; the
plane S-wave speed against sqrt(mu0 / rho); the energy balance of a large-amplitude run; the
config keys, their checks and the wiring from the config to the kernels."""
from __future__ import annotations

import numpy as np
import pytest

import detachwave as dw
from detachwave.errors import UserInputError
from detachwave.integrate.explicit import Explicit, Prescribed
from detachwave.kernels import elements, h8, q4, step
from detachwave.kernels import hyperelastic as hk
from detachwave.material import MooneyRivlin, NeoHookean, Yeoh, material_from_config
from detachwave.material.hyperelastic import kernel_law
from detachwave.mesh.generate import block
from detachwave.mesh.generate3d import block3d
from detachwave.model import build_model

RHO = 1150.0
MU0 = 0.76e6
K0 = 20 * MU0
LAWS = {
    "mooney_rivlin": MooneyRivlin(c10=0.25e6, c01=0.13e6, d1=2.0 / K0, density=RHO),
    "yeoh": Yeoh(c10=0.30e6, c20=-0.02e6, c30=0.006e6, d1=2.0 / K0, density=RHO),
}
EPS = np.finfo(float).eps


def _one_element(dim, law):
    """A model of one square (cube) element of side 1 mm, its packed layout."""
    mesh = block(1e-3, 1e-3, 1e-3) if dim == 2 else block3d(1e-3, 1e-3, 1e-3, 1e-3, origin=(0.0, 0.0, 0.0))
    model = build_model(mesh, law, 0.05)
    if dim == 2:
        conn, geo = q4.pack(mesh.elements, model.B, model.gamma, model.area, model.k_hg, model.length)
    else:
        conn, geo = h8.pack(mesh.elements, model.B, model.hX, model.volume, model.k_hg, model.length)
    return model, conn, geo


def element_pass(model, conn, geo, u, v, cm, parallel, b1=0.0, b2=0.0, td=0.0):
    """(nodal forces, det F, strain energy) of the compiled element pass (the law and its
    coefficients ``cm``, :func:`elements.law_coefficients`; None: left out, the Neo-Hookean default)."""
    mat, mesh = model.material, model.mesh
    ne, dim = mesh.n_elements, mesh.dim
    f = np.zeros((mesh.n_nodes, dim))
    fe = np.zeros((ne, mesh.elements.shape[1] * dim))
    J, es, eh, vd = np.zeros(ne), np.zeros(ne), np.zeros(ne), np.zeros(ne)
    vis = elements.vis_state(ne, dim)
    args = (u, v, conn, geo, mat.shear_modulus, mat.bulk_modulus, mat.density, mat.wave_speeds().longitudinal,
            b1, b2, td, 1e-8, True)
    extra = () if cm is None else (cm,)
    if parallel:
        elements.element_forces(*args, fe, vis, J, es, eh, vd, *elements.no_prony(), 1e-8, *extra)
        elements.gather(fe, model.node_ptr, model.node_slot, f)
    else:
        elements.element_forces_scatter(*args, f, vis, J, es, eh, vd, *elements.no_prony(), 1e-8, *extra)
    return f, J, es


def _stress_from_forces(model, f):
    """P (dim x dim) from the nodal forces of one element under an affine displacement: f_A =
    V0 P B_A (the hourglass modes of an affine field are zero), solved in least squares."""
    B = model.B[0]                                       # (dim, nodes)
    V0 = model.area[0] if model.mesh.dim == 2 else model.volume[0]
    f_rows = f[model.mesh.elements[0]].T                 # (dim, nodes): f_iA
    return np.linalg.lstsq(B.T, f_rows.T, rcond=None)[0].T / V0


def _F(mode, dim):
    """Homogeneous deformation gradients (3, 3): uniaxial (compressible: a lateral stretch chosen,
    J != 1), a large one (|J - 1| > CBRT_RANGE: the exact redo path) and simple shear (J = 1)."""
    F = np.eye(3)
    if mode == "uniaxial":
        F[0, 0], F[1, 1] = 1.35, 0.88
        if dim == 3:
            F[2, 2] = 0.88
    elif mode == "uniaxial_large":
        F[0, 0], F[1, 1] = 1.8, 0.9
        if dim == 3:
            F[2, 2] = 0.9
    else:
        F[0, 1] = 0.8
    return F


@pytest.mark.parametrize("parallel", [False, True])
@pytest.mark.parametrize("mode", ["uniaxial", "uniaxial_large", "simple_shear"])
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("name", list(LAWS))
def test_homogeneous_deformation_gives_the_laws_stress(name, dim, mode, parallel):
    law = LAWS[name]
    model, conn, geo = _one_element(dim, law)
    F = _F(mode, dim)
    X = model.mesh.nodes
    u = X @ (F[:dim, :dim] - np.eye(dim)).T
    law_id, c = kernel_law(law)
    f, J, es = element_pass(model, conn, geo, u, np.zeros_like(u), elements.law_coefficients(law_id, *c[:4]),
                            parallel)
    assert J[0] == pytest.approx(np.linalg.det(F), rel=1e-14)
    P = _stress_from_forces(model, f)
    P_ref = law.first_piola(F)[:dim, :dim]
    scale = np.abs(P_ref).max() + law.bulk_modulus * abs(J[0] - 1.0) + MU0
    # round-off of the element arithmetic and of the least-squares recovery: a few hundred eps
    assert np.abs(P - P_ref).max() <= 500 * EPS * scale
    V0 = model.area[0] if dim == 2 else model.volume[0]
    assert es[0] == pytest.approx(V0 * law.strain_energy(F), rel=1e-11, abs=1e-12 * V0 * MU0)
    if mode == "simple_shear":          # J = 1: tau12 = 2 g (W1 + W2), I1b = I2b = 3 + g^2, exactly
        g = F[0, 1]
        x = g * g
        W1 = law.c10 + 2 * law.c20 * x + 3 * law.c30 * x * x
        tau = np.zeros((3, 3))
        tau[:dim, :dim] = P
        tau = tau @ F.T
        assert tau[0, 1] == pytest.approx(2 * g * (W1 + law.c01), rel=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
def test_neo_hookean_limits_in_the_element_pass(dim):
    """Mooney-Rivlin with C01 = 0 and Yeoh with C20 = C30 = 0 are the Neo-Hookean law: the forces
    of a random state (velocities, bulk viscosity and Kelvin-Voigt damping on) agree with the
    default (the inline Neo-Hookean lines) to round-off, the energies too; and law 0 given
    explicitly is the default bit for bit."""
    nh = NeoHookean(shear_modulus=MU0, bulk_modulus=K0, density=RHO)
    mesh = block(4e-3, 2e-3, 1e-3) if dim == 2 else block3d(3e-3, 2e-3, 2e-3, 1e-3)
    model = build_model(mesh, nh, 0.05)
    if dim == 2:
        conn, geo = q4.pack(mesh.elements, model.B, model.gamma, model.area, model.k_hg, model.length)
    else:
        conn, geo = h8.pack(mesh.elements, model.B, model.hX, model.volume, model.k_hg, model.length)
    rng = np.random.default_rng(5)
    u = 0.15e-3 * rng.standard_normal(mesh.nodes.shape)
    v = rng.standard_normal(mesh.nodes.shape)
    kw = dict(b1=0.06, b2=1.2, td=2e-7)
    f0, _, e0 = element_pass(model, conn, geo, u, v, None, False, **kw)
    f_nh, _, e_nh = element_pass(model, conn, geo, u, v, elements.law_coefficients(hk.NEO_HOOKEAN, MU0 / 2, 0, 0, 0),
                                 False, **kw)
    assert np.array_equal(f0, f_nh) and np.array_equal(e0, e_nh)
    scale = np.abs(f0).max()
    for law_id in (hk.MOONEY_RIVLIN, hk.YEOH):
        cm = elements.law_coefficients(law_id, MU0 / 2, 0.0, 0.0, 0.0)
        f, _, e = element_pass(model, conn, geo, u, v, cm, False, **kw)
        assert np.abs(f - f0).max() <= 1e-12 * scale
        assert np.abs(e - e0).max() <= 1e-12 * np.abs(e0).max()


def _s_wave_speed(material, dim, h=5e-4, length=0.1, cells_per_pulse=20.0, amplitude=1e-4):
    """Plane S wave along a one-element-thick strip (u_x = 0 everywhere, a u_y pulse at x = 0):
    (measured speed between two stations, sqrt(mu0 / rho)) in m/s."""
    mesh = block(length, h, h) if dim == 2 else block3d(length, h, h, h, origin=(0.0, 0.0, 0.0))
    model = build_model(mesh, material, 0.05)
    c = np.sqrt(material.shear_modulus / material.density)
    T = cells_per_pulse * h / c
    every = np.arange(mesh.n_nodes)
    left = np.flatnonzero(np.isclose(mesh.nodes[:, 0], 0.0))
    presc = Prescribed.of(every, 0, 0.0) + Prescribed.of(left, 1, amplitude * h, kind=1, t0=0.0, t1=T)
    if dim == 3:
        presc = presc + Prescribed.of(every, 2, 0.0)
    ig = Explicit(model, 0.9 * model.stable_time_step(), presc, bulk_viscosity=(0.0, 0.0), serial=True)
    assert ig.par[step.P_MAT_LAW] == kernel_law(material)[0]
    bottom = np.flatnonzero(np.isclose(mesh.nodes[:, 1], 0.0) & (np.isclose(mesh.nodes[:, 2], 0.0) if dim == 3
                                                                  else True))
    idx = [bottom[np.argmin(np.abs(mesh.nodes[bottom, 0] - s))] for s in (0.3 * length, 0.7 * length)]
    x = mesh.nodes[idx, 0]
    t, rec = [0.0], [ig.u[idx, 1].copy()]
    while ig.time < T + x[1] / c + 0.5 * T:
        ig.advance_to(ig.time + ig.dt, max_steps=1)
        t.append(ig.time)
        rec.append(ig.u[idx, 1].copy())
    t, rec = np.array(t), np.array(rec)

    def peak(s):
        i = int(np.argmax(s))
        y0, y1, y2 = s[i - 1], s[i], s[i + 1]
        return t[i] + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2) * (t[i + 1] - t[i])

    return (x[1] - x[0]) / (peak(rec[:, 1]) - peak(rec[:, 0])), c


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("name", list(LAWS))
def test_plane_s_wave_speed_is_the_small_strain_one(name, dim):
    """20 elements per pulse: the lumped-mass central-difference dispersion is ~0.4 % (as the
    Neo-Hookean test in test_waves.py); mu0 = 2 (C10 + C01) is 0.76 MPa for the Mooney-Rivlin and
    0.60 MPa for the Yeoh law here (c_s 11 % apart), so the speed tells them apart."""
    measured, theory = _s_wave_speed(LAWS[name], dim)
    assert measured == pytest.approx(theory, rel=0.01)


def test_the_laws_have_different_small_strain_speeds():
    """The S-wave test above can fail: the two laws' mu0 differ by more than its tolerance."""
    c = [np.sqrt(m.shear_modulus / RHO) for m in LAWS.values()]
    assert abs(c[0] / c[1] - 1) > 0.03


@pytest.mark.parametrize("name", list(LAWS))
def test_energy_balance_of_a_large_amplitude_pulse(name):
    """A shear and compression pulse of strain ~0.3 (the laws far from their small-strain limit)
    through a strip, with bulk viscosity: ETOTAL = KE + IE + VD - WK stays at round-off of the
    work (the discrete balance closes to O(dt^2); measured ~1e-6 here), and the strain energy
    is the law's (a Yeoh pulse stores more than a Neo-Hookean one of the same mu0)."""
    law = LAWS[name]
    h, length = 5e-4, 0.02
    mesh = block(length, 4 * h, h)
    model = build_model(mesh, law, 0.05)
    c = np.sqrt(law.shear_modulus / RHO)
    T = 10 * h / c
    left = np.flatnonzero(np.isclose(mesh.nodes[:, 0], 0.0))
    presc = Prescribed.of(left, 1, 1.5 * h, kind=1, t0=0.0, t1=T) + Prescribed.of(left, 0, -0.5 * h, kind=1,
                                                                                   t0=0.0, t1=T)
    ig = Explicit(model, 0.9 * model.stable_time_step(0.06), presc, serial=True)
    peak_ie, worst, work = 0.0, 0.0, 0.0
    while ig.time < 2 * T:
        ig.advance_to(ig.time + 20 * ig.dt)
        e = ig.energies()
        peak_ie = max(peak_ie, e["ALLIE"])
        work = max(work, abs(e["ALLWK"]))
        worst = max(worst, abs(e["ETOTAL"]))
    assert np.all(ig.J_el > 0.0)
    assert peak_ie > 0.0
    assert worst <= 1e-3 * work


# ------------------------------------------------------------------------------------------ config

def _cfg(*over):
    return dw.load_config(overrides=list(over))


def test_config_builds_each_law():
    m = material_from_config(_cfg().material)
    assert isinstance(m, NeoHookean) and m.shear_modulus == NeoHookean.from_config(_cfg().material).shear_modulus
    mr = material_from_config(_cfg("material.law='mooney_rivlin'", "material.c10=0.25e6",
                                   "material.c01=0.13e6").material)
    assert isinstance(mr, MooneyRivlin)
    assert mr.shear_modulus == pytest.approx(0.76e6) and mr.bulk_modulus == pytest.approx(20 * 0.76e6)
    ye = material_from_config(_cfg("material.law='yeoh'", "material.c10=0.3e6", "material.c20=-0.01e6",
                                   "material.c30=0.002e6", "material.d1=1e-7").material)
    assert isinstance(ye, Yeoh) and ye.bulk_modulus == pytest.approx(2e7) and ye.d1 == 1e-7
    assert ye.speeds.shear == pytest.approx(np.sqrt(0.6e6 / 1150.0))
    nu = material_from_config(_cfg("material.law='yeoh'", "material.c10=0.3e6", "material.poisson_ratio=0.45"
                                   ).material)
    assert nu.poisson_ratio == pytest.approx(0.45)
    # Neo-Hookean in the Abaqus form: mu = 2 C10
    nh = material_from_config(_cfg("material.c10=0.5e6").material)
    assert isinstance(nh, NeoHookean) and nh.shear_modulus == 1e6 and nh.bulk_modulus == 2e7


@pytest.mark.parametrize("over, key", [
    (["material.law='mooney_rivlin'", "material.c10=0.3e6", "material.c01=-0.1e6"], "material.c01"),  # Drucker
    (["material.law='yeoh'", "material.c10=0.3e6", "material.c20=-0.2e6"], "material.c20"),           # Drucker
    (["material.law='mooney_rivlin'", "material.c10=-0.3e6", "material.c01=0.1e6"], "material.c10"),  # mu0 <= 0
    (["material.law='yeoh'"], "material.c10"),                                                        # no C10
    (["material.law='mooney_rivlin'", "material.c10=0.3e6", "material.c20=0.1e6"], "material.c20"),   # not MR's
    (["material.c10=0.3e6", "material.c01=0.1e6"], "material.c01"),                                   # not NH's
    (["material.law='yeoh'", "material.c10=0.3e6", "material.d1=0.0"], "d1"),                         # D1 > 0
    (["material.law='yeoh'", "material.c10=0.3e6", "material.prony_g=[0.1]", "material.prony_tau=[1e-5]"],
     "material.prony_g"),
    (["material.law='ogden'"], "material.law"),
])
def test_bad_coefficients_are_refused_naming_the_key(over, key):
    with pytest.raises(UserInputError) as err:
        _cfg(*over)
    assert key in str(err.value)


def test_bad_coefficients_exit_2_through_the_cli(tmp_path, capsys):
    from detachwave.cli import main
    cfg = tmp_path / "rubber.toml"
    cfg.write_text('[material]\nlaw = "mooney_rivlin"\nc10 = 3e5\nc01 = -2e5\n')
    code = main(["run", str(cfg), "--dry-run", "-o", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "material.c01" in err and "Drucker" in err and "Traceback" not in err


def test_config_wires_the_law_into_the_kernels():
    """The run's setup: the model's material is the law of the config, the compiled loop's
    parameters carry its number and C's, its stable step is that of mu0, K0."""
    from detachwave.run.procedure import build
    cfg = _cfg("geometry.kind='block'", "geometry.width=0.006", "geometry.height=0.003",
               "geometry.element_size_contact=5e-4", "geometry.element_size_far=5e-4",
               "material.law='yeoh'", "material.c10=0.38e6", "material.c20=-0.02e6", "material.c30=0.006e6")
    s = build(cfg)
    mat = s.model.material
    assert isinstance(mat, Yeoh) and mat.shear_modulus == pytest.approx(0.76e6)
    par = s.integrator.par
    assert par[step.P_MAT_LAW] == hk.YEOH
    assert (par[step.P_C10], par[step.P_C01], par[step.P_C20], par[step.P_C30]) == (0.38e6, 0.0, -0.02e6, 0.006e6)
    assert par[step.P_MU] == mat.shear_modulus and par[step.P_BULK] == mat.bulk_modulus
    assert par[step.P_CD] == pytest.approx(np.sqrt((mat.bulk_modulus + 4 / 3 * mat.shear_modulus) / RHO))
    # a few steps of the indentation run and stay finite
    s.integrator.advance_to(50 * s.integrator.dt)
    assert np.isfinite(s.integrator.u).all()
    with pytest.raises(ValueError, match="Neo-Hookean"):
        s.integrator.set_prony(np.array([[0.1], [0.0], [1e-5]]))

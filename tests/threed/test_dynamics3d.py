"""Waves and energy in 3D: P and S speeds, energy drift, the plane-strain slab against Q4."""
from __future__ import annotations

import numpy as np
import pytest

from detachwave.integrate.explicit import Explicit, Prescribed
from detachwave.mesh.generate import block
from detachwave.mesh.generate3d import block3d
from detachwave.model import build_model

from threed_helpers import distorted_block, model_of


def _arrival(ig, station_nodes, dof, t_end):
    """Times (s) at which the mean displacement of each station's nodes peaks."""
    best = np.zeros(len(station_nodes))
    when = np.zeros(len(station_nodes))
    while ig.time < t_end:
        ig.advance_to(ig.time + ig.dt)
        for k, nodes in enumerate(station_nodes):
            val = abs(ig.u[nodes, dof].mean())
            if val > best[k]:
                best[k], when[k] = val, ig.time
    return when


def _pulse_speed(material, dof, n=200, cross=1, h=1e-3, constrain_all=True):
    """Pulse speed (m/s) along x in a column of n x cross x cross cubes, plane-wave kinematics
    enforced by fixing the other displacement components (uniaxial strain or pure shear)."""
    mesh = block3d(n * h, cross * h, cross * h, h, origin=(0.0, 0.0, 0.0))
    model = model_of(mesh, material)
    c = material.wave_speeds()
    speed = c.longitudinal if dof == 0 else c.shear
    width = 24 * h / speed                                           # a pulse 24 elements long
    X = mesh.nodes
    others = [d for d in range(3) if d != dof]
    if constrain_all:
        all_nodes = np.arange(mesh.n_nodes)
        fixed = Prescribed.of(all_nodes, others[0], 0.0) + Prescribed.of(all_nodes, others[1], 0.0)
    else:                                                            # rollers on the lateral faces
        fixed = Prescribed.of(mesh.boundary("front"), 1, 0.0) + Prescribed.of(mesh.boundary("back"), 1, 0.0) + \
            Prescribed.of(mesh.boundary("bottom"), 2, 0.0) + Prescribed.of(mesh.boundary("top"), 2, 0.0)
    drive = Prescribed.of(np.flatnonzero(X[:, 0] < 1e-12), dof, 1e-6, kind=1, t0=0.0, t1=width)
    ig = Explicit(model, 0.5 * model.stable_time_step(), fixed + drive, bulk_viscosity=(0.0, 0.0))
    x1, x2 = 50 * h, 170 * h
    stations = [np.flatnonzero(np.isclose(X[:, 0], x)) for x in (x1, x2)]
    t = _arrival(ig, stations, dof, width / 2 + (x2 + 5 * h) / speed)
    return (x2 - x1) / (t[1] - t[0]), speed


@pytest.mark.parametrize("dof", [0, 1], ids=["P", "S"])
def test_pulse_speeds_column(material, dof):
    measured, exact = _pulse_speed(material, dof)
    assert abs(measured / exact - 1) < 0.01


@pytest.mark.slow
def test_p_pulse_speed_3d_block_with_rollers(material):
    measured, exact = _pulse_speed(material, 0, cross=6, constrain_all=False)
    assert abs(measured / exact - 1) < 0.01


def test_energy_drift_free_block(material):
    """No damping, no constraints: ETOTAL stays flat over 10^4 steps (< 0.1 % of the energy)."""
    mesh = block3d(4e-3, 3e-3, 3e-3, 1e-3)
    model = model_of(mesh, material)
    ig = Explicit(model, 0.9 * model.stable_time_step(), bulk_viscosity=(0.0, 0.0))
    X = mesh.nodes - mesh.nodes.mean(axis=0)
    rng = np.random.default_rng(3)
    ig.v[:] = 0.05 * np.sin(X @ rng.normal(size=(3, 3)) * 600.0)
    ig.v -= np.average(ig.v, axis=0, weights=model.mass)
    ig.vn[:] = ig.v
    ig.advance_to(np.inf, max_steps=10)
    e0 = ig.energies()
    ig.advance_to(np.inf, max_steps=10_000)
    e1 = ig.energies()
    scale = e0["ALLKE"] + e0["ALLIE"]
    assert e1["ALLIE"] > 0.05 * scale                                  # energy really exchanged
    assert abs(e1["ETOTAL"] - e0["ETOTAL"]) < 1e-3 * scale


def _viscous_free_block(material, serial=True, safety=0.9):
    """A free distorted block with a large smooth initial velocity field, bulk viscosity and the
    default mesh damping (stiffness-proportional, ratio 0.2 at the smallest element)."""
    mesh = distorted_block(4, 3, 3, amount=0.2)
    model = model_of(mesh, material)
    beta = 0.2 * model.length.min() / model.dilatational_speed
    ig = Explicit(model, safety * model.stable_time_step(0.06, beta), bulk_viscosity=(0.06, 1.2),
                    stiffness_damping_time=beta, serial=serial)
    X = mesh.nodes - mesh.nodes.mean(axis=0)
    rng = np.random.default_rng(3)
    ig.v[:] = 0.5 * np.sin(X @ rng.normal(size=(3, 3)) * 600.0)
    ig.v -= np.average(ig.v, axis=0, weights=model.mass)
    ig.vn[:] = ig.v
    return ig


def test_energy_balance_closes_with_viscosity_and_damping(material):
    """The viscous work is booked exactly (the work of the viscous nodal forces over the
    central-difference increments, as in 2D): with bulk viscosity and stiffness damping on, ETOTAL
    stays flat to 1e-4 of the dissipated energy over 3000 steps while 85 % of the energy is
    dissipated (measured 1.1e-5; 4.5e-3 when ALLVD was the element power at v_{n-1/2} x dt; the
    rest is the O(dt^2) error of the elastic part: 1.4e-6 at a third of the step)."""
    ig = _viscous_free_block(material)
    ig.advance_to(np.inf, max_steps=1)
    e0 = ig.energies()
    assert e0["ALLVD"] == 0.0                                          # nothing booked before t_0
    worst = 0.0
    for _ in range(30):
        ig.advance_to(np.inf, max_steps=100)
        e = ig.energies()
        worst = max(worst, abs(e["ETOTAL"] - e0["ETOTAL"]))
    assert e["ALLVD"] > 0.5 * (e0["ALLKE"] + e0["ALLIE"])               # the viscous terms are busy
    assert worst < 1e-4 * e["ALLVD"]


def test_serial_and_parallel_runs_are_bit_identical(material):
    """The one-thread scatter and the parallel element pass + gather give the same trajectory and
    the same booked work, bit for bit."""
    runs = []
    for serial in (True, False):
        ig = _viscous_free_block(material, serial=serial)
        ig.advance_to(np.inf, max_steps=50)
        runs.append(ig)
    a, b = runs
    for name in ("u", "v", "vn", "acc", "vis", "e_strain", "e_hg", "J_el"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.energies() == b.energies()


def _slab_pair(material, nx=8, ny=5, h=1e-3):
    """The same square Q4 mesh and a slab of cubes (one layer, t = h, uz = 0 on both z faces)."""
    q4 = build_model(block(nx * h, ny * h, h), material)
    slab = block3d(nx * h, ny * h, h, h, origin=(0.0, 0.0, 0.0))
    return q4, model_of(slab, material), slab


def test_plane_strain_slab_reproduces_q4_forces(material):
    q4, hx, slab = _slab_pair(material)
    rng = np.random.default_rng(4)
    X2 = q4.mesh.nodes
    u2 = 1e-4 * np.column_stack([np.sin(900 * X2[:, 1]) + rng.normal(size=len(X2)),
                                 np.cos(700 * X2[:, 0]) + rng.normal(size=len(X2))])
    v2 = 0.1 * rng.normal(size=u2.shape)
    k = np.array([np.argmin(np.sum((X2 - p[:2]) ** 2, axis=1)) for p in slab.nodes])   # 3D node -> 2D node
    igs = []
    for model, u, v in ((q4, u2, v2), (hx, np.column_stack([u2[k], 0 * k]), np.column_stack([v2[k], 0 * k]))):
        ig = Explicit(model, 1e-9, bulk_viscosity=(0.0, 0.0), stiffness_damping_time=1e-6)
        ig.u[:], ig.v[:], ig.vn[:] = u, v, v
        ig.advance_to(np.inf, max_steps=1)
        igs.append(ig)
    f2 = igs[0].f_int
    f3 = np.zeros_like(f2)
    np.add.at(f3, k, igs[1].f_int[:, :2])
    assert np.abs(f3 / 1e-3 - f2).max() < 1e-9 * np.abs(f2).max()        # per unit depth, t = 1 mm
    fz = igs[1].f_int[:, 2]
    np.add.at(column := np.zeros(len(X2)), k, fz)                        # plane strain: sigma_zz reactions
    assert np.abs(column).max() < 1e-9 * np.abs(fz).max()                 # cancel through the thickness
    e2, e3 = igs[0].energies(), igs[1].energies()
    assert e3["ALLIE"] / 1e-3 == pytest.approx(e2["ALLIE"], rel=1e-9)
    assert e3["ALLAE"] / 1e-3 == pytest.approx(e2["ALLAE"], rel=1e-9)

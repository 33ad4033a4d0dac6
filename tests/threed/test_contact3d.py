"""Contact rung in 3D: a block on the rigid plane z = 0, Coulomb friction as a vector in the plane."""
from __future__ import annotations

import numpy as np
import pytest

from detachwave.integrate.explicit import ContactSpec, Explicit
from detachwave.material import NeoHookean
from detachwave.mesh.generate3d import block3d

from threed_helpers import model_of

G = 1000.0                # m/s^2, a strong "gravity" so that the test is short
MU_S, MU_K = 0.6, 0.4


@pytest.fixture(scope="module")
def stiff():
    """A nearly rigid block (E = 110 MPa), so that its whole base slips together (the analytic case)."""
    return NeoHookean.from_inputs(1.1e8, 1150.0, bulk_to_shear_ratio=20.0)


def _block_on_plane(material, penalty=0.0, **spec):
    mesh = block3d(4e-3, 4e-3, 2e-3, 1e-3)
    model = model_of(mesh, material)
    contact = ContactSpec(mesh.boundary("bottom"), MU_S, MU_K, penalty_stiffness=penalty,
                          tributary=np.full(mesh.boundary("bottom").size, 1e-6), **spec)
    ig = Explicit(model, 0.5 * model.stable_time_step(0.06), contact=contact)
    ig.f_ext[:, 2] = -G * model.mass
    return mesh, model, ig


def _cm_velocity(ig, model):
    return np.average(0.5 * (ig.v + ig.vn), axis=0, weights=model.mass)


@pytest.mark.parametrize("penalty", [0.0, 2e12], ids=["kinematic", "penalty"])
def test_slip_at_an_angle_decelerates_against_the_slip(stiff, penalty):
    """Block-on-plane: |v| falls at mu_k g and the velocity keeps its direction."""
    mesh, model, ig = _block_on_plane(stiff, penalty)
    v0 = 0.5 * np.array([np.cos(0.5236), np.sin(0.5236), 0.0])
    ig.v[:] = ig.vn[:] = v0
    lowest = np.inf
    friction = []
    while ig.time < 0.8e-3:
        ig.advance_to(ig.time + 2e-5)
        lowest = min(lowest, (mesh.nodes[:, 2] + ig.u[:, 2]).min())
        friction.append(ig.tangential_force)
    v = _cm_velocity(ig, model)
    expected = np.linalg.norm(v0) - MU_K * G * ig.time
    assert np.linalg.norm(v[:2]) == pytest.approx(expected, rel=0.02)
    assert abs(np.arctan2(v[1], v[0]) - 0.5236) < 1e-2                 # elastic rocking: < 0.6 deg
    assert np.all(ig.status[ig.f_n > 0] == 2)
    # friction opposes the slip: the mean of the sampled friction forces (one step's force is
    # noisy with the penalty, whose normal force rings; its direction then moves with round-off)
    fx, fy = np.mean(friction, axis=0)
    assert abs(np.arctan2(-fy, -fx) - 0.5236) < 5e-2
    if penalty == 0.0:
        assert lowest >= -1e-12                                       # kinematic: no penetration


def test_sticks_below_static_and_follows_the_substrate(stiff):
    """A tangential push at 45 deg below mu_s M g: the block does not slide. The substrate then
    moves along +x: the block, pressed only by gravity, is dragged at mu_k g."""
    mesh, model, ig = _block_on_plane(stiff, sliding_velocity=1.0, slide_start=1.0, ramp_time=1e-5)
    top = mesh.boundary("top")
    push = 0.5 * MU_S * G * model.mass.sum() / top.size
    ig.f_ext[top, 0] = ig.f_ext[top, 1] = push / np.sqrt(2)
    ig.advance_to(0.5e-3)
    assert np.abs(_cm_velocity(ig, model)[:2]).max() < 1e-3
    assert np.all(ig.status[ig.f_n > 0] == 1)
    ig.f_ext[top, :2] = 0.0
    ig.par[3 + 6] = 1.0                                               # P_V: substrate at 1 m/s ...
    ig.par[10] = ig.time                                              # ... starting now
    v_start = _cm_velocity(ig, model)[:2].copy()
    t0 = ig.time
    ig.advance_to(t0 + 0.15e-3)
    dv = _cm_velocity(ig, model)[:2] - v_start
    assert dv[0] == pytest.approx(MU_K * G * (ig.time - t0 - 0.5e-5), rel=0.05)
    assert abs(dv[1]) < 1e-2 * dv[0]                                   # (recoil of the released push)

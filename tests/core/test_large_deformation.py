"""Rung 6: uniaxial in-plane stretch to lambda = 1.5 against the Neo-Hookean closed form."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from detachwave.integrate.explicit import Explicit, Prescribed
from detachwave.mesh.generate import block
from detachwave.model import build_model


def closed_form(material, l1):
    """Plane strain F = diag(l1, l2, 1) with sigma_yy = 0: (l2, P_xx) from the Kirchhoff stress
    tau = mu J^(-2/3) dev(b) + K J (J - 1) I written out by hand."""
    mu, K = material.shear_modulus, material.bulk_modulus

    def tau(l2):
        J = l1 * l2
        tr = (l1 * l1 + l2 * l2 + 1.0) / 3.0
        return (mu * J ** (-2 / 3) * (l1 * l1 - tr) + K * J * (J - 1),
                mu * J ** (-2 / 3) * (l2 * l2 - tr) + K * J * (J - 1))

    l2 = brentq(lambda l2: tau(l2)[1], 0.3, 1.0, xtol=1e-15, rtol=1e-15)
    return l2, tau(l2)[0] / l1                   # P_xx = tau_xx / l1 (F diagonal)


@pytest.mark.parametrize("distorted", [False, True])
def test_uniaxial_stretch_to_1p5_matches_closed_form(rubber, make_distorted_block, distorted):
    """Left edge ux = 0, right edge ux = 0.5 W (smooth step), one node uy = 0, top/bottom free;
    dynamic relaxation with mass damping to rest. P_xx = right-edge reaction / H, l2 from the
    top edge. 1e-6: the static residual after relaxation (the discrete solution of a homogeneous
    state is exact on any mesh, so there is no discretization error to allow for)."""
    W, H, h = 0.004, 0.002, 5e-4
    mesh = make_distorted_block(W, H, h, amount=0.2, seed=2) if distorted else block(W, H, h)
    model = build_model(mesh, rubber, 0.05)
    left, right = mesh.boundary("left"), mesh.boundary("right")
    corner = left[np.argmin(mesh.nodes[left, 1])]
    t_load = 2e-4
    presc = (Prescribed.of(left, 0, 0.0) + Prescribed.of([corner], 1, 0.0) +
             Prescribed.of(right, 0, 0.5 * W, kind=0, t0=0.0, t1=t_load))
    # stretching to 1.5 raises the P-wave speed little but shortens nothing: the reference step with
    # margin 0.5 stays stable
    ig = Explicit(model, 0.5 * model.stable_time_step(), presc, bulk_viscosity=(0.0, 0.0),
                  damping=1e4, damping_until=1.0)   # ~critical for the slowest mode
    ig.advance_to(t_load + 5e-3)
    l2_exact, Pxx_exact = closed_form(rubber, 1.5)
    top = mesh.boundary("top")
    l2 = (mesh.nodes[top, 1] + ig.u[top, 1]).mean() / H
    Pxx = ig.f_int[right, 0].sum() / H
    assert np.abs(ig.v).max() < 1e-6                      # at rest (measured 4e-10 m/s)
    assert l2 == pytest.approx(l2_exact, rel=1e-6)
    assert Pxx == pytest.approx(Pxx_exact, rel=1e-6)
    assert l2_exact < 0.75                                # genuinely large: J = 1.5 l2

"""The 2D Hertz half-width of an indented body, measured two ways, and the settled contact load
(shared by the Hertz tests of the cap, the full half-disk, the imported mesh and the contact
measure)."""
from __future__ import annotations

import numpy as np
from scipy.optimize import brentq


def hertz_gap(x, b, R):
    """Hertz (2D, rigid flat) separation outside the contact |x| > b (m)."""
    r = x / b
    return b * b / (2 * R) * (r * np.sqrt(r * r - 1) - np.log(r + np.sqrt(r * r - 1)))


def settled_load(setup):
    """Step to 0.2 ms before the end of the schedule, then average the contact load P' (N/m) over
    those last 0.2 ms (10 samples); the integrator is left at the end."""
    from detachwave.kernels import step as K
    ig = setup.integrator
    ig.advance_to(setup.schedule.end - 2e-4)
    fn = []
    for _ in range(10):
        ig.advance_to(ig.time + 2e-5)
        fn.append(ig.acc[K.A_FN])
    return float(np.mean(fn))


def half_widths(setup, P):
    """(Hertz b from the load P' (N/m), b from the gap of the first open node on x > 0, the last
    contact node's x) in m, from the integrator's current state."""
    ig, bottom = setup.integrator, setup.bottom
    x = setup.mesh.nodes[bottom, 0] + ig.u[bottom, 0]
    y = setup.mesh.nodes[bottom, 1] + ig.u[bottom, 1]
    on, right = ig.status > 0, x > 0
    x_last = x[on & right].max()
    k = np.argmin(np.where(~on & right, x, np.inf))
    R = setup.config.geometry.radius
    b_hertz = np.sqrt(4 * P * R / (np.pi * setup.model.material.plane_strain_modulus))
    b_gap = brentq(lambda b: hertz_gap(x[k], b, R) - y[k], 0.3 * x[k], x[k] * (1 - 1e-12))
    return b_hertz, b_gap, x_last

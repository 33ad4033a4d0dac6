"""`detachwave verify`: a few fast rungs of the verification ladder that a user can run on an
installed copy (the full ladder is the test suite). Each check returns (name, measured, expected,
relative error, tolerance)."""
from __future__ import annotations

import numpy as np

from detachwave.integrate.explicit import Explicit, Prescribed
from detachwave.material import NeoHookean, rayleigh_ratio
from detachwave.mesh.generate import block
from detachwave.model import build_model

MATERIAL = NeoHookean.from_inputs(1.1e6, 1150.0, bulk_to_shear_ratio=20.0)


def check_rayleigh_root():
    return ("c_R / c_s at K/mu = 20 (exact root)", rayleigh_ratio(20.0), 0.9522, 1e-4)


def check_patch_test():
    """Uniform F on a distorted mesh: interior nodal forces vanish."""
    mesh = block(0.01, 0.01, 1e-3)
    rng = np.random.default_rng(1)
    nodes = np.array(mesh.nodes)
    inner = np.setdiff1d(np.arange(mesh.n_nodes), np.concatenate([mesh.boundary(k) for k in
                                                                   ("top", "bottom", "left", "right")]))
    nodes[inner] += rng.uniform(-2e-4, 2e-4, (inner.size, 2))
    from detachwave.mesh.mesh import Mesh
    distorted = Mesh(nodes, mesh.elements, dict(mesh.boundaries))
    ig = Explicit(build_model(distorted, MATERIAL), 1e-7, bulk_viscosity=(0.0, 0.0))
    F = np.array([[1.2, 0.1], [-0.05, 0.9]])
    ig.u[:] = nodes @ F.T - nodes
    ig.advance_to(np.inf, max_steps=1)
    scale = MATERIAL.shear_modulus * 1e-3
    return ("patch test: max interior force / (mu h)", float(np.abs(ig.f_int[inner]).max() / scale), 0.0, 1e-9)


def check_p_wave_speed():
    """A smooth pulse in a block with u_y = 0 everywhere (exact 1D P-wave); peak arrival times."""
    h, length = 2.5e-4, 0.06
    mesh = block(length, 4 * h, h)
    model = build_model(mesh, MATERIAL)
    cp = MATERIAL.wave_speeds().longitudinal
    width = 40 * h / cp                                        # pulse duration, 40 elements long
    left, all_nodes = mesh.boundary("left"), np.arange(mesh.n_nodes)
    presc = Prescribed.of(all_nodes, 1, 0.0) + Prescribed.of(left, 0, 1e-7, kind=1, t0=0.0, t1=width)
    ig = Explicit(model, 0.9 * model.stable_time_step(0.0), presc, bulk_viscosity=(0.0, 0.0))
    row = mesh.boundary("bottom")
    stations = [row[np.argmin(np.abs(mesh.nodes[row, 0] - x))] for x in (0.02, 0.04)]
    t_end = (0.045 / cp) + width
    times, ux = [], []
    while ig.time < t_end:
        ig.advance_to(ig.time + 2 * ig.dt)
        times.append(ig.time)
        ux.append(ig.u[stations, 0].copy())
    times, ux = np.array(times), np.array(ux)
    peaks = [_peak_time(times, ux[:, k]) for k in range(2)]
    dx = mesh.nodes[stations[1], 0] - mesh.nodes[stations[0], 0]
    return ("P-wave speed (m/s), 1D pulse, h = 0.25 mm", dx / (peaks[1] - peaks[0]), cp, 0.01)


def _peak_time(t, y):
    k = int(np.argmax(y))
    y0, y1, y2 = y[k - 1], y[k], y[k + 1]
    return t[k] + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2) * (t[k + 1] - t[k])


def check_energy_drift():
    """1e4 steps of a free block with an initial velocity bump, no damping: |dE| / E."""
    mesh = block(0.01, 0.005, 2.5e-4)
    model = build_model(mesh, MATERIAL)
    ig = Explicit(model, 0.9 * model.stable_time_step(0.0), bulk_viscosity=(0.0, 0.0))
    X = mesh.nodes
    ig.v[:, 1] = 0.5 * np.exp(-((X[:, 0] - 0.005) ** 2 + (X[:, 1] - 0.0025) ** 2) / 1e-6)
    ig.vn[:] = ig.v
    ig.advance_to(np.inf, max_steps=1)
    e0 = ig.energies()["ETOTAL"]
    ig.advance_to(np.inf, max_steps=10_000)
    return ("energy drift over 1e4 steps |dE| / E0", abs(ig.energies()["ETOTAL"] - e0) / e0, 0.0, 1e-3)


CHECKS = (check_rayleigh_root, check_patch_test, check_p_wave_speed, check_energy_drift)


def run_checks() -> list[dict]:
    rows = []
    for check in CHECKS:
        name, measured, expected, tol = check()
        err = abs(measured - expected) / abs(expected) if expected else abs(measured)
        rows.append(dict(check=name, measured=measured, expected=expected, error=err, tolerance=tol,
                         passed=bool(err <= tol)))
    return rows

"""Rung 3: P, S and Rayleigh pulse speeds against c_p, c_s and the exact Rayleigh root."""
from __future__ import annotations

import numpy as np
import pytest

from detachwave.integrate.explicit import Explicit, Prescribed
from detachwave.mesh.generate import block
from detachwave.model import build_model

SAFETY = 0.9


def peak_time(t, s):
    """Time of the maximum of the sampled signal s(t), refined by a parabola through 3 samples."""
    i = int(np.argmax(s))
    y0, y1, y2 = s[i - 1], s[i], s[i + 1]
    frac = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    return t[i] + frac * (t[i + 1] - t[i])


def run_histories(ig, nodes, dof, t_end):
    """Step one step at a time, recording u[nodes, dof] (m) after each step."""
    t, rec = [0.0], [ig.u[nodes, dof].copy()]
    while ig.time < t_end:
        ig.advance_to(ig.time + ig.dt, max_steps=1)
        t.append(ig.time)
        rec.append(ig.u[nodes, dof].copy())
    return np.array(t), np.array(rec)


def bar_pulse_speed(material, h, mode, length=0.2, cells_per_pulse=20.0, stations=(0.06, 0.14)):
    """1D wave in a one-element-high strip: mode 'P' (uy = 0 everywhere, ux pulse at the left edge)
    or 'S' (ux = 0 everywhere, uy pulse). Returns (measured speed, theory) in m/s."""
    mesh = block(length, h, h)
    model = build_model(mesh, material, 0.05)
    ws = material.wave_speeds()
    c = ws.longitudinal if mode == "P" else ws.shear
    drive, fixed = (0, 1) if mode == "P" else (1, 0)
    T = cells_per_pulse * h / c                  # pulse duration: its length is cells_per_pulse elements
    every = np.arange(mesh.n_nodes)
    presc = (Prescribed.of(every, fixed, 0.0) +
             Prescribed.of(mesh.boundary("left"), drive, 1e-4 * h, kind=1, t0=0.0, t1=T))
    ig = Explicit(model, SAFETY * model.stable_time_step(), presc, bulk_viscosity=(0.0, 0.0))
    bottom = mesh.boundary("bottom")
    idx = [bottom[np.argmin(np.abs(mesh.nodes[bottom, 0] - s))] for s in stations]
    x = mesh.nodes[idx, 0]
    t, u = run_histories(ig, idx, drive, T + x[1] / c + 0.5 * T)
    t1, t2 = peak_time(t, u[:, 0]), peak_time(t, u[:, 1])
    return (x[1] - x[0]) / (t2 - t1), c


@pytest.mark.parametrize("mode", ["P", "S"])
def test_bar_pulse_speed_within_one_percent(rubber, mode):
    # 20 elements per pulse: lumped-mass central-difference dispersion ~ (k h)^2 / 24 ~ 0.4 %
    measured, theory = bar_pulse_speed(rubber, 5e-4, mode)
    assert measured == pytest.approx(theory, rel=0.01)


def test_bar_pulse_speed_converges_under_refinement(rubber):
    # the pulse is fixed in physical length (5 mm); refining h shrinks the dispersion error ~ h^2
    hs = np.array([5e-4, 2.5e-4, 1.25e-4])
    errs = []
    for h in hs:
        measured, theory = bar_pulse_speed(rubber, h, "S", length=0.08, cells_per_pulse=5e-3 / h,
                                           stations=(0.02, 0.05))
        errs.append(abs(measured / theory - 1))
    rate = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert errs[0] > errs[1] > errs[2]
    assert rate > 1.5                        # second order in space (loosely)


def rayleigh_pulse_speed(material, h, width=0.12, depth=0.06, stations=(0.03, 0.09), cells_per_pulse=20,
                         damping_ratio=0.0, bulk_viscosity=(0.0, 0.0)):
    """Vertical raised-cosine displacement pulse on the top surface at x = 0 (symmetry plane: ux = 0
    on the left edge), peak arrival of uy at two surface stations. Returns (measured, c_R) (m/s).
    ``damping_ratio``: the solver's mesh damping (ratio at the mesh's top frequency)."""
    mesh = block(width, depth, h)
    model = build_model(mesh, material, 0.05)
    ws = material.wave_speeds()
    T = cells_per_pulse * h / ws.rayleigh
    top = mesh.boundary("top")
    source = top[np.argmin(mesh.nodes[top, 0])]
    presc = (Prescribed.of(mesh.boundary("left"), 0, 0.0) + Prescribed.of(mesh.boundary("bottom"), 1, 0.0) +
             Prescribed.of([source], 1, -1e-3 * h, kind=1, t0=0.0, t1=T))
    beta = damping_ratio * model.length.min() / model.dilatational_speed
    ig = Explicit(model, SAFETY * model.stable_time_step(bulk_viscosity[0], beta), presc,
                  bulk_viscosity=bulk_viscosity, stiffness_damping_time=beta)
    idx = [top[np.argmin(np.abs(mesh.nodes[top, 0] - s))] for s in stations]
    x = mesh.nodes[idx, 0]
    t, u = run_histories(ig, idx, 1, x[1] / ws.rayleigh + 1.5 * T)
    t1, t2 = peak_time(t, -u[:, 0]), peak_time(t, -u[:, 1])     # the downward Rayleigh pulse
    return (x[1] - x[0]) / (t2 - t1), ws.rayleigh


def test_rayleigh_pulse_speed_within_one_percent(rubber):
    # A 20-element pulse (10 mm) measured between 3 and 9 pulse lengths from the source. Closer in,
    # the surface S-wave arrival (only 5 % ahead of c_R) overlaps the pulse and pulls the near peak
    # early (-2 % at 1-2 pulse lengths, measured); farther out the discrete dispersion of the pulse
    # grows. Before any reflection: the bottom-reflected S wave reaches x2 = 90 mm at
    # sqrt(90^2 + 120^2)/c_s = 1.58x the Rayleigh arrival; the right edge is 3 pulse lengths beyond x2.
    measured, theory = rayleigh_pulse_speed(rubber, 5e-4)
    assert measured == pytest.approx(theory, rel=0.01)


def test_mesh_damping_does_not_change_the_rayleigh_speed(rubber):
    """The cure of contact flicker (mesh damping ratio 0.2, the default, with the default bulk
    viscosity) leaves the surface-wave speed within 1 % of c_R and within 0.5 % of the undamped
    measurement: at the pulse's wavelength (20 elements) its damping ratio is ~pi 0.2 / 20 x c_R/c_p."""
    plain, theory = rayleigh_pulse_speed(rubber, 5e-4)
    damped, _ = rayleigh_pulse_speed(rubber, 5e-4, damping_ratio=0.2, bulk_viscosity=(0.06, 1.2))
    assert damped == pytest.approx(theory, rel=0.01)
    assert damped == pytest.approx(plain, rel=0.005)

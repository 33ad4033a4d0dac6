"""The time step re-evaluated from the deformed mesh (solver.adaptive_time_step,
kernels/stable_step.py): the pass against the closed form of the length formula, bit identity
when nothing shrinks, the energy balance with a varying step, and an 8 m/s blow-up that the
re-evaluated step removes."""
import numpy as np
import pytest

import detachwave as dw
from detachwave.errors import SimulationUnstable
from detachwave.kernels.stable_step import DeformedStableStep
from detachwave.run.procedure import Run, run_loop
from detachwave.run.recorder import open_result
from detachwave.run.setup import build

H = 1.0e-3          # m, element size of the single-element cases
CD, B1, TD = 60.0, 0.06, 2.0e-7      # m/s, 1, s
OMEGA2 = 3.0e12     # 1/s^2, a springs' bound


def closed_form(length):
    """dt = 2 / sqrt((2 / dt_el)^2 + OMEGA2), dt_el = L / c_d (sqrt(1 + xi^2) - xi), xi = b1 + t_d c_d / L."""
    xi = B1 + TD * CD / length
    dt_el = length / CD * (np.sqrt(1 + xi * xi) - xi)
    return 2.0 / np.sqrt((2.0 / dt_el) ** 2 + OMEGA2)


def q4_square():
    return H * np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]), np.array([[0, 1, 2, 3]])


def h8_cube():
    X = H * np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
    return X, np.arange(8)[None, :]


@pytest.mark.parametrize("gamma", [0.0, 0.5, 1.5])
def test_q4_sheared_element(gamma):
    # simple shear x += gamma y: the area stays H^2, the longest diagonal is H sqrt((1 + gamma)^2 + 1)
    X, el = q4_square()
    u = np.zeros_like(X)
    u[:, 0] = gamma * X[:, 1]
    d = DeformedStableStep(X, el, CD, B1, TD, OMEGA2)
    length = H / np.sqrt((1 + gamma) ** 2 + 1)
    assert d.min_length(u) == pytest.approx(length, rel=1e-13)
    assert d(u) == pytest.approx(closed_form(length), rel=1e-13)


@pytest.mark.parametrize("stretch", [1.0, 0.6, 0.2])
def test_q4_compressed_element(stretch):
    # y -> stretch y: area stretch H^2, diagonals H sqrt(1 + stretch^2)
    X, el = q4_square()
    u = np.zeros_like(X)
    u[:, 1] = (stretch - 1) * X[:, 1]
    d = DeformedStableStep(X, el, CD, B1, TD, OMEGA2)
    length = stretch * H / np.sqrt(1 + stretch ** 2)
    assert d(u) == pytest.approx(closed_form(length), rel=1e-13)


@pytest.mark.parametrize("gamma, stretch", [(0.0, 1.0), (0.7, 1.0), (0.0, 0.3), (1.2, 0.5)])
def test_h8_sheared_and_compressed_element(gamma, stretch):
    # affine x = F X, F = [[1, 0, gamma], [0, 1, 0], [0, 0, stretch]]: B_a = F^-T B0_a and
    # sum_a B0_a B0_a^T = I / (2 H^2) for the cube, so L = 1 / sqrt(2 B:B) = H / |F^-1|_F
    X, el = h8_cube()
    F = np.array([[1.0, 0.0, gamma], [0.0, 1.0, 0.0], [0.0, 0.0, stretch]])
    u = X @ F.T - X
    d = DeformedStableStep(X, el, CD, B1, TD, OMEGA2)
    length = H / np.linalg.norm(np.linalg.inv(F))
    assert d.min_length(u) == pytest.approx(length, rel=1e-12)
    assert d(u) == pytest.approx(closed_form(length), rel=1e-12)


def test_inverted_element_has_zero_step():
    X, el = q4_square()
    u = np.zeros_like(X)
    u[2:, 1] = -2 * H                     # the top edge pushed below the bottom one
    assert DeformedStableStep(X, el, CD, B1, TD)(u) == 0.0


def test_undeformed_step_is_the_setup_step():
    # on the undeformed mesh the pass gives min(stable, penalty_step) of the setup (springs included)
    s = build(dw.load_config(overrides=SMALL))
    assert s.integrator.current_stable_step() == pytest.approx(min(s.stable_step, s.penalty_step), rel=1e-12)


SMALL = ["geometry.element_size_contact=4e-4", "loading.indentation_time=4e-4", "loading.hold_time=2e-4",
         "loading.sliding_time=3e-4", "output.frame_interval=2e-6"]


def _run(overrides, tmp_path, name):
    s = build(dw.load_config(overrides=overrides))
    s.integrator.serial = True
    (tmp_path / name).mkdir()
    run = Run(s, tmp_path / name)
    termination = run_loop(run)
    run.finish(termination)
    return s.integrator, open_result(tmp_path / name / "result.nc"), termination


def test_no_shrink_is_bit_identical_to_the_fixed_step(tmp_path):
    # the automatic step is safety x the undeformed stable step, so any shortening of the critical
    # element shrinks it (SMALL: to 0.92 dt0). With a given step of 0.7 x the automatic one the
    # deformed step (>= 0.9 x 0.92 stable) never falls below it: adaptive on must change no bit.
    s = build(dw.load_config(overrides=SMALL))
    dt = 0.7 * s.integrator.dt
    base = SMALL + [f"solver.time_step={dt!r}"]
    ig_on, ds_on, t_on = _run(base + ["solver.adaptive_time_step=true"], tmp_path, "on")
    ig_off, ds_off, t_off = _run(base + ["solver.adaptive_time_step=false"], tmp_path, "off")
    assert t_on == t_off == "completed"
    assert np.all(ds_on.frame_time_step.values == dt) and ds_on.attrs["min_time_step"] == dt
    assert np.array_equal(ig_on.u, ig_off.u) and np.array_equal(ig_on.v, ig_off.v)
    assert ig_on.steps == ig_off.steps


def test_default_step_follows_the_deformed_mesh(tmp_path):
    # SMALL with the automatic step: the indentation shortens the contact elements, the step
    # follows safety x the deformed stable step, recorded per frame, and the balance still closes
    ig, ds, termination = _run(SMALL, tmp_path, "auto")
    assert termination == "completed"
    dt0, steps = ds.attrs["time_step"], ds.frame_time_step.values
    assert steps[0] == dt0 and steps.max() == dt0 and 0.5 * dt0 < steps.min() < dt0
    assert ds.attrs["min_time_step"] == steps.min()
    assert float(abs(ds.ETOTAL).max()) < 0.01 * float(abs(ds.ALLWK).max())


def test_energy_balance_with_a_varying_step(tmp_path):
    # the step alternated between dt0 and 0.45 dt0 frame by frame: the central-difference update
    # and its energy booking (dt_avg, dt_prev) must close the balance as well as the fixed step
    def balance(vary):
        s = build(dw.load_config(overrides=SMALL + ["solver.adaptive_time_step=false"]))
        ig = s.integrator
        ig.serial = True
        dt0, worst, wk, k, dts = ig.dt, 0.0, 0.0, 0, set()
        while ig.time < s.schedule.end * (1 - 1e-12):
            if vary:
                ig.set_time_step(dt0 * (0.45 if k % 2 else 1.0))
            dts.add(ig.dt)
            assert ig.advance_to(ig.time + 2.5 * dt0) > 0
            e = ig.energies()
            worst, wk, k = max(worst, abs(e["ETOTAL"])), max(wk, abs(e["ALLWK"])), k + 1
        return worst / wk, len(dts)
    fixed, n_fixed = balance(False)
    varied, n_varied = balance(True)
    assert n_fixed == 1 and n_varied == 2
    assert varied < 0.01                       # the solver's 1 % budget
    assert varied < 2.0 * fixed + 1e-4         # no worse than the fixed step's O(dt^2) error, beyond noise


BLOWUP = ["material.youngs_modulus=0.3e6", "contact.static_friction=3.0", "contact.kinetic_friction=2.0",
          "loading.indentation_depth=2.0e-3", "loading.sliding_velocity=8.0",
          "geometry.element_size_contact=1.5e-4", "loading.sliding_time=1.0e-3"]


def test_8ms_blowup_is_removed_by_the_adaptive_step(tmp_path):
    # docs/regime-map.md: the smallest unstable point of the map (E = 0.3 MPa, (3, 2), 2 mm, 8 m/s,
    # h = 0.15 mm) blows up ~0.5 ms after the slide start with the step of the undeformed mesh
    # (~10 s here once compiled: not marked slow)
    c = dw.load_config(overrides=BLOWUP + ["solver.adaptive_time_step=false"])
    with pytest.raises(SimulationUnstable, match="unstable"):
        dw.simulate(c, tmp_path / "fixed", progress=False, analyze=False)
    fixed = open_result(tmp_path / "fixed" / "result.nc")
    assert fixed.attrs["termination"].startswith("unstable")
    ds = dw.simulate(dw.load_config(overrides=BLOWUP), tmp_path / "adaptive", progress=False, analyze=False)
    assert ds.attrs["termination"] == "completed"
    assert ds.attrs["min_time_step"] < 0.6 * ds.attrs["time_step"]          # the step did shrink
    assert float(ds.frame_time_step.min()) == ds.attrs["min_time_step"]
    assert float(abs(ds.ETOTAL).max()) < 0.01 * float(abs(ds.ALLWK).max())


def test_step_below_the_floor_stops_the_run(tmp_path, monkeypatch):
    # SMALL's step falls to ~0.92 dt0 during the indentation: a floor at 0.95 dt0 must stop it
    # with the instability message, keeping the frames recorded before
    monkeypatch.setattr(Run, "MIN_STEP_FRACTION", 0.95)
    ig, ds, termination = _run(SMALL, tmp_path, "floor")
    assert termination.startswith("unstable: the stable step of the deformed mesh fell to")
    assert ds.sizes["time"] > 1 and float(ds.time[-1]) < ds.attrs["sliding_start_time"] + 3e-4
    assert ds.attrs["termination"] == termination
    assert ds.attrs["min_time_step"] >= 0.95 * ds.attrs["time_step"]

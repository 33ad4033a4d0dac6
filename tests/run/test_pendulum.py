"""The pendulum pass (loading.mode = "pendulum", run/pendulum.py, kernels/pendulum.py), each check
against a truth the solver does not compute:

* no contact: the arm with the (nearly rigid, light) sample is a compound pendulum; its period at
  a large angle against 4 sqrt(I / (m g l_c)) K(k^2), k = sin(theta_0 / 2) (scipy's ellipk takes
  the parameter m = k^2), its energy constant;
* with contact: the arm's loss of kinetic + potential energy (from its angle and angular velocity)
  against what the sample took from it (friction + viscous dissipation + the elastic energy left
  + its own kinetic energy change, from the element and contact kernels), within 1 %;
* a heavy arm tends to the constant-speed model: the sample's speed tends to the free arm's speed
  (the closed form of the energy, V at the lowest point) as 1 / I;
* the arm's state travels with the integrator's state (checkpoints), and the two-step path does not
  read the arm's arrays.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import detachwave as dw

# a light, soft, coarse block far above the glass: the cheapest body that rides the arm
FREE = ["loading.mode=pendulum", "geometry.kind=block", "geometry.width=0.02", "geometry.height=0.01",
        "geometry.element_size_contact=0.005", "geometry.element_size_far=0.005", "material.youngs_modulus=1e4",
        "contact.self_contact=false", "loading.arm_mass=500", "loading.pendulum_interference=-0.01",
        "output.frame_interval=2e-3", "output.kymograph_spacing=1e-3"]
# a cap of the paper's half-disk (R = 20 mm) on a 0.63 m arm, 50 um interference, 5 m/s
PASS = ["loading.mode=pendulum", "geometry.kind=half_disk_cap", "geometry.width=0.012", "geometry.height=0.004",
        "geometry.element_size_contact=2e-4", "geometry.element_size_far=1e-3", "geometry.fine_zone_width=0.01",
        "loading.pendulum_interference=5e-5", "loading.pendulum_speed=5.0",
        "output.frame_interval=1e-5", "output.kymograph_spacing=2e-4"]


def _run(tmp_path, name, overrides):
    return dw.simulate(dw.load_config(overrides=overrides), tmp_path / name, progress=False, analyze=False)


def _zero_crossings(t, theta):
    i = np.flatnonzero(np.sign(theta[1:]) != np.sign(theta[:-1]))
    return t[i] - theta[i] * (t[i + 1] - t[i]) / (theta[i + 1] - theta[i])


def test_free_arm_is_a_pendulum_period_and_energy_at_a_large_angle(tmp_path):
    from scipy.special import ellipk
    theta0 = 1.0                                            # rad, released at rest: sin^2(theta0/2) = 0.23
    ds = _run(tmp_path, "free", FREE + [f"loading.pendulum_release_angle={theta0}",
                                        f"loading.pendulum_start_angle={theta0}", "loading.pendulum_time=1.45"])
    assert ds.attrs["termination"] == "completed"
    assert float(ds.normal_force.max()) == 0.0              # never touched
    inertia, mgl = ds.attrs["arm_free_inertia"], ds.attrs["arm_gravity_moment"]
    period = 4.0 * math.sqrt(inertia / mgl) * ellipk(math.sin(theta0 / 2) ** 2)
    small = 2 * math.pi * math.sqrt(inertia / mgl)
    assert period / small - 1 > 0.05                        # the large-angle correction (6.6 %) is what is tested
    down, up = _zero_crossings(ds.time.values, ds.arm_angle.values)[:2]   # at T/4 and 3T/4
    assert 2 * (up - down) == pytest.approx(period, rel=1e-3)
    assert down == pytest.approx(period / 4, rel=1e-3)
    # the energy of arm + sample (kinetic, potential, elastic, and the little the mesh damping took)
    e = ds.arm_energy.values + ds.ALLKE.values + ds.ALLIE.values + ds.ALLVD.values
    assert np.abs(e - e[0]).max() < 1e-4 * e[0]
    assert e[0] == pytest.approx(mgl * (1 - math.cos(theta0)), rel=1e-6)      # released at rest
    # the swing's extremes: back to theta0 at T/2 (no loss)
    assert ds.arm_angle.values.max() == pytest.approx(theta0, rel=1e-4)


def test_arm_energy_loss_is_what_the_sample_dissipated_and_kept(tmp_path):
    # penalty contact (a conservative normal force once the sample has left) and half the usual step:
    # the balance's residual, the one-sided spring's discretization, falls as dt^2 (1.6 %, 0.34 %,
    # 0.095 % at safety factors 0.9, 0.45, 0.225)
    ds = _run(tmp_path, "pass", PASS + ["contact.enforcement=penalty", "loading.arm_mass=1.0",
                                        "solver.safety_factor=0.45"])
    assert ds.attrs["termination"] == "completed"
    g = {k: ds[k].values for k in ("arm_energy", "ALLFD", "ALLVD", "ALLIE", "ALLKE", "normal_force",
                                    "contact_length", "sample_speed")}
    assert g["normal_force"].max() > 50.0 and g["normal_force"][-1] == 0.0 and g["contact_length"][-1] == 0.0
    loss = g["arm_energy"][0] - g["arm_energy"][-1]
    taken = g["ALLFD"][-1] + g["ALLVD"][-1] + g["ALLIE"][-1] + (g["ALLKE"][-1] - g["ALLKE"][0])
    assert loss > 0.05 * g["arm_energy"][0]                 # a real loss: > 5 % of the arm's energy
    assert taken == pytest.approx(loss, rel=0.01)
    assert g["sample_speed"][-1] < 0.97 * 5.0               # the speed loss comes out of the physics
    # the kymograph follows the sample (as a video does): the patch stays within ~1 mm of x = 0 (the
    # rotated disk's lowest point and the stick-slip of the patch) while the glass travels 23 mm under it
    c, x = ds.contact.values, ds.x.values
    on = c.sum(axis=1) > 2
    centre = (c[on] * x).sum(axis=1) / c[on].sum(axis=1)
    travel = np.ptp(ds.substrate_displacement.values)
    assert travel > 0.02 and np.abs(centre).max() < 2.0e-3


def test_heavy_arm_tends_to_the_constant_speed_model(tmp_path):
    """The sample's speed against the free arm's (omega_free(theta)^2 = omega_b^2 - 2 m g l_c
    (1 - cos theta) / I_free, omega_b = V / L): the gap falls as 1 / arm_mass and vanishes."""
    gaps = []
    for mass in (1e2, 1e3):
        ds = _run(tmp_path, f"m{mass:g}", PASS + [f"loading.arm_mass={mass}"])
        assert ds.attrs["termination"] == "completed"
        theta, speed = ds.arm_angle.values, ds.sample_speed.values
        L, V = 0.63, 5.0
        free = L * np.sqrt((V / L) ** 2 - 2 * ds.attrs["arm_gravity_moment"] * (1 - np.cos(theta))
                           / ds.attrs["arm_free_inertia"])
        gaps.append(np.abs(speed - free).max() / V)
        bottom = int(np.argmin(np.abs(theta)))
        assert speed[bottom] == pytest.approx(V, rel=2 * gaps[-1] + 1e-6)
    assert gaps[1] < 2e-3                                   # 0.1 % of V with the heavier arm
    assert gaps[0] / gaps[1] == pytest.approx(10.0, rel=0.25)   # ~ 1 / I


def test_arm_state_resumes_bit_identical():
    from detachwave.run.setup import build
    config = dw.load_config(overrides=FREE + ["loading.pendulum_release_angle=0.5", "loading.pendulum_start_angle=0.5",
                                              "loading.pendulum_time=0.1"])
    one = build(config)
    one.integrator.advance_to(0.02)
    state = {k: np.array(v, copy=True) for k, v in one.integrator.state_arrays().items()}
    one.integrator.advance_to(0.04)
    two = build(config)
    two.integrator.load_state(state)
    two.integrator.advance_to(0.04)
    assert one.integrator.arm[0] > -0.5 + 0.005              # it swung
    np.testing.assert_array_equal(two.integrator.arm, one.integrator.arm)
    np.testing.assert_array_equal(two.integrator.u, one.integrator.u)


def test_two_step_does_not_read_the_arm():
    """With no anchor on an arm (the two-step procedure) the arm's arrays are never read: NaN
    there leaves the state bit-identical."""
    from detachwave.run.setup import build
    overrides = ["geometry.kind=block", "geometry.width=0.01", "geometry.height=0.004",
                 "geometry.element_size_contact=1e-3", "geometry.element_size_far=1e-3",
                 "loading.indentation_time=2e-4", "loading.hold_time=1e-4", "loading.sliding_time=2e-4"]
    config = dw.load_config(overrides=overrides)
    runs = []
    for fill in (0.0, np.nan):
        s = build(config)
        assert s.arm is None and s.integrator.arm_nodes.size == 0
        s.integrator.arm[:] = fill
        s.integrator.apar[:] = fill
        s.integrator.advance_to(s.schedule.end)
        runs.append(s.integrator)
    assert np.isfinite(runs[1].u).all()
    for name in ("u", "v", "acc", "f_n"):
        np.testing.assert_array_equal(getattr(runs[1], name), getattr(runs[0], name), err_msg=name)


def test_pendulum_input_errors_name_the_key():
    from detachwave.errors import UserInputError
    from detachwave.run.setup import build
    with pytest.raises(UserInputError, match="pendulum_interference"):
        build(dw.load_config(overrides=FREE))               # no contact and no start angle
    with pytest.raises(UserInputError, match="pendulum_speed"):
        build(dw.load_config(overrides=PASS + ["loading.pendulum_speed=0"]))
    with pytest.raises(UserInputError, match="pendulum_speed"):
        build(dw.load_config(overrides=FREE + ["loading.pendulum_start_angle=1.0", "loading.pendulum_speed=0.5"]))
    with pytest.raises(UserInputError, match="mode"):
        dw.load_config(overrides=PASS + ["loading.normal_force=10"])


def test_pass_in_3d_closes_the_arm_energy_balance(tmp_path):
    """The hemisphere's cap on the arm (rotation about y): the same balance within 1 %."""
    ds = _run(tmp_path, "pass3d", [
        "loading.mode=pendulum", "geometry.kind=hemisphere_cap", "geometry.width=0.008", "geometry.height=0.002",
        "geometry.element_size_contact=5e-4", "geometry.element_size_far=1e-3", "geometry.fine_zone_width=0.006",
        "loading.arm_mass=0.05", "loading.pendulum_interference=1e-4", "contact.enforcement=penalty",
        "solver.safety_factor=0.45", "loading.pendulum_speed=5.0", "output.frame_interval=1e-5",
        "output.kymograph_spacing=5e-4", "output.contact_map_interval=0"])
    assert ds.attrs["termination"] == "completed" and ds.attrs["dimension"] == 3
    assert ds.arm_energy.attrs["units"] == "J" and ds.sample_speed.attrs["units"] == "m s-1"
    g = {k: ds[k].values for k in ("arm_energy", "ALLFD", "ALLVD", "ALLIE", "ALLKE", "normal_force")}
    assert g["normal_force"].max() > 0.5 and g["normal_force"][-1] == 0.0
    loss = g["arm_energy"][0] - g["arm_energy"][-1]
    taken = g["ALLFD"][-1] + g["ALLVD"][-1] + g["ALLIE"][-1] + (g["ALLKE"][-1] - g["ALLKE"][0])
    assert loss > 0.02 * g["arm_energy"][0]
    assert taken == pytest.approx(loss, rel=0.01)


def test_shipped_demo_configs_and_the_estimate():
    """configs/pendulum*.toml are pendulum passes of the paper's arm; the cost estimate's schedule
    (the touch of an ideal circle of geometry.radius) agrees with the run's (bisection on the mesh)."""
    import subprocess
    import sys
    from pathlib import Path

    from detachwave.run.demo import pendulum_demo_base
    from detachwave.run.setup import build, schedule_of
    for three_d in (False, True):
        config = dw.load_config(base=pendulum_demo_base(quick=True, three_d=three_d))
        assert config.loading.mode == "pendulum" and config.loading.arm_length == 0.63
        assert config.geometry.dimension == (3 if three_d else 2)
    config = dw.load_config(base=pendulum_demo_base(quick=True))
    setup = build(config)
    estimated = schedule_of(config)
    assert estimated.end == pytest.approx(setup.schedule.end, rel=0.01)
    assert estimated.slide_start == pytest.approx(setup.schedule.slide_start, rel=0.05)
    # the touch angle of the mesh against the ideal circle's: (L - R)(1 - cos theta) = d
    L, R, d = 0.63, config.geometry.radius, config.loading.pendulum_interference
    assert setup.arm.theta_touch == pytest.approx(-math.acos(1 - d / (L - R)), rel=0.02)
    exe = Path(sys.executable).with_name("detachwave")
    if exe.exists():
        out = subprocess.run([str(exe), "demo", "--pendulum", "--quick", "--dry-run"], capture_output=True, text=True,
                             timeout=120)
        assert out.returncode == 0, out.stderr
        assert "Q4 elements" in out.stdout


def test_bottom_pressure_separates_the_touching_part_from_the_patch():
    """A patch |x| <= 1 mm with a 0.4 mm fold open inside it, 50 N/m on the touching 1.6 mm:
    50 / 1.6e-3 = 31.25 kPa over the touching part, 50 / 2e-3 = 25 kPa over the patch (its width
    from the kymograph's points, within one point spacing)."""
    import xarray as xr

    from detachwave.run.pendulum import bottom_pressure
    t = np.arange(0.0, 2e-3, 1e-5)
    dx = 2.5e-5
    x = np.arange(-3e-3, 3e-3 + dx / 2, dx)
    row = ((np.abs(x) <= 1e-3) & ~((x > 0.2e-3) & (x < 0.6e-3))).astype(float)
    ds = xr.Dataset({"contact": (("time", "x"), np.tile(row, (t.size, 1))),
                     "normal_force": ("time", np.full(t.size, 50.0)),
                     "contact_length": ("time", np.full(t.size, 1.6e-3))},
                    coords={"time": t, "x": x}, attrs={"pendulum_bottom_time": 1e-3, "dimension": 2})
    b = bottom_pressure(ds)
    assert b["pressure_touching"] == pytest.approx(50 / 1.6e-3, rel=1e-12)
    assert b["patch"] == pytest.approx(2e-3, abs=dx)
    assert b["pressure_patch"] == pytest.approx(25e3, rel=dx / 2e-3)
    ds.attrs["dimension"] = 3
    ds["contact_area"] = ("time", np.full(t.size, 2.0e-6))
    b3 = bottom_pressure(ds)
    assert b3["patch"] == pytest.approx(np.pi * 1e-6, rel=2 * dx / 2e-3)    # the disk of that diameter
    assert b3["pressure_touching"] == pytest.approx(50 / 2.0e-6, rel=1e-12)

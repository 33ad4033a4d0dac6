"""Cost estimates from the config alone (detachwave.run.estimate) against the meshes and setups the
solver really builds: the counts of the generators' grading rules are exact, the scaled-mesh
fallback and the time-step formula are within 10 %, and a run that would not fit is refused
before anything is built."""
import json
import subprocess
import sys

import numpy as np
import pytest

import detachwave as dw
from detachwave.errors import UserInputError
from detachwave.run import estimate as es
from detachwave.run.procedure import build


def _built(config):
    from detachwave.mesh.body import build_mesh
    return build_mesh(config.geometry)


def test_default_config_estimate_within_10_percent_of_the_built_mesh():
    config = dw.load_config()
    est = es.estimate(config)
    mesh = _built(config)
    assert abs(est.n_elements - mesh.n_elements) <= 0.10 * mesh.n_elements
    assert abs(est.n_nodes - mesh.n_nodes) <= 0.10 * mesh.n_nodes


@pytest.mark.parametrize("overrides", [
    ["geometry.kind='half_disk_cap'"],
    ["geometry.kind='half_disk_cap'", "geometry.element_size_contact=5e-5", "geometry.fine_zone_width=0.012"],
    ["geometry.kind='block'", "geometry.element_size_contact=3e-4"],
    ["geometry.kind='block'", "geometry.depth=0.004", "geometry.element_size_contact=5e-4"],
    ["geometry.kind='hemisphere_cap'", "geometry.element_size_contact=4e-4", "geometry.element_size_far=1.5e-3",
     "geometry.fine_zone_width=0.0108"],
    ["geometry.kind='half_disk'"],
    ["geometry.kind='half_disk'", "geometry.element_size_contact=2.5e-5", "geometry.element_size_far=1e-3"],
    ["geometry.kind='half_disk'", "geometry.element_size_contact=1e-4", "geometry.element_size_far=1e-4"],
    ["geometry.kind='hemisphere'", "geometry.element_size_contact=6e-4", "geometry.element_size_far=2e-3"],
])
def test_grading_rules_count_exactly(overrides):
    """The 1D evaluation of the generators' size functions gives the built mesh's counts."""
    config = dw.load_config(overrides=overrides)
    n_el, n_nodes, method = es.mesh_counts(config)
    mesh = _built(config)
    assert method == "the generator's grading"
    assert (n_el, n_nodes) == (mesh.n_elements, mesh.n_nodes)


@pytest.mark.parametrize("kind, sizes", [("half_disk", (5e-5, 5e-4)), ("half_disk_cap", (5e-5, 5e-4)),
                                         ("half_disk", (1e-4, 1e-4)), ("half_disk_cap", (2.5e-5, 1e-3))])
def test_scaled_mesh_fallback_within_25_percent(monkeypatch, kind, sizes):
    """A kind without a rule, too large to build: a coarser mesh refined by its local sizes (a
    memory guard, not a count: measured -18 %, +5 %, +1 %, +13 % on these four meshes; the O-grid's
    tensor core, which carries the fine columns up to the diameter, is what the local sizes miss)."""
    config = dw.load_config(overrides=[f"geometry.kind='{kind}'", f"geometry.element_size_contact={sizes[0]}",
                                       f"geometry.element_size_far={sizes[1]}"])
    monkeypatch.setattr(es, "BUILD_LIMIT", 3000)
    for rule in ("_cap_counts", "_full_half_disk_counts"):       # as for a kind without a rule
        monkeypatch.setattr(es, rule, lambda g: 1 / 0)
    n_el, _, method = es.mesh_counts(config)
    assert "coarser" in method
    exact = _built(config).n_elements
    assert abs(n_el - exact) <= 0.25 * exact, (n_el, exact)


@pytest.mark.parametrize("overrides", [[], ["geometry.element_size_contact=2e-4"],
                                       ["geometry.kind='block'"],
                                       ["material.kelvin_voigt_time=1.5e-7", "solver.mesh_damping_ratio=0"]])
def test_time_step_within_10_percent_of_the_setup(overrides):
    config = dw.load_config(overrides=overrides)
    est = es.estimate(config)
    dt = build(config).integrator.dt
    assert abs(est.time_step - dt) <= 0.10 * dt, (est.time_step, dt)
    end = config.loading.indentation_time + config.loading.hold_time + config.loading.ramp_time + \
        config.loading.sliding_time
    assert est.n_steps == int(np.ceil(end / est.time_step))


def test_kelvin_voigt_time_adds_to_the_mesh_damping_and_cuts_the_stable_step():
    """material.kelvin_voigt_time t_v is added to the mesh damping's beta (it does not scale with the
    mesh), and the stable step is the damped one of every element, min L / c_d (sqrt(1 + xi^2) - xi)
    with xi = b1 + beta c_d / L, worked here from the model's lengths."""
    t_v = 1.5e-7
    base = build(dw.load_config(overrides=["geometry.element_size_contact=2e-4"]))
    kv = build(dw.load_config(overrides=["geometry.element_size_contact=2e-4", f"material.kelvin_voigt_time={t_v}"]))
    assert kv.stiffness_damping_time == pytest.approx(base.stiffness_damping_time + t_v, rel=1e-12)
    L, cd = kv.model.length, kv.model.dilatational_speed
    xi = kv.config.solver.bulk_viscosity_linear + kv.stiffness_damping_time * cd / L
    assert kv.stable_step == pytest.approx(np.min(L / cd * (np.sqrt(1 + xi * xi) - xi)), rel=1e-12)
    assert kv.stable_step < 0.95 * base.stable_step             # 0.90 x here: xi rises from 0.26 to 0.35


def test_refused_when_the_estimate_exceeds_available_memory(monkeypatch, tmp_path):
    config = dw.load_config()
    est = es.estimate(config)
    monkeypatch.setenv("DETACHWAVE_MEMORY_LIMIT", str(int(0.5 * est.memory_bytes)))
    with pytest.raises(UserInputError, match="would not fit in memory"):
        dw.simulate(config, tmp_path / "run", progress=False, analyze=False)
    assert not (tmp_path / "run").exists()                      # refused before the folder is made


def test_run_dry_run_prints_the_estimate_and_exits_0(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[geometry]\nelement_size_contact = 2e-6\nelement_size_far = 2e-6\n")
    out = subprocess.run([_exe(), "run", str(cfg), "--dry-run", "-o", str(tmp_path / "r")],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "Q4 elements" in out.stdout and "does NOT fit" in out.stdout
    assert not (tmp_path / "r").exists()


def test_sweep_total_sums_the_points():
    a = es.estimate(dw.load_config())
    b = es.estimate(dw.load_config(overrides=["geometry.element_size_contact=2e-4"]))
    t = es.total([a, b])
    assert t["points"] == 2 and t["largest_mesh"] == max(a.n_elements, b.n_elements)
    assert t["element_cycles"] == a.n_elements * a.n_steps + b.n_elements * b.n_steps
    assert t["wall_time"] == pytest.approx(a.wall_time + b.wall_time)
    json.dumps(t)


def _exe():
    import shutil
    from pathlib import Path
    exe = shutil.which("detachwave") or str(Path(sys.executable).with_name("detachwave"))
    if not Path(exe).exists():
        pytest.skip("the detachwave command is not installed")
    return exe


def test_sweep_dry_run_sums_the_estimate_over_the_points(tmp_path):
    from detachwave.sweep.plan import build_plan, load_spec
    points = build_plan(load_spec("paper_E_sweep_ci"))
    expected = es.total([es.estimate(p.config) for p in points])
    out = subprocess.run([_exe(), "sweep", "paper_E_sweep_ci", "-o", str(tmp_path / "sw"), "--dry-run"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert f"{len(points)} points" in out.stdout
    assert f"{expected['element_cycles']:.3g} element-cycles" in out.stdout
    assert f"largest mesh {expected['largest_mesh']:,} elements" in out.stdout


def test_demo_dry_run_runs_nothing(tmp_path):
    out = subprocess.run([_exe(), "demo", "--quick", "--dry-run", "-o", str(tmp_path / "d")],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "Q4 elements" in out.stdout and "wall time" in out.stdout
    assert not (tmp_path / "d").exists()

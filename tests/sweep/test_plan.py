"""Sweep files: validation before anything runs, stable point ids, the plan table."""
from __future__ import annotations

import pandas as pd
import pytest

from detachwave.errors import UserInputError
from detachwave.sweep import plan as pl
from detachwave.sweep.dask_runner import prepare

E_AXIS = '"material.youngs_modulus" = [1.1e6, 2.2e6]'


@pytest.mark.parametrize("axes, words", [
    ('"material.youngs_modulu" = [1.0e6]', ["material.youngs_modulu", "youngs_modulus"]),
    ('"materials.density" = [1000.0]', ["materials.density", "geometry"]),
    ('"density" = [1000.0]', ["'density'", "section.key"]),
    ('"material.density" = 1000.0', ["non-empty list"]),
    ('"material.density" = []', ["non-empty list"]),
])
def test_bad_axis_is_named(spec_dir, axes, words, make_spec):
    with pytest.raises(UserInputError) as err:
        pl.load_spec(make_spec(spec_dir, axes))
    for word in words:
        assert word in str(err.value)


def test_bad_mode_and_top_level_keys(spec_dir, make_spec):
    with pytest.raises(UserInputError, match="mode = 'grid'"):
        pl.load_spec(make_spec(spec_dir, E_AXIS, mode="grid"))
    path = make_spec(spec_dir, E_AXIS)
    path.write_text("axis = 1\n" + path.read_text())
    with pytest.raises(UserInputError, match="unknown key.*axis"):
        pl.load_spec(path)
    with pytest.raises(UserInputError, match="replicates = 0"):
        pl.load_spec(make_spec(spec_dir, E_AXIS, replicates=0))
    with pytest.raises(UserInputError, match="base = 'missing.toml'"):
        pl.load_spec(make_spec(spec_dir, E_AXIS, base="missing.toml"))


def test_zip_length_mismatch(spec_dir, make_spec):
    axes = E_AXIS + '\n"material.density" = [1000.0, 1100.0, 1200.0]'
    with pytest.raises(UserInputError, match=r"zip.*youngs_modulus \(2\).*density \(3\)"):
        pl.load_spec(make_spec(spec_dir, axes, mode="zip"))
    assert len(pl.build_plan(pl.load_spec(make_spec(spec_dir, axes)))) == 6   # product


def test_every_combination_is_validated_before_running(spec_dir, make_spec):
    axes = '"contact.kinetic_friction" = [0.5, 2.0, 3.0]'
    path = make_spec(spec_dir, axes)
    with pytest.raises(UserInputError) as err:
        prepare(pl.load_spec(path), spec_dir / "out")
    text = str(err.value)
    assert "2 point(s) are invalid" in text and "nothing was run" in text
    assert "muk2" in text and "muk3" in text and "kinetic_friction" in text
    assert not (spec_dir / "out").exists()


def test_base_config_file_relative_to_the_sweep_file(spec_dir, make_spec):
    (spec_dir / "case.toml").write_text("[material]\ndensity = 2000.0\n")
    points = pl.build_plan(pl.load_spec(make_spec(spec_dir, E_AXIS, base="case.toml")))
    assert [p.config.material.density for p in points] == [2000.0, 2000.0]
    assert [p.config.material.youngs_modulus for p in points] == [1.1e6, 2.2e6]
    assert all(p.config.solver.threads == 1 for p in points)          # one numba thread
    assert all(p.config.geometry.element_size_contact == 5e-4 for p in points)   # [set]


def test_ids_are_stable_and_readable(spec_dir, make_spec):
    spec = pl.load_spec(make_spec(spec_dir, E_AXIS, replicates=2))
    ids = [p.id for p in pl.build_plan(spec)]
    assert ids == [p.id for p in pl.build_plan(pl.load_spec(spec.source))]
    assert len(set(ids)) == 4 and ids[0].startswith("E1.1e6_r0-")
    # the hash depends on the values and replicate only: not on their order, the base, or int/float
    assert pl.point_hash({"material.youngs_modulus": 1100000}, 0) == \
        pl.point_hash({"material.youngs_modulus": 1.1e6}, 0) == "8223ef72"
    reordered = pl.load_spec(make_spec(spec_dir, '"material.youngs_modulus" = [2.2e6, 1.1e6]',
                                        base="demo-quick", name="other.toml"))
    assert {p.id for p in pl.build_plan(reordered)} == {"E1.1e6-8223ef72", "E2.2e6-" +
                                                         pl.point_hash({"material.youngs_modulus": 2.2e6}, 0)}


def test_plan_written_first(spec_dir, make_spec):
    axes = E_AXIS + '\n"material.density" = [1000.0, 2000.0]'
    spec = pl.load_spec(make_spec(spec_dir, axes, mode="zip"))
    points = prepare(spec, spec_dir / "out")
    table = pd.read_csv(spec_dir / "out" / "plan.csv")
    assert list(table["point"]) == [p.id for p in points] and len(points) == 2
    for column in ("index", "replicate", "config_hash", "rayleigh_wave_speed",
                   "material.youngs_modulus", "material.density", "contact.static_friction",
                   "loading.sliding_velocity", "geometry.element_size_contact"):
        assert column in table
    assert table["material.density"].tolist() == [1000.0, 2000.0]
    assert (spec_dir / "out" / "sweep.toml").read_text() == spec.source.read_text()
    assert not (spec_dir / "out" / "points").exists()


@pytest.mark.parametrize("name", pl.packaged_specs())
def test_packaged_sweeps_resolve(name):
    points = pl.build_plan(pl.load_spec(name))
    assert 2 <= len(points) <= 6
    if name == "paper_E_sweep.toml":
        assert [p.config.material.youngs_modulus for p in points] == \
            [0.3e6, 1.1e6, 1.5e6, 4.8e6, 21e6, 28e6]

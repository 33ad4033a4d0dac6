"""A config's identity (config.load.identity_text): what sweep points, studies and checkpoints
are checked against, so that adding a key whose value reproduces the older runs does not turn
every earlier folder into "another config".

Truth: the config.toml an earlier version wrote is the TOML of today's config less the lines of
the keys it did not have yet; its identity must be today's, byte for byte (a sweep's DONE record
holds the SHA-256 of that text), and any other value of those keys must change it.
"""
from __future__ import annotations

import hashlib

import pytest

import detachwave
from detachwave.config.load import INERT_VALUES, default_config, identity_text, to_dict, to_toml
from detachwave.errors import UserInputError
from detachwave.run.checkpoint import check_config
from detachwave.sweep.converge import plan_study


def _as_written_before(config) -> str:
    """config.toml as a version without the INERT_VALUES keys wrote it: their lines dropped."""
    inert_lines = {f"{key} = {value!r}".replace("True", "true") for (_, key), value in INERT_VALUES.items()}
    lines = to_toml(config).splitlines(keepends=True)
    kept = [line for line in lines if line.strip() not in inert_lines]
    assert len(lines) - len(kept) == len(INERT_VALUES)            # each inert key was there, once
    return "".join(kept)


def test_inert_keys_are_real_keys_at_their_default():
    data = to_dict(default_config())
    for (section, key), value in INERT_VALUES.items():
        assert data[section][key] == value, (section, key)


def test_identity_of_a_default_config_is_the_text_written_before_the_keys_existed():
    config = default_config()
    old = _as_written_before(config)
    assert identity_text(config) == old
    assert identity_text(old) == old                                # a stored config.toml, read back
    # the hash a sweep point of an earlier version recorded
    plan = plan_study("demo", 2, 2.0, ["geometry.element_size_contact=4e-4"])
    for point in plan.points:
        assert point.config_hash == hashlib.sha256(_as_written_before(point.config).encode()).hexdigest()[:16]


@pytest.mark.parametrize("override", ["material.kelvin_voigt_time=1e-7", "geometry.subdivide=2"])
def test_any_other_value_of_an_inert_key_changes_the_identity(override):
    key = override.split("=")[0].split(".")[1]
    changed = detachwave.load_config(overrides=[override])
    assert identity_text(changed) != identity_text(default_config())
    assert f"{key} = " in identity_text(changed)


def test_resume_accepts_a_run_folder_written_before_the_keys_and_refuses_another_config(tmp_path):
    config = default_config()
    (tmp_path / "config.toml").write_text(_as_written_before(config))
    check_config(tmp_path, config)                                  # the same config: accepted
    with pytest.raises(UserInputError, match="config differs"):
        check_config(tmp_path, detachwave.load_config(overrides=["material.kelvin_voigt_time=1e-7"]))


def test_records_of_the_whole_toml_hash_are_still_this_config(tmp_path):
    """Versions between the first inert key and the identity recorded the hash of the whole TOML
    (inert keys included): a done point or a checkpoint with that hash is this config; any other
    hash is not."""
    from detachwave.run.checkpoint import config_hashes
    from detachwave.sweep import store
    from detachwave.sweep.dask_runner import _check_stale

    plan = plan_study("demo", 2, 2.0, ["geometry.element_size_contact=4e-4"])
    whole = [hashlib.sha256(to_toml(p.config).encode()).hexdigest()[:16] for p in plan.points]
    assert all(w != p.config_hash and w in p.config_hashes for w, p in zip(whole, plan.points))
    for p, w in zip(plan.points, whole):
        folder = store.point_dir(tmp_path, p.id)
        folder.mkdir(parents=True)
        store.write_json_atomic(folder / store.DONE, {"config_hash": w})
    _check_stale(plan.points, tmp_path)                                 # accepted
    store.write_json_atomic(store.point_dir(tmp_path, plan.points[0].id) / store.DONE, {"config_hash": "0" * 16})
    with pytest.raises(UserInputError, match="another config"):
        _check_stale(plan.points, tmp_path)
    config = default_config()
    assert config_hashes(config)[1] == hashlib.sha256(to_toml(config).encode()).hexdigest()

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

"""The defaults are written once for the user: ``config/defaults.toml`` (with its units and
comments, printed by ``detachwave config show`` and tabulated in docs/results-contract.md) is what
:func:`~detachwave.config.load.load_config` starts from. The pydantic schema keeps field defaults
too (``Config()``, a section built in code), so this test holds the two equal, key by key: a value
changed in one and not in the other fails here, naming the key and both values."""
from __future__ import annotations

import copy

from detachwave.config.load import default_config, default_dict
from detachwave.config.schema import Config


def drift(file_values: dict, schema: Config) -> list[str]:
    """Every disagreement between the defaults file's values and the schema's default config."""
    out = []
    dumped = schema.model_dump()
    for section in file_values:
        if section not in dumped:
            out.append(f"[{section}] is in defaults.toml but not in the schema")
    for section, values in dumped.items():
        given = file_values.get(section, {})
        for key in given:
            if key not in values:
                out.append(f"{section}.{key} is in defaults.toml but not in the schema")
        for key, value in values.items():
            if key not in given:
                if value is not None:          # only unset alternatives (poisson_ratio, d1) may be absent
                    out.append(f"{section}.{key}: schema default {value!r}, absent from defaults.toml")
                continue
            other = given[key]
            same_kind = (isinstance(value, bool) == isinstance(other, bool)
                         and isinstance(value, (int, float)) == isinstance(other, (int, float)))
            if not same_kind or other != value:
                out.append(f"{section}.{key}: defaults.toml {other!r}, schema {value!r}")
    return out


def test_defaults_file_equals_the_schema_defaults():
    problems = drift(default_dict(), Config())
    assert not problems, "defaults.toml and config/schema.py disagree:\n  " + "\n  ".join(problems)


def test_the_loaded_default_config_is_the_schema_default():
    assert default_config() == Config()


def test_drift_is_found():
    """The comparison itself fails where it should (a changed value, a missing key, an extra key,
    a bool where a number is)."""
    values = default_dict()
    assert drift(values, Config()) == []
    changed = copy.deepcopy(values)
    changed["geometry"]["radius"] = 2 * values["geometry"]["radius"]
    assert drift(changed, Config()) == [f"geometry.radius: defaults.toml {2 * values['geometry']['radius']!r}, "
                                        f"schema {values['geometry']['radius']!r}"]
    missing = copy.deepcopy(values)
    del missing["solver"]["safety_factor"]
    assert drift(missing, Config()) == ["solver.safety_factor: schema default 0.9, absent from defaults.toml"]
    extra = copy.deepcopy(values)
    extra["output"]["frame_rate"] = 1.0
    assert drift(extra, Config()) == ["output.frame_rate is in defaults.toml but not in the schema"]
    typed = copy.deepcopy(values)
    typed["solver"]["threads"] = False                  # False == 0, but not the same kind of value
    assert drift(typed, Config()) == ["solver.threads: defaults.toml False, schema 0"]

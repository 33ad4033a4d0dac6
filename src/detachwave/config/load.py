"""Resolve a configuration once: defaults file -> user TOML -> ``section.key=value`` overrides ->
a frozen :class:`~detachwave.config.schema.Config`. Every error names the key and what is allowed."""
from __future__ import annotations

import copy
import hashlib
import sys
from importlib import resources
from pathlib import Path
from typing import Any, Iterable, Mapping

import tomli_w
from pydantic import ValidationError

from detachwave.config.schema import Config
from detachwave.errors import UserInputError

if sys.version_info >= (3, 11):
    import tomllib
else:                                   # Python 3.10: the same parser, as the tomli package
    import tomli as tomllib

COMPRESSIBILITY_KEYS = ("poisson_ratio", "bulk_to_shear_ratio", "d1")
# keys that are alternatives to each other: one given replaces the others of its group from earlier sources
ALTERNATIVE_KEYS = {"material": COMPRESSIBILITY_KEYS, "output": ("contact_gap", "contact_tolerance")}


def defaults_text() -> str:
    """The defaults file, with its comments and units (what `detachwave config show` prints)."""
    return resources.files("detachwave.config").joinpath("defaults.toml").read_text()


def default_dict() -> dict[str, dict[str, Any]]:
    return tomllib.loads(defaults_text())


def read_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file, turning a missing, unreadable or malformed file into a UserInputError."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise UserInputError(f"config file '{path}' does not exist; give the path of a TOML file "
                             "(see `detachwave config show` for the keys)") from None
    except (OSError, UnicodeDecodeError) as err:
        raise UserInputError(f"config file '{path}' cannot be read: {err}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise UserInputError(f"config file '{path}' is not valid TOML: {err}") from None


def parse_override(item: str) -> tuple[str, str, Any]:
    """``"section.key=value"`` -> (section, key, value); the value is read as TOML, else as a string."""
    if "=" not in item or "." not in item.split("=", 1)[0]:
        raise UserInputError(f"override '{item}' must look like section.key=value, "
                             "e.g. loading.sliding_velocity=3.0")
    name, raw = item.split("=", 1)
    section, key = name.strip().split(".", 1)
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return section, key, value


def merge(base: Mapping[str, Any], update: Mapping[str, Any], source: str) -> dict[str, Any]:
    """Merge ``update`` into a copy of ``base`` section by section; unknown sections/keys are errors.

    A compressibility key in ``update`` replaces the one in ``base`` (they are alternatives), and so
    does output.contact_gap / output.contact_tolerance (:data:`ALTERNATIVE_KEYS`).
    """
    out = copy.deepcopy(dict(base))
    defaults = default_dict()
    for section, values in update.items():
        if section not in defaults:
            raise UserInputError(f"{source}: unknown section [{section}]; allowed sections: "
                                 f"{', '.join(defaults)}")
        if not isinstance(values, Mapping):
            raise UserInputError(f"{source}: [{section}] must be a table of keys, got {values!r}")
        target = out.setdefault(section, {})
        for key, value in values.items():
            _check_known(section, key, source)
            group = ALTERNATIVE_KEYS.get(section, ())
            if key in group:
                for other in group:
                    if other != key and other in target and other not in values:
                        del target[other]
            target[key] = value
    return out


def _check_known(section: str, key: str, source: str) -> None:
    fields = Config.model_fields[section].annotation.model_fields
    if key not in fields:
        raise UserInputError(f"{source}: unknown key '{key}' in section [{section}]; allowed keys: "
                             f"{', '.join(fields)}")


def build(data: Mapping[str, Any], source: str = "config") -> Config:
    """Validate a merged dict into a frozen Config, with messages that name section.key."""
    try:
        return Config.model_validate(data)
    except ValidationError as err:
        lines = []
        for e in err.errors():
            where = ".".join(str(p) for p in e["loc"]) or "config"
            value = e.get("input")
            shown = "" if isinstance(value, dict) else f" (got {value!r})"
            lines.append(f"{where}: {e['msg']}{shown}")
        raise UserInputError(f"{source} is invalid: " + "; ".join(lines) +
                             ". See `detachwave config show` for the allowed values.") from None


def load_config(path: str | Path | None = None, overrides: Iterable[str] = (),
                base: Mapping[str, Any] | None = None) -> Config:
    """The resolved, frozen config: defaults, then the TOML file at ``path``, then ``overrides``.

    Parameters
    ----------
    path : str or Path, optional
        A user TOML file; None uses the defaults (or ``base``) alone.
    overrides : iterable of str
        ``"section.key=value"`` items applied last.
    base : mapping, optional
        A dict to start from instead of the defaults file (e.g. an embedded demo case).
    """
    data = default_dict() if base is None else merge(default_dict(), base, "base config")
    if path is not None:
        data = merge(data, _paths_from(read_toml(path), Path(path).parent), f"config file '{path}'")
    for item in overrides:
        section, key, value = parse_override(item)
        data = merge(data, {section: {key: value}}, f"override '{item}'")
    return build(data, "config" if path is None else f"config file '{path}'")


def _paths_from(data: dict[str, Any], folder: Path) -> dict[str, Any]:
    """A config file's relative file paths (geometry.mesh_file) taken from the file's folder."""
    geometry = data.get("geometry")
    if isinstance(geometry, Mapping) and isinstance(geometry.get("mesh_file"), str) and geometry["mesh_file"]:
        mesh_file = Path(geometry["mesh_file"]).expanduser()
        if not mesh_file.is_absolute():
            data = {**data, "geometry": {**geometry, "mesh_file": str((folder / mesh_file).resolve())}}
    return data


def default_config() -> Config:
    return load_config()


def to_dict(config: Config) -> dict[str, Any]:
    """Plain nested dict without unset (None) alternatives, ready for TOML."""
    return config.model_dump(exclude_none=True)


def to_toml(config: Config) -> str:
    """The fully resolved config as TOML text (what a run folder stores as config.toml)."""
    return tomli_w.dumps(to_dict(config))


#: (section, key) -> value: keys added after the first release whose value here gives the runs
#: made before the key existed, bit for bit. While a config holds that value the key is left out of
#: its identity (:func:`identity_text`), so adding a key does not make every earlier sweep folder,
#: study and checkpoint "another config". A new key joins this table when, and only when, that
#: value reproduces the older runs exactly.
INERT_VALUES: dict[tuple[str, str], Any] = {
    ("material", "kelvin_voigt_time"): 0.0,      # no viscosity of the material
    ("geometry", "subdivide"): 1,                # no split
}


def identity_text(config: Config | str) -> str:
    """The TOML text that identifies a config's results (config hashes of sweep points and
    checkpoints, the config check of ``run --resume``): the config (or the TOML text of one, such
    as a run folder's config.toml) without the keys of :data:`INERT_VALUES` at their inert value."""
    data = tomllib.loads(config) if isinstance(config, str) else to_dict(config)
    for (section, key), value in INERT_VALUES.items():
        if key in data.get(section, {}) and data[section][key] == value:
            data[section] = {k: v for k, v in data[section].items() if k != key}
    return tomli_w.dumps(data)


def config_digests(config: Config) -> tuple[str, str]:
    """SHA-256 hex digests of a config: of its :func:`identity_text` (what sweep points and
    checkpoints record), and of its whole TOML (what versions before the identity recorded, so
    their folders and checkpoints are still this config)."""
    return (hashlib.sha256(identity_text(config).encode()).hexdigest(),
            hashlib.sha256(to_toml(config).encode()).hexdigest())

"""Sweep specification (a TOML file) -> the resolved plan: one :class:`Point` per run.

A sweep file::

    base = "demo"              # "demo", "demo-quick", or a config file relative to this file
    mode = "product"           # or "zip" (axes of equal length, taken element by element)
    replicates = 1
    [set]                      # optional: fixed overrides for every point
    "output.frame_interval" = 2e-6
    [axes]
    "material.youngs_modulus" = [0.3e6, 1.1e6, 1.5e6]
    "loading.sliding_velocity" = [2.0, 4.0]

Every axis key and every combination is validated (through the frozen config) before anything
runs. A point's id is ``<slug>-<hash>``: the hash is a digest of its axis values and replicate only,
so it is stable when the base or the other axes change; the resolved config is checked separately
(:attr:`Point.config_hash`, of :func:`~detachwave.config.load.identity_text`: keys added later
and left at the value that reproduces the older runs do not change it).
"""
from __future__ import annotations

import hashlib
import itertools
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from detachwave.config.load import build, config_digests, default_dict, merge, read_toml, to_dict, to_toml
from detachwave.config.schema import Config
from detachwave.errors import UserInputError

MODES = ("product", "zip")
SPEC_KEYS = ("base", "mode", "replicates", "axes", "set")
BUILTIN_BASES = ("demo", "demo-quick")
SHORT_NAMES = {"youngs_modulus": "E", "density": "rho", "sliding_velocity": "V",
               "static_friction": "mus", "kinetic_friction": "muk", "poisson_ratio": "nu",
               "bulk_to_shear_ratio": "Kmu", "indentation_depth": "d",
               "element_size_contact": "h", "sliding_time": "T"}
MAX_LISTED_ERRORS = 5


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep file. ``axes`` maps "section.key" to its tuple of values, in file order."""

    source: Path
    base: str
    base_dict: dict
    mode: str
    replicates: int
    axes: dict[str, tuple]
    fixed: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Point:
    """One run of a sweep: its axis values, replicate number and resolved config."""

    index: int
    id: str
    replicate: int
    values: dict[str, Any]
    config: Config

    @property
    def config_toml(self) -> str:
        return to_toml(self.config)

    @property
    def config_hash(self) -> str:
        return self.config_hashes[0]

    @property
    def config_hashes(self) -> tuple[str, str]:
        """The hashes a record of this config may hold: :attr:`config_hash`, and the hash of the
        whole TOML that versions before the identity wrote (so their folders stay this config)."""
        identity, whole = config_digests(self.config)
        return identity[:16], whole[:16]


def _nested(flat: dict[str, Any]) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for name, value in flat.items():
        section, key = name.split(".", 1)
        out.setdefault(section, {})[key] = value
    return out


def check_key(name: str, source: str) -> None:
    """Raise UserInputError unless ``name`` is a "section.key" of the config."""
    defaults = default_dict()
    section, _, key = name.partition(".")
    if not key or section not in defaults:
        raise UserInputError(f"{source}: '{name}' is not a config key; write it as section.key "
                             f"with a section among {', '.join(defaults)} "
                             "(see `detachwave config show`)")
    allowed = list(Config.model_fields[section].annotation.model_fields)
    if key not in allowed:
        raise UserInputError(f"{source}: '{name}' is not a config key; the keys of [{section}] are "
                             f"{', '.join(allowed)} (see `detachwave config show`)")


def _base_dict(base: str, sweep_path: Path) -> dict:
    if base in BUILTIN_BASES:
        from detachwave.run.demo import demo_base
        return dict(demo_base(quick=base == "demo-quick"))
    path = (sweep_path.parent / base).resolve()
    if not path.exists():
        raise UserInputError(f"sweep file '{sweep_path}': base = '{base}' is neither one of "
                             f"{', '.join(BUILTIN_BASES)} nor an existing config file (looked for "
                             f"'{path}'; a path is relative to the sweep file)")
    return read_toml(path)


def check_axes(axes: Any, mode: str, source: str) -> dict[str, tuple]:
    """The axes of a sweep (or of a reproduction study): known keys, non-empty lists, equal
    lengths in mode "zip"; raises UserInputError naming ``source``."""
    if not isinstance(axes, dict):
        raise UserInputError(f"{source}: [axes] must be a table of \"section.key\" = [values]")
    out = {}
    for name, values in axes.items():
        check_key(name, f"{source}: axis")
        if not isinstance(values, list) or not values:
            raise UserInputError(f"{source}: axis '{name}' must be a non-empty list of values, "
                                 f"got {values!r}; e.g. \"{name}\" = [1.0, 2.0]")
        out[name] = tuple(values)
    lengths = {name: len(v) for name, v in out.items()}
    if mode == "zip" and len(set(lengths.values())) > 1:
        raise UserInputError(f"{source}: mode = \"zip\" needs axes of equal length, got "
                             + ", ".join(f"{k} ({n})" for k, n in lengths.items())
                             + "; give every axis as many values or use mode = \"product\"")
    return out


def _check_top(data: dict, source: str) -> tuple[str, int]:
    unknown = [k for k in data if k not in SPEC_KEYS]
    if unknown:
        raise UserInputError(f"{source}: unknown key(s) {', '.join(unknown)}; a sweep file has "
                             f"{', '.join(SPEC_KEYS)} (see docs/sweeps.md)")
    mode = data.get("mode", "product")
    if mode not in MODES:
        raise UserInputError(f"{source}: mode = {mode!r} is not allowed; use \"product\" (every "
                             "combination of the axes) or \"zip\" (axes taken element by element)")
    replicates = data.get("replicates", 1)
    if isinstance(replicates, bool) or not isinstance(replicates, int) or replicates < 1:
        raise UserInputError(f"{source}: replicates = {replicates!r} must be an integer >= 1")
    return mode, replicates


NOT_SWEEPS = ("reproduce_", "pendulum")


def packaged_specs() -> list[str]:
    """Names of the sweep files shipped in ``detachwave/configs``; the files named
    :data:`NOT_SWEEPS` are not sweep files: the reproduction study's presets (``reproduce_*.toml``,
    :mod:`detachwave.sweep.reproduce`) and the pendulum demo's run configs (``pendulum*.toml``)."""
    from importlib import resources
    return sorted(p.name for p in resources.files("detachwave.configs").iterdir()
                  if p.name.endswith(".toml") and not p.name.startswith(NOT_SWEEPS))


def resolve_spec_path(path: str | Path) -> Path:
    """``path`` if it exists, else the packaged sweep file of that name (``.toml`` optional)."""
    path = Path(path)
    if path.exists():
        return path.resolve()
    from importlib import resources
    for name in (path.name, f"{path.name}.toml"):
        packaged = resources.files("detachwave.configs").joinpath(name)
        if len(path.parts) == 1 and packaged.is_file():
            return Path(str(packaged))
    raise UserInputError(f"sweep file '{path}' does not exist; give a path, or one of the "
                         f"packaged sweeps: {', '.join(packaged_specs())}")


def load_spec(path: str | Path) -> SweepSpec:
    """Parse and check a sweep file (keys, mode, axes, base); raises UserInputError.
    A bare name that is not a file picks a packaged sweep (:func:`packaged_specs`)."""
    path = resolve_spec_path(path)
    source = f"sweep file '{path}'"
    data = read_toml(path)
    mode, replicates = _check_top(data, source)
    base = data.get("base", "demo")
    if not isinstance(base, str):
        raise UserInputError(f"{source}: base must be \"demo\", \"demo-quick\" or a config path")
    fixed = data.get("set", {})
    if not isinstance(fixed, dict):
        raise UserInputError(f"{source}: [set] must be a table of \"section.key\" = value")
    for name in fixed:
        check_key(name, f"{source}: [set]")
    axes = check_axes(data.get("axes", {}), mode, source)
    both = sorted(set(axes) & set(fixed))
    if both:
        raise UserInputError(f"{source}: {', '.join(both)} is both an axis and in [set]; keep one")
    return SweepSpec(path, base, _base_dict(base, path), mode, replicates, axes, dict(fixed))


def combinations(spec: SweepSpec) -> list[dict[str, Any]]:
    """Axis values of every point (without replicates), in plan order."""
    names = list(spec.axes)
    if not names:
        return [{}]
    columns = [spec.axes[n] for n in names]
    rows = zip(*columns) if spec.mode == "zip" else itertools.product(*columns)
    return [dict(zip(names, row)) for row in rows]


def _canonical(value: Any) -> Any:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    return value


def point_hash(values: dict[str, Any], replicate: int) -> str:
    """8 hex digits from the axis values and replicate (stable across runs and machines)."""
    text = json.dumps({"values": {k: _canonical(v) for k, v in sorted(values.items())},
                       "replicate": replicate}, sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()[:8]


def _format(value: Any) -> str:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        text = f"{float(value):.4g}".replace("e+", "e").replace("e0", "e").replace("e-0", "e-")
    else:
        text = str(value)
    return re.sub(r"[^A-Za-z0-9.\-]+", "_", text)


def point_slug(values: dict[str, Any], replicate: int, replicates: int) -> str:
    """Readable part of the id, e.g. ``E1.1e6_V3`` (``_r1`` appended with replicates > 1)."""
    parts = [SHORT_NAMES.get(n.split(".", 1)[1], n.split(".", 1)[1]) + _format(v)
             for n, v in values.items()]
    if replicates > 1:
        parts.append(f"r{replicate}")
    return "_".join(parts) or "base"


def _resolve(spec: SweepSpec, values: dict[str, Any], label: str) -> Config:
    data = merge(default_dict(), spec.base_dict, f"sweep base '{spec.base}'")
    data = merge(data, _nested(spec.fixed), "sweep [set]")
    data = merge(data, _nested(values), f"sweep point {label}")
    if "solver.threads" not in spec.fixed and "solver.threads" not in values:
        data["solver"]["threads"] = 1     # one numba thread per dask worker process
    return build(data, f"sweep point {label}")


def build_plan(spec: SweepSpec) -> list[Point]:
    """Every point of ``spec``, each config resolved and validated; all errors reported at once."""
    points, errors = [], []
    for values in combinations(spec):
        for replicate in range(spec.replicates):
            label = point_slug(values, replicate, spec.replicates)
            try:
                config = _resolve(spec, values, label)
            except UserInputError as err:
                errors.append(str(err))
                continue
            pid = f"{label}-{point_hash(values, replicate)}"
            points.append(Point(len(points), pid, replicate, values, config))
    if errors:
        shown = errors[:MAX_LISTED_ERRORS]
        more = len(errors) - len(shown)
        raise UserInputError(f"sweep file '{spec.source}': {len(errors)} point(s) are invalid, "
                             "nothing was run: " + " | ".join(shown)
                             + (f" | and {more} more" if more > 0 else ""))
    _check_unique(points, spec)
    return points


def _check_unique(points: list[Point], spec: SweepSpec) -> None:
    seen: dict[str, Point] = {}
    for p in points:
        if p.id in seen:
            raise UserInputError(f"sweep file '{spec.source}': the point {p.values} appears twice "
                                 "(repeated axis values); remove the duplicate or use replicates")
        seen[p.id] = p


def flat_parameters(config: Config) -> dict[str, Any]:
    """Every resolved parameter as ``{"section.key": value}`` (None alternatives left out)."""
    return {f"{section}.{key}": value for section, values in to_dict(config).items()
            for key, value in values.items()}


def wave_speeds(config: Config) -> dict[str, float]:
    """c_R, c_s, c_p (m/s) of the point's material, known before it runs."""
    from detachwave.material import material_from_config

    speeds = material_from_config(config.material).speeds     # any law: its small-strain speeds
    return {"rayleigh_wave_speed": speeds.rayleigh, "shear_wave_speed": speeds.shear,
            "longitudinal_wave_speed": speeds.longitudinal}


def plan_table(spec: SweepSpec, points: list[Point]) -> pd.DataFrame:
    """One row per point: id, replicate, wave speeds, then every resolved parameter
    (``"section.key"`` columns; the axes are among them, listed by :func:`spec_summary`)."""
    rows = []
    for p in points:
        row = {"point": p.id, "index": p.index, "replicate": p.replicate,
               "config_hash": p.config_hash}
        row.update(wave_speeds(p.config))
        row.update(flat_parameters(p.config))
        rows.append(row)
    return pd.DataFrame(rows)


def spec_summary(spec: SweepSpec) -> dict:
    """JSON-ready description of the sweep (written as DIR/sweep.json)."""
    return {"source": str(spec.source), "base": spec.base, "mode": spec.mode,
            "replicates": spec.replicates, "axes": {k: list(v) for k, v in spec.axes.items()},
            "set": spec.fixed}

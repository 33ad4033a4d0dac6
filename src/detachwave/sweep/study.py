"""Scaling fits of a collected sweep: front speed, frequency and c_R, c_s, c_p against E and rho.

A fit uses the points of one *slice*: in a product sweep, the points whose other axes are equal
(so an E fit never mixes densities or sliding speeds); in a zip sweep, all points (the axes move
together, e.g. a sliding time scaled with E). Completed points only.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from detachwave.sweep.scaling import PowerLawFit, bootstrap_power_law, groups_from_table

ABSCISSAE = {"material.youngs_modulus": "E", "material.density": "rho"}
WAVE_SPEEDS = {"c_R": "rayleigh_wave_speed", "c_s": "shear_wave_speed",
               "c_p": "longitudinal_wave_speed"}
IGNORED = ("solver.threads",)       # parameters that cannot change the physics


@dataclass(frozen=True)
class SliceFits:
    """The fits against ``x`` over one slice of the sweep (its ``points``), by quantity name:
    'forward_speed', 'frequency' (scratch-point detachment events), 'front_frequency' (forward
    fronts crossing the scratch point), 'c_R', 'c_s', 'c_p'."""

    x: str
    points: tuple[str, ...]
    fixed: dict
    fits: dict[str, PowerLawFit] = field(default_factory=dict)


def parameter_columns(table: pd.DataFrame) -> list[str]:
    return [c for c in table.columns if "." in c and c not in IGNORED]


def slices(table: pd.DataFrame, x: str, axes: list[str], mode: str = "product") -> list[pd.DataFrame]:
    """Groups of completed rows in which only ``x`` (and the axes zipped with it) vary.

    ``axes`` and ``mode`` are the sweep's (DIR/sweep.json). In a product sweep the other axes
    split the points into slices; in a zip sweep all axes move together, so there is one slice.
    Slices with fewer than two distinct values of ``x`` are left out.
    """
    done = table[table["status"] == "done"]
    if done.empty or x not in axes or x not in done:
        return []
    others = [] if mode == "zip" else [a for a in axes if a != x and a in done]
    if others:
        keys = done[others].astype(str).agg("|".join, axis=1)
        groups = [rows for _, rows in done.groupby(keys, sort=False)]
    else:
        groups = [done]
    return [rows for rows in groups if rows[x].nunique() >= 2]


def _speed_fit(rows: pd.DataFrame, fronts: pd.DataFrame, x: str, **options) -> PowerLawFit:
    forward = fronts[(fronts["kind"] == "forward") & fronts["point"].isin(rows["point"])]
    data = forward.merge(rows[["point", x]], on="point")
    return bootstrap_power_law(groups_from_table(data, x, "speed_mean", "point"), **options)


def _frequency_fit(rows: pd.DataFrame, x: str, column: str, **options) -> PowerLawFit:
    data = rows[["point", x, column, f"{column}_uncertainty"]].dropna(subset=[column])
    return bootstrap_power_law(groups_from_table(data, x, column, "point",
                                                 error=f"{column}_uncertainty"), **options)


def slice_fits(rows: pd.DataFrame, fronts: pd.DataFrame, x: str, *, n_boot: int = 2000,
               seed: int = 0, frequency: str = "frequency") -> SliceFits:
    """All fits of one slice (see :class:`SliceFits`)."""
    options = dict(n_boot=n_boot, seed=seed)
    fits = {"forward_speed": _speed_fit(rows, fronts, x, **options),
            "frequency": _frequency_fit(rows, x, frequency, **options),
            "front_frequency": _frequency_fit(rows, x, "front_frequency", **options)}
    for name, column in WAVE_SPEEDS.items():
        groups = groups_from_table(rows, x, column, "point")
        fits[name] = bootstrap_power_law(groups, **options)
    others = [c for c in parameter_columns(rows) if c != x and rows[c].nunique() == 1]
    fixed = {c: rows[c].iloc[0] for c in others}
    return SliceFits(x, tuple(rows["point"]), fixed, fits)


def sweep_fits(table: pd.DataFrame, fronts: pd.DataFrame, axes: list[str],
               mode: str = "product", **options) -> list[SliceFits]:
    """:func:`slice_fits` for every abscissa (E, rho) that is an axis, in every slice."""
    return [slice_fits(rows, fronts, x, **options)
            for x in ABSCISSAE for rows in slices(table, x, axes, mode)]


def fits_table(results: list[SliceFits]) -> pd.DataFrame:
    """One row per (abscissa, slice, quantity): exponent, interval, prefactor, counts."""
    rows = []
    for n, result in enumerate(results):
        for name, fit in result.fits.items():
            rows.append({"x": result.x, "slice": n, "quantity": name, **fit.as_dict()})
    return pd.DataFrame(rows)


def best_slice(results: list[SliceFits], x: str) -> SliceFits | None:
    """The slice with the most points against ``x`` (the one the report shows)."""
    chosen = [r for r in results if r.x == x]
    return max(chosen, key=lambda r: len(r.points)) if chosen else None


def finite(value) -> bool:
    try:
        return bool(np.isfinite(float(value)))
    except (TypeError, ValueError):
        return False

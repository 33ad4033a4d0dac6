"""Collect a sweep into one table: DIR/sweep.csv and DIR/sweep.nc (one row per point) and
DIR/fronts.csv (every front of every point, with its point id, for the bootstrap fits).

A row holds the point's resolved parameters (``section.key`` columns, from plan.csv), its status
and error, and its results read from the run folder (fronts.csv, summary.json, result.nc). Points
that failed or have not run have NaN results. Speeds in m/s, frequencies in Hz, forces in N/m
(2D), lengths in m, times in s.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
import xarray as xr

from detachwave.sweep import store

KINDS = ("stick", "forward", "rebound")
SPEED_NAMES = ("rayleigh_wave_speed", "shear_wave_speed", "longitudinal_wave_speed")
STATUS_COLUMNS = ("status", "error_type", "error", "analysis_error")
UNITS = {
    "rayleigh_wave_speed": ("m/s", "Rayleigh wave speed c_R"),
    "shear_wave_speed": ("m/s", "shear wave speed c_s"),
    "longitudinal_wave_speed": ("m/s", "longitudinal wave speed c_p"),
    "forward_speed_mean": ("m/s", "mean speed of the forward detachment fronts"),
    "forward_speed_median": ("m/s", "median speed of the forward detachment fronts"),
    "frequency": ("Hz", "mean frequency of detachment at the scratch point"),
    "frequency_uncertainty": ("Hz", "uncertainty of the scratch-point frequency"),
    "front_frequency": ("Hz", "frequency of forward fronts crossing the scratch point"),
    "contact_length_mean": ("m", "mean contact length while sliding"),
    "normal_force_mean": ("N/m", "mean normal force while sliding"),
    "tangential_force_mean": ("N/m", "mean tangential force while sliding"),
    "wall_time": ("s", "solver wall time"), "run_time": ("s", "wall time of the point on its worker"),
    "material.youngs_modulus": ("Pa", "Young's modulus E"),
    "material.density": ("kg/m^3", "mass density rho"),
    "loading.sliding_velocity": ("m/s", "substrate sliding velocity"),
}


def start_speed(coefficients: str) -> float:
    """|dx/dt| at t_start of a front fit (``fit_coefficients``: highest power first, in t - t_start)."""
    coef = np.array(str(coefficients).split(), float)
    return float(abs(coef[-2])) if coef.size >= 2 else np.nan


def front_stats(fronts: pd.DataFrame, speeds: dict) -> dict:
    """Counts and speed statistics by kind, and the forward fronts against c_R and c_p."""
    out = {"n_fronts": len(fronts)}
    for kind in KINDS:
        v = fronts.loc[fronts["kind"] == kind, "speed_mean"].to_numpy(float)
        out[f"n_{kind}"] = v.size
        for name, f in (("mean", np.mean), ("median", np.median), ("min", np.min),
                        ("max", np.max), ("std", np.std)):
            out[f"{kind}_speed_{name}"] = float(f(v)) if v.size else np.nan
    forward = fronts[fronts["kind"] == "forward"]
    c_r, c_p = speeds["rayleigh_wave_speed"], speeds["longitudinal_wave_speed"]
    v = forward["speed_mean"].to_numpy(float)
    out["forward_fraction_between_cR_cp"] = float(np.mean((v >= c_r) & (v <= c_p))) if v.size else np.nan
    starts = np.array([start_speed(c) for c in forward["fit_coefficients"]], float)
    out["forward_start_speed_median"] = float(np.nanmedian(starts)) if np.isfinite(starts).any() else np.nan
    out["forward_exit_speed_median"] = float(forward["speed_at_exit"].median()) if len(forward) else np.nan
    rebound = fronts[fronts["kind"] == "rebound"]
    ratio = rebound["speed_max"].to_numpy(float) / rebound["speed_mean"].to_numpy(float)
    out["rebound_max_to_mean_median"] = float(np.median(ratio)) if ratio.size else np.nan
    return out


def _get(data, *keys):
    for key in keys:
        if not isinstance(data, dict):
            return np.nan
        data = data.get(key)
    return np.nan if data is None else data


def summary_stats(summary: dict) -> dict:
    """Frequency, stick-slip, force events and normal-force bias from a point's summary.json."""
    f, ev, nf = summary.get("frequency"), summary.get("events"), summary.get("normal_force_bias")
    out = {"frequency": _get(f, "mean"), "frequency_uncertainty": _get(f, "uncertainty"),
           "frequency_n_events": _get(f, "n_events"),
           "front_frequency": _get(f, "forward_front_frequency"),
           "front_frequency_uncertainty": _get(f, "forward_front_uncertainty"),
           "slip_fraction_in_contact": _get(summary.get("stick_slip"), "fraction_in_contact"),
           "slip_total": _get(summary.get("stick_slip"), "slip_total"),
           "slip_in_contact": _get(summary.get("stick_slip"), "slip_in_contact")}
    for name in ("A", "B", "C", "D", "plateau_force", "equilibrium_force"):
        out[f"event_{name}"] = _get(ev, name)
    for snap, tag in (("end_of_indentation", "indentation"), ("before_first_wave", "before_wave")):
        out[f"nf_asymmetry_{tag}"] = _get(nf, snap, "asymmetry")
        out[f"nf_peak_to_mean_{tag}"] = _get(nf, snap, "peak_to_mean")
        out[f"nf_peak_x_{tag}"] = _get(nf, snap, "peak_x")
    return out


def result_stats(path) -> dict:
    """Means over the sliding window of result.nc, and the solver's bookkeeping attributes."""
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        t0 = float(ds.attrs.get("sliding_start_time", 0.0))
        slide = ds.sel(time=slice(t0, None))
        out = {f"{name}_mean": float(slide[name].mean()) if name in slide and slide.sizes["time"] else np.nan
               for name in ("contact_length", "normal_force", "tangential_force")}
        for name in ("wall_time", "n_steps", "time_step", "n_elements", "termination"):
            out[name] = ds.attrs.get(name, np.nan)
    return out


def _results(folder, speeds: dict) -> dict:
    out: dict = {}
    if (folder / "fronts.csv").exists():
        out.update(front_stats(pd.read_csv(folder / "fronts.csv"), speeds))
    summary = store.read_json(folder / "summary.json")
    if summary:
        out.update(summary_stats(summary))
    if (folder / "result.nc").exists():
        try:
            out.update(result_stats(folder / "result.nc"))
        except (OSError, ValueError):
            pass
    return out


def point_row(plan_row: dict, out_dir) -> dict:
    """One row of the sweep table for the point of ``plan_row`` (a row of plan.csv)."""
    folder = store.point_dir(out_dir, plan_row["point"])
    state = store.point_state(folder)
    record = store.marker(folder) or {}
    row = {"status": {"partial": "incomplete", "new": "pending"}.get(state, state),
           "error_type": record.get("error_type"), "error": record.get("error"),
           "analysis_error": record.get("analysis_error"), "run_time": record.get("run_time", np.nan)}
    if state == "done":
        row.update(_results(folder, plan_row))
    return {**plan_row, **row}


def result_columns() -> list[str]:
    """The result columns of the sweep table, in order (the same for every point)."""
    empty = pd.DataFrame(columns=["kind", "speed_mean", "speed_max", "speed_at_exit",
                                  "fit_coefficients"])
    speeds = dict.fromkeys(SPEED_NAMES, 1.0)
    return [*front_stats(empty, speeds), *summary_stats({}),
            "contact_length_mean", "normal_force_mean", "tangential_force_mean",
            "wall_time", "n_steps", "time_step", "n_elements", "termination"]


def all_fronts(out_dir, points) -> pd.DataFrame:
    """Every front of the completed points, with a leading ``point`` column."""
    tables = []
    for pid in points:
        path = store.point_dir(out_dir, pid) / "fronts.csv"
        if store.point_state(path.parent) == "done" and path.exists():
            fronts = pd.read_csv(path)
            if len(fronts):
                tables.append(fronts.assign(point=pid))
    if not tables:
        return pd.DataFrame(columns=["point", "front_id", "kind", "speed_mean"])
    table = pd.concat(tables, ignore_index=True)
    return table[["point", *[c for c in table.columns if c != "point"]]]


def to_dataset(table: pd.DataFrame, attrs: dict | None = None) -> xr.Dataset:
    """The sweep table as a Dataset along ``point`` (strings kept, NaN for missing numbers)."""
    frame = table.set_index("point").copy()
    for name in frame.columns:
        column = frame[name]
        if column.dtype == bool:
            frame[name] = column.astype("int8")
        elif column.dtype == object:
            numeric = pd.to_numeric(column, errors="coerce")
            if column.isna().all() or (numeric.notna() == column.notna()).all():
                frame[name] = numeric.astype(float)
            else:
                frame[name] = column.where(column.notna(), "").astype(str)
    ds = xr.Dataset.from_dataframe(frame)
    for name, (units, long_name) in UNITS.items():
        if name in ds:
            ds[name].attrs.update(units=units, long_name=long_name)
    ds.attrs.update(attrs or {})
    return ds


def collect(out_dir, write: bool = True) -> pd.DataFrame:
    """Build the sweep table of ``out_dir`` from plan.csv and the point folders.

    With ``write``: DIR/sweep.csv, DIR/sweep.nc and DIR/fronts.csv (all fronts, with ``point``).
    """
    import json

    from detachwave._version import __version__

    out_dir = store.require_sweep_folder(out_dir, "collecting a sweep")
    plan = pd.read_csv(out_dir / store.PLAN)
    table = pd.DataFrame([point_row(r, out_dir) for r in plan.to_dict("records")])
    head = ["point", "index", "replicate", "config_hash", *STATUS_COLUMNS, "run_time", *SPEED_NAMES]
    params = [c for c in plan.columns if c not in head]
    table = table.reindex(columns=[*head, *result_columns(), *params])
    if write:
        table.to_csv(out_dir / "sweep.csv", index=False, float_format="%.10g")
        meta = store.read_json(out_dir / "sweep.json") or {}
        attrs = {"sweep": json.dumps(meta), "detachwave_version": __version__}
        to_dataset(table, attrs).to_netcdf(out_dir / "sweep.nc", engine="h5netcdf")
        all_fronts(out_dir, plan["point"]).to_csv(out_dir / "fronts.csv", index=False,
                                                  float_format="%.10g")
    return table

"""The kymograph schema: checks, the characteristic speeds, and the arrays the trackers read.

Any ``xarray.Dataset`` with ``contact(time, x)`` (contact fraction 0..1), coordinates ``time`` (s,
may be non-uniform) and ``x`` (m, uniform) is accepted, whether it comes from a simulation or a
video. Optional attributes ``rayleigh_wave_speed``, ``shear_wave_speed``,
``longitudinal_wave_speed`` and ``sliding_velocity`` (m/s, signed velocity of the substrate along
+x) orient and grade the fronts; without them, ratios are NaN and regimes ``unknown``.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from detachwave.errors import UserInputError

SI_UNITS = {"time": ("s", "second", "seconds"), "x": ("m", "metre", "meter", "metres", "meters")}


@dataclass(frozen=True)
class CharacteristicSpeeds:
    """Wave speeds of the elastomer (m/s); NaN when the data do not say."""

    rayleigh: float = np.nan
    shear: float = np.nan
    longitudinal: float = np.nan

    @property
    def known(self) -> bool:
        """True when all three speeds are finite and positive."""
        values = np.array([self.rayleigh, self.shear, self.longitudinal])
        return bool(np.all(np.isfinite(values) & (values > 0)))

    def as_dict(self) -> dict:
        return {"rayleigh_wave_speed": _json_float(self.rayleigh),
                "shear_wave_speed": _json_float(self.shear),
                "longitudinal_wave_speed": _json_float(self.longitudinal)}


@dataclass(frozen=True)
class Kymograph:
    """The arrays the front tracker reads (NaN frames and frames outside the window removed).

    Attributes
    ----------
    time : ndarray, shape (T,)
        Frame times (s), strictly increasing.
    x : ndarray, shape (X,)
        Sample positions (m), uniform and increasing.
    contact : ndarray, shape (T, X)
        Contact fraction 0..1 (NaN allowed for single samples).
    dropped_frames : int
        Frames removed because they were entirely NaN.
    """

    time: np.ndarray
    x: np.ndarray
    contact: np.ndarray
    dropped_frames: int = 0

    @property
    def dx(self) -> float:
        """Sample spacing (m); NaN with fewer than two samples."""
        return float(self.x[1] - self.x[0]) if self.x.size > 1 else np.nan

    @property
    def frame_interval(self) -> float:
        """Median frame interval (s); NaN with fewer than two frames."""
        return float(np.median(np.diff(self.time))) if self.time.size > 1 else np.nan


def _json_float(value) -> float | None:
    value = float(value)
    return value if np.isfinite(value) else None


def _attr_speed(ds: xr.Dataset, name: str) -> float:
    value = ds.attrs.get(name)
    try:
        value = float(value)
    except (TypeError, ValueError):
        return np.nan
    return value if np.isfinite(value) and value > 0 else np.nan


def characteristic_speeds(ds: xr.Dataset) -> CharacteristicSpeeds:
    """Read c_R, c_s, c_p (m/s) from the dataset attributes (NaN where absent or invalid)."""
    return CharacteristicSpeeds(rayleigh=_attr_speed(ds, "rayleigh_wave_speed"),
                                shear=_attr_speed(ds, "shear_wave_speed"),
                                longitudinal=_attr_speed(ds, "longitudinal_wave_speed"))


def sliding_velocity(ds: xr.Dataset) -> float:
    """Signed substrate velocity along +x (m/s) from the attributes; NaN when absent."""
    try:
        value = float(ds.attrs.get("sliding_velocity"))
    except (TypeError, ValueError):
        return np.nan
    return value if np.isfinite(value) else np.nan


def substrate_direction(ds: xr.Dataset) -> int:
    """+1 or -1: the direction of the substrate's motion along x (+1 when unknown or zero)."""
    velocity = sliding_velocity(ds)
    return -1 if np.isfinite(velocity) and velocity < 0 else 1


def _check_units(ds: xr.Dataset, name: str, source: str) -> None:
    units = ds[name].attrs.get("units")
    if units is not None and str(units).strip().lower() not in SI_UNITS[name]:
        raise UserInputError(
            f"{source}: coordinate '{name}' has units '{units}'; the kymograph schema needs SI "
            f"units ('{SI_UNITS[name][0]}'). Convert it (e.g. ds['{name}'] = ds['{name}'] * factor "
            f"with units '{SI_UNITS[name][0]}') and try again.")


def validate_kymograph(ds: xr.Dataset, source: str = "dataset") -> None:
    """Raise :class:`UserInputError` unless ``ds`` follows the kymograph schema (docs/results-contract.md)."""
    if not isinstance(ds, xr.Dataset):
        raise UserInputError(f"{source}: expected an xarray.Dataset, got {type(ds).__name__}.")
    if "contact" not in ds.data_vars:
        raise UserInputError(
            f"{source}: no variable 'contact' (the contact fraction 0..1 on dims (time, x)); found "
            f"{sorted(map(str, ds.data_vars)) or 'no variables'}. Analysis needs a kymograph-schema "
            "file, such as a detachwave result.nc or the output of 'detachwave video'.")
    if set(ds["contact"].dims) != {"time", "x"}:
        raise UserInputError(f"{source}: 'contact' has dims {ds['contact'].dims}; it must have "
                             "exactly the dims ('time', 'x').")
    for name in ("time", "x"):
        if name not in ds.coords:
            raise UserInputError(f"{source}: coordinate '{name}' is missing; 'contact' needs "
                                 "coordinates time (s) and x (m).")
        _check_units(ds, name, source)
    x = np.asarray(ds["x"].values, dtype=float)
    if x.size > 2 and not np.allclose(np.diff(x), x[1] - x[0], rtol=1e-6, atol=0.0):
        raise UserInputError(f"{source}: coordinate 'x' is not a uniform grid (spacings from "
                             f"{np.diff(x).min():.3g} to {np.diff(x).max():.3g} m); resample it.")


def prepare_kymograph(ds: xr.Dataset, t_min: float | None = None,
                      t_max: float | None = None) -> Kymograph:
    """Extract sorted, NaN-frame-free arrays of ``contact`` within ``t_min <= t <= t_max`` (s).

    Frames whose contact is NaN everywhere are dropped (counted in ``dropped_frames``); duplicated
    times keep their first frame. ``x`` is made increasing.
    """
    validate_kymograph(ds)
    contact = ds["contact"].transpose("time", "x")
    time = np.asarray(ds["time"].values, dtype=float)
    x = np.asarray(ds["x"].values, dtype=float)
    values = np.asarray(contact.values, dtype=float)
    if x.size > 1 and x[1] < x[0]:
        x, values = x[::-1], values[:, ::-1]
    order = np.argsort(time, kind="stable")
    time, values = time[order], values[order]
    keep = np.ones(time.size, bool)
    keep[1:] = np.diff(time) > 0
    keep &= (time >= (-np.inf if t_min is None else t_min)) & \
        (time <= (np.inf if t_max is None else t_max))
    empty = np.all(np.isnan(values), axis=1) if x.size else np.ones(time.size, bool)
    dropped = int(np.count_nonzero(keep & empty))
    keep &= ~empty
    return Kymograph(time=time[keep], x=x, contact=np.clip(values[keep], 0.0, 1.0),
                     dropped_frames=dropped)


def scratch_signal(ds: xr.Dataset, x0: float = 0.0) -> tuple[np.ndarray, np.ndarray, str] | None:
    """Contact fraction at the scratch point against time.

    Returns ``(time (T,), contact (T,), source)`` with NaN frames removed, from the variable
    ``scratch_contact`` when present, else from the kymograph column nearest to ``x0`` (m) when it
    lies within one sample of the grid; None otherwise.
    """
    if "scratch_contact" in ds.data_vars and ds["scratch_contact"].dims == ("time",):
        time = np.asarray(ds["time"].values, float)
        value = np.asarray(ds["scratch_contact"].values, float)
        source = "scratch_contact"
    elif "contact" in ds.data_vars and ds.sizes.get("x", 0) > 1:
        x = np.asarray(ds["x"].values, float)
        i = int(np.argmin(np.abs(x - x0)))
        if abs(x[i] - x0) > abs(x[1] - x[0]):
            return None
        time = np.asarray(ds["time"].values, float)
        value = np.asarray(ds["contact"].transpose("time", "x").values[:, i], float)
        source = f"contact at x = {x[i]:.6g} m"
    else:
        return None
    order = np.argsort(time, kind="stable")
    time, value = time[order], value[order]
    good = np.isfinite(value) & np.isfinite(time)
    return time[good], value[good], source


def open_kymograph(path):
    """Open a kymograph-schema netCDF file (engine h5netcdf); UserInputError if it cannot be."""
    path = Path(path)
    if not path.is_file():
        raise UserInputError(f"{path}: no such file. The analysis ('detachwave analyze', 'compare') needs a file "
                             "in the kymograph schema (e.g. runs/<case>/result.nc).")
    try:
        ds = xr.open_dataset(path, engine="h5netcdf")
    except Exception as err:  # h5py/h5netcdf raise OSError, ValueError, ...
        raise UserInputError(f"{path}: cannot be read as netCDF4/HDF5 ({type(err).__name__}: "
                             f"{err}). Give a netCDF4 file written by detachwave or xarray "
                             "(engine h5netcdf) with contact(time, x).") from None
    validate_kymograph(ds, source=str(path))
    return ds.load()

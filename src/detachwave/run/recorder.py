"""Frames -> result.nc, streamed: frames are buffered and appended every ``flush_frames`` so an
interrupted run keeps what it had. The file follows the results contract
(:mod:`detachwave.contract`, docs/results-contract.md): CF attributes, the parameters as 0-d
variables, compressed fields."""
from __future__ import annotations

from pathlib import Path

import h5netcdf
import h5py
import numpy as np
import xarray as xr

from detachwave import contract as C

# the contract's tables by name (units are the 2D ones; the recorder writes the 3D ones in 3D)
SCALARS = {v.name: (v.units, v.long_name) for v in C.TIME_SERIES if v.when == "always"}
FIELDS = {v.name: (v.units, v.long_name) for v in C.FIELDS}
SNAPSHOTS = C.SNAPSHOTS


class Recorder:
    """Streams frames into ``path`` (netCDF4/HDF5 through h5netcdf).

    Parameters
    ----------
    path : Path
    x : (n_x,) float64
        Kymograph grid (m, lab frame).
    attrs : dict
        Global attributes (provenance, wave speeds, ...); the contract's parameters among them
        are also written as 0-d variables with units.
    flush_frames : int
        Frames kept in memory between appends.
    dim : int
        2 or 3: the units of forces and energies (N m-1 and J m-1 in 2D, N and J in 3D).
    resume_frames : int, optional
        Reopen an existing file holding this many frames (``--resume``) instead of creating it.
    pendulum : bool
        loading.mode = "pendulum": the arm's time series too.
    """

    def __init__(self, path: Path, x: np.ndarray, attrs: dict, flush_frames: int = 200,
                 dim: int = 2, resume_frames: int | None = None, pendulum: bool = False):
        self.path = Path(path)
        self.x = np.asarray(x, dtype=np.float64)
        self.flush_frames = int(flush_frames)
        self.dim = dim
        self.scalars = [v.name for v in C.TIME_SERIES if v.when == "always" or (dim == 3 and v.when == "3d")
                        or (pendulum and v.when == "pendulum")]
        self.rows: list[tuple[float, dict, np.ndarray, np.ndarray, np.ndarray]] = []
        if resume_frames is None:
            self.n_written = 0
            self._create(attrs)
        else:
            self.file = h5netcdf.File(self.path, "a")
            self.n_written = int(resume_frames)
            for d in self._datasets().values():
                d.resize(self.n_written, axis=0)
            self.file.attrs["history"] = C.append_history(self.file.attrs.get("history"), "resumed")
            self.file.flush()

    def _create(self, attrs: dict) -> None:
        f = self.file = h5netcdf.File(self.path, "w")
        f.dimensions = {"time": None, "x": self.x.size}
        sizes = {"x": self.x.size}
        for name in ("time", *self.scalars, *FIELDS):
            var = C.VARIABLES[name]
            v = f.create_variable(name, var.dims, var.dtype, **C.compression(var.dims, sizes))
            v.attrs.update(var.attrs(self.dim))
        f.create_variable("x", ("x",), "f8", data=self.x).attrs.update(C.VARIABLES["x"].attrs(self.dim))
        C.write_parameters(f, attrs, self.dim)
        f.attrs.update(C.global_attrs(attrs, self.dim))
        f.flush()

    def append(self, t: float, scalars: dict, contact: np.ndarray, gap: np.ndarray,
               brightness: np.ndarray | None = None) -> None:
        """One frame; ``brightness`` None writes NaN (a caller that does not sample it)."""
        bright = np.full(gap.shape, np.nan, np.float32) if brightness is None else brightness.astype(np.float32)
        self.rows.append((t, scalars, contact.astype(np.float32), gap.astype(np.float32), bright))
        if len(self.rows) >= self.flush_frames:
            self.flush()

    @property
    def n_frames(self) -> int:
        return self.n_written + len(self.rows)

    def _datasets(self) -> dict:
        """The h5py datasets along ``time`` (appending through h5py directly: h5netcdf's
        unlimited-dimension bookkeeping scans the file on every resize)."""
        if getattr(self, "_h5", None) is None:
            g = self.file._h5group
            # a file of an older version (resumed) may lack a field added since (brightness)
            self._h5 = {name: g[name] for name in ("time", *self.scalars, *FIELDS) if name in g}
        return self._h5

    def flush(self) -> None:
        if not self.rows:
            return
        ds, n0, n = self._datasets(), self.n_written, len(self.rows)
        for d in ds.values():
            d.resize(n0 + n, axis=0)
        ds["time"][n0:n0 + n] = [r[0] for r in self.rows]
        for name in self.scalars:
            ds[name][n0:n0 + n] = [r[1][name] for r in self.rows]
        ds["contact"][n0:n0 + n, :] = np.stack([r[2] for r in self.rows])
        ds["gap"][n0:n0 + n, :] = np.stack([r[3] for r in self.rows])
        if "brightness" in ds:
            ds["brightness"][n0:n0 + n, :] = np.stack([r[4] for r in self.rows])
        self.n_written += n
        self.rows.clear()
        self.file.flush()

    def sync(self) -> None:
        """Flush, close and reopen the file: after this the file on disk is complete and valid even
        if the process is killed before the next append (an HDF5 file that is only flushed can be
        left unreadable by a kill)."""
        self.flush()
        self.file.close()
        self.file = h5netcdf.File(self.path, "a")
        self._h5 = None

    def write_node_forces(self, node_x0: np.ndarray, forces: dict[str, np.ndarray]) -> None:
        """Bottom nodes' initial positions and normal nodal forces at the named snapshots."""
        f = self.file
        if "node" not in f.dimensions:
            f.dimensions["node"] = node_x0.size
            f.dimensions["snapshot"] = len(SNAPSHOTS)
            data = {"node_x0": node_x0, "snapshot": np.array(SNAPSHOTS, dtype=object),
                    "snapshot_time": np.full(len(SNAPSHOTS), np.nan),
                    "node_normal_force": np.full((len(SNAPSHOTS), node_x0.size), np.nan)}
            for var in C.SNAPSHOT_VARIABLES:
                dtype = h5py.string_dtype() if var.dtype == "str" else var.dtype
                v = f.create_variable(var.name, var.dims, dtype, data=data[var.name])
                v.attrs.update(var.attrs(self.dim))
        for name, (t, values) in forces.items():
            k = SNAPSHOTS.index(name)
            f.variables["node_normal_force"][k, :] = values
            f.variables["snapshot_time"][k] = t
        f.flush()

    def set_attrs(self, **attrs) -> None:
        """Global attributes; the contract's parameters among them also as 0-d variables."""
        C.write_parameters(self.file, attrs, self.dim)
        self.file.attrs.update(attrs)
        self.file.flush()

    def close(self) -> None:
        if getattr(self, "file", None) is not None:
            self.flush()
            self.file.close()
            self.file = None


def open_result(path: str | Path) -> xr.Dataset:
    """Open a result.nc (or a run folder holding one) as an xarray Dataset, lazily: a variable is
    read from the file when it is first used (then kept), so a long run's fields are not loaded
    all at once. The file stays open until ``ds.close()`` (or the end of a ``with`` block)."""
    from detachwave.errors import UserInputError

    path = Path(path)
    if path.is_dir():
        path = path / "result.nc"
    if not path.exists():
        raise UserInputError(f"result file '{path}' does not exist")
    try:
        return xr.open_dataset(path, engine="h5netcdf")
    except (OSError, ValueError) as err:
        raise UserInputError(f"'{path}' is not a readable netCDF result file: {err}") from None

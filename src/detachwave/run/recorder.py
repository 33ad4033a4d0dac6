"""Frames -> result.nc, streamed: frames are buffered and appended every ``flush_frames`` so an
interrupted run keeps what it had. The file follows the results contract of DESIGN.md section 2."""
from __future__ import annotations

from pathlib import Path

import h5netcdf
import h5py
import numpy as np
import xarray as xr

# name -> (dims, units, long_name)
SCALARS = {
    "contact_length": ("m", "real contact length"),
    "normal_force": ("N/m", "normal contact force on the elastomer (sum over contact nodes)"),
    "tangential_force": ("N/m", "tangential contact force on the elastomer along +x"),
    "substrate_displacement": ("m", "substrate displacement along x"),
    "tracked_ux": ("m", "tangential displacement of the tracked bottom point"),
    "tracked_uy": ("m", "vertical displacement of the tracked bottom point"),
    "tracked_status": ("1", "tracked point status (0 open, 1 stick, 2 slip)"),
    "scratch_contact": ("1", "contact fraction at the scratch point x = 0"),
    "ALLKE": ("J/m", "kinetic energy"),
    "ALLIE": ("J/m", "internal energy (strain + artificial)"),
    "ALLAE": ("J/m", "artificial (hourglass) energy"),
    "ALLVD": ("J/m", "viscous dissipation (bulk viscosity and damping)"),
    "ALLFD": ("J/m", "frictional dissipation"),
    "ALLWK": ("J/m", "external work"),
    "ETOTAL": ("J/m", "energy balance ALLKE + ALLIE + ALLVD + ALLFD - ALLWK"),
}
SCALARS_3D = {
    "contact_area": ("m^2", "real contact area"),
    "tracked_uz": ("m", "vertical displacement of the tracked bottom point"),
    "tangential_force_y": ("N/m", "tangential contact force on the elastomer along y"),
}
FIELDS = {
    "contact": ("1", "fraction of the surface in contact with the substrate"),
    "gap": ("m", "height of the elastomer surface above the substrate"),
}
SNAPSHOTS = ("end_of_indentation", "before_first_wave")


class Recorder:
    """Streams frames into ``path`` (netCDF4/HDF5 through h5netcdf).

    Parameters
    ----------
    path : Path
    x : (n_x,) float64
        Kymograph grid (m, lab frame).
    attrs : dict
        Global attributes (provenance, wave speeds, ...).
    flush_frames : int
        Frames kept in memory between appends.
    energy_units, force_units : str
        "J/m" and "N/m" in 2D; "J" and "N" in 3D.
    """

    def __init__(self, path: Path, x: np.ndarray, attrs: dict, flush_frames: int = 200,
                 dim: int = 2, resume_frames: int | None = None):
        self.path = Path(path)
        self.x = np.asarray(x, dtype=np.float64)
        self.flush_frames = int(flush_frames)
        self.dim = dim
        self.scalars = {**SCALARS, **(SCALARS_3D if dim == 3 else {})}
        self.rows: list[tuple[float, dict, np.ndarray, np.ndarray]] = []
        if resume_frames is None:
            self.n_written = 0
            self._create(attrs)
        else:
            self.file = h5netcdf.File(self.path, "a")
            self.n_written = int(resume_frames)
            for d in self._datasets().values():
                d.resize(self.n_written, axis=0)

    def _units(self, units: str) -> str:
        if self.dim == 3:
            return {"J/m": "J", "N/m": "N", "m": "m"}.get(units, units)
        return units

    def _create(self, attrs: dict) -> None:
        f = self.file = h5netcdf.File(self.path, "w")
        f.dimensions = {"time": None, "x": self.x.size}
        tv = f.create_variable("time", ("time",), "f8", chunks=(4096,))
        tv.attrs.update(units="s", long_name="time")
        xv = f.create_variable("x", ("x",), "f8", data=self.x)
        xv.attrs.update(units="m", long_name="position along the centre line (lab frame)")
        for name, (units, long_name) in self.scalars.items():
            v = f.create_variable(name, ("time",), "f8", chunks=(4096,))
            v.attrs.update(units=self._units(units), long_name=long_name)
        for name, (units, long_name) in FIELDS.items():
            v = f.create_variable(name, ("time", "x"), "f4", chunks=(max(1, 65536 // self.x.size), self.x.size))
            v.attrs.update(units=units, long_name=long_name)
        f.attrs.update(attrs)
        f.flush()

    def append(self, t: float, scalars: dict, contact: np.ndarray, gap: np.ndarray) -> None:
        self.rows.append((t, scalars, contact.astype(np.float32), gap.astype(np.float32)))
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
            self._h5 = {name: g[name] for name in ("time", *self.scalars, *FIELDS)}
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
            v = f.create_variable("node_x0", ("node",), "f8", data=node_x0)
            v.attrs.update(units="m", long_name="initial x position of the bottom nodes")
            s = f.create_variable("snapshot", ("snapshot",), h5py.string_dtype(), data=np.array(SNAPSHOTS, dtype=object))
            s.attrs.update(long_name="named snapshot")
            v = f.create_variable("node_normal_force", ("snapshot", "node"), "f8",
                                  data=np.full((len(SNAPSHOTS), node_x0.size), np.nan))
            v.attrs.update(units=self._units("N/m"), long_name="normal nodal contact force")
            st = f.create_variable("snapshot_time", ("snapshot",), "f8", data=np.full(len(SNAPSHOTS), np.nan))
            st.attrs.update(units="s", long_name="time of the snapshot")
        for name, (t, values) in forces.items():
            k = SNAPSHOTS.index(name)
            f.variables["node_normal_force"][k, :] = values
            f.variables["snapshot_time"][k] = t
        f.flush()

    def set_attrs(self, **attrs) -> None:
        self.file.attrs.update(attrs)
        self.file.flush()

    def close(self) -> None:
        if getattr(self, "file", None) is not None:
            self.flush()
            self.file.close()
            self.file = None


def open_result(path: str | Path) -> xr.Dataset:
    """Open a result.nc (or a run folder holding one) as an xarray Dataset (loaded into memory)."""
    from detachwave.errors import UserInputError

    path = Path(path)
    if path.is_dir():
        path = path / "result.nc"
    if not path.exists():
        raise UserInputError(f"result file '{path}' does not exist")
    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            return ds.load()
    except (OSError, ValueError) as err:
        raise UserInputError(f"'{path}' is not a readable netCDF result file: {err}") from None

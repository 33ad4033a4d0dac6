"""The results contract: every variable, dimension, unit and attribute of result.nc (2D and 3D) and
of the video's kymograph.nc, the columns of fronts.csv, the keys of summary.json and the config keys.

The tables here are what the writers use: :class:`~detachwave.run.recorder.Recorder` (result.nc),
:class:`~detachwave.run.contact_maps.ContactMapSeries` (the 3D contact maps) and
:func:`write_kymograph` (the video's kymograph.nc) take their units, long names, flags,
compression and global attributes from them, and ``docs/results-contract.md`` is generated from
them (``python -m detachwave.contract > docs/results-contract.md``); tests compare the page, a real
run's files and these tables, so the three cannot drift apart.

Files follow the CF conventions (:data:`CONVENTIONS`): CF (UDUNITS) unit strings ("m", "s",
"N m-1", "J m-1", "m2", "1"), a ``long_name`` on every variable, ``flag_values`` /
``flag_meanings`` on status codes, the physical parameters as 0-d variables with units (also
kept as global attributes, which the analysis reads), and ``title``, ``history``, ``source`` and
``references`` global attributes. The (time, x) fields are compressed (zlib level 4 with the
shuffle filter), in chunks that the recorder's appends fill in place.
"""
from __future__ import annotations

import datetime as _dt
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

CONVENTIONS = "CF-1.10"
COMPLEVEL = 4                          # zlib (gzip) level of the compressed variables
CHUNK_VALUES = 65536                   # values per chunk of a (time, x) field (256 KiB of float32)
TIME_CHUNK = 4096                      # frames per chunk of a time series
REFERENCES = ("detachwave documentation: docs/results-contract.md (this file's variables and "
              "attributes), docs/numerics.md (numerics), docs/3d.md (3D model)")

# where a variable (or attribute) is present
WHEN = {
    "always": "2D and 3D",
    "3d": "3D only",
    "maps": "3D with output.contact_map_interval > 0",
    "normal_force": "with loading.normal_force > 0",
    "mean_pressure": "with loading.mean_pressure > 0",
    "load_control": "with loading.normal_force > 0 or loading.mean_pressure > 0",
    "pendulum": "with loading.mode = \"pendulum\"",
}


@dataclass(frozen=True)
class Variable:
    """One netCDF variable (or 0-d parameter) of the contract.

    ``units`` are the 2D units (CF/UDUNITS strings; "1" for dimensionless, None for strings);
    ``units_3d`` replaces them in 3D where they differ (forces per unit depth N m-1 -> N, energies
    J m-1 -> J). ``flags`` are (value, meaning) pairs of a status code.
    """

    name: str
    dims: tuple[str, ...]
    units: str | None
    long_name: str
    dtype: str = "f8"
    when: str = "always"
    units_3d: str | None = None
    flags: tuple[tuple[float, str], ...] = ()
    comment: str = ""

    def units_for(self, dim: int = 2) -> str | None:
        return self.units_3d if dim == 3 and self.units_3d is not None else self.units

    def attrs(self, dim: int = 2) -> dict:
        """The variable's CF attributes (units, long_name, flags, comment, axis) in ``dim`` D."""
        out = {}
        units = self.units_for(dim)
        if units is not None:
            out["units"] = units
        out["long_name"] = self.long_name
        if self.flags:
            out["flag_values"] = np.array([v for v, _ in self.flags], dtype=self.dtype)
            out["flag_meanings"] = " ".join(m for _, m in self.flags)
        if self.comment:
            out["comment"] = self.comment
        if self.name == "x":
            out["axis"] = "X"
        return out


def _v(name, dims, units, long_name, **kw) -> Variable:
    return Variable(name, tuple(dims), units, long_name, **kw)


T, TX = ("time",), ("time", "x")
CONTACT_STATUS = ((0.0, "open"), (1.0, "stick"), (2.0, "slip"))

DIMENSIONS = {
    "time": ("always", "recorded frames (unlimited: appended while the run goes)"),
    "x": ("always", "uniform lab-frame grid along the centre line (output.kymograph_spacing)"),
    "node": ("always", "bottom (contact-surface) nodes of the mesh"),
    "snapshot": ("always", "named snapshots of the normal nodal force (2)"),
    "map_time": ("maps", "contact-map snapshots (unlimited)"),
    "map_y": ("maps", "contact-map grid along y (output.contact_map_spacing)"),
    "map_x": ("maps", "contact-map grid along x (output.contact_map_spacing)"),
    "self_contact_event": ("always", "self-contact onsets seen at frames (unlimited; may be empty)"),
}

COORDINATES = (
    _v("time", T, "s", "time since the start of the run (indentation starts at 0)"),
    _v("x", ("x",), "m", "position along the centre line (lab frame)"),
)

TIME_SERIES = (
    _v("contact_length", T, "m", "real contact length (along the centre line in 3D)"),
    _v("contact_area", T, "m2", "real contact area", when="3d"),
    _v("normal_force", T, "N m-1", "normal contact force on the elastomer (sum over contact nodes)",
       units_3d="N"),
    _v("tangential_force", T, "N m-1", "tangential contact force on the elastomer along +x",
       units_3d="N"),
    _v("tangential_force_y", T, "N m-1", "tangential contact force on the elastomer along y",
       when="3d", units_3d="N"),
    _v("substrate_displacement", T, "m", "substrate displacement along x",
       comment="loading.mode = pendulum: relative to the sample (the sample-following frame)"),
    _v("tracked_ux", T, "m", "tangential displacement of the tracked bottom point",
       comment="loading.mode = pendulum: in the sample-following frame"),
    _v("tracked_uy", T, "m", "vertical displacement of the tracked bottom point (2D); "
       "displacement along y (3D)"),
    _v("tracked_uz", T, "m", "vertical displacement of the tracked bottom point", when="3d"),
    _v("tracked_status", T, "1", "contact status of the tracked bottom point", flags=CONTACT_STATUS,
       comment="raw node status (no contact_tolerance)"),
    _v("scratch_contact", T, "1", "contact fraction at the scratch point x = 0"),
    _v("ALLKE", T, "J m-1", "kinetic energy", units_3d="J"),
    _v("ALLIE", T, "J m-1", "internal energy (strain + artificial)", units_3d="J"),
    _v("ALLAE", T, "J m-1", "artificial (hourglass) energy", units_3d="J"),
    _v("ALLVD", T, "J m-1", "viscous dissipation (bulk viscosity and damping)", units_3d="J"),
    _v("ALLFD", T, "J m-1", "frictional dissipation", units_3d="J"),
    _v("ALLWK", T, "J m-1", "external work", units_3d="J"),
    _v("ETOTAL", T, "J m-1", "energy balance ALLKE + ALLIE + ALLVD + ALLFD - ALLWK", units_3d="J"),
    _v("frame_time_step", T, "s", "time step used over the interval ending at the frame",
       comment="solver.adaptive_time_step: min(time_step, safety_factor x stable step of the deformed mesh), "
               "evaluated at the start of the interval; the parameter time_step is the initial step"),
    _v("arm_angle", T, "rad", "angle of the pendulum arm from the vertical", when="pendulum",
       comment="> 0 towards -x (the sample's direction of motion); 0 at the arc's lowest point"),
    _v("arm_angular_velocity", T, "rad s-1", "angular velocity of the pendulum arm", when="pendulum"),
    _v("sample_speed", T, "m s-1", "speed of the sample on the arm's arc (arm_length x arm_angular_velocity)",
       when="pendulum", comment="the speed of the reference lowest point along -x at the bottom of the arc"),
    _v("arm_energy", T, "J m-1", "kinetic + potential energy of the arm (without the sample)", when="pendulum",
       units_3d="J", comment="at the energies' time; its loss is ALLWK, the arm's work on the sample"),
)

FIELDS = (
    _v("contact", TX, "1", "fraction of the surface in contact with the substrate", dtype="f4",
       comment="open nodes closer than contact_gap_tolerance to the substrate count as contact "
               "(output.contact_gap, an absolute gap: by default the TIR evanescent depth, 1e-7 m)"),
    _v("gap", TX, "m", "height of the elastomer surface above the substrate", dtype="f4",
       comment="0 where the surface counts as contact; NaN outside the body"),
    _v("brightness", TX, "1", "TIR-rendered brightness exp(-h / evanescent_depth) of the surface",
       dtype="f4",
       comment="h: the surface's height above the substrate (also below contact_gap_tolerance), d: "
               "output.evanescent_depth; 1 in contact, 0 outside the body (the frustrated-TIR image of "
               "the kymograph line)"),
)

SNAPSHOTS = ("end_of_indentation", "before_first_wave")
SNAPSHOT_VARIABLES = (
    _v("node_x0", ("node",), "m", "initial x position of the bottom nodes"),
    _v("snapshot", ("snapshot",), None, "named snapshot", dtype="str",
       comment="end_of_indentation: start of sliding; before_first_wave: a few frames before "
               "the first detachment"),
    _v("snapshot_time", ("snapshot",), "s", "time of the snapshot",
       comment="NaN when the snapshot was not reached"),
    _v("node_normal_force", ("snapshot", "node"), "N m-1", "normal nodal contact force", units_3d="N",
       comment="NaN when the snapshot was not reached"),
)

MAP_VARIABLES = (
    _v("map_x", ("map_x",), "m", "contact map x (lab frame)", when="maps"),
    _v("map_y", ("map_y",), "m", "contact map y (lab frame)", when="maps"),
    _v("contact_map_time", ("map_time",), "s", "time of the contact map", when="maps"),
    _v("contact_map", ("map_time", "map_y", "map_x"), "1", "fraction of the surface in contact (map)",
       dtype="f4", when="maps"),
)

# self-contact onsets: 1-D variables along self_contact_event, and global attributes (arrays) too
EVENT_VARIABLES = (
    _v("self_contact_event_time", ("self_contact_event",), "s", "time of a self-contact onset (seen at a frame)"),
    _v("self_contact_event_x", ("self_contact_event",), "m", "x of a self-contact onset"),
    _v("self_contact_event_y", ("self_contact_event",), "m", "y of a self-contact onset"),
    _v("self_contact_event_z", ("self_contact_event",), "m", "z of a self-contact onset", when="3d"),
)

# physical and run parameters: 0-d variables with units, and global attributes of the same name
PARAMETERS = (
    _v("youngs_modulus", (), "Pa", "Young's modulus E (small-strain limit)"),
    _v("poisson_ratio", (), "1", "Poisson's ratio nu (small-strain limit)"),
    _v("bulk_to_shear_ratio", (), "1", "bulk to shear modulus ratio K/mu"),
    _v("density", (), "kg m-3", "reference mass density"),
    _v("shear_wave_speed", (), "m s-1", "shear wave speed c_s"),
    _v("longitudinal_wave_speed", (), "m s-1", "longitudinal (P) wave speed c_p (plane strain)"),
    _v("rayleigh_wave_speed", (), "m s-1", "Rayleigh wave speed c_R"),
    _v("sliding_velocity", (), "m s-1", "substrate velocity along +x in step II"),
    _v("static_friction", (), "1", "static friction coefficient mu_s"),
    _v("kinetic_friction", (), "1", "kinetic friction coefficient mu_k"),
    _v("friction_decay", (), "s m-1", "decay rate d_c of the rate-weakening friction (0: plain Coulomb)"),
    _v("slip_weakening_distance", (), "m", "slip-weakening distance D_c",
       comment="used by friction_law slip_weakening"),
    _v("normal_stress_regularization", (), "m", "Prakash-Clifton slip length L of the friction strength",
       comment="0: off"),
    _v("normal_stress_reference_velocity", (), "m s-1", "Prakash-Clifton reference velocity v*"),
    _v("cohesive_zone_length", (), "m", "estimated cohesive-zone length Lambda of the friction law",
       comment="(9 pi/32) mu/(1 - nu) D_c / ((mu_s - mu_k) sigma_n) at the start of sliding (Palmer & Rice "
               "1973; Day et al. 2005); 0 for coulomb (no length scale); NaN before sliding starts"),
    _v("cohesive_zone_elements", (), "1", "cohesive-zone length in elements N_c = Lambda / element_size_contact",
       comment="a warning when below 3 (slip_weakening); NaN before sliding starts"),
    _v("cohesive_zone_normal_stress", (), "Pa", "mean contact pressure sigma_n of the cohesive-zone estimate",
       comment="at the start of sliding; NaN before it"),
    _v("time_step", (), "s", "time step of the explicit integration"),
    _v("stable_time_step", (), "s", "element-by-element stable time step"),
    _v("min_time_step", (), "s", "smallest time step of the run",
       comment="below time_step where solver.adaptive_time_step shrank it for deformed elements"),
    _v("penalty_time_step", (), "s", "stable time step of the penalty springs",
       comment="-1 with kinematic contact (no penalty springs)"),
    _v("stiffness_damping", (), "s", "Kelvin-Voigt damping coefficient beta"),
    _v("mesh_damping_ratio", (), "1", "damping ratio at the mesh's highest frequency"),
    _v("contact_gap_tolerance", (), "m", "gap below which open nodes count as contact in the kymograph",
       comment="output.contact_gap (or, older configs, output.contact_tolerance x element_size_contact)"),
    _v("evanescent_depth", (), "m", "evanescent depth d of the TIR-rendered brightness exp(-h / d)"),
    _v("indentation_end_time", (), "s", "end of the indentation"),
    _v("sliding_start_time", (), "s", "start of sliding (end of the hold)"),
    _v("min_jacobian_ratio", (), "1", "smallest element Jacobian ratio of the mesh"),
    _v("max_aspect_ratio", (), "1", "largest element aspect ratio of the mesh"),
    _v("dimension", (), "1", "spatial dimension of the model (2 or 3)", dtype="i4"),
    _v("n_elements", (), "1", "number of elements", dtype="i4"),
    _v("n_nodes", (), "1", "number of nodes", dtype="i4"),
    _v("n_steps", (), "1", "number of time steps taken", dtype="i4"),
    _v("wall_time", (), "s", "wall-clock time of the run"),
    _v("self_contact_time", (), "s", "first time the free surface touches itself (self-contact)",
       comment="-1 when it never does"),
    _v("self_contact_x", (), "m", "x of the first self-contact (deepest pair)", comment="NaN when there is none"),
    _v("self_contact_y", (), "m", "y of the first self-contact (deepest pair)", comment="NaN when there is none"),
    _v("self_contact_z", (), "m", "z of the first self-contact (deepest pair)", when="3d",
       comment="NaN when there is none"),
    _v("self_contact_events", (), "1", "self-contact onsets seen at frames", dtype="i4",
       comment="their times and positions: the self_contact_event_* variables"),
    _v("self_contact_max_penetration", (), "m", "deepest self-contact penetration of the run"),
    _v("self_contact_max_penetration_fraction", (), "1",
       "deepest self-contact penetration over the local surface element size"),
    _v("first_wave_detected", (), "1", "whether a detachment was detected", dtype="i4",
       flags=((0, "not_detected"), (1, "detected"))),
    _v("normal_force_target", (), "N m-1", "target normal load", units_3d="N", when="normal_force"),
    _v("normal_force_reached", (), "N m-1", "normal load reached at the end of the hold", units_3d="N",
       when="normal_force"),
    _v("mean_pressure_target", (), "Pa", "target mean contact pressure", when="mean_pressure"),
    _v("mean_pressure_reached", (), "Pa", "mean contact pressure reached at the end of the hold",
       when="mean_pressure"),
    _v("load_control_tries", (), "1", "runs of the load-control (secant) iteration", dtype="i4",
       when="load_control"),
    _v("indentation_depth_found", (), "m", "indentation depth that gives the target load",
       when="load_control"),
    _v("arm_length", (), "m", "pendulum arm length: pivot to the sample's lowest point", when="pendulum"),
    _v("arm_inertia_total", (), "kg m", "moment of inertia of the arm with the anchor nodes about the pivot",
       units_3d="kg m2", when="pendulum"),
    _v("arm_free_inertia", (), "kg m", "moment of inertia of the arm with the rigid sample about the pivot",
       units_3d="kg m2", when="pendulum"),
    _v("arm_gravity_moment", (), "N", "arm weight times its centre-of-mass distance m g l_c",
       units_3d="N m", when="pendulum"),
    _v("arm_start_angle", (), "rad", "arm angle at the start of the simulated pass", when="pendulum"),
    _v("arm_start_angular_velocity", (), "rad s-1", "arm angular velocity at the start", when="pendulum"),
    _v("arm_touch_angle", (), "rad", "arm angle of first touch of the rigid sample", when="pendulum",
       comment="NaN when the sample never reaches the glass"),
    _v("pendulum_free_speed", (), "m s-1", "speed of the sample at the arc's lowest point without contact",
       when="pendulum", comment="also the sliding_velocity attribute of a pendulum pass"),
    _v("pendulum_touch_time", (), "s", "time of first touch of the free arm", when="pendulum",
       comment="also indentation_end_time and sliding_start_time of a pendulum pass"),
    _v("pendulum_bottom_time", (), "s", "time the free arm reaches the arc's lowest point", when="pendulum"),
)

VARIABLES = {v.name: v for v in (*COORDINATES, *TIME_SERIES, *FIELDS, *SNAPSHOT_VARIABLES,
                                 *MAP_VARIABLES, *PARAMETERS, *EVENT_VARIABLES)}
PARAMETER_NAMES = tuple(v.name for v in PARAMETERS)
EVENT_NAMES = tuple(v.name for v in EVENT_VARIABLES)

# global attributes besides the parameters above (which are global attributes too)
GLOBAL_ATTRIBUTES = {
    "Conventions": ("always", f"'{CONVENTIONS}'"),
    "title": ("always", "what the file holds (dimension, geometry)"),
    "history": ("always", "one line per writer: UTC time, detachwave version and command line"),
    "source": ("always", "the model: detachwave version, git hash, element"),
    "references": ("always", "where the variables and numerics are documented"),
    "element": ("always", "element formulation (CPE4R-like Q4 or C3D8R-like H8)"),
    "compressibility_input": ("always", "which of poisson_ratio, bulk_to_shear_ratio, d1 the config gave"),
    "contact_enforcement": ("always", "kinematic or penalty"),
    "friction_law": ("always", "coulomb or slip_weakening (contact.friction_law)"),
    "detachwave_version": ("always", "package version"),
    "git_hash": ("always", "short git hash of the source ('unknown' outside a checkout)"),
    "config": ("always", "the resolved configuration as TOML (also config.toml in the run folder)"),
    "termination": ("always", "'completed', 'interrupted' or 'unstable: ...' (why the run stopped)"),
    "loading_mode": ("pendulum", "'pendulum' (absent for the two-step procedure)"),
}


def expected_variables(dim: int = 2, *, maps: bool = False, load: str | None = None,
                       pendulum: bool = False) -> dict[str, Variable]:
    """The variables result.nc has: ``dim`` 2 or 3, ``maps`` (3D contact maps written),
    ``load`` None, "normal_force" or "mean_pressure" (the load control used), ``pendulum``
    (loading.mode = "pendulum")."""
    keep = {"always"} | ({"3d"} if dim == 3 else set()) | ({"maps"} if maps and dim == 3 else set())
    if load:
        keep |= {load, "load_control"}
    if pendulum:
        keep |= {"pendulum"}
    return {n: v for n, v in VARIABLES.items() if v.when in keep}


def expected_global_attributes(*, load: str | None = None, pendulum: bool = False) -> set[str]:
    keep = {"always"} | ({load, "load_control"} if load else set()) | ({"pendulum"} if pendulum else set())
    return {n for n, (w, _) in GLOBAL_ATTRIBUTES.items() if w in keep} | \
        {v.name for v in (*PARAMETERS, *EVENT_VARIABLES) if v.when in keep}


# -------------------------------------------------------------------- writing helpers (shared)

def compression(dims: tuple[str, ...], sizes: dict[str, int]) -> dict:
    """h5netcdf ``create_variable`` keywords (zlib level 4 + shuffle, chunks that appends along
    the first dimension fill in place) of a variable along an unlimited first dimension."""
    if len(dims) == 1:
        chunks = (TIME_CHUNK,)
    else:
        rest = tuple(int(sizes[d]) for d in dims[1:])
        chunks = (max(1, CHUNK_VALUES // max(1, int(np.prod(rest)))), *rest)
    return dict(chunks=chunks, compression="gzip", compression_opts=COMPLEVEL, shuffle=True)


def history_line(action: str = "created") -> str:
    """``"<UTC ISO time> <action> by detachwave <version>: <command line>"``."""
    from detachwave._version import __version__
    now = _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat().replace("+00:00", "Z")
    argv = list(sys.argv) or [""]
    head = Path(argv[0]).name if argv[0] not in ("", "-c", "-m") else f"python {argv[0]}".strip()
    command = " ".join([head, *argv[1:]])
    return f"{now} {action} by detachwave {__version__}: {command}"


def append_history(previous: str | None, action: str) -> str:
    line = history_line(action)
    return f"{previous}\n{line}" if previous else line


def global_attrs(attrs: dict, dim: int, *, title: str | None = None, action: str = "created") -> dict:
    """``attrs`` with the CF global attributes added (Conventions, title, history, source,
    references); values already in ``attrs`` are kept, except Conventions."""
    from detachwave._version import __version__
    out = dict(attrs)
    out["Conventions"] = CONVENTIONS
    if title is None:
        kind = ""
        if isinstance(attrs.get("config"), str):
            from detachwave.config.load import tomllib
            try:
                kind = tomllib.loads(attrs["config"]).get("geometry", {}).get("kind", "")
            except ValueError:
                kind = ""
        title = f"detachwave {dim}D simulation of elastomer frictional sliding" + (f" ({kind})" if kind else "")
    out.setdefault("title", title)
    out["history"] = append_history(out.get("history"), action)
    git = attrs.get("git_hash")
    out.setdefault("source", f"detachwave {__version__}" + (f" (git {git})" if git else "") +
                   (f", explicit dynamic finite elements, {attrs['element']}" if "element" in attrs else ""))
    out.setdefault("references", REFERENCES)
    return out


def parameter_values(attrs: dict) -> dict[str, Variable]:
    """The contract's parameters present in ``attrs`` with a numeric value: {name: Variable}."""
    out = {}
    for name in PARAMETER_NAMES:
        value = attrs.get(name)
        if value is None or isinstance(value, (str, bytes)) or np.ndim(value) != 0:
            continue
        try:
            float(value)
        except (TypeError, ValueError):
            continue
        out[name] = VARIABLES[name]
    return out


def write_parameters(h5file, attrs: dict, dim: int) -> None:
    """Write (or overwrite) the 0-d parameter variables of ``attrs`` into an open h5netcdf file,
    and the self-contact event arrays among them as 1-D variables along ``self_contact_event``."""
    for name, var in parameter_values(attrs).items():
        value = np.asarray(attrs[name]).astype(var.dtype)
        if name in h5file.variables:
            h5file.variables[name][...] = value
        else:
            h5file.create_variable(name, (), var.dtype, data=value).attrs.update(var.attrs(dim))
    for name in EVENT_NAMES:
        if name not in attrs:
            continue
        var, value = VARIABLES[name], np.asarray(attrs[name], dtype=float).reshape(-1)
        (event,) = var.dims
        if event not in h5file.dimensions:
            h5file.dimensions[event] = None
        if name not in h5file.variables:
            h5file.create_variable(name, var.dims, var.dtype, chunks=(TIME_CHUNK,)).attrs.update(var.attrs(dim))
        h5 = h5file._h5group[name]                 # resized through h5py, as the recorder's frames
        h5.resize(value.size, axis=0)
        h5[:] = value


def cf_dataset(ds, dim: int = 2, *, title: str | None = None):
    """A copy of a kymograph-schema Dataset with the contract's CF attributes: units (and flags)
    of every known variable (its own long_name is kept when it has one), the parameters of its
    attributes as 0-d variables, and the CF global attributes."""
    out = ds.copy()
    for name in list(out.variables):
        var = VARIABLES.get(str(name))
        if var is None:
            continue
        cf = var.attrs(dim)
        if out[name].attrs.get("long_name"):
            cf["long_name"] = out[name].attrs["long_name"]
        out[name].attrs.update(cf)
    for name, var in parameter_values(out.attrs).items():
        if name not in out.variables:
            out[name] = ((), np.asarray(out.attrs[name]).astype(var.dtype), var.attrs(dim))
    out.attrs = global_attrs(out.attrs, dim, title=title, action="written")
    return out


def encoding(ds) -> dict:
    """xarray ``to_netcdf`` encoding: zlib level 4 + shuffle on the variables along time."""
    enc = {}
    for name, da in ds.variables.items():
        if da.ndim >= 1 and da.dims[0] == "time" and da.dtype.kind == "f":
            kw = compression(da.dims, dict(ds.sizes))
            chunks = tuple(min(c, n) for c, n in zip(kw["chunks"], da.shape)) if da.size else None
            enc[name] = dict(zlib=True, complevel=COMPLEVEL, shuffle=True, chunksizes=chunks)
    return enc


def write_kymograph(ds, path, dim: int = 2, *, title: str | None = None) -> Path:
    """Write a kymograph-schema Dataset (e.g. the video's) as a CF netCDF4 file, compressed."""
    path = Path(path)
    out = cf_dataset(ds, dim, title=title)
    out.to_netcdf(path, engine="h5netcdf", encoding=encoding(out))
    return path


# -------------------------------------------------------------------- the other run-folder files

FRONT_COLUMNS = {
    "front_id": ("1", "front number, from 1 in order of start time"),
    "kind": ("", "stick (rear contact edge carried by the stuck surface), forward (detachment "
                 "front along the sliding direction) or rebound"),
    "t_start": ("s", "first time of the front"),
    "t_end": ("s", "last time of the front"),
    "x_start": ("m", "fitted position at t_start"),
    "x_end": ("m", "fitted position at t_end"),
    "speed_mean": ("m s-1", "|x_end - x_start| / (t_end - t_start)"),
    "speed_max": ("m s-1", "largest |dx/dt| of the fit over the front's life"),
    "speed_at_exit": ("m s-1", "|dx/dt| of the fit at t_end"),
    "ratio_to_rayleigh": ("1", "speed_mean / c_R (NaN when c_R is unknown)"),
    "ratio_to_shear": ("1", "speed_mean / c_s"),
    "ratio_to_longitudinal": ("1", "speed_mean / c_p"),
    "regime": ("", "sub_rayleigh, rayleigh_to_shear, intersonic, supersonic or unknown"),
    "fit_degree": ("1", "degree of the polynomial x(t) kept (least BIC)"),
    "fit_coefficients": ("m s-k", "space-separated polynomial coefficients, highest power first, "
                                  "in tau = t - t_start (s)"),
}

SUMMARY_KEYS = {
    "detachwave_version": "package version of the analysis",
    "window": "[t_min, t_max] (s) of the analysed frames",
    "sliding_velocity": "signed substrate velocity (m s-1), null when unknown",
    "wave_speeds": "{rayleigh_wave_speed, shear_wave_speed, longitudinal_wave_speed} (m s-1)",
    "n_fronts": "number of rows of fronts.csv",
    "fronts_by_kind": "per kind (stick, forward, rebound): count and, when > 0, median/min/max of "
                      "speed_mean, speed_max, speed_at_exit (m s-1), the three ratios (1), regimes counts",
    "frequency": "scratch-point events: source, n_events, mean, uncertainty, spectral_peak, "
                 "spectral_resolution (Hz), relative_difference, consistent, events_per_cycle, "
                 "forward_front_crossings, forward_front_frequency, forward_front_uncertainty (Hz); "
                 "null without a scratch signal",
    "events": "A, B, C, D (s) and plateau_force, equilibrium_force (N m-1 in 2D, N in 3D) of the "
              "first train (Fig. 3c); null without a forward front or a tangential force",
    "stick_slip": "slip_total, slip_in_contact (m), fraction_in_contact (1), time_fraction "
                  "{open, stick, slip} (1) of the tracked point; null without tracked data",
    "normal_force_bias": "per snapshot: symmetry measures of node_normal_force; null without it",
    "options": "the front-tracking options used (FrontOptions)",
    "notes": "assumptions made and data found missing",
}


def config_table() -> list[tuple[str, str, str, str]]:
    """(section.key, default, unit, description) of every key of defaults.toml, in file order,
    from the comments there (``# unit, description``; continuation comment lines joined)."""
    import re

    from detachwave.config.load import default_dict, defaults_text
    rows, section = [], ""
    values = default_dict()
    for line in defaults_text().splitlines():
        stripped = line.strip()
        if stripped.startswith("[") and stripped.endswith("]"):
            section = stripped[1:-1]
            continue
        if stripped.startswith("#") and rows and rows[-1][0].startswith(section + ".") and line.startswith(" "):
            key, default, unit, text = rows[-1]
            rows[-1] = (key, default, unit, f"{text} {stripped.lstrip('#').strip()}")
            continue
        m = re.match(r"^([A-Za-z_][A-Za-z0-9_]*)\s*=\s*([^#]*?)\s*(?:#\s*(.*))?$", line)
        if not m or not section:
            continue
        key, comment = m.group(1), (m.group(3) or "").strip()
        unit, text = "", comment
        u = re.match(r"^([^\s,]+), (.*)$", comment)
        if u:
            unit, text = u.group(1), u.group(2)
        rows.append((f"{section}.{key}", _toml_value(values[section][key]), unit, text))
    return rows + _schema_only_rows({r[0] for r in rows})


# keys of the schema that defaults.toml leaves unset (alternatives to a key it sets)
SCHEMA_ONLY = {
    "material.poisson_ratio": ("1", "Poisson's ratio nu (small-strain limit), instead of bulk_to_shear_ratio"),
    "material.d1": ("1/Pa", "Abaqus D1 = 2/K, instead of bulk_to_shear_ratio"),
}
UNSET = "(unset)"


def _schema_only_rows(in_defaults: set[str]) -> list[tuple[str, str, str, str]]:
    from detachwave.config.schema import Config
    rows = []
    for section, field in Config.model_fields.items():
        for key in field.annotation.model_fields:
            name = f"{section}.{key}"
            if name not in in_defaults:
                unit, text = SCHEMA_ONLY.get(name, ("", "(not in defaults.toml)"))
                rows.append((name, UNSET, unit, text))
    return rows


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    return repr(value)


# -------------------------------------------------------------------- the page

def _units_cell(var: Variable) -> str:
    u2, u3 = var.units_for(2), var.units_for(3)
    if u2 is None:
        return "(string)"
    return f"`{u2}`" if u2 == u3 else f"`{u2}` (2D), `{u3}` (3D)"


def _var_rows(variables) -> list[str]:
    rows = ["| name | dims | units | long_name | present | notes |", "|---|---|---|---|---|---|"]
    for v in variables:
        notes = []
        if v.flags:
            notes.append("flags: " + ", ".join(f"{int(val)} = {m}" for val, m in v.flags))
        if v.comment:
            notes.append(v.comment)
        dims = "(" + ", ".join(v.dims) + ")" if v.dims else "0-d"
        rows.append(f"| `{v.name}` | {dims} | {_units_cell(v)} | {_md_escape(v.long_name)} | {WHEN[v.when]} | "
                    f"{_md_escape('; '.join(notes))} |")
    return rows


def _md_escape(text: str) -> str:
    return text.replace("|", "\\|")


def render() -> str:
    """The Markdown page docs/results-contract.md."""
    lines = [
        "# Results contract",
        "",
        "<!-- generated by `python -m detachwave.contract > docs/results-contract.md`; do not edit: "
        "tests/test_contract_docs.py checks this page against the code -->",
        "",
        "What a run folder holds: `result.nc` (2D and 3D), `fronts.csv`, `summary.json` and "
        "`config.toml`; `detachwave video` writes `kymograph.nc` in the same kymograph schema. "
        "Units are SI, written as CF (UDUNITS) strings: `N m-1` is N/m, `m2` is m^2, `1` is "
        "dimensionless. 2D forces and energies are per unit depth (`N m-1`, `J m-1`); in 3D they "
        "are `N` and `J`.",
        "",
        "## result.nc",
        "",
        f"netCDF4 (HDF5) written through h5netcdf, following the CF conventions (`Conventions = "
        f"\"{CONVENTIONS}\"`). Open it with `detachwave.open_result(path)` (lazy: variables are read "
        "when used), `xarray.open_dataset(path)` or the netCDF4 library. The `(time, x)` fields "
        f"and the time series are compressed with zlib level {COMPLEVEL} and the shuffle filter, in "
        f"chunks of {CHUNK_VALUES} values (a few hundred frames) for the fields and {TIME_CHUNK} "
        "frames for the time series, so the frames appended every `output.flush_frames` fill "
        "the chunks in place.",
        "",
        "### Dimensions",
        "",
        "| name | present | meaning |",
        "|---|---|---|",
    ]
    lines += [f"| `{n}` | {WHEN[w]} | {m} |" for n, (w, m) in DIMENSIONS.items()]
    sections = (("Coordinates", COORDINATES, ""), ("Time series", TIME_SERIES, ""),
                ("Kymograph fields", FIELDS, ""), ("Normal nodal force snapshots", SNAPSHOT_VARIABLES, ""),
                ("Contact maps (3D)", MAP_VARIABLES, ""),
                ("Self-contact events", EVENT_VARIABLES,
                 "Each is also a global attribute of the same name (an array)."),
                ("Parameters (0-d variables)", PARAMETERS,
                 "Each is also a global attribute of the same name (without units), which the analysis reads."))
    for title, variables, intro in sections:
        lines += ["", f"### {title}", ""] + ([intro, ""] if intro else []) + _var_rows(variables)
    lines += ["", "### Other global attributes", "", "| name | present | meaning |", "|---|---|---|"]
    lines += [f"| `{n}` | {WHEN[w]} | {_md_escape(m)} |" for n, (w, m) in GLOBAL_ATTRIBUTES.items()]
    lines += ["", "## kymograph.nc (video)", "",
              "The same schema and CF attributes (written by `detachwave.contract.write_kymograph`): "
              "`time`, `x`, `contact(time, x)` (normalised TIR brightness, 0..1) and "
              "`contact_area(time)` (`m2`, largest contact patch), the global attributes `frame` "
              "('sample' or 'lab') and `sliding_velocity` (signed substrate velocity in that frame), "
              "the wave speeds when a material is given (0-d variables too), and the video's "
              "provenance (`video_file`, `video_format`, `pixel_size`, `frame_interval`, ...).",
              "", "## fronts.csv", "",
              "One row per front, in this column order (written by `detachwave.analysis.write_outputs`).",
              "", "| column | units | meaning |", "|---|---|---|"]
    lines += [f"| `{c}` | {f'`{u}`' if u else '(text)'} | {_md_escape(m)} |" for c, (u, m) in FRONT_COLUMNS.items()]
    lines += ["", "## summary.json", "", "Top-level keys (written by `detachwave.analysis.write_outputs`).",
              "", "| key | content |", "|---|---|"]
    lines += [f"| `{k}` | {_md_escape(m)} |" for k, m in SUMMARY_KEYS.items()]
    lines += ["", "## Config keys", "",
              "From `src/detachwave/config/defaults.toml` (`detachwave config show` prints the file); "
              "`config.toml` in a run folder holds the resolved values.", "",
              "| key | default | unit | meaning |", "|---|---|---|---|"]
    lines += [f"| `{k}` | {d if d == UNSET else f'`{_md_escape(d)}`'} | {u} | {_md_escape(t)} |"
              for k, d, u, t in config_table()]
    return "\n".join(lines) + "\n"


def main() -> None:
    sys.stdout.write(render())


if __name__ == "__main__":
    main()

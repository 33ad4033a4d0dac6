"""The far-field sound pressure of the fluctuating contact force: a compact dipole (Curle 1955).

A force ``F(t)`` acting on the air at a point radiates, at a listener at ``x`` (distance
``r = |x|``, direction ``n = x / r``), the pressure of a point dipole::

    p(x, t) = x_i / (4 pi r**2) [ (1/c0) dF_i/dt(t - r/c0) + F_i(t - r/c0) / r ]

The second term is the near field; it falls off as ``1/r**2`` and is ``1/(k r)`` of the first at
wavenumber ``k = 2 pi f / c0`` (at 1 m: below 10 % above 546 Hz, below 1 % above 5.5 kHz). It is
dropped: this module computes the far field (Curle's compact-source result)::

    p(x, t) = n . dF/dt (t - r/c0) / (4 pi c0 r)

The force is the run's contact force on the elastomer (``tangential_force``, in 3D also
``tangential_force_y``, and ``normal_force`` along the contact normal, +y in 2D, +z in 3D). In 2D
the file holds forces per unit depth (N/m); they are multiplied by a depth ``L_z`` (m), stated in
the output's metadata (default: the contact length at the start of sliding, the extent across
the sliding direction of the 3D contact the plane-strain slice stands for; docs/sound.md). Only
the fluctuation radiates: the mean force over the rendered window is removed before
differentiating (it has no time derivative, so this only keeps rounding out).

The time derivative: the force is recorded at the solver's frames, which are not evenly spaced
(a frame is the first step past each frame time). A not-a-knot cubic spline through the
recorded samples is differentiated analytically and evaluated on a uniform grid at
``fs_u = M * 48 kHz`` (``M`` the smallest integer with ``fs_u`` at least the record's sampling
rate). On evenly spaced knots the spline's slope has the gain ``3 sin(theta) / (theta (2 + cos
theta)) = 1 - theta**4/180 + ...`` (``theta = 2 pi f h``) against the exact ``2 pi f``: at
``h = 1 us`` and 20 kHz, 1.4e-6. Between knots the slope's error repeats at the knot rate and
lands, with the resampling, far above the audible band, where the anti-aliasing filter removes
it (:mod:`detachwave.sound.render`). :func:`derivative_gain_error` measures the whole step on a
tone on the record's own time grid; the rendered metadata report it at 20 kHz.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from detachwave.errors import UserInputError

C0_AIR = 343.0                # m/s, speed of sound in air at 20 C
OUTPUT_RATE = 48000           # Hz, the WAV's sampling rate
P_REF = 20e-6                 # Pa, reference sound pressure (dB SPL)


@dataclass
class ForceSeries:
    """A contact force history in newtons (2D forces times the depth).

    ``time`` (s, increasing), ``components`` (name -> N along ``axes``), ``dim`` (2 or 3),
    ``depth`` (m, 2D only; None in 3D), ``depth_source`` (how the depth was chosen), ``source``
    (where it came from)."""

    time: np.ndarray
    components: dict[str, np.ndarray]
    dim: int
    depth: float | None = None
    depth_source: str = ""
    source: str = "result"
    notes: list[str] = field(default_factory=list)

    @property
    def sampling_rate(self) -> float:
        """The record's sampling rate (Hz): 1 / median frame interval."""
        return float(1.0 / np.median(np.diff(self.time)))


AXES_2D = ("tangential_force", "normal_force")                          # x, y (normal)
AXES_3D = ("tangential_force", "tangential_force_y", "normal_force")    # x, y, z (normal)


def _dimension(ds, source: str) -> int:
    units = str(ds["normal_force"].attrs.get("units", "")).replace("/", " ").split()
    if units in (["N", "m-1"], ["N", "m"]):
        return 2
    if units == ["N"]:
        return 3
    dim = ds.attrs.get("dimension")
    if dim in (2, 3):
        return int(dim)
    if "tangential_force_y" in ds:
        return 3
    raise UserInputError(f"{source}: normal_force has units {ds['normal_force'].attrs.get('units')!r} and the "
                         "file has no 'dimension' attribute, so whether the forces are per unit depth (2D, "
                         "'N m-1') or total (3D, 'N') is unknown; give the units attribute 'N m-1' or 'N'.")


def contact_length_at_sliding_start(ds) -> float | None:
    """The contact length (m) at the start of sliding (``sliding_start_time``; else the first
    frame with contact), or None without ``contact_length``."""
    if "contact_length" not in ds:
        return None
    length = np.asarray(ds["contact_length"].values, float)
    time = np.asarray(ds["time"].values, float)
    t0 = ds.attrs.get("sliding_start_time")
    if t0 is not None and np.isfinite(t0):
        value = float(np.interp(float(t0), time, length))
    else:
        positive = length[np.isfinite(length) & (length > 0)]
        value = float(positive[-1]) if positive.size else float("nan")
    return value if np.isfinite(value) and value > 0 else None


def read_forces(ds, *, depth: float | None = None, source: str = "result") -> ForceSeries:
    """The contact force history of a result dataset (the results contract's ``time``,
    ``normal_force``, ``tangential_force`` and in 3D ``tangential_force_y``) in newtons.

    ``depth`` (m): the depth of a 2D run (its forces are per unit depth); None takes the contact
    length at the start of sliding. Frames with a repeated time keep their last value; the record
    is cut at its first non-finite force. UserInputError without the forces, with fewer than 16
    frames, or with a bad depth.
    """
    missing = [n for n in ("time", "normal_force", "tangential_force") if n not in ds.variables]
    if missing:
        raise UserInputError(
            f"{source}: no contact force history: the variable(s) {', '.join(missing)} are missing. "
            "'detachwave sound' needs a result file with time, normal_force and tangential_force "
            "(a run's result.nc, docs/results-contract.md); a video's kymograph.nc has no forces.")
    dim = _dimension(ds, source)
    axes = AXES_3D if dim == 3 else AXES_2D
    time = np.asarray(ds["time"].values, float)
    comps = {}
    for name in axes:
        comps[name] = (np.asarray(ds[name].values, float) if name in ds
                       else np.zeros_like(time))           # a 3D file without F_y: no y force
    notes = []
    finite = np.isfinite(time)
    for v in comps.values():
        finite &= np.isfinite(v)
    if not finite.all():
        first_bad = int(np.argmin(finite))
        notes.append(f"the record is cut at frame {first_bad} (t = {time[first_bad]:.6g} s), its first "
                     "non-finite force or time")
        time = time[:first_bad]
        comps = {k: v[:first_bad] for k, v in comps.items()}
    # repeated times (a resumed run writes the frame at the restart twice): keep the last
    if time.size and np.any(np.diff(time) <= 0):
        order = np.argsort(time, kind="stable")
        idx = order[np.append(np.diff(time[order]) > 0, True)]
        notes.append(f"{time.size - idx.size} frame(s) with a repeated time dropped (the last kept)")
        time = time[idx]
        comps = {k: v[idx] for k, v in comps.items()}
    if time.size < 16:
        raise UserInputError(f"{source}: the force history has {time.size} usable frame(s); at least 16 "
                             "are needed to compute a sound pressure.")
    depth_source = ""
    if dim == 2:
        if depth is None:
            depth = contact_length_at_sliding_start(ds)
            if depth is None:
                raise UserInputError(
                    f"{source}: a 2D result (forces per unit depth, N/m) needs a depth to turn them into "
                    "forces, and the file has no contact_length to take it from; give it with --depth "
                    "METRES (e.g. 0.0095 for the paper's contact, or 0.04 for the sample's diameter).")
            depth_source = "contact length at the start of sliding (contact_length at sliding_start_time)"
        else:
            depth_source = "given (--depth)"
        depth = float(depth)
        if not (np.isfinite(depth) and depth > 0):
            raise UserInputError(f"--depth {depth!r}: the depth of a 2D run must be a positive length in "
                                 "metres (the extent of the contact across the sliding direction).")
        comps = {k: v * depth for k, v in comps.items()}
    else:
        depth = None
        depth_source = "3D: forces in N as recorded"
    return ForceSeries(time, comps, dim, depth, depth_source, source, notes)


def forces_from_arrays(time, force_x=None, force_normal=None, force_y=None) -> ForceSeries:
    """A 3D-style :class:`ForceSeries` (N) from arrays: the tangential force along x, the normal
    force, the tangential force along y (each optional, zero when None)."""
    time = np.asarray(time, float)
    zero = np.zeros_like(time)
    comps = {"tangential_force": zero if force_x is None else np.asarray(force_x, float),
             "tangential_force_y": zero if force_y is None else np.asarray(force_y, float),
             "normal_force": zero if force_normal is None else np.asarray(force_normal, float)}
    return ForceSeries(time, comps, 3, None, "given as forces in N", "arrays")


def listener_direction(dim: int, angle_deg: float = 0.0, azimuth_deg: float = 0.0) -> dict[str, float]:
    """The unit vector from the contact to the listener, as weights of the force components.

    ``angle_deg``: the polar angle from the contact normal (0: on the normal axis; 90: in the
    contact plane), towards +x (the sliding direction); ``azimuth_deg`` (3D): the angle of the
    listener's projection on the contact plane from +x towards +y."""
    for name, value, lo, hi in (("--angle", angle_deg, 0.0, 180.0), ("--azimuth", azimuth_deg, -360.0, 360.0)):
        if not (np.isfinite(value) and lo <= value <= hi):
            raise UserInputError(f"{name} {value!r}: the listener's {name[2:]} must be a number of degrees "
                                 f"from {lo:g} to {hi:g}.")
    th, ph = math.radians(angle_deg), math.radians(azimuth_deg)
    if dim == 2:
        return {"tangential_force": math.sin(th), "normal_force": math.cos(th)}
    return {"tangential_force": math.sin(th) * math.cos(ph), "tangential_force_y": math.sin(th) * math.sin(ph),
            "normal_force": math.cos(th)}


def check_distance(distance: float, c0: float) -> None:
    if not (np.isfinite(distance) and distance > 0):
        raise UserInputError(f"--distance {distance!r}: the listener's distance from the contact must be a "
                             "positive length in metres (default 1).")
    if not (np.isfinite(c0) and c0 > 0):
        raise UserInputError(f"--c0 {c0!r}: the speed of sound must be a positive speed in m/s "
                             "(default 343, air at 20 C).")


def uniform_factor(sampling_rate: float, output_rate: int = OUTPUT_RATE) -> int:
    """``M``: the smallest integer with ``M * output_rate`` at least ``sampling_rate`` (>= 1)."""
    return max(1, int(math.ceil(sampling_rate / output_rate * (1 - 1e-9))))


@dataclass
class UniformPressure:
    """The far-field pressure (Pa) on a uniform grid at ``rate`` (Hz), starting at emission time
    ``t0`` (s, the record's time; the listener hears it ``delay = r / c0`` later)."""

    pressure: np.ndarray
    rate: float
    t0: float
    delay: float
    factor: int
    mean_force: dict[str, float]

    @property
    def time(self) -> np.ndarray:
        return self.t0 + np.arange(self.pressure.size) / self.rate


def projected_force(forces: ForceSeries, direction: dict[str, float]) -> np.ndarray:
    """``n . F(t)`` (N)."""
    out = np.zeros_like(forces.time)
    for name, weight in direction.items():
        if weight != 0.0:
            out += weight * forces.components[name]
    return out


def spline_derivative(time: np.ndarray, values: np.ndarray, t_eval: np.ndarray) -> np.ndarray:
    """d(values)/dt at ``t_eval`` from the not-a-knot cubic spline through (time, values)."""
    from scipy.interpolate import CubicSpline
    return CubicSpline(time, values, bc_type="not-a-knot")(t_eval, 1)


def far_field_pressure(forces: ForceSeries, *, distance: float = 1.0, angle_deg: float = 0.0,
                       azimuth_deg: float = 0.0, c0: float = C0_AIR,
                       output_rate: int = OUTPUT_RATE) -> UniformPressure:
    """The far-field dipole pressure (module docstring) on the uniform grid at ``M * output_rate``."""
    check_distance(distance, c0)
    direction = listener_direction(forces.dim, angle_deg, azimuth_deg)
    t = forces.time
    f_n = projected_force(forces, direction)
    mean = {k: float(np.mean(v)) for k, v in forces.components.items()}
    f_n = f_n - f_n.mean()
    m = uniform_factor(forces.sampling_rate, output_rate)
    rate = float(m * output_rate)
    n = int(np.floor((t[-1] - t[0]) * rate * (1 + 1e-12))) + 1
    t_u = t[0] + np.arange(n) / rate
    t_u[-1] = min(t_u[-1], t[-1])
    dfdt = spline_derivative(t, f_n, t_u)
    p = dfdt / (4.0 * math.pi * c0 * distance)
    return UniformPressure(p, rate, float(t[0]), distance / c0, m, mean)


def derivative_gain_error(time: np.ndarray, frequency: float, output_rate: int = OUTPUT_RATE) -> float:
    """The relative amplitude error of the spline derivative (evaluated as in
    :func:`far_field_pressure`) for a tone of ``frequency`` (Hz) sampled at ``time``: the tone's
    least-squares amplitude in the derivative over the exact ``2 pi f`` (away from the ends),
    minus 1."""
    time = np.asarray(time, float)
    w = 2 * math.pi * frequency
    rate = uniform_factor(1.0 / np.median(np.diff(time)), output_rate) * output_rate
    t_u = time[0] + np.arange(int((time[-1] - time[0]) * rate)) / rate
    edge = max(10.0 / frequency, 20 * float(np.median(np.diff(time))))
    t_u = t_u[(t_u > time[0] + edge) & (t_u < time[-1] - edge)]
    if t_u.size < 8:
        return float("nan")
    d = spline_derivative(time, np.sin(w * time), t_u)
    basis = np.column_stack([np.cos(w * t_u), np.sin(w * t_u)])
    coef, *_ = np.linalg.lstsq(basis, d, rcond=None)
    return float(np.hypot(*coef) / w - 1.0)

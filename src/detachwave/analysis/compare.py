"""Several kymographs on common axes: a simulation (two-step or pendulum pass) beside a recording.

``detachwave compare SOURCE ... -o DIR`` (and :func:`compare`) takes run folders (``result.nc``),
video run folders (``kymograph.nc``, the sample-frame kymograph of ``detachwave video``) or
kymograph-schema files, runs the same front analysis on each (:func:`detachwave.analysis.analyze`)
and puts them in one frame of reference:

* **direction**: the substrate moves along +x in every panel. A source whose substrate moves along
  -x (a recording's sample frame for the automatic centre line) is mirrored, x -> -x, with its
  fronts; the analysis itself runs on the source as it is (it reads the sign of
  ``sliding_velocity``), so the fronts' kinds do not depend on the mirroring.
* **time origin** (``align``): ``contact`` (default) the first frame in which some point is in
  contact (``contact >= 0.5``): the first touch of a pendulum pass or of a recording;
  ``sliding`` the ``sliding_start_time`` attribute (a two-step run's start of sliding; a pendulum
  run's first touch of the free arm); ``none`` the file's own times.

What is compared is what both kinds of source measure the same way: the fronts by kind, the
forward fronts' median speed and its ratio to c_R (where the source knows its material), and the
forward fronts' crossing frequency at x = 0 (the sample's lowest point in a simulation, the patch
centre in a recording). All in SI units (s, m, m/s, Hz).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from detachwave.errors import UserInputError

ALIGNMENTS = ("contact", "sliding", "none")
CONTACT_LEVEL = 0.5          # a point is in contact where contact >= this (the analysis' threshold)
KYMOGRAPH_FILES = ("kymograph.nc", "result.nc")   # what a folder is searched for, in this order
# the attributes that are instants of the run (s), moved with the time origin (durations such as
# wall_time are not)
INSTANTS = ("indentation_end_time", "sliding_start_time", "pendulum_touch_time", "pendulum_bottom_time")
EXTENT_MARGIN = 0.25         # the default x window: the contact's extent and a quarter of it each side


@dataclass(frozen=True, eq=False)
class Source:
    """One compared kymograph, in the common frame.

    ``ds`` is the dataset with its time shifted by ``origin`` (s) and, if ``mirrored``, x -> -x
    and ``sliding_velocity`` negated; ``fronts`` the analysis' fronts in the same frame (times in
    s from the origin, positions in m); ``analysis`` the analysis of the source as read."""

    label: str
    path: Path
    ds: xr.Dataset
    fronts: pd.DataFrame
    analysis: object
    origin: float
    mirrored: bool

    @property
    def kind(self) -> str:
        """``recording`` (a ``detachwave video`` kymograph) or ``simulation``."""
        return "recording" if "video_file" in self.ds.attrs else "simulation"

    @property
    def duration(self) -> float:
        """Time from the origin to the last frame (s)."""
        return float(self.ds["time"].values[-1])

    def row(self) -> dict:
        """The comparison's numbers for this source (SI units; NaN where not measured)."""
        fronts, a = self.analysis.fronts, self.analysis
        forward = fronts[fronts["kind"] == "forward"] if len(fronts) else fronts
        c_r = float(a.speeds.rayleigh) if np.isfinite(a.speeds.rayleigh) else np.nan
        median = float(forward["speed_mean"].median()) if len(forward) else np.nan
        freq = a.frequency
        crossings = 0 if freq is None else int(np.size(freq.front_crossing_times))
        return {"label": self.label, "kind": self.kind, "path": str(self.path),
                "loading_mode": str(self.ds.attrs.get("loading_mode", "")),
                "sliding_velocity_m_s": abs(float(a.sliding_velocity)),
                "origin_s": self.origin, "mirrored": self.mirrored, "duration_s": self.duration,
                "forward_fronts": int(len(forward)),
                "rebound_fronts": int((fronts["kind"] == "rebound").sum()) if len(fronts) else 0,
                "stick_fronts": int((fronts["kind"] == "stick").sum()) if len(fronts) else 0,
                "forward_median_speed_m_s": median,
                "forward_max_speed_m_s": float(forward["speed_mean"].max()) if len(forward) else np.nan,
                "forward_median_over_c_R": median / c_r if np.isfinite(c_r) and c_r > 0 else np.nan,
                "rayleigh_wave_speed_m_s": c_r,
                "forward_crossings": crossings,
                "crossing_frequency_Hz": float(freq.front_mean) if freq is not None and crossings >= 3 else np.nan,
                "crossing_frequency_se_Hz": float(freq.front_uncertainty) if freq is not None and crossings >= 3
                else np.nan}


def resolve(path) -> Path:
    """The kymograph file of ``path``: the file itself, or a folder's ``kymograph.nc`` (a video
    run) or ``result.nc`` (a simulation run). UserInputError otherwise."""
    path = Path(path)
    if path.is_dir():
        for name in KYMOGRAPH_FILES:
            if (path / name).is_file():
                return path / name
        raise UserInputError(f"{path}: a folder with neither {' nor '.join(KYMOGRAPH_FILES)}; give a run folder "
                             "('detachwave run' or 'demo'), a video run folder ('detachwave video') or a "
                             "kymograph-schema .nc file.")
    if not path.exists():
        raise UserInputError(f"{path}: no such file or folder; give a run folder, a video run folder or a "
                             "kymograph-schema .nc file.")
    return path


def time_origin(ds: xr.Dataset, align: str, source: str = "dataset") -> float:
    """The time (s) that becomes t = 0 under ``align`` (:data:`ALIGNMENTS`)."""
    if align not in ALIGNMENTS:
        raise UserInputError(f"--align {align!r}: choose one of {', '.join(ALIGNMENTS)}.")
    t = np.asarray(ds["time"].values, float)
    if align == "none":
        return 0.0
    if align == "sliding":
        value = ds.attrs.get("sliding_start_time")
        if value is None or not np.isfinite(float(value)):
            raise UserInputError(f"{source}: no 'sliding_start_time' attribute (a recording has none); use "
                                 "--align contact (the first frame with contact) or --align none.")
        return float(value)
    contact = np.nan_to_num(np.asarray(ds["contact"].transpose("time", "x").values, float))
    touching = np.flatnonzero((contact >= CONTACT_LEVEL).any(axis=1))
    if not touching.size:
        raise UserInputError(f"{source}: no frame has contact >= {CONTACT_LEVEL} anywhere, so there is no first "
                             "touch to align on; use --align sliding or --align none.")
    return float(t[touching[0]])


def _mirror_fronts(fronts: pd.DataFrame) -> pd.DataFrame:
    """x -> -x of a fronts table: positions, signed speeds and the fit x(t - t_start)."""
    out = fronts.copy()
    for name in ("x_start", "x_end"):
        if name in out:
            out[name] = -out[name]
    if "fit_coefficients" in out:
        out["fit_coefficients"] = [" ".join(repr(-float(c)) for c in str(s).split())
                                   for s in out["fit_coefficients"]]
    return out


def frame(ds: xr.Dataset, fronts: pd.DataFrame, origin: float, mirror: bool) -> tuple[xr.Dataset, pd.DataFrame]:
    """``ds`` and its ``fronts`` with t -> t - origin and, if ``mirror``, x -> -x (and the
    substrate's velocity negated). The instants among the attributes (:data:`INSTANTS`) move with
    the origin."""
    out = ds.assign_coords(time=ds["time"] - origin)
    out["time"].attrs = dict(ds["time"].attrs)
    attrs = dict(ds.attrs)
    for key in INSTANTS:
        if key in attrs:
            attrs[key] = float(attrs[key]) - origin
    fronts = fronts.copy()
    for name in ("t_start", "t_end"):
        if name in fronts:
            fronts[name] = fronts[name] - origin
    if mirror:
        out = out.assign_coords(x=-out["x"]).sortby("x")
        out["x"].attrs = dict(ds["x"].attrs)
        for key in ("sliding_velocity", "sample_velocity"):
            if key in attrs:
                attrs[key] = -float(attrs[key])
        fronts = _mirror_fronts(fronts)
    out.attrs = attrs
    return out, fronts


def load(path, label: str | None = None, align: str = "contact") -> Source:
    """Read, analyse and frame one source (the substrate along +x, time from ``align``'s origin)."""
    from detachwave.analysis import analyze
    from detachwave.analysis.kymograph import open_kymograph, substrate_direction
    file = resolve(path)
    ds = open_kymograph(file)
    analysis = analyze(ds)
    origin = time_origin(ds, align, str(file))
    mirror = substrate_direction(ds) < 0
    framed, fronts = frame(ds, analysis.fronts, origin, mirror)
    name = label or (file.parent.name if file.name in KYMOGRAPH_FILES else file.stem)
    return Source(name, file, framed, fronts, analysis, origin, mirror)


def check_window(x_range=None, duration=None) -> None:
    """Refuse an x window (m) that is not increasing and a duration (s) that is not positive."""
    if x_range is not None and not float(x_range[1]) > float(x_range[0]):
        raise UserInputError(f"--x-range {x_range[0]}:{x_range[1]}: X1 must be larger than X0 (m).")
    if duration is not None and not float(duration) > 0:
        raise UserInputError(f"--duration {duration}: must be > 0 (s from the time origin).")


def check_options(paths, labels=None, align: str = "contact", x_range=None, duration=None) -> list[Path]:
    """Refuse bad options before any source is analysed; returns the sources' kymograph files."""
    paths = list(paths)
    if not paths:
        raise UserInputError("compare: give at least one source (two to compare).")
    if labels and len(labels) != len(paths):
        raise UserInputError(f"--labels: {len(labels)} labels for {len(paths)} sources; give one label per "
                             "source, comma-separated, in the order of the sources.")
    if align not in ALIGNMENTS:
        raise UserInputError(f"--align {align!r}: choose one of {', '.join(ALIGNMENTS)}.")
    check_window(x_range, duration)
    files = [resolve(p) for p in paths]
    if len({str(f.resolve()) for f in files}) < len(files):
        raise UserInputError("compare: a source is given twice.")
    return files


def compare(paths, labels=None, align: str = "contact") -> list[Source]:
    """:func:`load` every path (``labels``: one per path, default the folder's name)."""
    files = check_options(paths, labels, align)
    return [load(f, name, align) for f, name in zip(files, list(labels) if labels else [None] * len(files))]


def contact_extent(ds: xr.Dataset):
    """(x_min, x_max) (m) of the points that are ever in contact (contact >= 0.5); None if none."""
    contact = np.nan_to_num(np.asarray(ds["contact"].transpose("time", "x").values, float))
    ever = np.flatnonzero((contact >= CONTACT_LEVEL).any(axis=0))
    if not ever.size:
        return None
    x = np.asarray(ds["x"].values, float)
    return float(x[ever[0]]), float(x[ever[-1]])


def common_window(sources, x_range=None, duration=None) -> tuple[tuple[float, float], tuple[float, float]]:
    """The shared axes: x (m) the overlap of the sources' x ranges, narrowed to where any of them
    is ever in contact and a quarter of that extent each side (or ``x_range``); t (s) the
    overlap of their times after framing, from the latest first frame to the earliest last one
    (or from 0, the origin, to ``duration``). UserInputError if they do not overlap."""
    check_window(x_range, duration)
    if x_range is None:
        lo = max(float(s.ds["x"].min()) for s in sources)
        hi = min(float(s.ds["x"].max()) for s in sources)
        if not hi > lo:
            raise UserInputError("compare: the sources' x ranges do not overlap; give --x-range X0:X1 (m).")
        extents = [contact_extent(s.ds) for s in sources]
        extents = [e for e in extents if e is not None]
        if extents:                 # where any source is ever in contact, with a margin of a quarter
            a, b = min(e[0] for e in extents), max(e[1] for e in extents)
            pad = EXTENT_MARGIN * (b - a)
            lo, hi = max(lo, a - pad), min(hi, b + pad)
        x_range = (lo, hi)
    window = (max(float(s.ds["time"].values[0]) for s in sources), min(s.duration for s in sources)) \
        if duration is None else (0.0, float(duration))
    if not window[1] > window[0]:
        raise UserInputError(f"compare: the sources share no time after framing ({window[0]:.4g} to "
                             f"{window[1]:.4g} s); choose another --align or give --duration.")
    return (float(x_range[0]), float(x_range[1])), window


def table(sources) -> pd.DataFrame:
    """One row per source (:meth:`Source.row`)."""
    return pd.DataFrame([s.row() for s in sources])

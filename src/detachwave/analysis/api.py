"""``analyze(ds) -> Analysis``: every measurement of the paper from one kymograph-schema dataset."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import xarray as xr

from detachwave.analysis.edges import detect_edges
from detachwave.analysis.events import ForceEvents, locate_events
from detachwave.analysis.frequency import FrequencyResult, analyze_frequency
from detachwave.analysis.fronts import FrontOptions, classify_tracks
from detachwave.analysis.kymograph import (CharacteristicSpeeds, characteristic_speeds,
                                           prepare_kymograph, scratch_signal, sliding_velocity)
from detachwave.analysis.normal_force import analyze_normal_force
from detachwave.analysis.stickslip import StickSlip, analyze_stick_slip
from detachwave.analysis.tracking import Trajectory, link_edges
from detachwave.errors import UserInputError

WINDOW_OPTIONS = ("t_min", "t_max", "scratch_x")


@dataclass(frozen=True, eq=False)
class Analysis:
    """Results of :func:`analyze` (SI units; times in s, positions in m, speeds in m/s).

    Attributes
    ----------
    fronts : DataFrame
        One row per front, the columns of fronts.csv (docs/results-contract.md).
    trajectories : tuple of Trajectory
        Every linked edge track (cut at changes of motion), with ``status`` and ``front_id``.
    frequency : FrequencyResult or None
        Scratch-point events, mean frequency, spectrum (None without a scratch signal).
    events : ForceEvents or None
        A-D of Fig. 3c (None without tangential force or forward front).
    stick_slip : StickSlip or None
        Slip of the tracked point (None without tracked data).
    normal_force_bias : dict or None
        Symmetry measures per snapshot (None without nodal forces).
    speeds : CharacteristicSpeeds
        c_R, c_s, c_p (NaN when unknown).
    sliding_velocity : float
        Signed substrate velocity (m/s; NaN when unknown).
    window : (float, float)
        Time window analysed (s).
    options : FrontOptions
    notes : tuple of str
        Assumptions made and data found missing.
    """

    fronts: pd.DataFrame
    trajectories: tuple[Trajectory, ...]
    frequency: FrequencyResult | None
    events: ForceEvents | None
    stick_slip: StickSlip | None
    normal_force_bias: dict | None
    speeds: CharacteristicSpeeds
    sliding_velocity: float
    window: tuple[float, float]
    options: FrontOptions = field(default_factory=FrontOptions)
    notes: tuple[str, ...] = ()

    def summary(self) -> dict:
        """JSON-serialisable digest (see :func:`detachwave.analysis.summary.summarize`)."""
        from detachwave.analysis.summary import summarize
        return summarize(self)


def _split_options(options: dict) -> tuple[FrontOptions, dict]:
    names = {f.name for f in dataclasses.fields(FrontOptions)}
    unknown = set(options) - names - set(WINDOW_OPTIONS)
    if unknown:
        raise UserInputError(f"analyze(): unknown option(s) {sorted(unknown)}; allowed are "
                             f"{sorted(names | set(WINDOW_OPTIONS))}.")
    front = FrontOptions(**{k: v for k, v in options.items() if k in names})
    return front, {k: options[k] for k in WINDOW_OPTIONS if k in options}


def _notes(ds: xr.Dataset, speeds: CharacteristicSpeeds, velocity: float, kymo) -> list[str]:
    notes = []
    if not speeds.known:
        notes.append("wave speeds missing: ratios are NaN and regimes 'unknown'")
    if not np.isfinite(velocity):
        notes.append("sliding_velocity missing: the substrate is assumed to move along +x")
    if kymo.dropped_frames:
        notes.append(f"{kymo.dropped_frames} all-NaN frames skipped")
    if kymo.time.size < 2:
        notes.append("fewer than two frames in the window: no fronts can be tracked")
    return notes


def analyze(ds: xr.Dataset, **options) -> Analysis:
    """Track, fit and classify the fronts of a kymograph and measure forces, events, stick-slip,
    frequency and the normal-force bias wherever the data allow.

    Parameters
    ----------
    ds : xarray.Dataset
        Kymograph schema (docs/results-contract.md): ``contact(time, x)``; optional forces, tracked point,
        scratch signal, nodal forces and the wave-speed / ``sliding_velocity`` attributes.
    **options
        Any field of :class:`~detachwave.analysis.fronts.FrontOptions`, plus ``t_min``,
        ``t_max`` (s; ``t_min`` defaults to the ``sliding_start_time`` attribute) and
        ``scratch_x`` (m, default 0).
    """
    front_options, window = _split_options(options)
    t_min = window.get("t_min", ds.attrs.get("sliding_start_time"))
    t_min = None if t_min is None else float(t_min)
    kymo = prepare_kymograph(ds, t_min, window.get("t_max"))
    speeds, velocity = characteristic_speeds(ds), sliding_velocity(ds)
    table, pieces = _track(kymo, speeds, velocity, front_options)
    signal = _in_window(scratch_signal(ds, window.get("scratch_x", 0.0)), t_min,
                        window.get("t_max"))
    frequency = analyze_frequency(signal, table, window.get("scratch_x", 0.0))
    bounds = (float(kymo.time[0]), float(kymo.time[-1])) if kymo.time.size else (np.nan, np.nan)
    return Analysis(fronts=table, trajectories=pieces, frequency=frequency,
                    events=_events(ds, table, velocity, t_min),
                    stick_slip=analyze_stick_slip(ds, t_min, window.get("t_max")),
                    normal_force_bias=analyze_normal_force(ds), speeds=speeds,
                    sliding_velocity=velocity, window=bounds, options=front_options,
                    notes=tuple(_notes(ds, speeds, velocity, kymo)))


def _in_window(signal, t_min, t_max):
    """Restrict a ``(time, value, source)`` signal to ``t_min <= t <= t_max``."""
    if signal is None:
        return None
    time, value, source = signal
    keep = (time >= (-np.inf if t_min is None else t_min)) & \
        (time <= (np.inf if t_max is None else t_max))
    return time[keep], value[keep], source


def _track(kymo, speeds, velocity, options: FrontOptions):
    """Edges -> tracks -> fronts table and pieces (empty when there is nothing to track)."""
    edges = detect_edges(kymo.contact, kymo.x, threshold=options.threshold,
                         hysteresis=options.hysteresis, smooth=options.smooth,
                         max_edge_density=options.max_edge_density,
                         min_separation=options.min_separation)
    if kymo.time.size < 2 or kymo.x.size < 2:
        return classify_tracks([], kymo.dx, velocity, speeds, options)
    gate_speed = options.gate_speed(speeds, kymo.dx, kymo.frame_interval)
    tracks = link_edges(edges, kymo.time, kymo.dx, max_speed=gate_speed, gate=options.gate,
                        max_gap=options.max_gap)
    return classify_tracks(tracks, kymo.dx, velocity, speeds, options)


def _events(ds: xr.Dataset, table: pd.DataFrame, velocity: float, t_min) -> ForceEvents | None:
    if "tangential_force" not in ds.data_vars or ds["tangential_force"].dims != ("time",):
        return None
    time = np.asarray(ds["time"].values, float)
    force = np.asarray(ds["tangential_force"].values, float)
    keep = np.isfinite(force) & (time >= (-np.inf if t_min is None else t_min))
    return locate_events(time[keep], force[keep], table, velocity)

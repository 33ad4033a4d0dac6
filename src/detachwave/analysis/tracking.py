"""Linking the per-frame edges into trajectories (one trajectory = one edge followed in time).

Gating rule, frame by frame (frames may be unevenly spaced; NaN frames were removed before):

* an edge can only continue a track of the same polarity;
* it must lie within ``max_speed * dt + dx`` of the track's last position (``max_speed`` defaults
  to 1.5 c_p when c_p is known: nothing in the elastomer runs faster);
* once a track has two points, it must also lie within ``gate * dx + 0.25 |v| dt`` of the
  position predicted from the track's current speed ``v`` (a finite difference over up to its
  last five points), which allows a moderate acceleration;
* among the allowed pairs, the assignment minimises the summed distance to the predictions
  (Hungarian algorithm, ``scipy.optimize.linear_sum_assignment``);
* a track that finds no edge for more than ``max_gap`` consecutive frames ends; unmatched edges
  start new tracks. So fronts may appear (nucleate), split (a new edge pair starts a new track),
  merge or leave the window (the track ends).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from detachwave.analysis.edges import EdgeDetections

VELOCITY_BASELINE = 5
FORBIDDEN = 1e30


@dataclass(frozen=True)
class Trajectory:
    """One edge followed across frames.

    Attributes
    ----------
    track_id : int
        Running number of the linked track (segments of one track share it).
    polarity : int
        +1 contact rises with x across the edge, -1 it falls.
    t : ndarray, shape (n,)
        Frame times (s).
    x : ndarray, shape (n,)
        Edge positions (m).
    status : str
        ``linked`` before filtering; then ``front`` or why it is no front (``short``,
        ``stationary``, ``rough``, ``not_reported_edge``, ``before_window``).
    front_id : int or None
        Row of fronts.csv that this piece became.
    """

    track_id: int
    polarity: int
    t: np.ndarray
    x: np.ndarray
    status: str = "linked"
    front_id: int | None = None

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def mean_velocity(self) -> float:
        """Signed end-to-end velocity (m/s); NaN for a single point."""
        if self.t.size < 2:
            return np.nan
        return float((self.x[-1] - self.x[0]) / (self.t[-1] - self.t[0]))


class _ActiveTracks:
    """Growing tracks during linking (plain lists; one entry per track)."""

    def __init__(self) -> None:
        self.members: list[list[int]] = []
        self.polarity: list[int] = []
        self.last_frame: list[int] = []

    def start(self, detection: int, polarity: int, frame: int) -> None:
        self.members.append([detection])
        self.polarity.append(polarity)
        self.last_frame.append(frame)

    def pop(self, index: int) -> tuple[list[int], int]:
        self.last_frame.pop(index)
        return self.members.pop(index), self.polarity.pop(index)


def _predictions(tracks: _ActiveTracks, time, position, t_now):
    """Last positions, predicted positions (m), speeds (m/s) and elapsed times (s) of the tracks."""
    last = np.array([m[-1] for m in tracks.members], int)
    back = np.array([m[-min(len(m), VELOCITY_BASELINE + 1)] for m in tracks.members], int)
    t_last, x_last = time[last], position[last]
    with np.errstate(invalid="ignore", divide="ignore"):
        velocity = np.where(back != last, (x_last - position[back]) / (t_last - time[back]), np.nan)
    elapsed = t_now - t_last
    predicted = x_last + np.where(np.isfinite(velocity), velocity, 0.0) * elapsed
    return x_last, predicted, velocity, elapsed


def _assign(tracks, time, position, polarity, candidates, t_now, dx, max_speed, gate):
    """Pairs (track index, detection index) allowed by the gating rule, at least total cost."""
    x_last, predicted, velocity, elapsed = _predictions(tracks, time, position, t_now)
    p = position[candidates][None, :]
    distance = np.abs(p - predicted[:, None])
    allowed = np.array(tracks.polarity)[:, None] == polarity[candidates][None, :]
    allowed &= np.abs(p - x_last[:, None]) <= (max_speed * elapsed + dx)[:, None]
    window = gate * dx + 0.25 * np.abs(velocity) * elapsed
    allowed &= ~np.isfinite(velocity)[:, None] | (distance <= window[:, None])
    if not allowed.any():
        return []
    rows, cols = linear_sum_assignment(np.where(allowed, distance, FORBIDDEN))
    return [(r, candidates[c]) for r, c in zip(rows, cols) if allowed[r, c]]


def link_edges(edges: EdgeDetections, time: np.ndarray, dx: float, *, max_speed: float,
               gate: float = 1.5, max_gap: int = 2) -> list[Trajectory]:
    """Link per-frame edges into trajectories (see the module docstring for the rule).

    Parameters
    ----------
    edges : EdgeDetections
        Output of :func:`detachwave.analysis.edges.detect_edges`.
    time : ndarray, shape (T,)
        Frame times (s), indexed by ``edges.frame``.
    dx : float
        Sample spacing (m).
    max_speed : float
        Largest plausible edge speed (m/s).
    gate : float
        Half-width of the prediction window, in samples.
    max_gap : int
        Frames a track may miss before it ends.
    """
    t_det = time[edges.frame]
    frames = np.unique(edges.frame)
    starts = np.searchsorted(edges.frame, frames, side="left")
    ends = np.searchsorted(edges.frame, frames, side="right")
    tracks, done = _ActiveTracks(), []
    for k, frame in enumerate(frames):
        for i in reversed([i for i, f in enumerate(tracks.last_frame) if frame - f > max_gap + 1]):
            done.append(tracks.pop(i))
        candidates = np.arange(starts[k], ends[k])
        pairs = []
        if tracks.members:
            pairs = _assign(tracks, t_det, edges.position, edges.polarity, candidates,
                            time[frame], dx, max_speed, gate)
        used = set()
        for row, det in pairs:
            tracks.members[row].append(det)
            tracks.last_frame[row] = frame
            used.add(det)
        for det in candidates:
            if det not in used:
                tracks.start(det, int(edges.polarity[det]), frame)
    done.extend(zip(tracks.members, tracks.polarity))
    done.sort(key=lambda item: item[0][0])
    return [Trajectory(track_id=n, polarity=int(pol), t=t_det[np.array(m)],
                       x=edges.position[np.array(m)]) for n, (m, pol) in enumerate(done)]

"""Edges between contact and detachment in each kymograph frame, with sub-sample accuracy.

An *edge* is a crossing of the contact fraction ``c(x)`` through ``threshold`` (0.5) with
hysteresis: the profile must pass from below ``threshold - hysteresis`` to above
``threshold + hysteresis`` (or back) between two samples ``j`` and ``i``. The edge's sub-sample
position is the area estimate (the position of an ideal step with the same contact over
``j..i``, see :func:`_chunk_edges`), which is exact for pixel-averaged steps, unbiased for
symmetrically blurred ones, and the midpoint for 0/1 data. Its *polarity* is +1 where the contact
rises with x (detached on the left, contact on the right) and -1 where it falls.

Noise rejection at this stage: hysteresis (noise smaller than ``hysteresis`` makes no edge), an
optional Gaussian smoothing along x (normalised, so NaN samples are ignored), and frames holding
more than ``max_edge_density`` edges per sample are treated as noise and give no edges (a real
contact has a few edges; pure noise has one every few samples); edges closer than
``min_separation`` samples to a neighbour are dropped (their positions are biased).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d

CHUNK_FRAMES = 2048


@dataclass(frozen=True)
class EdgeDetections:
    """Edges found in a kymograph, sorted by frame then position.

    Attributes
    ----------
    frame : ndarray of int, shape (N,)
        Row index of the frame in the kymograph.
    position : ndarray, shape (N,)
        Edge position (m).
    polarity : ndarray of int, shape (N,)
        +1 contact rises with x, -1 contact falls with x.
    noisy_frames : ndarray of int
        Frames rejected by the edge-density rule.
    """

    frame: np.ndarray
    position: np.ndarray
    polarity: np.ndarray
    noisy_frames: np.ndarray


def smooth_along_x(contact: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian smoothing along axis 1 (``sigma`` in samples) that ignores NaN samples."""
    if sigma <= 0:
        return contact
    valid = np.isfinite(contact)
    filled = np.where(valid, contact, 0.0)
    weight = gaussian_filter1d(valid.astype(float), sigma, axis=1, mode="nearest")
    value = gaussian_filter1d(filled, sigma, axis=1, mode="nearest")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(weight > 1e-3, value / weight, np.nan)


def _chunk_edges(contact: np.ndarray, threshold: float, hysteresis: float):
    """Edges of one block of frames: ``(row, sub-sample position, polarity)`` arrays.

    The sub-sample position of an edge between the last decided sample ``j`` on one side and the
    first decided sample ``i`` on the other is the *area estimate*
    ``j - 1/2 + sum_{k=j..i} (1 - c_k)`` for a rising edge (``c_k`` for a falling one): exact
    when pixels average the contact over their width and the edge lies in ``j..i``, and the
    midpoint for 0/1 data. It is clipped to ``[j, i]``.
    """
    n, width = contact.shape
    state = np.where(contact > threshold + hysteresis, 1,
                     np.where(contact < threshold - hysteresis, -1, 0))
    decided = np.where(state != 0, np.arange(width), -1)
    last = np.maximum.accumulate(decided, axis=1)
    previous = last[:, :-1]
    previous_state = np.where(previous >= 0,
                              np.take_along_axis(state, np.clip(previous, 0, None), axis=1), 0)
    here = state[:, 1:]
    rows, cols = np.nonzero((here != 0) & (previous_state != 0) & (here != previous_state))
    i, j = cols + 1, previous[rows, cols]
    polarity = here[rows, cols]
    zero = np.zeros((n, 1))
    cumulative = np.concatenate([zero, np.cumsum(np.nan_to_num(contact), axis=1)], axis=1)
    missing = np.concatenate([zero, np.cumsum(np.isnan(contact), axis=1)], axis=1)
    in_contact = cumulative[rows, i + 1] - cumulative[rows, j]
    detached = (i - j + 1) - in_contact
    position = j - 0.5 + np.where(polarity > 0, detached, in_contact)
    ok = (missing[rows, i + 1] - missing[rows, j]) == 0
    return rows[ok], np.clip(position[ok], j[ok], i[ok]), polarity[ok]


def detect_edges(contact: np.ndarray, x: np.ndarray, *, threshold: float = 0.5,
                 hysteresis: float = 0.15, smooth: float = 0.0,
                 max_edge_density: float = 0.1, min_separation: float = 2.0) -> EdgeDetections:
    """Find the contact/detachment edges of every frame.

    Parameters
    ----------
    contact : ndarray, shape (T, X)
        Contact fraction 0..1 (NaN samples allowed).
    x : ndarray, shape (X,)
        Uniform sample positions (m).
    threshold, hysteresis : float
        Level of the crossing and half-width of the dead band (contact fraction).
    smooth : float
        Gaussian smoothing along x, in samples (0: none).
    max_edge_density : float
        Frames with more than ``max(4, max_edge_density * X)`` edges are rejected as noise.
    min_separation : float
        Edges closer than this (samples) to a neighbour are dropped: their transition windows
        overlap, so their positions are biased (a detached strip or contact sliver being born or
        closing).
    """
    contact = np.asarray(contact, dtype=float)
    n_frames, width = contact.shape
    empty = np.zeros(0, int)
    if width < 2 or n_frames == 0:
        return EdgeDetections(empty, np.zeros(0), empty, empty)
    dx = float(x[1] - x[0])
    frames, positions, polarities = [], [], []
    for start in range(0, n_frames, CHUNK_FRAMES):
        block = smooth_along_x(contact[start:start + CHUNK_FRAMES], smooth)
        rows, sub_sample, polarity = _chunk_edges(block, threshold, hysteresis)
        frames.append(rows + start)
        positions.append(x[0] + dx * sub_sample)
        polarities.append(polarity)
    frame, position = np.concatenate(frames), np.concatenate(positions)
    counts = np.bincount(frame, minlength=n_frames)
    noisy = np.nonzero(counts > max(4.0, max_edge_density * width))[0]
    keep = ~np.isin(frame, noisy) & _separated(frame, position, min_separation * dx)
    return EdgeDetections(frame=frame[keep], position=position[keep],
                          polarity=np.concatenate(polarities)[keep].astype(int),
                          noisy_frames=noisy)


def _separated(frame: np.ndarray, position: np.ndarray, distance: float) -> np.ndarray:
    """False for edges closer than ``distance`` (m) to a neighbour edge in the same frame."""
    close = (np.diff(frame) == 0) & (np.diff(position) < distance)
    return ~(np.r_[close, False] | np.r_[False, close])

"""Fronts: linked edges, cut where their motion changes, filtered, fitted and classified.

Pipeline (:func:`track_fronts`): edges per frame (:mod:`.edges`) -> linked tracks
(:mod:`.tracking`) -> tracks split where one polynomial cannot follow them (:func:`split_at_kinks`)
-> pieces of different tracks that continue one another joined (:func:`join_pieces`)
-> noise rejection -> polynomial fit x(t) -> kind and regime (:mod:`.classify`) -> one table row.

Which edges are reported. A detached region inside the contact has a *leading* edge, where contact
is lost as it passes (``polarity * velocity > 0``: a falling edge moving to -x, a rising edge moving
to +x), and a *trailing* edge, where contact is regained. A front is the trajectory of one edge;
by default only the leading edges (``edges="detachment"``, the detachment fronts of the paper) are
reported, so each travelling wrinkle counts once; ``"reattachment"`` or ``"all"`` report the
others. The contact line carried by the stuck surface (kind ``stick``) is the rear edge of the
contact patch, which is also a detachment edge.

Fit. ``x(t)`` is fitted with ``numpy.polynomial.Polynomial.fit`` in ``tau = t - t_start`` for
degrees 1..``max_degree`` and the degree with the least Bayesian information criterion
``n ln(RSS/n) + (degree + 1) ln n`` is kept. Speeds are magnitudes of the fitted ``dx/dt``:
``speed_mean`` = |x(t_end) - x(t_start)| / (t_end - t_start), ``speed_max`` = max over the front's
life, ``speed_at_exit`` at ``t_end``.

Noise rejection: a front needs ``min_frames`` points, a travel ``|x_end - x_start|`` of at least
``min_extent`` samples (so fixed or jittering contact edges are no fronts), and an RMS fit residual
below ``max(split_rms dx, 3 sigma)``, sigma being the track's own position noise (from the median
absolute second difference).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
from numpy.polynomial import Polynomial

from detachwave.analysis.classify import front_kind, regime, speed_ratios
from detachwave.analysis.kymograph import CharacteristicSpeeds
from detachwave.analysis.tracking import Trajectory

FRONT_COLUMNS = ("front_id", "kind", "t_start", "t_end", "x_start", "x_end", "speed_mean",
                 "speed_max", "speed_at_exit", "ratio_to_rayleigh", "ratio_to_shear",
                 "ratio_to_longitudinal", "regime", "fit_degree", "fit_coefficients")
EDGE_CHOICES = ("detachment", "reattachment", "all")
MAX_SPLITS = 48


@dataclass(frozen=True)
class FrontFit:
    """Polynomial x(t) of one front; ``coefficients`` highest power first in tau = t - t_start (s)."""

    degree: int
    coefficients: np.ndarray
    t_start: float
    t_end: float
    rms: float

    def position(self, t) -> np.ndarray:
        """Fitted position (m) at times ``t`` (s)."""
        return np.polyval(self.coefficients, np.asarray(t, float) - self.t_start)

    def velocity(self, t) -> np.ndarray:
        """Fitted signed velocity (m/s) at times ``t`` (s)."""
        return np.polyval(np.polyder(self.coefficients), np.asarray(t, float) - self.t_start)

    @property
    def speed_mean(self) -> float:
        span = self.position([self.t_start, self.t_end])
        return float(abs(span[1] - span[0]) / (self.t_end - self.t_start))

    @property
    def speed_max(self) -> float:
        return float(np.max(np.abs(self.velocity(np.linspace(self.t_start, self.t_end, 257)))))

    @property
    def speed_at_exit(self) -> float:
        return float(abs(self.velocity(self.t_end)))


def _bic_fit(tau: np.ndarray, x: np.ndarray, degree: int):
    """Least-squares polynomial of ``degree``: (Polynomial in tau, residual sum of squares)."""
    poly = Polynomial.fit(tau, x, degree)
    rss = float(np.sum((poly(tau) - x) ** 2))
    return poly, rss


def fit_front(t: np.ndarray, x: np.ndarray, max_degree: int = 3) -> FrontFit:
    """Fit x(t) (m, s; n >= 2 points) with the BIC-chosen degree 1..``max_degree``."""
    tau = t - t[0]
    n = t.size
    floor = n * (1e-9 * max(np.ptp(x), 1e-12)) ** 2  # exact data: no spurious gain from degree
    best = None
    for degree in range(1, max(1, min(max_degree, n - 2)) + 1):
        poly, rss = _bic_fit(tau, x, degree)
        bic = n * np.log((rss + floor) / n) + (degree + 1) * np.log(n)
        if best is None or bic < best[0] - 1e-9:
            best = (bic, degree, poly, rss)
    _, degree, poly, rss = best
    coefficients = np.zeros(degree + 1)
    natural = poly.convert().coef
    coefficients[-natural.size:] = natural[::-1]
    return FrontFit(degree=degree, coefficients=coefficients, t_start=float(t[0]),
                    t_end=float(t[-1]), rms=float(np.sqrt(rss / n)))


def position_noise(x: np.ndarray) -> float:
    """Robust estimate of white position noise (m): 1.4826 MAD of second differences / sqrt(6)."""
    if x.size < 5:
        return 0.0
    second = np.diff(x, 2)
    return float(1.4826 * np.median(np.abs(second - np.median(second))) / np.sqrt(6.0))


def _best_split(t: np.ndarray, x: np.ndarray, min_frames: int) -> int:
    """Index that splits a track into two pieces best described by quadratics."""
    candidates = np.unique(np.linspace(min_frames, t.size - min_frames, MAX_SPLITS).astype(int))
    costs = [_bic_fit(t[:b] - t[0], x[:b], 2)[1] + _bic_fit(t[b:] - t[b], x[b:], 2)[1]
             for b in candidates]
    return int(candidates[int(np.argmin(costs))])


def split_at_kinks(track: Trajectory, tolerance: float, min_frames: int,
                   max_degree: int = 3, depth: int = 6) -> list[Trajectory]:
    """Cut a track where its motion changes (rest -> moving, reversal, two edges merging) until
    each piece is fitted to within ``tolerance`` (m RMS) and ``3 tolerance`` (largest residual),
    or is shorter than ``2 min_frames``; pieces keep ``track_id``. The cut minimises the summed
    squared residuals of quadratics on both sides (up to 48 candidate points)."""
    n = len(track)
    if n < 2 * min_frames or depth == 0:
        return [track]
    fit = fit_front(track.t, track.x, max_degree)
    if fit.rms <= tolerance and np.max(np.abs(fit.position(track.t) - track.x)) <= 3 * tolerance:
        return [track]
    b = _best_split(track.t, track.x, min_frames)
    halves = (replace(track, t=track.t[:b], x=track.x[:b]),
              replace(track, t=track.t[b:], x=track.x[b:]))
    return [piece for half in halves
            for piece in split_at_kinks(half, tolerance, min_frames, max_degree, depth - 1)]


def edge_role(track: Trajectory) -> str:
    """``detachment`` (contact lost where the edge passes) or ``reattachment``."""
    return "detachment" if track.polarity * track.mean_velocity > 0 else "reattachment"


def rejection_reason(track: Trajectory, fit: FrontFit | None, dx: float, options) -> str | None:
    """Why a piece of track is not a front (None if it is one); see the module docstring."""
    if len(track) < options.min_frames or fit is None:
        return "short"
    if abs(np.diff(fit.position([fit.t_start, fit.t_end]))[0]) < options.min_extent * dx:
        return "stationary"
    if fit.rms > max(options.split_rms * dx, 3.0 * position_noise(track.x)):
        return "rough"
    if options.edges != "all" and edge_role(track) != options.edges:
        return "not_reported_edge"
    return None


def front_row(fit: FrontFit, sliding_velocity: float, speeds: CharacteristicSpeeds,
              regime_speed: str = "mean") -> dict:
    """One fronts.csv row (without ``front_id``) from a fit."""
    x_start, x_end = fit.position([fit.t_start, fit.t_end])
    mean, top, exit_ = fit.speed_mean, fit.speed_max, fit.speed_at_exit
    graded = {"mean": mean, "max": top, "exit": exit_}[regime_speed]
    ratios = speed_ratios(graded, speeds)
    return {"kind": front_kind(x_end - x_start, mean, sliding_velocity, speeds),
            "t_start": fit.t_start, "t_end": fit.t_end, "x_start": float(x_start),
            "x_end": float(x_end), "speed_mean": mean, "speed_max": top, "speed_at_exit": exit_,
            "ratio_to_rayleigh": ratios[0], "ratio_to_shear": ratios[1],
            "ratio_to_longitudinal": ratios[2], "regime": regime(graded, speeds),
            "fit_degree": fit.degree,
            "fit_coefficients": " ".join(f"{c:.10g}" for c in fit.coefficients)}


def fronts_table(rows: list[dict]) -> pd.DataFrame:
    """The fronts.csv table: exactly :data:`FRONT_COLUMNS`, sorted by start time, ids from 1."""
    table = pd.DataFrame(rows, columns=[c for c in FRONT_COLUMNS if c != "front_id"])
    table = table.sort_values("t_start", kind="stable").reset_index(drop=True)
    table.insert(0, "front_id", np.arange(1, len(table) + 1))
    return table.astype({"front_id": int, "fit_degree": int})


@dataclass(frozen=True)
class FrontOptions:
    """Settings of the front tracker (lengths in samples, speeds in m/s).

    threshold, hysteresis : contact level of an edge and its dead band (:mod:`.edges`).
    smooth : Gaussian smoothing along x (samples; 0 none).
    max_edge_density : edges per sample above which a frame is noise.
    min_separation : edges closer than this (samples) to a neighbour are dropped.
    max_speed : gate speed (m/s); None -> 1.5 c_p, or 10 samples per frame without c_p.
    gate, max_gap : prediction window (samples) and frames a track may miss (:mod:`.tracking`).
    min_frames, min_extent, split_rms : noise rejection and kink splitting (module docstring).
    max_degree : highest polynomial degree tried.
    join_frames, join_distance : joining of pieces that continue one another (:func:`join_pieces`).
    edges : which edges are reported (``detachment``, ``reattachment``, ``all``).
    regime_speed : which speed grades the regime and ratios (``mean``, ``max``, ``exit``).
    """

    threshold: float = 0.5
    hysteresis: float = 0.15
    smooth: float = 0.0
    max_edge_density: float = 0.1
    min_separation: float = 2.0
    max_speed: float | None = None
    gate: float = 1.5
    max_gap: int = 2
    min_frames: int = 8
    min_extent: float = 3.0
    split_rms: float = 0.5
    max_degree: int = 3
    join_frames: int = 12
    join_distance: float = 3.0
    edges: str = "detachment"
    regime_speed: str = "mean"

    def __post_init__(self) -> None:
        from detachwave.errors import UserInputError
        if self.edges not in EDGE_CHOICES:
            raise UserInputError(f"edges={self.edges!r}: allowed are {EDGE_CHOICES}.")
        if self.regime_speed not in ("mean", "max", "exit"):
            raise UserInputError(f"regime_speed={self.regime_speed!r}: allowed are "
                                 "'mean', 'max', 'exit'.")
        if not 0 <= self.hysteresis < min(self.threshold, 1 - self.threshold):
            raise UserInputError(f"hysteresis={self.hysteresis}: must lie in [0, "
                                 f"{min(self.threshold, 1 - self.threshold)}) for "
                                 f"threshold={self.threshold}.")
        if self.min_frames < 3 or not 1 <= self.max_degree <= 5:
            raise UserInputError("min_frames must be >= 3 and max_degree in 1..5.")

    def gate_speed(self, speeds: CharacteristicSpeeds, dx: float, frame_interval: float) -> float:
        """The ``max_speed`` actually used (m/s)."""
        if self.max_speed is not None:
            return float(self.max_speed)
        if np.isfinite(speeds.longitudinal):
            return 1.5 * speeds.longitudinal
        return 10.0 * dx / frame_interval


def _end_speed(t: np.ndarray, x: np.ndarray, at_end: bool, n: int = 25) -> float:
    """Slope (m/s) of a straight line through the last (or first) n points."""
    sl = slice(-n, None) if at_end else slice(0, n)
    tt, xx = t[sl], x[sl]
    return float(np.polyfit(tt - tt[0], xx, 1)[0]) if tt.size >= 2 else 0.0


def _continues(a: Trajectory, b: Trajectory, dx: float, max_gap: float, options,
               min_speed: float = 0.0) -> float | None:
    """Distance (m) between b's start and a's end extrapolated with a's end speed, when b can
    continue a (other track, same polarity, starts within ``max_gap`` s after a ends, same
    direction of motion); else None."""
    gap = b.t[0] - a.t[-1]
    if a.track_id == b.track_id or a.polarity != b.polarity or not 0.0 < gap <= max_gap:
        return None
    va, vb = _end_speed(a.t, a.x, True), _end_speed(b.t, b.x, False)
    if va * vb <= 0.0 or abs(va - vb) > 0.3 * max(abs(va), abs(vb)) or abs(va) < min_speed:
        return None
    miss = abs(b.x[0] - (a.x[-1] + va * gap))
    return miss if miss <= options.join_distance * dx + 0.1 * abs(va) * gap else None


def join_pieces(pieces: list[Trajectory], dx: float, options, min_speed: float = 0.0) -> list[Trajectory]:
    """Join pieces of different tracks that continue one another into one front.

    Linking loses an edge where it fades for more than ``max_gap`` frames (a wrinkle that closes
    for a moment, a crossing); the next piece then starts a new track. Piece b continues piece a
    when it starts within ``join_frames`` frame intervals after a ends, with the same polarity,
    direction and speed (within 30 %), within ``join_distance`` samples (+ 10 % of the travel in
    the gap) of a's end extrapolated with a's end speed. A join is kept only when one polynomial still fits the whole
    (the noise-rejection test of :func:`rejection_reason` passes), so real changes of motion
    stay split. Only pieces faster than ``min_speed`` (m/s; the stick/travelling-front boundary)
    are joined: the contact line carried by the stuck surface keeps its phases apart.
    """
    if len(pieces) < 2:
        return list(pieces)
    steps = [np.median(np.diff(p.t)) for p in pieces if len(p) > 1]
    max_gap = options.join_frames * (float(np.median(steps)) if steps else 0.0)
    chains: list[Trajectory] = []
    for piece in sorted(pieces, key=lambda p: p.t[0]):
        best, best_miss = None, np.inf
        for k, chain in enumerate(chains):
            miss = _continues(chain, piece, dx, max_gap, options, min_speed)
            if miss is not None and miss < best_miss:
                best, best_miss = k, miss
        if best is not None:
            joined = replace(chains[best], t=np.concatenate([chains[best].t, piece.t]),
                             x=np.concatenate([chains[best].x, piece.x]))
            fit = fit_front(joined.t, joined.x, options.max_degree)
            if rejection_reason(joined, fit, dx, options) is None:
                chains[best] = joined
                continue
        chains.append(piece)
    return chains


def classify_tracks(tracks: list[Trajectory], dx: float, sliding_velocity: float,
                    speeds: CharacteristicSpeeds, options: FrontOptions):
    """Split, filter, fit and classify linked tracks.

    Returns ``(table, pieces)``: the fronts.csv table and every piece of track with its status
    and ``front_id``.
    """
    pieces = [piece for track in tracks
              for piece in split_at_kinks(track, options.split_rms * dx, options.min_frames,
                                          options.max_degree)]
    c_r = speeds.rayleigh if np.isfinite(speeds.rayleigh) else 0.0
    pieces = join_pieces(pieces, dx, options, min_speed=np.sqrt(abs(sliding_velocity) * c_r))
    pieces.sort(key=lambda p: p.t[0])
    rows, out = [], []
    for piece in pieces:
        fit = fit_front(piece.t, piece.x, options.max_degree) if len(piece) >= 3 else None
        reason = rejection_reason(piece, fit, dx, options)
        if reason is None:
            rows.append(front_row(fit, sliding_velocity, speeds, options.regime_speed))
            out.append(replace(piece, status="front", front_id=len(rows)))
        else:
            out.append(replace(piece, status=reason))
    return fronts_table(rows), tuple(out)

"""Frequency of the detachment fronts at the scratch point (2D) or scratch line (3D).

Two independent measurements, as the paper's "scratch-line" method (Fig. 4c):

* **events**: the times the scratch point loses contact (falling crossings of the contact fraction
  through 0.5 with a 0.15 dead band, interpolated linearly between frames). The mean frequency is
  ``f = 1 / mean(interval) = (N - 1) / (t_N - t_1)`` and its uncertainty the standard error,
  ``f^2 std(interval) / sqrt(N - 1)``.
* **spectrum**: the periodogram (``scipy.signal.periodogram``, Hann window, zero-padded 16x) of the
  scratch signal resampled on a uniform grid. A train of short detachments has strong harmonics,
  so the *spectral peak* is the fundamental: the lowest-frequency peak above twice the resolution
  ``1/duration`` whose power is at least a quarter of the largest, refined by a parabola through
  log-power.

They agree (``consistent``) when they differ by less than two standard errors plus half the
spectral resolution. The crossing times of the ``forward`` fronts' fits through the scratch
point are reported too (a third estimate, counting forward fronts only). When the scratch signal
has several detachments per cycle (a forward front and its rebound, say) the event rate is a
multiple of the spectral peak; ``events_per_cycle`` then says how many.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.signal import find_peaks, periodogram

MIN_EVENTS = 3
STRONG = 0.25   # a spectral peak is strong above this fraction of the largest


@dataclass(frozen=True)
class FrequencyResult:
    """Frequencies (Hz) and the data behind them (times in s).

    Attributes
    ----------
    source : str
        Where the scratch signal came from.
    event_times : ndarray, shape (N,)
        Detachment events at the scratch point.
    mean, uncertainty : float
        Event frequency and its standard error (NaN with fewer than 3 events).
    spectral_peak, spectral_resolution : float
        Periodogram peak and ``1/duration``.
    spectrum_frequency, spectrum_power : ndarray, shape (F,)
        The periodogram (power in 1/Hz).
    front_crossing_times : ndarray
        Where fitted ``forward`` fronts cross the scratch point.
    front_mean, front_uncertainty : float
        Frequency of those crossings.
    """

    source: str
    event_times: np.ndarray
    mean: float
    uncertainty: float
    spectral_peak: float
    spectral_resolution: float
    spectrum_frequency: np.ndarray
    spectrum_power: np.ndarray
    front_crossing_times: np.ndarray
    front_mean: float
    front_uncertainty: float

    @property
    def relative_difference(self) -> float:
        """|mean - spectral_peak| / mean."""
        return float(abs(self.mean - self.spectral_peak) / self.mean)

    @property
    def consistent(self) -> bool:
        """Whether the event rate and the spectral peak agree (module docstring)."""
        allowed = 2.0 * self.uncertainty + 0.5 * self.spectral_resolution
        return bool(abs(self.mean - self.spectral_peak) <= allowed)

    @property
    def events_per_cycle(self) -> float:
        """Event rate over spectral peak, rounded to an integer (NaN if unknown)."""
        ratio = self.mean / self.spectral_peak
        return float(np.round(ratio)) if np.isfinite(ratio) else np.nan

    def summary(self) -> dict:
        def num(v):
            return float(v) if np.isfinite(v) else None
        return {"source": self.source, "n_events": int(self.event_times.size),
                "mean": num(self.mean), "uncertainty": num(self.uncertainty),
                "spectral_peak": num(self.spectral_peak),
                "spectral_resolution": num(self.spectral_resolution),
                "relative_difference": num(self.relative_difference),
                "consistent": self.consistent if np.isfinite(self.relative_difference) else None,
                "events_per_cycle": num(self.events_per_cycle),
                "forward_front_crossings": int(self.front_crossing_times.size),
                "forward_front_frequency": num(self.front_mean),
                "forward_front_uncertainty": num(self.front_uncertainty)}


def detachment_events(time: np.ndarray, contact: np.ndarray, threshold: float = 0.5,
                      hysteresis: float = 0.15) -> np.ndarray:
    """Times (s) at which a contact signal (T,) drops from above ``threshold + hysteresis`` to
    below ``threshold - hysteresis``, at the linear-interpolated crossing of ``threshold``."""
    state = np.where(contact > threshold + hysteresis, 1,
                     np.where(contact < threshold - hysteresis, -1, 0))
    index = np.arange(state.size)
    last = np.maximum.accumulate(np.where(state != 0, index, -1))
    previous = np.where(last[:-1] >= 0, state[np.clip(last[:-1], 0, None)], 0)
    k = np.nonzero((state[1:] == -1) & (previous == 1))[0] + 1
    above = np.maximum.accumulate(np.where(contact >= threshold, index, -1))
    m = above[k - 1]
    c0, c1 = contact[m], contact[m + 1]
    return time[m] + (time[m + 1] - time[m]) * (c0 - threshold) / (c0 - c1)


def mean_frequency(event_times: np.ndarray) -> tuple[float, float]:
    """``(1 / mean interval, standard error)`` in Hz; NaN with fewer than 3 events."""
    if event_times.size < MIN_EVENTS:
        return np.nan, np.nan
    intervals = np.diff(np.sort(event_times))
    f = 1.0 / intervals.mean()
    return float(f), float(f ** 2 * intervals.std(ddof=1) / np.sqrt(intervals.size))


def spectral_peak(time: np.ndarray, signal: np.ndarray, pad: int = 16):
    """Periodogram of a (possibly unevenly sampled) signal and its fundamental peak.

    Returns ``(frequency (F,), power (F,), peak (Hz), resolution (Hz))``.
    """
    if time.size < 8:
        return np.zeros(0), np.zeros(0), np.nan, np.nan
    dt = float(np.median(np.diff(time)))
    grid = np.arange(time[0], time[-1] + 0.5 * dt, dt)
    uniform = np.interp(grid, time, signal)
    nfft = int(2 ** np.ceil(np.log2(pad * grid.size)))
    f, power = periodogram(uniform, fs=1.0 / dt, window="hann", detrend="constant", nfft=nfft)
    resolution = 1.0 / (grid[-1] - grid[0])
    usable = np.nonzero(f > 2.0 * resolution)[0]
    if usable.size < 3 or not np.any(power[usable] > 0):
        return f, power, np.nan, resolution
    df = f[1] - f[0]
    strong, _ = find_peaks(power[usable], height=STRONG * power[usable].max(),
                           distance=max(1, int(resolution / df)))
    k = usable[strong[0]] if strong.size else usable[int(np.argmax(power[usable]))]
    peak = f[k]
    if 0 < k < f.size - 1 and np.all(power[k - 1:k + 2] > 0):
        a, b, c = np.log(power[k - 1:k + 2])
        denominator = a - 2 * b + c
        if denominator < 0:
            peak += 0.5 * (a - c) / denominator * df
    return f, power, float(peak), float(resolution)


def front_crossings(fronts: pd.DataFrame, x0: float = 0.0, kinds=("forward",)) -> np.ndarray:
    """Times (s) at which the fitted fronts of the given kinds pass ``x0`` (m), sorted."""
    times = []
    for row in fronts[fronts["kind"].isin(kinds)].itertuples():
        coefficients = np.array(row.fit_coefficients.split(), float)
        coefficients[-1] -= x0
        roots = np.roots(coefficients)
        real = roots[np.abs(roots.imag) < 1e-9].real
        duration = row.t_end - row.t_start
        inside = real[(real >= 0) & (real <= duration)]
        times.extend(row.t_start + inside[:1])
    return np.sort(np.array(times, float))


def analyze_frequency(signal: tuple[np.ndarray, np.ndarray, str] | None,
                      fronts: pd.DataFrame, x0: float = 0.0) -> FrequencyResult | None:
    """All frequency measurements from a scratch signal ``(time, contact, source)`` and fronts."""
    if signal is None:
        return None
    time, contact, source = signal
    events = detachment_events(time, contact) if time.size > 1 else np.zeros(0)
    f_mean, f_err = mean_frequency(events)
    f, power, peak, resolution = spectral_peak(time, contact)
    crossings = front_crossings(fronts, x0)
    front_mean, front_err = mean_frequency(crossings)
    return FrequencyResult(source, events, f_mean, f_err, peak, resolution, f, power,
                           crossings, front_mean, front_err)

"""The spectrum of a sound pressure signal: Welch's power spectral density, the dominant
frequency, the sound pressure level (dB re 20 uPa) and its A-weighted level dB(A).

* PSD: :func:`scipy.signal.welch`, Hann window, 50 % overlap, linear detrending off (the signal
  has no mean), ``nperseg`` the largest power of two with at least four segments' worth of signal,
  capped at 8192 (5.9 Hz bins at 48 kHz) and at least 256 (below 1024 samples, one segment: the
  whole signal); scaling "density" (Pa^2/Hz), so that
  ``sum(PSD) * df`` is the mean square pressure.
* Dominant frequency: the largest PSD bin in the audible band (20 Hz - 20 kHz), refined by a
  parabola through the log-PSD of it and its two neighbours (within half a bin of the bin).
* SPL: ``Lp = 10 log10(mean(p**2) / p_ref**2)`` of the time signal (``p_ref = 20 uPa``); the
  rendered signal is band-limited to below 24 kHz by the resampling, with its mean removed.
* dB(A): ``L_A = 10 log10(sum(PSD(f) A(f)**2) df / p_ref**2)`` with the IEC 61672-1 A weighting
  (:mod:`detachwave.sound.weighting`) as an amplitude gain; weighting the PSD is the same as
  filtering the signal up to Welch's spectral leakage (a tone leaks over about +-2 bins).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from detachwave.sound.dipole import P_REF
from detachwave.sound.weighting import a_weighting_gain

AUDIBLE_BAND = (20.0, 20000.0)      # Hz


def segment_length(n: int) -> int:
    """Welch's ``nperseg`` for ``n`` samples (module docstring): one segment (a Hann-windowed
    periodogram) below 1024 samples."""
    if n < 1024:
        return int(n)
    return int(min(8192, max(256, 2 ** int(np.floor(np.log2(n / 4))))))


@dataclass
class Spectrum:
    """Welch PSD (``frequency`` Hz, ``psd`` Pa^2/Hz) and what is read from it."""

    frequency: np.ndarray
    psd: np.ndarray
    nperseg: int
    rate: float
    p_rms: float                  # Pa, of the time signal
    spl_db: float                 # dB re 20 uPa
    spl_a_db: float               # dB(A) re 20 uPa
    dominant_frequency: float     # Hz
    dominant_bin: float           # Hz, the centre of the largest bin

    @property
    def resolution(self) -> float:
        """The bin width (Hz)."""
        return float(self.rate / self.nperseg)

    def summary(self) -> dict:
        return {"p_rms_pa": self.p_rms, "spl_db": self.spl_db, "spl_a_db": self.spl_a_db,
                "dominant_frequency_hz": self.dominant_frequency, "dominant_bin_hz": self.dominant_bin,
                "frequency_resolution_hz": self.resolution, "welch_nperseg": self.nperseg,
                "welch_window": "hann", "welch_overlap": 0.5}


def level_db(mean_square: float) -> float:
    """``10 log10(mean_square / p_ref**2)`` (dB re 20 uPa); -inf for silence."""
    with np.errstate(divide="ignore"):
        return float(10.0 * np.log10(mean_square / P_REF ** 2))


def spectrum(pressure: np.ndarray, rate: float) -> Spectrum:
    """The Welch spectrum, dominant frequency, SPL and dB(A) of ``pressure`` (Pa) at ``rate`` (Hz)."""
    from scipy.signal import welch
    p = np.asarray(pressure, float)
    p = p - p.mean()
    nperseg = segment_length(p.size)
    f, psd = welch(p, fs=rate, window="hann", nperseg=nperseg, noverlap=nperseg // 2,
                   detrend=False, scaling="density")
    df = f[1] - f[0]
    spl = level_db(float(np.mean(p * p)))
    spl_a = level_db(float(np.sum(psd * a_weighting_gain(f) ** 2) * df))
    band = (f >= AUDIBLE_BAND[0]) & (f <= AUDIBLE_BAND[1])
    if not band.any() or not np.any(psd[band] > 0):
        dominant = peak_bin = float("nan")
    else:
        idx = np.flatnonzero(band)[int(np.argmax(psd[band]))]
        peak_bin = float(f[idx])
        dominant = peak_bin
        if 0 < idx < f.size - 1 and np.all(psd[idx - 1:idx + 2] > 0):
            a, b, c = np.log(psd[idx - 1:idx + 2])
            denom = a - 2 * b + c
            if denom < 0:
                dominant = peak_bin + float(np.clip(0.5 * (a - c) / denom, -0.5, 0.5)) * df
    return Spectrum(f, psd, nperseg, float(rate), float(np.sqrt(np.mean(p * p))), spl, spl_a,
                    dominant, peak_bin)


def spectrogram(pressure: np.ndarray, rate: float, nperseg: int = 256):
    """``(f, t, Sxx)``: a Hann-window spectrogram (75 % overlap; PSD in Pa^2/Hz per column)."""
    from scipy.signal import spectrogram as _spectrogram
    p = np.asarray(pressure, float)
    nperseg = int(min(nperseg, max(16, p.size // 4)))
    return _spectrogram(p - p.mean(), fs=rate, window="hann", nperseg=nperseg,
                        noverlap=3 * nperseg // 4, detrend=False, scaling="density")

"""Frequency weighting A of IEC 61672-1:2013 (sound level meters), in its closed form.

The standard defines the A weighting (its Annex E, equations E.1 to E.6) by four pole
frequencies that follow from a reference frequency ``f_r = 1000 Hz``, two corner frequencies
``f_L = 10**1.5 Hz`` and ``f_H = 10**3.9 Hz``, ``D**2 = 1/2`` and ``f_A = 10**2.45 Hz``::

    c  = f_L**2 f_H**2
    b  = (f_r**2 + f_L**2 f_H**2 / f_r**2 - D (f_L**2 + f_H**2)) / (1 - D)
    f1 = sqrt((-b - sqrt(b**2 - 4 c)) / 2)  ~   20.60 Hz
    f4 = sqrt((-b + sqrt(b**2 - 4 c)) / 2)  ~ 12194.2 Hz
    f2 = (3 - sqrt(5)) / 2 f_A              ~  107.65 Hz
    f3 = (3 + sqrt(5)) / 2 f_A              ~  737.86 Hz

    A(f) = 20 log10( f4**2 f**4 / ((f**2 + f1**2) sqrt(f**2 + f2**2) sqrt(f**2 + f3**2) (f**2 + f4**2)) ) - A1000

where ``A1000`` (about -2.000 dB) normalises the weighting to 0 dB at 1 kHz; here it is computed
from the same expression, not the rounded constant. The standard's Table 3 lists the weighting at
the nominal one-third-octave frequencies, computed at the exact base-10 frequencies
``f_m = 1000 * 10**(n/10)`` (31.62 Hz for "31.5 Hz") and rounded to 0.1 dB; tests/sound compares
with it.
"""
from __future__ import annotations

import numpy as np

F_R = 1000.0                     # Hz, reference frequency
F_L = 10.0 ** 1.5                # Hz
F_H = 10.0 ** 3.9                # Hz
D = np.sqrt(0.5)                 # D (D**2 = 1/2)
F_A = 10.0 ** 2.45               # Hz


def pole_frequencies() -> tuple[float, float, float, float]:
    """``(f1, f2, f3, f4)`` in Hz from the standard's defining constants (module docstring)."""
    c = F_L ** 2 * F_H ** 2
    b = (F_R ** 2 + F_L ** 2 * F_H ** 2 / F_R ** 2 - D * (F_L ** 2 + F_H ** 2)) / (1.0 - D)
    root = np.sqrt(b * b - 4.0 * c)
    f1 = np.sqrt((-b - root) / 2.0)
    f4 = np.sqrt((-b + root) / 2.0)
    f2 = (3.0 - np.sqrt(5.0)) / 2.0 * F_A
    f3 = (3.0 + np.sqrt(5.0)) / 2.0 * F_A
    return float(f1), float(f2), float(f3), float(f4)


def _response(f) -> np.ndarray:
    f1, f2, f3, f4 = pole_frequencies()
    f = np.asarray(f, dtype=float)
    f2_ = f * f
    return (f4 ** 2 * f2_ * f2_) / ((f2_ + f1 ** 2) * np.sqrt(f2_ + f2 ** 2) * np.sqrt(f2_ + f3 ** 2)
                                    * (f2_ + f4 ** 2))


def a_weighting_gain(f) -> np.ndarray:
    """The A weighting as an amplitude gain (1 at 1 kHz) at frequencies ``f`` (Hz); 0 at 0 Hz."""
    return _response(f) / _response(F_R)


def a_weighting_db(f) -> np.ndarray:
    """The A weighting in dB (0 dB at 1 kHz) at frequencies ``f`` (Hz); -inf at 0 Hz."""
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(a_weighting_gain(f))

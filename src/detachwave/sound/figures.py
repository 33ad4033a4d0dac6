"""Figures of a rendered squeak: the spectrum (Welch PSD, its A-weighted twin, the audible band,
the dominant and the front-crossing frequencies, the levels) and the waveform with its
spectrogram (the audible band, the analysed window, the junctions of a repeated render).

Constrained layout, symbols with units on every axis, written with
:func:`detachwave.plot.save.save_figure` (``--format png|pdf|svg``).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from detachwave.plot.save import new_figure, save_figure
from detachwave.sound.dipole import P_REF
from detachwave.sound.spectrum import AUDIBLE_BAND, spectrogram
from detachwave.sound.weighting import a_weighting_gain

BAND_COLOUR = "#e8f1e4"
F_MIN, F_MAX = 10.0, 24000.0      # Hz, the frequency axes
MAX_JUNCTIONS = 12                 # crossfades marked on the waveform and spectrogram


def _db_density(psd):
    with np.errstate(divide="ignore"):
        return 10 * np.log10(np.maximum(psd, 1e-300) / P_REF ** 2)


def _title(sound) -> str:
    lis = sound.metadata["listener"]
    where = f"r = {lis['distance_m']:g} m, {lis['angle_deg']:g}° from the contact normal"
    return ("steady part, repeated; " if sound.repeated else "") + where


def plot_spectrum(sound, ax=None):
    """The Welch PSD of the analysed window in dB re (20 µPa)²/Hz against frequency (log)."""
    if ax is None:
        ax = new_figure((6.4, 4.4)).subplots()
    a = sound.analysis
    f, psd = a.frequency[1:], a.psd[1:]
    ax.axvspan(*AUDIBLE_BAND, color=BAND_COLOUR, zorder=0, label="audible band 20 Hz–20 kHz")
    ax.semilogx(f, _db_density(psd), color="k", lw=1.2, label="$p$ (flat)")
    ax.semilogx(f, _db_density(psd * a_weighting_gain(f) ** 2), color="tab:purple", lw=1.0, ls="--",
                label="$p_A$ (A-weighted)")
    if np.isfinite(a.dominant_frequency):
        ax.axvline(a.dominant_frequency, color="tab:red", lw=1.0,
                   label=f"dominant $f_d$ = {a.dominant_frequency:.0f} Hz")
    if sound.crossing_frequency:
        ax.axvline(sound.crossing_frequency, color="tab:blue", lw=1.0, ls=":",
                   label=f"front crossings $f_c$ = {sound.crossing_frequency:.0f} Hz")
    ax.set_xlim(F_MIN, F_MAX)
    finite = _db_density(psd)[(f >= F_MIN) & np.isfinite(_db_density(psd))]
    if finite.size:
        top = float(np.max(finite))
        ax.set_ylim(top - 90, top + 10)
    ax.set_xlabel("frequency $f$ (Hz)")
    ax.set_ylabel("PSD of $p$ (dB re (20 µPa)²/Hz)")
    t0, t1 = sound.metadata["analysis_window_s"]
    ax.set_title(f"{_title(sound)}\nwindow {t0 * 1e3:.2f}–{t1 * 1e3:.2f} ms; $L_p$ = {a.spl_db:.1f} dB, "
                 f"$L_A$ = {a.spl_a_db:.1f} dB(A) re 20 µPa; Δf = {a.resolution:.3g} Hz", fontsize=9)
    ax.legend(fontsize=8, loc="lower left")
    return ax


def plot_waveform_and_spectrogram(sound, fig=None):
    """Two rows: the pressure ``p(t)`` (Pa) and its spectrogram (frequency on a log axis, the
    audible band's edges dashed), time in ms at the listener."""
    if fig is None:
        fig = new_figure((6.4, 5.6))
    ax_p, ax_s = fig.subplots(2, 1, sharex=True, height_ratios=(1, 2))
    t_ms = sound.time * 1e3
    ax_p.plot(t_ms, sound.pressure, color="k", lw=0.4)
    ax_p.set_ylabel("pressure $p$ (Pa)")
    t0, t1 = sound.analysis_window
    if not sound.repeated:
        for ax in (ax_p, ax_s):
            ax.axvspan(t0 * 1e3, t1 * 1e3, color="tab:orange", alpha=0.12, lw=0,
                       label="analysed (steady) window" if ax is ax_p else None)
    shown = sound.junctions[:MAX_JUNCTIONS]
    for j in shown:
        for ax in (ax_p, ax_s):
            ax.axvline(j * 1e3, color="tab:cyan" if ax is ax_s else "tab:red", lw=0.6, ls=":",
                       label=(("crossfades between repeated copies" if len(shown) == len(sound.junctions)
                               else f"crossfades (the first {len(shown)} of {len(sound.junctions)})")
                              if (ax is ax_p and j == shown[0]) else None))
    if ax_p.get_legend_handles_labels()[0]:
        ax_p.legend(fontsize=8, loc="upper right")
    f, t, sxx = spectrogram(sound.pressure, sound.rate)
    keep = f > 0
    db = _db_density(sxx[keep])
    top = float(np.nanmax(db)) if db.size else 0.0
    mesh = ax_s.pcolormesh(sound.time[0] * 1e3 + t * 1e3, f[keep], db, shading="auto", cmap="magma",
                           vmin=top - 80, vmax=top, rasterized=True)
    ax_s.set_yscale("log")
    ax_s.set_ylim(F_MIN, F_MAX)
    for edge in AUDIBLE_BAND:
        ax_s.axhline(edge, color="0.6", lw=1.0, ls="--")
    ax_s.text(0.01, 0.02, "audible band 20 Hz–20 kHz: between the dashed lines", transform=ax_s.transAxes,
              fontsize=7, va="bottom", bbox=dict(facecolor="w", edgecolor="none", alpha=0.8, pad=1.5))
    if sound.crossing_frequency:
        ax_s.axhline(sound.crossing_frequency, color="tab:cyan", lw=0.8, ls=":")
        ax_s.text(0.99, sound.crossing_frequency, "front crossings $f_c$", transform=ax_s.get_yaxis_transform(),
                  ha="right", va="bottom", fontsize=7, bbox=dict(facecolor="w", edgecolor="none", alpha=0.8, pad=1))
    ax_s.set_xlabel("time at the listener $t$ (ms)")
    ax_s.set_ylabel("frequency $f$ (Hz)")
    fig.colorbar(mesh, ax=ax_s, label="PSD (dB re (20 µPa)²/Hz)")
    ax_p.set_title(_title(sound) + (f" ({len(sound.junctions) + 1} copies)" if sound.repeated else ""),
                   fontsize=9)
    return fig


def write_figures(sound, stem, fmt: str = "png") -> list[Path]:
    """``<stem>_spectrum`` and ``<stem>_spectrogram`` in ``fmt``; returns the paths."""
    stem = Path(stem)
    fig = new_figure((6.4, 4.4))
    plot_spectrum(sound, fig.subplots())
    paths = [save_figure(fig, stem.with_name(stem.name + "_spectrum"), fmt)]
    fig = new_figure((6.4, 5.6))
    plot_waveform_and_spectrogram(sound, fig)
    paths.append(save_figure(fig, stem.with_name(stem.name + "_spectrogram"), fmt))
    return paths

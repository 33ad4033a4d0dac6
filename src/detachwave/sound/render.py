"""From a run (or any force history) to a calibrated 48 kHz WAV: :func:`render`.

Steps (docs/sound.md):

1. the far-field dipole pressure on a uniform grid at ``M * 48 kHz`` (:mod:`detachwave.sound.dipole`);
2. anti-aliased decimation by ``M`` to 48 kHz with :func:`scipy.signal.resample_poly` and the
   FIR of :func:`antialias_filter`: a Kaiser-window low-pass (``scipy.signal.firwin``, length and
   beta from ``kaiserord`` for 86 dB), passband to 20 kHz, stopband from 24 kHz (the output's
   Nyquist frequency). Its passband ripple and stopband attenuation are measured on the designed
   taps (``freqz``, 2**20 points) and recorded: about 5e-5 (0.0005 dB) and 85 dB; the filter is
   zero-phase (``resample_poly`` removes its delay);
3. optionally (``repeat_to``) the run's steady part repeated to a chosen duration with
   equal-power (sine/cosine) crossfades (:func:`steady_window`, :func:`repeat_with_crossfades`);
4. the WAV: 16-bit PCM, mono, 48 kHz, written with the standard library's :mod:`wave`, peak
   normalised to -1 dBFS (``peak |p| = 0.891 * 32767`` counts) and 5 ms raised-cosine fades at its
   two ends. The calibration ``pascal_per_count`` (Pa per count: ``p = count * pascal_per_count``)
   is in the sidecar JSON (same name, ``.json``) with all the other metadata, and in the WAV's
   LIST/INFO chunk (``ICMT``, as ``pascal_per_count=...``), with the word ``REPEATED`` there and
   in ``INAM`` when the steady part was repeated. :func:`read_wav` reads both back.
"""
from __future__ import annotations

import io
import json
import math
import struct
import wave
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from detachwave.errors import UserInputError
from detachwave.sound.dipole import (C0_AIR, OUTPUT_RATE, ForceSeries, derivative_gain_error,
                                     far_field_pressure, read_forces)
from detachwave.sound.spectrum import Spectrum, spectrum

PASSBAND = 20000.0        # Hz
STOPBAND = 24000.0        # Hz
DESIGN_ATTENUATION = 86.0  # dB, kaiserord's target (gives >= 85 dB measured)
PEAK_LEVEL = 10 ** (-1 / 20)  # -1 dBFS
FULL_SCALE = 32767
EDGE_FADE = 5e-3          # s, raised-cosine fade at the two ends of the WAV
CROSSFADE = 10e-3         # s, crossfade between repeated copies (at most a quarter of the copy)
MIN_STEADY = 1e-3         # s, shortest steady window taken from the run's events
MAX_DURATION = 600.0      # s, longest --repeat-to


@dataclass(frozen=True)
class AntialiasFilter:
    taps: np.ndarray
    rate: float                      # Hz, the rate the filter runs at (before decimation)
    passband_ripple: float           # max | |H| - 1 | up to PASSBAND (amplitude)
    stopband_attenuation_db: float   # -20 log10 max |H| from STOPBAND up
    beta: float

    def summary(self) -> dict:
        return {"type": "FIR low-pass, Kaiser window (scipy.signal.firwin, kaiserord)",
                "taps": int(self.taps.size), "kaiser_beta": self.beta, "rate_hz": self.rate,
                "passband_hz": [0.0, PASSBAND], "stopband_from_hz": STOPBAND,
                "passband_ripple": self.passband_ripple,
                "passband_ripple_db": 20 * math.log10(1 + self.passband_ripple),
                "stopband_attenuation_db": self.stopband_attenuation_db}


@lru_cache(maxsize=8)
def antialias_filter(rate: float) -> AntialiasFilter:
    """The anti-aliasing low-pass at ``rate`` (Hz; module docstring), with its measured ripple and
    stopband attenuation."""
    from scipy.signal import firwin, freqz, kaiserord
    numtaps, beta = kaiserord(DESIGN_ATTENUATION, (STOPBAND - PASSBAND) / (rate / 2))
    numtaps |= 1                                   # odd: a type I linear-phase FIR
    taps = firwin(numtaps, (PASSBAND + STOPBAND) / 2, window=("kaiser", beta), fs=rate)
    w, h = freqz(taps, worN=2 ** 20, fs=rate)
    mag = np.abs(h)
    ripple = float(np.max(np.abs(mag[w <= PASSBAND] - 1.0)))
    stop = float(-20 * np.log10(np.max(mag[w >= STOPBAND])))
    return AntialiasFilter(taps, float(rate), ripple, stop, float(beta))


def resample_to_output(signal: np.ndarray, rate: float, factor: int) -> tuple[np.ndarray, AntialiasFilter | None]:
    """``signal`` at ``rate`` = ``factor * 48 kHz`` decimated to 48 kHz through the anti-aliasing
    filter (returned; None when ``factor`` is 1: nothing to do)."""
    from scipy.signal import resample_poly
    if factor == 1:
        return np.asarray(signal, float), None
    filt = antialias_filter(float(rate))
    return resample_poly(signal, 1, factor, window=filt.taps), filt


# ------------------------------------------------------------------ the steady part, repeated

@dataclass
class SteadyWindow:
    start: float      # s (record time)
    end: float        # s
    rule: str

    def summary(self) -> dict:
        return {"start_s": self.start, "end_s": self.end, "rule": self.rule}


def _ramp_time(ds) -> float:
    from detachwave.config.load import tomllib
    try:
        return float(tomllib.loads(ds.attrs.get("config", ""))["loading"]["ramp_time"])
    except Exception:
        return 0.0


def steady_window(ds, events=None, t_end: float | None = None) -> SteadyWindow:
    """The run's steady part: from the first of these that leaves at least 1 ms before the end
    of the record: D (a new stick front after the first train of fronts: the cycles that follow
    repeat), A (the first forward front: the wave train itself), the end of the speed ramp
    (``sliding_start_time + loading.ramp_time``); to the end of the record. ``events`` is the
    analysis's :class:`~detachwave.analysis.events.ForceEvents` (None: none found)."""
    time = np.asarray(ds["time"].values, float)
    t_end = float(time[-1] if t_end is None else t_end)
    t_slide = ds.attrs.get("sliding_start_time")
    candidates = []
    if events is not None:
        for name, what in (("D", "event D (a new stick front after the first train of fronts)"),
                           ("A", "event A (the first forward front)")):
            value = events.get(name) if isinstance(events, dict) else getattr(events, name, None)
            if value is not None and np.isfinite(value):
                candidates.append((float(value), what))
    if t_slide is not None and np.isfinite(t_slide):
        ramp = _ramp_time(ds)
        candidates.append((float(t_slide) + ramp, f"the end of the speed ramp (sliding_start_time + "
                                                   f"ramp_time = {float(t_slide) + ramp:.6g} s)"))
    for start, what in candidates:
        if t_end - start >= MIN_STEADY:
            return SteadyWindow(start, t_end, f"from {what} to the end of the record")
    return SteadyWindow(float(time[0]), t_end, "the whole record (no sliding start, or under 1 ms after it)")


def _fade(n: int, kind: str) -> np.ndarray:
    x = (np.arange(n) + 0.5) / n
    if kind == "in":
        return np.sin(0.5 * np.pi * x)
    if kind == "out":
        return np.cos(0.5 * np.pi * x)
    raise ValueError(kind)


def repeat_with_crossfades(segment: np.ndarray, rate: float, duration: float,
                           crossfade: float = CROSSFADE) -> tuple[np.ndarray, list[float], float]:
    """``segment`` repeated to ``duration`` (s) with equal-power crossfades of ``crossfade`` s (at
    most a quarter of the segment); returns the signal, the junction times (s, centres of the
    crossfades) and the crossfade used (s). Equal power (sin/cos fades) keeps the level of a
    signal that is not coherent across the junction (a squeak's phase is not)."""
    segment = np.asarray(segment, float)
    n_total = int(round(duration * rate))
    n_seg = segment.size
    n_x = int(min(round(crossfade * rate), n_seg // 4))
    if n_x < 1 or n_seg < 4:
        raise UserInputError(f"--repeat-to: the steady part has only {n_seg} samples at {rate:g} Hz; too "
                             "short to repeat (a run with more sliding is needed).")
    hop = n_seg - n_x
    out = np.zeros(n_total + n_seg)
    fade_in, fade_out = _fade(n_x, "in"), _fade(n_x, "out")
    junctions = []
    start = 0
    while start < n_total:
        copy = segment.copy()
        if start > 0:
            copy[:n_x] *= fade_in
            junctions.append((start + n_x / 2) / rate)
        copy[-n_x:] *= fade_out
        out[start:start + n_seg] += copy
        start += hop
    return out[:n_total], junctions, n_x / rate


def edge_fades(signal: np.ndarray, rate: float, length: float = EDGE_FADE) -> np.ndarray:
    """``signal`` with raised-cosine fades of ``length`` s (at most a tenth of it) at both ends."""
    out = np.array(signal, float)
    n = int(min(round(length * rate), out.size // 10))
    if n > 0:
        ramp = 0.5 - 0.5 * np.cos(np.pi * (np.arange(n) + 0.5) / n)
        out[:n] *= ramp
        out[-n:] *= ramp[::-1]
    return out


# ------------------------------------------------------------------ WAV with LIST/INFO

def _info_chunk(info: dict[str, str]) -> bytes:
    body = b"INFO"
    for key, text in info.items():
        data = text.encode("ascii", "replace") + b"\x00"
        body += key.encode("ascii") + struct.pack("<I", len(data)) + data + (b"\x00" if len(data) % 2 else b"")
    return b"LIST" + struct.pack("<I", len(body)) + body


def write_wav(path: Path, counts: np.ndarray, rate: int, info: dict[str, str]) -> None:
    """A mono 16-bit PCM WAV of ``counts`` (int16) at ``rate`` Hz with a LIST/INFO chunk after
    the data (standard RIFF; the stdlib writes the fmt and data chunks)."""
    buffer = io.BytesIO()
    with wave.open(buffer, "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(int(rate))
        w.writeframes(np.asarray(counts, "<i2").tobytes())
    data = bytearray(buffer.getvalue())
    data += _info_chunk(info)
    data[4:8] = struct.pack("<I", len(data) - 8)
    Path(path).write_bytes(bytes(data))


def _chunks(raw: bytes):
    pos = 12
    while pos + 8 <= len(raw):
        cid, size = raw[pos:pos + 4], struct.unpack("<I", raw[pos + 4:pos + 8])[0]
        yield cid, raw[pos + 8:pos + 8 + size]
        pos += 8 + size + (size % 2)


def read_wav(path) -> tuple[int, np.ndarray, dict[str, str], float | None]:
    """``(rate, counts, info, pascal_per_count)`` of a WAV written by :func:`write_wav`:
    ``pressure = counts * pascal_per_count`` (None when the INFO chunk has no calibration)."""
    path = Path(path)
    with wave.open(str(path), "rb") as w:
        rate, width, channels = w.getframerate(), w.getsampwidth(), w.getnchannels()
        frames = w.readframes(w.getnframes())
    if width != 2 or channels != 1:
        raise UserInputError(f"{path}: a {8 * width}-bit, {channels}-channel WAV; detachwave writes mono 16-bit")
    counts = np.frombuffer(frames, "<i2").astype(float)
    info = {}
    for cid, body in _chunks(path.read_bytes()):
        if cid == b"LIST" and body[:4] == b"INFO":
            for key, text in _chunks(b"RIFF\x00\x00\x00\x00WAVE" + body[4:]):
                info[key.decode("ascii")] = text.rstrip(b"\x00").decode("ascii", "replace")
    scale = None
    for part in info.get("ICMT", "").split(";"):
        if part.strip().startswith("pascal_per_count="):
            scale = float(part.split("=", 1)[1])
    return rate, counts, info, scale


# ------------------------------------------------------------------ render

@dataclass
class Sound:
    """A rendered sound: ``pressure`` (Pa, 48 kHz, what the WAV holds before quantisation and
    edge fades), ``time`` (s, listener time of each sample), the ``analysis`` spectrum (of the
    analysed window: the steady part of a run), and the metadata written beside the WAV."""

    pressure: np.ndarray
    rate: int
    time: np.ndarray
    analysis: Spectrum
    analysis_window: tuple[float, float]     # s, listener time
    metadata: dict
    repeated: bool = False
    junctions: list[float] = field(default_factory=list)   # s, listener time
    crossing_frequency: float | None = None  # Hz, the analysis' forward-front crossings

    @property
    def analysed_pressure(self) -> np.ndarray:
        t0, t1 = self.analysis_window
        return self.pressure[(self.time >= t0) & (self.time <= t1)]

    def counts(self) -> tuple[np.ndarray, float]:
        """``(int16 counts, pascal_per_count)``: peak-normalised to -1 dBFS, edge fades applied."""
        faded = edge_fades(self.pressure, self.rate)
        peak = float(np.max(np.abs(faded))) if faded.size else 0.0
        scale = peak / (PEAK_LEVEL * FULL_SCALE) if peak > 0 else 1.0
        counts = np.clip(np.round(faded / scale), -FULL_SCALE, FULL_SCALE).astype(np.int16)
        return counts, scale

    def write(self, path, *, sidecar: bool = True) -> list[Path]:
        """Write the WAV (and its sidecar JSON); returns the paths."""
        path = Path(path)
        counts, scale = self.counts()
        meta = dict(self.metadata)
        meta["wav"] = {"file": path.name, "format": "RIFF WAVE, PCM 16-bit signed, mono", "rate_hz": self.rate,
                       "samples": int(counts.size), "duration_s": counts.size / self.rate,
                       "pascal_per_count": scale, "full_scale_pa": scale * FULL_SCALE,
                       "peak_dbfs": -1.0, "edge_fades_s": EDGE_FADE,
                       "calibration": "pressure (Pa) = sample (int16 count) * pascal_per_count"}
        self.metadata["wav"] = meta["wav"]
        tag = "REPEATED steady part; " if self.repeated else ""
        rep = meta.get("repeat") or {}
        comment = (f"pascal_per_count={scale:.9g}; {tag}far-field dipole pressure at "
                   f"{meta['listener']['distance_m']:g} m, angle {meta['listener']['angle_deg']:g} deg; "
                   f"SPL {self.analysis.spl_db:.1f} dB, {self.analysis.spl_a_db:.1f} dB(A) re 20 uPa; "
                   f"dominant {self.analysis.dominant_frequency:.1f} Hz")
        if self.repeated:
            comment += (f"; steady part {rep['window_start_s']:.6g}-{rep['window_end_s']:.6g} s repeated to "
                        f"{rep['duration_s']:g} s with {rep['crossfade_s'] * 1e3:.3g} ms crossfades")
        from detachwave._version import __version__
        info = {"INAM": ("detachwave squeak (REPEATED steady part)" if self.repeated else "detachwave squeak"),
                "ISFT": f"detachwave {__version__}", "ICMT": comment}
        write_wav(path, counts, self.rate, info)
        paths = [path]
        if sidecar:
            side = path.with_suffix(".json")
            side.write_text(json.dumps(_jsonable(meta), indent=2) + "\n")
            paths.append(side)
        return paths


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    return value


def _run_analysis(ds):
    """The analysis' events and forward-front crossing frequency of a run (None, None when the
    file has no kymograph or the analysis fails)."""
    if "contact" not in ds:
        return None, None
    try:
        from detachwave.analysis import analyze
        analysis = analyze(ds)
    except Exception:           # a damaged or partial kymograph: the sound does not need it
        return None, None
    freq = analysis.frequency
    crossing = None
    if freq is not None and np.isfinite(getattr(freq, "front_mean", np.nan)):
        crossing = float(freq.front_mean)
    return analysis.events, crossing


def render(result, *, distance: float = 1.0, angle_deg: float = 0.0, azimuth_deg: float = 0.0,
           c0: float = C0_AIR, depth: float | None = None, repeat_to: float | None = None,
           window: tuple[float, float] | None = None, forces: ForceSeries | None = None,
           source: str | None = None, summary: dict | None = None) -> Sound:
    """The squeak of a run: the far-field dipole pressure of its contact force at a listener
    ``distance`` m away (``angle_deg`` from the contact normal towards +x, ``azimuth_deg`` from +x
    towards +y in 3D), in air of sound speed ``c0`` m/s, at 48 kHz (module docstring).

    ``result``: a result dataset or the path of a result.nc (or None with ``forces``, a
    :class:`~detachwave.sound.dipole.ForceSeries`). ``depth`` (m): the depth of a 2D run (None:
    its contact length at the start of sliding). ``repeat_to`` (s): render the run's steady part
    (:func:`steady_window`) repeated to this duration. ``window`` (s, record time): the analysed
    window (default: the steady part of a run, the whole record otherwise). ``summary``: the
    run's summary.json (its ``events`` and ``frequency``) instead of analysing the run again; by
    default the summary.json beside a result file is used when it is newer than the file.
    """
    import xarray as xr
    ds = None
    if forces is None:
        ds, source = _open(result, source)
        forces = read_forces(ds, depth=depth, source=source)
    source = source or forces.source
    if repeat_to is not None and not (np.isfinite(repeat_to) and 0 < repeat_to <= MAX_DURATION):
        raise UserInputError(f"--repeat-to {repeat_to!r}: the duration to repeat the steady part to must be "
                             f"a positive number of seconds, at most {MAX_DURATION:g}.")
    uniform = far_field_pressure(forces, distance=distance, angle_deg=angle_deg, azimuth_deg=azimuth_deg, c0=c0)
    p48, filt = resample_to_output(uniform.pressure, uniform.rate, uniform.factor)
    rate = OUTPUT_RATE
    t_emit = uniform.t0 + np.arange(p48.size) / rate
    delay = uniform.delay

    if summary is None and ds is not None and not isinstance(result, xr.Dataset):
        summary = _summary_beside(Path(result))
    if summary is not None:
        events = summary.get("events")
        crossing = (summary.get("frequency") or {}).get("forward_front_frequency")
    else:
        events, crossing = (None, None) if ds is None else _run_analysis(ds)
    if window is not None:
        steady = SteadyWindow(float(window[0]), float(window[1]), "given")
    elif ds is not None:
        steady = steady_window(ds, events, t_end=float(forces.time[-1]))
    else:
        steady = SteadyWindow(float(forces.time[0]), float(forces.time[-1]), "the whole record")
    in_window = (t_emit >= steady.start) & (t_emit <= steady.end)
    if in_window.sum() < 16:
        raise UserInputError(f"the analysed window {steady.start:.6g}-{steady.end:.6g} s holds "
                             f"{int(in_window.sum())} samples at 48 kHz; it must hold at least 16.")
    analysis = spectrum(p48[in_window], rate)

    repeated, junctions, repeat_meta = False, [], None
    if repeat_to is not None:
        segment = p48[in_window]
        pressure, junctions_rel, crossfade = repeat_with_crossfades(segment, rate, float(repeat_to))
        time = steady.start + delay + np.arange(pressure.size) / rate   # the copies' own clock
        junctions = [steady.start + delay + j for j in junctions_rel]
        repeated = True
        repeat_meta = {"window_start_s": steady.start, "window_end_s": steady.end, "rule": steady.rule,
                       "duration_s": float(repeat_to), "copies": len(junctions) + 1, "crossfade_s": crossfade,
                       "crossfade": "equal power (sin/cos)",
                       "copy_period_s": (junctions[1] - junctions[0]) if len(junctions) > 1 else None,
                       "junctions_s": junctions[:20], "junctions_listed": min(20, len(junctions)),
                       "note": "the sound is the steady part of the run repeated, not a longer simulation"}
        t_window = (float(time[0]), float(time[-1]))
    else:
        pressure, time = p48, t_emit + delay
        t_window = (steady.start + delay, steady.end + delay)

    from detachwave._version import __version__
    meta = {
        "written_by": f"detachwave {__version__}",
        "source": source,
        "model": "far-field compact dipole (Curle): p = n . dF/dt (t - r/c0) / (4 pi c0 r)",
        "listener": {"distance_m": float(distance), "angle_deg": float(angle_deg),
                     "azimuth_deg": float(azimuth_deg), "c0_m_s": float(c0), "delay_s": delay,
                     "direction": "angle from the contact normal towards +x (sliding); azimuth from +x "
                                  "towards +y (3D)"},
        "force": {"dimension": forces.dim, "depth_m": forces.depth, "depth_source": forces.depth_source,
                  "mean_force_n": uniform.mean_force, "record_rate_hz": forces.sampling_rate,
                  "record_start_s": float(forces.time[0]), "record_end_s": float(forces.time[-1]),
                  "notes": forces.notes},
        "derivative": {"method": "not-a-knot cubic spline through the recorded samples, differentiated "
                                 "analytically, evaluated on a uniform grid",
                       "uniform_rate_hz": uniform.rate,
                       "gain_error_at_20khz": derivative_gain_error(forces.time, 20000.0)},
        "resampling": ({"method": f"scipy.signal.resample_poly(x, 1, {uniform.factor}, window=taps)",
                        "filter": filt.summary()} if filt is not None else
                       {"method": "none (the record is at or below 48 kHz)"}),
        "analysis_window_s": [steady.start, steady.end],
        "analysis_window_rule": steady.rule,
        "analysis": analysis.summary(),
        "front_crossing_frequency_hz": crossing,
        "repeated": repeated,
        "repeat": repeat_meta,
        "limits": "docs/sound.md: a compact source in free field, the contact force as the force on the "
                  "air; an estimate of the dipole's sound, not of a microphone's reading",
    }
    return Sound(pressure, rate, time, analysis, t_window, meta, repeated, junctions, crossing)


def _summary_beside(path: Path) -> dict | None:
    """summary.json beside a result file, if it is at least as new as the file."""
    side = path.parent / "summary.json"
    try:
        if side.is_file() and side.stat().st_mtime >= path.stat().st_mtime:
            return json.loads(side.read_text())
    except (OSError, ValueError):
        pass
    return None


def _open(result, source):
    import xarray as xr
    if isinstance(result, xr.Dataset):
        return result, source or "dataset"
    path = Path(result)
    if not path.is_file():
        raise UserInputError(f"{path}: no such file. 'detachwave sound' needs a run's result file "
                             "(e.g. runs/<case>/result.nc).")
    try:
        ds = xr.open_dataset(path, engine="h5netcdf").load()
    except Exception as err:
        raise UserInputError(f"{path}: cannot be read as netCDF4/HDF5 ({type(err).__name__}: {err}); give a "
                             "result.nc written by detachwave.") from None
    return ds, source or str(path)

"""Calibration of a video: the time of each frame (s) and the size of a pixel (m).

Sources, in order: the file's per-frame timestamps, its recorded frame rate, its pixel size; else
the user's ``--fps`` (``100000``, ``100kHz``, ``100 kfps``, or a frame interval like ``10us``) and
``--pixel-size`` (``0.2mm``, ``200um``; a unit is required). A value the user gives that
contradicts the file by more than 1 % is an error, and so is a missing one; the message names the
flag to give.

Phantom files may be *saved* with a decimation (every n-th recorded frame): the setup then holds
the recording rate while the timestamps show n times its interval. The time axis always comes
from the timestamps when the file has them, and ``--fps`` may name either rate.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from detachwave.errors import UserInputError
from detachwave.video.reader_base import VideoMetadata

LENGTH_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "micron": 1e-6, "microns": 1e-6,
                "micrometer": 1e-6, "nm": 1e-9}
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
RATE_UNITS = {"": 1.0, "hz": 1.0, "fps": 1.0, "khz": 1e3, "kfps": 1e3, "k": 1e3, "mhz": 1e6, "mfps": 1e6}
_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([A-Za-zµμ/]*)\s*$")
TOLERANCE = 0.01


def _split(text: str | float, flag: str) -> tuple[float, str]:
    if isinstance(text, (int, float)):
        return float(text), ""
    match = _QUANTITY.match(str(text))
    if not match:
        raise UserInputError(f"{flag} {text!r} is not a number with a unit; write e.g. {flag} "
                             + ("100kHz" if flag == "--fps" else "0.2mm"))
    unit = match.group(2).replace("µ", "u").replace("μ", "u").lower()
    return float(match.group(1)), unit


def parse_frame_rate(text: str | float) -> float:
    """``"100kHz"``, ``"100000"``, ``"1e5 fps"`` or an interval ``"10us"`` -> frames/s."""
    value, unit = _split(text, "--fps")
    if unit in RATE_UNITS:
        rate = value * RATE_UNITS[unit]
    elif unit in TIME_UNITS:
        rate = 1.0 / (value * TIME_UNITS[unit]) if value > 0 else -1.0
    else:
        raise UserInputError(f"--fps {text!r}: unknown unit {unit!r}; use Hz, kHz, fps, kfps or a "
                             "frame interval in s, ms, us")
    if not np.isfinite(rate) or rate <= 0:
        raise UserInputError(f"--fps {text!r} must be a positive frame rate, e.g. --fps 100kHz")
    return rate


def parse_length(text: str | float, flag: str = "--pixel-size") -> float:
    """``"0.2mm"``, ``"200um"``, ``"2e-4 m"`` -> metres. A bare number is refused (which unit?)."""
    value, unit = _split(text, flag)
    if unit == "":
        raise UserInputError(f"{flag} {text!r} has no unit; write e.g. {flag} 0.2mm or {flag} 200um")
    if unit not in LENGTH_UNITS:
        raise UserInputError(f"{flag} {text!r}: unknown unit {unit!r}; use m, mm, um or nm")
    if value <= 0:
        raise UserInputError(f"{flag} {text!r} must be positive, e.g. {flag} 0.2mm")
    return value * LENGTH_UNITS[unit]


@dataclass(frozen=True)
class Calibration:
    """Time and length scales of a video.

    Attributes
    ----------
    times : ndarray
        Shape (n,), time of each selected frame (s), from the file's first frame.
    frame_interval : float
        Median spacing of ``times`` (s).
    pixel_size : float
        Object-plane size of one pixel (m).
    time_source, pixel_source : str
        Where each came from (``timestamps``, ``metadata``, ``user``).
    """

    times: np.ndarray
    frame_interval: float
    pixel_size: float
    time_source: str
    pixel_source: str


def _disagree(a: float, b: float) -> bool:
    return abs(a - b) > TOLERANCE * max(abs(a), abs(b))


def _times_from(meta: VideoMetadata, indices: np.ndarray, fps: float | None) -> tuple[np.ndarray, str]:
    name = repr(meta.path)
    if meta.frame_times is not None and meta.frame_times.size > 1:
        ts_rate = 1.0 / float(np.median(np.diff(meta.frame_times)))
        known = [ts_rate] + ([meta.frame_rate] if meta.frame_rate else [])
        if fps is not None and all(_disagree(fps, r) for r in known):
            raise UserInputError(
                f"--fps {fps:g} contradicts {name}: its timestamps give {ts_rate:.6g} frames/s"
                + (f" (recorded at {meta.frame_rate:g} frames/s)" if meta.frame_rate else "")
                + "; leave --fps out to use the file's own time axis")
        return meta.frame_times[indices], "timestamps"
    if meta.frame_rate:
        if fps is not None and _disagree(fps, meta.frame_rate):
            raise UserInputError(f"--fps {fps:g} contradicts {name}, recorded at {meta.frame_rate:g} "
                                 "frames/s; leave --fps out, or fix the file's metadata")
        return indices / meta.frame_rate, "metadata"
    if fps is None:
        hint = (f" (its {meta.playback_rate:g} frames/s is the playback rate, not the camera's)"
                if meta.playback_rate else "")
        raise UserInputError(f"the recording frame rate of {name} is unknown{hint}; give it with "
                             "--fps, e.g. --fps 100kHz")
    return indices / fps, "user"


def _pixel_from(meta: VideoMetadata, pixel_size: float | None) -> tuple[float, str]:
    if meta.pixel_size:
        if pixel_size is not None and _disagree(pixel_size, meta.pixel_size):
            raise UserInputError(f"--pixel-size {pixel_size:g} m contradicts {meta.path!r}, whose metadata "
                                 f"says {meta.pixel_size:g} m; leave --pixel-size out or fix the file")
        return meta.pixel_size, "metadata"
    if pixel_size is None:
        raise UserInputError(f"the pixel size of {meta.path!r} is unknown (the file does not record the "
                             "object-plane scale); give it with --pixel-size, e.g. --pixel-size 0.2mm")
    return pixel_size, "user"


def resolve_calibration(meta: VideoMetadata, indices: np.ndarray, fps: str | float | None = None,
                        pixel_size: str | float | None = None) -> Calibration:
    """Calibration for frames ``indices`` (shape (n,)) of a file, from its metadata and the user.

    ``fps`` and ``pixel_size`` are the user's values (strings with units, or numbers in frames/s
    and metres), or ``None``. Raises :class:`~detachwave.errors.UserInputError` when a value is
    missing or contradicts the file.
    """
    fps_value = None if fps is None else parse_frame_rate(fps)
    px_value = None if pixel_size is None else (float(pixel_size) if isinstance(pixel_size, (int, float))
                                                else parse_length(pixel_size))
    indices = np.asarray(indices, dtype=np.int64)
    times, t_source = _times_from(meta, indices, fps_value)
    px, p_source = _pixel_from(meta, px_value)
    interval = float(np.median(np.diff(times))) if times.size > 1 else (1.0 / (fps_value or meta.frame_rate or 1.0))
    if interval <= 0:
        raise UserInputError(f"the timestamps of {meta.path!r} do not increase: the file is damaged; "
                             "re-save it from the camera software")
    return Calibration(times=np.asarray(times, dtype=np.float64), frame_interval=interval,
                       pixel_size=px, time_source=t_source, pixel_source=p_source)

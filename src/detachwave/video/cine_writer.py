"""Write Phantom ``.cine`` files (monochrome; 8/16-bit, packed 12-bit, packed 10-bit) for tests and
for the synthetic-video generator. The layout is the one :mod:`detachwave.video.cine` reads (and the
Phantom software writes): header, bitmap header, a SETUP of :data:`~detachwave.video.cine.SETUP_LENGTH`
bytes, tagged blocks 1002 (TIME64 per image) and 1003 (exposure), the image offsets, the images.
"""
from __future__ import annotations

import struct
from pathlib import Path
from typing import Sequence

import numpy as np

from detachwave.video import packing
from detachwave.video.cine import (BI_PACKED_10, BI_PACKED_12, BITMAP, HEADER, SETUP_FIELDS,
                                   SETUP_LENGTH, TAG_EXPOSURE_ONLY, TAG_TIME_ONLY)

_BI_COMPRESSION = {"u8": 0, "u16": 0, "p12": BI_PACKED_12, "p10": BI_PACKED_10}
_BIT_COUNT = {"u8": 8, "u16": 16, "p12": 16, "p10": 16}
_MAX_COUNT = {"u8": 255, "u16": 65535, "p12": 4095, "p10": 4095}


def to_time64(epoch: int, seconds: np.ndarray) -> np.ndarray:
    """Whole seconds since 1970 ``epoch`` plus ``seconds`` (float64, small) -> TIME64 (uint64,
    seconds << 32 | fraction * 2^32); the split keeps the 2^-32 s resolution."""
    s = np.asarray(seconds, dtype=np.float64)
    whole = np.floor(s)
    frac = np.round((s - whole) * 2.0 ** 32)
    whole, frac = whole + (frac >= 2.0 ** 32), np.where(frac >= 2.0 ** 32, 0.0, frac)
    return ((int(epoch) + whole).astype(np.uint64) << np.uint64(32)) | frac.astype(np.uint64)


def _setup_block(frame_rate: float, real_bits: int, black: int, white: int, shape, description: str) -> bytes:
    raw = bytearray(SETUP_LENGTH)
    values = {"frame_rate_16": min(int(round(frame_rate)), 65535), "mark": b"ST", "length": SETUP_LENGTH,
              "im_width": shape[1], "im_height": shape[0], "frame_rate": int(round(frame_rate)),
              "software_version": 781, "cfa": 0, "real_bpp": real_bits, "decimation": 1,
              "shutter_ns": int(1e9 / frame_rate), "black_level": black, "white_level": white,
              "description": description.encode("latin-1")[:4095], "cine_name": b"detachwave"}
    for name, value in values.items():
        offset, code = SETUP_FIELDS[name]
        struct.pack_into("<" + code, raw, offset, value)
    return bytes(raw)


def _tagged_blocks(epoch: int, times: np.ndarray, exposure: float) -> bytes:
    stamps = to_time64(epoch, times).astype("<u8").tobytes()
    exp = np.full(times.size, int(exposure * 2.0 ** 32), dtype="<u4").tobytes()
    return (struct.pack("<IHH", 8 + len(stamps), TAG_TIME_ONLY, 0) + stamps
            + struct.pack("<IHH", 8 + len(exp), TAG_EXPOSURE_ONLY, 0) + exp)


def encode_frame(frame: np.ndarray, packing_name: str, codes: bool = False) -> bytes:
    """One frame (rows, cols) of counts -> the image bytes of a cine with this packing.

    8/16-bit frames are stored bottom-up; packed frames top-down. For ``p10`` the counts are linear
    12-bit values, companded to the nearest 10-bit code, unless ``codes=True`` (already codes).
    """
    frame = np.asarray(frame)
    if packing_name == "u8":
        return np.ascontiguousarray(frame[::-1], dtype=np.uint8).tobytes()
    if packing_name == "u16":
        return np.ascontiguousarray(frame[::-1], dtype="<u2").tobytes()
    if packing_name == "p12":
        return packing.pack_12bit(frame.reshape(-1)).tobytes()
    flat = frame.reshape(-1) if codes else packing.companding_10bit(frame.reshape(-1))
    return packing.pack_10bit(flat).tobytes()


def _check_frames(frames, packing_name: str, codes: bool) -> tuple[int, tuple[int, int]]:
    if packing_name not in _BI_COMPRESSION:
        raise ValueError(f"packing must be one of {sorted(_BI_COMPRESSION)}, not {packing_name!r}")
    n, shape = len(frames), tuple(np.shape(frames[0]))
    per = {"p12": 2, "p10": 4}.get(packing_name, 1)
    if len(shape) != 2 or (shape[0] * shape[1]) % per:
        raise ValueError(f"{packing_name} frames need rows*cols divisible by {per}; got shape {shape}")
    top = 1023 if codes else _MAX_COUNT[packing_name]
    if any(int(np.max(f)) > top or int(np.min(f)) < 0 for f in frames):
        raise ValueError(f"{packing_name} frames must hold counts in 0..{top}")
    return n, shape


def write_cine(path: str | Path, frames: Sequence[np.ndarray], *, packing: str = "u16",
               frame_rate: float = 100_000.0, frame_times: np.ndarray | None = None,
               real_bits: int | None = None, black_level: int | None = None,
               white_level: int | None = None, first_image_no: int = 0, start_time: int = 1_700_000_000,
               codes: bool = False, description: str = "") -> Path:
    """Write ``frames`` (a sequence of (rows, cols) count arrays, read one at a time) as a cine.

    Parameters
    ----------
    packing : {"u8", "u16", "p12", "p10"}
        Pixel storage. ``p10`` stores companded codes (see :func:`encode_frame`).
    frame_rate : float
        Recording rate written to the SETUP (frames/s).
    frame_times : ndarray, optional
        Shape (n,), seconds after ``start_time`` (whole seconds since 1970) of each frame
        (default ``arange(n) / frame_rate``).
    real_bits, black_level, white_level : int, optional
        Significant bits and levels for the SETUP (default: the packing's full range).
    """
    n, shape = _check_frames(frames, packing, codes)
    bits = real_bits or {"u8": 8, "u16": 16, "p12": 12, "p10": 12}[packing]
    black = 0 if black_level is None else black_level
    white = 2 ** bits - 1 if white_level is None else white_level
    times = np.arange(n) / frame_rate if frame_times is None else np.asarray(frame_times, float)
    setup = _setup_block(frame_rate, bits, black, white, shape, description)
    tags = _tagged_blocks(start_time, times, 1.0 / frame_rate)
    n_bytes = packing_module_size(shape, packing)
    off_setup = HEADER.size + BITMAP.size
    off_offsets = off_setup + len(setup) + len(tags)
    first_image = off_offsets + 8 * n
    offsets = first_image + np.arange(n, dtype=np.int64) * (8 + n_bytes)
    header = HEADER.pack(b"CI", HEADER.size, 0, 1, first_image_no, n, first_image_no, n,
                         HEADER.size, off_setup, off_offsets, int(to_time64(start_time, np.zeros(1))[0]))
    bitmap = BITMAP.pack(40, shape[1], shape[0], 1, _BIT_COUNT[packing], _BI_COMPRESSION[packing],
                         n_bytes, 0, 0, 0, 2 ** bits)
    path = Path(path)
    with open(path, "wb") as f:
        f.write(header + bitmap + setup + tags + offsets.astype("<i8").tobytes())
        for frame in frames:
            f.write(struct.pack("<II", 8, n_bytes))
            f.write(encode_frame(frame, packing, codes))
    return path


def packing_module_size(shape: tuple[int, int], packing_name: str) -> int:
    """Bytes of one image of ``shape`` (rows, cols) in ``packing_name``."""
    return packing.packed_size(shape[0] * shape[1], packing_name)

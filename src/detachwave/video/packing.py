"""Bit packing of Phantom Cine images: 10- and 12-bit pixels packed big-endian into bytes.

Layout (most significant bit first, pixels in row order)::

    12-bit:  3 bytes -> 2 pixels   b0 b1 b2        p0 = b0<<4 | b1>>4,      p1 = (b1&0xF)<<8 | b2
    10-bit:  5 bytes -> 4 pixels   b0 b1 b2 b3 b4  p0 = b0<<2 | b1>>6,      p1 = (b1&0x3F)<<4 | b2>>4,
                                                   p2 = (b2&0xF)<<6 | b3>>2, p3 = (b3&0x3)<<8 | b4

Packed-10-bit codes are companded: :data:`PHANTOM_LIN_LUT_10_TO_12` maps them to linear 12-bit
counts (:func:`linearise_10bit`); :func:`companding_10bit` is its nearest-code inverse (writer).
"""
from __future__ import annotations

import numpy as np

from detachwave.video._phantom_lut import PHANTOM_LIN_LUT_10_TO_12

#: bits per pixel of each packing name
PACKING_BITS = {"u8": 8, "u16": 16, "p12": 12, "p10": 10}


def packed_size(n_pixels: int, packing: str) -> int:
    """Bytes taken by ``n_pixels`` pixels in ``packing`` (``u8``, ``u16``, ``p12``, ``p10``)."""
    return (n_pixels * PACKING_BITS[packing] + 7) // 8


def unpack_12bit(data: np.ndarray) -> np.ndarray:
    """Big-endian 12-bit packed bytes, shape (3 n,) uint8 -> pixels, shape (2 n,) uint16."""
    b = np.asarray(data, dtype=np.uint8).reshape(-1, 3).astype(np.uint16)
    out = np.empty((b.shape[0], 2), dtype=np.uint16)
    out[:, 0] = (b[:, 0] << 4) | (b[:, 1] >> 4)
    out[:, 1] = ((b[:, 1] & 0x0F) << 8) | b[:, 2]
    return out.reshape(-1)


def pack_12bit(pixels: np.ndarray) -> np.ndarray:
    """Pixels 0..4095, shape (2 n,) -> big-endian 12-bit packed bytes, shape (3 n,) uint8."""
    p = np.asarray(pixels, dtype=np.uint16).reshape(-1, 2)
    out = np.empty((p.shape[0], 3), dtype=np.uint8)
    out[:, 0] = p[:, 0] >> 4
    out[:, 1] = ((p[:, 0] & 0x0F) << 4) | (p[:, 1] >> 8)
    out[:, 2] = p[:, 1] & 0xFF
    return out.reshape(-1)


def unpack_10bit(data: np.ndarray) -> np.ndarray:
    """Big-endian 10-bit packed bytes, shape (5 n,) uint8 -> codes, shape (4 n,) uint16."""
    b = np.asarray(data, dtype=np.uint8).reshape(-1, 5).astype(np.uint16)
    out = np.empty((b.shape[0], 4), dtype=np.uint16)
    out[:, 0] = (b[:, 0] << 2) | (b[:, 1] >> 6)
    out[:, 1] = ((b[:, 1] & 0x3F) << 4) | (b[:, 2] >> 4)
    out[:, 2] = ((b[:, 2] & 0x0F) << 6) | (b[:, 3] >> 2)
    out[:, 3] = ((b[:, 3] & 0x03) << 8) | b[:, 4]
    return out.reshape(-1)


def pack_10bit(codes: np.ndarray) -> np.ndarray:
    """Codes 0..1023, shape (4 n,) -> big-endian 10-bit packed bytes, shape (5 n,) uint8."""
    p = np.asarray(codes, dtype=np.uint16).reshape(-1, 4)
    out = np.empty((p.shape[0], 5), dtype=np.uint8)
    out[:, 0] = p[:, 0] >> 2
    out[:, 1] = ((p[:, 0] & 0x03) << 6) | (p[:, 1] >> 4)
    out[:, 2] = ((p[:, 1] & 0x0F) << 4) | (p[:, 2] >> 6)
    out[:, 3] = ((p[:, 2] & 0x3F) << 2) | (p[:, 3] >> 8)
    out[:, 4] = p[:, 3] & 0xFF
    return out.reshape(-1)


def linearise_10bit(codes: np.ndarray) -> np.ndarray:
    """Companded 10-bit codes -> linear 12-bit counts through the Phantom LinLUT (same shape)."""
    return PHANTOM_LIN_LUT_10_TO_12[np.asarray(codes, dtype=np.intp)]


def companding_10bit(counts: np.ndarray) -> np.ndarray:
    """Linear 12-bit counts -> the 10-bit code whose linearised value is nearest (same shape).

    Ties go to the lower code, so a count that is in the table maps back to the lowest code with
    that value and ``linearise_10bit(companding_10bit(c)) == c`` for every tabulated ``c``.
    """
    lut = PHANTOM_LIN_LUT_10_TO_12.astype(np.int64)
    c = np.clip(np.asarray(counts, dtype=np.int64), 0, 4095)
    hi = np.clip(np.searchsorted(lut, c, side="left"), 0, lut.size - 1)
    lo = np.clip(hi - 1, 0, lut.size - 1)
    lo = np.searchsorted(lut, lut[lo], side="left")          # first code of a repeated value
    take_lo = np.abs(c - lut[lo]) <= np.abs(lut[hi] - c)
    return np.where(take_lo, lo, hi).astype(np.uint16)

"""Bit packing and the Phantom 10-bit linearisation."""
import numpy as np

from detachwave.video import packing
from detachwave.video._phantom_lut import PHANTOM_LIN_LUT_10_TO_12 as LUT


def test_12bit_round_trip_is_bit_exact(rng):
    pixels = rng.integers(0, 4096, size=4 * 1001, dtype=np.uint16)
    data = packing.pack_12bit(pixels)
    assert data.size == pixels.size * 3 // 2
    np.testing.assert_array_equal(packing.unpack_12bit(data), pixels)


def test_12bit_layout_is_big_endian():
    # p0 = 0xABC, p1 = 0xDEF -> bytes AB CD EF
    np.testing.assert_array_equal(packing.pack_12bit(np.array([0xABC, 0xDEF])), [0xAB, 0xCD, 0xEF])


def test_10bit_round_trip_is_bit_exact(rng):
    codes = rng.integers(0, 1024, size=4 * 999, dtype=np.uint16)
    data = packing.pack_10bit(codes)
    assert data.size == codes.size * 5 // 4
    np.testing.assert_array_equal(packing.unpack_10bit(data), codes)


def test_10bit_layout_is_big_endian():
    # four codes 0x3FF, 0, 0x3FF, 0 -> 11111111 11000000 00001111 11111100 00000000
    np.testing.assert_array_equal(packing.pack_10bit(np.array([0x3FF, 0, 0x3FF, 0])),
                                  [0xFF, 0xC0, 0x0F, 0xFC, 0x00])


def test_lut_shape_and_levels():
    assert LUT.size == 1024 and LUT.dtype == np.uint16
    assert np.all(np.diff(LUT.astype(int)) >= 0)
    assert LUT[0] == 2 and LUT[1014] == 4064 and LUT[-1] == 4095


def test_companding_inverts_the_lut_on_its_values():
    values = np.unique(LUT)
    np.testing.assert_array_equal(packing.linearise_10bit(packing.companding_10bit(values)), values)


def test_companding_picks_the_nearest_code(rng):
    counts = rng.integers(0, 4096, size=5000)
    lin = packing.linearise_10bit(packing.companding_10bit(counts)).astype(int)
    best = np.min(np.abs(LUT.astype(int)[None, :] - counts[:, None]), axis=1)
    np.testing.assert_array_equal(np.abs(lin - counts), best)

"""Calibration from metadata or flags, with units; missing or contradictory values are user errors."""
import numpy as np
import pytest

from detachwave.errors import UserInputError
from detachwave.video.calibration import parse_frame_rate, parse_length, resolve_calibration
from detachwave.video.readers import VideoMetadata


def meta(**kw):
    base = dict(path="v", format="x", n_frames=10, frame_shape=(4, 4), dtype="uint16", real_bits=12,
                black_level=0, white_level=4095)
    return VideoMetadata(**(base | kw))


@pytest.mark.parametrize("text, hz", [("100000", 1e5), ("100kHz", 1e5), ("100 kfps", 1e5), ("1e5 fps", 1e5),
                                      ("10us", 1e5), (90000, 9e4), ("0.1 MHz", 1e5)])
def test_frame_rates(text, hz):
    assert parse_frame_rate(text) == pytest.approx(hz)


@pytest.mark.parametrize("text, m", [("0.2mm", 2e-4), ("200um", 2e-4), ("200 µm", 2e-4), ("2e-4 m", 2e-4)])
def test_lengths(text, m):
    assert parse_length(text) == pytest.approx(m)


@pytest.mark.parametrize("bad", ["0.2", "0.2 furlong", "fast", "-1mm"])
def test_bad_lengths(bad):
    with pytest.raises(UserInputError, match="--pixel-size"):
        parse_length(bad)


def test_missing_values_name_the_flag():
    with pytest.raises(UserInputError, match="--fps"):
        resolve_calibration(meta(playback_rate=25.0), np.arange(10), pixel_size="0.2mm")
    with pytest.raises(UserInputError, match="--pixel-size"):
        resolve_calibration(meta(frame_rate=1e5), np.arange(10))


def test_user_values_and_metadata():
    cal = resolve_calibration(meta(), np.arange(3, 6), fps="100kHz", pixel_size="0.2mm")
    np.testing.assert_allclose(cal.times, [3e-5, 4e-5, 5e-5])
    assert (cal.time_source, cal.pixel_source) == ("user", "user")
    cal = resolve_calibration(meta(frame_rate=1e5, pixel_size=2e-4), np.arange(10), fps=100_000)
    assert (cal.time_source, cal.pixel_source, cal.frame_interval) == ("metadata", "metadata", pytest.approx(1e-5))


def test_contradictions_are_errors():
    with pytest.raises(UserInputError, match="contradicts"):
        resolve_calibration(meta(frame_rate=1e5), np.arange(10), fps="50kHz", pixel_size="0.2mm")
    with pytest.raises(UserInputError, match="contradicts"):
        resolve_calibration(meta(frame_rate=1e5, pixel_size=2e-4), np.arange(10), pixel_size="0.3mm")


def test_timestamps_win_and_decimation_is_understood():
    stamps = np.arange(10) * 10 / 90_000                  # saved every 10th of 90 kfps
    m = meta(frame_rate=90_000.0, frame_times=stamps)
    for fps in (None, 90_000, 9_000):                     # either rate is consistent
        cal = resolve_calibration(m, np.arange(2, 8), fps=fps, pixel_size="0.2mm")
        assert cal.time_source == "timestamps"
        np.testing.assert_allclose(cal.times, stamps[2:8])
    with pytest.raises(UserInputError, match="timestamps"):
        resolve_calibration(m, np.arange(10), fps="100kHz", pixel_size="0.2mm")

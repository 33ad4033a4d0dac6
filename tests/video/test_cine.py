"""The Phantom cine reader and writer: every packing round-trips, the real files read, bad files fail."""
import warnings

import numpy as np
import pytest

from video_helpers import real_cine
from detachwave.errors import UserInputError
from detachwave.video._phantom_lut import PHANTOM_LIN_LUT_10_TO_12 as LUT
from detachwave.video.cine import CineReader
from detachwave.video.cine_writer import write_cine
from detachwave.video.readers import VideoFileError, open_video

SHAPE = (12, 20)


@pytest.mark.parametrize("packing, top", [("u8", 255), ("u16", 65535), ("p12", 4095)])
def test_write_read_round_trip_is_bit_exact(tmp_path, rng, packing, top):
    frames = rng.integers(0, top + 1, size=(5,) + SHAPE).astype(np.uint16)
    path = write_cine(tmp_path / f"{packing}.cine", frames, packing=packing, frame_rate=50_000)
    with open_video(path) as reader:
        assert isinstance(reader, CineReader) and reader.packing == packing
        assert reader.metadata.frame_shape == SHAPE and len(reader) == 5
        for i in range(5):
            np.testing.assert_array_equal(reader.read_frame(i), frames[i])


def test_packed_10bit_codes_read_back_linearised_exactly(tmp_path, rng):
    codes = rng.integers(0, 1024, size=(4,) + SHAPE)
    path = write_cine(tmp_path / "p10.cine", codes, packing="p10", codes=True)
    with open_video(path) as reader:
        meta = reader.metadata
        assert reader.packing == "p10" and meta.real_bits == 12
        assert (meta.black_level, meta.white_level) == (64, 4064)
        for i in range(4):
            np.testing.assert_array_equal(reader.read_frame(i), LUT[codes[i]])


def test_packed_10bit_linear_counts_round_trip_on_tabulated_values(tmp_path, rng):
    counts = rng.choice(np.unique(LUT), size=(3,) + SHAPE)
    with open_video(write_cine(tmp_path / "p10.cine", counts, packing="p10")) as reader:
        np.testing.assert_array_equal(np.stack([reader.read_frame(i) for i in range(3)]), counts)


def test_metadata_round_trip(tmp_path, rng):
    frames = rng.integers(0, 4096, size=(6,) + SHAPE)
    times = np.array([0, 1, 2, 4, 5, 6]) * 1e-5          # one dropped frame
    path = write_cine(tmp_path / "m.cine", frames, packing="u16", frame_rate=100_000, frame_times=times,
                      real_bits=12, black_level=64, white_level=4064, first_image_no=-3)
    meta = open_video(path).metadata
    assert meta.frame_rate == 100_000 and meta.real_bits == 12 and meta.first_image_number == -3
    assert (meta.black_level, meta.white_level) == (64, 4064)
    np.testing.assert_allclose(meta.frame_times, times, atol=1e-9)


def test_lazy_frame_range(tmp_path, rng):
    frames = rng.integers(0, 4096, size=(9,) + SHAPE)
    reader = open_video(write_cine(tmp_path / "r.cine", frames, packing="p12"))
    got = [(i, f) for i, f in reader.iter_frames(3, 6)]
    assert [i for i, _ in got] == [3, 4, 5]
    np.testing.assert_array_equal(got[1][1], frames[4])
    with pytest.raises(UserInputError, match="--frames"):
        list(reader.iter_frames(5, 20))


def test_real_cine_781_matches_pims():
    path = real_cine("cine_781.cine")
    with open_video(path) as reader:
        meta = reader.metadata
        assert (len(reader), meta.frame_shape, meta.dtype) == (15, (256, 256), "uint16")
        assert meta.frame_rate == 90_000 and meta.real_bits == 12
        assert (meta.black_level, meta.white_level) == (64, 4064)
        # saved with decimation 10: the timestamps are 10 recorded frames apart
        assert np.median(np.diff(meta.frame_times)) == pytest.approx(10 / 90_000, rel=2e-3)
        pims = pytest.importorskip("pims")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = pims.Cine(str(path))
            for i in (0, 7, 14):
                np.testing.assert_array_equal(reader.read_frame(i), np.asarray(ref.get_frame(i)))


def test_real_cine_legacy_matches_pims():
    path = real_cine("cine_legacy.cine")
    with open_video(path) as reader:
        meta = reader.metadata
        assert (len(reader), meta.frame_shape, meta.dtype) == (97, (128, 128), "uint16")
        assert meta.frame_rate == 35_087 and meta.real_bits == 14
        assert meta.extra["software_version"] == 649
        assert 1 / np.median(np.diff(meta.frame_times)) == pytest.approx(35_087, rel=0.05)
        pims = pytest.importorskip("pims")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = pims.Cine(str(path))
            for i in (0, 50, 96):
                np.testing.assert_array_equal(reader.read_frame(i), np.asarray(ref.get_frame(i)))


@pytest.fixture
def good_cine(tmp_path, rng):
    return write_cine(tmp_path / "good.cine", rng.integers(0, 4096, size=(4,) + SHAPE), packing="u16")


def test_truncated_cine_is_a_user_error(tmp_path, good_cine):
    data = good_cine.read_bytes()
    for keep in (len(data) - 10, 60, 20, 0):
        bad = tmp_path / f"cut{keep}.cine"
        bad.write_bytes(data[:keep])
        with pytest.raises(VideoFileError):
            open_video(bad)


def test_corrupt_cine_is_a_user_error(tmp_path, good_cine):
    data = bytearray(good_cine.read_bytes())
    data[44 + 16:44 + 20] = (1).to_bytes(4, "little")        # biCompression = 1 (unsupported)
    bad = tmp_path / "jpeg.cine"
    bad.write_bytes(bytes(data))
    with pytest.raises(VideoFileError, match="unsupported"):
        open_video(bad)
    noise = tmp_path / "noise.cine"
    noise.write_bytes(np.random.default_rng(0).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    with pytest.raises(VideoFileError):
        open_video(noise)


def test_unknown_file_kind_is_a_user_error(tmp_path):
    path = tmp_path / "notes.xyz"
    path.write_text("not a video")
    with pytest.raises(VideoFileError, match="supported"):
        open_video(path)
    with pytest.raises(UserInputError, match="does not exist"):
        open_video(tmp_path / "missing.cine")

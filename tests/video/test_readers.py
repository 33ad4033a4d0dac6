"""The reader registry, swept over every writer; metadata of each format."""
import numpy as np
import pytest

from detachwave.video.folder import natural_key
from detachwave.video.readers import READERS, open_video, reader_for
from detachwave.video.writers import WRITERS, write_video

LOSSLESS_16 = {"cine-u16", "cine-p12", "tiff-imagej", "tiff-ome", "png-folder", "tiff-folder"}
EXPECTED_READER = {"cine": "cine", "tiff": "tiff", "avi": "movie", "mp4": "movie", "png": "image_folder"}


@pytest.fixture
def frames(rng):
    return rng.integers(0, 4096, size=(7, 16, 24)).astype(np.uint16)


@pytest.mark.parametrize("kind", sorted(WRITERS))
def test_registry_reads_every_kind(tmp_path, frames, kind):
    path = write_video(tmp_path / (kind if "folder" in kind else f"v.{kind.split('-')[0]}"), frames, kind=kind,
                       frame_rate=100_000, pixel_size=2e-4)
    spec = reader_for(path)
    expected = "image_folder" if kind.endswith("folder") else EXPECTED_READER[kind.split("-")[0]]
    assert spec.name in READERS and spec.name == expected
    with open_video(path) as reader:
        assert len(reader) == 7 and reader.metadata.frame_shape == (16, 24)
        got = np.stack([f for _, f in reader.iter_frames()]).astype(float)
    if kind in LOSSLESS_16:
        np.testing.assert_array_equal(got, frames)
    elif kind == "cine-p10":                   # companded: within half a LUT step (<= 16 counts)
        assert np.max(np.abs(got - frames)) <= 16
    else:                                      # 8-bit: cine-u8, avi (lossless), mp4 (near lossless)
        scaled = np.round(frames.astype(float) * 255 / 4095)
        assert np.max(np.abs(got - scaled)) <= (0 if kind in ("cine-u8", "avi") else 12)


def test_tiff_metadata_gives_calibration(tmp_path, frames):
    for kind in ("tiff-imagej", "tiff-ome"):
        meta = open_video(write_video(tmp_path / f"{kind}.tif", frames, kind=kind, frame_rate=50_000,
                                      pixel_size=2e-4)).metadata
        assert meta.frame_rate == pytest.approx(50_000, rel=1e-6), kind
        assert meta.pixel_size == pytest.approx(2e-4, rel=1e-6), kind


def test_movie_rate_is_playback_only(tmp_path, frames):
    meta = open_video(write_video(tmp_path / "m.avi", frames, kind="avi")).metadata
    assert meta.frame_rate is None and meta.playback_rate == pytest.approx(25)
    assert meta.pixel_size is None


def test_folder_sorts_naturally(tmp_path, frames):
    path = write_video(tmp_path / "f", frames, kind="png-folder")
    reader = open_video(path)
    assert [f.name for f in reader.files][:3] == ["frame_0.png", "frame_1.png", "frame_2.png"]
    assert sorted(["a10.png", "a9.png", "a100.png"], key=lambda n: natural_key(type(path)(n))) == \
        ["a9.png", "a10.png", "a100.png"]
    np.testing.assert_array_equal(reader.read_frame(6), frames[6])

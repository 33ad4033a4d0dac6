"""TIFF stacks through tifffile, with the frame interval and pixel size of ImageJ or OME metadata.

ImageJ: ``finterval`` (s) and ``unit`` in the ImageJ description, XResolution (pixels per unit).
OME-XML: ``Pixels/@TimeIncrement`` (+ ``TimeIncrementUnit``, default s) and ``PhysicalSizeX``
(+ ``PhysicalSizeXUnit``, default um). Missing values are ``None``: the user then gives them.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from detachwave.video.calibration import LENGTH_UNITS, TIME_UNITS
from detachwave.video.readers import VideoFileError, VideoMetadata, VideoReader, register_reader

TIFF_MAGIC = (b"II*\0", b"MM\0*", b"II+\0", b"MM\0+")


def _unit_factor(unit: str | None, table: dict, default: float | None) -> float | None:
    if unit is None:
        return default
    key = str(unit).strip().replace("\\u00B5", "u").replace("µ", "u").replace("μ", "u").lower()
    return table.get(key)


def imagej_calibration(tif) -> tuple[float | None, float | None]:
    """(frame interval s, pixel size m) from ImageJ metadata, ``None`` where absent."""
    meta = tif.imagej_metadata or {}
    interval = meta.get("finterval")
    interval = float(interval) if interval else None
    factor = _unit_factor(meta.get("unit"), LENGTH_UNITS, None)
    tag = tif.pages[0].tags.get("XResolution")
    pixel = None
    if factor and tag is not None:
        num, den = tag.value
        pixel = factor * den / num if num else None
    return interval, pixel


def ome_calibration(tif) -> tuple[float | None, float | None]:
    """(frame interval s, pixel size m) from OME-XML, ``None`` where absent."""
    if not tif.ome_metadata:
        return None, None
    root = ET.fromstring(tif.ome_metadata)
    pixels = next((el for el in root.iter() if el.tag.endswith("Pixels")), None)
    if pixels is None:
        return None, None
    interval = pixel = None
    if pixels.get("TimeIncrement"):
        f = _unit_factor(pixels.get("TimeIncrementUnit"), TIME_UNITS, 1.0)
        interval = float(pixels.get("TimeIncrement")) * f if f else None
    if pixels.get("PhysicalSizeX"):
        f = _unit_factor(pixels.get("PhysicalSizeXUnit"), LENGTH_UNITS, 1e-6)
        pixel = float(pixels.get("PhysicalSizeX")) * f if f else None
    return interval, pixel


@register_reader("tiff", suffixes=(".tif", ".tiff"), sniff=lambda head: head[:4] in TIFF_MAGIC)
class TiffStackReader(VideoReader):
    """A multi-page TIFF (or ImageJ/OME hyperstack) read one frame at a time."""

    def __init__(self, path):
        super().__init__(path)
        import tifffile
        try:
            self._tif = tifffile.TiffFile(self.path)
            series = self._tif.series[0]
        except Exception as err:              # tifffile raises many kinds on damaged files
            raise VideoFileError(f"{str(self.path)!r} is not a readable TIFF ({err})") from None
        shape = series.shape
        if len(shape) == 2:
            shape = (1,) + tuple(shape)
        if len(shape) != 3 or series.dtype.kind not in "ui":
            raise VideoFileError(f"{str(self.path)!r} holds {series.axes} images of {series.dtype}; "
                                 "detachwave reads grey stacks (frames, rows, cols) of integers")
        self._series = series
        interval, pixel = ome_calibration(self._tif) if self._tif.is_ome else imagej_calibration(self._tif)
        bits = int(series.dtype.itemsize * 8)
        self._meta = VideoMetadata(
            path=str(self.path), format="tiff", n_frames=int(shape[0]), frame_shape=tuple(shape[1:]),
            dtype=str(series.dtype), real_bits=bits, black_level=0.0, white_level=float(2 ** bits - 1),
            frame_rate=1.0 / interval if interval else None, pixel_size=pixel,
            extra={"axes": series.axes, "imagej": bool(self._tif.is_imagej), "ome": bool(self._tif.is_ome)})

    @property
    def metadata(self) -> VideoMetadata:
        return self._meta

    def read_frame(self, index: int) -> np.ndarray:
        if not 0 <= index < self._meta.n_frames:
            raise IndexError(f"frame {index} is outside 0..{self._meta.n_frames - 1}")
        try:
            frame = self._series.asarray(key=index) if self._meta.n_frames > 1 else self._series.asarray()
        except Exception as err:
            raise VideoFileError(f"{str(self.path)!r}: frame {index} cannot be read ({err}); "
                                 "the file is truncated or damaged") from None
        return np.asarray(frame).reshape(self._meta.frame_shape)

    def close(self) -> None:
        self._tif.close()

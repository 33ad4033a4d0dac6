"""TIFF stacks through tifffile, with the frame interval and pixel size of ImageJ or OME metadata.

ImageJ: ``finterval`` (s) and ``unit`` in the ImageJ description, XResolution (pixels per unit).
OME-XML: ``Pixels/@TimeIncrement`` (+ ``TimeIncrementUnit``, default s) and ``PhysicalSizeX``
(+ ``PhysicalSizeXUnit``, default um). Missing values are ``None``: the user then gives them.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from detachwave.video.calibration import LENGTH_UNITS, TIME_UNITS
from detachwave.video.optional import import_optional
from detachwave.video.reader_base import (VideoFileError, VideoMetadata, VideoReader, check_frame_geometry,
                                          quiet, register_reader)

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
        tifffile = import_optional("tifffile")
        try:
            with quiet():
                self._tif = tifffile.TiffFile(self.path)
        except Exception as err:              # tifffile raises many kinds on damaged files
            raise VideoFileError(f"{str(self.path)!r} is not a readable TIFF ({err})") from None
        try:
            with quiet():
                self._open_series()
        except BaseException:
            self._tif.close()
            raise

    def _open_series(self) -> None:
        try:
            series = self._tif.series[0]
            shape, dtype, axes = tuple(series.shape), series.dtype, series.axes
            page = series.pages[0] if len(series.pages) else self._tif.pages[0]
            compressed = int(getattr(page, "compression", 1)) != 1
            size = self._tif.filehandle.size
        except Exception as err:
            raise VideoFileError(f"{str(self.path)!r} is not a readable TIFF ({type(err).__name__}: {err})") from None
        if len(shape) == 2:
            shape = (1,) + tuple(shape)
        if len(shape) != 3 or dtype is None or dtype.kind not in "ui":
            raise VideoFileError(f"{str(self.path)!r} holds {axes} images of {dtype}; "
                                 "detachwave reads grey stacks (frames, rows, cols) of integers")
        check_frame_geometry(self.path, shape[1:], dtype.itemsize, shape[0], size, compressed, "TIFF page")
        self._series = series
        try:
            interval, pixel = ome_calibration(self._tif) if self._tif.is_ome else imagej_calibration(self._tif)
            flags = {"axes": series.axes, "imagej": bool(self._tif.is_imagej), "ome": bool(self._tif.is_ome)}
        except Exception as err:
            raise VideoFileError(f"{str(self.path)!r}: its ImageJ/OME calibration metadata cannot be read "
                                 f"({type(err).__name__}: {err}); the file is damaged") from None
        finite = lambda v: v if v is not None and np.isfinite(v) and v > 0 else None  # noqa: E731
        interval, pixel = finite(interval), finite(pixel)
        bits = int(series.dtype.itemsize * 8)
        self._meta = VideoMetadata(
            path=str(self.path), format="tiff", n_frames=int(shape[0]), frame_shape=tuple(shape[1:]),
            dtype=str(series.dtype), real_bits=bits, black_level=0.0, white_level=float(2 ** bits - 1),
            frame_rate=1.0 / interval if interval else None, pixel_size=pixel,
            extra=flags)

    @property
    def metadata(self) -> VideoMetadata:
        return self._meta

    def read_frame(self, index: int) -> np.ndarray:
        if not 0 <= index < self._meta.n_frames:
            raise IndexError(f"frame {index} is outside 0..{self._meta.n_frames - 1}")
        with quiet():
            self._check_page(index)
        try:
            with quiet():
                frame = self._series.asarray(key=index) if self._meta.n_frames > 1 else self._series.asarray()
            return np.asarray(frame).reshape(self._meta.frame_shape)
        except Exception as err:
            raise VideoFileError(f"{str(self.path)!r}: frame {index} cannot be read ({type(err).__name__}: "
                                 f"{err}); the file is truncated or damaged") from None

    def _check_page(self, index: int) -> None:
        """Refuse a page whose own header announces another size than the stack's (a damaged page
        could otherwise make tifffile allocate whatever its width x length says)."""
        try:
            pages = self._series.pages
            page = pages[index] if len(pages) > index else None
            # int() of each side: a damaged header can hold nested or non-integer values
            shape = tuple(int(n) for n in page.shape) if page is not None else None
            itemsize = page.dtype.itemsize if page is not None and page.dtype is not None else None
        except Exception as err:
            raise VideoFileError(f"{str(self.path)!r}: the header of frame {index} cannot be read "
                                 f"({type(err).__name__}: {err}); the file is truncated or damaged") from None
        rows, cols = self._meta.frame_shape
        if shape is not None and (int(np.prod(shape, dtype=np.int64)) != rows * cols or
                                  itemsize != np.dtype(self._meta.dtype).itemsize):
            raise VideoFileError(f"{str(self.path)!r} is damaged: page {index} announces images of shape {shape} "
                                 f"({itemsize}-byte pixels), the stack {rows} x {cols} of {self._meta.dtype}")

    def close(self) -> None:
        self._tif.close()

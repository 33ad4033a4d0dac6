"""Folders of PNG or TIFF images, one frame per file, in natural order (``f2`` before ``f10``).

Image files carry no frame rate, so the user gives ``--fps`` (and ``--pixel-size``).
"""
from __future__ import annotations

import re
import struct
from pathlib import Path

import numpy as np

from detachwave.errors import UserInputError
from detachwave.video.optional import import_optional
from detachwave.video.reader_base import (MAX_FRAMES, VideoFileError, VideoMetadata, VideoReader,
                                          check_frame_geometry, quiet, register_reader)

IMAGE_SUFFIXES = (".png", ".tif", ".tiff")


def natural_key(path: Path) -> list:
    """Sort key that orders embedded numbers by value: ``frame_2.png`` < ``frame_10.png``."""
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", path.name)]


PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def check_png_chunks(path: Path) -> None:
    """Walk the chunk headers of a PNG (length, type) and refuse one whose length runs past the end
    of the file: PIL would allocate a buffer of that length (up to 2 GiB) before it finds out."""
    size = path.stat().st_size
    with open(path, "rb") as f:
        if f.read(8) != PNG_SIGNATURE:
            return                                    # not a PNG: PIL says what it is
        pos = 8
        while pos + 8 <= size:
            f.seek(pos)
            length, kind = struct.unpack(">I4s", f.read(8))
            if pos + 12 + length > size:
                raise VideoFileError(f"image {str(path)!r} is damaged: its PNG chunk {kind!r} at byte {pos} "
                                     f"announces {length} bytes, past the end of the {size}-byte file")
            if kind == b"IEND":
                return
            pos += 12 + length


def read_image(path: Path) -> np.ndarray:
    """One grey image file as an integer array (rows, cols). Its size, read from the file's header,
    is checked (:func:`~detachwave.video.readers.check_frame_geometry`) before it is decoded."""
    try:
        if path.suffix.lower() in (".tif", ".tiff"):
            tifffile = import_optional("tifffile")
            with quiet(), tifffile.TiffFile(path) as tif:
                page = tif.pages[0]
                check_frame_geometry(path, page.shape[:2], page.dtype.itemsize * int(np.prod(page.shape[2:])),
                                     1, tif.filehandle.size, int(page.compression) != 1)
                image = page.asarray()
        else:
            Image = import_optional("PIL.Image")
            check_png_chunks(path)
            with Image.open(path, formats=["PNG"]) as im:     # never another decoder (EPS runs Ghostscript)
                # 4 bytes per pixel: the widest mode a grey or RGBA PNG decodes to
                check_frame_geometry(path, (im.size[1], im.size[0]), 4, compressed=True)
                image = np.asarray(im.convert("I;16") if im.mode in ("I", "I;16B") else im)
    except VideoFileError:
        raise
    except Exception as err:
        raise VideoFileError(f"image {str(path)!r} cannot be read ({type(err).__name__}: {err}); "
                             "it is damaged or not an image") from None
    if image.ndim not in (2, 3) or image.dtype.kind not in "uib" or image.size == 0:
        raise VideoFileError(f"image {str(path)!r} holds {image.shape} values of {image.dtype}; "
                             "detachwave reads grey (or colour) images of integers")
    if image.ndim == 3:                       # colour: average the channels (TIR videos are grey)
        image = image[..., :3].mean(axis=-1).astype(image.dtype)
    return image


@register_reader("image_folder", suffixes=(), is_folder=True)
class ImageFolderReader(VideoReader):
    """All PNG/TIFF files of a folder, naturally sorted, as frames."""

    def __init__(self, path):
        super().__init__(path)
        files = sorted((p for p in self.path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES), key=natural_key)
        if not files:
            raise UserInputError(f"folder {str(self.path)!r} holds no PNG or TIFF images")
        if len(files) > MAX_FRAMES:
            raise UserInputError(f"folder {str(self.path)!r} holds {len(files)} images, more than "
                                 f"the {MAX_FRAMES} frames detachwave reads")
        self.files = files
        first = read_image(files[0])
        bits = int(first.dtype.itemsize * 8)
        self._meta = VideoMetadata(
            path=str(self.path), format="image_folder", n_frames=len(files), frame_shape=first.shape,
            dtype=str(first.dtype), real_bits=bits, black_level=0.0, white_level=float(2 ** bits - 1),
            extra={"first_file": files[0].name})

    @property
    def metadata(self) -> VideoMetadata:
        return self._meta

    def read_frame(self, index: int) -> np.ndarray:
        if not 0 <= index < len(self.files):
            raise IndexError(f"frame {index} is outside 0..{len(self.files) - 1}")
        image = read_image(self.files[index])
        if image.shape != self._meta.frame_shape:
            raise VideoFileError(f"image {self.files[index].name!r} is {image.shape}, the first one "
                                 f"{self._meta.frame_shape}; all frames of a folder must have one size")
        return image.astype(self._meta.dtype, copy=False)

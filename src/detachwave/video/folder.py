"""Folders of PNG or TIFF images, one frame per file, in natural order (``f2`` before ``f10``).

Image files carry no frame rate, so the user gives ``--fps`` (and ``--pixel-size``).
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from detachwave.errors import UserInputError
from detachwave.video.readers import VideoFileError, VideoMetadata, VideoReader, register_reader

IMAGE_SUFFIXES = (".png", ".tif", ".tiff")


def natural_key(path: Path) -> list:
    """Sort key that orders embedded numbers by value: ``frame_2.png`` < ``frame_10.png``."""
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", path.name)]


def read_image(path: Path) -> np.ndarray:
    """One grey image file as an integer array (rows, cols)."""
    try:
        if path.suffix.lower() in (".tif", ".tiff"):
            import tifffile
            image = tifffile.imread(path)
        else:
            from PIL import Image
            with Image.open(path) as im:
                image = np.asarray(im.convert("I;16") if im.mode in ("I", "I;16B") else im)
    except Exception as err:
        raise VideoFileError(f"image {str(path)!r} cannot be read ({err}); it is damaged or not an image") from None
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
        image = read_image(self.files[index])
        if image.shape != self._meta.frame_shape:
            raise VideoFileError(f"image {self.files[index].name!r} is {image.shape}, the first one "
                                 f"{self._meta.frame_shape}; all frames of a folder must have one size")
        return image.astype(self._meta.dtype, copy=False)

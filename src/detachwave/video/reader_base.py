"""The base of the video readers: the reader interface, the metadata record, the limits every
reader checks, and the registry the format modules add themselves to.

Every reader gives frames as 2D integer arrays of shape (rows, cols) (``uint8`` or ``uint16``, the
camera's counts after unpacking and linearisation), lazily, one frame at a time, so memory stays
bounded for long files. Its :class:`VideoMetadata` says what the file knows about itself: the
recording frame rate, per-frame timestamps, pixel size, bit depth and black/white levels. What the
file does not know is ``None``; :mod:`detachwave.video.calibration` then asks the user.

The arrows point one way: this module imports no format module; the format modules
(:mod:`~detachwave.video.cine`, :mod:`~detachwave.video.folder`, :mod:`~detachwave.video.movie`,
:mod:`~detachwave.video.tiff`) import it and register their reader with::

    @register_reader("name", suffixes=(".ext",), sniff=lambda head: head.startswith(b"MAGIC"))
    class MyReader(VideoReader): ...

and :mod:`detachwave.video.readers` imports both and picks the reader of a file.
"""
from __future__ import annotations

import logging
from abc import ABC, abstractmethod
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from detachwave.errors import UserInputError


class VideoFileError(UserInputError):
    """A video file that is corrupt, truncated or of an unsupported kind (exit code 2 in the CLI)."""


@dataclass(frozen=True)
class VideoMetadata:
    """What a video file says about itself.

    Attributes
    ----------
    path, format : str
        The file (or folder) and the registry name of its reader.
    n_frames : int
        Frames in the file.
    frame_shape : tuple of int
        (rows, cols) of one frame in pixels.
    dtype : str
        NumPy dtype of the frames (``uint8`` or ``uint16``).
    real_bits : int
        Significant bits per pixel (e.g. 12 in a 16-bit container).
    black_level, white_level : float
        Counts of black and of saturation; :meth:`VideoReader.normalised` maps them to 0 and 1.
    frame_rate : float or None
        Recording rate (frames/s) from the metadata; ``None`` when unknown. A movie container's
        playback rate is *not* this (see ``playback_rate``).
    frame_times : ndarray or None
        Shape (n_frames,), seconds since the first frame of the file, from per-frame timestamps.
    pixel_size : float or None
        Size of one pixel in the object plane (m), when the file records it.
    playback_rate : float or None
        Frame rate a movie container plays at (frames/s); informative only.
    first_image_number : int
        Camera number of the first frame (Phantom counts from the trigger; 0 elsewhere).
    extra : dict
        Format-specific fields (for the summary).
    """

    path: str
    format: str
    n_frames: int
    frame_shape: tuple[int, int]
    dtype: str
    real_bits: int
    black_level: float
    white_level: float
    frame_rate: float | None = None
    frame_times: np.ndarray | None = None
    pixel_size: float | None = None
    playback_rate: float | None = None
    first_image_number: int = 0
    extra: dict = field(default_factory=dict)


class VideoReader(ABC):
    """A lazily read video: ``len(reader)`` frames of shape ``metadata.frame_shape``."""

    def __init__(self, path: str | Path):
        self.path = Path(path)

    @property
    @abstractmethod
    def metadata(self) -> VideoMetadata:
        """The file's :class:`VideoMetadata`."""

    @abstractmethod
    def read_frame(self, index: int) -> np.ndarray:
        """Frame ``index`` (0-based) as counts, shape (rows, cols)."""

    def iter_frames(self, start: int = 0, stop: int | None = None) -> Iterator[tuple[int, np.ndarray]]:
        """Yield ``(index, frame)`` for ``start <= index < stop``, one frame in memory at a time."""
        start, stop = check_range(start, stop, len(self))
        for index in range(start, stop):
            yield index, self.read_frame(index)

    def normalised(self, frame: np.ndarray) -> np.ndarray:
        """Counts -> float32 brightness, black level 0 and white level 1 (not clipped)."""
        meta = self.metadata
        span = float(meta.white_level - meta.black_level) or 1.0
        return (np.asarray(frame, dtype=np.float32) - np.float32(meta.black_level)) / np.float32(span)

    def __len__(self) -> int:
        return self.metadata.n_frames

    def close(self) -> None:
        """Release the file."""

    def __enter__(self) -> "VideoReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


#: sane limits of what a reader accepts from a file before it allocates anything
MAX_SIDE = 2 ** 15                    # pixels per image side
MAX_FRAME_BYTES = 1 << 28             # bytes of one decoded frame (256 MiB: 8192 x 8192 x 16 bits x 2)
MAX_FRAMES = 2 ** 31 - 1


@contextmanager
def quiet(logger: str = "tifffile"):
    """Silence a library's logger while it parses a file: its complaints about a damaged file
    would print before (and besides) the one-paragraph VideoFileError the reader raises."""
    log = logging.getLogger(logger)
    level = log.level
    log.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        log.setLevel(level)


def check_frame_geometry(path, shape, itemsize: int, n_frames: int = 1, file_size: int | None = None,
                         compressed: bool = False, what: str = "image") -> None:
    """Refuse (VideoFileError naming the field, its value and why) frame sizes and counts read from
    a file that cannot be right: sides outside 1..MAX_SIDE, a frame above MAX_FRAME_BYTES, a count
    outside 1..MAX_FRAMES, or, for uncompressed data, more pixel bytes than the file holds. Call it
    before anything of that size is allocated."""
    name = str(path)
    shape = tuple(int(v) for v in shape)
    for axis, value in zip(("height (rows)", "width (columns)"), shape[-2:]):
        if not 1 <= value <= MAX_SIDE:
            raise VideoFileError(f"{name!r} is damaged or not a video: its {what} {axis} = {value} pixels "
                                 f"cannot be right (allowed 1..{MAX_SIDE})")
    frame_bytes = int(np.prod(shape, dtype=np.int64)) * int(itemsize)
    if frame_bytes > MAX_FRAME_BYTES:
        raise VideoFileError(f"{name!r}: one {what} of shape {shape} x {itemsize} bytes would take {frame_bytes} "
                             f"bytes, more than the {MAX_FRAME_BYTES} detachwave accepts; the file is damaged "
                             "or not a grey video")
    if not 1 <= int(n_frames) <= MAX_FRAMES:
        raise VideoFileError(f"{name!r} is damaged or not a video: its frame count {n_frames} cannot be right "
                             f"(allowed 1..{MAX_FRAMES})")
    if file_size is not None and int(n_frames) > file_size:
        raise VideoFileError(f"{name!r} is damaged: it announces {n_frames} {what}s in a file of {file_size} "
                             "bytes (not even a byte each)")
    if file_size is not None and not compressed and frame_bytes * int(n_frames) > file_size:
        raise VideoFileError(f"{name!r} is truncated or damaged: it announces {n_frames} uncompressed "
                             f"{what}s of shape {shape} ({frame_bytes} bytes each) but the file has only "
                             f"{file_size} bytes")


def check_range(start: int, stop: int | None, n_frames: int) -> tuple[int, int]:
    """Validate a frame range ``start:stop`` of a file with ``n_frames`` frames."""
    stop = n_frames if stop is None else stop
    if not (0 <= start < stop <= n_frames):
        raise UserInputError(f"frame range {start}:{stop} is outside the file's 0:{n_frames}; "
                             f"give --frames START:STOP with 0 <= START < STOP <= {n_frames}")
    return int(start), int(stop)


@dataclass(frozen=True)
class ReaderSpec:
    """One registry entry: the reader class, the suffixes it owns, and a magic-bytes test."""

    name: str
    cls: type
    suffixes: tuple[str, ...]
    sniff: Callable[[bytes], bool] | None
    is_folder: bool = False


READERS: dict[str, ReaderSpec] = {}


def register_reader(name: str, suffixes: tuple[str, ...] = (), sniff: Callable[[bytes], bool] | None = None,
                    is_folder: bool = False):
    """Class decorator that adds a reader to :data:`READERS`."""
    def decorate(cls):
        READERS[name] = ReaderSpec(name, cls, tuple(s.lower() for s in suffixes), sniff, is_folder)
        return cls
    return decorate



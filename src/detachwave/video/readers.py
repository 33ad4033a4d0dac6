"""Open a video with the reader its content calls for (the public entry of the video readers).

The reader interface, :class:`VideoMetadata`, the limits and the registry live in
:mod:`detachwave.video.reader_base`; the format modules register their reader there, and this
module imports them all (so that :data:`READERS` is complete) and picks one per file. Arrows point
one way: reader_base <- format modules <- readers. Every name of reader_base is re-exported here,
so ``from detachwave.video.readers import open_video, VideoReader, VideoFileError, READERS`` keeps
working. To add a format, see :mod:`detachwave.video.reader_base` and import the new module below.
"""
from __future__ import annotations

from pathlib import Path

from detachwave.errors import UserInputError
# the format modules, imported for the readers they register (this fixes the sniffing order)
from detachwave.video import cine, folder, movie, tiff  # noqa: F401
from detachwave.video.reader_base import (MAX_FRAME_BYTES, MAX_FRAMES, MAX_SIDE, READERS,  # noqa: F401
                                          ReaderSpec, VideoFileError, VideoMetadata, VideoReader,
                                          check_frame_geometry, check_range, quiet, register_reader)

__all__ = ["MAX_FRAME_BYTES", "MAX_FRAMES", "MAX_SIDE", "READERS", "ReaderSpec", "VideoFileError",
           "VideoMetadata", "VideoReader", "check_frame_geometry", "check_range", "open_video", "quiet",
           "reader_for", "register_reader"]


def reader_for(path: str | Path) -> ReaderSpec:
    """The registry entry that reads ``path``: folders by kind, files by magic bytes, then suffix."""
    path = Path(path)
    if not path.exists():
        raise UserInputError(f"video file {str(path)!r} does not exist; check the path")
    if path.is_dir():
        return next(spec for spec in READERS.values() if spec.is_folder)
    with open(path, "rb") as f:
        head = f.read(64)
    for spec in READERS.values():
        if spec.sniff is not None and spec.sniff(head):
            return spec
    for spec in READERS.values():
        if path.suffix.lower() in spec.suffixes:
            return spec
    known = sorted({s for spec in READERS.values() for s in spec.suffixes})
    raise VideoFileError(f"{str(path)!r} is not a video detachwave can read (its first bytes match no "
                         f"known format); supported: {', '.join(known)} and folders of PNG/TIFF images")


def open_video(path: str | Path, **options) -> VideoReader:
    """Open ``path`` with the reader the registry picks (see :func:`reader_for`)."""
    return reader_for(path).cls(path, **options)

"""AVI/MP4 (and other containers FFmpeg reads) through PyAV, decoded to grey.

A container's frame rate is the *playback* rate chosen when the movie was encoded, not the camera's
recording rate, so ``metadata.frame_rate`` is ``None`` and the user gives ``--fps``; the playback
rate is kept as ``playback_rate`` for information. Frames are decoded in order; random access
re-opens and decodes forward, so pipelines should use :meth:`iter_frames`.
"""
from __future__ import annotations

from typing import Iterator

import numpy as np

from detachwave.video.optional import import_optional
from detachwave.video.reader_base import (VideoFileError, VideoMetadata, VideoReader, check_frame_geometry,
                                          check_range, register_reader)


def _is_movie(head: bytes) -> bool:
    return (head[:4] == b"RIFF" and head[8:12] == b"AVI ") or head[4:8] == b"ftyp" or head[:4] == b"\x1aE\xdf\xa3"


@register_reader("movie", suffixes=(".avi", ".mp4", ".mov", ".mkv"), sniff=_is_movie)
class MovieReader(VideoReader):
    """Grey frames of the first video stream of a movie file."""

    def __init__(self, path):
        super().__init__(path)
        av = import_optional("av")
        try:
            with av.open(str(self.path)) as container:
                stream = container.streams.video[0]
                n = sum(1 for p in container.demux(stream) if p.size)
                rate = float(stream.average_rate) if stream.average_rate else None
                width, height, fmt = stream.codec_context.width, stream.codec_context.height, \
                    stream.codec_context.pix_fmt or ""
        except Exception as err:     # PyAV raises FFmpegError, but also ValueError & co. on damaged files
            raise VideoFileError(f"{str(self.path)!r} is not a readable movie ({type(err).__name__}: {err})") from None
        if n == 0:
            raise VideoFileError(f"{str(self.path)!r} has no video frames (empty or truncated)")
        deep = "16" in fmt or "10" in fmt or "12" in fmt
        check_frame_geometry(self.path, (height, width), 2 if deep else 1, n, compressed=True, what="frame")
        self._gray = "gray16le" if deep else "gray"
        bits = 16 if deep else 8
        self._meta = VideoMetadata(
            path=str(self.path), format="movie", n_frames=n, frame_shape=(height, width),
            dtype="uint16" if deep else "uint8", real_bits=bits, black_level=0.0,
            white_level=float(2 ** bits - 1), frame_rate=None, playback_rate=rate,
            extra={"pixel_format": fmt})

    @property
    def metadata(self) -> VideoMetadata:
        return self._meta

    def iter_frames(self, start: int = 0, stop: int | None = None) -> Iterator[tuple[int, np.ndarray]]:
        av = import_optional("av")
        start, stop = check_range(start, stop, len(self))
        index = 0
        try:
            with av.open(str(self.path)) as container:
                for frame in container.decode(video=0):
                    if index >= stop:
                        break
                    if index >= start:
                        image = frame.to_ndarray(format=self._gray)
                        if image.shape != self._meta.frame_shape:
                            raise VideoFileError(f"{str(self.path)!r}: frame {index} is {image.shape}, the "
                                                 f"stream says {self._meta.frame_shape}; the file is damaged")
                        yield index, image
                    index += 1
        except VideoFileError:
            raise
        except Exception as err:     # noqa: BLE001  (FFmpegError and PyAV's other errors on damaged data)
            raise VideoFileError(f"{str(self.path)!r}: decoding failed at frame {index} ({err})") from None
        if index < stop:
            raise VideoFileError(f"{str(self.path)!r} is truncated: {index} of {stop} frames decoded")

    def read_frame(self, index: int) -> np.ndarray:
        if not 0 <= index < len(self):
            raise IndexError(f"frame {index} is outside 0..{len(self) - 1}")
        return next(self.iter_frames(index, index + 1))[1]

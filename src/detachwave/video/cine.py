"""Phantom ``.cine`` reader (Vision Research high-speed cameras), monochrome images.

File layout (little-endian; offsets from the Cine file format specification)::

    CINEFILEHEADER   44 bytes at 0: "CI", header size, compression, version, FirstMovieImage,
                     TotalImageCount, FirstImageNo, ImageCount, OffImageHeader, OffSetup,
                     OffImageOffsets, TriggerTime (TIME64)
    BITMAPINFOHEADER 40 bytes at OffImageHeader: width, height, biBitCount, biCompression, size
    SETUP            at OffSetup; its own ``Length`` says which fields the saving software wrote
    tagged blocks    from OffSetup + Length to OffImageOffsets: [uint32 size, uint16 type, uint16 -]
                     1002 = TIME64 per saved image, 1003 = exposure per image
    image offsets    ImageCount int64 at OffImageOffsets
    each image       uint32 AnnotationSize, annotation, uint32 ImageSize (the last 4 bytes of the
                     annotation block), then ImageSize bytes of pixels

Pixels: 8 or 16 bits per pixel stored bottom-up (rows flipped, as in a BMP); packed 12-bit
(``biCompression = 1024``, or ``biBitCount = 12``) and packed 10-bit (``biCompression = 256``,
linearised to 12 bits with the Phantom LinLUT) stored top-down. ``TIME64`` is 32.32 fixed point:
seconds in the high dword, fractions of 2^-32 s in the low one.

Defects of pims' reader this one avoids: it skips the 10-bit linearisation, stops reading tagged
blocks at the first zero "reserved" word, loses sub-microsecond time in float datetimes, and ignores
the black/white levels and the setup's length (fields a version did not write read as garbage).
"""
from __future__ import annotations

import os
import struct

import numpy as np

from detachwave.video import packing
from detachwave.video._phantom_lut import P10_BLACK_LEVEL, P10_WHITE_LEVEL
from detachwave.video.reader_base import VideoFileError, VideoMetadata, VideoReader, register_reader

HEADER = struct.Struct("<2sHHHiIiIIIIQ")           # 44 bytes
BITMAP = struct.Struct("<IiiHHIIiiII")             # 40 bytes
HEADER_KEYS = ("type", "header_size", "compression", "version", "first_movie_image",
               "total_image_count", "first_image_no", "image_count", "off_image_header",
               "off_setup", "off_image_offsets", "trigger_time")
BITMAP_KEYS = ("bi_size", "width", "height", "planes", "bit_count", "bi_compression", "image_size",
               "x_pels_per_meter", "y_pels_per_meter", "clr_used", "clr_important")
#: SETUP fields used here: name -> (byte offset in SETUP, struct code)
SETUP_FIELDS = {
    "frame_rate_16": (0, "H"), "mark": (140, "2s"), "length": (142, "H"),
    "im_width": (737, "H"), "im_height": (739, "H"), "serial": (743, "I"),
    "flip_h": (756, "i"), "flip_v": (760, "i"), "frame_rate": (768, "I"),
    "camera_version": (792, "I"), "firmware_version": (796, "I"), "software_version": (800, "I"),
    "cfa": (808, "I"), "real_bpp": (896, "I"), "decimation": (1556, "I"), "shutter_ns": (1568, "I"),
    "description": (1596, "4096s"), "black_level": (5732, "i"), "white_level": (5736, "i"),
    "cine_name": (6984, "256s"),
}
SETUP_LENGTH = 7240                      # bytes of SETUP up to and including cine_name
TAG_TIME_ONLY, TAG_EXPOSURE_ONLY = 1002, 1003
BI_PACKED_10, BI_PACKED_12 = 256, 1024
#: sane limits for fields read from a file (checked before anything is allocated)
MAX_SIDE = 2 ** 15                        # pixels per image side (Phantom sensors: <= 4096)
MAX_IMAGES = 2 ** 31 - 1                  # images in one cine (the format's int32 counts)
MAX_SETUP_BYTES = 1 << 28                 # SETUP plus tagged blocks (256 MiB; a 1 M-frame file has ~12 MB)
FRACTION = float(2 ** 32)


def time64_seconds(values: np.ndarray) -> np.ndarray:
    """TIME64 values (uint64, 32.32 fixed point) -> seconds since the first one, float64."""
    v = np.asarray(values, dtype=np.uint64)
    seconds = (v >> np.uint64(32)).astype(np.int64)
    fractions = (v & np.uint64(0xFFFFFFFF)).astype(np.int64)
    return (seconds - seconds[0]) + (fractions - fractions[0]) / FRACTION


def _unpack(fmt: struct.Struct, data: bytes, what: str, path) -> tuple:
    if len(data) < fmt.size:
        raise VideoFileError(f"{str(path)!r} is truncated: its {what} is incomplete "
                             f"({len(data)} of {fmt.size} bytes); the file is damaged or not a cine")
    return fmt.unpack_from(data)


def read_setup(raw: bytes) -> dict:
    """Fields of :data:`SETUP_FIELDS` that lie inside the SETUP's own ``Length`` (bytes ``raw``)."""
    length = struct.unpack_from("<H", raw, 142)[0] if len(raw) >= 144 else 0
    if raw[140:142] != b"ST" or length > len(raw):
        length = len(raw)                  # very old files: no mark, the setup fills the gap
    setup = {}
    for name, (offset, code) in SETUP_FIELDS.items():
        size = struct.calcsize("<" + code)
        if offset + size <= length:
            value = struct.unpack_from("<" + code, raw, offset)[0]
            setup[name] = value.split(b"\0")[0].decode("latin-1") if isinstance(value, bytes) else value
    setup["length"] = length
    return setup


def read_tagged_blocks(raw: bytes) -> dict[int, bytes]:
    """Tagged blocks in ``raw`` (the bytes between SETUP and the image offsets): type -> payload."""
    blocks, pos = {}, 0
    while pos + 8 <= len(raw):
        size, kind = struct.unpack_from("<IH", raw, pos)
        if size < 8 or pos + size > len(raw):
            break
        blocks.setdefault(kind, raw[pos + 8:pos + size])
        pos += size
    return blocks


def choose_packing(bitmap: dict) -> str:
    """Packing name (see :mod:`~detachwave.video.packing`) from the BITMAPINFOHEADER."""
    comp, bits = bitmap["bi_compression"], bitmap["bit_count"]
    if comp == BI_PACKED_10:
        return "p10"
    if comp == BI_PACKED_12:
        return "p12"
    n_px = bitmap["width"] * abs(bitmap["height"])
    actual = bitmap["image_size"] * 8 // n_px if (comp == 0 and n_px and bitmap["image_size"]) else bits
    by_bits = {8: "u8", 16: "u16", 12: "p12", 10: "p10raw"}
    if comp != 0 or actual not in by_bits or bits in (24, 48):
        raise VideoFileError(f"unsupported cine image format (biBitCount={bits}, biCompression={comp}); "
                             "detachwave reads monochrome 8/16-bit and packed 10/12-bit images; "
                             "save the cine from PCC as uncompressed grey")
    return by_bits[actual]


@register_reader("cine", suffixes=(".cine",), sniff=lambda head: head[:2] == b"CI" and head[2:4] == b",\0")
class CineReader(VideoReader):
    """Lazy reader of a Phantom ``.cine`` file: one seek and read per frame.

    Parameters
    ----------
    path : str or Path
        The ``.cine`` file.
    """

    def __init__(self, path):
        super().__init__(path)
        self._file = open(self.path, "rb")
        self._size = os.fstat(self._file.fileno()).st_size
        try:
            self._read_headers()
        except BaseException:
            self._file.close()
            raise

    def _read(self, offset: int, n: int) -> bytes:
        self._file.seek(offset)
        return self._file.read(n)

    def _bad(self, field: str, value, why: str) -> VideoFileError:
        """The error for a header field that cannot be right: names the field, its value and why."""
        return VideoFileError(f"{str(self.path)!r} is damaged or not a cine: {field} = {value} {why} "
                              f"(the file has {self._size} bytes); re-export it from PCC or check the copy")

    def _check_region(self, field: str, offset: int, length: int, what: str) -> None:
        if offset < 0 or offset + length > self._size:
            raise self._bad(field, offset, f"puts the {what} ({length} bytes) outside the file")

    def _read_headers(self) -> None:
        header = dict(zip(HEADER_KEYS, _unpack(HEADER, self._read(0, HEADER.size), "file header", self.path)))
        if header["type"] != b"CI":
            raise VideoFileError(f"{str(self.path)!r} is not a Phantom cine file (no 'CI' mark at the start)")
        # every size, count and offset is checked against the file size before anything is read
        self._check_region("OffImageHeader", header["off_image_header"], BITMAP.size, "image header")
        raw_bitmap = self._read(header["off_image_header"], BITMAP.size)
        bitmap = dict(zip(BITMAP_KEYS, _unpack(BITMAP, raw_bitmap, "image header", self.path)))
        n = header["image_count"]
        off_setup, off_offsets = header["off_setup"], header["off_image_offsets"]
        self._check_region("OffSetup", off_setup, 0, "camera setup")
        if not off_setup < off_offsets <= self._size:
            raise self._bad("OffImageOffsets", off_offsets, f"must lie after OffSetup = {off_setup} and inside "
                            "the file")
        if off_offsets - off_setup > MAX_SETUP_BYTES:
            raise self._bad("OffImageOffsets", off_offsets, f"makes the setup and tagged blocks "
                            f"{off_offsets - off_setup} bytes long, more than the {MAX_SETUP_BYTES} allowed")
        if n < 1 or n > MAX_IMAGES or off_offsets + 8 * n > self._size:
            raise self._bad("ImageCount", n, f"cannot be right: it must be 1..{MAX_IMAGES} and its index of "
                            f"{8 * n} bytes at OffImageOffsets = {off_offsets} must fit in the file")
        width, height = bitmap["width"], bitmap["height"]
        for name, value in (("biWidth", width), ("|biHeight|", abs(height))):
            if not 1 <= value <= MAX_SIDE:
                raise self._bad(name, value, f"is not an image size (allowed 1..{MAX_SIDE} pixels)")
        raw_setup = self._read(off_setup, off_offsets - off_setup)
        setup = read_setup(raw_setup)
        if setup.get("cfa", 0) != 0:
            raise VideoFileError(f"{str(self.path)!r} is a colour cine (CFA {setup['cfa']}); "
                                 "detachwave reads monochrome TIR recordings only")
        if header["compression"] == 1:
            raise VideoFileError(f"{str(self.path)!r} holds JPEG-compressed images (Cine JPEG); "
                                 "save it uncompressed from PCC")
        self.header, self.bitmap, self.setup = header, bitmap, setup
        self.packing = choose_packing(bitmap)
        per = {"p12": 2, "p10": 4, "p10raw": 4}.get(self.packing, 1)
        if (width * abs(height)) % per:
            raise self._bad("biWidth x |biHeight|", f"{width} x {abs(height)}", f"is not a multiple of {per} "
                            f"pixels, which the {self.packing} packing needs")
        n_bytes = self._n_bytes
        if n * (n_bytes + 8) > self._size:
            raise self._bad("ImageCount", n, f"images of {width} x {abs(height)} pixels ({n_bytes} bytes "
                            f"each) need {n * (n_bytes + 8)} bytes")
        self.blocks = read_tagged_blocks(raw_setup[setup["length"]:])
        offsets = np.frombuffer(self._read(off_offsets, 8 * n), dtype="<i8")
        if offsets.size != n:
            raise self._bad("ImageCount", n, f"images announced but their index holds {offsets.size}")
        bad = np.flatnonzero((offsets < 0) | (offsets > self._size - 8 - n_bytes))
        if bad.size:
            raise self._bad(f"image offset {int(bad[0])}", int(offsets[bad[0]]),
                            f"puts an image of {n_bytes} bytes outside the file ({bad.size} of {n} offsets do)")
        self.offsets = offsets
        self._meta = self._build_metadata()
        self.read_frame(n - 1)             # a truncated last image shows now, not mid-analysis

    @property
    def _n_bytes(self) -> int:
        w, h = self.bitmap["width"], abs(self.bitmap["height"])
        return packing.packed_size(w * h, "p10" if self.packing == "p10raw" else self.packing)

    def _frame_times(self, n: int) -> np.ndarray | None:
        raw = self.blocks.get(TAG_TIME_ONLY, b"")
        if len(raw) < 8 * n or n < 1:
            return None
        return time64_seconds(np.frombuffer(raw[:8 * n], dtype="<u8"))

    def _levels(self) -> tuple[int, float, float]:
        s, p = self.setup, self.packing
        if p == "p10":
            return 12, float(P10_BLACK_LEVEL), float(P10_WHITE_LEVEL)
        container = {"u8": 8, "u16": 16, "p12": 12, "p10raw": 10}[p]
        bits = int(s.get("real_bpp") or container)
        bits = bits if 0 < bits <= container else container
        black, white = s.get("black_level"), s.get("white_level")
        if black is None or white is None or white <= black:
            black, white = 0, 2 ** bits - 1
        return bits, float(black), float(white)

    def _build_metadata(self) -> VideoMetadata:
        h, s, n = self.header, self.setup, self.header["image_count"]
        bits, black, white = self._levels()
        rate = s.get("frame_rate") or s.get("frame_rate_16") or None
        extra = {k: s[k] for k in ("software_version", "decimation", "shutter_ns", "real_bpp",
                                   "flip_h", "flip_v", "serial", "description") if k in s}
        extra.update(packing=self.packing, total_image_count=h["total_image_count"],
                     sensor_pixels_per_meter=self.bitmap["x_pels_per_meter"])
        exposure = self.blocks.get(TAG_EXPOSURE_ONLY, b"")
        if len(exposure) >= 4 * n:
            extra["exposure_s"] = float(np.median(np.frombuffer(exposure[:4 * n], "<u4")) / FRACTION)
        return VideoMetadata(
            path=str(self.path), format="cine", n_frames=n,
            frame_shape=(abs(self.bitmap["height"]), self.bitmap["width"]),
            dtype="uint8" if self.packing == "u8" else "uint16", real_bits=bits, black_level=black,
            white_level=white, frame_rate=float(rate) if rate else None, frame_times=self._frame_times(n),
            first_image_number=int(h["first_image_no"]), extra=extra)

    @property
    def metadata(self) -> VideoMetadata:
        return self._meta

    def _frame_bytes(self, index: int) -> bytes:
        start = int(self.offsets[index])
        head = self._read(start, 4)
        annotation = struct.unpack("<I", head)[0] if len(head) == 4 else 0
        if annotation < 8 or start + annotation + self._n_bytes > self._size:
            raise VideoFileError(f"{str(self.path)!r} is corrupt: image {index} has a bad annotation "
                                 f"size ({annotation} bytes)")
        data = self._read(start + annotation, self._n_bytes)
        if len(data) < self._n_bytes:
            raise VideoFileError(f"{str(self.path)!r} is truncated: image {index} of {len(self)} has "
                                 f"{len(data)} of its {self._n_bytes} bytes")
        return data

    def read_frame(self, index: int) -> np.ndarray:
        """Frame ``index`` as counts, shape (rows, cols); packed 10-bit comes out linearised to 12 bits."""
        if not 0 <= index < self.header["image_count"]:
            raise IndexError(f"frame {index} is outside 0..{self.header['image_count'] - 1}")
        raw = np.frombuffer(self._frame_bytes(index), dtype=np.uint8)
        rows, cols = abs(self.bitmap["height"]), self.bitmap["width"]
        if self.packing == "u8":
            return raw.reshape(rows, cols)[::-1].copy()
        if self.packing == "u16":
            return raw.view("<u2").reshape(rows, cols)[::-1].astype(np.uint16)
        if self.packing == "p12":
            return packing.unpack_12bit(raw).reshape(rows, cols)
        codes = packing.unpack_10bit(raw).reshape(rows, cols)
        return packing.linearise_10bit(codes) if self.packing == "p10" else codes

    def close(self) -> None:
        self._file.close()

"""Image sizes from file headers, read before anything is decoded.

A few bytes of PNG, JPEG, BMP, TIFF (classic and BigTIFF) or PNM (PBM, PGM, PPM, PAM) say how
large the decoded image will be; :func:`image_header` reads them from the file's bytes so that a
caller can refuse a "decompression bomb" (a small file whose header claims 100000 x 100000
pixels) before OpenCV allocates the pixels. Other formats are refused: OpenCV decodes more
(WebP, JPEG 2000, OpenEXR, ...), but a size that cannot be checked is not read.
"""

from __future__ import annotations

import re
import struct
from dataclasses import dataclass

#: JPEG start-of-frame markers (baseline, extended, progressive, lossless, arithmetic)
_SOF = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}
_PNM = re.compile(rb"P([1-6])(?:\s|#[^\n]*\n)+(\d{1,9})(?:\s|#[^\n]*\n)+(\d{1,9})")
_TIFF_WIDTH, _TIFF_HEIGHT, _TIFF_SAMPLES = 256, 257, 277


@dataclass(frozen=True)
class ImageHeader:
    """What a header claims: format name, width and height (px), channels (samples per pixel)."""

    format: str
    width: int
    height: int
    channels: int = 1

    @property
    def pixels(self) -> int:
        """width x height."""
        return self.width * self.height


class HeaderError(ValueError):
    """The bytes are not an image this module can size (the message says why)."""


def image_header(data: bytes) -> ImageHeader:
    """The claimed size of the image in ``data`` (a whole file, or at least its header).

    Raises:
        HeaderError: unknown or unsupported format, or a truncated or inconsistent header.
    """
    if data[:8] == b"\x89PNG\r\n\x1a\n":
        return _png(data)
    if data[:2] == b"\xff\xd8":
        return _jpeg(data)
    if data[:2] == b"BM":
        return _bmp(data)
    if data[:4] in (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+"):
        return _tiff(data)
    if data[:2] in (b"P1", b"P2", b"P3", b"P4", b"P5", b"P6"):
        return _pnm(data)
    if data[:3] == b"P7\n":
        return _pam(data)
    raise HeaderError("unsupported image format (expected PNG, JPEG, BMP, TIFF or PNM)")


def _png(data: bytes) -> ImageHeader:
    if len(data) < 26 or data[12:16] != b"IHDR":
        raise HeaderError("truncated PNG header (no IHDR chunk)")
    width, height = struct.unpack(">II", data[16:24])
    channels = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}.get(data[25], 0)
    if not channels:
        raise HeaderError(f"PNG header: unknown colour type {data[25]}")
    return ImageHeader("PNG", width, height, channels)


def _jpeg(data: bytes) -> ImageHeader:
    index = 2
    while index + 4 <= len(data):
        if data[index] != 0xFF:
            raise HeaderError(f"JPEG header: expected a marker at byte {index}")
        marker = data[index + 1]
        if marker == 0xFF:  # fill byte
            index += 1
            continue
        if marker in (0x01, *range(0xD0, 0xD8)):  # markers without a length
            index += 2
            continue
        if marker in (0xD9, 0xDA):
            break  # end of image, start of scan: no frame header came first
        length = struct.unpack(">H", data[index + 2:index + 4])[0]
        if length < 2:
            raise HeaderError(f"JPEG header: segment length {length} at byte {index}")
        if marker in _SOF:
            if index + 10 > len(data):
                break
            height, width = struct.unpack(">HH", data[index + 5:index + 9])
            if height == 0:
                raise HeaderError("JPEG header: the height is deferred to a DNL marker (not supported)")
            return ImageHeader("JPEG", width, height, data[index + 9])
        index += 2 + length
    raise HeaderError("JPEG header: no frame header (SOF) before the image data")


def _bmp(data: bytes) -> ImageHeader:
    if len(data) < 26:
        raise HeaderError("truncated BMP header")
    if struct.unpack("<I", data[14:18])[0] == 12:  # OS/2 BITMAPCOREHEADER
        width, height = struct.unpack("<hh", data[18:22])
    else:
        width, height = struct.unpack("<ii", data[18:26])
    return ImageHeader("BMP", abs(width), abs(height), 3)


def _tiff(data: bytes) -> ImageHeader:
    order = "<" if data[:2] == b"II" else ">"
    big = data[2:4] in (b"+\x00", b"\x00+")
    try:
        if big:
            offset = struct.unpack(order + "Q", data[8:16])[0]
            count = struct.unpack(order + "Q", data[offset:offset + 8])[0]
            start, size = offset + 8, 20
        else:
            offset = struct.unpack(order + "I", data[4:8])[0]
            count = struct.unpack(order + "H", data[offset:offset + 2])[0]
            start, size = offset + 2, 12
        if start + count * size > len(data):
            raise HeaderError("TIFF header: the first image directory runs past the end of the file")
        values: dict[int, int] = {}
        for entry in range(count):
            at = start + entry * size
            tag, kind = struct.unpack(order + "HH", data[at:at + 4])
            if tag in (_TIFF_WIDTH, _TIFF_HEIGHT, _TIFF_SAMPLES):
                field = data[at + (12 if big else 8):at + size]
                fmt = {3: "H", 4: "I", 16: "Q"}.get(kind)
                if fmt is None:
                    raise HeaderError(f"TIFF header: tag {tag} has type {kind}, expected an integer")
                values[tag] = struct.unpack(order + fmt, field[:struct.calcsize(fmt)])[0]
    except struct.error:
        raise HeaderError("truncated TIFF header") from None
    if _TIFF_WIDTH not in values or _TIFF_HEIGHT not in values:
        raise HeaderError("TIFF header: no ImageWidth/ImageLength in the first image directory")
    return ImageHeader("TIFF", values[_TIFF_WIDTH], values[_TIFF_HEIGHT], values.get(_TIFF_SAMPLES, 1))


def _pnm(data: bytes) -> ImageHeader:
    found = _PNM.match(data[:4096])
    if found is None:
        raise HeaderError("PNM header: expected 'P<n> width height'")
    kind, width, height = int(found.group(1)), int(found.group(2)), int(found.group(3))
    return ImageHeader("PNM", width, height, 3 if kind in (3, 6) else 1)


def _pam(data: bytes) -> ImageHeader:
    header = data[:4096]
    end = header.find(b"ENDHDR")
    if end < 0:
        raise HeaderError("PAM header: no ENDHDR within 4096 bytes")
    fields = dict(re.findall(rb"^(WIDTH|HEIGHT|DEPTH)[ \t]+(\d{1,9})[ \t]*$", header[:end], re.MULTILINE))
    if b"WIDTH" not in fields or b"HEIGHT" not in fields:
        raise HeaderError("PAM header: WIDTH and HEIGHT are required")
    return ImageHeader("PAM", int(fields[b"WIDTH"]), int(fields[b"HEIGHT"]), int(fields.get(b"DEPTH", b"1")))

"""Image loading and conversion with clear errors; loading is bounded (see :mod:`perception.limits`)."""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from perception.boundedio import read_bytes
from perception.errors import FileFormatError, InvalidInput
from perception.imageheader import HeaderError, ImageHeader, image_header
from perception.limits import (
    MAX_FOLDER_ENTRIES,
    MAX_FOLDER_PIXELS,
    MAX_IMAGE_BYTES,
    MAX_IMAGE_PIXELS,
    MAX_IMAGE_SIDE_PX,
    MAX_POSES,
    MAX_TEMPLATE_PIXELS,
)

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm")


def as_grey(image: NDArray, name: str = "image") -> NDArray[np.uint8]:
    """A grey uint8 view of a grey or BGR(A) uint8 image, shape (H, W)."""
    array = np.asarray(image)
    if array.dtype != np.uint8:
        raise InvalidInput(f"{name}: expected a uint8 image, got dtype {array.dtype}")
    if array.ndim == 2:
        return array
    if array.ndim == 3 and array.shape[2] in (3, 4):
        return np.asarray(cv2.cvtColor(array, cv2.COLOR_BGR2GRAY if array.shape[2] == 3 else cv2.COLOR_BGRA2GRAY),
                          dtype=np.uint8)
    if array.ndim == 3 and array.shape[2] == 1:
        return array[:, :, 0]
    raise InvalidInput(f"{name}: expected shape (H, W) or (H, W, 3|4), got {array.shape}")


def load_image(path: str | Path, grey: bool = True, max_pixels: int = MAX_IMAGE_PIXELS) -> NDArray[np.uint8]:
    """Read an image file (grey by default), after checking the size its header claims.

    The file is read whole (at most :data:`~perception.limits.MAX_IMAGE_BYTES`), its header
    (PNG, JPEG, BMP, TIFF, PNM: :func:`perception.imageheader.image_header`) must claim at most
    ``max_pixels`` pixels, :data:`~perception.limits.MAX_IMAGE_SIDE_PX` per side and 4
    channels, and only then is it decoded (``cv2.imdecode``, which applies EXIF orientation
    like ``cv2.imread``). Blocks on the file system only.

    Raises:
        FileFormatError: missing or not a regular file, too large, an unsupported format or a
            bad header, a claimed size past the limits, or data OpenCV cannot decode.
    """
    file = Path(path)
    data = read_bytes(file, MAX_IMAGE_BYTES, "image file")
    return _decode(file, data, check_image_header(file, data, max_pixels), grey)


def _decode(file: Path, data: bytes, header: ImageHeader, grey: bool) -> NDArray[np.uint8]:
    try:
        image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_GRAYSCALE if grey else cv2.IMREAD_COLOR)
    except cv2.error as error:
        reason = str(error).strip().splitlines()[-1]
        raise FileFormatError(f"{file}: not a readable {header.format} image ({reason})") from None
    if image is None or image.size == 0:
        raise FileFormatError(f"{file}: not a readable {header.format} image (OpenCV could not decode it)")
    return np.asarray(image, dtype=np.uint8)  # IMREAD_GRAYSCALE / IMREAD_COLOR decode to 8 bits


def load_template(path: str | Path) -> NDArray[np.uint8]:
    """A tag template as a grey image: :func:`load_image` with the template's pixel limit
    (:data:`~perception.limits.MAX_TEMPLATE_PIXELS`)."""
    return load_image(path, grey=True, max_pixels=MAX_TEMPLATE_PIXELS)


def check_image_header(file: Path, data: bytes, max_pixels: int = MAX_IMAGE_PIXELS) -> ImageHeader:
    """The header of the image bytes ``data`` read from ``file``, within the limits.

    Raises:
        FileFormatError: an unsupported format or a bad header, or a claimed size past the limits.
    """
    try:
        header = image_header(data)
    except HeaderError as error:
        raise FileFormatError(f"{file}: not a readable image: {error}") from None
    claim = f"the {header.format} header claims {header.width} x {header.height} px"
    if header.width <= 0 or header.height <= 0:
        raise FileFormatError(f"{file}: not a readable image: {claim}")
    if max(header.width, header.height) > MAX_IMAGE_SIDE_PX or header.pixels > max_pixels:
        raise FileFormatError(f"{file}: image too large: {claim} ({header.pixels / 1e6:.1f} Mpx), at most "
                              f"{max_pixels / 1e6:g} Mpx and {MAX_IMAGE_SIDE_PX} px per side")
    if not 1 <= header.channels <= 4:
        raise FileFormatError(f"{file}: not a readable image: {claim} with {header.channels} channels (at most 4)")
    return header


def load_images(files: Iterable[Path], grey: bool = True,
                max_total_pixels: int = MAX_FOLDER_PIXELS) -> list[NDArray[np.uint8]]:
    """:func:`load_image` on each file, refusing (before decoding it) the image that would take
    the total past ``max_total_pixels``.

    Raises:
        FileFormatError: as :func:`load_image`, or the total past the limit.
    """
    images: list[NDArray[np.uint8]] = []
    total = 0
    for path in files:
        file = Path(path)
        data = read_bytes(file, MAX_IMAGE_BYTES, "image file")
        header = check_image_header(file, data)
        total += header.pixels
        if total > max_total_pixels:
            raise FileFormatError(f"{file}: the images up to this one hold {total / 1e6:.0f} Mpx, at most "
                                  f"{max_total_pixels / 1e6:g} Mpx in one folder")
        images.append(_decode(file, data, header, grey))
    return images


def list_images(folder: str | Path, max_images: int = MAX_POSES) -> list[Path]:
    """Image files directly in ``folder``, sorted by name (at most ``max_images``, scanning at
    most :data:`~perception.limits.MAX_FOLDER_ENTRIES` entries).

    Raises:
        FileFormatError: ``folder`` is not a directory, holds no image file, too many, or too
            many entries.
    """
    directory = Path(folder)
    if not directory.is_dir():
        raise FileFormatError(f"{directory}: image folder not found")
    files: list[Path] = []
    try:
        with os.scandir(directory) as entries:
            for count, entry in enumerate(entries, start=1):
                if count > MAX_FOLDER_ENTRIES:
                    raise FileFormatError(f"{directory}: more than {MAX_FOLDER_ENTRIES} entries in the image folder")
                if Path(entry.name).suffix.lower() in IMAGE_SUFFIXES and entry.is_file():
                    files.append(directory / entry.name)
    except OSError as error:
        raise FileFormatError(f"{directory}: cannot list the image folder: {error.strerror or error}") from None
    if not files:
        raise FileFormatError(f"{directory}: no image files ({', '.join(IMAGE_SUFFIXES)})")
    if len(files) > max_images:
        raise FileFormatError(f"{directory}: {len(files)} image files, at most {max_images}")
    return sorted(files)

"""Image loading and conversion with clear errors."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from perception.errors import FileFormatError, InvalidInput

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm")


def as_grey(image: NDArray, name: str = "image") -> NDArray[np.uint8]:
    """A grey uint8 view of a grey or BGR(A) uint8 image, shape (H, W)."""
    array = np.asarray(image)
    if array.dtype != np.uint8:
        raise InvalidInput(f"{name}: expected a uint8 image, got dtype {array.dtype}")
    if array.ndim == 2:
        return array
    if array.ndim == 3 and array.shape[2] in (3, 4):
        return cv2.cvtColor(array, cv2.COLOR_BGR2GRAY if array.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
    if array.ndim == 3 and array.shape[2] == 1:
        return array[:, :, 0]
    raise InvalidInput(f"{name}: expected shape (H, W) or (H, W, 3|4), got {array.shape}")


def load_image(path: str | Path, grey: bool = True) -> NDArray[np.uint8]:
    """Read an image file (grey by default).

    Raises:
        FileFormatError: the file does not exist or OpenCV cannot decode it.
    """
    file = Path(path)
    if not file.is_file():
        raise FileFormatError(f"{file}: image file not found")
    image = cv2.imread(str(file), cv2.IMREAD_GRAYSCALE if grey else cv2.IMREAD_COLOR)
    if image is None:
        raise FileFormatError(f"{file}: not a readable image (OpenCV could not decode it)")
    return image


def list_images(folder: str | Path) -> list[Path]:
    """Image files directly in ``folder``, sorted by name.

    Raises:
        FileFormatError: ``folder`` is not a directory or holds no image file.
    """
    directory = Path(folder)
    if not directory.is_dir():
        raise FileFormatError(f"{directory}: image folder not found")
    files = sorted(p for p in directory.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file())
    if not files:
        raise FileFormatError(f"{directory}: no image files ({', '.join(IMAGE_SUFFIXES)})")
    return files

"""Images printed in the cell: the feature-rich tag, an ArUco alternative, the chessboard.

All are deterministic functions of their arguments (seeded ``numpy.random.default_rng``), so
perception can regenerate exactly the template the cell prints. Images are ``uint8`` RGB,
shape (H, W, 3), row 0 at the top (the tag's A-B edge).
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from hardware.errors import ConfigError

Image = NDArray[np.uint8]


def tag_template_image(
    seed: int = 2021, size_m: tuple[float, float] = (0.034, 0.024), px_per_m: float = 10000.0
) -> Image:
    """The textured tag, shape (round(AD * px_per_m), round(AB * px_per_m), 3).

    Random filled ellipses, polygons and strokes in high-contrast grays and colours on a light
    background with a thin dark border: many corners and blobs for SIFT/ORB/AKAZE. Pixel
    (0, 0) is corner A, columns run along AB (tag x), rows along AD (tag y).
    """
    width = int(round(size_m[0] * px_per_m))
    height = int(round(size_m[1] * px_per_m))
    rng = np.random.default_rng(seed)
    img = np.full((height, width, 3), 235, dtype=np.float64)
    yy, xx = np.mgrid[0:height, 0:width].astype(np.float64)
    scale = min(width, height)
    for _ in range(70):
        gray = np.full(3, rng.choice([15, 60, 200]))
        colour = rng.integers(0, 256, 3) if rng.random() < 0.4 else gray
        kind = rng.integers(0, 3)
        cx, cy = rng.uniform(0, width), rng.uniform(0, height)
        if kind == 0:  # ellipse
            a, b = rng.uniform(0.02, 0.12, 2) * scale
            th = rng.uniform(0, np.pi)
            dx, dy = xx - cx, yy - cy
            u = (dx * np.cos(th) + dy * np.sin(th)) / a
            v = (-dx * np.sin(th) + dy * np.cos(th)) / b
            mask = u * u + v * v <= 1.0
        elif kind == 1:  # rotated rectangle
            a, b = rng.uniform(0.02, 0.10, 2) * scale
            th = rng.uniform(0, np.pi)
            dx, dy = xx - cx, yy - cy
            u = dx * np.cos(th) + dy * np.sin(th)
            v = -dx * np.sin(th) + dy * np.cos(th)
            mask = (np.abs(u) <= a) & (np.abs(v) <= b)
        else:  # stroke
            length = rng.uniform(0.1, 0.4) * scale
            th = rng.uniform(0, np.pi)
            half_w = rng.uniform(0.006, 0.02) * scale
            dx, dy = xx - cx, yy - cy
            u = dx * np.cos(th) + dy * np.sin(th)
            v = -dx * np.sin(th) + dy * np.cos(th)
            mask = (np.abs(u) <= length / 2) & (np.abs(v) <= half_w)
        img[mask] = colour
    border = max(2, int(round(0.0008 * px_per_m)))
    img[:border], img[-border:], img[:, :border], img[:, -border:] = 20, 20, 20, 20
    return img.astype(np.uint8)


def aruco_tag_image(
    marker_id: int = 7, size_m: tuple[float, float] = (0.034, 0.024), px_per_m: float = 10000.0
) -> Image:
    """A white tag of ``size_m`` with a centred ``DICT_4X4_50`` marker whose side is 80 % of the
    short edge (so the marker side is 19.2 mm for the default 34 x 24 mm tag). Needs cv2."""
    try:
        import cv2
    except ImportError as exc:  # pragma: no cover - cv2 is a project dependency
        raise ConfigError("tag.kind='aruco' needs opencv (cv2.aruco); it is not installed") from exc
    width = int(round(size_m[0] * px_per_m))
    height = int(round(size_m[1] * px_per_m))
    side = int(round(0.8 * min(width, height)))
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    marker = cv2.aruco.generateImageMarker(dictionary, marker_id, side)
    img = np.full((height, width), 255, dtype=np.uint8)
    r0, c0 = (height - side) // 2, (width - side) // 2
    img[r0 : r0 + side, c0 : c0 + side] = marker
    return np.repeat(img[:, :, None], 3, axis=2)


def aruco_marker_side_m(size_m: tuple[float, float] = (0.034, 0.024),
                        px_per_m: float = 10000.0) -> float:
    """Printed side length (m) of the ArUco marker drawn by :func:`aruco_tag_image`."""
    return round(0.8 * min(round(size_m[0] * px_per_m), round(size_m[1] * px_per_m))) / px_per_m


def chessboard_image(inner_corners: tuple[int, int], px_per_square: int = 40) -> Image:
    """Chessboard with ``(cols + 1) x (rows + 1)`` squares and a one-square white margin;
    the square at the top-left of the pattern is black."""
    cols, rows = inner_corners[0] + 1, inner_corners[1] + 1
    pattern = (np.add.outer(np.arange(rows), np.arange(cols)) % 2 == 1).astype(np.uint8) * 255
    pattern = np.kron(pattern, np.ones((px_per_square, px_per_square), dtype=np.uint8))
    img = np.pad(pattern, px_per_square, constant_values=255)
    return np.repeat(img[:, :, None], 3, axis=2)


def encode_png(image: Image) -> bytes:
    """PNG encoding (stdlib only) of an RGB ``uint8`` image (H, W, 3)."""
    h, w, _ = image.shape
    img = np.ascontiguousarray(image, dtype=np.uint8)
    raw = b"".join(b"\x00" + img[r].tobytes() for r in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


def write_png(path: Path, image: Image) -> None:
    """Write an RGB ``uint8`` image (H, W, 3) as a PNG file."""
    path.write_bytes(encode_png(image))

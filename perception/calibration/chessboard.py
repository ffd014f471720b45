"""Chessboard corners: detection with sub-pixel refinement, and the board's 3D points.

Board frame: origin at the first inner corner OpenCV reports, x along the first row
(``inner_corners[0]`` corners), y along the columns, z = x cross y (into the board), metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from perception.errors import InvalidInput
from perception.images import as_grey

FloatArray = NDArray[np.float64]

_SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)


@dataclass(frozen=True)
class Chessboard:
    """A planar chessboard target.

    Attributes:
        inner_corners: (columns, rows) of inner corners, e.g. (9, 6).
        square_mm: side of one square, mm.
    """

    inner_corners: tuple[int, int] = (9, 6)
    square_mm: float = 25.0

    def __post_init__(self) -> None:
        columns, rows = self.inner_corners
        if columns < 2 or rows < 2:
            raise InvalidInput(f"board: expected at least 2x2 inner corners, got {columns}x{rows}")
        if not self.square_mm > 0:
            raise InvalidInput(f"square size: expected a positive length in mm, got {self.square_mm}")

    @classmethod
    def parse(cls, board: str, square_mm: float) -> Chessboard:
        """From ``"9x6"`` (inner corners, columns x rows) and the square size in mm."""
        try:
            columns, rows = (int(part) for part in board.lower().split("x"))
        except ValueError:
            raise InvalidInput(f"board: expected COLUMNSxROWS of inner corners such as '9x6', got {board!r}") from None
        return cls((columns, rows), float(square_mm))

    def object_points_m(self) -> FloatArray:
        """Inner-corner positions in the board frame, OpenCV's order, shape (N, 3), metres."""
        columns, rows = self.inner_corners
        grid = np.mgrid[0:columns, 0:rows].T.reshape(-1, 2).astype(np.float64)
        return np.column_stack([grid * self.square_mm / 1000.0, np.zeros(len(grid))])

    @property
    def corner_count(self) -> int:
        return self.inner_corners[0] * self.inner_corners[1]


def find_corners(image: NDArray, board: Chessboard, subpix_window_px: int = 11,
                 orient: bool = True) -> FloatArray | None:
    """Inner corners of ``board`` in ``image`` refined to sub-pixel, shape (N, 2), or None.

    See :func:`locate_board` (this drops the reason).
    """
    return locate_board(image, board, subpix_window_px, orient)[0]


def locate_board(image: NDArray, board: Chessboard, subpix_window_px: int = 11, orient: bool = True
                 ) -> tuple[FloatArray | None, str]:
    """Inner corners of ``board`` refined to sub-pixel, shape (N, 2), or (None, the reason).

    OpenCV's detector also "finds" a smaller pattern inside a larger board (an 8x6 request
    succeeds on 12 of the 13 9x6 sample photos, and asking it for a 10x6 pattern to check
    sometimes "succeeds" on a 9x6 board too). So the image is probed one square beyond each
    side of the detected grid: if the probes look like chessboard corners (alternating
    quadrants, as strong as at the detected corners) the view is refused ("the board is
    larger than ...").

    ``findChessboardCorners`` (adaptive threshold, normalised image) then ``cornerSubPix`` with
    a ``subpix_window_px`` x ``subpix_window_px`` window, as in OpenCV's calibration sample.

    OpenCV may return the corners of a view turned by more than 90 degrees in either of two
    orders (180 degrees apart), which would flip the board frame between views and ruin a
    hand-eye calibration. With ``orient`` the order is fixed so that the square diagonally
    outside the first corner is the dark one. That disambiguates boards whose square counts
    (columns + 1, rows + 1) are not both even, e.g. 9x6 inner corners (10x7 squares); on other
    boards the two ends look alike and OpenCV's order is kept.
    """
    grey = as_grey(image)
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    found, corners = cv2.findChessboardCorners(grey, board.inner_corners, None, flags)
    columns, rows = board.inner_corners
    if not found or corners is None or len(corners) != board.corner_count:
        return None, f"no {columns}x{rows} inner-corner pattern found"
    window = (subpix_window_px, subpix_window_px)
    refined = cv2.cornerSubPix(grey, corners.astype(np.float32), window, (-1, -1), _SUBPIX_CRITERIA)
    points = refined.reshape(-1, 2).astype(np.float64)
    side = _larger_board_side(grey, points, board)
    if side:
        return None, f"the board is larger than {columns}x{rows} inner corners (corners continue beyond its {side})"
    if orient and (board.inner_corners[0] + board.inner_corners[1]) % 2 == 1:
        columns = board.inner_corners[0]
        first = _outside_intensity(grey, points[0], points[columns + 1])
        last = _outside_intensity(grey, points[-1], points[-columns - 2])
        if first > last:
            points = points[::-1].copy()
    return points, ""


def _outside_intensity(grey: NDArray[np.uint8], corner: FloatArray, inner_diagonal: FloatArray) -> float:
    """Mean grey level half a square diagonally outside ``corner`` (away from ``inner_diagonal``)."""
    probe = corner + 0.5 * (corner - inner_diagonal)
    radius = max(1, int(0.15 * np.linalg.norm(corner - inner_diagonal)))
    x, y = round(float(probe[0])), round(float(probe[1]))
    patch = grey[max(0, y - radius):y + radius + 1, max(0, x - radius):x + radius + 1]
    return float(patch.mean()) if patch.size else 128.0


def _saddle_strength(grey: NDArray[np.uint8], points: FloatArray, step_u: FloatArray, step_v: FloatArray) -> FloatArray:
    """Per point, the smallest grey-level difference between neighbouring quadrants (sampled a
    quarter square away, diagonally): large only at a chessboard X-corner, where all four
    neighbours alternate; near zero on an edge (two neighbours alike) or a flat area."""
    height, width = grey.shape
    values = []
    for du, dv in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
        probe = points + 0.25 * (du * step_u + dv * step_v)
        x = np.clip(np.round(probe[:, 0]).astype(int), 0, width - 1)
        y = np.clip(np.round(probe[:, 1]).astype(int), 0, height - 1)
        values.append(grey[y, x].astype(np.float64))
    q1, q2, q3, q4 = values
    return np.min(np.abs(np.stack([q1 - q2, q2 - q3, q3 - q4, q4 - q1])), axis=0)


def _larger_board_side(grey: NDArray[np.uint8], points: FloatArray, board: Chessboard) -> str:
    """Name of a side beyond which the chessboard pattern continues ('' when none does)."""
    columns, rows = board.inner_corners
    grid = np.mgrid[0:columns, 0:rows].T.reshape(-1, 2).astype(np.float64)
    homography, _ = cv2.findHomography(grid, points, 0)
    if homography is None:
        return ""

    def to_image(cells: FloatArray) -> FloatArray:
        projected = np.column_stack([cells, np.ones(len(cells))]) @ np.asarray(homography, dtype=np.float64).T
        return np.asarray(projected[:, :2] / projected[:, 2:3], dtype=np.float64)

    def strength(cells: FloatArray) -> FloatArray:
        centre = to_image(cells)
        half_u, half_v = np.array([0.5, 0.0]), np.array([0.0, 0.5])
        step_u = to_image(cells + half_u) - to_image(cells - half_u)
        step_v = to_image(cells + half_v) - to_image(cells - half_v)
        return _saddle_strength(grey, centre, step_u, step_v)

    grey = np.asarray(cv2.blur(grey, (3, 3)), dtype=np.uint8)
    reference = float(np.median(strength(grid)))
    if reference <= 0:
        return ""
    height, width = grey.shape
    sides = {
        "first column": np.column_stack([np.full(rows, -1.0), np.arange(rows)]),
        "last column": np.column_stack([np.full(rows, float(columns)), np.arange(rows)]),
        "first row": np.column_stack([np.arange(columns), np.full(columns, -1.0)]),
        "last row": np.column_stack([np.arange(columns), np.full(columns, float(rows))]),
    }
    for name, cells in sides.items():
        centre = to_image(cells)
        inside = (centre[:, 0] >= 2) & (centre[:, 0] < width - 2) & (centre[:, 1] >= 2) & (centre[:, 1] < height - 2)
        if inside.sum() < 0.8 * len(cells):
            continue
        if float(np.median(strength(cells[inside]))) > 0.5 * reference:
            return name
    return ""

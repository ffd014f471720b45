"""Photometric sub-pixel refinement of a template homography (ECC, Evangelidis & Psarakis 2008).

Feature positions are noisy (SIFT keypoints ~0.3-1 px); aligning the template's pixels with
the image's by maximising the enhanced correlation coefficient over the full homography uses
every pixel of the tag and puts the corners within a few hundredths of a pixel on synthetic
views. Three details matter for an unbiased result (each measured on synthetic views, see
docs/perception.md):

- the template is a pyramid built once; the level used has at least ``oversampling`` times
  the tag's image area, so the template is finer than the image;
- both images are pre-blurred by the same physical amount (``blur_sigma_px`` image pixels),
  and OpenCV's own filter is off: it would blur the cut template with a reflected border,
  inventing structure at its edges that biases the fit by up to ~1 px;
- a band of ``inset_px`` image pixels along the template border is left out, where the
  image mixes tag and background.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from perception.tag.homography import apply_homography, template_corners_px

FloatArray = NDArray[np.float64]
#: "no mask" for findTransformECC: an empty array, as OpenCV's noArray (every pixel counts)
_NO_MASK = np.empty((0, 0), np.uint8)


@dataclass(frozen=True)
class EccResult:
    """A refined homography (template -> image, 3x3) and the final correlation coefficient."""

    homography: FloatArray
    correlation: float


def _level_transform(level_size: tuple[int, int], full_size: tuple[int, int]) -> FloatArray:
    """3x3 map from a resized template's pixels to the full template's (pixel centres aligned)."""
    sx = full_size[0] / level_size[0]
    sy = full_size[1] / level_size[1]
    return np.array([[sx, 0.0, 0.5 * sx - 0.5], [0.0, sy, 0.5 * sy - 0.5], [0.0, 0.0, 1.0]])


def _quad_area(corners: FloatArray) -> float:
    x, y = corners[:, 0], corners[:, 1]
    return 0.5 * abs(float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)))


class EccRefiner:
    """Refines template->image homographies against one template.

    Args:
        template: grey uint8 template, shape (H, W).
        iterations: ECC iteration cap per call.
        epsilon: ECC convergence threshold on the correlation increment.
        min_correlation: a result below this correlation is rejected.
        max_corner_shift_px: a result moving any corner further than this (or than 6 % of the
            tag's image diagonal, whichever is larger) from the initial estimate is rejected
            (the refinement diverged or locked onto something else).
        blur_sigma_px: pre-blur of the image, pixels (the template gets the same in tag units).
        inset_px: band along the template border left out of the fit, image pixels.
        oversampling: the template level used has at least this times the tag's image area.
    """

    def __init__(
        self,
        template: NDArray[np.uint8],
        iterations: int = 50,
        epsilon: float = 1e-6,
        min_correlation: float = 0.7,
        max_corner_shift_px: float = 4.0,
        blur_sigma_px: float = 1.0,
        inset_px: float = 1.0,
        oversampling: float = 2.0,
    ) -> None:
        self.template_size_px = (int(template.shape[1]), int(template.shape[0]))
        self.iterations = iterations
        self.epsilon = epsilon
        self.min_correlation = min_correlation
        self.max_corner_shift_px = max_corner_shift_px
        self.blur_sigma_px = blur_sigma_px
        self.inset_px = inset_px
        self.oversampling = oversampling
        self._levels: list[NDArray[np.float32]] = []
        level = template
        while True:
            self._levels.append(level.astype(np.float32))
            if min(level.shape) < 48:
                break
            size = (max(1, round(level.shape[1] / np.sqrt(2))), max(1, round(level.shape[0] / np.sqrt(2))))
            level = np.asarray(cv2.resize(level, size, interpolation=cv2.INTER_AREA), dtype=np.uint8)

    def _template_for(self, image_area_px: float) -> tuple[NDArray[np.float32], FloatArray]:
        """The blurred, inset template level for a tag of ``image_area_px`` and its map to the template."""
        chosen = self._levels[0]
        for level in self._levels:
            if level.size >= self.oversampling * image_area_px:
                chosen = level
            else:
                break
        level_px_per_image_px = float(np.sqrt(chosen.size / max(image_area_px, 1.0)))
        blurred = chosen
        if self.blur_sigma_px > 0:
            blurred = np.asarray(cv2.GaussianBlur(chosen, (0, 0), self.blur_sigma_px * level_px_per_image_px),
                                 dtype=np.float32)
        inset = int(np.ceil(self.inset_px * level_px_per_image_px))
        inset = min(inset, (min(chosen.shape) - 8) // 2)
        cropped = blurred[inset:chosen.shape[0] - inset, inset:chosen.shape[1] - inset]
        to_template = _level_transform((chosen.shape[1], chosen.shape[0]), self.template_size_px) @ np.array(
            [[1.0, 0.0, inset], [0.0, 1.0, inset], [0.0, 0.0, 1.0]]
        )
        return np.ascontiguousarray(cropped), to_template

    def _shift_limit_px(self, corners: FloatArray) -> float:
        diagonal = max(float(np.linalg.norm(corners[2] - corners[0])), float(np.linalg.norm(corners[3] - corners[1])))
        return max(self.max_corner_shift_px, 0.06 * diagonal)

    def refine(self, image: NDArray[np.uint8], homography: FloatArray) -> EccResult | None:
        """Refine ``homography`` (template -> ``image`` pixels); None when rejected or diverged."""
        corners0 = apply_homography(homography, template_corners_px(self.template_size_px))
        template, to_template = self._template_for(_quad_area(corners0))
        height, width = image.shape[:2]
        margin = 8 + self._shift_limit_px(corners0) + 3 * self.blur_sigma_px
        x0 = int(max(0, np.floor(corners0[:, 0].min() - margin)))
        y0 = int(max(0, np.floor(corners0[:, 1].min() - margin)))
        x1 = int(min(width, np.ceil(corners0[:, 0].max() + margin)))
        y1 = int(min(height, np.ceil(corners0[:, 1].max() + margin)))
        if x1 - x0 < 8 or y1 - y0 < 8:
            return None
        crop = image[y0:y1, x0:x1].astype(np.float32)
        if self.blur_sigma_px > 0:
            crop = np.asarray(cv2.GaussianBlur(crop, (0, 0), self.blur_sigma_px), dtype=np.float32)
        to_crop = np.array([[1.0, 0.0, -x0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]])
        warp = (to_crop @ homography @ to_template).astype(np.float32)
        warp /= warp[2, 2]
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, self.iterations, self.epsilon)
        try:
            correlation, found = cv2.findTransformECC(template, crop, warp, cv2.MOTION_HOMOGRAPHY, criteria,
                                                      _NO_MASK, 1)
        except cv2.error:
            return None
        refined = np.linalg.inv(to_crop) @ np.asarray(found, dtype=np.float64) @ np.linalg.inv(to_template)
        if not np.all(np.isfinite(refined)) or abs(refined[2, 2]) < 1e-12:
            return None
        refined /= refined[2, 2]
        corners1 = apply_homography(refined, template_corners_px(self.template_size_px))
        shift = float(np.max(np.linalg.norm(corners1 - corners0, axis=1)))
        if correlation < self.min_correlation or shift > self._shift_limit_px(corners0):
            return None
        return EccResult(refined, float(correlation))

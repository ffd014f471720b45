"""Accuracy and latency of a tag detector over views with known poses.

The same function serves the synthetic benchmark (``perception.tag.synthetic``) and, later,
frames rendered by the simulated cell: give it images, true ``tag2camera`` poses and, when
known, true corners.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from perception.camera import CameraIntrinsics
from perception.errors import InvalidInput, TagNotFound
from perception.geometry import pose_error
from perception.tag.types import TagDetection

FloatArray = NDArray[np.float64]


class TagDetector(Protocol):
    """What :func:`evaluate_tag_accuracy` needs: ``FeatureTagDetector`` and ``ArucoTagDetector`` fit."""

    def detect(self, image: NDArray, camera: CameraIntrinsics, roi_px: ArrayLike | None = None,
               predicted_tag2camera: ArrayLike | None = None) -> TagDetection: ...


@dataclass(frozen=True)
class Spread:
    """Median, 95th percentile and maximum of an error, in the unit of its name."""

    median: float
    p95: float
    max: float

    @classmethod
    def of(cls, values: Sequence[float]) -> Spread:
        if len(values) == 0:
            return cls(float("nan"), float("nan"), float("nan"))
        array = np.asarray(values, dtype=np.float64)
        return cls(float(np.median(array)), float(np.percentile(array, 95)), float(array.max()))

    def __str__(self) -> str:
        return f"median {self.median:.3f} / p95 {self.p95:.3f} / max {self.max:.3f}"


@dataclass(frozen=True)
class TagAccuracyReport:
    """Result of :func:`evaluate_tag_accuracy`.

    Attributes:
        views: number of views evaluated.
        detected: views where the detector returned a pose.
        position_error_mm: |t_est - t_true| of tag2camera (corner A), mm.
        rotation_error_deg: angle of R_est^T R_true, degrees.
        corner_error_px: largest corner distance per view (when true corners were given), px.
        latency_ms: wall time of each ``detect`` call, ms.
        failures: count of not-found reasons (``NotFoundReason.value``).
    """

    views: int
    detected: int
    position_error_mm: Spread
    rotation_error_deg: Spread
    corner_error_px: Spread
    latency_ms: Spread
    failures: dict[str, int] = field(default_factory=dict)

    @property
    def detection_rate(self) -> float:
        """Fraction of views with a pose."""
        return self.detected / self.views if self.views else 0.0

    def meets(self, max_position_error_mm: float = 1.0, max_rotation_error_deg: float = 0.5) -> bool:
        """True when every view was detected and the worst errors are within the limits."""
        return (self.detected == self.views and self.position_error_mm.max <= max_position_error_mm
                and self.rotation_error_deg.max <= max_rotation_error_deg)

    def summary(self) -> str:
        """A few human-readable lines."""
        lines = [
            f"detected {self.detected}/{self.views}" + (f" (failures: {self.failures})" if self.failures else ""),
            f"position error mm: {self.position_error_mm}",
            f"rotation error deg: {self.rotation_error_deg}",
            f"corner error px: {self.corner_error_px}",
            f"latency ms: {self.latency_ms}",
        ]
        return "\n".join(lines)


def evaluate_tag_accuracy(
    detector: TagDetector,
    images: Sequence[NDArray],
    truths: Sequence[ArrayLike],
    camera: CameraIntrinsics,
    true_corners_px: Sequence[ArrayLike] | None = None,
    priors: Sequence[ArrayLike | None] | None = None,
) -> TagAccuracyReport:
    """Run ``detector`` on each image and compare with the true poses.

    Args:
        images: frames from ``camera``.
        truths: true ``tag2camera`` per frame, 4x4, metres.
        true_corners_px: true A, B, C, D per frame, shape (4, 2) each, px (optional).
        priors: predicted ``tag2camera`` per frame for the region of interest (optional; None
            entries search the whole frame).
    """
    if len(images) != len(truths):
        raise InvalidInput(f"evaluate_tag_accuracy: {len(images)} images but {len(truths)} truths")
    position_mm: list[float] = []
    rotation_deg: list[float] = []
    corner_px: list[float] = []
    latency_ms: list[float] = []
    failures: Counter[str] = Counter()
    for index, (image, truth) in enumerate(zip(images, truths)):
        prior = priors[index] if priors is not None else None
        start = time.perf_counter()
        try:
            detection = detector.detect(image, camera, predicted_tag2camera=prior)
        except TagNotFound as error:
            latency_ms.append((time.perf_counter() - start) * 1000.0)
            failures[error.reason.value] += 1
            continue
        latency_ms.append((time.perf_counter() - start) * 1000.0)
        translation_m, angle_deg = pose_error(detection.tag2camera, np.asarray(truth, dtype=np.float64))
        position_mm.append(translation_m * 1000.0)
        rotation_deg.append(angle_deg)
        if true_corners_px is not None:
            delta = detection.corners_px - np.asarray(true_corners_px[index], dtype=np.float64).reshape(4, 2)
            corner_px.append(float(np.max(np.linalg.norm(delta, axis=1))))
    return TagAccuracyReport(
        views=len(images),
        detected=len(position_mm),
        position_error_mm=Spread.of(position_mm),
        rotation_error_deg=Spread.of(rotation_deg),
        corner_error_px=Spread.of(corner_px),
        latency_ms=Spread.of(latency_ms),
        failures=dict(failures),
    )

"""The one exception family of :mod:`perception`.

Every error raised on purpose by this package derives from :class:`PerceptionError`, so a
caller can catch the family with one clause and still tell the cases apart:

- :class:`TagNotFound`: a detector looked and did not find the tag (carries ``reason``).
- :class:`CalibrationError`: a calibration could not be computed (too few views, degenerate
  motion); :class:`BoardNotFound` when no image shows the board as described.
- :class:`ModelFileError`: a contact-classifier model file is missing, unreadable or holds
  types that are not on the trusted list.
- :class:`FileFormatError`: a calibration / poses / data file is malformed; the message names
  the file and the field (and the line when known).
- :class:`DetectorUnavailable`: the requested feature detector is not in this OpenCV build.
- :class:`InvalidInput`: an argument (image, array, option) has the wrong shape or value.

Messages say what was expected, what came, and where.
"""

from __future__ import annotations

import enum


class PerceptionError(Exception):
    """Base class of every error raised on purpose by :mod:`perception`."""


class NotFoundReason(enum.Enum):
    """Why a tag detector returned no pose."""

    NO_FEATURES = "no_features"  #: the image (or ROI) has too few keypoints
    TOO_FEW_MATCHES = "too_few_matches"  #: fewer ratio-test matches than required
    TOO_FEW_INLIERS = "too_few_inliers"  #: RANSAC kept fewer inliers than required
    DEGENERATE_HOMOGRAPHY = "degenerate_homography"  #: folded, flipped or implausible quad
    REFINEMENT_FAILED = "refinement_failed"  #: photometric sub-pixel refinement did not converge
    UNCERTAIN_POSE = "uncertain_pose"  #: unrefined pose with a too large predicted rotation error
    REPROJECTION_ERROR = "reprojection_error"  #: pose does not explain the corners well enough
    NO_MARKER = "no_marker"  #: ArUco: no marker with the wanted id in the image
    OUTSIDE_IMAGE = "outside_image"  #: the predicted region of interest misses the image


class TagNotFound(PerceptionError):
    """The tag was not found; ``reason`` says why, ``detail`` gives the numbers.

    Attributes:
        reason: one :class:`NotFoundReason`.
        detail: a human-readable sentence with the measured figure and the threshold.
    """

    def __init__(self, reason: NotFoundReason, detail: str) -> None:
        super().__init__(f"tag not found ({reason.value}): {detail}")
        self.reason = reason
        self.detail = detail

    def __reduce__(self) -> tuple[type[TagNotFound], tuple[NotFoundReason, str]]:
        """Pickled with its reason and detail (it may cross a process boundary)."""
        return (type(self), (self.reason, self.detail))


class CalibrationError(PerceptionError):
    """A camera or hand-eye calibration could not be computed from the given data."""


class BoardNotFound(CalibrationError):
    """No calibration image shows the chessboard as described (usually a wrong board size)."""


class ModelFileError(PerceptionError):
    """A model file is missing, unreadable, of the wrong kind, or holds untrusted types."""


class FileFormatError(PerceptionError):
    """A data file is malformed; the message names the file, the field and the line."""


class DetectorUnavailable(PerceptionError):
    """The requested feature detector is not available in the installed OpenCV build."""


class InvalidInput(PerceptionError):
    """An argument has the wrong type, shape or value."""

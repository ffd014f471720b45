"""Drawing a detection onto an image (for ``locate-tag --annotate`` and debugging)."""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from perception.camera import CameraIntrinsics
from perception.tag.types import TagDetection


def annotate_detection(image: NDArray[np.uint8], detection: TagDetection, camera: CameraIntrinsics,
                       axis_length_m: float = 0.01) -> NDArray[np.uint8]:
    """A BGR copy of ``image`` with the corner quad (A..D labelled), the tag axes (x red, y green,
    z blue, ``axis_length_m`` long, drawn at corner A) and a one-line summary."""
    if image.ndim == 2:
        canvas = np.asarray(cv2.cvtColor(image, cv2.COLOR_GRAY2BGR), dtype=np.uint8)
    else:
        canvas = image[:, :, :3].copy()
    corners = detection.corners_px.astype(np.float32)
    cv2.polylines(canvas, [np.round(corners * 16).astype(np.int32)], True, (0, 255, 255), 1, cv2.LINE_AA, shift=4)
    for label, corner in zip("ABCD", corners):
        cv2.circle(canvas, (round(float(corner[0])), round(float(corner[1]))), 3, (0, 0, 255), -1, cv2.LINE_AA)
        cv2.putText(canvas, label, (int(corner[0]) + 4, int(corner[1]) - 4), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (0, 0, 255), 1, cv2.LINE_AA)
    rvec, _ = cv2.Rodrigues(detection.tag2camera[:3, :3])
    cv2.drawFrameAxes(canvas, camera.camera_matrix_px, camera.dist_coeffs, rvec, detection.tag2camera[:3, 3],
                      axis_length_m, 2)
    t_mm = detection.tag2camera[:3, 3] * 1000.0
    text = (f"{detection.detector}: t = ({t_mm[0]:.1f}, {t_mm[1]:.1f}, {t_mm[2]:.1f}) mm, "
            f"inliers {detection.inlier_count}, reproj {detection.reprojection_error_px:.2f} px")
    cv2.putText(canvas, text, (8, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(canvas, text, (8, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return canvas

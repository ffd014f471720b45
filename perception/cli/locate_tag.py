"""``chargehand locate-tag``: find the tag in one image and print its corners, pose and quality."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import cv2

from perception.calibration.files import load_intrinsics
from perception.camera import CameraIntrinsics
from perception.cli.common import EXIT_FAILED, EXIT_INVALID, EXIT_OK, PerceptionCommand
from perception.errors import InvalidInput, TagNotFound
from perception.geometry import rotvec_translation_from_matrix
from perception.images import load_image, load_template
from perception.tag.annotate import annotate_detection
from perception.tag.aruco import ArucoTagDetector
from perception.tag.detector import FeatureTagDetector
from perception.tag.port import cover_tilt
from perception.tag.types import TagDetection, TagGeometry

DETECTORS = ("sift", "orb", "akaze", "aruco")


class LocateTagCommand(PerceptionCommand):
    """Locate a tag by template matching (or an ArUco marker) and solve its pose."""

    name = "locate-tag"
    help = "find the charging-port tag in an image: corners, pose (tag2camera) and quality"
    description = (
        "Find the tag in IMAGE by matching TEMPLATE (SIFT by default; ORB, AKAZE if available, or an\n"
        "ArUco marker), refine it to sub-pixel and solve tag2camera (metres) with the intrinsics.\n"
        "Tag frame: origin at corner A (template top-left), x along AB, y along AD.\n\n"
        "examples:\n"
        "  chargehand locate-tag --template tag.png --image frame.png --intrinsics K.yaml\n"
        "  chargehand locate-tag --template tag.png --image frame.png --intrinsics K.yaml --json\n"
        "  chargehand locate-tag --template tag.png --image frame.png --intrinsics K.yaml \\\n"
        "      --tag-size-mm 34x24 --detector orb --annotate located.png\n"
        "  chargehand locate-tag --detector aruco --marker-id 7 --tag-size-mm 19.2x19.2 \\\n"
        "      --image frame.png --intrinsics K.yaml\n\n"
        "exit codes: 0 found, 1 tag not found (the reason is printed), 2 invalid input"
    )

    def configure(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--template", type=Path, help="template image of the tag (not for --detector aruco)")
        parser.add_argument("--image", type=Path, required=True, help="image to search")
        parser.add_argument("--intrinsics", type=Path, required=True, help="camera intrinsics YAML (calibrate camera)")
        parser.add_argument("--tag-size-mm", default="34x24", help="tag WIDTHxHEIGHT in mm, AB x AD (default 34x24)")
        parser.add_argument("--detector", default="sift", help=f"one of {', '.join(DETECTORS)} (default sift)")
        parser.add_argument("--marker-id", type=int, default=None, help="ArUco id to accept (default: the first found)")
        parser.add_argument("--aruco-dictionary", default="DICT_4X4_50", help="ArUco dictionary (default DICT_4X4_50)")
        parser.add_argument("--roi", default=None, help="search box x0,y0,x1,y1 in pixels (default: whole image)")
        parser.add_argument("--oblique", action="store_true",
                            help="also match simulated oblique views of the template (for views > ~30 deg; slower)")
        parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")
        parser.add_argument("--annotate", type=Path, default=None, help="write the image with the detection drawn")

    def execute(self, args: argparse.Namespace) -> int:
        detector_name = str(args.detector).lower()
        if detector_name not in DETECTORS:
            raise InvalidInput(f"--detector: expected one of {', '.join(DETECTORS)}, got {args.detector!r}")
        geometry = TagGeometry.parse(args.tag_size_mm)
        camera = load_intrinsics(args.intrinsics)
        image = load_image(args.image, grey=False)
        roi = _parse_roi(args.roi) if args.roi else None
        detector: Any
        if detector_name == "aruco":
            if abs(geometry.width_mm - geometry.height_mm) > 1e-9:
                raise InvalidInput(f"--tag-size-mm: an ArUco marker is square (side x side mm), "
                                   f"got {args.tag_size_mm!r}")
            detector = ArucoTagDetector(geometry.width_mm, args.marker_id, args.aruco_dictionary)
        else:
            if args.template is None:
                raise InvalidInput(f"--template is required with --detector {detector_name}")
            tilts = (2.0**0.5,) if args.oblique else ()
            detector = FeatureTagDetector(load_template(args.template), geometry, detector_name, affine_tilts=tilts)
        try:
            detection = detector.detect(image, camera, roi_px=roi)
        except TagNotFound as error:
            if args.json:
                print(json.dumps({"found": False, "reason": error.reason.value, "detail": error.detail}), file=self.out)
            self.fail(f"{args.image}: {error}")
            return EXIT_FAILED
        if args.annotate is not None:
            if not cv2.imwrite(str(args.annotate), annotate_detection(image, detection, camera)):
                self.fail(f"invalid input: {args.annotate}: cannot write the annotated image "
                          "(unknown suffix or folder)")
                return EXIT_INVALID
        report = detection_report(detection, camera)
        print(json.dumps(report, indent=2) if args.json else format_report(report), file=self.out)
        return EXIT_OK


def _parse_roi(text: str) -> tuple[float, float, float, float]:
    try:
        x0, y0, x1, y1 = (float(part) for part in text.split(","))
    except ValueError:
        raise InvalidInput(f"--roi: expected x0,y0,x1,y1 in pixels, got {text!r}") from None
    if not (x1 > x0 and y1 > y0):
        raise InvalidInput(f"--roi: expected x1 > x0 and y1 > y0, got {text!r}")
    return (x0, y0, x1, y1)


def detection_report(detection: TagDetection, camera: CameraIntrinsics) -> dict[str, Any]:
    """The JSON-ready description of a detection printed by the command."""
    rotvec, translation = rotvec_translation_from_matrix(detection.tag2camera)
    tilt = cover_tilt(detection.tag2camera, [0.0, 0.0, -1.0])
    match = detection.match
    return {
        "found": True,
        "detector": detection.detector,
        "corners_px": {label: [round(float(v), 3) for v in corner]
                       for label, corner in zip("ABCD", detection.corners_px)},
        "tag2camera": [[round(float(v), 9) for v in row] for row in detection.tag2camera],
        "translation_mm": [round(float(v) * 1000.0, 3) for v in translation],
        "rotvec_rad": [round(float(v), 6) for v in rotvec],
        "distance_mm": round(detection.distance_m * 1000.0, 3),
        "view_obliqueness_deg": round(tilt.angle_deg, 3),
        "quality": {
            "inliers": detection.inlier_count,
            "matches": match.match_count if match is not None else None,
            "reprojection_error_px": round(detection.reprojection_error_px, 4),
            "refined": match.refined if match is not None else None,
            "ecc_correlation": (round(match.ecc_correlation, 4)
                                if match is not None and match.ecc_correlation is not None else None),
            "ippe_disagreement_deg": round(detection.ippe_disagreement_deg, 4),
            "rotation_std_deg_bound": round(detection.rotation_std_deg, 4),
        },
        "marker_id": detection.marker_id,
    }


def format_report(report: dict[str, Any]) -> str:
    """Human-readable lines of :func:`detection_report`."""
    lines = [f"tag found ({report['detector']})"]
    lines += [f"  corner {label}: ({xy[0]:.2f}, {xy[1]:.2f}) px" for label, xy in report["corners_px"].items()]
    t = report["translation_mm"]
    r = report["rotvec_rad"]
    lines.append(f"  tag2camera translation: ({t[0]:.2f}, {t[1]:.2f}, {t[2]:.2f}) mm, "
                 f"distance {report['distance_mm']:.1f} mm")
    lines.append(f"  tag2camera rotation vector: ({r[0]:.5f}, {r[1]:.5f}, {r[2]:.5f}) rad; "
                 f"view obliqueness {report['view_obliqueness_deg']:.2f} deg")
    lines.append("  tag2camera (4x4, m):")
    lines += ["    " + "  ".join(f"{v: .6f}" for v in row) for row in report["tag2camera"]]
    q = report["quality"]
    lines.append(f"  quality: {q['inliers']} inliers, reprojection error {q['reprojection_error_px']:.3f} px, "
                 f"refined {q['refined']}, IPPE disagreement {q['ippe_disagreement_deg']:.3f} deg")
    return "\n".join(lines)


__all__ = ["LocateTagCommand", "detection_report", "format_report"]

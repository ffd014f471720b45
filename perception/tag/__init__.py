"""Tag localisation: feature-template and ArUco detectors, pose, port and cover tilt."""

from perception.tag.aruco import ArucoTagDetector
from perception.tag.detector import FeatureTagDetector
from perception.tag.evaluation import Spread, TagAccuracyReport, evaluate_tag_accuracy
from perception.tag.features import FEATURE_DETECTORS, akaze_available
from perception.tag.port import CoverTilt, PortEstimate, cover_tilt, locate_port, tag2base_from_camera
from perception.tag.roi import roi_from_prediction
from perception.tag.types import TagDetection, TagGeometry, TemplateMatch

__all__ = [
    "FEATURE_DETECTORS",
    "ArucoTagDetector",
    "CoverTilt",
    "FeatureTagDetector",
    "PortEstimate",
    "Spread",
    "TagAccuracyReport",
    "TagDetection",
    "TagGeometry",
    "TemplateMatch",
    "akaze_available",
    "cover_tilt",
    "evaluate_tag_accuracy",
    "locate_port",
    "roi_from_prediction",
    "tag2base_from_camera",
]

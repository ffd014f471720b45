"""Perception: tag localisation, camera and hand-eye calibration, contact classifier.

Subpackages: :mod:`perception.tag` (feature and ArUco tag detectors, pose, port, tilt,
evaluation), :mod:`perception.calibration` (intrinsics, eye-in-hand, files),
:mod:`perception.contact` (the insertion gate), :mod:`perception.cli` (commands). Errors:
:mod:`perception.errors`. See docs/perception.md.

This package imports nothing else of chargehand's.
"""

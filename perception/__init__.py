"""Perception: tag localisation, camera and hand-eye calibration, contact classifier.

This package imports nothing else of chargehand's.
"""

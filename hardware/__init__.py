"""Robot hardware layer: one interface (``hardware.interface.Robot``), several backends.

This package imports nothing else of chargehand's.
"""

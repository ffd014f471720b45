"""The base exception of the hardware layer (this package imports nothing of chargehand's)."""


class HardwareError(Exception):
    """Base of every error raised by ``hardware``: refused commands, faults, bad settings."""


class HardwareFault(HardwareError):
    """The robot cannot go on: connection lost, emergency stop, simulation failure."""

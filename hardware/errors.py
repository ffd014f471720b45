"""The exceptions of the hardware layer (this package imports nothing of chargehand's).

One base, :class:`HardwareError`; refused commands raise :class:`LimitViolation`, faults
:class:`HardwareFault`, bad settings or missing assets :class:`ConfigError`.
``hardware.interface.LimitViolation`` is the same class (re-exported there).
"""


class HardwareError(Exception):
    """Base of every error raised by ``hardware``: refused commands, faults, bad settings."""


class LimitViolation(HardwareError):
    """A command was refused because it breaks a safety limit (nothing moved)."""


class HardwareFault(HardwareError):
    """The robot cannot go on: connection lost, emergency stop, simulation failure."""


class ConfigError(HardwareError):
    """A setting or an asset the hardware layer needs is wrong or missing."""


class UnreachableError(LimitViolation):
    """Inverse kinematics found no joint solution for a requested pose (nothing moved)."""

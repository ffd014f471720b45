"""Where the driver's wrench comes from, and the interface of an external F/T sensor.

- ``tcp_force``: the controller's ``actual_TCP_force`` (e-Series built-in sensor; payload
  compensated, at the TCP, base orientation), zeroed on the controller by ``zero_ftsensor()``.
- ``raw_wrench``: ``ft_raw_wrench`` (PolyScope 5.9+), tared by the driver.
- ``external``: a sensor the PC reads itself (e.g. an ATI or a HEX-70 on a CB3), through an
  object implementing :class:`ExternalFtSensor`, installed as a plugin (entry point group
  ``chargehand.ft_sensors``). The driver tares it and checks the force guard and the force
  limits on its readings, in the link thread, at the controller rate.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from hardware.transforms import FloatArray

FT_SOURCES = ("tcp_force", "raw_wrench", "external")


@runtime_checkable
class ExternalFtSensor(Protocol):
    """An F/T sensor read by the PC. Must be thread-safe (read from the link thread)."""

    def start(self) -> None:
        """Open the sensor. Blocks at most a few seconds; raises on failure."""

    def read(self) -> tuple[float, FloatArray]:
        """The newest reading: (PC monotonic time of the sample, s; wrench (6,) the environment
        exerts on the tool, in the TCP frame, torque about the TCP, N and N m). Non-blocking."""

    def close(self) -> None:
        """Release the sensor. Idempotent."""

"""Settings of the UR driver (plain data; the ``ur`` backend builds it from its validated
pydantic settings)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hardware.transforms import FloatArray, translation


@dataclass(frozen=True)
class UrConfig:
    """How to reach and drive one controller.

    Attributes:
        host: the controller's IPv4 address; the driver talks to no other host.
        rtde_port, dashboard_port, primary_port, secondary_port: controller ports.
        reverse_port: the PC port the control script connects back to (0: any free port).
        pc_address: the PC's address as the controller sees it (None: the local address of
            the route to ``host``).
        receive_timeout_ms: the script brakes when no frame arrives for this long, ms.
        connect_timeout_s: bound of every step of ``connect()``, s.
        max_missed_periods: more missing RTDE periods than this is a fault.
        frequency_hz: RTDE rate; None: the controller's (500 Hz e-Series, 125 Hz CB3).
        speed_scale: every commanded speed and acceleration is multiplied by this (first runs).
        tcp2flange: the TCP in the flange frame (4, 4), set on the controller at connect.
        payload_kg, payload_cog_m: the payload set on the controller at connect.
        ft_source: ``tcp_force`` | ``raw_wrench`` | ``external`` (see :mod:`hardware.ur.ft`).
        kinematics_tolerance_m: the model's TCP must match the controller's within this.
        robot_model: the arm's kinematic model, ``ur5`` (CB3) or ``ur5e`` (e-Series); checked
            against the controller's TCP at connect.
        connect_attempts, backoff_s: connection attempts (1 = no retry) and the first backoff.
        rt_priority: SCHED_FIFO priority of the link thread (0: normal scheduling).
    """

    host: str
    rtde_port: int = 30004
    dashboard_port: int = 29999
    primary_port: int = 30001
    secondary_port: int = 30002
    reverse_port: int = 50002
    pc_address: str | None = None
    receive_timeout_ms: int = 20
    connect_timeout_s: float = 5.0
    max_missed_periods: int = 3
    frequency_hz: float | None = None
    speed_scale: float = 1.0
    tcp2flange: FloatArray = field(default_factory=lambda: translation(z_m=0.23))
    payload_kg: float = 1.0
    payload_cog_m: tuple[float, float, float] = (0.0, 0.0, 0.1)
    ft_source: str = "tcp_force"
    kinematics_tolerance_m: float = 0.005
    robot_model: str = "ur5"
    connect_attempts: int = 1
    backoff_s: float = 0.5
    rt_priority: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "tcp2flange", np.asarray(self.tcp2flange, float))

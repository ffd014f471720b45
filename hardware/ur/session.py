"""Connecting to a controller: the checks, the streams and the control script.

``connect()`` runs, each step bounded by ``connect_timeout_s``: resolve the host once (every
connection then goes to that address only) -> dashboard (power, brakes, remote control,
safety: it says exactly what is missing) -> RTDE (version check, recipe at the controller
rate, in the link process) -> primary messages -> the link process listens for the control
script -> the script is sent over 30002 -> it connects back (from the controller's address
only) -> it runs.
"""

from __future__ import annotations

import ipaddress
import socket
import threading
import time
from collections.abc import Callable
from typing import Any

from hardware.errors import ConfigError, HardwareFault
from hardware.ur import rtde_types as rt
from hardware.ur.config import UrConfig
from hardware.ur.dashboard import DashboardClient
from hardware.ur.link import Link, LinkSpec, Sample, recipe
from hardware.ur.rtde_client import ControllerVersion, RtdeClient
from hardware.ur.script import render
from hardware.ur.secondary import MessageReader, send_script


def resolve_ipv4(host: str) -> str:
    """The controller's IPv4 address (a literal, or one DNS lookup at connect)."""
    try:
        return str(ipaddress.IPv4Address(host))
    except ValueError:
        pass
    try:
        return socket.gethostbyname(host)
    except OSError as exc:
        raise ConfigError(f"robot.settings.ur.host: cannot resolve '{host}': {exc}") from None


def local_address_towards(ip: str) -> str:
    """The PC's address on the route to ``ip`` (a UDP 'connect' sends nothing)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.connect((ip, 9))
        return str(s.getsockname()[0])


class Session:
    """The connections to one controller. ``hook(sample)`` is the robot's per-package hook."""

    def __init__(self, config: UrConfig, hook: Callable[[Sample], bytes | None], on_fault: Callable[[str], None],
                 stop_decel_mps2: float) -> None:
        self.config = config
        self._hook, self._on_fault = hook, on_fault
        self.stop_decel_mps2 = stop_decel_mps2
        self.ip = ""
        self.version: ControllerVersion | None = None
        self.frequency_hz = 500.0
        self.dashboard: DashboardClient | None = None
        self.messages: MessageReader | None = None
        self.link: Link | None = None
        self.pc_address = ""
        self.script_expected = False
        self._running_seen = threading.Event()
        self._dash_lock = threading.Lock()

    @property
    def period_s(self) -> float:
        return 1.0 / self.frequency_hz

    def connect(self, kinematics: Any) -> None:
        delay = self.config.backoff_s
        for attempt in range(1, self.config.connect_attempts + 1):
            try:
                self._connect_once()
                return
            except HardwareFault as exc:
                self.close()
                not_ready = "not ready" in str(exc)
                if attempt == self.config.connect_attempts or not_ready:
                    raise
                time.sleep(delay)
                delay *= 2

    def _connect_once(self) -> None:
        c = self.config
        self.ip = resolve_ipv4(c.host)
        t = c.connect_timeout_s
        self.dashboard = DashboardClient(self.ip, c.dashboard_port, t)
        self.dashboard.connect()
        probe = RtdeClient(self.ip, c.rtde_port, t)
        try:
            self.version = v = probe.connect()
        finally:
            probe.close()
        if not (v.at_least(5, 9) or (not v.e_series and v.at_least(3, 14))):
            raise ConfigError(f"controller software {v}: the ur backend needs CB3 3.14+ or e-Series 5.9+")
        missing = self.dashboard.readiness(v.e_series)
        if missing:
            raise HardwareFault(f"the controller at {self.ip} is not ready: " + "; ".join(missing))
        native = 500.0 if v.e_series else 125.0
        self.frequency_hz = min(c.frequency_hz or native, native)
        if c.ft_source == "raw_wrench" and not v.at_least(5, 9):
            raise ConfigError(f"ft_source raw_wrench needs ft_raw_wrench (PolyScope 5.9+), controller {v}")
        outputs = recipe(c.ft_source == "raw_wrench")
        self.messages = MessageReader(self.ip, c.primary_port, t)
        self.pc_address = c.pc_address or local_address_towards(self.ip)
        spec = LinkSpec(self.ip, c.rtde_port, self.frequency_hz, outputs, self.pc_address, c.reverse_port,
                        c.max_missed_periods, t, c.receive_timeout_ms, self.stop_decel_mps2, c.rt_priority)
        self.link = Link(spec, self._sample, self._on_fault)
        self.link.start()
        self.restart_script()

    def _sample(self, s: Sample) -> bytes | None:
        if s.robot_bits & (1 << rt.ROBOT_BIT_PROGRAM_RUNNING) and self.link is not None \
                and self.link.command_sock is not None:
            self._running_seen.set()
        return self._hook(s)

    def restart_script(self) -> None:
        """Send the control script and wait until it connected back and runs."""
        assert self.link is not None
        c = self.config
        self.script_expected = False
        self._running_seen.clear()
        self.link.attach(True)
        port = self.link.reverse_port
        send_script(self.ip, c.secondary_port, render(self.pc_address, port, c.connect_timeout_s),
                    c.connect_timeout_s)
        deadline = time.monotonic() + c.connect_timeout_s
        if not self.link.attached.wait(c.connect_timeout_s):
            last = self.last_messages()
            why = f" (link: {self.link.fault})" if self.link.fault else ""
            raise HardwareFault(f"the control script did not connect back to {self.pc_address}:{port} within "
                                f"{c.connect_timeout_s:g} s{why}{': ' + last if last else ''}")
        if not self._running_seen.wait(max(0.1, deadline - time.monotonic())):
            why = f" (link: {self.link.fault})" if self.link.fault else ""
            raise HardwareFault(f"the control script connected but the controller does not report it running{why}")
        self.script_expected = True

    def dashboard_call(self, name: str) -> Any:
        if self.dashboard is None:
            raise HardwareFault("dashboard: not connected")
        with self._dash_lock:
            return getattr(self.dashboard, name)()

    def last_messages(self, n: int = 3) -> str:
        if self.messages is None:
            return ""
        items = [text for kind, text in list(self.messages.messages)[-n:] if kind != "key"]
        return " | ".join(items)

    def close(self) -> None:
        if self.link is not None:
            self.link.close()
            self.link = None
        if self.messages is not None:
            self.messages.close()
            self.messages = None
        if self.dashboard is not None:
            self.dashboard.close()
            self.dashboard = None

"""Dashboard client (port 29999): a fixed set of commands, each a method, each with a timeout.

No method takes text: what goes on the wire is one of the command strings below.
:meth:`DashboardClient.readiness` says exactly what keeps a controller from accepting the
control script (power, brakes, remote control, safety).
"""

from __future__ import annotations

import socket
import time

from hardware.errors import HardwareFault

DASHBOARD_PORT = 29999
BANNER_PREFIX = "Connected: Universal Robots Dashboard Server"
UNLOCK_REFUSED_PREFIX = "Cannot unlock protective stop"


class DashboardClient:
    """One dashboard connection to ``host:port``."""

    def __init__(self, host: str, port: int = DASHBOARD_PORT, timeout_s: float = 2.0) -> None:
        self.host, self.port, self.timeout_s = host, port, timeout_s
        self.sock: socket.socket | None = None
        self._buf = b""
        self.log: list[tuple[str, str]] = []

    def connect(self) -> None:
        try:
            self.sock = socket.create_connection((self.host, self.port), timeout=self.timeout_s)
        except OSError as exc:
            raise HardwareFault(f"dashboard: cannot connect to {self.host}:{self.port}: {exc}") from None
        banner = self._line()
        if not banner.startswith(BANNER_PREFIX):
            raise HardwareFault(f"dashboard: unexpected banner {banner!r}")

    def close(self) -> None:
        if self.sock is not None:
            try:
                self.sock.close()
            except OSError:
                pass
            self.sock = None

    # ------------------------------------------------------------------ commands
    def power_on(self) -> str:
        return self._command("power on")

    def brake_release(self) -> str:
        return self._command("brake release")

    def unlock_protective_stop(self) -> tuple[bool, str]:
        """(unlocked, reply): refused during the first 5 s after the stop."""
        reply = self._command("unlock protective stop")
        return not reply.startswith(UNLOCK_REFUSED_PREFIX) and "releasing" in reply.lower(), reply

    def close_safety_popup(self) -> str:
        return self._command("close safety popup")

    def stop_program(self) -> str:
        return self._command("stop")

    def robot_mode(self) -> str:
        """E.g. ``RUNNING``, ``IDLE``, ``POWER_OFF``."""
        return self._value("robotmode", "Robotmode:")

    def safety_status(self) -> str:
        """E.g. ``NORMAL``, ``PROTECTIVE_STOP``, ``ROBOT_EMERGENCY_STOP``."""
        return self._value("safetystatus", "Safetystatus:")

    def program_state(self) -> str:
        return self._command("programState")

    def is_in_remote_control(self) -> bool:
        return self._command("is in remote control").strip().lower() == "true"

    def polyscope_version(self) -> str:
        return self._command("PolyscopeVersion")

    def readiness(self, e_series: bool) -> list[str]:
        """What is missing before the control script can run, as instructions; [] if ready."""
        missing = []
        mode = self.robot_mode()
        safety = self.safety_status()
        if safety not in ("NORMAL", "REDUCED"):
            missing.append(f"safety status is {safety}: clear it on the teach pendant (or after a protective "
                           "stop: wait 5 s, inspect the cause, unlock)")
        if mode in ("POWER_OFF", "DISCONNECTED", "CONFIRM_SAFETY", "BOOTING", "NO_CONTROLLER"):
            missing.append(f"the robot is not powered (robot mode {mode}): power it on")
        if mode not in ("RUNNING",):
            missing.append(f"the brakes are not released (robot mode {mode}): release them")
        if e_series and not self.is_in_remote_control():
            missing.append("the controller is in local control: switch the teach pendant to Remote Control")
        return missing

    # ------------------------------------------------------------------ wire
    def _value(self, command: str, prefix: str) -> str:
        reply = self._command(command)
        return reply[len(prefix):].strip() if reply.startswith(prefix) else reply.strip()

    def _command(self, command: str) -> str:
        if self.sock is None:
            raise HardwareFault("dashboard: not connected")
        try:
            self.sock.sendall(command.encode("ascii") + b"\n")
        except OSError as exc:
            raise HardwareFault(f"dashboard: send failed: {exc}") from None
        reply = self._line()
        self.log.append((command, reply))
        return reply

    def _line(self) -> str:
        assert self.sock is not None
        deadline = time.monotonic() + self.timeout_s
        while b"\n" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise HardwareFault(f"dashboard: no reply within {self.timeout_s:g} s")
            self.sock.settimeout(left)
            try:
                chunk = self.sock.recv(4096)
            except TimeoutError:
                continue
            except OSError as exc:
                raise HardwareFault(f"dashboard: connection error: {exc}") from None
            if not chunk:
                raise HardwareFault("dashboard: the controller closed the connection")
            self._buf += chunk
        line, self._buf = self._buf.split(b"\n", 1)
        return line.decode("utf-8", "replace").strip()

"""The emulator's dashboard server (port 29999): one line in, one line out, with the reply
strings of a PolyScope 5 controller."""

from __future__ import annotations

from hardware.ur import rtde_types as rt
from hardware.ur.emulator.controller import EmulatedController
from hardware.ur.emulator.net import Client, Server

BANNER = "Connected: Universal Robots Dashboard Server"
DASHBOARD_PORT = 29999


class DashboardServer:
    """Dashboard commands acting on one controller."""

    def __init__(self, ctl: EmulatedController, host: str, port: int = DASHBOARD_PORT) -> None:
        self.ctl = ctl
        self.server = Server("dashboard", host, port, self._handle)
        self.port = self.server.port

    def start(self) -> None:
        self.server.start()

    def close(self) -> None:
        self.server.close()

    def _handle(self, client: Client) -> None:
        client.send((BANNER + "\n").encode())
        buf = b""
        while not client.closed:
            try:
                chunk = client.sock.recv(4096)
            except TimeoutError:
                continue
            if not chunk:
                return
            buf += chunk
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                reply = self.answer(line.decode("ascii", "replace").strip())
                client.send((reply + "\n").encode())
                if reply == "Disconnected":
                    client.close()
                    return

    def answer(self, command: str) -> str:
        """The reply to one dashboard command."""
        ctl = self.ctl
        cmd = command.strip()
        low = cmd.lower()
        version = ".".join(map(str, ctl.version))
        name = ctl.program_name or "<unnamed>"
        if low == "power on":
            if ctl.estop:
                return "Failed to execute: power on (emergency stop)"
            ctl.power_on()
            return "Powering on"
        if low == "power off":
            ctl.power_off()
            return "Powering off"
        if low == "brake release":
            if not ctl.powered:
                return "Failed to execute: brake release (robot is powered off)"
            ctl.brake_release()
            return "Brake releasing"
        if low == "unlock protective stop":
            refused = ctl.unlock_protective_stop()
            return refused or "Protective stop releasing"
        if low == "close safety popup":
            ctl.popup_open = False
            return "closing safety popup"
        if low == "close popup":
            return "closing popup"
        if low == "stop":
            ctl.stop_program("dashboard stop")
            return "Stopped"
        if low == "pause":
            return "Failed to execute: pause"
        if low == "play":
            return "Failed to execute: play"
        if low == "robotmode":
            return f"Robotmode: {rt.ROBOT_MODE_NAMES[ctl.robot_mode]}"
        if low in ("safetymode", "safetystatus"):
            word = "Safetymode" if low == "safetymode" else "Safetystatus"
            return f"{word}: {rt.SAFETY_MODE_NAMES.get(ctl.safety_mode, 'NORMAL')}"
        if low == "programstate":
            return f"{'PLAYING' if ctl.program_running else 'STOPPED'} {name}"
        if low == "running":
            return f"Program running: {'true' if ctl.program_running else 'false'}"
        if low == "polyscopeversion":
            return f"URSoftware {version} (Dec 01 2021)"
        if low == "version":
            return version
        if low == "is in remote control":
            if ctl.version[0] < 5:
                return "could not understand: 'is in remote control'"
            return "true" if ctl.remote_control else "false"
        if low == "get robot model":
            return "UR5"
        if low == "get serial number":
            return "20235500001"
        if low == "get loaded program":
            return "No program loaded"
        if low == "isprogramsaved":
            return f"true {name}"
        if low == "restart safety":
            return "Restarting safety"
        if low == "quit":
            return "Disconnected"
        return f"could not understand: '{cmd}'"

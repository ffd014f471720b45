"""The control script: a fixed URScript template (``control.urscript``) filled with numbers.

The only substitutions are the PC's address (an IPv4 address, formatted from
:class:`ipaddress.IPv4Address`), the command port and three numbers; each is checked and
formatted here, so no text from a mission or a setting can reach the controller.
"""

from __future__ import annotations

import ipaddress
import math
from importlib.resources import files

from hardware.errors import ConfigError

TEMPLATE_NAME = "control.urscript"
PROGRAM_NAME = "chargehand_control"


def template() -> str:
    """The template text (package data of :mod:`hardware.ur`)."""
    return files("hardware.ur").joinpath(TEMPLATE_NAME).read_text(encoding="ascii")


def _number(name: str, value: float, lo: float, hi: float) -> str:
    v = float(value)
    if not math.isfinite(v) or not lo <= v <= hi:
        raise ConfigError(f"control script: {name} must be in [{lo:g}, {hi:g}], got {value!r}")
    return repr(round(v, 6))


def render(pc_address: str, pc_port: int, first_read_timeout_s: float = 5.0,
           brake_joint_accel_radps2: float = 4.0, guard_brake_accel_mps2: float = 2.5) -> str:
    """The program to send over port 30002: the template with the PC's IPv4 address and
    command port (validated), the first read's timeout (s) and the brake accelerations."""
    try:
        address = ipaddress.IPv4Address(pc_address)
    except (ipaddress.AddressValueError, ValueError) as exc:
        raise ConfigError(f"control script: expected the PC's IPv4 address, got {pc_address!r}") from exc
    if not isinstance(pc_port, int) or not 1 <= pc_port <= 65535:
        raise ConfigError(f"control script: expected a TCP port 1-65535, got {pc_port!r}")
    values = {
        "PC_ADDRESS": str(address),
        "PC_PORT": str(int(pc_port)),
        "FIRST_READ_TIMEOUT_S": _number("first read timeout", first_read_timeout_s, 0.01, 60.0),
        "BRAKE_JOINT_A": _number("brake acceleration", brake_joint_accel_radps2, 0.5, 40.0),
        "GUARD_BRAKE_A": _number("guard brake acceleration", guard_brake_accel_mps2, 0.1, 20.0),
    }
    text = template()
    for key, value in values.items():
        text = text.replace("{{" + key + "}}", value)
    if "{{" in text:
        raise ConfigError("control script: the template has an unfilled placeholder")
    return text

"""Faults of the ``ur`` backend against ``chargehand ur-emulator``: the emulator's fault
switches (RTDE stall, dropped connection, protective stop, emergency stop) thrown through its
control HTTP API ``at_s`` seconds into the run (entry-point group ``chargehand.faults``).

They need ``robot.settings.ur.emulator_control_port`` (the emulator's control port, on a
loopback host): a mission on a real arm, or without that setting, is refused when it is
checked (exit 2, nothing moves). The switch is thrown from a timer thread started when the
fault is armed (it never blocks the run) and cancelled when the backend closes, so a fault can
never hit a later run of the same worker.

    chargehand run missions/ev_charging.yaml --backend ur --host 127.0.0.1 \\
        --set robot.settings.ur.emulator_control_port=8082 --faults ur_protective_stop:at_s=2
"""

from __future__ import annotations

import json
import threading
import urllib.parse
import urllib.request
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from executive.errors import ChargehandError
from executive.faults import FaultRun

CONTROL_TIMEOUT_S = 5.0
"""Bound of one call to the emulator's control API, s."""


class UrFaultParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    at_s: float = Field(1.0, ge=0, le=3600, description="when, s of wall time after the fault is armed (the run's "
                        "start); the default hits the EV mission's first move onto the port axis")


class UrStallParams(UrFaultParams):
    duration_s: float = Field(2.0, gt=0, le=600, description="how long the RTDE stream stays stalled, s (then "
                              "it resumes, for the next run)")


class UrDropParams(UrFaultParams):
    which: Literal["rtde", "reverse", "dashboard", "script", "all"] = Field(
        "rtde", description="which connections the emulator closes")


def control_url(settings: Any) -> str | None:
    """``http://HOST:PORT`` of the emulator's control API from ``robot.settings.ur``, or None."""
    port = getattr(settings, "emulator_control_port", None)
    if settings is None or port is None:
        return None
    return f"http://{settings.host}:{port}"


def throw(url: str, kind: str, **args: Any) -> str:
    """Throw the switch ``kind`` now; returns what the emulator did. Raises ChargehandError."""
    query = urllib.parse.urlencode(args)
    try:
        with urllib.request.urlopen(f"{url}/fault/{kind}" + (f"?{query}" if query else ""),
                                    timeout=CONTROL_TIMEOUT_S) as reply:
            return str(json.loads(reply.read()).get("done", ""))
    except (OSError, ValueError) as exc:
        raise ChargehandError(f"the UR emulator's control API at {url} did not throw '{kind}': {exc}") from None


class _UrFault:
    """One switch of the emulator, thrown ``at_s`` after the fault is armed."""

    name = ""
    kind = ""
    description = ""
    backends: tuple[str, ...] = ("ur",)
    params_model: type[BaseModel] = UrFaultParams

    def overrides(self, params: Any) -> list[str]:
        return []

    def check(self, mission: Any, params: Any) -> str | None:
        if control_url(mission.backend_settings) is None:
            return (f"--faults {self.name}: works only against the UR emulator (chargehand ur-emulator): set "
                    f"robot.settings.ur.emulator_control_port to its control port (default 8082; the host must "
                    f"be a loopback address)")
        return None

    def args(self, params: Any) -> dict[str, Any]:
        return {}

    def apply(self, run: FaultRun, params: Any) -> None:
        url = control_url(run.mission.backend_settings)
        if url is None:
            raise ChargehandError(self.check(run.mission, params) or self.name)
        backend, args, kind = run.backend, self.args(params), self.kind
        fired: list[str] = []

        def fire() -> None:
            try:
                fired.append(f"{self.name} at {params.at_s:g} s: {throw(url, kind, **args)}")
            except ChargehandError as exc:
                fired.append(f"{self.name} at {params.at_s:g} s failed: {exc}")

        timer = threading.Timer(params.at_s, fire)
        timer.daemon = True
        timer.start()
        close, summary = backend.close, backend.summary

        def close_and_cancel() -> None:
            timer.cancel()
            close()

        def summary_with_fault() -> dict[str, Any]:
            return {**summary(), "faults": "; ".join(fired) or f"{self.name}: not thrown (the run ended first)"}

        backend.close, backend.summary = close_and_cancel, summary_with_fault


class UrStall(_UrFault):
    name = "ur_stall"
    kind = "stall"
    description = "the RTDE stream stops (connections stay open): the driver's watchdog faults the run, exit 4"
    params_model = UrStallParams

    def args(self, params: Any) -> dict[str, Any]:
        return {"duration_s": params.duration_s}


class UrDrop(_UrFault):
    name = "ur_drop"
    kind = "drop"
    description = "the emulator closes connections (default RTDE): a lost link, the arm brakes, exit 4"
    params_model = UrDropParams

    def args(self, params: Any) -> dict[str, Any]:
        return {"which": params.which}


class UrProtectiveStop(_UrFault):
    name = "ur_protective_stop"
    kind = "protective_stop"
    description = ("a protective stop (as from a collision): the state fails, the mission's recovery runs after "
                   "UR's 5 s unlock, exit 1")


class UrEstop(_UrFault):
    name = "ur_estop"
    kind = "estop"
    description = "the emergency stop is pressed (latched until released): a hardware fault, exit 4"

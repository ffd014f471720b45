"""Fault switches of the emulator, for tests and dry runs of a driver's fault handling.

=================== ==================================================================
kind                effect
=================== ==================================================================
``stall``           RTDE data packages stop (connections stay open); ``duration_s``
``resume``          RTDE data packages flow again
``drop``            close connections: ``which`` = ``rtde``, ``reverse`` (the control
                    script's socket to the PC), ``dashboard``, ``script`` or ``all``
``protective_stop`` a protective stop (as from a collision)
``estop``           the emergency stop is pressed; ``estop_release`` releases it
``corrupt``         the next RTDE data package of every client is malformed
``latency``         ``ms`` of added latency on every stream and on the command channel
=================== ==================================================================

Each switch can be thrown at once (:meth:`Faults.trigger`, also over the control HTTP API)
or scheduled at a controller time (``--fault KIND@SECONDS`` on the command line).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from hardware.ur.emulator.server import Emulator

KINDS = ("stall", "resume", "drop", "protective_stop", "estop", "estop_release", "corrupt", "latency")


class FaultError(ValueError):
    """An unknown fault or a bad argument."""


@dataclass
class Scheduled:
    kind: str
    at_s: float
    args: dict[str, Any]


def parse_fault(text: str) -> Scheduled:
    """``KIND[@SECONDS][:key=value,...]``, e.g. ``protective_stop@12.5``, ``stall@3:duration_s=0.5``."""
    head, _, rest = text.partition(":")
    kind, _, at = head.partition("@")
    if kind not in KINDS:
        raise FaultError(f"unknown fault '{kind}'; expected one of {', '.join(KINDS)}")
    args: dict[str, Any] = {}
    for item in filter(None, rest.split(",")):
        key, sep, value = item.partition("=")
        if not sep:
            raise FaultError(f"fault argument '{item}': expected key=value")
        args[key] = value
    try:
        at_s = float(at) if at else 0.0
    except ValueError:
        raise FaultError(f"fault time '{at}': expected seconds") from None
    return Scheduled(kind, at_s, args)


class Faults:
    """The switches of one emulator (thread-safe)."""

    def __init__(self, emulator: Emulator) -> None:
        self.emu = emulator
        self.scheduled: list[Scheduled] = []
        self.history: list[str] = []
        self._lock = threading.Lock()
        self._stall_until_s: float | None = None

    def schedule(self, item: Scheduled) -> None:
        with self._lock:
            self.scheduled.append(item)

    def poll(self, time_s: float) -> None:
        """Throw due scheduled switches and end timed stalls (called every cycle)."""
        with self._lock:
            due = [s for s in self.scheduled if s.at_s <= time_s]
            self.scheduled = [s for s in self.scheduled if s.at_s > time_s]
        for s in due:
            self.trigger(s.kind, **s.args)
        if self._stall_until_s is not None and time_s >= self._stall_until_s:
            self._stall_until_s = None
            self.emu.rtde.stalled = False

    def trigger(self, kind: str, **args: Any) -> str:
        """Throw one switch now; returns what it did."""
        emu, ctl = self.emu, self.emu.ctl
        try:
            if kind == "stall":
                emu.rtde.stalled = True
                if "duration_s" in args:
                    self._stall_until_s = ctl.time_s + float(args["duration_s"])
                done = "RTDE stream stalled"
            elif kind == "resume":
                emu.rtde.stalled = False
                done = "RTDE stream resumed"
            elif kind == "drop":
                which = str(args.get("which", "all"))
                n = 0
                if which in ("rtde", "all"):
                    n += emu.rtde.server.drop_all()
                if which in ("dashboard", "all"):
                    n += emu.dashboard.server.drop_all()
                if which in ("script", "all"):
                    n += sum(s.drop_all() for s in (emu.scripts.primary, emu.scripts.secondary, emu.scripts.realtime))
                if which in ("reverse", "all"):
                    with ctl.lock:
                        for sock in ctl.builtins.sockets.values():
                            sock.close()
                            n += 1
                if which not in ("rtde", "dashboard", "script", "reverse", "all"):
                    raise FaultError(f"drop: which must be rtde, reverse, dashboard, script or all, got {which}")
                done = f"dropped {n} connection(s) ({which})"
            elif kind == "protective_stop":
                ctl.protective_stop(str(args.get("reason", "fault switch")))
                done = "protective stop"
            elif kind == "estop":
                ctl.emergency_stop(True)
                done = "emergency stop pressed"
            elif kind == "estop_release":
                ctl.emergency_stop(False)
                done = "emergency stop released"
            elif kind == "corrupt":
                emu.rtde.corrupt_next = True
                done = "next RTDE package corrupted"
            elif kind == "latency":
                ms = float(args.get("ms", 0.0))
                if not 0 <= ms <= 1000:
                    raise FaultError(f"latency: ms must be 0-1000, got {ms}")
                emu.set_latency(ms / 1000.0)
                done = f"latency {ms:g} ms"
            else:
                raise FaultError(f"unknown fault '{kind}'; expected one of {', '.join(KINDS)}")
        except (TypeError, ValueError) as exc:
            if isinstance(exc, FaultError):
                raise
            raise FaultError(f"{kind}: bad argument: {exc}") from None
        self.history.append(f"{ctl.time_s:.3f} s: {done}")
        ctl.log(f"emulator fault switch: {done}", level=2, source="Emulator")
        return done

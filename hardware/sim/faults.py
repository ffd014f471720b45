"""Fault switches of the simulated cell: what goes wrong, when, on the simulated clock.

Each switch acts on one part of the cell during a window ``[start_s, start_s + duration_s)`` of
simulated time (``duration_s = inf``: until the end of the run):

- camera blackout: every frame is black (a cable or exposure failure);
- tag occluded: a grey card (visual only, no collision) hangs in front of the tag;
- F/T dropout: the sensor stops answering; the robot reports a fault (a real driver does);
- F/T stuck: the reading freezes at its value when the window opens;
- F/T spike: a force of ``force_n`` along TCP z is added to the reading (electrical noise);
- cover jammed: the hinge is held shut by ``torque_nm`` (a frozen or broken mechanism);
- cover flops: the hinge's open stop breaks: a spring of ``torque_nm`` pulls the cover shut;
- port moved: the port (with its cover) is moved by ``offset_m`` in base (the car moved);
- plug slipped: the plug creeps in the gripper to ``offset_m`` in the TCP x-y plane over
  ``ramp_s`` (the mount's spring rest position moves; the kinematics do not know).

Sensor faults change what the robot *reports* (``state().wrench_tcp``); the controller's own
protective stop keeps acting on the physical wrench (a UR's safety system does not read the
external F/T sensor either). Every switch appends to :attr:`CellFaults.events` when it opens and
closes, for the run summary. Nothing here blocks; :meth:`CellFaults.update` runs once per
control tick.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hardware.transforms import FloatArray


@dataclass
class Window:
    """One fault switch: ``kind``, its window on the simulated clock (s) and its values."""

    kind: str
    start_s: float = 0.0
    duration_s: float = math.inf
    values: dict[str, Any] = field(default_factory=dict)
    opened: bool = False
    closed: bool = False

    def active(self, time_s: float) -> bool:
        """True inside ``[start_s, start_s + duration_s)``."""
        return self.start_s <= time_s < self.start_s + self.duration_s


KINDS = ("camera_blackout", "tag_occluded", "ft_dropout", "ft_stuck", "ft_spike", "cover_jammed",
         "cover_flops", "port_moved", "plug_slipped")
"""Every switch :class:`CellFaults` knows."""


class CellFaults:
    """The cell's fault switches. The cell calls :meth:`update` each tick (after the physics) and
    passes camera frames and F/T readings through :meth:`image` and :meth:`wrench`.

    Args:
        actions: callbacks the cell provides for the switches that change the world:
            ``occlude(on)``, ``jam(torque_nm or None)``, ``flop(torque_nm or None)``, ``move_port(offset_m (3,))``,
            ``slip(offset_m (2,) or None)``.
    """

    def __init__(self, actions: dict[str, Callable[..., None]]) -> None:
        self.windows: list[Window] = []
        self.events: list[str] = []
        self._actions = actions
        self._stuck: FloatArray | None = None
        self.dropout_since_s: float | None = None

    def add(self, kind: str, start_s: float = 0.0, duration_s: float = math.inf,
            **values: Any) -> Window:
        """Schedule one switch. Raises ValueError for an unknown kind or a bad window."""
        if kind not in KINDS:
            raise ValueError(f"unknown cell fault '{kind}'; expected one of {', '.join(KINDS)}")
        if not (start_s >= 0 and duration_s > 0):
            raise ValueError(f"{kind}: expected start_s >= 0 and duration_s > 0, found {start_s}, {duration_s}")
        window = Window(kind, float(start_s), float(duration_s), dict(values))
        self.windows.append(window)
        return window

    def active(self, kind: str, time_s: float) -> Window | None:
        """The first open window of ``kind`` at ``time_s``, else None."""
        for w in self.windows:
            if w.kind == kind and w.opened and not w.closed:
                return w
        return None

    def update(self, time_s: float) -> None:
        """Open and close windows at ``time_s`` (s), acting on the world where needed."""
        for w in self.windows:
            if w.kind == "plug_slipped" and w.opened and not w.closed:  # a creep, not a jump
                ramp = min(1.0, (time_s - w.start_s) / max(float(w.values.get("ramp_s", 0.5)), 1e-3))
                self._actions["slip"](ramp * np.asarray(w.values["offset_m"], float))
            if not w.opened and w.active(time_s):
                w.opened = True
                self.events.append(f"{w.kind} from {time_s:.2f} s")
                self._switch(w, True)
            elif w.opened and not w.closed and not w.active(time_s):
                w.closed = True
                self.events.append(f"{w.kind} until {time_s:.2f} s")
                self._switch(w, False)

    def _switch(self, w: Window, on: bool) -> None:
        if w.kind == "tag_occluded":
            self._actions["occlude"](on)
        elif w.kind == "cover_jammed":
            self._actions["jam"](float(w.values.get("torque_nm", 50.0)) if on else None)
        elif w.kind == "cover_flops":
            self._actions["flop"](float(w.values.get("torque_nm", 0.3)) if on else None)
        elif w.kind == "port_moved" and on:  # the car does not come back
            self._actions["move_port"](np.asarray(w.values["offset_m"], float))
        elif w.kind == "plug_slipped" and not on:
            self._actions["slip"](None)
        elif w.kind == "ft_stuck" and not on:
            self._stuck = None

    # ------------------------------------------------------------------ sensors
    def image(self, rgb: np.ndarray, time_s: float) -> np.ndarray:
        """The frame the camera delivers: black during a blackout, else ``rgb`` (H, W, 3) uint8."""
        if self.active("camera_blackout", time_s) is not None:
            return np.zeros_like(rgb)
        return rgb

    def wrench(self, measured: FloatArray, time_s: float) -> FloatArray:
        """The F/T reading the robot reports, (6,) N and N m in the TCP frame."""
        out = measured
        if self.active("ft_stuck", time_s) is not None:
            if self._stuck is None:
                self._stuck = measured.copy()
            out = self._stuck.copy()
        spike = self.active("ft_spike", time_s)
        if spike is not None:
            out = out.copy()
            out[2] += float(spike.values.get("force_n", 120.0))
        return out

    def sensor_fault(self, time_s: float) -> str | None:
        """Text of a sensor fault the robot reports (F/T dropout), else None."""
        if self.active("ft_dropout", time_s) is not None:
            if self.dropout_since_s is None:
                self.dropout_since_s = time_s
            return f"F/T sensor dropout: no reading since {self.dropout_since_s:.2f} s (injected fault ft_dropout)"
        return None

"""Recording demonstrations: sample a robot's state every control tick, relative to the hole.

Two sources use it: the scripted demonstrator in simulation (:mod:`skills.pih.teach`) and hand
guiding on a real arm (:func:`record_freedrive`), which needs a robot with the
:class:`hardware.capabilities.Freedrive` capability (the ``ur`` backend's robot provides
``freedrive(on)``: UR ``freedrive_mode()`` / ``end_freedrive_mode()``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from hardware.capabilities import Freedrive
from hardware.interface import RobotState
from hardware.transforms import invert
from skills.pih.demo_file import MAX_ROWS, Demonstration

FloatArray = NDArray[np.float64]


class RecordingError(RuntimeError):
    """A demonstration could not be recorded (no freedrive, too long, nothing recorded)."""


class DemoRecorder:
    """Collects ``(t, tcp2hole, wrench)`` samples; :meth:`demonstration` packs them.

    Args:
        hole2base: the hole pose the samples are expressed against, (4, 4).
        max_samples: refuse to grow beyond this many samples (bounded memory).
    """

    def __init__(self, hole2base: FloatArray, max_samples: int = MAX_ROWS) -> None:
        self.hole2base = np.asarray(hole2base, float)
        self._base2hole = invert(self.hole2base)
        self.max_samples = max_samples
        self._t: list[float] = []
        self._pose: list[FloatArray] = []
        self._wrench: list[FloatArray] = []

    def __len__(self) -> int:
        return len(self._t)

    def sample(self, state: RobotState) -> None:
        """Add one sample from a robot state. Raises RecordingError past ``max_samples``."""
        if len(self._t) >= self.max_samples:
            raise RecordingError(f"more than {self.max_samples} samples: stop the recording sooner")
        self._t.append(float(state.time_s))
        self._pose.append(self._base2hole @ state.tcp2base)
        self._wrench.append(np.asarray(state.wrench_tcp, float).copy())

    def demonstration(self, task: str, peg: str, hole: str, rate_hz: float, source: str = "", command: str = "",
                      extra: dict[str, Any] | None = None) -> Demonstration:
        """The samples as a :class:`Demonstration` (times from 0). RecordingError if too short."""
        if len(self._t) < 10:
            raise RecordingError(f"only {len(self._t)} samples were recorded; a demonstration needs at least 10")
        poses = np.array(self._pose)
        t = np.array(self._t) - self._t[0]
        return Demonstration(t_s=t, position_m=poses[:, :3, 3], q_xyzw=Rotation.from_matrix(poses[:, :3, :3]).as_quat(),
                             wrench=np.array(self._wrench), task=task, peg=peg, hole=hole, rate_hz=rate_hz,
                             hole2base=self.hole2base.copy(), source=source, command=command, extra=extra or {})


def record_freedrive(robot: Any, step: Callable[[float], None], hole2base: FloatArray, rate_hz: float,
                     duration_s: float, should_stop: Callable[[], bool], settle_s: float = 1.0) -> DemoRecorder:
    """Hand-guided recording: tare the F/T sensor while nobody touches the tool, enter freedrive,
    sample every ``1 / rate_hz`` s until ``should_stop()`` or ``duration_s``, leave freedrive.

    ``step(dt_s)`` advances the backend by one period (a real robot's backend exchanges the
    newest state; this function paces it by the wall clock). Freedrive is left and the robot
    stopped whatever happens. Blocks for the recording (at most ``duration_s + settle_s``).
    Raises RecordingError if the robot cannot be hand-guided."""
    guided = robot if isinstance(robot, Freedrive) else None
    if guided is None:
        raise RecordingError(f"{type(robot).__name__} has no freedrive (freedrive(on)); hand guiding needs a "
                             "robot that provides it, e.g. the ur backend")
    period = 1.0 / rate_hz
    recorder = DemoRecorder(hole2base)
    deadline = time.monotonic() + settle_s
    while time.monotonic() < deadline:
        step(period)
        time.sleep(period)
    robot.zero_ft()
    guided.freedrive(True)
    try:
        start = time.monotonic()
        next_t = start
        while time.monotonic() - start < duration_s and not should_stop():
            step(period)
            recorder.sample(robot.state())
            next_t += period
            time.sleep(max(0.0, next_t - time.monotonic()))
    finally:
        try:
            guided.freedrive(False)
        finally:
            robot.stop()
    return recorder

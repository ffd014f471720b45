"""Optional capabilities beyond :class:`hardware.interface.Robot`: a fixed depth camera, hand
guiding (freedrive), camera frames requested without waiting. Not every backend has them, so
they are separate protocols: a skill or a command checks ``isinstance(robot, DepthCamera)`` /
``isinstance(robot, Freedrive)`` / ``isinstance(robot, FrameRequests)``.

Depth convention: ``depth_m[v, u]`` is the distance along the optical axis (the z coordinate in
the OpenCV optical frame: z forward, x right, y down) of the surface seen by pixel ``(u, v)``,
metres; ``NaN`` where the sensor returned nothing (dropouts, out of range).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from hardware.interface import CameraFrame, CameraIntrinsics
from hardware.transforms import FloatArray


@dataclass(frozen=True)
class DepthFrame:
    """One depth image.

    Attributes:
        depth_m: (H, W) float32, metres along the optical axis; NaN where invalid.
        intrinsics: pinhole intrinsics of the depth image (no distortion).
        camera2base: the camera's optical frame in ``base`` as calibrated, (4, 4), metres.
        time_s: backend time of the exposure, s.
    """

    depth_m: NDArray[np.float32]
    intrinsics: CameraIntrinsics
    camera2base: FloatArray
    time_s: float

    @property
    def valid_fraction(self) -> float:
        """Share of pixels with a depth."""
        return float(np.isfinite(self.depth_m).mean())


@runtime_checkable
class DepthCamera(Protocol):
    """A robot (or cell) with a depth camera."""

    def capture_depth(self) -> DepthFrame:
        """Return a depth frame. In simulation this renders now (costs wall time, no simulated
        time); a real sensor returns its newest frame. Blocks for at most one frame period."""
        ...


@runtime_checkable
class Freedrive(Protocol):
    """A robot that can be hand-guided (UR ``freedrive_mode()``): used to record demonstrations.

    While freedrive is on, the arm follows the hands of the person guiding it; motion commands
    are refused; ``state()`` keeps reporting the pose and the wrench.
    """

    def freedrive(self, on: bool) -> None:
        """Enter (True) or leave (False) freedrive (``hardware.ur.robot.UrRobot.freedrive``).
        Non-blocking; idempotent."""
        ...


@runtime_checkable
class PendingFrame(Protocol):
    """A wrist camera frame that was requested: exposed at the request, delivered later."""

    def done(self) -> bool:
        """True when the frame has arrived. Non-blocking."""
        ...

    def result(self, timeout_s: float | None = None) -> CameraFrame:
        """The frame (its ``time_s`` is the backend time of the request); blocks until it
        arrives, at most ``timeout_s`` (None: the backend's own limit). Raises
        :class:`hardware.errors.HardwareFault` when it cannot arrive. Thread-safe; call once."""
        ...


class ReadyFrame:
    """A :class:`PendingFrame` that is already there (a backend that renders or reads at once)."""

    def __init__(self, frame: CameraFrame) -> None:
        self._frame = frame

    def done(self) -> bool:
        return True

    def result(self, timeout_s: float | None = None) -> CameraFrame:
        return self._frame


@runtime_checkable
class FrameRequests(Protocol):
    """A robot whose wrist camera frames can be requested without waiting for them: what the
    scene looks like is fixed at the request (the exposure), the image comes later. The
    simulated cell renders in another process on wall-clock runs, and renders at once (a
    :class:`ReadyFrame`) on as-fast-as-possible ones, where simulated time does not advance."""

    def request_frame(self) -> PendingFrame:
        """Expose a frame now and return at once (the control loop never waits for a camera).
        Raises :class:`hardware.errors.HardwareFault` when no more frames can be in flight."""
        ...

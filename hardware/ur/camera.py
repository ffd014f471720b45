"""The wrist camera of a real cell: wired to the PC, read with OpenCV's ``VideoCapture`` (a
device index, or a URL: RTSP, HTTP MJPEG), or the emulator's HTTP MJPEG stream read directly so
each frame's ``X-Timestamp`` (the controller time of the pose it shows) is kept.

A reader thread keeps the newest frame. :meth:`CameraSource.capture` returns the first frame
that arrives after the call, and with timestamps the first one exposed at or after the
controller time of the call, so a frame never shows the arm before a motion that ended before
the call; it waits at most ``timeout_s``.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np

from hardware.errors import HardwareFault
from hardware.interface import CameraFrame, CameraIntrinsics


class CameraSource:
    """Frames from ``source`` (int device index or URL) with the given intrinsics."""

    def __init__(self, source: int | str, intrinsics: CameraIntrinsics, timeout_s: float = 3.0,
                 timestamped: bool = False) -> None:
        self.source, self.intrinsics, self.timeout_s = source, intrinsics, timeout_s
        self.timestamped = timestamped
        self._stamp = -1.0
        self._cond = threading.Condition()
        self._frame: np.ndarray | None = None
        self._seq = 0
        self._received_s = 0.0
        self._error = ""
        self._stop = threading.Event()
        self._cap: Any = None
        self._thread = threading.Thread(target=self._run, name="ur-camera", daemon=True)

    def start(self) -> None:
        """Open the camera and wait for its first frame (at most ``timeout_s``)."""
        import cv2

        if self.timestamped:
            self._thread = threading.Thread(target=self._run_mjpeg, name="ur-camera", daemon=True)
            self._thread.start()
            self._wait_first()
            return
        ms = int(self.timeout_s * 1000)
        params = [cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, ms, cv2.CAP_PROP_READ_TIMEOUT_MSEC, ms]
        api = cv2.CAP_FFMPEG if isinstance(self.source, str) else cv2.CAP_ANY
        self._cap = cv2.VideoCapture(self.source, api, params)
        if not self._cap.isOpened():
            raise HardwareFault(f"camera: cannot open {self.source!r} (robot.settings.ur.camera.source)")
        self._thread.start()
        self._wait_first()

    def _wait_first(self) -> None:
        with self._cond:
            if not self._cond.wait_for(lambda: self._seq > 0 or bool(self._error), self.timeout_s):
                raise HardwareFault(f"camera: no frame from {self.source!r} within {self.timeout_s:g} s")
        if self._error:
            raise HardwareFault(self._error)
        frame = self._frame
        if frame is None:
            raise HardwareFault(f"camera: no frame from {self.source!r}")
        h, w = frame.shape[:2]
        if (w, h) != (self.intrinsics.width_px, self.intrinsics.height_px):
            raise HardwareFault(f"camera: frames are {w}x{h} px, the intrinsics are for "
                                f"{self.intrinsics.width_px}x{self.intrinsics.height_px} px")

    def _run(self) -> None:
        assert self._cap is not None
        failures = 0
        while not self._stop.is_set():
            ok, bgr = self._cap.read()
            if not ok:
                failures += 1
                if failures >= 3:
                    with self._cond:
                        self._error = f"camera: {self.source!r} stopped delivering frames"
                        self._cond.notify_all()
                    return
                time.sleep(0.05)
                continue
            failures = 0
            with self._cond:
                self._frame = bgr[:, :, ::-1].copy()
                self._seq += 1
                self._received_s = time.monotonic()
                self._cond.notify_all()

    def capture(self, controller_time_s: float = 0.0) -> CameraFrame:
        """The first frame received after this call, and exposed at or after
        ``controller_time_s`` when the stream has timestamps (blocks at most ``timeout_s``,
        about one frame period normally). ``time_s``: the exposure (or the call's) time."""
        with self._cond:
            after = self._seq

            def ready() -> bool:
                return bool(self._error) or (self._seq > after and (
                    not self.timestamped or self._stamp >= controller_time_s - 1e-6))

            if not self._cond.wait_for(ready, self.timeout_s):
                raise HardwareFault(f"camera: no new frame from {self.source!r} within {self.timeout_s:g} s")
            if self._error:
                raise HardwareFault(self._error)
            assert self._frame is not None
            return CameraFrame(self._frame, self.intrinsics, self._stamp if self.timestamped else controller_time_s)

    def _run_mjpeg(self) -> None:
        """Read ``multipart/x-mixed-replace`` JPEG parts with their ``X-Timestamp``."""
        import http.client
        from urllib.parse import urlparse

        import cv2

        url = urlparse(str(self.source))
        try:
            conn = http.client.HTTPConnection(url.hostname or "", url.port or 80, timeout=self.timeout_s)
            conn.request("GET", url.path or "/")
            reply = conn.getresponse()
            if reply.status != 200:
                raise OSError(f"HTTP {reply.status}")
            while not self._stop.is_set():
                headers: dict[str, str] = {}
                line = reply.readline()
                while line in (b"\r\n", b"\n"):
                    line = reply.readline()
                if not line:
                    raise OSError("the stream ended")
                while True:
                    line = reply.readline()
                    if line in (b"\r\n", b"\n", b""):
                        break
                    key, _, value = line.decode("latin-1").partition(":")
                    headers[key.strip().lower()] = value.strip()
                data = reply.read(int(headers.get("content-length", "0")))
                bgr = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
                if bgr is None:
                    continue
                with self._cond:
                    self._frame = bgr[:, :, ::-1].copy()
                    self._stamp = float(headers.get("x-timestamp", "-1"))
                    self._seq += 1
                    self._received_s = time.monotonic()
                    self._cond.notify_all()
        except (OSError, ValueError, http.client.HTTPException) as exc:
            with self._cond:
                self._error = f"camera: {self.source!r}: {exc}"
                self._cond.notify_all()

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=1.0)  # a daemon thread: a read stuck in its timeout ends with it
        if self._cap is not None:
            self._cap.release()
            self._cap = None

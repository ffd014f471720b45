"""The emulator's wrist camera: an HTTP MJPEG stream, the way an IP camera serves one.

Rendering a 640x480 frame costs ~70 ms of CPU, so it runs in its own process (normal scheduling
below the emulator's real-time loop, with its
own copy of the cell built from the same settings and seed) and only while a client is
connected. The real-time loop copies the joint positions (arm, compliant mount, cover hinge)
into shared memory at 100 Hz; the renderer poses its copy from them and renders.

Endpoints: ``/wrist.mjpg`` (``multipart/x-mixed-replace``, each part with ``X-Timestamp``:
the controller time of the pose it shows, s), ``/frame.jpg`` (the newest frame),
``/intrinsics.json`` (``width_px``, ``height_px``, ``camera_matrix``, ``dist_coeffs``).
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import TYPE_CHECKING, Any

from hardware.errors import HardwareFault
from hardware.processes import signals_blocked

if TYPE_CHECKING:
    from hardware.ur.emulator.controller import ControllerSettings, EmulatedController

BOUNDARY = "chargehandframe"
JPEG_QUALITY = 95
_JOINTS = 12  # 6 arm + 5 mount + cover hinge


class CameraProcess:
    """Owns the render process. ``update`` is called by the real-time loop (non-blocking)."""

    def __init__(self, settings: ControllerSettings, host: str, port: int, fps: float) -> None:
        ctx = mp.get_context("spawn")
        self._shared = ctx.Array("d", 2 + _JOINTS, lock=False)
        self._port = ctx.Value("i", 0, lock=False)
        self._ready = ctx.Event()
        self._names: list[str] = []
        cfg = settings.cell.model_dump_json()
        self._proc = ctx.Process(target=_main, name="ur-emulator-camera", daemon=True,
                                 args=(cfg, settings.seed, host, port, fps, self._shared, self._port,
                                       self._ready, os.getpid()))
        with signals_blocked():  # a terminal's Ctrl-C must not kill it while it starts
            self._proc.start()
        if not self._ready.wait(60.0):
            self._proc.terminate()
            raise HardwareFault("the emulator's camera process did not start within 60 s")
        if self._port.value < 0:
            self._proc.join(timeout=2.0)
            errno = -int(self._port.value)
            raise OSError(errno, f"camera port {port}: {os.strerror(errno)}")
        self.port = int(self._port.value)

    def start(self) -> None:
        """Nothing to do: the process is up once constructed."""

    def update(self, ctl: EmulatedController) -> None:
        joints = ctl.cell.joint_positions()
        if not self._names:
            self._names = list(joints)
        shared = self._shared
        for i, name in enumerate(self._names[:_JOINTS]):
            shared[2 + i] = joints[name]
        shared[1] = ctl.time_s
        shared[0] += 1.0

    def stop(self) -> None:
        if self._proc.is_alive():
            self._proc.terminate()
        self._proc.join(timeout=2.0)


class _Frames:
    def __init__(self) -> None:
        self.cond = threading.Condition()
        self.jpeg = b""
        self.time_s = 0.0
        self.seq = 0
        self.clients = 0


def _main(cfg_json: str, seed: int, host: str, port: int, fps: float, shared: Any, port_out: Any,
          ready: Any, parent_pid: int) -> None:
    from hardware.processes import settle_helper_signals
    from hardware.ur.realtime import make_current_thread_normal

    settle_helper_signals()
    make_current_thread_normal()  # the real-time loop of the emulator outranks the renderer
    import cv2
    import numpy as np
    import pybullet as p

    from hardware.sim import CellConfig, ChargingCell
    from hardware.sim.scene import ARM_JOINTS
    from hardware.sim.tool import MOUNT_JOINTS

    cell = ChargingCell(CellConfig.model_validate_json(cfg_json), seed=seed)
    sc = cell.scene
    names = [*ARM_JOINTS, *MOUNT_JOINTS]
    frames = _Frames()
    intr = cell.intrinsics
    intrinsics = json.dumps({"width_px": intr.width_px, "height_px": intr.height_px,
                             "camera_matrix": np.asarray(intr.camera_matrix).tolist(),
                             "dist_coeffs": np.asarray(intr.dist_coeffs).tolist()}).encode()
    try:
        httpd = ThreadingHTTPServer((host, port), _handler(frames, intrinsics))
    except OSError as exc:  # the port is taken: say so at once (the parent raises it)
        port_out.value = -(exc.errno or 1)
        ready.set()
        return
    httpd.daemon_threads = True
    port_out.value = int(httpd.server_address[1])
    threading.Thread(target=httpd.serve_forever, kwargs={"poll_interval": 0.2}, daemon=True).start()
    ready.set()
    period = 1.0 / fps
    last_seq = -1.0
    while os.getppid() == parent_pid:
        t0 = time.monotonic()
        if frames.clients > 0 and shared[0] != last_seq:
            last_seq = shared[0]
            stamp = shared[1]
            for i, name in enumerate(names):
                p.resetJointState(sc.robot, sc.robot_joints[name], shared[2 + i], physicsClientId=sc.client)
            cell.set_cover_angle_deg(float(np.degrees(shared[2 + len(names)])))
            rgb = cell.render(noise=True)
            ok, buf = cv2.imencode(".jpg", rgb[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
            if ok:
                with frames.cond:
                    frames.jpeg, frames.time_s = buf.tobytes(), stamp
                    frames.seq += 1
                    frames.cond.notify_all()
        time.sleep(max(0.005, period - (time.monotonic() - t0)))


def _handler(frames: _Frames, intrinsics: bytes) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        def log_message(self, format: str, *args: Any) -> None:
            pass

        def do_GET(self) -> None:
            if self.path.startswith("/intrinsics.json"):
                self._send(200, "application/json", intrinsics)
            elif self.path.startswith("/frame.jpg"):
                self._single()
            elif self.path.startswith("/wrist.mjpg"):
                self._stream()
            else:
                self._send(404, "text/plain", b"endpoints: /wrist.mjpg /frame.jpg /intrinsics.json\n")

        def _send(self, code: int, ctype: str, body: bytes) -> None:
            self.send_response(code)
            self.send_header("Content-Type", ctype)
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def _wait_frame(self, after: int) -> tuple[int, bytes, float] | None:
            with frames.cond:
                frames.cond.wait_for(lambda: frames.seq > after, timeout=5.0)
                if frames.seq <= after:
                    return None
                return frames.seq, frames.jpeg, frames.time_s

        def _single(self) -> None:
            with frames.cond:
                frames.clients += 1
            try:
                got = self._wait_frame(0 if not frames.jpeg else frames.seq - 1)
            finally:
                with frames.cond:
                    frames.clients -= 1
            if got is None:
                self._send(503, "text/plain", b"no frame yet\n")
            else:
                self._send(200, "image/jpeg", got[1])

        def _stream(self) -> None:
            self.send_response(200)
            self.send_header("Content-Type", f"multipart/x-mixed-replace; boundary={BOUNDARY}")
            self.send_header("Cache-Control", "no-cache")
            self.end_headers()
            with frames.cond:
                frames.clients += 1
            seq = 0
            try:
                while True:
                    got = self._wait_frame(seq)
                    if got is None:
                        continue
                    seq, jpeg, stamp = got
                    head = (f"--{BOUNDARY}\r\nContent-Type: image/jpeg\r\nContent-Length: {len(jpeg)}\r\n"
                            f"X-Timestamp: {stamp:.4f}\r\n\r\n").encode()
                    self.wfile.write(head + jpeg + b"\r\n")
                    self.wfile.flush()
            except OSError:
                pass
            finally:
                with frames.cond:
                    frames.clients -= 1

    return Handler

"""The emulator: an emulated controller, its network servers and the real-time loop.

The loop thread owns the controller: every period (2 ms at 500 Hz) it throws due fault
switches, runs :meth:`EmulatedController.cycle` and publishes the new state (RTDE, realtime,
primary/secondary streams), then sleeps to the next deadline on the monotonic clock. When it
falls behind it catches up cycle by cycle (every cycle is still published) up to
``MAX_CATCH_UP`` periods, then resynchronises and counts an overrun. The wrist camera renders
in its own process (:mod:`hardware.ur.emulator.camera_server`).
"""

from __future__ import annotations

import collections
import json
import threading
import time
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any
from urllib.parse import parse_qs, urlparse

from hardware.ur.emulator.controller import ControllerSettings, EmulatedController
from hardware.ur.emulator.dashboard_server import DASHBOARD_PORT, DashboardServer
from hardware.ur.emulator.faults import FaultError, Faults
from hardware.ur.emulator.rtde_server import RtdeServer
from hardware.ur.emulator.script_server import PRIMARY_PORT, REALTIME_PORT, SECONDARY_PORT, ScriptServers

MAX_CATCH_UP = 25


@dataclass
class Ports:
    """Listening ports (0 = pick a free one; the chosen ones are in ``Emulator.ports``)."""

    rtde: int = 30004
    dashboard: int = DASHBOARD_PORT
    primary: int = PRIMARY_PORT
    secondary: int = SECONDARY_PORT
    realtime: int = REALTIME_PORT
    control: int = 8082
    camera: int = 8081

    @classmethod
    def ephemeral(cls) -> Ports:
        return cls(0, 0, 0, 0, 0, 0, 0)


class Emulator:
    """A UR controller emulator on ``host``. ``start()`` returns once every port listens."""

    def __init__(self, settings: ControllerSettings | None = None, host: str = "127.0.0.1",
                 ports: Ports | None = None, camera: bool = True, camera_fps: float = 10.0,
                 rt_priority: int = 20) -> None:
        self.host = host
        self.rt_priority = rt_priority
        self.scheduling = ""
        want = ports or Ports()
        self.ctl = EmulatedController(settings)
        self.ctl.host = host
        self.rtde = RtdeServer(self.ctl, host, want.rtde)
        self.dashboard = DashboardServer(self.ctl, host, want.dashboard)
        self.scripts = ScriptServers(self.ctl, host, (want.primary, want.secondary, want.realtime))
        self.faults = Faults(self)
        self.latency_s = 0.0
        self.overruns = 0
        self.max_late_s = 0.0
        self.work_s: collections.deque[tuple[float, float]] = collections.deque(maxlen=5000)
        self.late_cycles = 0
        self._stop = threading.Event()
        self._loop_thread = threading.Thread(target=self._loop, name="ur-emulator-loop", daemon=True)
        self.camera = None
        if camera:
            from hardware.ur.emulator.camera_server import CameraProcess

            self.camera = CameraProcess(self.ctl.settings, host, want.camera, camera_fps)
        self._http = ThreadingHTTPServer((host, want.control), _control_handler(self))
        self._http.daemon_threads = True
        p1, p2, p3 = self.scripts.ports
        self.ports = Ports(self.rtde.port, self.dashboard.port, p1, p2, p3, self._http.server_address[1],
                           self.camera.port if self.camera else 0)

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> Emulator:
        from hardware.ur.realtime import quiet_garbage_collector

        quiet_garbage_collector()
        for server in (self.rtde, self.dashboard, self.scripts):
            server.start()
        if self.camera is not None:
            self.camera.start()
        threading.Thread(target=self._http.serve_forever, kwargs={"poll_interval": 0.2}, daemon=True,
                         name="ur-emulator-control").start()
        self._loop_thread.start()
        return self

    def stop(self) -> None:
        """Stop the loop and every server. Idempotent; blocks up to ~2 s."""
        if self._stop.is_set():
            return
        self._stop.set()
        self._loop_thread.join(timeout=2.0)
        self._http.shutdown()
        self._http.server_close()
        for server in (self.rtde, self.dashboard, self.scripts):
            server.close()
        if self.camera is not None:
            self.camera.stop()
        self.ctl.close()

    def __enter__(self) -> Emulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def set_latency(self, latency_s: float) -> None:
        self.latency_s = latency_s
        self.rtde.latency_s = latency_s
        self.ctl.builtins.latency_s = latency_s

    def status(self) -> dict[str, Any]:
        ctl = self.ctl
        work = list(self.work_s)
        cyc = sorted(w[0] for w in work) or [0.0]
        pub = sorted(w[1] for w in work) or [0.0]
        return {"cycle_ms_p50": round(cyc[len(cyc) // 2] * 1e3, 3),
                "cycle_ms_p99": round(cyc[int(len(cyc) * 0.99)] * 1e3, 3),
                "cycle_ms_max": round(cyc[-1] * 1e3, 3), "publish_ms_p50": round(pub[len(pub) // 2] * 1e3, 3),
                "publish_ms_max": round(pub[-1] * 1e3, 3), "time_s": round(ctl.time_s, 4),
                "cycles": ctl.cycle_count, "overruns": self.overruns,
                "late_cycles": self.late_cycles, "max_late_ms": round(self.max_late_s * 1e3, 1),
                "scheduling": self.scheduling, "program": ctl.program_name, "running": ctl.program_running,
                "robot_mode": ctl.robot_mode, "safety_mode": ctl.safety_mode, "ports": vars(self.ports),
                "faults": list(self.faults.history),
                "rtde_clients": len(self.rtde.sessions), "rtde_stalled": self.rtde.stalled}

    # ------------------------------------------------------------------ the loop
    def _loop(self) -> None:
        from hardware.ur.realtime import make_current_thread_realtime

        self.scheduling = make_current_thread_realtime(self.rt_priority)
        period = self.ctl.period_s
        deadline = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            self.max_late_s = max(self.max_late_s, now - deadline)
            if now < deadline:
                time.sleep(deadline - now)
            elif now - deadline > MAX_CATCH_UP * period:
                self.overruns += 1
                deadline = now
            elif now - deadline > period:
                self.late_cycles += 1
            t0 = time.perf_counter()
            self.faults.poll(self.ctl.time_s)
            self.ctl.cycle()
            t1 = time.perf_counter()
            snap = self.ctl.snapshot()
            self.rtde.publish(snap)
            self.scripts.publish(snap, self.latency_s)
            if self.camera is not None and snap.cycle % 5 == 0:
                self.camera.update(self.ctl)
            t2 = time.perf_counter()
            self.work_s.append((t1 - t0, t2 - t1))
            deadline += period


def _control_handler(emu: Emulator) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        """``GET /status``; ``GET|POST /fault/<kind>?key=value`` throws a fault switch."""

        def log_message(self, format: str, *args: Any) -> None:
            pass

        def do_POST(self) -> None:
            self.do_GET()

        def do_GET(self) -> None:
            url = urlparse(self.path)
            if url.path == "/status":
                self._reply(200, emu.status())
                return
            if url.path.startswith("/fault/"):
                args = {k: v[-1] for k, v in parse_qs(url.query).items()}
                try:
                    done = emu.faults.trigger(url.path[len("/fault/"):], **args)
                except FaultError as exc:
                    self._reply(400, {"error": str(exc)})
                    return
                self._reply(200, {"done": done})
                return
            self._reply(404, {"error": f"no such endpoint {url.path}; try /status or /fault/<kind>"})

        def _reply(self, code: int, body: dict[str, Any]) -> None:
            data = json.dumps(body).encode()
            self.send_response(code)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

    return Handler

"""The ``ur`` backend: a real UR controller (or ``chargehand ur-emulator``) through
:class:`hardware.ur.robot.UrRobot`, with the wrist camera on the PC and the link health in the
recording. See docs/ur.md.

Settings: ``robot.settings.ur`` (``--host`` sets ``host``). The backend is realtime: the runner
paces ticks on the wall clock and ``step`` only reports; the robot's link thread works at the
controller rate on its own.
"""

from __future__ import annotations

import ipaddress
import json
import time
import urllib.request
from collections.abc import Sequence
from importlib.metadata import entry_points
from typing import Any, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from executive import telemetry as tm
from executive.mission import LimitsSpec
from executive.params import MissionFile, StrictModel, Vec3M
from hardware.errors import ConfigError, HardwareFault
from hardware.interface import CameraIntrinsics
from hardware.safety import release_contact
from hardware.transforms import pose_from_pos_rotvec
from hardware.ur.camera import CameraSource
from hardware.ur.config import UrConfig
from hardware.ur.realtime import quiet_garbage_collector
from hardware.ur.robot import UrRobot
from skills.backends.common import RobotTelemetry, robot_model_records, safety_limits

FT_SENSOR_GROUP = "chargehand.ft_sensors"


class UrTcpSettings(StrictModel):
    """The TCP in the flange frame, set on the controller at connect."""

    translation_m: Vec3M = Field((0.0, 0.0, 0.23), description="TCP origin in the flange (m)")
    rotvec_rad: tuple[float, float, float] = Field((0.0, 0.0, 0.0), description="TCP rotation (rotation vector, rad)")


class UrPayloadSettings(StrictModel):
    mass_kg: float = Field(1.0, ge=0, le=35, description="payload mass (kg)")
    cog_m: Vec3M = Field((0.0, 0.0, 0.1), description="centre of gravity in the flange (m)")


class UrCameraSettings(StrictModel):
    """Where the wrist camera frames come from."""

    source: int | str = Field("emulator", description="'emulator' (the emulator's MJPEG on the controller host), "
                              "a device index, or a URL (rtsp://, http://...mjpg)")
    intrinsics: MissionFile | None = Field(None, description="intrinsics file (chargehand calibrate camera -o); "
                                           "with source 'emulator' they are read from the emulator")
    emulator_port: int = Field(8081, ge=1, le=65535, description="the emulator's camera port")
    timeout_s: float = Field(5.0, gt=0, le=30, description="longest wait for a frame (s)")
    enabled: bool = Field(True, description="false: no camera (capture() fails)")


class UrFtSettings(StrictModel):
    source: Literal["tcp_force", "raw_wrench", "external"] = Field(
        "tcp_force", description="actual_TCP_force, ft_raw_wrench (5.9+), or an external sensor plugin")
    plugin: str | None = Field(None, description=f"with 'external': the {FT_SENSOR_GROUP} entry point name")


class UrSettings(StrictModel):
    """``robot.settings.ur``: how to reach and drive the controller (see docs/ur.md)."""

    host: str = Field(description="controller IPv4 address or host name (--host); required")
    rtde_port: int = Field(30004, ge=1, le=65535)
    dashboard_port: int = Field(29999, ge=1, le=65535)
    primary_port: int = Field(30001, ge=1, le=65535)
    secondary_port: int = Field(30002, ge=1, le=65535)
    reverse_port: int = Field(50002, ge=0, le=65535, description="PC port the control script connects to (0: any)")
    pc_address: str | None = Field(None, description="the PC's IPv4 address as the robot sees it (default: auto)")
    receive_timeout_ms: int = Field(20, ge=4, le=1000,
                                    description="the script brakes after this long without a command")
    max_missed_periods: int = Field(3, ge=1, le=100, description="more missing RTDE periods is a fault")
    connect_timeout_s: float = Field(5.0, gt=0, le=60, description="bound of each connection step (s)")
    connect_attempts: int = Field(1, ge=1, le=10, description="connection attempts (backoff doubles from 0.5 s)")
    speed_scale: float = Field(1.0, ge=0.05, le=1.0, description="scales every speed and acceleration (first runs)")
    rt_priority: int = Field(10, ge=0, le=99, description="SCHED_FIFO priority of the driver's link process (0: off)")
    robot_model: Literal["ur5", "ur5e"] = Field(
        "ur5", description="the arm's kinematic model: ur5 (CB3) or ur5e (e-Series); checked against the controller")
    tcp: UrTcpSettings = Field(default_factory=UrTcpSettings, description="TCP set on the controller")
    payload: UrPayloadSettings = Field(default_factory=UrPayloadSettings, description="payload set on the controller")
    camera: UrCameraSettings = Field(default_factory=UrCameraSettings, description="wrist camera")
    ft: UrFtSettings = Field(default_factory=UrFtSettings, description="force/torque source")
    telemetry_every: int = Field(5, ge=1, le=1000, description="ticks between pose records")
    emulator_control_port: int | None = Field(None, ge=1, le=65535, description="the control port of "
                                              "chargehand ur-emulator on a loopback host (its fault switches, for "
                                              "the ur_* faults); none on a real arm")

    @model_validator(mode="after")
    def _control_on_loopback(self) -> UrSettings:
        if self.emulator_control_port is not None and not _loopback(self.host):
            raise ValueError(f"emulator_control_port: expected the emulator on a loopback host (127.x.x.x or "
                             f"localhost), found host {self.host!r}")
        return self

    @field_validator("host", "pc_address")
    @classmethod
    def _address(cls, v: str | None) -> str | None:
        if v is None or v == "":
            return v
        try:
            return str(ipaddress.IPv4Address(v))
        except ValueError:
            pass
        labels = v.split(".")
        if len(v) > 253 or not all(lbl and len(lbl) <= 63 and lbl.replace("-", "").isalnum() for lbl in labels):
            raise ValueError(f"expected an IPv4 address or a host name, found {v!r}")
        return v


def _loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.IPv4Address(host).is_loopback
    except ValueError:
        return False


def driver_config(s: UrSettings) -> UrConfig:
    """The hardware layer's config from validated settings."""
    if not s.host:
        raise ConfigError("robot.settings.ur.host: expected the controller's address (e.g. --host 192.168.1.10)")
    return UrConfig(
        host=s.host, rtde_port=s.rtde_port, dashboard_port=s.dashboard_port, primary_port=s.primary_port,
        secondary_port=s.secondary_port, reverse_port=s.reverse_port, pc_address=s.pc_address,
        receive_timeout_ms=s.receive_timeout_ms, connect_timeout_s=s.connect_timeout_s,
        max_missed_periods=s.max_missed_periods, speed_scale=s.speed_scale,
        tcp2flange=pose_from_pos_rotvec(s.tcp.translation_m, s.tcp.rotvec_rad), payload_kg=s.payload.mass_kg,
        payload_cog_m=s.payload.cog_m, ft_source=s.ft.source, connect_attempts=s.connect_attempts,
        rt_priority=s.rt_priority, robot_model=s.robot_model)


def camera_source(s: UrSettings) -> CameraSource | None:
    """The camera from the settings (intrinsics from the file, or from the emulator)."""
    c = s.camera
    if not c.enabled:
        return None
    if c.source == "emulator":
        base = f"http://{s.host}:{c.emulator_port}"
        intr = _load_intrinsics(c.intrinsics) if c.intrinsics else _emulator_intrinsics(base, c.timeout_s)
        return CameraSource(f"{base}/wrist.mjpg", intr, c.timeout_s, timestamped=True)
    if c.intrinsics is None:
        raise ConfigError("robot.settings.ur.camera.intrinsics: expected the camera's intrinsics file "
                          "(chargehand calibrate camera ... -o K.yaml) for a real camera")
    return CameraSource(c.source, _load_intrinsics(c.intrinsics), c.timeout_s)


def _load_intrinsics(path: str) -> CameraIntrinsics:
    from perception.calibration.files import load_intrinsics

    k = load_intrinsics(path)
    w, h = k.image_size_px
    return CameraIntrinsics(int(w), int(h), np.asarray(k.camera_matrix_px, float), np.asarray(k.dist_coeffs, float))


def _emulator_intrinsics(base: str, timeout_s: float) -> CameraIntrinsics:
    try:
        with urllib.request.urlopen(f"{base}/intrinsics.json", timeout=timeout_s) as reply:
            d = json.loads(reply.read())
    except (OSError, ValueError) as exc:
        raise HardwareFault(f"camera: no emulator camera at {base} ({exc}); for a real camera set "
                            "robot.settings.ur.camera.source and .intrinsics") from None
    return CameraIntrinsics(int(d["width_px"]), int(d["height_px"]), np.asarray(d["camera_matrix"], float),
                            np.asarray(d["dist_coeffs"], float))


def external_sensor(s: UrSettings) -> Any:
    if s.ft.source != "external":
        return None
    if not s.ft.plugin:
        raise ConfigError("robot.settings.ur.ft.plugin: expected the sensor plugin's name with source 'external'")
    found = {ep.name: ep for ep in entry_points(group=FT_SENSOR_GROUP)}
    if s.ft.plugin not in found:
        raise ConfigError(f"robot.settings.ur.ft.plugin: no '{s.ft.plugin}' in {FT_SENSOR_GROUP}; installed: "
                          f"{', '.join(sorted(found)) or 'none'}")
    return found[s.ft.plugin].load()()


class UrBackend:
    """Backend protocol over :class:`UrRobot`; ``realtime``: the runner paces on the wall clock."""

    realtime = True

    def __init__(self, settings: UrSettings, limits: LimitsSpec, seed: int) -> None:
        self.settings = settings
        self.limits = safety_limits(limits)
        quiet_garbage_collector()  # before the link starts: a full collection stalls every thread
        config = driver_config(settings)
        camera = camera_source(settings)
        self.robot = UrRobot(config, self.limits, camera, external_sensor(settings))
        try:
            if camera is not None:
                camera.start()
            self.robot.connect()
        except BaseException:
            self.robot.close()
            raise
        self._telemetry = RobotTelemetry(settings.telemetry_every)
        self._events_seen = 0
        self._messages_seen = 0
        self._last_packets = 0
        self._peak_force_n = 0.0
        self._closed = False

    def step(self, dt_s: float) -> None:
        """Nothing to advance: the controller runs on its own clock."""

    def fault(self) -> str | None:
        return self.robot.fault

    def safe_stop(self) -> None:
        if self._closed:
            return
        try:
            self.robot.stop()
        except Exception:  # must not raise: a faulted robot is stopped by its script's timeout
            pass

    def make_safe(self, timeout_s: float) -> tuple[bool, str]:
        """Leave the arm safe at the end of a run (blocks at most ``timeout_s``): recover a
        controller protective stop (UR's 5 s rule, unlock, script restart), then unlock the
        driver's own latch and back off a contact force (:func:`hardware.safety.release_contact`)."""
        if self._closed:
            return True, ""
        robot = self.robot
        deadline = time.monotonic() + timeout_s
        state = robot.state()
        if state.fault:
            return False, f"hardware fault: {state.fault}"
        done = []
        if state.protective_stop and robot._controller_ps:
            robot.reset_protective_stop()
            while robot.state().protective_stop and not robot.fault and time.monotonic() < deadline:
                time.sleep(0.05)
            if robot.fault or robot.state().protective_stop:
                return False, f"the controller's protective stop could not be recovered ({robot.fault or 'timeout'})"
            done.append("recovered the controller's protective stop (5 s, unlock, script restart)")
        safe, text = release_contact(robot, lambda dt: time.sleep(dt), dt_s=4 * robot.session.period_s,
                                     timeout_s=max(1.0, deadline - time.monotonic()))
        return safe, "; ".join([*done, text] if text else done)

    def telemetry(self, tick: int) -> Sequence[tm.Record]:
        try:
            state = self.robot.state()
        except HardwareFault:
            return []
        self._peak_force_n = max(self._peak_force_n, float(np.linalg.norm(state.wrench_tcp[:3])))
        out = list(self._telemetry.records(tick, state))
        events = list(self.robot.events)[self._events_seen:]
        self._events_seen += len(events)
        for level, text in events:
            out.append(tm.Text("robot/events", text, level={"error": "ERROR", "warning": "WARN"}.get(level, "INFO")))
        messages = self.robot.session.messages
        if messages is not None:
            items = list(messages.messages)
            if len(items) < self._messages_seen:
                self._messages_seen = 0
            for kind, text in items[self._messages_seen:]:
                level = "ERROR" if kind == "runtime exception" else "INFO"
                out.append(tm.Text("robot/controller_log", text, level=level))
            self._messages_seen = len(items)
        if tick % self._telemetry.every == 0 and self.robot.session.link is not None:
            h = self.robot.session.link.health
            lat = list(self.robot.ack_latencies_s)[-20:]
            out.append(tm.Scalars("plots/link/packets", [h.packets - self._last_packets, h.missed_periods],
                                  ("received", "missed periods")))
            out.append(tm.Scalars("plots/link/latency_ms", [1000 * (max(lat) if lat else 0.0),
                                                            1000 * h.max_gap_s], ("command ack", "max gap")))
            self._last_packets = h.packets
        return out

    def static_telemetry(self) -> Sequence[tm.Record]:
        return robot_model_records(self.limits, self.settings.robot_model)

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {"controller": str(self.robot.session.version), "host": self.settings.host,
                               "peak_force_n": round(self._peak_force_n, 2)}
        link = self.robot.session.link
        if link is not None:
            h = link.health
            lat = sorted(self.robot.ack_latencies_s)
            out.update(rtde_packets=h.packets, rtde_missed_periods=h.missed_periods,
                       rtde_max_gap_ms=round(h.max_gap_s * 1000, 2), frames_sent=h.frames_sent)
            if lat:
                out.update(command_ack_ms_p50=round(lat[len(lat) // 2] * 1000, 2),
                           command_ack_ms_max=round(lat[-1] * 1000, 2))
        if self.robot.fault:
            out["fault"] = self.robot.fault
        return out

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self.robot.close()


class UrBackendFactory:
    """Entry point ``ur``."""

    name = "ur"
    settings_model = UrSettings

    def create(self, settings: UrSettings | None, limits: LimitsSpec, seed: int) -> UrBackend:
        if settings is None:
            raise ConfigError("robot.settings.ur.host: expected the controller's address (e.g. --host 192.168.1.10)")
        return UrBackend(settings, limits, seed)

    @staticmethod
    def check_rate(settings: UrSettings, rate_hz: float) -> str | None:
        """The control loop may not outrun the controller (500 Hz e-Series, 125 Hz CB3)."""
        if rate_hz > 500:
            return f"expected a rate up to the controller's 500 Hz, found {rate_hz:g} Hz"
        return None

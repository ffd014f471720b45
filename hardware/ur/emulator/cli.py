"""``chargehand ur-emulator``: a UR controller emulator backed by the PyBullet charging cell.

A command object (``chargehand.commands`` entry point); it imports nothing of the executive.
Heavy modules load in :meth:`UrEmulatorCommand.run`, so ``chargehand --help`` stays fast.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

EXIT_INVALID = 2


class UrEmulatorCommand:
    name = "ur-emulator"
    help = "emulate a UR controller (RTDE, dashboard, URScript, camera) on the simulated cell"
    description = (
        "Serve a UR e-Series controller's network interfaces on loopback, backed by the PyBullet\n"
        "charging cell: RTDE (30004), dashboard (29999), URScript intake on 30001/30002/30003 with\n"
        "the 30003 realtime stream, the wrist camera as HTTP MJPEG, and a control API for fault\n"
        "switches (GET /status, GET /fault/<kind>). The URScript it receives is compiled and run.\n"
        "Runs until Ctrl-C (or --duration-s).\n\n"
        "examples:\n"
        "  chargehand ur-emulator --duration-s 1 --no-camera\n"
        "  chargehand ur-emulator --settings missions/ev_charging.yaml --seed 3\n"
        "  chargehand ur-emulator --fault protective_stop@20 --fault stall@30:duration_s=0.5\n"
        "  chargehand ur-emulator --host 127.0.0.2 --ephemeral-ports --ports-file ports.json\n\n"
        "fault kinds: stall, resume, drop (which=rtde|reverse|dashboard|script|all), protective_stop,\n"
        "estop, estop_release, corrupt, latency (ms=...)")

    def configure(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
        parser.add_argument("--seed", type=int, default=0, help="randomisation seed of the cell (default 0)")
        parser.add_argument("--settings", metavar="FILE", help="cell settings: a mission file (its "
                            "robot.settings.sim) or a YAML mapping of the cell's settings")
        parser.add_argument("--frequency", type=float, choices=[125.0, 500.0], default=500.0,
                            help="controller rate: 500 (e-Series, default) or 125 (CB3)")
        parser.add_argument("--start-state", choices=["power_off", "idle", "running"], default="running",
                            help="robot state at start (default running: powered, brakes released)")
        parser.add_argument("--local-control", action="store_true", help="start in local control "
                            "(scripts are refused, as on an e-Series teach pendant)")
        parser.add_argument("--fault", action="append", default=[], metavar="KIND[@S][:k=v]",
                            help="throw a fault switch at controller time S (repeatable)")
        parser.add_argument("--latency-ms", type=float, default=0.0, help="added network latency")
        parser.add_argument("--ephemeral-ports", action="store_true", help="pick free ports (see --ports-file)")
        parser.add_argument("--rtde-port", type=int, help="RTDE port (default 30004)")
        parser.add_argument("--ports-file", metavar="PATH", help="write the ports as JSON here once listening")
        parser.add_argument("--no-camera", action="store_true", help="no camera process")
        parser.add_argument("--camera-fps", type=float, default=5.0, help="camera frame rate while a client "
                            "watches (default 5; a 640x480 frame costs ~70 ms of CPU)")
        parser.add_argument("--duration-s", type=float, help="stop after this many seconds")
        parser.add_argument("--verbose", action="store_true", help="print the controller's log (textmsg, "
                            "compile and runtime errors, program start/stop, safety events)")
        parser.add_argument("--rt-priority", type=int, default=20, help="SCHED_FIFO priority of the emulator's "
                            "threads, 0 for normal scheduling (default 20; needs root or CAP_SYS_NICE)")

    def run(self, args: argparse.Namespace) -> int:
        try:
            settings = self._settings(args)
            faults = self._faults(args)
        except ValueError as exc:
            print(f"chargehand ur-emulator: {exc}", file=sys.stderr)
            return EXIT_INVALID
        from hardware.errors import HardwareFault
        from hardware.ur.emulator.server import Emulator, Ports
        from hardware.ur.realtime import make_current_thread_realtime

        # every thread of the emulator inherits this: none can hold the GIL while a busy machine
        # preempts it (the loop would wait for it: priority inversion)
        scheduling = make_current_thread_realtime(args.rt_priority)

        ports = Ports.ephemeral() if args.ephemeral_ports else Ports()
        if args.rtde_port is not None:
            ports.rtde = args.rtde_port
        try:
            emu = Emulator(settings, host=args.host, ports=ports, camera=not args.no_camera,
                           camera_fps=args.camera_fps, rt_priority=args.rt_priority)
        except OSError as exc:
            print(f"chargehand ur-emulator: cannot listen on {args.host}: {exc} (another emulator running? "
                  "--ephemeral-ports, or another --host such as 127.0.0.2)", file=sys.stderr)
            return 4
        except HardwareFault as exc:
            print(f"chargehand ur-emulator: {exc}", file=sys.stderr)
            return 4
        for item in faults:
            emu.faults.schedule(item)
        if args.latency_ms:
            emu.set_latency(args.latency_ms / 1000.0)
        done = threading.Event()
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: done.set())
        emu.start()
        info = {"host": args.host, **vars(emu.ports)}
        if args.ports_file:
            Path(args.ports_file).write_text(json.dumps(info), encoding="utf-8")
        camera = f"; camera http://{args.host}:{emu.ports.camera}/wrist.mjpg" if emu.camera else ""
        print(f"ur-emulator: listening on {args.host}: rtde {emu.ports.rtde}, dashboard {emu.ports.dashboard}, "
              f"scripts {emu.ports.primary}/{emu.ports.secondary}/{emu.ports.realtime}, control "
              f"http://{args.host}:{emu.ports.control}{camera}; {scheduling}", flush=True)
        try:
            end = None if args.duration_s is None else time.monotonic() + args.duration_s
            seq = 0
            while not done.wait(0.1):
                if args.verbose:
                    seq, messages = emu.ctl.messages_since(seq)
                    for m in messages:
                        print(f"[{m.time_s:9.3f} s] {m.source}: {m.text}", flush=True)
                if end is not None and time.monotonic() >= end:
                    break
        finally:
            status = emu.status()
            emu.stop()
        print(f"ur-emulator: stopped after {status['time_s']:.1f} s, {status['cycles']} cycles, "
              f"{status['overruns']} overruns, {status['late_cycles']} late cycles", flush=True)
        return 0

    @staticmethod
    def _settings(args: argparse.Namespace) -> Any:
        from hardware.ur.emulator.controller import ControllerSettings

        cell: Any = None
        if args.settings:
            cell = load_cell_settings(Path(args.settings))
        kwargs: dict[str, Any] = {"frequency_hz": args.frequency, "start_state": args.start_state,
                                  "remote_control": not args.local_control, "seed": args.seed}
        if cell is not None:
            kwargs["cell"] = cell
        return ControllerSettings(**kwargs)

    @staticmethod
    def _faults(args: argparse.Namespace) -> list[Any]:
        from hardware.ur.emulator.faults import parse_fault

        return [parse_fault(text) for text in args.fault]


def load_cell_settings(path: Path) -> Any:
    """The cell's settings from a mission file (``robot.settings.sim``) or a plain mapping.
    Raises ValueError naming the file and the field."""
    import yaml
    from pydantic import ValidationError

    from hardware.sim import CellConfig

    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ValueError(f"--settings {path}: cannot read: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"--settings {path}: not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError(f"--settings {path}: expected a mapping, found {type(data).__name__}")
    where = ""
    if "robot" in data and "root" in data:
        where = "robot.settings.sim."
        data = ((data.get("robot") or {}).get("settings") or {}).get("sim") or {}
        data = {k: v for k, v in data.items() if k != "telemetry_every"}
    try:
        return CellConfig.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        field = where + ".".join(str(p) for p in err["loc"])
        raise ValueError(f"--settings {path}: {field}: {err['msg']}") from None

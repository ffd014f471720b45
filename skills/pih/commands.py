"""``chargehand demo``: record a peg-in-hole demonstration, or check a demonstration file.

Sources: ``--sim`` (the scripted demonstrator on the simulated table, :mod:`skills.pih.teach`)
or ``--backend NAME`` (hand guiding in freedrive on a robot whose backend provides it, e.g.
``ur``; the hole pose comes from ``--hole-pose``). The output format is
:mod:`skills.pih.demo_file` (CSV with a YAML header).
"""

from __future__ import annotations

import argparse
import json
import shlex
import signal
import sys
from pathlib import Path
from types import FrameType
from typing import Any, TextIO

import numpy as np

EXIT_OK, EXIT_FAILED, EXIT_INVALID, EXIT_FAULT = 0, 1, 2, 4


class DemoCommand:
    """The ``demo`` subcommand (``record`` | ``check``)."""

    name = "demo"
    help = "record a peg-in-hole demonstration (simulated demonstrator or freedrive) or check a file"
    description = (
        "Record a demonstration for dmp_insert: time, TCP pose and wrench at the control rate,\n"
        "relative to the hole frame (CSV with a YAML header; docs/peg_in_hole.md), or check one.\n\n"
        "examples:\n"
        "  chargehand demo record --sim --peg round --seed 100 -o missions/assets/pih_round_demo.csv\n"
        "  chargehand demo record --sim --mission missions/peg_in_hole_square.yaml --seed 100 -o square.csv\n"
        "  chargehand demo record --backend ur --host 192.168.1.10 --hole-pose hole.yaml --duration-s 60 -o demo.csv\n"
        "  chargehand demo check missions/assets/pih_round_demo.csv\n"
        "  chargehand demo model -o missions/assets/cranfield_faceplate.obj\n\n"
        "--sim: the scripted demonstrator on the simulated table (the paper's teaching strategy, with\n"
        "tremor and hesitation), recorded against the hole pose found by the depth camera.\n"
        "--backend: hand guiding in freedrive; keep hands off the tool for the first second (the F/T\n"
        "sensor is tared), then guide the peg; Ctrl-C or --duration-s ends the recording.\n\n"
        "exit codes: 0 recorded / valid, 1 the recording failed, 2 invalid input, 4 hardware fault")

    def __init__(self, stdout: TextIO | None = None, stderr: TextIO | None = None) -> None:
        self.out = stdout or sys.stdout
        self.err = stderr or sys.stderr

    def configure(self, parser: argparse.ArgumentParser) -> None:
        sub = parser.add_subparsers(dest="demo_command", metavar="record|check|model")
        rec = sub.add_parser("record", help="record a demonstration", description=self.description,
                             formatter_class=argparse.RawDescriptionHelpFormatter)
        src = rec.add_mutually_exclusive_group(required=True)
        src.add_argument("--sim", action="store_true", help="the scripted demonstrator on the simulated table")
        src.add_argument("--backend", help="a robot backend with freedrive (e.g. ur)")
        rec.add_argument("--peg", choices=("round", "square"), help="with --sim: the peg (default round, or the "
                                                                    "mission's)")
        rec.add_argument("--mission", type=Path, help="with --sim: take the table's settings from this mission")
        rec.add_argument("--seed", type=int, default=100, help="with --sim: the scene's seed (default 100)")
        rec.add_argument("--hole", help="the hole's name in the part model (default round / square_1)")
        rec.add_argument("--task", help="the task name written to the file (default peg_in_hole_<peg>)")
        rec.add_argument("--host", help="with --backend: the robot's address")
        rec.add_argument("--hole-pose", type=Path, help="with --backend: YAML with hole2base (4 x 4, m)")
        rec.add_argument("--duration-s", type=float, default=60.0, help="with --backend: longest recording (s)")
        rec.add_argument("--rate-hz", type=float, default=125.0, help="with --backend: sampling rate (default 125)")
        rec.add_argument("-o", "--output", type=Path, required=True, help="demonstration file to write (.csv)")
        chk = sub.add_parser("check", help="check a demonstration file and summarise it")
        chk.add_argument("file", type=Path)
        chk.add_argument("--json", action="store_true", help="print the summary as JSON")
        mod = sub.add_parser("model", help="write the simulated faceplate's mesh: the part model locate_part uses")
        mod.add_argument("--mission", type=Path, help="the faceplate of this mission's settings (default: nominal)")
        mod.add_argument("-o", "--output", type=Path, required=True, help="mesh file to write (.obj)")

    def run(self, args: argparse.Namespace) -> int:
        from skills.pih.demo_file import DemoFileError

        try:
            if args.demo_command == "record":
                return self._record(args)
            if args.demo_command == "check":
                return self._check(args)
            if args.demo_command == "model":
                return self._model(args)
            print("chargehand demo: expected 'record', 'check' or 'model' (see chargehand demo --help)",
                  file=self.err)
            return EXIT_INVALID
        except (DemoFileError, ValueError) as exc:
            print(f"chargehand demo: invalid input: {exc}", file=self.err)
            return EXIT_INVALID

    # ------------------------------------------------------------------ check
    def _check(self, args: argparse.Namespace) -> int:
        from skills.pih.demo_file import load_demonstration

        demo = load_demonstration(args.file)
        f = np.linalg.norm(demo.wrench[:, :3], axis=1)
        info = {"file": str(args.file), "task": demo.task, "peg": demo.peg, "hole": demo.hole,
                "samples": len(demo.t_s), "duration_s": round(demo.duration_s, 3), "rate_hz": demo.rate_hz,
                "start_mm": [round(v * 1000, 2) for v in demo.position_m[0]],
                "goal_mm": [round(v * 1000, 2) for v in demo.position_m[-1]],
                "peak_force_n": round(float(f.max()), 2), "source": demo.source, "sha256": demo.sha256}
        if args.json:
            print(json.dumps(info, indent=2), file=self.out)
        else:
            print(f"{args.file}: {info['samples']} samples over {info['duration_s']} s at {demo.rate_hz:g} Hz; "
                  f"{demo.peg} peg into hole '{demo.hole}' (task {demo.task})", file=self.out)
            print(f"  start {info['start_mm']} mm, goal {info['goal_mm']} mm in the hole frame; peak |F| "
                  f"{info['peak_force_n']} N", file=self.out)
            if demo.source:
                print(f"  source: {demo.source}", file=self.out)
        return EXIT_OK

    # ------------------------------------------------------------------ model
    def _model(self, args: argparse.Namespace) -> int:
        from perception.cli.common import check_output_path
        from perception.errors import InvalidInput
        from skills.pih.teach import teach_config

        try:
            check_output_path(args.output, "-o")
        except InvalidInput as exc:
            raise ValueError(str(exc)) from None
        settings, peg = self._mission_settings(args.mission)
        from hardware.sim.pih.faceplate import faceplate_obj_text

        fp = teach_config(settings, peg or "round").peg_in_hole.faceplate
        args.output.write_text(faceplate_obj_text(fp), encoding="utf-8")
        print(f"wrote the faceplate mesh ({fp.size_m[0] * 1000:g} x {fp.size_m[1] * 1000:g} x "
              f"{fp.thickness_m * 1000:g} mm, holes {', '.join(fp.holes)}) to {args.output}", file=self.out)
        return EXIT_OK

    # ------------------------------------------------------------------ record
    def _record(self, args: argparse.Namespace) -> int:
        from perception.cli.common import check_output_path
        from perception.errors import InvalidInput

        try:
            check_output_path(args.output, "-o")
        except InvalidInput as exc:
            raise ValueError(str(exc)) from None
        command = "chargehand demo record " + " ".join(shlex.quote(a) for a in sys.argv[3:]) \
            if sys.argv[1:3] == ["demo", "record"] else ""
        if args.sim:
            if args.host or args.hole_pose:
                raise ValueError("--host and --hole-pose are for --backend (a real robot), not --sim")
            return self._record_sim(args, command)
        if args.mission or args.peg:
            raise ValueError("--mission and --peg are for --sim; with --backend the file records what you guide")
        return self._record_backend(args, command)

    def _record_sim(self, args: argparse.Namespace, command: str) -> int:

        from hardware.errors import HardwareError
        from perception.pointcloud import PartNotFound
        from skills.pih.demo_file import save_demonstration
        from skills.pih.recorder import RecordingError
        from skills.pih.teach import teach_in_sim

        settings, peg = self._mission_settings(args.mission)
        peg = args.peg or peg or "round"
        try:
            report = teach_in_sim(peg, args.seed, settings, args.hole, args.task, command=command)
        except (RecordingError, PartNotFound) as exc:
            print(f"chargehand demo: recording failed: {exc}", file=self.err)
            return EXIT_FAILED
        except HardwareError as exc:
            print(f"chargehand demo: hardware fault: {exc}", file=self.err)
            return EXIT_FAULT
        save_demonstration(args.output, report.demonstration)
        d = report.demonstration
        print(f"recorded {len(d.t_s)} samples ({d.duration_s:.2f} s, steps: {' -> '.join(report.steps)}) to "
              f"{args.output}", file=self.out)
        print(f"  hole found {report.hole_estimate_error_mm:.2f} mm / {report.hole_estimate_error_deg:.2f} deg "
              f"from the "
              f"truth; grasp error {report.grasp_error_mm:.2f} mm / {report.grasp_error_deg:.2f} deg; final depth "
              f"{report.final_depth_mm:.1f} mm; peak |F| {report.peak_force_n:.1f} N; {report.sim_time_s:.1f} s "
              f"simulated in {report.wall_time_s:.1f} s wall", file=self.out)
        return EXIT_OK

    @staticmethod
    def _mission_settings(path: Path | None) -> tuple[dict[str, Any] | None, str | None]:
        """``robot.settings.sim`` of a mission file (read as plain YAML) and its peg shape."""
        if path is None:
            return None, None
        import yaml

        try:
            data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
        except (OSError, yaml.YAMLError) as exc:
            raise ValueError(f"--mission {path}: cannot read it as YAML: {exc}") from None
        try:
            sim = dict(data["robot"]["settings"]["sim"])
        except (KeyError, TypeError):
            raise ValueError(f"--mission {path}: expected robot.settings.sim with the table's settings") from None
        peg = ((sim.get("peg_in_hole") or {}).get("peg") or {}).get("shape")
        return sim, peg

    def _record_backend(self, args: argparse.Namespace, command: str) -> int:
        from pydantic import ValidationError

        from executive.errors import ChargehandError
        from executive.mission import LimitsSpec
        from executive.registry import load_backends
        from executive.validation import parse
        from hardware.errors import HardwareError
        from perception.errors import FileFormatError
        from perception.yamlio import YamlDocument
        from skills.pih.demo_file import save_demonstration
        from skills.pih.recorder import RecordingError, record_freedrive

        if args.hole_pose is None:
            raise ValueError("--hole-pose: expected a YAML file with hole2base (4 x 4, metres) for --backend")
        if not 1 <= args.rate_hz <= 500 or not 1 <= args.duration_s <= 3600:
            raise ValueError("--rate-hz: expected 1-500 Hz; --duration-s: expected 1-3600 s")
        try:
            hole2base = YamlDocument(args.hole_pose).array("hole2base", shape=(4, 4))
        except FileFormatError as exc:
            raise ValueError(str(exc)) from None
        base: dict[str, Any] = {"host": args.host} if args.host else {}
        try:
            factory = load_backends().get(args.backend)()
            try:  # hand guiding needs no camera: leave it off where the backend has one (the ur backend)
                settings = parse(factory.settings_model, {**base, "camera": {"enabled": False}})
            except ValidationError:
                settings = parse(factory.settings_model, base)
        except (ChargehandError, ValidationError) as exc:
            raise ValueError(f"--backend {args.backend}: {exc}") from None
        try:
            backend = factory.create(settings, LimitsSpec(), 0)
        except Exception as exc:  # the backend's own error types are not ours to import
            print(f"chargehand demo: backend '{args.backend}' failed to start: {type(exc).__name__}: {exc}",
                  file=self.err)
            return EXIT_FAULT
        stop = {"now": False}

        def handler(signum: int, frame: FrameType | None) -> None:
            stop["now"] = True

        from hardware.capabilities import Freedrive

        if not isinstance(backend.robot, Freedrive):
            backend.close()
            print(f"chargehand demo: recording failed: {type(backend.robot).__name__} has no freedrive "
                  "(freedrive(on)); hand guiding needs a robot that provides it, e.g. the ur backend", file=self.err)
            return EXIT_FAILED
        old = signal.signal(signal.SIGINT, handler)
        try:
            print(f"hands off the tool for 1 s (taring), then guide the peg; Ctrl-C ends (at most "
                  f"{args.duration_s:g} s)",
                  file=self.out, flush=True)
            recorder = record_freedrive(backend.robot, backend.step, hole2base, args.rate_hz, args.duration_s,
                                        lambda: stop["now"])
            peg = args.hole if args.hole in ("round", "square") else "round"
            demo = recorder.demonstration(args.task or "peg_in_hole", peg, args.hole or "round", args.rate_hz,
                                          f"freedrive on backend {args.backend} {args.host or ''}".strip(), command)
        except RecordingError as exc:
            print(f"chargehand demo: recording failed: {exc}", file=self.err)
            return EXIT_FAILED
        except HardwareError as exc:
            print(f"chargehand demo: hardware fault while recording: {exc}", file=self.err)
            return EXIT_FAULT
        finally:
            signal.signal(signal.SIGINT, old)
            backend.close()
        save_demonstration(args.output, demo)
        print(f"recorded {len(demo.t_s)} samples ({demo.duration_s:.2f} s) to {args.output}", file=self.out)
        return EXIT_OK

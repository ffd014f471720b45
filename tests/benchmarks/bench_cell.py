"""PyBullet charging cell: real-time factor and camera frame cost.

Real-time factor = simulated seconds / wall seconds at 125 Hz control (8 physics steps of
1 ms per tick), without camera frames, in three phases: free motion, the cover opening
sequence (contact, friction) and the aligned insertion into the socket. Camera cost = wall
time of one 640x480 TinyRenderer frame with noise. Targets: RTF >= 5, frame <= 80 ms.

Run: ``python tests/benchmarks/bench_cell.py [--quick]`` (or ``make bench``); ``--quick`` (the
test suite's mode) renders 2 frames instead of 10 and skips the extra free-motion legs.
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np

from hardware.interface import MotionStatus
from hardware.sim.cell import ChargingCell
from hardware.sim.port import tcp2port_waypoints

DT = 0.008


def _drive(cell: ChargingCell, tcp2port: np.ndarray, speed: float,
           guard: float | None = None) -> tuple[float, float]:
    """Run one linear move in the port frame; return (simulated s, wall s)."""
    cell.robot.move_linear(cell.truth().port2base @ tcp2port, speed, 0.5, stop_on_force_n=guard)
    t_sim, t0 = cell.time_s, time.perf_counter()
    while cell.robot.state().motion is MotionStatus.MOVING:
        cell.step(DT)
    return cell.time_s - t_sim, time.perf_counter() - t0


def _phase(cell: ChargingCell, moves: list[tuple[np.ndarray, float, float | None]]) -> float:
    sim = wall = 0.0
    for pose, speed, guard in moves:
        s, w = _drive(cell, pose, speed, guard)
        sim, wall = sim + s, wall + w
    return sim / wall


def measure(quick: bool = False) -> dict[str, float]:
    """Build a cell and measure every figure (``quick``: fewer frames and free-motion legs);
    returns them by name."""
    t0 = time.perf_counter()
    cell = ChargingCell(seed=1)
    build_s = time.perf_counter() - t0
    wp = tcp2port_waypoints(cell.config)

    def shifted(name: str, dx: float = 0.0, dy: float = 0.0, dz: float = 0.0) -> np.ndarray:
        pose = wp[name].copy()
        pose[:3, 3] += (dx, dy, dz)
        return pose

    legs = [(shifted("survey"), 0.15, None), (shifted("survey", 0.1, 0.05), 0.1, None),
            (shifted("survey", -0.05, 0.0, 0.05), 0.1, None), (shifted("approach"), 0.1, None)]
    free = _phase(cell, [legs[0], legs[3]] if quick else legs)
    cell.robot.zero_ft()
    cover = _phase(cell, [(wp["touch"], 0.02, 5.0), (wp["slide_end"], 0.02, None),
                          (wp["retract"], 0.05, None)])
    cell.run(0.5)
    angle = cell.truth().cover_angle_deg
    _drive(cell, wp["pre_insert"], 0.1)
    cell.robot.zero_ft()
    peak = 0.0
    cell.robot.move_linear(cell.truth().port2base @ wp["inserted"], 0.01, 0.5)
    t_sim, t_w = cell.time_s, time.perf_counter()
    while cell.robot.state().motion is MotionStatus.MOVING:
        cell.step(DT)
        peak = max(peak, abs(cell.robot.state().wrench_tcp[2]))
    insert = (cell.time_s - t_sim) / (time.perf_counter() - t_w)
    depth = cell.truth().insertion_depth_m
    _drive(cell, wp["survey"], 0.15)
    cell.capture()
    frames = []
    for _ in range(2 if quick else 10):
        t = time.perf_counter()
        cell.capture()
        frames.append(time.perf_counter() - t)
    cell.close()
    return {"build_s": build_s, "rtf_free": free, "rtf_cover": cover, "rtf_insert": insert,
            "cover_angle_deg": angle, "insert_depth_mm": depth * 1000, "insert_peak_fz_n": peak,
            "frame_ms": 1000 * statistics.median(frames)}


def main(quick: bool = False) -> list[tuple[str, str, str]]:
    """Run the benchmark (``quick``: see the module docstring), print a table, return rows
    (name, value, target)."""
    m = measure(quick)
    frame_ratio = m["frame_ms"] / 1000 / DT
    rows = [
        ("RTF free motion (sim s / wall s, 125 Hz, 1 kHz physics)", f"{m['rtf_free']:.1f}", ">= 5"),
        ("RTF cover opening (touch, slide, retract)", f"{m['rtf_cover']:.1f}", ">= 5"),
        ("RTF insertion (10 mm/s into the socket)", f"{m['rtf_insert']:.1f}", ">= 5"),
        ("camera frame 640x480 (TinyRenderer + noise)",
         f"{m['frame_ms']:.0f} ms = {frame_ratio:.1f} control periods", "<= 80 ms"),
        ("cell construction", f"{m['build_s']:.2f} s", ""),
        ("cover angle after the L-slide", f"{m['cover_angle_deg']:.0f} deg", "> 80 deg"),
        ("insertion depth / peak |Fz|", f"{m['insert_depth_mm']:.1f} mm / "
                                        f"{m['insert_peak_fz_n']:.1f} N", "25 mm / < 100 N"),
    ]
    print(f"{'cell benchmark':60s} {'value':34s} target")
    for name, value, target in rows:
        print(f"{name:60s} {value:34s} {target}")
    return rows


if __name__ == "__main__":
    main(quick="--quick" in sys.argv[1:])

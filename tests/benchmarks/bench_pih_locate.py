"""Faceplate pose from the depth camera over random placements (the paper's pipeline,
perception.pointcloud): position and rotation error against the simulator's truth, and the
pipeline's wall time as a ratio to one depth frame's render time measured in the same process.

Placements: the missions' randomization (faceplate +-50 mm, +-20 deg on the table; depth noise,
dropouts, camera calibration and depth-scale errors). Target (issue 12): within 2 mm / 1 deg.

Run: ``python tests/benchmarks/bench_pih_locate.py`` (``quick``: 4 placements instead of 30).
"""

from __future__ import annotations

import math
import statistics
import sys
import time

import numpy as np
from scipy.spatial.transform import Rotation

from hardware.sim.config import CellConfig
from hardware.sim.pih.cell import PegInHoleCell
from hardware.sim.pih.faceplate import faceplate_mesh
from hardware.transforms import invert
from perception.pointcloud import PartLocator, PartModel, PartNotFound
from skills.pih.teach import locator_settings


def measure(seeds: list[int]) -> dict[str, list[float]]:
    cfg = CellConfig.model_validate({"layout": "peg_in_hole", "peg_in_hole": {"randomization": {"enabled": True}}})
    vertices, faces = faceplate_mesh(cfg.peg_in_hole.faceplate)
    locator = PartLocator(PartModel.from_mesh("faceplate", vertices, faces), locator_settings())
    out: dict[str, list[float]] = {"mm": [], "deg": [], "locate_s": [], "render_s": [], "missed": []}
    for seed in seeds:
        with PegInHoleCell(cfg, seed=seed) as cell:
            t0 = time.perf_counter()
            frame = cell.robot.capture_depth()
            out["render_s"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            try:
                est = locator.locate(frame.depth_m, frame.intrinsics.camera_matrix, frame.camera2base)
            except PartNotFound as exc:
                print(f"  seed {seed}: {exc}")
                out["missed"].append(float(seed))
                continue
            out["locate_s"].append(time.perf_counter() - t0)
            err = invert(cell.scenario.faceplate2base) @ est.part2base
            out["mm"].append(float(np.linalg.norm(err[:3, 3])) * 1000)
            out["deg"].append(math.degrees(Rotation.from_matrix(err[:3, :3]).magnitude()))
            print(f"  seed {seed:3d}: {out['mm'][-1]:.2f} mm, {out['deg'][-1]:.3f} deg, "
                  f"eq. (2) {est.verification.score_m * 1000:.2f} mm, {out['locate_s'][-1]:.2f} s")
    return out


def main(quick: bool = False) -> list[tuple[str, str, str]]:
    """Run the benchmark, print a table, return rows (measure, value, target)."""
    seeds = list(range(1000, 1004 if quick else 1030))
    m = measure(seeds)
    n = len(seeds)
    found = n - len(m["missed"])
    worst_mm = max(m["mm"], default=float("inf"))
    worst_deg = max(m["deg"], default=float("inf"))
    ratio = statistics.median(m["locate_s"]) / statistics.median(m["render_s"]) if m["locate_s"] else float("inf")
    rows = [
        ("faceplate found (placements)", f"{found} of {n}", f"{n} of {n}"),
        ("position error median / max", f"{statistics.median(m['mm']):.2f} / {worst_mm:.2f} mm", "max <= 2 mm"),
        ("rotation error median / max", f"{statistics.median(m['deg']):.3f} / {worst_deg:.3f} deg", "max <= 1 deg"),
        ("pipeline wall time / one depth render", f"{ratio:.1f}x", "(the paper: < 5 s per scene)"),
    ]
    print(f"{'peg-in-hole locate benchmark':44s} {'value':28s} target")
    for name, value, target in rows:
        print(f"{name:44s} {value:28s} {target}")
    return rows


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)

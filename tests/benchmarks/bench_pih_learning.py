"""Teaching a new hole and learning over runs (the paper's section IV-B, Fig. 9).

1. Record: the scripted demonstrator teaches the round hole in one simulated scene (seed 200).
2. Fit: the Cartesian DMP to the recording.
3. Seven learning cycles: the round-peg mission, run again and again on one other scene (another
   faceplate placement, another grasp error; the paper's fixed faceplate) with the new
   demonstration and a fresh learning store; each success adds its correction to the store
   (``learning.gain`` 0.6). The scene is the one of seeds 300-339 whose grasp differs most from
   the teaching scene's (the case learning is for: the demonstration does not fit it as is).

Printed: per cycle the execution time, its ratio to the demonstration's, the RMS force error
against the demonstrated wrench and the peak force; the wall time of the whole teaching (target:
under 5 minutes) and its ratio to the simulated time. Targets (issue 12): time and force error
fall cycle by cycle, the last cycle within 10 % of the demonstration's time with a lower force
error than the first; peak force under 50 N.

Run: ``python tests/benchmarks/bench_pih_learning.py`` (``quick``: 2 cycles).
"""

from __future__ import annotations

import itertools
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml

from executive.load import load_mission
from executive.registry import load_backends, load_skills
from executive.runner import Runner
from skills.pih.demo_file import load_demonstration, save_demonstration
from skills.pih.dmp import CartesianDmp
from skills.pih.teach import teach_in_sim

REPO = Path(__file__).resolve().parents[2]
MISSION = REPO / "missions" / "peg_in_hole_round.yaml"
TEACH_SEED = 200
CANDIDATE_SCENES = range(300, 340)


def learning_scene(teach_seed: int) -> tuple[int, float, float]:
    """The candidate scene whose peg tip sits farthest from where it sat when teaching (grasp
    error difference: tip offset mm + tilt deg); (seed, mm, deg)."""
    import numpy as np
    from scipy.spatial.transform import Rotation

    from hardware.sim.pih.scenario import make_pih_scenario
    from skills.pih.demonstrator import tip2tcp_from_grasp
    from skills.pih.teach import teach_config

    cfg = teach_config(None, "round")
    length = cfg.peg_in_hole.peg.length_m
    taught = tip2tcp_from_grasp(make_pih_scenario(cfg, teach_seed).grasp2mount, length)
    best = (0, -1.0, 0.0, 0.0)
    for seed in CANDIDATE_SCENES:
        tip = tip2tcp_from_grasp(make_pih_scenario(cfg, seed).grasp2mount, length)
        mm = float(np.linalg.norm(tip[:3, 3] - taught[:3, 3])) * 1000
        deg = float(np.degrees(Rotation.from_matrix(tip[:3, :3] @ taught[:3, :3].T).magnitude()))
        if mm + deg > best[1]:
            best = (seed, mm + deg, mm, deg)
    return best[0], best[2], best[3]


def run_cycle(demo: Path, store: Path, seed: int) -> tuple[int, float]:
    """One run of the round mission with this demonstration and store; (exit code, sim s)."""
    overrides: list[Any] = [f"insert.peg_in.params.demonstration={demo}", f"insert.peg_in.params.learning.file={store}"]
    backends = load_backends()
    mission = load_mission(MISSION, load_skills(), backends, overrides)
    backend = backends.get("sim")().create(mission.backend_settings, mission.spec.limits, seed)
    try:
        result = Runner(mission, backend, seed=seed, backend_name="sim").run()
    finally:
        backend.close()
    return result.exit_code, result.sim_time_s


def main(quick: bool = False) -> list[tuple[str, str, str]]:
    """Run the benchmark, print a table, return rows (measure, value, target)."""
    cycles = 2 if quick else 7
    folder = Path(tempfile.mkdtemp(prefix="chargehand-bench-pih-"))
    demo_path, store = folder / "round_demo.csv", folder / "learning.yaml"
    wall0 = time.perf_counter()
    report = teach_in_sim("round", TEACH_SEED, task="bench_round")
    save_demonstration(demo_path, report.demonstration)
    demo = load_demonstration(demo_path)
    t_fit = time.perf_counter()
    CartesianDmp().fit(demo.t_s, demo.position_m, demo.q_xyzw)
    fit_s = time.perf_counter() - t_fit
    sim_s = report.sim_time_s
    print(f"recorded {demo.duration_s:.2f} s of demonstration ({' -> '.join(report.steps)}), peak "
          f"{report.peak_force_n:.1f} N; DMP fit {fit_s:.2f} s wall")
    scene, d_mm, d_deg = learning_scene(TEACH_SEED)
    print(f"learning scene: seed {scene} (its grasp puts the peg tip {d_mm:.2f} mm / {d_deg:.2f} deg from where it "
          f"was when teaching)")
    failures = 0
    for _ in range(cycles):
        code, sim = run_cycle(demo_path, store, scene)
        sim_s += sim
        failures += code != 0
    wall = time.perf_counter() - wall0
    history = yaml.safe_load(store.read_text())["history"] if store.exists() else []
    print(f"{'cycle':>5s} {'time s':>8s} {'/ demo':>7s} {'RMS err N':>10s} {'peak N':>7s}")
    print(f"{'demo':>5s} {demo.duration_s:8.2f} {1.0:7.3f} {'':>10s} {report.peak_force_n:7.1f}")
    for h in history:
        print(f"{h['cycle']:5d} {h['execution_time_s']:8.2f} {h['execution_time_s'] / demo.duration_s:7.3f} "
              f"{h['rms_force_error_n']:10.2f} {h['peak_force_n']:7.1f}")
    times = [h["execution_time_s"] for h in history]
    errors = [h["rms_force_error_n"] for h in history]
    peaks = [h["peak_force_n"] for h in history]
    rises_t = sum(b > a for a, b in itertools.pairwise(times))
    rises_e = sum(b > a for a, b in itertools.pairwise(errors))
    rows = [
        ("learning cycles that succeeded", f"{len(history)} of {cycles}", f"{cycles} of {cycles}"),
        ("execution time: cycle 1 -> last (s)", f"{times[0]:.2f} -> {times[-1]:.2f}" if times else "-",
         "falls every cycle"),
        ("cycles where the time rose / the force error rose", f"{rises_t} / {rises_e}", "0 / 0"),
        ("last cycle's time / the demonstration's", f"{times[-1] / demo.duration_s:.3f}" if times else "-", "<= 1.10"),
        ("RMS force error: last / first cycle", f"{errors[-1] / errors[0]:.2f} ({errors[0]:.2f} -> {errors[-1]:.2f} N)"
         if errors else "-", "< 1"),
        ("peak force over all cycles", f"{max(peaks):.1f} N" if peaks else "-", "< 50 N"),
        (f"teaching wall time (record, fit, {cycles} cycles)", f"{wall:.0f} s = {wall / sim_s:.2f} x the simulated "
                                                              f"{sim_s:.0f} s", "< 300 s"),
    ]
    if failures:
        rows.insert(0, ("runs that failed", str(failures), "0"))
    print(f"{'peg-in-hole learning benchmark':50s} {'value':36s} target")
    for name, value, target in rows:
        print(f"{name:50s} {value:36s} {target}")
    return rows


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)

"""Labelled F/T samples for the insertion gate, from insertions in the simulated cell.

Each episode opens the cover (teleported open), places the plug in front of the true socket
with a random lateral offset (0-3.5 mm) and tilt (0-0.5 deg, the error of the port estimate),
tares the F/T sensor, and then steps into the socket the way ``svm_insert`` does (step, settle,
average the wrench) but always advancing. Each decision point in contact
(|F| >= ``contact_force_n``; without contact there is nothing to classify and ``svm_insert``
simply advances) becomes one sample, labelled from the
ground truth: 1 (advance: aligned, the plug goes in with low force) when the plug tip is within
``aligned_max_offset_m`` of the socket axis, else 0 (misaligned or jammed). An episode ends
when the plug is seated, the push exceeds a limit, or the tip stops progressing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from hardware.interface import MotionStatus, SafetyLimits
from hardware.sim import CellConfig, ChargingCell
from hardware.transforms import translation

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class EpisodeSettings:
    """How the insertions are run (mirrors the mission's ``svm_insert`` parameters)."""

    max_offset_m: float = 0.0035
    max_tilt_deg: float = 0.5
    pre_insert_m: float = 0.006
    step_m: float = 0.001
    step_speed_mps: float = 0.02
    settle_ticks: int = 3
    average_ticks: int = 3
    max_push_n: float = 40.0
    stall_steps: int = 3
    dt_s: float = 0.008
    contact_force_n: float = 2.0
    aligned_max_offset_m: float = 0.001


@dataclass
class ContactData:
    """``wrenches`` (N, 6) in the tool frame (N, N m) and ``labels`` (N,) 1 advance / 0 jammed,
    with the true lateral offset (m) and the episode index of each sample (samples of one
    episode are correlated: cross-validate by episode)."""

    wrenches: FloatArray
    labels: NDArray[np.int64]
    lateral_offset_m: FloatArray
    episodes: int
    episode_ids: NDArray[np.int64]


def _run_ticks(cell: ChargingCell, n: int, dt_s: float) -> list[FloatArray]:
    out = []
    for _ in range(n):
        cell.step(dt_s)
        out.append(cell.robot.state().wrench_tcp.copy())
    return out


def _episode(cell: ChargingCell, rng: np.random.Generator, s: EpisodeSettings) -> tuple[list, list, list]:
    truth = cell.truth()
    port = truth.port2base
    radius = s.max_offset_m * np.sqrt(rng.uniform())
    angle = rng.uniform(0, 2 * np.pi)
    tilt = Rotation.from_rotvec(np.radians(rng.uniform(0, s.max_tilt_deg)) *
                                np.array([np.cos(rng.uniform(0, 2 * np.pi)), np.sin(rng.uniform(0, 2 * np.pi)), 0.0]))
    offset = np.eye(4)
    offset[:3, :3] = tilt.as_matrix()
    offset[:3, 3] = (radius * np.cos(angle), radius * np.sin(angle), 0.0)
    start = port @ offset @ translation(z_m=-s.pre_insert_m)
    robot = cell.robot
    robot.move_linear(start, 0.1, 0.5)
    cell.run_until_settled()
    cell.run(0.2)
    robot.zero_ft()
    wrenches, depths, lateral = [], [], []
    z = -s.pre_insert_m
    stalled = 0
    while True:
        samples = _run_ticks(cell, s.average_ticks, s.dt_s)
        t = cell.truth()
        wrench = np.mean(samples, axis=0)
        wrenches.append(wrench)
        depths.append(t.insertion_depth_m)
        lateral.append(t.lateral_offset_m)
        if t.seated or -wrench[2] > s.max_push_n or stalled >= s.stall_steps:
            break
        z += s.step_m
        robot.move_linear(port @ offset @ translation(z_m=z), s.step_speed_mps, 0.5)
        while cell.robot.state().motion is MotionStatus.MOVING:
            cell.step(s.dt_s)
        _run_ticks(cell, s.settle_ticks, s.dt_s)
        progressed = cell.truth().insertion_depth_m - t.insertion_depth_m > 0.5 * s.step_m
        stalled = 0 if progressed else stalled + 1
    return wrenches, depths, lateral


def collect_contact_data(samples: int = 400, seed: int = 0, config: CellConfig | None = None,
                         settings: EpisodeSettings = EpisodeSettings()) -> ContactData:
    """Run insertion episodes in the cell until ``samples`` in-contact samples are collected.
    Blocks (simulation; ~0.7 s wall per episode)."""
    base = config or CellConfig()
    rng = np.random.default_rng(seed)
    wrenches: list[FloatArray] = []
    labels: list[int] = []
    lateral: list[float] = []
    episode_ids: list[int] = []
    episodes = 0
    limits = SafetyLimits(max_force_n=200.0)
    while len(labels) < samples:
        cell_seed = int(rng.integers(0, 2**31 - 1))
        with ChargingCell(base, seed=cell_seed, limits=limits) as cell:
            cell.set_cover_angle_deg(base.cover.open_deg)
            ws, ds, lat = _episode(cell, rng, settings)
        episodes += 1
        for i, (wrench, offset) in enumerate(zip(ws, lat, strict=True)):
            if np.linalg.norm(wrench[:3]) < settings.contact_force_n:
                continue  # no contact: nothing to classify
            seated_or_progress = (i + 1 == len(ws) and offset <= settings.aligned_max_offset_m) or (
                i + 1 < len(ws) and ds[i + 1] - ds[i] > 0.5 * settings.step_m)
            labels.append(1 if offset <= settings.aligned_max_offset_m and seated_or_progress else 0)
            wrenches.append(wrench)
            lateral.append(offset)
            episode_ids.append(episodes - 1)
    n = samples
    return ContactData(np.array(wrenches[:n]), np.array(labels[:n], dtype=np.int64), np.array(lateral[:n]), episodes,
                       np.array(episode_ids[:n], dtype=np.int64))

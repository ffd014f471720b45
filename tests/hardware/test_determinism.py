"""Same config + same seed -> bit-identical runs; another seed -> another scene."""

from __future__ import annotations

import numpy as np
import pytest

from hardware.sim.cell import ChargingCell
from hardware.sim.config import CellConfig
from tests.hardware.helpers import DT, waypoint

pytestmark = pytest.mark.sim
CONFIG = CellConfig.model_validate({"randomization": {"enabled": True}})


def record(seed: int) -> dict[str, np.ndarray]:
    """Guarded touch on the cover of a randomized scene; joints and wrench every tick."""
    with ChargingCell(CONFIG, seed=seed) as cell:
        q, wrench = [], []
        cell.robot.move_linear(waypoint(cell, "approach"), 0.15, 0.8)
        for _ in range(int(2.0 / DT)):
            cell.step(DT)
        cell.robot.move_linear(waypoint(cell, "touch"), 0.03, 0.5, stop_on_force_n=5.0)
        for _ in range(int(1.5 / DT)):
            cell.step(DT)
            st = cell.robot.state()
            q.append(st.q_rad)
            wrench.append(st.wrench_tcp)
        return {"q": np.array(q), "wrench": np.array(wrench),
                "port": cell.truth().port2base, "image": cell.capture().image_rgb}


def test_same_seed_gives_identical_runs_and_other_seeds_differ() -> None:
    a, b, c = record(11), record(11), record(12)
    assert np.array_equal(a["q"], b["q"])
    assert np.array_equal(a["wrench"], b["wrench"])
    assert np.array_equal(a["image"], b["image"])
    assert np.min(np.abs(a["wrench"][:, 2])) < 1.0 < np.max(np.abs(a["wrench"][:, 2]))  # contact
    assert not np.allclose(a["port"], c["port"])
    assert np.max(np.abs(a["q"] - c["q"])) > 1e-3
    assert not np.array_equal(a["wrench"], c["wrench"])

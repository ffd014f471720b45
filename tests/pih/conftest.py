"""Fixtures of the peg-in-hole tests."""

from __future__ import annotations

import pytest

from hardware.sim.config import CellConfig
from hardware.sim.pih.faceplate import faceplate_mesh
from perception.pointcloud import PartModel


def pih_config(peg: str = "round", randomized: bool = True) -> CellConfig:
    """The peg-in-hole cell settings of the missions (randomization on)."""
    return CellConfig.model_validate({"layout": "peg_in_hole", "peg_in_hole": {
        "peg": {"shape": peg}, "randomization": {"enabled": randomized}}})


@pytest.fixture(scope="session")
def faceplate_model() -> PartModel:
    cfg = pih_config()
    v, f = faceplate_mesh(cfg.peg_in_hole.faceplate)
    return PartModel.from_mesh("faceplate", v, f)

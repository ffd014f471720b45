"""Fixtures of the hardware tests (one PyBullet cell per module)."""

from __future__ import annotations

import pytest

from hardware.sim.cell import ChargingCell


@pytest.fixture(scope="module")
def cell():
    c = ChargingCell(seed=1)
    yield c
    c.close()

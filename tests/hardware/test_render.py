"""The wrist camera's render process (wall-clock runs) draws what the cell itself draws: the
same pixels for the same scene, with the field's lens and exposure and the camera faults; and
it never makes the caller wait."""

from __future__ import annotations

import time

import numpy as np
import pytest

from hardware.capabilities import FrameRequests, ReadyFrame
from hardware.sim.cell import ChargingCell
from hardware.sim.config import CellConfig
from tests.hardware.helpers import move, waypoint

pytestmark = pytest.mark.sim
FIELD = CellConfig.model_validate({"randomization": {"enabled": True}, "field": {"preset": "field"}})


@pytest.fixture(scope="module")
def field_cell():
    with ChargingCell(FIELD, seed=7) as cell:
        move(cell, waypoint(cell, "approach"))
        cell.set_cover_angle_deg(20.0)
        yield cell


def test_render_process_draws_the_cells_pixels_with_the_field_and_the_occluder(field_cell: ChargingCell) -> None:
    cell = field_cell
    cell.faults.add("tag_occluded", 0.0)       # the grey card over the tag: a body the copy must mirror
    cell.faults.add("port_moved", 0.0, offset_m=(0.0, 0.004, -0.003))
    cell.faults.update(cell.time_s)
    reference = cell.render(noise=False)        # the cell's first frame: the field's first exposure gain
    cell.start_render_process()
    renderer = cell._renderer
    assert renderer is not None
    image = renderer.result(renderer.request(cell.scene_state(noise=False)))
    assert np.array_equal(image, reference)
    # the card is in the picture: the tag's texture is gone from the middle of the frame
    assert image.std() > 5

    # the robot's frames now come from the process, with the exposure time of the request
    t0 = time.perf_counter()
    pending = cell.robot.request_frame()
    requested_s = time.perf_counter() - t0
    frame = pending.result(timeout_s=30.0)
    assert frame.time_s == cell.time_s and frame.image_rgb.shape == reference.shape
    assert requested_s < 0.05                    # a request never waits for the render (~0.2 ms; a loose bound)
    assert frame.image_rgb.std() > 5


def test_a_blackout_at_the_exposure_gives_a_black_frame(field_cell: ChargingCell) -> None:
    cell = field_cell
    cell.start_render_process()
    window = cell.faults.add("camera_blackout", cell.time_s, duration_s=0.01)
    cell.faults.update(cell.time_s)
    pending = cell.robot.request_frame()
    cell.run(0.016)                              # the window closes before the frame arrives
    assert not cell.faults.active("camera_blackout", cell.time_s) and window.closed
    assert not pending.result(timeout_s=30.0).image_rgb.any()
    assert cell.robot.capture().image_rgb.any()


def test_closing_the_cell_ends_the_render_process() -> None:
    with ChargingCell(seed=2) as cell:
        assert isinstance(cell.robot, FrameRequests)  # as fast as possible: rendered at once, here
        assert isinstance(cell.robot.request_frame(), ReadyFrame)
        cell.start_render_process()
        renderer = cell._renderer
        assert renderer is not None
        assert renderer.result(renderer.request(cell.scene_state())).any()
    assert renderer._proc.poll() is not None

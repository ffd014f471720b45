"""The simulated charging cell (PyBullet): UR5 + F/T sensor + compliant plug + wrist camera in
front of a charging port with a swivel cover. See ``docs/hardware.md``."""

from hardware.sim.quiet import import_pybullet_quietly

import_pybullet_quietly()


from hardware.sim.cell import ChargingCell, Truth
from hardware.sim.config import CellConfig
from hardware.sim.port import tcp2port_waypoints
from hardware.sim.randomize import Scenario, make_scenario
from hardware.sim.scene import tag_image
from hardware.sim.textures import aruco_tag_image, chessboard_image, tag_template_image

__all__ = [
    "CellConfig",
    "ChargingCell",
    "Scenario",
    "Truth",
    "aruco_tag_image",
    "chessboard_image",
    "make_scenario",
    "tag_image",
    "tag_template_image",
    "tcp2port_waypoints",
]

"""Helpers for the hardware tests: drive the PyBullet cell in the true port frame."""

from __future__ import annotations

import numpy as np

from hardware.interface import MotionStatus
from hardware.sim.cell import ChargingCell
from hardware.sim.port import tcp2port_waypoints

DT = 0.008  # 125 Hz control


def port_pose(cell: ChargingCell, tcp2port: np.ndarray) -> np.ndarray:
    """TCP target in base for a pose in the (true) port frame."""
    return cell.truth().port2base @ tcp2port


def waypoint(cell: ChargingCell, name: str, dx: float = 0.0, dy: float = 0.0,
             dz: float = 0.0) -> np.ndarray:
    """A named waypoint of the nominal mission (port frame), shifted by (dx, dy, dz) m."""
    pose = tcp2port_waypoints(cell.config)[name].copy()
    pose[:3, 3] += (dx, dy, dz)
    return port_pose(cell, pose)


def move(cell: ChargingCell, tcp2base: np.ndarray, speed_mps: float = 0.1,
         guard_n: float | None = None, timeout_s: float = 20.0) -> tuple[MotionStatus, np.ndarray]:
    """Run a linear move to completion; return the final status and the peak |wrench| (6,)."""
    cell.robot.move_linear(tcp2base, speed_mps, 0.5, stop_on_force_n=guard_n)
    peak = np.zeros(6)
    for _ in range(int(timeout_s / DT)):
        if cell.robot.state().motion is not MotionStatus.MOVING:
            break
        cell.step(DT)
        peak = np.maximum(peak, np.abs(cell.robot.state().wrench_tcp))
    return cell.robot.state().motion, peak


def at_port(cell: ChargingCell, x_m: float, y_m: float, z_m: float) -> np.ndarray:
    """TCP target in base at port-frame point (x, y, z), TCP axes parallel to the port's."""
    pose = cell.truth().port2base.copy()
    pose[:3, 3] = pose[:3, :3] @ np.array([x_m, y_m, z_m]) + pose[:3, 3]
    return pose


def tcp_in_port(cell: ChargingCell) -> np.ndarray:
    """Measured (nominal) TCP position in the true port frame, m, shape (3,)."""
    return (np.linalg.inv(cell.truth().port2base) @ cell.robot.state().tcp2base)[:3, 3]

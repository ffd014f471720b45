"""The tool on the UR5 flange: F/T sensor body, compliant mount, plug (TCP at its tip), and
the wrist camera housing.

Chain (flange = ``tool0``, z out of the flange)::

    tool0 -[ft_joint, fixed, F/T sensing]-> ft_sensor (HEX-70 body + adapter, 50 mm long)
          -[mount_x, mount_y, mount_z: prismatic]-[mount_rx, mount_ry: revolute]-> plug
          -[tcp_joint, fixed]-> tcp (plug tip)
    tool0 -[camera_joint, fixed]-> camera (optical frame, visual only)

The five mount joints carry explicit spring-damper torques applied every physics substep
(``tau = -k q - c qd``), so the stiffness is exactly the configured one; their travel ends at
URDF joint limits. The compliance centre (all five joint origins) sits at the plug's centre
of mass, half the plug length in front of its base (the base is ``MOUNT_BASE_Z_M`` in front of
the flange): translations and tilts then decouple, which keeps the explicit springs stable.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p

from hardware.sim.config import CellConfig
from hardware.sim.urdf import Joint, Link, Shape, cylinder_inertia, np_pose
from hardware.transforms import FloatArray, skew, translation

SENSOR_RADIUS_M = 0.035
SENSOR_HEIGHT_M = 0.032
MOUNT_BASE_Z_M = 0.05
#: PyBullet reports a joint's reaction wrench at the child link's centre of mass (its
#: inertial frame); the sensor body's COM is on the flange axis at this height.
SENSOR_COM_Z_M = 0.025
MOUNT_JOINTS = ("mount_x", "mount_y", "mount_z", "mount_rx", "mount_ry")
_SMALL_MASS_KG = 0.005
_SMALL_INERTIA = (1e-6, 1e-6, 1e-6)


def tcp2flange_nominal(cfg: CellConfig) -> FloatArray:
    """Nominal TCP (plug tip, mount undeflected) in the flange frame, shape (4, 4)."""
    return translation(z_m=MOUNT_BASE_Z_M + cfg.plug.length_m)


def tool_links_joints(cfg: CellConfig, camera2flange: FloatArray) -> tuple[list[Link], list[Joint]]:
    """Links and joints to append to the UR5 URDF below ``tool0``."""
    mt, pl, sk = cfg.mount, cfg.plug, cfg.socket
    sensor = Link("ft_sensor", cfg.ft.sensor_mass_kg, np_pose(None, (0, 0, SENSOR_COM_Z_M)),
                  cylinder_inertia(cfg.ft.sensor_mass_kg, SENSOR_RADIUS_M, 0.05), [
                      Shape("cylinder", np_pose(None, (0, 0, SENSOR_HEIGHT_M / 2)),
                            (SENSOR_RADIUS_M, SENSOR_HEIGHT_M), rgba=(0.7, 0.7, 0.72, 1.0)),
                      Shape("box", np_pose(None, (0, 0, (SENSOR_HEIGHT_M + MOUNT_BASE_Z_M) / 2)),
                            (0.04, 0.04, MOUNT_BASE_Z_M - SENSOR_HEIGHT_M - 0.001),
                            rgba=(0.2, 0.2, 0.22, 1.0))])
    radius = sk.plug_diameter_m / 2
    if sk.plug_shape == "square":
        plug_shape = Shape("box", np.eye(4),
                           (sk.plug_diameter_m, sk.plug_diameter_m, pl.length_m),
                           rgba=(0.9, 0.9, 0.9, 1.0))
    else:
        plug_shape = Shape("cylinder", np.eye(4), (radius, pl.length_m), rgba=(0.9, 0.9, 0.9, 1.0))
    plug = Link("plug", pl.mass_kg, None,
                cylinder_inertia(pl.mass_kg, radius, pl.length_m), [plug_shape])
    small = [Link(f"{n}_link", _SMALL_MASS_KG, None, _SMALL_INERTIA) for n in MOUNT_JOINTS[:-1]]
    tcp = Link("tcp", 1e-4, None, (1e-9, 1e-9, 1e-9))
    camera = Link("camera", 1e-4, None, (1e-9, 1e-9, 1e-9), [
        Shape("box", np_pose(None, (0, 0, -0.015)), (0.032, 0.032, 0.03),
              rgba=(0.1, 0.1, 0.1, 1.0), collide=False)])
    lat, ax, tilt = mt.lateral_travel_m, mt.axial_travel_m, math.radians(mt.tilt_travel_deg)
    chain = ["ft_sensor", *(lk.name for lk in small), "plug"]
    axes = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 0, 0), (0, 1, 0)]
    travel = [lat, lat, ax, tilt, tilt]
    joints = [Joint("ft_joint", "fixed", "tool0", "ft_sensor")]
    for i, name in enumerate(MOUNT_JOINTS):
        kind = "prismatic" if i < 3 else "revolute"
        origin = translation(z_m=MOUNT_BASE_Z_M + pl.length_m / 2) if i == 0 else None
        joints.append(Joint(name, kind, chain[i], chain[i + 1], origin, axes[i],
                            (-travel[i], travel[i])))
    joints.append(Joint("tcp_joint", "fixed", "plug", "tcp", translation(z_m=pl.length_m / 2)))
    joints.append(Joint("camera_joint", "fixed", "tool0", "camera", camera2flange))
    return [sensor, *small, plug, tcp, camera], joints


class CompliantTool:
    """Runtime of the tool: spring-damper torques on the mount joints and the raw F/T reading.

    Args:
        client, robot: PyBullet ids; joint_index: name -> joint index of the robot body.
        cfg: cell config; ft_bias: (6,) sensor bias [N, N m]; dt_s: physics step, s.
    """

    def __init__(self, client: int, robot: int, joint_index: dict[str, int], cfg: CellConfig,
                 ft_bias: FloatArray, dt_s: float) -> None:
        self.client, self.robot = client, robot
        self.mount_ids = [joint_index[n] for n in MOUNT_JOINTS]
        self.ft_id = joint_index["ft_joint"]
        self._read_ids = [*self.mount_ids, self.ft_id]
        mt, pl = cfg.mount, cfg.plug
        distal_kg = pl.mass_kg + _SMALL_MASS_KG * 2
        tilt_inertia = cylinder_inertia(pl.mass_kg, cfg.socket.plug_diameter_m / 2,
                                        pl.length_m)[0]
        self.stiffness = np.array([mt.lateral_stiffness_npm] * 2 + [mt.axial_stiffness_npm]
                                  + [mt.tilt_stiffness_nmprad] * 2)
        eff = np.array([distal_kg] * 3 + [tilt_inertia] * 2)
        # explicit damping is stable for c dt / m < 2; keep a margin of 2.5
        self.damping = np.minimum(2.0 * mt.damping_ratio * np.sqrt(self.stiffness * eff),
                                  0.8 * eff / dt_s)
        self.bias = np.asarray(ft_bias, float)
        self.alpha = 1.0 - math.exp(-2 * math.pi * cfg.ft.filter_cutoff_hz * dt_s)
        # the reading's reference point is the sensor COM; axes are the flange's
        self.tcp_in_sensor_m = tcp2flange_nominal(cfg)[:3, 3] - np.array([0, 0, SENSOR_COM_Z_M])
        self._to_tcp = np.eye(6)
        self._to_tcp[3:, :3] = -skew(self.tcp_in_sensor_m)  # M_tcp = M_s - r x F
        p.enableJointForceTorqueSensor(robot, self.ft_id, True, physicsClientId=client)
        p.setJointMotorControlArray(robot, self.mount_ids, p.VELOCITY_CONTROL,
                                    forces=[0.0] * 5, physicsClientId=client)
        self.filtered_sensor = np.zeros(6)
        self.mount_q = np.zeros(5)
        self.rest_q = np.zeros(5)
        """Rest position of the mount springs (x, y m; z m; rx, ry rad): zero, unless the plug
        slipped in the gripper (a fault of :mod:`hardware.sim.faults`)."""
        self._primed = False

    def substep(self) -> None:
        """Read the mount joints and the sensor joint, apply the spring torques for the next
        physics step and update the low-passed sensor-frame reading. ~15 us."""
        states = p.getJointStates(self.robot, self._read_ids, physicsClientId=self.client)
        q = np.array([s[0] for s in states[:5]])
        qd = np.array([s[1] for s in states[:5]])
        self.mount_q = q
        tau = -(self.stiffness * (q - self.rest_q) + self.damping * qd)
        p.setJointMotorControlArray(self.robot, self.mount_ids, p.TORQUE_CONTROL,
                                    forces=tau.tolist(), physicsClientId=self.client)
        # reaction = load the flange side exerts on the tool; the sensor reports the load on
        # the tool (environment + gravity + inertia): the negative of it.
        raw = np.array(states[5][2])
        if not self._primed:
            self.filtered_sensor, self._primed = -raw, True
        else:
            self.filtered_sensor -= self.alpha * (raw + self.filtered_sensor)

    def wrench_tcp(self, with_bias: bool = True) -> FloatArray:
        """Filtered reading as ``[F, M]`` (6,) on the tool in the nominal TCP frame, torque
        about the TCP origin (sensor and TCP axes are parallel), plus the bias."""
        out = self._to_tcp @ self.filtered_sensor
        return out + self.bias if with_bias else out

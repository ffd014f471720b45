"""UR kinematics with pinocchio: forward kinematics, Jacobian, damped-least-squares IK.

Models: ``ur5`` (CB3) from example-robot-data's URDF (meshes, limits: the simulated cell's
arm), ``ur5e`` built from Universal Robots' published DH parameters (:data:`UR_DH`; a
kinematic model: no inertias). A test checks the DH builder against the UR5 URDF.

Frames: ``base`` is the UR controller's base frame (the URDF link ``base``, z up, rotated
180 deg about z from ``base_link``; the DH frame 0); ``flange`` is ``tool0``; ``tcp`` is
``flange`` moved by a constant ``tcp2flange`` (the plug tip). All poses are 4x4 matrices in
metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from hardware.assets import ur5_urdf_path, write_cached
from hardware.errors import UnreachableError
from hardware.transforms import FloatArray, invert

N_JOINTS = 6
UR5_JOINT_LIMITS_RAD = ((-2 * math.pi, 2 * math.pi), (-2 * math.pi, 2 * math.pi), (-math.pi, math.pi),
                        (-2 * math.pi, 2 * math.pi), (-2 * math.pi, 2 * math.pi), (-2 * math.pi, 2 * math.pi))
"""(lower, upper) range of each UR5 joint, rad, as in example-robot-data's URDF (a test checks)."""
JOINT_NAMES = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)


@dataclass(frozen=True)
class DhParameters:
    """Standard DH parameters of a UR arm (Universal Robots' table), metres and rad:
    ``T_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``; frame 0 is the controller's ``base``,
    frame 6 its ``tool0``."""

    d_m: tuple[float, ...]
    a_m: tuple[float, ...]
    alpha_rad: tuple[float, ...]


_ALPHA = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)
#: Universal Robots' DH tables ("DH parameters for calculations of kinematics and dynamics")
UR_DH = {
    "ur5": DhParameters((0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823), (0.0, -0.425, -0.39225, 0.0, 0.0, 0.0), _ALPHA),
    "ur5e": DhParameters((0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996), (0.0, -0.425, -0.3922, 0.0, 0.0, 0.0), _ALPHA),
}
#: the models :class:`Ur5Kinematics` builds
ROBOT_MODELS = ("ur5", "ur5e")
_UR5E_SPEED_RADPS = math.pi  # 180 deg/s on every joint (UR5e datasheet)
_UR5E_TORQUE_NM = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)


def model_from_dh(dh: DhParameters, speed_radps: float, torque_nm: tuple[float, ...]) -> pin.Model:
    """A pinocchio model of a 6R arm from DH parameters: joints named as the UR URDF's, frames
    ``base`` (the universe) and ``tool0``; joint limits as UR's (+-2 pi, the elbow +-pi)."""
    model = pin.Model()
    parent, placement = 0, pin.SE3.Identity()
    for i, name in enumerate(JOINT_NAMES):
        parent = model.addJoint(parent, pin.JointModelRZ(), placement, name,
                                np.array([torque_nm[i]]), np.array([speed_radps]),
                                np.array([UR5_JOINT_LIMITS_RAD[i][0]]), np.array([UR5_JOINT_LIMITS_RAD[i][1]]))
        model.appendBodyToJoint(parent, pin.Inertia.Zero(), pin.SE3.Identity())
        rx = pin.SE3(pin.utils.rotate("x", dh.alpha_rad[i]), np.zeros(3))
        placement = pin.SE3(np.eye(3), np.array([dh.a_m[i], 0.0, dh.d_m[i]])) * rx
    model.addFrame(pin.Frame("base", 0, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    model.addFrame(pin.Frame("tool0", parent, 0, placement, pin.FrameType.OP_FRAME))
    return model


def dh_urdf(robot_model: str) -> Path:
    """A URDF of ``robot_model``'s DH chain for the 3D view (cylinders for the links, joints
    named as UR's; root link ``base``, last link ``tool0``), written once into the cache dir."""
    dh = UR_DH[robot_model]
    links, joints = ['<link name="base"/>'], []
    parent, origin = "base", (0.0, 0.0, 0.0, 0.0)  # x, y, z, roll of the joint in its parent
    for i, name in enumerate(JOINT_NAMES):
        child = name.replace("_joint", "_link")
        seg = np.array([dh.a_m[i], 0.0, dh.d_m[i]])  # to the next joint, in this link's frame
        length = float(np.linalg.norm(seg))
        visual = '<visual><geometry><cylinder radius="0.045" length="0.12"/></geometry></visual>'
        if length > 1e-6:
            axis = seg / length
            pitch = math.atan2(axis[0], axis[2])  # a cylinder's z turned onto the segment (in x-z)
            mid = seg / 2
            visual += (f'<visual><origin xyz="{mid[0]:.6f} 0 {mid[2]:.6f}" rpy="0 {pitch:.6f} 0"/>'
                       f'<geometry><cylinder radius="0.035" length="{length:.6f}"/></geometry></visual>')
        links.append(f'<link name="{child}">{visual}</link>')
        lo, hi = UR5_JOINT_LIMITS_RAD[i]
        joints.append(f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
                      f'<origin xyz="{origin[0]:.9f} {origin[1]:.9f} {origin[2]:.9f}" rpy="{origin[3]:.9f} 0 0"/>'
                      f'<axis xyz="0 0 1"/><limit lower="{lo:.6f}" upper="{hi:.6f}" effort="150" velocity="3.14"/>'
                      '</joint>')
        parent, origin = child, (dh.a_m[i], 0.0, dh.d_m[i], dh.alpha_rad[i])
    links.append('<link name="tool0"/>')
    joints.append(f'<joint name="flange_fixed" type="fixed"><parent link="{parent}"/><child link="tool0"/>'
                  f'<origin xyz="{origin[0]:.9f} {origin[1]:.9f} {origin[2]:.9f}" rpy="{origin[3]:.9f} 0 0"/></joint>')
    text = f'<?xml version="1.0"?>\n<robot name="{robot_model}">{"".join(links)}{"".join(joints)}</robot>\n'
    return write_cached(f"{robot_model}-dh", ".urdf", text.encode())


_NEAR_RAD = 0.2
"""How far (rad, any joint) :meth:`Ur5Kinematics.ik_near`'s Newton steps may end from their
guess; beyond, the damped solver decides (the branches of a UR's IK are much farther apart)."""


@dataclass(frozen=True)
class IkResult:
    """Outcome of :meth:`Ur5Kinematics.ik`.

    Attributes:
        q_rad: joint solution, rad, shape (6,).
        pos_err_m: remaining TCP position error, metres.
        rot_err_rad: remaining TCP rotation error, rad.
        iterations: iterations used.
    """

    q_rad: FloatArray
    pos_err_m: float
    rot_err_rad: float
    iterations: int


class Ur5Kinematics:
    """Pinocchio model of a UR arm plus a TCP frame: the UR5 (example-robot-data
    ``ur5_robot.urdf``) or the UR5e (UR's DH table).

    Args:
        tcp2flange: pose of the TCP in the flange frame, shape (4, 4), metres.
        q_min_rad, q_max_rad: joint limits used by IK, rad, shape (6,); default the model's.
        robot_model: ``"ur5"`` or ``"ur5e"`` (:data:`ROBOT_MODELS`).
    """

    def __init__(
        self,
        tcp2flange: FloatArray | None = None,
        q_min_rad: FloatArray | None = None,
        q_max_rad: FloatArray | None = None,
        robot_model: str = "ur5",
    ) -> None:
        if robot_model not in ROBOT_MODELS:
            raise ValueError(f"robot_model: expected one of {', '.join(ROBOT_MODELS)}, got {robot_model!r}")
        self.robot_model = robot_model
        if robot_model == "ur5":
            self.model = pin.buildModelFromUrdf(str(ur5_urdf_path()))
        else:
            self.model = model_from_dh(UR_DH[robot_model], _UR5E_SPEED_RADPS, _UR5E_TORQUE_NM)
        self.data = self.model.createData()
        self.tcp2flange = np.eye(4) if tcp2flange is None else np.asarray(tcp2flange, float)
        self._flange_id = self.model.getFrameId("tool0")
        self._base_id = self.model.getFrameId("base")
        flange_frame = self.model.frames[self._flange_id]
        tcp_placement = flange_frame.placement * pin.SE3(self.tcp2flange)
        self._tcp_id = self.model.addFrame(
            pin.Frame("tcp", flange_frame.parentJoint, tcp_placement, pin.FrameType.OP_FRAME)
        )
        self.data = self.model.createData()
        q0 = pin.neutral(self.model)
        pin.framesForwardKinematics(self.model, self.data, q0)
        # world (URDF root) -> base: constant
        self.world2base = invert(self.data.oMf[self._base_id].homogeneous)
        self._base2world = invert(self.world2base)
        self.q_min_rad = (
            self.model.lowerPositionLimit.copy() if q_min_rad is None else np.asarray(q_min_rad)
        )
        self.q_max_rad = (
            self.model.upperPositionLimit.copy() if q_max_rad is None else np.asarray(q_max_rad)
        )
        self.velocity_limit_radps = self.model.velocityLimit.copy()
        self.effort_limit_nm = self.model.effortLimit.copy()

    # -- forward kinematics -------------------------------------------------------------
    def flange2base(self, q_rad: FloatArray) -> FloatArray:
        """Flange (``tool0``) pose in ``base`` for joints ``q_rad`` (6,), shape (4, 4)."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q_rad, float))
        return self.world2base @ self.data.oMf[self._flange_id].homogeneous

    def tcp2base(self, q_rad: FloatArray) -> FloatArray:
        """TCP pose in ``base`` for joints ``q_rad`` (6,), shape (4, 4), metres."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q_rad, float))
        return self.world2base @ self.data.oMf[self._tcp_id].homogeneous

    def link2base(self, q_rad: FloatArray, link_name: str) -> FloatArray:
        """Pose of a URDF link (e.g. ``"wrist_2_link"``) in ``base``, shape (4, 4)."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q_rad, float))
        return self.world2base @ self.data.oMf[self.model.getFrameId(link_name)].homogeneous

    def jacobian_tcp(self, q_rad: FloatArray) -> FloatArray:
        """TCP Jacobian, shape (6, 6): maps joint rates (rad/s) to the TCP twist
        ``[v, w]`` (m/s, rad/s) expressed in ``base`` (TCP origin as reference point)."""
        q = np.asarray(q_rad, float)
        jac_world = pin.computeFrameJacobian(
            self.model, self.data, q, self._tcp_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        rot = self.world2base[:3, :3]
        out = np.empty((6, N_JOINTS))
        out[:3] = rot @ jac_world[:3]
        out[3:] = rot @ jac_world[3:]
        return out

    # -- inverse kinematics -------------------------------------------------------------
    def ik(
        self,
        tcp2base: FloatArray,
        q_seed_rad: FloatArray,
        tol_pos_m: float = 1e-9,
        tol_rot_rad: float = 1e-9,
        max_iterations: int = 200,
        damping: float = 1e-3,
        accept_pos_m: float = 1e-6,
        accept_rot_rad: float = 1e-6,
    ) -> IkResult:
        """Damped-least-squares IK for a TCP pose (4, 4) in ``base``, seeded from
        ``q_seed_rad`` (6,) (so it picks the solution branch of the seed).

        Joint limits are handled by clamping each iterate into ``[q_min_rad, q_max_rad]``.
        Raises :class:`UnreachableError` when the remaining error exceeds ``accept_pos_m`` /
        ``accept_rot_rad`` after ``max_iterations``. Blocks for ~10-200 us.
        """
        target_world = pin.SE3(invert(self.world2base) @ np.asarray(tcp2base, float))
        q = np.clip(np.asarray(q_seed_rad, float).copy(), self.q_min_rad, self.q_max_rad)
        model, data, fid = self.model, self.data, self._tcp_id
        err = np.zeros(6)
        it = 0
        for _it in range(1, max_iterations + 1):
            pin.framesForwardKinematics(model, data, q)
            current = data.oMf[fid]
            err = pin.log6(current.actInv(target_world)).vector  # in the TCP (local) frame
            if np.linalg.norm(err[:3]) < tol_pos_m and np.linalg.norm(err[3:]) < tol_rot_rad:
                break
            jac = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL)
            lam2 = damping**2 if np.linalg.norm(err) > 1e-4 else 1e-12
            dq = jac.T @ np.linalg.solve(jac @ jac.T + lam2 * np.eye(6), err)
            step = np.linalg.norm(dq)
            if step > 0.5:
                dq *= 0.5 / step
            q = np.clip(q + dq, self.q_min_rad, self.q_max_rad)
        pos_err = float(np.linalg.norm(err[:3]))
        rot_err = float(np.linalg.norm(err[3:]))
        if pos_err > accept_pos_m or rot_err > accept_rot_rad:
            target = np.round(np.asarray(tcp2base)[:3, 3], 4).tolist()
            seed = np.round(np.asarray(q_seed_rad, float), 3).tolist()
            raise UnreachableError(
                f"expected an IK solution within {accept_pos_m:g} m / {accept_rot_rad:g} rad "
                f"for TCP target position {target} m in base (seed q={seed} rad); "
                f"best found leaves {pos_err:.2e} m / {rot_err:.2e} rad"
            )
        return IkResult(q_rad=q, pos_err_m=pos_err, rot_err_rad=rot_err, iterations=it)

    def ik_near(self, tcp2base: FloatArray, q_guess_rad: FloatArray, tol_m: float = 1e-7,
                max_iterations: int = 8) -> FloatArray:
        """Joints (6,) for a TCP pose (4, 4) in ``base`` close to ``q_guess_rad`` (within a few
        mm / degrees, e.g. the next sample of a path from a first-order prediction): undamped
        Newton steps to ``tol_m`` (and ``tol_m`` rad), ~15 us each. Falls back to :meth:`ik`
        (damped, clamped, the seed's branch) when they do not converge, leave the joint limits
        or end farther than ``_NEAR_RAD`` from the guess; raises :class:`UnreachableError` as it
        does. For checks along a path, not for commanding the arm. Blocks ~20-60 us."""
        target_world = pin.SE3(self._base2world @ np.asarray(tcp2base, float))
        q = np.asarray(q_guess_rad, float)
        model, data, fid, tol2 = self.model, self.data, self._tcp_id, tol_m * tol_m
        for _ in range(max_iterations):
            pin.framesForwardKinematics(model, data, q)
            err = pin.log6(data.oMf[fid].actInv(target_world)).vector
            if err[:3] @ err[:3] < tol2 and err[3:] @ err[3:] < tol2:
                # within the limits and near the guess: the guess's solution, not another branch
                if (np.all(q >= self.q_min_rad) and np.all(q <= self.q_max_rad)
                        and np.max(np.abs(q - q_guess_rad)) < _NEAR_RAD):
                    return q
                break
            try:
                q = q + np.linalg.solve(pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL), err)
            except np.linalg.LinAlgError:
                break
        return self.ik(tcp2base, q_guess_rad).q_rad

    def manipulability(self, q_rad: FloatArray) -> float:
        """Yoshikawa manipulability ``sqrt(det(J J^T))`` of the TCP Jacobian (0 at a
        singularity)."""
        jac = self.jacobian_tcp(q_rad)
        return float(np.sqrt(max(np.linalg.det(jac @ jac.T), 0.0)))

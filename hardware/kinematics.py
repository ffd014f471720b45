"""UR5 kinematics with pinocchio: forward kinematics, Jacobian, damped-least-squares IK.

Frames: ``base`` is the UR controller's base frame (the URDF link ``base``, z up, rotated
180 deg about z from ``base_link``); ``flange`` is ``tool0``; ``tcp`` is ``flange`` moved by a
constant ``tcp2flange`` (the plug tip). All poses are 4x4 matrices in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from hardware.assets import ur5_urdf_path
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
    """Pinocchio model of the UR5 (example-robot-data ``ur5_robot.urdf``) plus a TCP frame.

    Args:
        tcp2flange: pose of the TCP in the flange frame, shape (4, 4), metres.
        q_min_rad, q_max_rad: joint limits used by IK, rad, shape (6,); default the URDF's.
    """

    def __init__(
        self,
        tcp2flange: FloatArray | None = None,
        q_min_rad: FloatArray | None = None,
        q_max_rad: FloatArray | None = None,
    ) -> None:
        self.model = pin.buildModelFromUrdf(str(ur5_urdf_path()))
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

    def manipulability(self, q_rad: FloatArray) -> float:
        """Yoshikawa manipulability ``sqrt(det(J J^T))`` of the TCP Jacobian (0 at a
        singularity)."""
        jac = self.jacobian_tcp(q_rad)
        return float(np.sqrt(max(np.linalg.det(jac @ jac.T), 0.0)))

"""A scripted demonstrator for the simulated table: the paper's teaching strategy, played the way
a person teleoperating the arm would, with tremor, uneven speed and hesitation.

Round peg (the paper's Fig. 4): start with the peg tilted ~20 deg, its lowest rim point just
inside the hole's far edge, 12 mm above the plate; move down until the peg touches the hole's
edge (a force event); pause; rotate about the contact point until the axes align; pause; insert
to the bottom while yielding to side forces; hold.

Square peg (Fig. 5): the peg tilted ~20 deg about the hole's diagonal so one corner is lowest,
that corner 20 mm above the hole centre; move the corner toward the hole's corner until the
peg's edge touches it; rotate about the touch point until the peg's side meets the hole's edge
(a second force event); keep contact and rotate until the axes align; insert; hold.

The demonstrator sees the scene as a person does: the true hole pose and where the peg really
sits in the gripper (``tip2tcp``). It produces a target for the TCP every tick; the caller
streams it to the robot (:class:`~skills.pih.servo.PoseServo`) and records the robot's state.
Human-like behaviour: a smooth random tremor (Ornstein-Uhlenbeck, ~0.15 mm, ~0.1 deg), a speed
factor of 0.7-1.3 per motion, minimum-jerk motions with a random mid-motion stop, and pauses of
0.3-0.9 s between steps, all from one seeded generator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from hardware.transforms import invert, translation

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PegGeometry:
    """What the demonstrator needs of the peg and the hole (metres)."""

    shape: str  # round | square
    peg_width_m: float  # diameter or side
    hole_width_m: float
    chamfer_m: float
    depth_m: float  # hole depth (plate thickness): the bottom is the table


def _rot(axis: FloatArray, angle: float) -> FloatArray:
    a = np.asarray(axis, float)
    return Rotation.from_rotvec(a / np.linalg.norm(a) * angle).as_matrix()


def _pose(rot: FloatArray, pos: FloatArray) -> FloatArray:
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = pos
    return out


def _exp(v: FloatArray) -> FloatArray:
    """Rotation matrix of a rotation vector (Rodrigues)."""
    angle = math.sqrt(float(v @ v))
    k = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    if angle < 1e-12:
        return np.eye(3) + k
    return np.eye(3) + (math.sin(angle) / angle) * k + ((1.0 - math.cos(angle)) / angle ** 2) * (k @ k)


def min_jerk(u: float) -> float:
    """Minimum-jerk progress in [0, 1] for normalized time ``u``."""
    u = min(max(u, 0.0), 1.0)
    return u ** 3 * (10 - 15 * u + 6 * u * u)


class _Motion:
    """A tip motion in the hole frame from ``start`` to ``goal`` (both (4, 4)), optionally a
    rotation about ``pivot`` (3,), in ``duration_s``, with an optional mid-motion stop."""

    def __init__(self, start: FloatArray, goal: FloatArray, duration_s: float, stop_at: float | None,
                 stop_s: float, pivot: FloatArray | None = None) -> None:
        self.start, self.goal = start, goal
        self.duration_s = max(duration_s, 0.05)
        self.stop_at, self.stop_s = stop_at, stop_s
        self.pivot = pivot
        self._turn = Rotation.from_matrix(goal[:3, :3] @ start[:3, :3].T).as_rotvec()  # slerp as a rotation vector

    @property
    def total_s(self) -> float:
        return self.duration_s + (self.stop_s if self.stop_at is not None else 0.0)

    def progress(self, t: float) -> float:
        if self.stop_at is None:
            return min_jerk(t / self.duration_s)
        t_stop = self.stop_at * self.duration_s
        if t < t_stop:
            return self.stop_at * min_jerk(t / t_stop)
        if t < t_stop + self.stop_s:
            return self.stop_at
        rest = self.duration_s - t_stop
        return self.stop_at + (1 - self.stop_at) * min_jerk((t - t_stop - self.stop_s) / rest)

    def pose(self, t: float) -> FloatArray:
        u = self.progress(t)
        rot = _exp(u * self._turn) @ self.start[:3, :3]
        if self.pivot is None:
            return _pose(rot, (1 - u) * self.start[:3, 3] + u * self.goal[:3, 3])
        # turn about the pivot (fixed in the hole frame), plus a share of any extra translation
        lever = self.start[:3, 3] - self.pivot
        turned_goal = self.pivot + (self.goal[:3, :3] @ self.start[:3, :3].T) @ lever
        extra = self.goal[:3, 3] - turned_goal
        return _pose(rot, self.pivot + (rot @ self.start[:3, :3].T) @ lever + u * extra)


class ScriptedDemonstrator:
    """Plays the teaching strategy, one tick at a time.

    Args:
        geometry: peg and hole sizes.
        hole2base: the true hole pose (4, 4); tip2tcp: the true peg tip in the TCP frame (4, 4).
        rng: the source of every human-like variation.
        tilt_deg: nominal tilt of the start (the paper: about 20 deg).
        touch_force_n: |F| that counts as touching (the person feels the contact).
    """

    def __init__(self, geometry: PegGeometry, hole2base: FloatArray, tip2tcp: FloatArray, rng: np.random.Generator,
                 tilt_deg: float = 20.0, touch_force_n: float = 3.0) -> None:
        self.geo = geometry
        self.hole2base = np.asarray(hole2base, float)
        self.tip2tcp = np.asarray(tip2tcp, float)
        self.rng = rng
        self.tilt = math.radians(tilt_deg + rng.uniform(-2.0, 2.0))
        self.touch_force_n = touch_force_n
        self.steps: list[str] = []
        self._noise = np.zeros(6)
        self._yield = np.zeros(3)
        r = geometry.peg_width_m / 2
        if geometry.shape == "square":
            self.outline = np.array([[sx * r, sy * r, 0.0] for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1))])
            self.tilt_axis = np.array([1.0, -1.0, 0.0]) / math.sqrt(2)
        else:
            ang = np.linspace(0, 2 * math.pi, 72, endpoint=False)
            self.outline = np.column_stack([r * np.cos(ang), r * np.sin(ang), np.zeros_like(ang)])
            self.tilt_axis = np.array([1.0, 0.0, 0.0])
        self.start_pose = self._start_pose()
        self._last_rot = self.start_pose[:3, :3]
        self._script = self._plan()
        self._step = 0
        self._t = 0.0
        self._current: _Motion | None = None
        self._tip = self.start_pose.copy()
        self.done = False

    # ------------------------------------------------------------------ geometry
    def _lowest(self, tip: FloatArray) -> FloatArray:
        pts = tip[:3, 3] + self.outline @ tip[:3, :3].T
        return pts[int(np.argmax(pts[:, 2]))]

    def _start_pose(self) -> FloatArray:
        g = self.geo
        rot = _rot(self.tilt_axis, self.tilt)
        probe = _pose(rot, np.zeros(3))
        low = self._lowest(probe)  # the lowest outline point relative to the tip centre
        a = g.hole_width_m / 2
        if g.shape == "square":
            target = np.array([0.0, 0.0, -0.020])  # the corner 20 mm above the hole centre
        else:
            target = np.array([0.0, a - 0.0005, -0.008])  # just inside the far edge, 8 mm above
        return _pose(rot, target - low)

    def tcp_target(self, tip_in_hole: FloatArray) -> FloatArray:
        """The TCP pose in ``base`` that puts the true tip at ``tip_in_hole``."""
        return self.hole2base @ tip_in_hole @ invert(self.tip2tcp)

    # ------------------------------------------------------------------ script
    def _plan(self) -> list[tuple[str, dict[str, float]]]:
        if self.geo.shape == "square":
            return [("pause", {}), ("corner", {}), ("pause", {}), ("rotate_partial", {}), ("pause", {}),
                    ("rotate_align", {}), ("pause", {}), ("insert", {}), ("hold", {})]
        return [("pause", {}), ("touch", {}), ("pause", {}), ("rotate_align", {}), ("pause", {}), ("insert", {}),
                ("hold", {})]

    def _speed(self) -> float:
        return float(self.rng.uniform(0.7, 1.3))

    def _motion(self, goal: FloatArray, speed_mps: float, pivot: FloatArray | None = None,
                angle_speed_radps: float = 0.25) -> _Motion:
        dist = float(np.linalg.norm(goal[:3, 3] - self._tip[:3, 3]))
        angle = float(Rotation.from_matrix(goal[:3, :3] @ self._tip[:3, :3].T).magnitude())
        duration = max(dist / speed_mps, angle / angle_speed_radps) * 1.875 / self._speed()  # min-jerk peak
        stop_at = float(self.rng.uniform(0.3, 0.7)) if self.rng.random() < 0.5 else None
        return _Motion(self._tip.copy(), goal, duration, stop_at, float(self.rng.uniform(0.2, 0.6)), pivot)

    def _begin(self, name: str) -> None:
        g = self.geo
        tip = self._tip
        self.steps.append(name)
        if name == "pause":
            self._current = _Motion(tip, tip, float(self.rng.uniform(0.3, 0.9)), None, 0.0)
        elif name == "hold":
            self._current = _Motion(tip, tip, 0.4, None, 0.0)
        elif name == "touch":
            self._current = self._motion(_pose(tip[:3, :3], tip[:3, 3] + np.array([0.0, 0.0, 0.02])), 0.005)
        elif name == "corner":
            a = g.hole_width_m / 2
            low = self._lowest(tip)
            goal_low = np.array([a - 0.0005, a - 0.0005, g.chamfer_m + 0.004])
            self._current = self._motion(_pose(tip[:3, :3], tip[:3, 3] + goal_low - low), 0.006)
        elif name in ("rotate_partial", "rotate_align"):
            pivot = self._contact_point(tip)
            remaining = Rotation.from_matrix(tip[:3, :3]).as_rotvec()
            fraction = 0.55 if name == "rotate_partial" else 1.0
            rot_goal = Rotation.from_rotvec(remaining * (1 - fraction)).as_matrix()
            delta = rot_goal @ tip[:3, :3].T
            pos_goal = pivot + delta @ (tip[:3, 3] - pivot) + np.array([0.0, 0.0, 0.0003])
            self._current = self._motion(_pose(rot_goal, pos_goal), 0.004, pivot=pivot, angle_speed_radps=0.12)
        elif name == "insert":
            goal = _pose(np.eye(3), np.array([tip[0, 3], tip[1, 3], g.depth_m - 0.0005]))
            self._current = self._motion(goal, 0.008)
        self._t = 0.0
        self._f0: FloatArray | None = None

    def _contact_point(self, tip: FloatArray) -> FloatArray:
        """Where the tilted peg touches the hole's edge: on the peg's side line through its lowest
        point, at the depth where the chamfer meets the wall (or the lowest point itself)."""
        low = self._lowest(tip)
        axis = tip[:3, 2]
        c = self.geo.chamfer_m
        if low[2] <= c or axis[2] <= 1e-6:
            return low
        return low - axis * (low[2] - c) / axis[2]

    # ------------------------------------------------------------------ tick
    def tick(self, dt_s: float, wrench_tcp: FloatArray) -> FloatArray:
        """Advance by one control period; returns the TCP target (4, 4) in ``base``. Sets
        ``done`` after the last step."""
        if self._current is None:
            self._begin(self._script[0][0])
        assert self._current is not None
        self._t += dt_s
        name = self.steps[-1]
        if self._f0 is None:
            self._f0 = np.asarray(wrench_tcp, float).copy()  # what the person feels as 'nothing'
        force = float(np.linalg.norm(wrench_tcp[:3] - self._f0[:3]))
        moment = float(np.linalg.norm(wrench_tcp[3:] - self._f0[3:]))
        ended = self._t >= self._current.total_s
        if name in ("touch", "corner") and force > self.touch_force_n:
            ended = True  # the person feels the contact and stops there
        if name == "rotate_partial" and self._t > 0.3 * self._current.total_s and (force > 3 * self.touch_force_n
                                                                                    or moment > 0.3):
            ended = True  # the peg's side met the hole's edge
        if name in ("rotate_align", "insert", "rotate_partial"):
            # the person's hand yields to side forces in the hole's x, y (a soft wrist); the feel is
            # the change since the step began
            f_hole = self._last_rot @ invert(self.tip2tcp)[:3, :3] @ (wrench_tcp[:3] - self._f0[:3])
            self._yield[:2] += dt_s * 0.0004 * f_hole[:2]
            self._yield[:2] = np.clip(self._yield[:2], -0.0015, 0.0015)
            if name == "insert" and -wrench_tcp[2] > 12.0:
                ended = True  # the peg sits on the bottom
        tip = self._current.pose(min(self._t, self._current.total_s))
        tip[:3, 3] += self._yield
        if ended:
            self._tip = tip
            self._step += 1
            if self._step >= len(self._script):
                self.done = True
            else:
                self._begin(self._script[self._step][0])
        # tremor: Ornstein-Uhlenbeck, ~0.3 s correlation
        decay = math.exp(-dt_s / 0.3)
        sigma = np.array([0.00015] * 3 + [math.radians(0.1)] * 3)
        self._noise = self._noise * decay + sigma * math.sqrt(1 - decay * decay) * self.rng.standard_normal(6)
        shaken = tip.copy()
        shaken[:3, 3] += self._noise[:3]
        shaken[:3, :3] = _exp(self._noise[3:]) @ shaken[:3, :3]
        self._last_rot = shaken[:3, :3]
        return self.tcp_target(shaken)


def tip2tcp_from_grasp(grasp2mount: FloatArray, peg_length_m: float) -> FloatArray:
    """The true peg tip in the nominal TCP frame, for a grasp error ``grasp2mount`` of a peg whose
    nominal centre is half its length behind the TCP (as in :mod:`hardware.sim.pih.tool`)."""
    half = peg_length_m / 2
    return translation(z_m=-half) @ np.asarray(grasp2mount, float) @ translation(z_m=half)

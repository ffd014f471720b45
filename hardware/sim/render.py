"""The wrist camera rendered in a separate process, for runs paced by the wall clock.

A real camera delivers its frames asynchronously: the control loop never waits the 100-200 ms
that PyBullet's TinyRenderer takes for one frame. :class:`RenderProcess` gives the simulated
cell the same: a child process holds its own PyBullet ``DIRECT`` world, built by
:func:`hardware.sim.scene.build_scene` from the cell's settings and scenario, so it draws the
same pixels. For each frame the cell sends a :class:`SceneState` (the joint positions of the
robot and its tool, the port's pose, the cover's angle, the occluder card's pose, the image
speed for motion blur), taken on the control thread at the moment of the request (the frame's
exposure time); the child poses its world, renders, applies the field effects (blur, exposure,
distortion; :mod:`hardware.sim.field`) and the pixel noise, and writes the image into a shared
memory slot. Only a few hundred bytes cross the pipe each way; the image is one copy out of
shared memory (~0.1 ms for 640x480).

As-fast-as-possible runs never use this: there, the cell renders in-process and the simulated
time waits, so a seed gives the same trajectory bit for bit. On a wall-clock run the pixel noise
and the exposure gain come from the child's own generators (seeded from the run seed), so frames
are not bit-identical to a fast run's; their geometry is (tested).
"""

from __future__ import annotations

import mmap
import os
import pickle
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hardware.errors import HardwareFault
from hardware.processes import signals_blocked
from hardware.sim.config import CellConfig
from hardware.sim.randomize import Scenario

SLOTS = 4
"""Frames that can be in flight at once (a request beyond that raises :class:`HardwareFault`)."""
START_TIMEOUT_S = 60.0
"""How long the first frame may take: the child imports PyBullet and builds its world (~1-3 s)."""


@dataclass(frozen=True)
class SceneState:
    """Everything that moves in the cell and can be seen, at one instant.

    Attributes:
        robot_q: ``(PyBullet joint index, position)`` of every moving joint of the robot body
            (arm, rad; tool mount, m or rad).
        port_pose: the port body's base ``(position (3,), quaternion xyzw (4,))`` in ``base``, m.
        cover_rad: the cover hinge's angle, rad.
        occluder_pose: the occluding card's ``(position, quaternion xyzw)``, or None (no card).
        image_speed_pxps: image motion at the centre (u, v), px/s, for the field's motion blur.
        noise: add the pixel noise.
    """

    robot_q: tuple[tuple[int, float], ...]
    port_pose: tuple[tuple[float, ...], tuple[float, ...]]
    cover_rad: float
    occluder_pose: tuple[tuple[float, ...], tuple[float, ...]] | None
    image_speed_pxps: tuple[float, float]
    noise: bool = True


class RenderProcess:
    """A child process rendering the cell's wrist camera (module docstring).

    Args:
        config: the cell's settings; scenario: the cell's scenario (after the field's changes);
        seed: the run seed (the child's noise generators).

    Starting returns at once; the child builds its world while the run starts, and the first
    frame waits for it (at most :data:`START_TIMEOUT_S`). Thread-safe: a skill's worker thread
    may wait for a frame while the control thread requests the next.
    """

    def __init__(self, config: CellConfig, scenario: Scenario, seed: int) -> None:
        self.shape = (config.camera.height_px, config.camera.width_px, 3)
        size = int(np.prod(self.shape))
        # the image slots: an unnamed file in memory (/dev/shm) mapped by both processes
        self._file = tempfile.TemporaryFile(dir="/dev/shm" if os.path.isdir("/dev/shm") else None)
        self._file.truncate(size * SLOTS)
        self._buf = mmap.mmap(self._file.fileno(), size * SLOTS)
        # a fresh interpreter, not multiprocessing: nothing of the parent's main module, threads
        # (the recorder's) or PyBullet client is copied or re-imported
        ours, theirs = socket.socketpair()
        fds = (theirs.fileno(), self._file.fileno())
        with signals_blocked(multiprocessing=False):  # a terminal's Ctrl-C must not kill it while it starts
            self._proc = subprocess.Popen([sys.executable, "-c", _CHILD, *map(str, fds)], pass_fds=fds,
                                          stdin=subprocess.DEVNULL, close_fds=True)
        theirs.close()
        self._conn = Connection(ours.detach())
        self._conn.send_bytes(pickle.dumps((config, scenario, seed, self.shape)))
        self._lock = threading.Lock()
        self._seq = 0
        self._free = list(range(SLOTS))
        self._done: dict[int, tuple[int, str]] = {}  # seq -> (slot, error text)
        self._slot_of: dict[int, int] = {}
        self._closed = False
        self.started_s = time.monotonic()
        self.frames = 0
        """Frames rendered so far."""

    def request(self, state: SceneState) -> int:
        """Send one frame's scene state; returns its sequence number. Non-blocking."""
        with self._lock:
            if self._closed:
                raise HardwareFault("camera: the render process is closed")
            if not self._free:
                raise HardwareFault(f"camera: {SLOTS} frames already in flight; expected a frame to be "
                                    "collected before more are requested")
            slot = self._free.pop(0)
            self._seq += 1
            self._slot_of[self._seq] = slot
            self._conn.send((self._seq, slot, state))
            return self._seq

    def ready(self, seq: int) -> bool:
        """True when frame ``seq`` has been rendered. Non-blocking."""
        with self._lock:
            self._drain(0.0)
            return seq in self._done

    def result(self, seq: int, timeout_s: float | None = None) -> NDArray[np.uint8]:
        """The image of frame ``seq`` (H, W, 3) uint8; blocks until it is rendered (at most
        ``timeout_s``; None: :data:`START_TIMEOUT_S`). Each frame's result can be read once."""
        deadline = time.monotonic() + (START_TIMEOUT_S if timeout_s is None else timeout_s)
        while True:
            with self._lock:
                self._drain(0.0)
                if seq in self._done:
                    slot, error = self._done.pop(seq)
                    del self._slot_of[seq]
                    size = int(np.prod(self.shape))
                    image = np.ndarray(self.shape, np.uint8, self._buf, slot * size).copy()
                    self._free.append(slot)
                    if error:
                        raise HardwareFault(f"camera: the render process failed: {error}")
                    return image
                if seq not in self._slot_of:
                    raise HardwareFault(f"camera: no frame {seq} in flight (read already, or never requested)")
            left = deadline - time.monotonic()
            exited = self._proc.poll()
            if left <= 0 or (exited is not None and not self._conn.poll(0)):
                raise HardwareFault(f"camera: no frame from the render process within "
                                    f"{START_TIMEOUT_S if timeout_s is None else timeout_s:g} s"
                                    + ("" if exited is None else f" (it exited with {exited})"))
            self._conn.poll(min(left, 0.05))  # waits without the GIL

    def _drain(self, timeout_s: float) -> None:
        while self._conn.poll(timeout_s):
            seq, slot, error = self._conn.recv()
            self._done[seq] = (slot, error)
            self.frames += 1
            timeout_s = 0.0

    def close(self) -> None:
        """Stop the child and free the shared memory. Idempotent."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            try:
                self._conn.send(None)
            except (BrokenPipeError, OSError):
                pass
        try:
            self._proc.wait(2.0)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait(2.0)
        self._conn.close()
        self._buf.close()
        self._file.close()


def _serve(conn: Connection, buf_fd: int) -> None:
    """The child: build the world, then render one frame per request until told to stop."""
    from hardware.sim.quiet import import_pybullet_quietly

    import_pybullet_quietly()
    import pybullet as p

    from hardware.sim import camera as cam
    from hardware.sim.field import FieldEffects
    from hardware.sim.scene import build_scene
    from hardware.transforms import pose_from_pos_quat

    config, scenario, seed, shape = pickle.loads(conn.recv_bytes())
    size = int(np.prod(shape))
    buf = mmap.mmap(buf_fd, size * SLOTS)
    try:
        scene = build_scene(config, scenario)
        intr = cam.intrinsics_from_settings(config.camera)
        c = config.camera
        field = FieldEffects(config.field, seed, (c.width_px, c.height_px), intr.camera_matrix)
        noise_rng = np.random.default_rng([seed, 246_813_579])
        light = (scenario.light_ambient, scenario.light_diffuse, scenario.light_specular)
        camera_link = scene.robot_links["camera"]
        occluder: int | None = None
        while True:
            msg = conn.recv()
            if msg is None:
                return
            seq, slot, state = msg
            error = ""
            try:
                occluder = _pose_world(p, scene, config, state, occluder)
                st = p.getLinkState(scene.robot, camera_link, computeForwardKinematics=True,
                                    physicsClientId=scene.client)
                img = cam.render_rgb(scene.client, intr, pose_from_pos_quat(st[4], st[5]), c.near_m, c.far_m,
                                     c.light_direction, light)
                if config.field.any_on:
                    img = field.image(img, state.image_speed_pxps)
                if state.noise:
                    img = cam.add_noise(img, scenario.camera_noise_std_dn, noise_rng)
                np.ndarray(shape, np.uint8, buf, slot * size)[:] = img
            except Exception as exc:  # reported with the frame: the run's skill sees a camera fault
                error = f"{type(exc).__name__}: {exc}"
            conn.send((seq, slot, error))
    except (EOFError, KeyboardInterrupt):
        return
    finally:
        buf.close()


def _pose_world(p: Any, scene: Any, config: CellConfig, state: SceneState, occluder: int | None) -> int | None:
    """Put the child's world into ``state``; returns the occluder's body id (created on first use)."""
    for joint, q in state.robot_q:
        p.resetJointState(scene.robot, joint, q, physicsClientId=scene.client)
    p.resetBasePositionAndOrientation(scene.port, state.port_pose[0], state.port_pose[1], physicsClientId=scene.client)
    p.resetJointState(scene.port, scene.hinge_id, state.cover_rad, physicsClientId=scene.client)
    if state.occluder_pose is not None and occluder is None:
        w, h = config.tag.size_m
        shape = p.createVisualShape(p.GEOM_BOX, halfExtents=[w, h, 0.0005], rgbaColor=[0.5, 0.5, 0.5, 1],
                                    physicsClientId=scene.client)
        occluder = p.createMultiBody(0.0, -1, shape, physicsClientId=scene.client)
    if occluder is not None:
        pos, q_xyzw = state.occluder_pose if state.occluder_pose is not None else ((0.0, 0.0, -10.0), (0, 0, 0, 1.0))
        p.resetBasePositionAndOrientation(occluder, pos, q_xyzw, physicsClientId=scene.client)
    return occluder


def child_main(argv: list[str]) -> None:
    """The render process's entry point: ``argv`` = the socket's and the image buffer's fds.
    Ctrl-C reaches the whole process group: the parent decides (it stops the robot, then closes
    this process), so SIGINT is ignored here."""
    from hardware.processes import settle_helper_signals

    settle_helper_signals()
    _serve(Connection(int(argv[0])), int(argv[1]))


_CHILD = "import sys; from hardware.sim.render import child_main; child_main(sys.argv[1:])"

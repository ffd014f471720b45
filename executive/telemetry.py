"""Records that skills and backends stream to the observers.

Skills never call a logging backend: they hand these records to ``ctx.publish`` and the
observers (e.g. the Rerun recorder) decide how to store them. Entity paths are
slash-separated (``"robot/tcp"``). All poses are in metres, in the frame named by the path's
parent (``world`` is the robot base frame).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True, slots=True)
class Scalars:
    """Named numbers at this instant (one time series per value), e.g. a wrench."""

    path: str
    values: Sequence[float] | NDArray[np.float64]
    names: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class Transform:
    """A rigid transform of the entity ``path`` relative to its parent: ``matrix`` (4, 4), m."""

    path: str
    matrix: NDArray[np.float64]
    axis_length_m: float = 0.0


@dataclass(frozen=True, slots=True)
class Points3D:
    """3D points (N, 3) in metres."""

    path: str
    positions: NDArray[np.float64]
    radii_m: float = 0.002
    color_rgb: tuple[int, int, int] | None = None


@dataclass(frozen=True, slots=True)
class LineStrip3D:
    """A 3D polyline (N, 3) in metres."""

    path: str
    points: NDArray[np.float64]
    color_rgb: tuple[int, int, int] | None = None


@dataclass(frozen=True, slots=True)
class Box3D:
    """A box: ``half_sizes_m`` (3,), placed by ``box2parent`` (4, 4); drawn as edges unless
    ``solid``."""

    path: str
    half_sizes_m: tuple[float, float, float]
    box2parent: NDArray[np.float64]
    color_rgb: tuple[int, int, int] | None = None
    solid: bool = False


@dataclass(frozen=True, slots=True)
class Image:
    """An RGB image (H, W, 3) uint8; ``jpeg_quality`` compresses it in the recording."""

    path: str
    rgb: NDArray[np.uint8]
    jpeg_quality: int | None = 85


@dataclass(frozen=True, slots=True)
class Pinhole:
    """Camera intrinsics for the image entity ``path``: K (3, 3) in pixels."""

    path: str
    camera_matrix: NDArray[np.float64]
    width_px: int
    height_px: int


@dataclass(frozen=True, slots=True)
class Points2D:
    """Image points (N, 2) in pixels, optional labels."""

    path: str
    positions_px: NDArray[np.float64]
    labels: tuple[str, ...] = ()
    color_rgb: tuple[int, int, int] | None = None


@dataclass(frozen=True, slots=True)
class LineStrips2D:
    """Image polylines, each (N, 2) in pixels."""

    path: str
    strips_px: Sequence[NDArray[np.float64]]
    color_rgb: tuple[int, int, int] | None = None


@dataclass(frozen=True, slots=True)
class Text:
    """A log line shown in the text log view."""

    path: str
    text: str
    level: str = "INFO"
    fields: Mapping[str, object] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class RobotModel:
    """A URDF to show once (static), its root link placed at ``root2parent`` (4, 4, metres) in
    the frame of ``path``'s parent entity; ``package_root`` resolves ``package://`` meshes."""

    path: str
    urdf_file: str
    package_root: str = ""
    root2parent: NDArray[np.float64] | None = None


@dataclass(frozen=True, slots=True)
class JointAngles:
    """Joint angles (rad or m) of the URDF model at ``path``, by joint name."""

    path: str
    angles: Mapping[str, float]


@dataclass(frozen=True, slots=True)
class Clear:
    """Nothing at ``path`` and below it from now on (e.g. the camera panel once perception has
    ended, so that an old frame is never shown as current)."""

    path: str


Record = (Scalars | Transform | Points3D | LineStrip3D | Box3D | Image | Pinhole | Points2D
          | LineStrips2D | Text | RobotModel | JointAngles | Clear)
"""Any telemetry record."""

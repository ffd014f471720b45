"""Field conditions for the simulated cell (``robot.settings.sim.field``; all off by default).

What docs/hardware.md lists as not modelled, each with its range, drawn from the run seed by a
generator of its own (the cell's other draws are unchanged whether these are on or off):

- ``dist_coeffs``: OpenCV (k1, k2, p1, p2, k3) lens distortion applied to every frame (a remap
  of the pinhole render) and reported in the camera intrinsics, as a calibrated camera's are;
- ``motion_blur_s``: exposure time, s; each frame is blurred along the image motion the camera's
  twist gives at ``blur_depth_m`` (translation) plus its rotation;
- ``exposure_rel``: each frame's brightness scaled by a gain uniform in 1 +- ``exposure_rel``;
- ``ft_drift_n_per_s``: F/T force bias drifting linearly at up to this rate per axis, N/s (a
  direction drawn per run); ``zero_ft`` removes what has drifted so far, as on a real sensor;
- ``hand_eye_error_mm`` / ``hand_eye_error_deg``: the true camera mount differs from the
  calibrated one by up to this much (uniform per axis);
- ``port_position_m`` / ``port_orientation_deg`` / ``cover_tilt_deg``: port placement ranges
  (+-, replacing the scene randomization's when larger).

``preset: field`` turns every one on at the wide end of what a charging station sees (values in
:data:`FIELD_PRESET`); a value set explicitly wins over the preset.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from hardware.transforms import FloatArray

FIELD_PRESET: dict[str, Any] = {
    "dist_coeffs": (-0.12, 0.05, 0.0005, -0.0005, 0.0),
    "motion_blur_s": 0.008,
    "exposure_rel": 0.3,
    "ft_drift_n_per_s": 0.05,
    "hand_eye_error_mm": 1.0,
    "hand_eye_error_deg": 0.5,
    "port_position_m": 0.030,
    "port_orientation_deg": 8.0,
    "cover_tilt_deg": 8.0,
}
"""What ``preset: field`` sets."""


class FieldSettings(BaseModel):
    """``robot.settings.sim.field``: field conditions (module docstring), all off by default."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    preset: Literal["off", "field"] = Field("off", description="'field': every condition on, wide ranges")
    dist_coeffs: tuple[float, float, float, float, float] | None = Field(
        None, description="lens distortion (k1, k2, p1, p2, k3) applied to frames and reported")
    motion_blur_s: float | None = Field(None, ge=0.0, le=0.1, description="exposure time for motion blur, s")
    blur_depth_m: float = Field(0.3, gt=0.02, le=5.0, description="scene depth for the blur of translations, m")
    exposure_rel: float | None = Field(None, ge=0.0, le=0.9, description="+- relative brightness per frame")
    ft_drift_n_per_s: float | None = Field(None, ge=0.0, le=5.0, description="F/T force bias drift, N/s per axis")
    hand_eye_error_mm: float | None = Field(None, ge=0.0, le=10.0, description="+- camera mount error, mm")
    hand_eye_error_deg: float | None = Field(None, ge=0.0, le=5.0, description="+- camera mount error, deg")
    port_position_m: float | None = Field(None, ge=0.0, le=0.1, description="+- port position per axis, m")
    port_orientation_deg: float | None = Field(None, ge=0.0, le=20.0, description="+- port yaw and roll, deg")
    cover_tilt_deg: float | None = Field(None, ge=0.0, le=20.0, description="+- port face tilt, deg")

    @model_validator(mode="after")
    def _fill_preset(self) -> FieldSettings:
        if self.preset == "field":
            for key, value in FIELD_PRESET.items():
                if getattr(self, key) is None:
                    object.__setattr__(self, key, value)
        return self

    def value(self, key: str) -> float:
        """A scalar condition, 0 when off."""
        v = getattr(self, key)
        return 0.0 if v is None else float(v)

    @property
    def any_on(self) -> bool:
        return any(getattr(self, k) not in (None, 0, 0.0) for k in FIELD_PRESET)


class FieldEffects:
    """The run's field conditions, drawn once from ``seed``; applied by the cell.

    Args:
        settings: the conditions; seed: the run seed; size_px: (width, height); camera_matrix: K.
    """

    def __init__(self, settings: FieldSettings, seed: int, size_px: tuple[int, int], camera_matrix: FloatArray
                 ) -> None:
        self.settings = settings
        self.rng = np.random.default_rng([seed, 987_654_321])
        s = settings
        self.drift_n_per_s = self.rng.uniform(-1.0, 1.0, 3) * s.value("ft_drift_n_per_s")
        self.hand_eye_position_m = self.rng.uniform(-1.0, 1.0, 3) * s.value("hand_eye_error_mm") / 1000
        self.hand_eye_rotvec_rad = self.rng.uniform(-1.0, 1.0, 3) * math.radians(s.value("hand_eye_error_deg"))
        self.port_offsets = self.rng.uniform(-1.0, 1.0, 6)  # x y z (m), yaw, roll, tilt (deg), scaled by the cell
        self._frame_rng = np.random.default_rng([seed, 123_456_789])
        self.camera_matrix = np.asarray(camera_matrix, float)
        self.dist = np.asarray(s.dist_coeffs if s.dist_coeffs is not None else np.zeros(5), float)
        self._maps: tuple[np.ndarray, np.ndarray] | None = None
        if np.any(self.dist != 0):
            self._maps = _distortion_maps(self.camera_matrix, self.dist, size_px)

    def image(self, rgb: np.ndarray, image_speed_pxps: tuple[float, float]) -> np.ndarray:
        """The frame the lens and the sensor deliver: blurred along ``image_speed_pxps`` (u, v
        px/s) over the exposure, brightness scaled, distorted. (H, W, 3) uint8."""
        import cv2

        out = rgb
        exposure_s = self.settings.value("motion_blur_s")
        if exposure_s > 0:
            du, dv = image_speed_pxps[0] * exposure_s, image_speed_pxps[1] * exposure_s
            length = int(round(math.hypot(du, dv)))
            if length >= 2:
                kernel = np.zeros((2 * length + 1, 2 * length + 1), np.float32)
                cv2.line(kernel, (length - int(round(du / 2)), length - int(round(dv / 2))),
                         (length + int(round(du / 2)), length + int(round(dv / 2))), 1.0, 1)
                out = cv2.filter2D(out, -1, kernel / max(float(kernel.sum()), 1.0))
        gain_rel = self.settings.value("exposure_rel")
        if gain_rel > 0:
            gain = 1.0 + float(self._frame_rng.uniform(-gain_rel, gain_rel))
            out = np.clip(out.astype(np.float32) * gain, 0, 255).astype(np.uint8)
        if self._maps is not None:
            out = cv2.remap(out, self._maps[0], self._maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        return out

    def wrench(self, measured: FloatArray, time_s: float) -> FloatArray:
        """The reading with the drifted bias, (6,) N and N m."""
        if not np.any(self.drift_n_per_s):
            return measured
        out = np.array(measured, dtype=float, copy=True)
        out[:3] += self.drift_n_per_s * time_s
        return out


def _distortion_maps(camera_matrix: FloatArray, dist: FloatArray, size_px: tuple[int, int]
                     ) -> tuple[np.ndarray, np.ndarray]:
    """For every pixel of the distorted image, where to sample the pinhole render (float32
    maps for ``cv2.remap``): the undistorted position of each distorted pixel."""
    import cv2

    w, h = size_px
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    pts = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
    und = cv2.undistortPoints(pts, camera_matrix, dist, P=camera_matrix).reshape(h, w, 2)
    return und[..., 0].astype(np.float32), und[..., 1].astype(np.float32)

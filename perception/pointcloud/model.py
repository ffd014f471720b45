"""Part models: a triangle mesh (Wavefront OBJ) read with bounds and file:line errors, and the
points sampled from its surface that registration aligns to the scene.

The mesh is in the part's own frame (metres) with faces wound counter-clockwise seen from
outside (normals point out of the material), as CAD exports write them.
"""

from __future__ import annotations

import itertools
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from perception.errors import FileFormatError, InvalidInput

FloatArray = NDArray[np.float64]

MAX_OBJ_BYTES = 20_000_000
MAX_VERTICES = 500_000
MAX_FACES = 1_000_000


def load_obj_mesh(path: str | Path, unit_m: float = 1.0) -> tuple[FloatArray, NDArray[np.int64]]:
    """Vertices (V, 3) m and triangles (F, 3) of an OBJ file (``v`` and ``f`` lines; polygons
    are fanned into triangles; other records are ignored). ``unit_m``: metres per file unit.

    Raises FileFormatError naming the file and line: not a file, larger than 20 MB, more than
    500k vertices or 1M faces, a non-finite or missing number, an index out of range, no faces.
    Nothing in the file is executed."""
    p = Path(path)
    try:
        size = os.stat(p).st_size
    except OSError as exc:
        raise FileFormatError(f"{p}: expected a mesh file (OBJ), cannot read it: {exc.strerror}") from None
    if size > MAX_OBJ_BYTES:
        raise FileFormatError(f"{p}: {size} bytes, more than the {MAX_OBJ_BYTES} a part model may have")
    vertices: list[tuple[float, float, float]] = []
    faces: list[tuple[int, int, int]] = []
    try:
        text = p.read_text(encoding="utf-8", errors="strict")
    except (OSError, UnicodeDecodeError) as exc:
        raise FileFormatError(f"{p}: expected a UTF-8 text OBJ file: {exc}") from None
    for lineno, raw in enumerate(text.splitlines(), start=1):
        words = raw.split("#", 1)[0].split()
        if not words:
            continue
        if words[0] == "v":
            if len(words) < 4:
                raise FileFormatError(f"{p}:{lineno}: vertex: expected 'v x y z', found {raw.strip()!r}")
            try:
                xyz = tuple(float(w) for w in words[1:4])
            except ValueError:
                raise FileFormatError(f"{p}:{lineno}: vertex: expected three numbers, found {raw.strip()!r}") from None
            if not all(np.isfinite(xyz)):
                raise FileFormatError(f"{p}:{lineno}: vertex: expected finite numbers, found {raw.strip()!r}")
            vertices.append((xyz[0] * unit_m, xyz[1] * unit_m, xyz[2] * unit_m))
            if len(vertices) > MAX_VERTICES:
                raise FileFormatError(f"{p}:{lineno}: more than {MAX_VERTICES} vertices")
        elif words[0] == "f":
            if len(words) < 4:
                raise FileFormatError(f"{p}:{lineno}: face: expected at least three vertex indices")
            try:
                idx = [int(w.split("/")[0]) for w in words[1:]]
            except ValueError:
                raise FileFormatError(f"{p}:{lineno}: face: expected integer vertex indices, found {raw.strip()!r}") \
                    from None
            n = len(vertices)
            resolved = [i - 1 if i > 0 else n + i for i in idx]
            if any(not 0 <= i < n for i in resolved):
                raise FileFormatError(f"{p}:{lineno}: face: vertex index out of range 1..{n} in {raw.strip()!r}")
            for a, b in itertools.pairwise(resolved):
                faces.append((resolved[0], a, b))
            if len(faces) > MAX_FACES:
                raise FileFormatError(f"{p}:{lineno}: more than {MAX_FACES} faces")
    if not faces:
        raise FileFormatError(f"{p}: expected triangles ('f' lines), found none")
    return np.array(vertices, float), np.array(faces, dtype=np.int64)


def sample_surface(vertices: FloatArray, faces: NDArray[np.int64], spacing_m: float,
                   rng: np.random.Generator) -> tuple[FloatArray, FloatArray]:
    """About one point per ``spacing_m``^2 of surface, uniform by area, with the face normals:
    (points (N, 3), normals (N, 3))."""
    if spacing_m <= 0:
        raise InvalidInput(f"spacing_m: expected > 0, got {spacing_m}")
    tri = vertices[faces]  # (F, 3, 3)
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    double_area = np.linalg.norm(cross, axis=1)
    keep = double_area > 1e-12
    tri, cross, double_area = tri[keep], cross[keep], double_area[keep]
    area = double_area / 2
    count = int(np.ceil(area.sum() / spacing_m ** 2))
    pick = rng.choice(len(tri), size=count, p=area / area.sum())
    r1, r2 = rng.random(count), rng.random(count)
    s = np.sqrt(r1)
    a, b, c = tri[pick, 0], tri[pick, 1], tri[pick, 2]
    points = (1 - s)[:, None] * a + (s * (1 - r2))[:, None] * b + (s * r2)[:, None] * c
    normals = cross[pick] / double_area[pick, None]
    return points, normals


@dataclass(frozen=True)
class PartModel:
    """Points sampled from a part's mesh, in the part frame, and their PCA description.

    Attributes:
        name: what the part is called in messages.
        points: (N, 3) m; normals: (N, 3) unit, outward.
        pca2part: the PCA frame of the points (origin at their centroid, axes by decreasing
            variance, right-handed), (4, 4).
        extents_m: (3,) sizes of the bounding box along the PCA axes, m.
    """

    name: str
    points: FloatArray
    normals: FloatArray
    pca2part: FloatArray
    extents_m: FloatArray

    @classmethod
    def from_mesh(cls, name: str, vertices: FloatArray, faces: NDArray[np.int64], spacing_m: float = 0.002,
                  seed: int = 0) -> PartModel:
        """Sample the mesh every ~``spacing_m`` (deterministic for a seed)."""
        from perception.pointcloud.registration import pca_frame

        points, normals = sample_surface(vertices, faces, spacing_m, np.random.default_rng(seed))
        pca2part, extents = pca_frame(points)
        return cls(name, points, normals, pca2part, extents)

    @classmethod
    def from_obj(cls, path: str | Path, spacing_m: float = 0.002, unit_m: float = 1.0) -> PartModel:
        """Read an OBJ file (see :func:`load_obj_mesh`) and sample it."""
        vertices, faces = load_obj_mesh(path, unit_m)
        return cls.from_mesh(Path(path).stem, vertices, faces, spacing_m)

    @property
    def box_volume_m3(self) -> float:
        """Volume of the PCA bounding box, m^3."""
        return float(np.prod(self.extents_m))

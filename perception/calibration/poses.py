"""Robot pose files: one ``flange2base`` per calibration image.

The flange is the UR tool flange (``tool0``): record with the controller's TCP offset set to
zero, or the poses are the TCP's, not the flange's. Two formats, chosen by the file suffix:

CSV (``.csv``), the UR controller's pose vector (x, y, z in metres, rotation vector in
radians), one row per image, ``#`` comment lines allowed::

    image,x_m,y_m,z_m,rx_rad,ry_rad,rz_rad
    view01.png,0.4120,-0.1030,0.3550,2.2100,-2.1900,0.0200

YAML (``.yaml``/``.yml``), per pose either a 4x4 row-major matrix or the same six numbers::

    kind: robot_poses
    frame: flange2base
    poses:
    - image: view01.png
      flange2base: [[1, 0, 0, 0.412], [0, 1, 0, -0.103], [0, 0, 1, 0.355], [0, 0, 0, 1]]
    - image: view02.png
      translation_m: [0.41, -0.11, 0.36]
      rotvec_rad: [2.21, -2.19, 0.02]
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from perception.boundedio import read_csv, short
from perception.errors import FileFormatError, InvalidInput
from perception.geometry import as_transform, matrix_from_rotvec_translation, rotvec_translation_from_matrix
from perception.limits import MAX_POSES
from perception.yamlio import YamlDocument, dump_yaml, to_plain

FloatArray = NDArray[np.float64]
CSV_COLUMNS = ("image", "x_m", "y_m", "z_m", "rx_rad", "ry_rad", "rz_rad")


def load_robot_poses(path: str | Path) -> dict[str, FloatArray]:
    """Image name -> ``flange2base`` (4x4, metres), in file order.

    At most :data:`~perception.limits.MAX_POSES` poses; the file is read within the limits of
    :mod:`perception.limits` (bytes, line length, YAML nodes and nesting, |number| <= 1e6).

    Raises:
        FileFormatError: unknown suffix, missing columns/fields, bad numbers, duplicate images,
            an invalid rotation, a limit passed; the message names the file, line and
            column/field.
    """
    file = Path(path)
    if file.suffix.lower() == ".csv":
        return _load_csv(file)
    if file.suffix.lower() in (".yaml", ".yml"):
        return _load_yaml(file)
    raise FileFormatError(f"{file}: unknown robot poses format {file.suffix!r}; expected .csv or .yaml")


def _load_csv(file: Path) -> dict[str, FloatArray]:
    table = read_csv(file, "robot poses file", CSV_COLUMNS, MAX_POSES)
    poses: dict[str, FloatArray] = {}
    for row in table.rows:
        values = [table.number(row, name) for name in CSV_COLUMNS[1:]]
        image = row.cells["image"]
        if not image:
            raise FileFormatError(f"{file}:{row.line}: column 'image': empty image name")
        if image in poses:
            raise FileFormatError(f"{file}:{row.line}: column 'image': {short(image)} appears twice")
        poses[image] = matrix_from_rotvec_translation(values[3:], values[:3])
    return poses


def _load_yaml(file: Path) -> dict[str, FloatArray]:
    doc = YamlDocument(file, kind="robot_poses")
    doc.check_keys(["poses"], ["frame"])
    if doc.data.get("frame", "flange2base") != "flange2base":
        raise doc.error("frame", f"expected 'flange2base', got {doc.data['frame']!r}")
    entries = doc.data["poses"]
    if not isinstance(entries, list) or not entries:
        raise doc.error("poses", "expected a non-empty list of poses")
    if len(entries) > MAX_POSES:
        raise doc.error(("poses", MAX_POSES), f"too many poses: {len(entries)}, at most {MAX_POSES}")
    poses: dict[str, FloatArray] = {}
    for index, entry in enumerate(entries):
        where = ("poses", index)
        if not isinstance(entry, dict):
            raise doc.error(where, "expected a mapping with 'image' and 'flange2base' "
                                   "(or 'translation_m' and 'rotvec_rad')")
        unknown = set(entry) - {"image", "flange2base", "translation_m", "rotvec_rad"}
        if unknown:
            raise doc.error((*where, sorted(unknown, key=str)[0]),
                            "unknown field; allowed: image, flange2base, translation_m, rotvec_rad")
        image = entry.get("image")
        if not isinstance(image, str) or not image:
            raise doc.error((*where, "image"), f"expected an image file name, got {short(image)}")
        if image in poses:
            raise doc.error((*where, "image"), f"{short(image)} appears twice")
        if "flange2base" in entry:
            matrix = doc.array((*where, "flange2base"), shape=(4, 4))
            try:
                poses[image] = as_transform(matrix, "flange2base", tol=1e-5)
            except InvalidInput as error:
                raise doc.error((*where, "flange2base"), str(error).split(": ", 1)[-1]) from error
        elif "translation_m" in entry and "rotvec_rad" in entry:
            poses[image] = matrix_from_rotvec_translation(doc.array((*where, "rotvec_rad"), shape=(3,)),
                                                          doc.array((*where, "translation_m"), shape=(3,)))
        else:
            raise doc.error(where, "expected 'flange2base' (4x4) or both 'translation_m' and 'rotvec_rad'")
    return poses


def save_robot_poses(path: str | Path, poses: dict[str, FloatArray]) -> None:
    """Write poses as CSV (``.csv``) or YAML with 4x4 matrices (``.yaml``)."""
    file = Path(path)
    if file.suffix.lower() == ".csv":
        rows = [",".join(CSV_COLUMNS)]
        for image, pose in poses.items():
            rotvec, translation = rotvec_translation_from_matrix(pose)
            rows.append(",".join([image] + [f"{v:.9f}" for v in (*translation, *rotvec)]))
        file.write_text("# flange2base per image: x, y, z (m), rotation vector (rad), as the UR controller reports\n"
                        + "\n".join(rows) + "\n", encoding="utf-8")
    else:
        data = {"kind": "robot_poses", "frame": "flange2base",
                "poses": [{"image": image, "flange2base": to_plain(pose)} for image, pose in poses.items()]}
        dump_yaml(file, data, "flange2base per image: 4x4 row-major, metres")

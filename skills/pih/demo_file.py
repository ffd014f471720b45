"""Demonstration files: time, TCP pose and wrench at the control rate, relative to the hole.

Format (UTF-8 text): a YAML header in ``#`` comment lines, then CSV with one header row::

    # chargehand demonstration
    # format: chargehand-demonstration
    # version: 1
    # task: peg_in_hole_round          # free text: what was taught
    # peg: round                       # round | square
    # hole: round                      # the hole's name in the part model
    # rate_hz: 125.0                   # control rate of the samples
    # frame: hole                      # poses: the TCP in the hole frame (z into the hole)
    # wrench_frame: tcp                # wrench: environment on the tool, TCP frame, about the TCP
    # hole2base: [[...], [...], [...], [...]]   # the hole pose the demonstration was recorded against
    # source: free text (simulated demonstrator, seed 0 / freedrive on 10.0.0.2)
    # command: the command line that wrote it
    t_s,x_m,y_m,z_m,qx,qy,qz,qw,fx_n,fy_n,fz_n,mx_nm,my_nm,mz_nm
    0.000000,0.0001,...

Columns: time since the first sample (s, strictly increasing); TCP position (m) and orientation
(unit quaternion, x y z w) in the hole frame; wrench (N, N m). The loader reads at most
:data:`MAX_BYTES` and :data:`MAX_ROWS` and refuses any malformed or non-finite value with
``file:line`` and the column; nothing in the file is executed.
"""

from __future__ import annotations

import hashlib
import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

FORMAT = "chargehand-demonstration"
VERSION = 1
COLUMNS = ("t_s", "x_m", "y_m", "z_m", "qx", "qy", "qz", "qw", "fx_n", "fy_n", "fz_n", "mx_nm", "my_nm", "mz_nm")
MAX_BYTES = 30_000_000
MAX_ROWS = 200_000
MIN_ROWS = 10
_REQUIRED: dict[str, type | tuple[type, ...]] = {
    "format": str, "version": int, "task": str, "peg": str, "hole": str, "rate_hz": (int, float),
             "frame": str, "wrench_frame": str, "hole2base": list}
_OPTIONAL: dict[str, type] = {"source": str, "command": str, "created": str, "notes": str}


class DemoFileError(ValueError):
    """A demonstration file is missing or malformed; the message starts with ``file:line``."""


@dataclass(frozen=True)
class Demonstration:
    """One demonstration.

    Attributes:
        t_s: (N,) sample times from 0, s.
        position_m: (N, 3) TCP positions in the hole frame.
        q_xyzw: (N, 4) TCP orientations in the hole frame (unit quaternions).
        wrench: (N, 6) wrench on the tool in the TCP frame, N and N m.
        task, peg, hole: what was demonstrated (``peg`` round or square; ``hole`` its name).
        rate_hz: the control rate of the samples.
        hole2base: (4, 4) the hole pose the demonstration was recorded against.
        source, command: how it was made.
        sha256: digest of the file it was read from ("" when built in memory).
    """

    t_s: FloatArray
    position_m: FloatArray
    q_xyzw: FloatArray
    wrench: FloatArray
    task: str
    peg: str
    hole: str
    rate_hz: float
    hole2base: FloatArray
    source: str = ""
    command: str = ""
    sha256: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample, s."""
        return float(self.t_s[-1] - self.t_s[0])

    def header(self) -> dict[str, Any]:
        """The YAML header of this demonstration."""
        out: dict[str, Any] = {"format": FORMAT, "version": VERSION, "task": self.task, "peg": self.peg,
                               "hole": self.hole, "rate_hz": float(self.rate_hz), "frame": "hole",
                               "wrench_frame": "tcp",
                               "hole2base": [[round(float(v), 9) for v in row] for row in self.hole2base]}
        if self.source:
            out["source"] = self.source
        if self.command:
            out["command"] = self.command
        out.update(self.extra)
        return out


def save_demonstration(path: str | Path, demo: Demonstration) -> None:
    """Write ``demo`` to ``path`` (see the module docstring). Written to a temporary file and
    renamed, so a reader never sees half a file."""
    head = yaml.safe_dump(demo.header(), sort_keys=False, default_flow_style=None, width=200)
    buf = io.StringIO()
    buf.write("# chargehand demonstration\n")
    for line in head.splitlines():
        buf.write(f"# {line}\n")
    buf.write(",".join(COLUMNS) + "\n")
    data = np.column_stack([demo.t_s, demo.position_m, demo.q_xyzw, demo.wrench])
    for row in data:
        buf.write(f"{row[0]:.6f}," + ",".join(f"{v:.7g}" for v in row[1:]) + "\n")
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.name}.tmp")
    tmp.write_text(buf.getvalue(), encoding="utf-8")
    tmp.replace(target)


def _header_error(path: Path, node: yaml.Node | None, offset: int, message: str) -> DemoFileError:
    line = offset + (node.start_mark.line if node is not None else 0) + 1
    return DemoFileError(f"{path}:{line}: {message}")


def _parse_header(path: Path, lines: list[str]) -> dict[str, Any]:
    text = "\n".join(line[2:] if line.startswith("# ") else line[1:] for line in lines[1:])
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = 2 + (mark.line if mark is not None else 0)
        raise DemoFileError(f"{path}:{line}: header: invalid YAML: {getattr(exc, 'problem', exc)}") from None
    if not isinstance(data, dict) or not isinstance(node, yaml.MappingNode):
        raise DemoFileError(f"{path}:2: header: expected 'key: value' lines after '# chargehand demonstration'")
    keys = {str(k.value): k for k, _ in node.value}
    for key, kind in _REQUIRED.items():
        if key not in data:
            raise DemoFileError(f"{path}:2: header: missing field '{key}' (required: {', '.join(_REQUIRED)})")
        if not isinstance(data[key], kind) or isinstance(data[key], bool):
            expected = getattr(kind, "__name__", "a number")
            raise _header_error(path, keys[key], 1, f"header field '{key}': expected {expected}, "
                                                    f"found {data[key]!r}")
    for key in data:
        if key not in _REQUIRED and key not in _OPTIONAL:
            raise _header_error(path, keys.get(str(key)), 1, f"header: unknown field '{key}'; allowed: "
                                                             f"{', '.join([*_REQUIRED, *_OPTIONAL])}")
    checks = [("format", data["format"] == FORMAT, f"expected '{FORMAT}'"),
              ("version", data["version"] == VERSION, f"expected {VERSION}"),
              ("peg", data["peg"] in ("round", "square"), "expected round or square"),
              ("frame", data["frame"] == "hole", "expected 'hole' (poses of the TCP in the hole frame)"),
              ("wrench_frame", data["wrench_frame"] == "tcp", "expected 'tcp'"),
              ("rate_hz", isinstance(data["rate_hz"], (int, float)) and 1 <= data["rate_hz"] <= 1000,
               "expected a rate in [1, 1000] Hz")]
    for key, ok, expected in checks:
        if not ok:
            raise _header_error(path, keys[key], 1, f"header field '{key}': {expected}, found {data[key]!r}")
    try:
        h = np.asarray(data["hole2base"], dtype=np.float64)
    except (TypeError, ValueError):
        h = np.zeros(0)
    if h.shape != (4, 4) or not np.all(np.isfinite(h)) or not np.allclose(h[3], [0, 0, 0, 1]) or \
            not np.allclose(h[:3, :3] @ h[:3, :3].T, np.eye(3), atol=1e-5):
        raise _header_error(path, keys["hole2base"], 1, "header field 'hole2base': expected a 4 x 4 rigid transform "
                                                        "(rotation rows orthonormal, last row 0 0 0 1)")
    data["hole2base"] = h
    return data


def load_demonstration(path: str | Path) -> Demonstration:
    """Read and check a demonstration file. Raises DemoFileError (``file:line: ...``)."""
    p = Path(path)
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise DemoFileError(f"{p}: expected a demonstration file, cannot read it: {exc.strerror}") from None
    if size > MAX_BYTES:
        raise DemoFileError(f"{p}: {size} bytes, more than the {MAX_BYTES} a demonstration may have")
    try:
        raw = p.read_bytes()
        text = raw.decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise DemoFileError(f"{p}: expected UTF-8 text: {exc}") from None
    lines = text.splitlines()
    if not lines or lines[0].strip() != "# chargehand demonstration":
        raise DemoFileError(f"{p}:1: expected the first line '# chargehand demonstration'")
    n_head = 1
    while n_head < len(lines) and lines[n_head].startswith("#"):
        n_head += 1
    header = _parse_header(p, lines[:n_head])
    if n_head >= len(lines) or tuple(c.strip() for c in lines[n_head].split(",")) != COLUMNS:
        raise DemoFileError(f"{p}:{n_head + 1}: expected the column row '{','.join(COLUMNS)}'")
    rows = lines[n_head + 1:]
    if len(rows) > MAX_ROWS:
        raise DemoFileError(f"{p}:{n_head + 2 + MAX_ROWS}: more than {MAX_ROWS} samples")
    data = np.empty((len(rows), len(COLUMNS)))
    for i, row in enumerate(rows):
        lineno = n_head + 2 + i
        cells = row.split(",")
        if len(cells) != len(COLUMNS):
            raise DemoFileError(f"{p}:{lineno}: expected {len(COLUMNS)} values, found {len(cells)}")
        for j, cell in enumerate(cells):
            try:
                value = float(cell)
            except ValueError:
                raise DemoFileError(f"{p}:{lineno}: column '{COLUMNS[j]}': expected a number, found {cell.strip()!r}") \
                    from None
            if not math.isfinite(value):
                raise DemoFileError(f"{p}:{lineno}: column '{COLUMNS[j]}': expected a finite number, found "
                                    f"{cell.strip()!r}")
            data[i, j] = value
        if i and data[i, 0] <= data[i - 1, 0]:
            raise DemoFileError(f"{p}:{lineno}: column 't_s': expected times to increase, found {data[i, 0]:g} after "
                                f"{data[i - 1, 0]:g}")
        norm = float(np.linalg.norm(data[i, 4:8]))
        if abs(norm - 1.0) > 1e-3:
            raise DemoFileError(f"{p}:{lineno}: columns qx..qw: expected a unit quaternion, found length {norm:.4f}")
        if abs(data[i, 1:4]).max() > 2.0:
            raise DemoFileError(f"{p}:{lineno}: columns x_m..z_m: expected positions within 2 m of the hole")
    if len(rows) < MIN_ROWS:
        raise DemoFileError(f"{p}: expected at least {MIN_ROWS} samples, found {len(rows)}")
    dt = np.diff(data[:, 0])
    rate = float(header["rate_hz"])
    if abs(float(np.median(dt)) * rate - 1.0) > 0.25:
        raise DemoFileError(f"{p}: the samples are {1 / float(np.median(dt)):.1f} Hz apart, the header says "
                            f"rate_hz {rate:g}")
    return Demonstration(
        t_s=data[:, 0] - data[0, 0], position_m=data[:, 1:4], q_xyzw=data[:, 4:8] / np.linalg.norm(data[:, 4:8], axis=1,
                                                                                                  keepdims=True),
        wrench=data[:, 8:14], task=header["task"], peg=header["peg"], hole=header["hole"], rate_hz=rate,
        hole2base=header["hole2base"], source=str(header.get("source", "")), command=str(header.get("command", "")),
        sha256=hashlib.sha256(raw).hexdigest(),
        extra={k: header[k] for k in _OPTIONAL if k in header and k not in ("source", "command")})

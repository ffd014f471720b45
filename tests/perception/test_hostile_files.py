"""Hostile files through the real ``chargehand`` commands, under a memory cap.

Hypothesis generates hostile YAML documents (alias bombs, deep nesting, long scalars and
integers, tags, huge lists, non-finite and huge numbers, garbage), CSV files (non-finite, huge,
over-long and malformed cells) and images (headers claiming up to 2^31 pixels per side, garbage
after a format's magic bytes). Each goes to the command that reads that kind of file, run by
``hostile_worker.py`` in a subprocess whose address space is capped at its size after warm-up
plus 768 MiB: a loader that believed a header or expanded an alias bomb would fail there. Every
case must give exit code 2, one message naming the file (and the line, column and field where
the fault is in the file), no traceback, and take less than 5 s (generous: the refusals take
milliseconds; the machine is shared). Special files (FIFO, ``/dev/zero``, a folder, a sparse
2 GiB file) are tried for every kind.
"""

from __future__ import annotations

import itertools
import json
import os
import queue
import re
import subprocess
import sys
import threading
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from perception.calibration import save_intrinsics, save_robot_poses
from perception.camera import CameraIntrinsics
from perception.contact import save_contact_csv
from perception.contact.synthetic import synthetic_contact_samples
from perception.limits import MAX_CONTACT_SAMPLES
from perception.tag.synthetic import make_tag_template
from tests.perception.test_bounded_loading import (
    ALIAS_BOMB,
    INTRINSICS,
    bmp_claiming,
    jpeg_claiming,
    png_claiming,
    tiff_claiming,
)

WORKER = Path(__file__).with_name("hostile_worker.py")
REPO = Path(__file__).resolve().parents[2]
HEADROOM_MB = 768
TIME_LIMIT_S = 5.0
POSES_YAML = ("kind: robot_poses\nframe: flange2base\nposes:\n- image: view01.png\n"
              "  flange2base: [[1.0, 0.0, 0.0, 0.4], [0.0, 1.0, 0.0, 0.1], [0.0, 0.0, 1.0, 0.3],\n"
              "                [0.0, 0.0, 0.0, 1.0]]\n")
SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[
    HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.large_base_example])


class Worker:
    """The subprocess: one JSON line in, one JSON line out, with a timeout per case."""

    def __init__(self, folder: Path, warm_up: list[list[str]]) -> None:
        self.process = subprocess.Popen([sys.executable, str(WORKER), str(HEADROOM_MB)], cwd=folder, text=True,
                                        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        env={**os.environ, "PYTHONPATH": str(REPO)})
        self.lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()
        self._send(warm_up)
        assert self._receive(120.0) == "ready", self.process.stderr.read() if self.process.stderr else ""

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self.lines.put(line.rstrip("\n"))

    def _send(self, value: object) -> None:
        assert self.process.stdin is not None
        self.process.stdin.write(json.dumps(value) + "\n")
        self.process.stdin.flush()

    def _receive(self, timeout_s: float) -> str:
        try:
            return self.lines.get(timeout=timeout_s)
        except queue.Empty:
            self.process.kill()
            raise AssertionError(f"no answer within {timeout_s} s: the command hangs (or the worker died)") from None

    def case(self, argv: list[str]) -> dict:
        """Run one command line; its result (code, stderr, seconds, error)."""
        assert self.process.poll() is None, "the worker died (memory cap?)"
        self._send(argv)
        return json.loads(self._receive(30.0))

    def close(self) -> None:
        if self.process.stdin is not None:
            self.process.stdin.close()
        try:
            self.process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.process.kill()


class Cell:
    """Valid files around the hostile one, and the command line of each kind of file."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.counter = itertools.count()
        self.intrinsics = root / "K.yaml"
        save_intrinsics(self.intrinsics, CameraIntrinsics.pinhole(500.0, (640, 480)))
        self.template = root / "tag.png"
        cv2.imwrite(str(self.template), make_tag_template(170, 120, seed=0))
        self.image = root / "scene.png"
        cv2.imwrite(str(self.image), np.random.default_rng(0).integers(0, 255, (480, 640), dtype=np.uint8))
        self.views = root / "views"
        self.views.mkdir()
        cv2.imwrite(str(self.views / "view01.png"), np.full((48, 64), 128, np.uint8))
        self.poses = root / "poses.csv"
        save_robot_poses(self.poses, {"view01.png": np.eye(4)})
        self.contact = root / "contact.csv"
        save_contact_csv(self.contact, *synthetic_contact_samples(40, seed=0))

    def folder(self) -> Path:
        folder = self.root / f"case{next(self.counter)}"
        folder.mkdir()
        return folder

    def argv(self, kind: str, path: Path) -> list[str]:
        """The command line that reads ``path`` as a file of ``kind``."""
        out = str(path.parent / "out")
        board = ["--board", "9x6", "--square-mm", "25"]
        hand_eye = ["calibrate", "hand-eye", *board, "--intrinsics", str(self.intrinsics)]
        template, image, intrinsics = str(self.template), str(self.image), str(self.intrinsics)
        return {
            "intrinsics": ["locate-tag", "--template", template, "--image", image, "--intrinsics", str(path)],
            "image": ["locate-tag", "--template", template, "--image", str(path), "--intrinsics", intrinsics],
            "template": ["locate-tag", "--template", str(path), "--image", image, "--intrinsics", intrinsics],
            "folder": ["calibrate", "camera", "--images", str(path.parent), "--board", "9x6", "--square-mm", "25",
                       "-o", out + ".yaml"],
            "poses": [*hand_eye, "--images", str(self.views), "--poses", str(path), "-o", out + ".yaml"],
            "contact": ["train-contact", "--csv", str(path), "-o", out + ".skops"],
        }[kind]

    def warm_up(self) -> list[list[str]]:
        return [self.argv("image", self.image), self.argv("contact", self.contact), self.argv("poses", self.poses)]


@pytest.fixture(scope="module")
def cell(tmp_path_factory: pytest.TempPathFactory) -> Cell:
    return Cell(tmp_path_factory.mktemp("hostile"))


@pytest.fixture(scope="module")
def worker(cell: Cell):
    running = Worker(cell.root, cell.warm_up())
    yield running
    running.close()


def check(worker: Worker, cell: Cell, kind: str, name: str, content: bytes, expect: str) -> dict:
    """Write ``content`` as ``name`` in a fresh folder, run the command of ``kind``, check the
    promise (exit 2, ``expect`` in the one-line message after the file name, no traceback, < 5 s)."""
    path = cell.folder() / name
    path.write_bytes(content)
    result = worker.case(cell.argv(kind, path))
    assert result["error"] is None, result["error"]
    stderr = result["stderr"]
    assert result["code"] == 2, stderr
    assert "Traceback" not in stderr and stderr.count("\n") == 1, stderr
    assert re.search(re.escape(str(path)) + expect, stderr), f"expected {expect!r} after the path in: {stderr}"
    assert result["seconds"] < TIME_LIMIT_S, f"{result['seconds']:.1f} s to refuse {name}"
    return result


# -- YAML ---------------------------------------------------------------------------------------

def bomb(width: int, levels: int) -> str:
    """An alias bomb: ``width`` ** ``levels`` scalars once walked, in a few hundred bytes."""
    lines = [f"l0: &l0 [{', '.join(['lol'] * width)}]"]
    lines += [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * width)}]" for i in range(1, levels)]
    return "\n".join(lines) + "\n"


@st.composite
def hostile_yaml(draw: st.DrawFn) -> tuple[str, bytes, str]:
    """(kind, content, expected message after the path) of a hostile intrinsics or poses file."""
    kind = draw(st.sampled_from(["intrinsics", "poses"]))
    base = INTRINSICS if kind == "intrinsics" else POSES_YAML
    attack = draw(st.sampled_from(["bomb", "nesting", "scalar", "integer", "tag", "nodes", "number", "duplicate",
                                   "text", "binary"]))
    where = r":\d+:\d+: "
    if attack == "bomb":
        width, levels = draw(st.integers(2, 12)), draw(st.integers(5, 12))
        if width**levels <= 100_000:
            levels = 17
        return kind, (base + bomb(width, levels)).encode(), where + "document too large"
    if attack == "nesting":
        depth = draw(st.integers(33, 20_000))
        opening, closing = draw(st.sampled_from([("[", "]"), ("{a: ", "}")]))
        body = draw(st.sampled_from(["flow", "block"]))
        text = f"x: {opening * depth}1{closing * depth}\n" if body == "flow" else "x:\n" + "- " * depth + "1\n"
        return kind, (base + text).encode(), where + "(nesting too deep|invalid YAML: exceeded maximum nesting)"
    if attack == "scalar":
        return kind, (base + "x: " + "a" * draw(st.integers(4097, 200_000)) + "\n").encode(), where + "value too long"
    if attack == "integer":
        digits = draw(st.integers(19, 4096))
        return kind, (base + "x: " + "7" * digits + "\n").encode(), where + f"integer of {digits} digits"
    if attack == "tag":
        tag = draw(st.sampled_from(["!!python/object/apply:os.system", "!!python/name:os.system", "!!set", "!!binary",
                                    "!!str", "!!omap", "!custom", "!<tag:yaml.org,2002:int>"]))
        value = draw(st.sampled_from(["[ls]", "{x: 1}", "'1'", "1"]))
        return kind, (base + f"x: {tag} {value}\n").encode(), where + "YAML tags are not allowed"
    if attack == "nodes":
        count = draw(st.integers(20_001, 40_000))
        return kind, (base + "x: [" + ",".join(["0"] * count) + "]\n").encode(), where + "document too large"
    if attack == "number":
        number = draw(st.sampled_from(["1e308", "-1.0e+309", ".nan", ".inf", "-.inf", "1e7", "-123456789012345678"]))
        if kind == "intrinsics":
            text, field = base.replace("[500.0, 0.0", f"[{number}, 0.0", 1), r"'camera_matrix_px\[0\]\[0\]'"
        else:
            text, field = base.replace("[[1.0, 0.0", f"[[{number}, 0.0", 1), r"'poses\[0\]\.flange2base\[0\]\[0\]'"
        return kind, text.encode(), where + f"field {field}: expected a (finite )?number"
    if attack == "duplicate":
        return kind, (base + base.splitlines()[1] + "\n").encode(), where + "duplicate key"
    if attack == "text":
        return kind, draw(st.text(alphabet="[]{}:-,&*!|>'\"#?\n ab1.", max_size=300)).encode(), ""
    return kind, draw(st.binary(max_size=300)), ""


@SETTINGS
@given(hostile_yaml())
@example(("intrinsics", ALIAS_BOMB.encode(), r":\d+:\d+: document too large"))  # 341 bytes
@example(("intrinsics", (INTRINSICS + "x: " + "[" * 10_000 + "]" * 10_000).encode(),
          r":\d+:\d+: (nesting|invalid YAML)"))
@example(("poses", (POSES_YAML + "x: " + "9" * 5000 + "\n").encode(), r":7:4: value too long: 5000 characters"))
def test_hostile_yaml_files(worker: Worker, cell: Cell, case: tuple[str, bytes, str]) -> None:
    kind, content, expect = case
    check(worker, cell, kind, "K.yaml" if kind == "intrinsics" else "poses.yaml", content, expect)


# -- CSV ----------------------------------------------------------------------------------------

CSV_KINDS = {
    "contact": ("Fx,Fy,Fz,Mx,My,Mz,label", "1.5,-2.0,-12.0,0.1,-0.2,0.0,1", ("Fx", "Fy", "Fz", "Mx", "My", "Mz")),
    "poses": ("image,x_m,y_m,z_m,rx_rad,ry_rad,rz_rad", "view01.png,0.4,0.1,0.3,0.0,0.0,0.1",
              ("x_m", "y_m", "z_m", "rx_rad", "ry_rad", "rz_rad")),
}
NOT_A_NUMBER = st.text(alphabet="abcdefxyzEe+-._ 0123456789!$%&()/:;<=>?@[]^{}|~", min_size=1, max_size=20).filter(
    lambda text: not re.fullmatch(r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?", text.strip()))


@st.composite
def hostile_csv(draw: st.DrawFn) -> tuple[str, bytes, str]:
    kind = draw(st.sampled_from(sorted(CSV_KINDS)))
    header, good, numeric = CSV_KINDS[kind]
    before = draw(st.integers(0, 4))
    line = 2 + before + (1 if kind == "contact" else 0)  # a comment line first in contact files
    column = draw(st.sampled_from(numeric))
    cell = draw(st.one_of(
        st.sampled_from(["nan", "NaN", "inf", "-inf", "+Infinity", "1e308", "-1e309", "1e7", "-2e6", "1_0", "0x1f",
                         ""]),
        st.integers(65, 4000).map(lambda n: "9" * n), NOT_A_NUMBER))
    cells = dict(zip(header.split(","), good.split(",")))
    cells[column] = cell
    bad = ",".join(cells.values())
    rows = [header, *[good.replace("view01.png", f"v{i}.png") if kind == "poses" else good for i in range(before)], bad,
            good.replace("view01.png", "w.png")]
    if kind == "contact":
        rows.insert(0, "# Fx..Mz in N and N m, label 1 advance")
    expect = rf":{line}: (line too long|column '{column}': )"
    return kind, ("\n".join(rows) + "\n").encode(), expect


@SETTINGS
@given(hostile_csv())
@example(("contact", b"Fx,Fy,Fz,Mx,My,Mz,label\n1e308,0,0,0,0,0,1\n0,0,0,0,0,0,0\n",
          r":2: column 'Fx': '1e308' is out of range"))
@example(("contact", b"Fx,Fy,Fz,Mx,My,Mz,label\n0,0,0,nan,0,0,1\n0,0,0,0,0,0,0\n",
          r":2: column 'Mx': expected a finite number"))
@example(("poses", b"image,x_m,y_m,z_m,rx_rad,ry_rad,rz_rad\nview01.png,0.4,0.1," + b"9" * 5000 + b",0,0,0\n",
          r":2: line too long: 5025 characters, at most 4096"))
def test_hostile_csv_files(worker: Worker, cell: Cell, case: tuple[str, bytes, str]) -> None:
    kind, content, expect = case
    check(worker, cell, kind, f"{kind}.csv", content, expect)


def test_too_many_training_rows(worker: Worker, cell: Cell) -> None:
    rows = "Fx,Fy,Fz,Mx,My,Mz,label\n" + "1,2,3,0.1,0.2,0.3,1\n" * (MAX_CONTACT_SAMPLES + 1)
    check(worker, cell, "contact", "contact.csv", rows.encode(), rf":{MAX_CONTACT_SAMPLES + 2}: too many rows")


# -- images -------------------------------------------------------------------------------------

CLAIMS = {"png": (png_claiming, 2**31 - 1), "jpg": (jpeg_claiming, 65_535), "bmp": (bmp_claiming, 2**31 - 1),
          "tif": (tiff_claiming, 2**32 - 1),
          "pgm": (lambda w, h: f"P5\n{w} {h}\n255\n".encode() + bytes(64), 999_999_999)}
MAGIC = {"png": b"\x89PNG\r\n\x1a\n", "jpg": b"\xff\xd8", "bmp": b"BM", "tif": b"II*\x00", "pgm": b"P5\n"}


@st.composite
def hostile_image(draw: st.DrawFn) -> tuple[str, str, bytes, str]:
    kind = draw(st.sampled_from(["image", "template", "folder"]))
    suffix = draw(st.sampled_from(sorted(CLAIMS)))
    if draw(st.booleans()):
        make, largest = CLAIMS[suffix]
        width = draw(st.integers(50_000_001 // largest + 1, largest))  # then some height passes a limit
        height = draw(st.integers(50_000_001 // width + 1 if width <= 100_000 else 1, largest))
        return kind, suffix, make(width, height), rf": image too large: the \w+ header claims {width} x {height} px"
    return kind, suffix, MAGIC[suffix] + draw(st.binary(max_size=200)), ": (not a readable|image too large)"


@SETTINGS
@given(hostile_image())
@example(("image", "png", png_claiming(100_000, 100_000),
          r": image too large: the PNG header claims 100000 x 100000 px"))
@example(("folder", "jpg", jpeg_claiming(40_000, 25_000),
          r": image too large: the JPEG header claims 40000 x 25000 px"))
def test_hostile_images(worker: Worker, cell: Cell, case: tuple[str, str, bytes, str]) -> None:
    kind, suffix, content, expect = case
    check(worker, cell, kind, f"bad.{suffix}", content, expect)


# -- special files ------------------------------------------------------------------------------

FILE_NAMES = {"intrinsics": "K.yaml", "image": "scene.png", "template": "tag.png", "poses": "poses.csv",
              "contact": "contact.csv"}


@pytest.mark.parametrize("special", ["fifo", "dev_zero", "folder", "sparse_2_gib"])
@pytest.mark.parametrize("kind", sorted(FILE_NAMES))
def test_special_files(worker: Worker, cell: Cell, kind: str, special: str) -> None:
    path = cell.folder() / FILE_NAMES[kind]
    if special == "fifo":
        os.mkfifo(path)
        expect = ": expected a regular file .*found a FIFO"
    elif special == "dev_zero":
        path.symlink_to("/dev/zero")
        expect = ": expected a regular file .*found a character device"
    elif special == "folder":
        path.mkdir()
        expect = ": expected a regular file .*found a folder"
    else:
        with open(path, "wb") as handle:
            handle.truncate(2 << 30)
        expect = r": [\w ]+ too large: 2\.0 GiB, at most"
    result = worker.case(cell.argv(kind, path))
    assert result["error"] is None and result["code"] == 2, result
    assert re.search(re.escape(str(path)) + expect, result["stderr"]), result["stderr"]
    assert result["seconds"] < TIME_LIMIT_S
    direct = worker.case(cell.argv(kind, Path("/dev/zero")))  # the device itself, not a link
    assert direct["code"] == 2 and "/dev/zero" in direct["stderr"], direct

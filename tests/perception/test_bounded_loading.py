"""Every file perception reads is read within limits: hostile files are refused quickly, with
the file, the line (and column) and the limit in the message (docs/perception.md, "Limits")."""

from __future__ import annotations

import os
import struct
import time
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest

from perception import limits
from perception.boundedio import read_bytes, read_text
from perception.calibration import load_hand_eye, load_intrinsics, load_robot_poses, save_intrinsics
from perception.camera import CameraIntrinsics
from perception.contact import load_contact_csv
from perception.errors import FileFormatError
from perception.imageheader import HeaderError, image_header
from perception.images import list_images, load_image, load_images, load_template
from perception.yamlparse import parse_yaml

#: the classic "billion laughs": 341 bytes, 9^9 = 387 420 489 strings once the aliases are walked
ALIAS_BOMB = ('a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n'
              + "".join(f"{b}: &{b} [{','.join([f'*{a}'] * 9)}]\n" for a, b in zip("abcdefgh", "bcdefghi")))
INTRINSICS = ("kind: camera_intrinsics\nimage_size_px: [640, 480]\n"
              "camera_matrix_px:\n- [500.0, 0.0, 320.0]\n- [0.0, 500.0, 240.0]\n- [0.0, 0.0, 1.0]\n"
              "dist_coeffs: [0.0, 0.0, 0.0, 0.0, 0.0]\n")


def refused(call, *args, match: str, **kwargs) -> str:
    """Assert ``call`` raises FileFormatError matching ``match``, in less than 5 s (the refusals
    take milliseconds; the bound is generous because the test machine is shared); return the
    message."""
    start = time.perf_counter()
    with pytest.raises(FileFormatError, match=match) as info:
        call(*args, **kwargs)
    assert time.perf_counter() - start < 5.0, "a refusal must not depend on the size the file claims"
    return str(info.value)


# -- every file ---------------------------------------------------------------------------------

def test_only_regular_files_are_read_and_a_fifo_does_not_block(tmp_path: Path) -> None:
    fifo = tmp_path / "calib.yaml"
    os.mkfifo(fifo)
    refused(load_intrinsics, fifo, match=r"calib\.yaml: expected a regular file .*found a FIFO")
    refused(load_intrinsics, "/dev/zero", match=r"/dev/zero: expected a regular file .*character device")
    refused(load_contact_csv, tmp_path, match="found a folder")
    link = tmp_path / "zero.csv"
    link.symlink_to("/dev/zero")
    refused(load_contact_csv, link, match="character device")
    refused(load_robot_poses, fifo.with_suffix(".csv"), match="robot poses file not found")


def test_a_2_gb_file_is_refused_by_its_size_without_reading_it(tmp_path: Path) -> None:
    big = tmp_path / "big.yaml"
    with open(big, "wb") as handle:
        handle.truncate(2 << 30)  # sparse: no disk used
    message = refused(load_intrinsics, big,
                      match=r"big\.yaml: camera intrinsics file too large: 2\.0 GiB, at most 1\.0 MiB")
    assert "Traceback" not in message
    big = big.rename(tmp_path / "big.csv")
    refused(load_contact_csv, big, match="too large: 2.0 GiB, at most 16.0 MiB")
    refused(load_image, big.rename(tmp_path / "big.png"), match="too large: 2.0 GiB, at most 256.0 MiB")


def test_read_bytes_caps_and_utf8_errors_are_located(tmp_path: Path) -> None:
    path = tmp_path / "f.txt"
    path.write_bytes(b"12345")
    assert read_bytes(path, 5, "file") == b"12345"
    refused(read_bytes, path, 4, "file", match="too large: 5 bytes, at most 4 bytes")
    path.write_bytes(b"kind: x\nname: caf\xe9\n")
    refused(read_text, path, 100, "YAML file", match=r"f\.txt:2:10: YAML file is not UTF-8 text \(byte 0xe9")


# -- YAML ---------------------------------------------------------------------------------------

@pytest.mark.parametrize(("text", "message"), [
    (ALIAS_BOMB, r"f\.yaml:\d+:\d+: document too large: more than 20000 nodes \(an alias counts"),
    ("[" * 10_000 + "]" * 10_000,
     r"f\.yaml:1:\d+: (nesting too deep: more than 32|invalid YAML: exceeded maximum nesting)"),
    ("- " * 10_000 + "1", r"f\.yaml:1:65: nesting too deep: more than 32 levels"),
    ("a: " + "{b: " * 40 + "1" + "}" * 40, r"f\.yaml:1:\d+: nesting too deep"),
    ("a: " + "9" * 5000, r"f\.yaml:1:4: value too long: 5000 characters, at most 4096"),
    ("a: " + "9" * 4000, r"f\.yaml:1:4: integer of 4000 digits, at most 18"),
    ("a: -1234567890123456789", r"f\.yaml:1:4: integer of 19 digits"),
    ("a: [" + ",".join(["1"] * 25_000) + "]", r"f\.yaml:1:\d+: document too large: more than 20000 nodes"),
    ("a: !!python/object/apply:os.system [ls]", r"f\.yaml:1:4: YAML tags are not allowed .*python/object/apply"),
    ("a: !!set {x}", r"f\.yaml:1:4: YAML tags are not allowed .*set"),
    ("a: !!str 5", r"f\.yaml:1:4: YAML tags are not allowed"),
    ("a: 1\nb: 2\na: 3\n", r"f\.yaml:3:1: duplicate key 'a' \(first at line 1\)"),
    ("a: 1\n---\nb: 2\n", r"f\.yaml:2:1: expected one YAML document, found a second one"),
    ("a: &x [1, *x]", r"f\.yaml:1:11: alias \*x refers to a node that contains it"),
    ("a: *nope", r"f\.yaml:1:4: alias \*nope is not defined"),
    ("? [1, 2]\n: 3\n", r"f\.yaml:1:3: a mapping key must be a plain value"),
    ("a: [1, 2\n", r"f\.yaml:2:1: invalid YAML"),
    ("a: 1\nb: x\x01y\n", r"f\.yaml:2:5: invalid YAML: character #x0001"),
])
def test_hostile_yaml_is_refused_at_line_and_column(text: str, message: str) -> None:
    refused(parse_yaml, text, "f.yaml", match=message)


def test_yaml_1_2_core_scalars() -> None:
    data, node = parse_yaml("a: [1e9, 5e1, -2.5E-3, .inf, -.Inf, 0x1f, 0o17, 7, +3, ~, null, true, False, yes, on, "
                            "1_000, '1', 1:30, 0b11, '']\nb:\n", "f.yaml")
    assert data["a"][:13] == [1e9, 50.0, -2.5e-3, float("inf"), float("-inf"), 31, 15, 7, 3, None, None, True, False]
    assert data["a"][13:] == ["yes", "on", "1_000", "1", "1:30", "0b11", ""] and data["b"] is None
    assert node is not None and node.start_mark.line == 0
    assert parse_yaml("", "f.yaml") == (None, None)
    # aliases are fine while they stay small: the same list twice
    assert parse_yaml("a: &r [1, 2]\nb: *r\n", "f.yaml")[0] == {"a": [1, 2], "b": [1, 2]}


def test_a_just_allowed_document_is_read(tmp_path: Path) -> None:
    rows = "".join(f"- image: v{i:04d}.png\n"
                   "  flange2base: [[1, 0, 0, 0.4], [0, 1, 0, 0.1], [0, 0, 1, 0.3], [0, 0, 0, 1]]\n"
                   for i in range(limits.MAX_POSES))
    path = tmp_path / "poses.yaml"
    path.write_text("kind: robot_poses\nposes:\n" + rows)
    assert len(load_robot_poses(path)) == limits.MAX_POSES
    extra = "- image: extra.png\n  translation_m: [0, 0, 0]\n  rotvec_rad: [0, 0, 0]\n"
    path.write_text("kind: robot_poses\nposes:\n" + rows + extra)
    refused(load_robot_poses, path,
            match=r"poses\.yaml:\d+:\d+: field 'poses\[500\]': too many poses: 501, at most 500")


@pytest.mark.parametrize(("replace", "value", "message"), [
    ("500.0, 0.0, 320.0", "1e308, 0.0, 320.0",
     r"K\.yaml:4:4: field 'camera_matrix_px\[0\]\[0\]': expected a number of magnitude at most 1e\+06"),
    ("0.0, 500.0, 240.0", "0.0, 500.0, .nan",
     r"K\.yaml:5:16: field 'camera_matrix_px\[1\]\[2\]': expected a finite number, got nan"),
    ("500.0, 0.0, 320.0", "true, 0.0, 320.0",
     r"K\.yaml:4:4: field 'camera_matrix_px\[0\]\[0\]': expected a number, got True"),
    ("500.0, 0.0, 320.0", "500.0, 0.0", r"K\.yaml:3:1: field 'camera_matrix_px': expected rows of equal length"),
    ("[640, 480]", "[640, 480000]",
     r"K\.yaml:2:1: field 'image_size_px': expected two integers \[width, height\] in 1\.\.100000"),
    ("[640, 480]", "[" + ", ".join(["1"] * 3000) + "]",
     r"field 'image_size_px': expected 2 numbers .*got shape \(3000,\)"),
])
def test_numbers_in_calibration_files_are_finite_and_bounded(tmp_path: Path, replace: str, value: str,
                                                              message: str) -> None:
    path = tmp_path / "K.yaml"
    path.write_text(INTRINSICS.replace(replace, value, 1))
    text = refused(load_intrinsics, path, match=message)
    assert len(text) < 400, "values in messages are shortened"


def test_hand_eye_file_with_an_alias_bomb(tmp_path: Path) -> None:
    path = tmp_path / "camera2flange.yaml"
    path.write_text("kind: hand_eye\n" + ALIAS_BOMB + "camera2flange: *i\n")
    refused(load_hand_eye, path, match=r"camera2flange\.yaml:\d+:\d+: document too large")


# -- CSV ----------------------------------------------------------------------------------------

CONTACT_HEADER = "Fx,Fy,Fz,Mx,My,Mz,label\n"


@pytest.mark.parametrize(("row", "message"), [
    ("1e308,0,0,0,0,0,1", r"c\.csv:3: column 'Fx': '1e308' is out of range \(\|value\| <= 1e\+06\)"),
    ("0,nan,0,0,0,0,1", r"c\.csv:3: column 'Fy': expected a finite number, got 'nan'"),
    ("0,0,-inf,0,0,0,1", r"c\.csv:3: column 'Fz': expected a finite number, got '-inf'"),
    ("0,0,0," + "9" * 5000 + ",0,0,1", r"c\.csv:3: line too long: 5012 characters, at most 4096"),
    ("0,0,0," + "9" * 400 + ",0,0,1", r"c\.csv:3: column 'Mx': expected a number of at most 64 characters, got 400"),
    ("0,0,0,0,1_0,0,1", r"c\.csv:3: column 'My': expected a number, got '1_0'"),
    ("0,0,0,0,0,0x10,1", r"c\.csv:3: column 'Mz': expected a number, got '0x10'"),
    ("0,0,0,0,0,0,2", r"c\.csv:3: column 'label': expected 0 \(jammed\) or 1 \(advance\), got '2'"),
    ('0,0,0,"0,0,0,1', r"c\.csv:3: (malformed CSV line|expected 7 values)"),
    ("0,0,0,0,0,0,1,5", r"c\.csv:3: expected 7 values, got 8"),
])
def test_hostile_csv_cells_are_refused_at_their_line(tmp_path: Path, row: str, message: str) -> None:
    path = tmp_path / "c.csv"
    path.write_text(f"# wrenches\n{CONTACT_HEADER}{row}\n0,0,0,0,0,0,0\n")
    refused(load_contact_csv, path, match=message)


def test_csv_row_and_column_limits(tmp_path: Path) -> None:
    path = tmp_path / "c.csv"
    path.write_text(CONTACT_HEADER + "1,2,3,0.1,0.2,0.3,1\n" * limits.MAX_CONTACT_SAMPLES)
    assert load_contact_csv(path)[0].shape == (limits.MAX_CONTACT_SAMPLES, 6)
    path.write_text(CONTACT_HEADER + "1,2,3,0.1,0.2,0.3,1\n" * (limits.MAX_CONTACT_SAMPLES + 1))
    refused(load_contact_csv, path, match=rf"c\.csv:{limits.MAX_CONTACT_SAMPLES + 2}: too many rows: at most 20000")
    path.write_text("Fx,Fx,Fy,Fz,Mx,My,Mz,label\n0,0,0,0,0,0,0,1\n")
    refused(load_contact_csv, path, match=r"c\.csv:1: column\(s\) Fx appear more than once")
    path.write_bytes(b"Fx,Fy,Fz,Mx,My,Mz,label\n0,0,0,0\x00,0,0,1\n")
    refused(load_contact_csv, path, match=r"c\.csv:2: column 'Mx': expected a number, got '0\\x00'")


def test_pose_csv_numbers(tmp_path: Path) -> None:
    path = tmp_path / "p.csv"
    path.write_text("image,x_m,y_m,z_m,rx_rad,ry_rad,rz_rad\na.png,0.4,0.1,0.3,0,0,1e308\n")
    refused(load_robot_poses, path, match=r"p\.csv:2: column 'rz_rad': '1e308' is out of range")


# -- images -------------------------------------------------------------------------------------

def png_claiming(width: int, height: int) -> bytes:
    """A tiny PNG whose header claims ``width`` x ``height`` grey pixels."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b"")


def jpeg_claiming(width: int, height: int) -> bytes:
    data = bytearray(cv2.imencode(".jpg", np.zeros((8, 8), np.uint8))[1].tobytes())
    at = data.find(b"\xff\xc0")
    data[at + 5:at + 9] = struct.pack(">HH", height, width)
    return bytes(data)


def bmp_claiming(width: int, height: int) -> bytes:
    data = bytearray(cv2.imencode(".bmp", np.zeros((4, 4, 3), np.uint8))[1].tobytes())
    data[18:26] = struct.pack("<ii", width, -height)
    return bytes(data)


def tiff_claiming(width: int, height: int) -> bytes:
    entries = [(256, 4, 1, width), (257, 4, 1, height), (258, 3, 1, 8), (259, 3, 1, 1), (262, 3, 1, 1),
               (273, 4, 1, 8), (277, 3, 1, 1), (278, 4, 1, height), (279, 4, 1, 16)]
    ifd = struct.pack("<H", len(entries)) + b"".join(struct.pack("<HHII", *e) for e in entries) + b"\0\0\0\0"
    return b"II*\x00" + struct.pack("<I", 24) + b"\0" * 16 + ifd


BOMBS = {
    "png": png_claiming(25_000, 40_000),  # 1e9 px: below OpenCV's own 2^30 limit, 1 GB grey once decoded
    "jpg": jpeg_claiming(65_000, 65_000),
    "bmp": bmp_claiming(30_000, 30_000),
    "tif": tiff_claiming(40_000, 25_000),
    "pgm": b"P5\n# a comment\n40000 25000\n255\n" + b"\0" * 64,
    "pam": b"P7\nWIDTH 40000\nHEIGHT 25000\nDEPTH 1\nMAXVAL 255\nTUPLTYPE GRAYSCALE\nENDHDR\n" + b"\0" * 64,
}


@pytest.mark.parametrize("suffix", sorted(BOMBS))
def test_a_decompression_bomb_is_refused_before_decoding(tmp_path: Path, suffix: str, monkeypatch) -> None:
    path = tmp_path / f"bomb.{suffix}"
    path.write_bytes(BOMBS[suffix])

    def must_not_decode(*args, **kwargs):
        raise AssertionError("cv2.imdecode called on an image whose header claims too many pixels")

    monkeypatch.setattr(cv2, "imdecode", must_not_decode)
    refused(load_image, path,
            match=rf"bomb\.{suffix}: image too large: the \w+ header claims \d+ x \d+ px .*at most 50 Mpx")


@pytest.mark.parametrize("suffix", [".png", ".jpg", ".bmp", ".tif", ".pgm", ".ppm"])
def test_headers_of_real_encodings_match_the_decoded_size(tmp_path: Path, suffix: str) -> None:
    image = np.random.default_rng(0).integers(0, 255, (37, 53, 3), dtype=np.uint8)
    encoded = cv2.imencode(suffix, image[:, :, 0] if suffix == ".pgm" else image)[1].tobytes()
    header = image_header(encoded)
    assert (header.width, header.height) == (53, 37)
    path = tmp_path / f"x{suffix}"
    path.write_bytes(encoded)
    assert load_image(path).shape == (37, 53) and load_image(path, grey=False).shape == (37, 53, 3)


@pytest.mark.parametrize(("data", "message"), [
    (b"RIFF\x10\0\0\0WEBPVP8 ", "unsupported image format"),
    (b"\x89PNG\r\n\x1a\n\0\0", "truncated PNG header"),
    (b"\xff\xd8\xff\xda\0\x08", "no frame header"),
    (b"", "unsupported image format"),
    (png_claiming(0, 10), "claims 0 x 10 px"),
])
def test_unreadable_headers(tmp_path: Path, data: bytes, message: str) -> None:
    path = tmp_path / "x.png"
    path.write_bytes(data)
    refused(load_image, path, match=rf"x\.png: not a readable image: .*{message}")
    if data[:4] == b"RIFF":
        with pytest.raises(HeaderError):
            image_header(data)


def test_template_folder_and_total_limits(tmp_path: Path) -> None:
    big = tmp_path / "tag.png"
    cv2.imwrite(str(big), np.zeros((2100, 2000), np.uint8))
    refused(load_template, big, match=r"tag\.png: image too large: .*at most 4 Mpx")
    assert load_image(big).shape == (2100, 2000)
    for i in range(4):
        cv2.imwrite(str(tmp_path / f"v{i}.png"), np.zeros((100, 100), np.uint8))
    refused(list_images, tmp_path, max_images=3, match="5 image files, at most 3")
    files = list_images(tmp_path)
    refused(load_images, files[1:], max_total_pixels=25_000, match=r"v2\.png: the images up to this one hold")
    assert len(load_images(files[1:])) == 4


def test_intrinsics_file_still_round_trips(tmp_path: Path) -> None:
    path = tmp_path / "K.yaml"
    save_intrinsics(path, CameraIntrinsics.pinhole(600.0, (640, 480)))
    assert load_intrinsics(path).camera_matrix_px[0, 0] == 600.0

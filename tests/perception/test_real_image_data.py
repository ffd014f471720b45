"""The real photographs in the repository are OpenCV's samples, unchanged: every file is listed
with its SHA256 in SHA256SUMS and in the README, and nothing else is there."""

from __future__ import annotations

import hashlib

from tests.perception.conftest import REAL_IMAGES


def test_files_match_their_recorded_sha256() -> None:
    listed = dict(line.split()[::-1] for line in (REAL_IMAGES / "SHA256SUMS").read_text().splitlines())
    present = {str(p.relative_to(REAL_IMAGES)) for p in REAL_IMAGES.rglob("*") if p.is_file()}
    present -= {"SHA256SUMS", "README.md"}
    assert present == set(listed) and len(listed) == 15
    readme = (REAL_IMAGES / "README.md").read_text()
    assert "Apache-2.0" in readme and "opencv/opencv" in readme and "samples/data" in readme
    for name, digest in listed.items():
        assert hashlib.sha256((REAL_IMAGES / name).read_bytes()).hexdigest() == digest, name
        assert f"| `{name}` | `{digest}` |" in readme
    assert not (REAL_IMAGES / "graf").exists(), "the graffiti set has no clear licence: it stays out of the repository"

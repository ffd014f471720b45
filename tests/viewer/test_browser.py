"""The default layout renders in a real browser: a mock-demo recording served with
``rerun --serve-web`` and screenshotted in headless Chromium is not blank (nor the viewer's
loading page, nor its empty layout). Skips without Chromium (CI has none)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.executive.helpers import chargehand
from tests.viewer.screenshot import chromium, screenshot

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(chromium() is None, reason="no chromium on PATH (apt-get install chromium); CI has none"),
]


def test_the_mock_demo_recording_renders_in_headless_chromium(tmp_path: Path):
    import cv2
    import numpy as np

    rrd = tmp_path / "demo.rrd"
    proc = chargehand("run", "missions/mock_demo.yaml", "--rrd", str(rrd), "--quiet")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    png = screenshot(rrd, tmp_path / "demo.png")
    image = cv2.imread(str(png))
    assert image is not None and image.shape[:2] == (1000, 1600)
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    colours = len(np.unique(image.reshape(-1, 3) // 8, axis=0))
    # the loading page: std ~5, ~100 colours; the empty layout before data: std ~12, ~180
    assert gray.std() > 20 and colours > 400, (float(gray.std()), colours)

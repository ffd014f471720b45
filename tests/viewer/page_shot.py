"""A static page (e.g. a campaign's report.html) opened in headless Chromium: its text, whether
its images decoded, and a full-page screenshot. Uses :class:`tests.viewer.screenshot.DevTools`.

    python -m tests.viewer.page_shot runs/c1/report.html /tmp/report.png
"""

from __future__ import annotations

import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tests.viewer.screenshot import DevTools, chromium

WIDTH = 1280
MAX_HEIGHT = 8000


@dataclass(frozen=True)
class PageShot:
    """What the browser saw: images on the page, those decoded (naturalWidth > 0), the page's
    visible text, and the screenshot's file."""

    png: Path
    images: int
    images_loaded: int
    text: str


def page_screenshot(browser: str, url: str, out: Path, timeout_s: float = 60.0, max_height: int = MAX_HEIGHT
                    ) -> PageShot:
    """Open ``url``, wait until it has loaded (``document.readyState`` complete and every
    image done), and write a screenshot of the page ``WIDTH`` pixels wide, from the top down
    to its end or ``max_height`` pixels (a smaller picture is quicker on a busy machine)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="chargehand-chromium-") as profile:
        tools = DevTools(browser, (WIDTH, 900), profile)
        try:
            tools.open(url, (WIDTH, 900))

            def js(expr: str) -> Any:
                reply = tools.call("Runtime.evaluate", expression=expr, returnByValue=True)
                return reply.get("result", {}).get("value")

            deadline = time.monotonic() + timeout_s
            while not js("document.readyState === 'complete' && Array.from(document.images).every(i => i.complete)"):
                if time.monotonic() > deadline:
                    raise RuntimeError(f"{url}: not loaded after {timeout_s:.0f} s")
                time.sleep(0.2)
            images = int(js("document.images.length") or 0)
            loaded = int(js("Array.from(document.images).filter(i => i.naturalWidth > 0).length") or 0)
            text = str(js("document.body.innerText") or "")
            height = int(js("Math.ceil(document.documentElement.scrollHeight)") or 900)
            size = (WIDTH, min(max_height, height))
            tools.call("Emulation.setDeviceMetricsOverride", width=size[0], height=size[1], deviceScaleFactor=1,
                       mobile=False)
            time.sleep(0.3)
            out.write_bytes(tools.capture(size=size))
        finally:
            tools.close()
    return PageShot(out, images, loaded, text)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -m tests.viewer.page_shot PAGE.html OUT.png", file=sys.stderr)
        return 2
    browser = chromium()
    if browser is None:
        print("no chromium on PATH (Debian: apt-get install chromium)", file=sys.stderr)
        return 2
    shot = page_screenshot(browser, Path(args[0]).resolve().as_uri(), Path(args[1]))
    print(f"{shot.png}: {shot.images_loaded} of {shot.images} images loaded")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

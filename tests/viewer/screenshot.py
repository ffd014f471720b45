"""Screenshots of a recording in a real browser: the web viewer of ``rerun --serve-web`` in
headless Chromium, driven over the DevTools protocol (``--remote-debugging-pipe``: stdlib only).

    python -m tests.viewer.screenshot runs/x.rrd docs/images/x.png [--at-failure | --at SECONDS]

``rerun --serve-web FILE`` hosts the web viewer (``--web-viewer-port``) and a gRPC proxy that
serves the file (``--port``); the page opens ``?url=rerun+http://127.0.0.1:PORT/proxy``. The
time cursor is set with the viewer URL's ``#when=sim_time@<t>s`` fragment. The screenshot is
taken once consecutive captures over 15 s are equal (the viewer has finished loading and drawing).
Needs ``chromium`` (Debian's package; not in CI: :func:`chromium` returns None there).
"""

from __future__ import annotations

import argparse
import base64
import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

SIZE = (1600, 1000)
TOP_BAR_PX = 40
DRAWN_MIN_BYTES = 120_000
"""A capture smaller than this is the loading page (~11 kB) or the empty layout before any data
has arrived (~77 kB at 1600x1000, for tens of seconds on a busy machine), not a drawn recording
(mock demo ~210 kB, EV mission ~360 kB)."""
BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def chromium() -> str | None:
    """The headless-capable Chromium on PATH (or ``$CHROMIUM``), or None."""
    env = os.environ.get("CHROMIUM")
    if env:
        return env if shutil.which(env) else None
    return next((p for p in map(shutil.which, BROWSERS) if p), None)


def rerun_cli() -> str:
    """The ``rerun`` CLI of this interpreter's environment (the wheel bundles it)."""
    here = Path(sys.executable).parent / "rerun"
    return str(here) if here.exists() else (shutil.which("rerun") or "rerun")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def failure_time(rrd: str | Path) -> float | None:
    """When the run failed (``sim_time`` of ``executive/failure``, s), or None for a run that did not."""
    from executive.observers.rerun_recorder import FAILURE_ENTITY, read_rows

    rows = read_rows(rrd, FAILURE_ENTITY)
    return float(rows[0]["sim_time"]) if rows and rows[0].get("sim_time") is not None else None


@contextlib.contextmanager
def serve_web(rrd: str | Path, timeout_s: float = 30.0) -> Iterator[str]:
    """Serve ``rrd`` with ``rerun --serve-web`` on free ports; yields the viewer page URL."""
    web, grpc = free_port(), free_port()
    proc = subprocess.Popen([rerun_cli(), "--serve-web", str(rrd), "--bind", "127.0.0.1",
                             "--web-viewer-port", str(web), "--port", str(grpc)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    try:
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=1).read(1)
                break
            except OSError:
                if proc.poll() is not None or time.monotonic() > deadline:
                    err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
                    raise RuntimeError(f"rerun --serve-web did not come up: {err[-2000:]}") from None
                time.sleep(0.2)
        yield f"http://127.0.0.1:{web}/?url=" + urllib.parse.quote(f"rerun+http://127.0.0.1:{grpc}/proxy", safe="")
    finally:
        _end_group(proc)


def _end_group(proc: subprocess.Popen[bytes]) -> None:
    """End ``proc`` and its children: it leads its own session (the ``rerun`` of a venv is a
    Python wrapper that runs the real binary as a child, which a plain terminate leaves behind)."""
    for sig, wait_s in ((signal.SIGTERM, 10), (signal.SIGKILL, 5)):
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, sig)
        try:
            proc.wait(timeout=wait_s)
            return
        except subprocess.TimeoutExpired:
            continue


class DevTools:
    """A headless Chromium spoken to over ``--remote-debugging-pipe`` (JSON messages ending in NUL
    on fds 3 (to the browser) and 4 (from it))."""

    def __init__(self, browser: str, size: tuple[int, int], profile: str) -> None:
        to_r, self._to_w = os.pipe()
        self._from_r, from_w = os.pipe()

        def fds() -> None:
            # the child's fds 3 and 4 become the pipes' browser ends; via fresh copies, since a
            # pipe may already sit on 3 or 4 and dup2 onto itself would keep close-on-exec
            a, b = os.dup(to_r), os.dup(from_w)
            os.dup2(a, 3)
            os.dup2(b, 4)

        self.proc = subprocess.Popen(
            [browser, "--headless=new", "--no-sandbox", "--remote-debugging-pipe", f"--user-data-dir={profile}",
             f"--window-size={size[0]},{size[1]}", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
             "--no-first-run", "--disable-dev-shm-usage", "--hide-scrollbars", "about:blank"],
            preexec_fn=fds, close_fds=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True)
        os.close(to_r)
        os.close(from_w)
        self._buf = b""
        self._id = 0
        self.session: str | None = None
        self.console: list[str] = []
        """The page's console messages and uncaught errors so far (read while waiting for replies)."""

    def call(self, method: str, timeout_s: float = 60.0, **params: Any) -> dict[str, Any]:
        self._id += 1
        msg: dict[str, Any] = {"id": self._id, "method": method, "params": params}
        if self.session and not method.startswith("Target."):
            msg["sessionId"] = self.session
        os.write(self._to_w, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout_s
        while True:
            while b"\0" not in self._buf:
                if time.monotonic() > deadline or self.proc.poll() is not None:
                    raise RuntimeError(f"chromium: no answer to {method}")
                chunk = os.read(self._from_r, 1 << 20)
                if not chunk:
                    raise RuntimeError("chromium closed the pipe")
                self._buf += chunk
            raw, self._buf = self._buf.split(b"\0", 1)
            reply = json.loads(raw)
            method, params = reply.get("method"), reply.get("params", {})
            if method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "warning"):
                args = reply["params"].get("args", [])
                self.console.append(" ".join(str(a.get("value", a.get("description", ""))) for a in args))
            elif reply.get("method") == "Runtime.exceptionThrown":
                self.console.append(str(reply["params"].get("exceptionDetails", {}).get("text")))
            if reply.get("id") == self._id:
                if "error" in reply:
                    raise RuntimeError(f"chromium: {method}: {reply['error']}")
                return dict(reply.get("result", {}))

    def open(self, url: str, size: tuple[int, int]) -> None:
        target = self.call("Target.createTarget", url="about:blank")["targetId"]
        self.session = self.call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        self.call("Emulation.setDeviceMetricsOverride", width=size[0], height=size[1], deviceScaleFactor=1,
                  mobile=False)
        self.call("Page.enable")
        self.call("Runtime.enable")
        self.call("Page.navigate", url=url)

    def capture(self, below_px: int = 0, size: tuple[int, int] = SIZE) -> bytes:
        """A PNG of the page; ``below_px``: only what lies below that many pixels (the viewer's
        top bar shows a latency figure that changes on every frame)."""
        params: dict[str, Any] = {"format": "png"}
        if below_px:
            params["clip"] = {"x": 0, "y": below_px, "width": size[0], "height": size[1] - below_px, "scale": 1}
        return base64.b64decode(self.call("Page.captureScreenshot", timeout_s=180, **params)["data"])

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.call("Browser.close", timeout_s=5)
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.proc.wait(timeout=10)
        _end_group(self.proc)
        os.close(self._to_w)
        os.close(self._from_r)


def screenshot(rrd: str | Path, out: str | Path, at_s: float | None = None, size: tuple[int, int] = SIZE,
               min_wait_s: float = 20.0, max_wait_s: float = 300.0, settle_s: float = 5.0,
               settled: int = 3) -> Path:
    """Write a PNG of the default layout of ``rrd`` in the web viewer, with the time cursor at
    ``at_s`` (s of ``sim_time``) if given, once ``settled`` captures ``settle_s`` apart have
    shown the same (the file has streamed in and been drawn; a starved CPU needs the margin).
    Raises RuntimeError without Chromium."""
    browser = chromium()
    if browser is None:
        raise RuntimeError("no chromium on PATH (Debian: apt-get install chromium)")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with serve_web(rrd) as url, tempfile.TemporaryDirectory(prefix="chargehand-chromium-") as profile:
        if at_s is not None:
            url += urllib.parse.quote(f"#when=sim_time@{at_s:.3f}s", safe="")
        tools = DevTools(browser, size, profile)
        try:
            tools.open(url, size)
            start = time.monotonic()
            time.sleep(min_wait_s)
            last, same = tools.capture(TOP_BAR_PX, size), 0
            while time.monotonic() - start < max_wait_s and same < settled:
                time.sleep(settle_s)
                shot = tools.capture(TOP_BAR_PX, size)
                same = same + 1 if shot == last and len(shot) > DRAWN_MIN_BYTES else 0
                last = shot
            out.write_bytes(tools.capture())
        finally:
            tools.close()
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] if __doc__ else None)
    ap.add_argument("rrd")
    ap.add_argument("png")
    when = ap.add_mutually_exclusive_group()
    when.add_argument("--at", type=float, help="time cursor at this sim_time (s)")
    when.add_argument("--at-failure", action="store_true", help="time cursor where the run failed")
    ap.add_argument("--size", default=f"{SIZE[0]}x{SIZE[1]}")
    args = ap.parse_args(argv)
    at = failure_time(args.rrd) if args.at_failure else args.at
    w, h = (int(v) for v in args.size.split("x"))
    png = screenshot(args.rrd, args.png, at_s=at, size=(w, h))
    print(png, f"(time cursor asked: {'none' if at is None else f'{at:.3f} s'})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

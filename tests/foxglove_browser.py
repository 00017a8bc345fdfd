"""Drive the real Lichtblick web build (../shared/viewer) in headless Chromium, for the viewer tests.

Why a real browser: the viewer's own readers (its JSON-Schema subset, its transform tree, its layout
format) decide what a Foxglove user sees; only opening the files in it shows that. Everything runs on
127.0.0.1: two copies of the viewer's range-capable `serve.py`, one for the app, one for the files.
"""

from __future__ import annotations

import re
import socket
import subprocess
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from urllib.parse import quote
from urllib.request import urlopen

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
                 "--no-first-run"]
VIEWPORT = {"width": 1600, "height": 1000}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def serve(serve_py: Path, folder: Path):
    """`python3 serve.py FOLDER PORT` on 127.0.0.1; yields its base URL, stops it afterwards."""
    port = free_port()
    proc = subprocess.Popen([sys.executable, str(serve_py), str(folder), str(port)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 20
        while True:
            try:
                urlopen(base + "/", timeout=2).close()
                break
            except OSError:
                if time.monotonic() > deadline or proc.poll() is not None:
                    raise RuntimeError(f"{serve_py} did not start serving {folder}") from None
                time.sleep(0.2)
        yield base
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def rfc3339(t_ns: int) -> str:
    """RFC 3339 with milliseconds, rounded up: a seek to a message's time must not land just before it."""
    t_ms = -(-t_ns // 1_000_000)
    whole = datetime.fromtimestamp(t_ms // 1000, tz=timezone.utc)
    return whole.strftime("%Y-%m-%dT%H:%M:%S") + f".{t_ms % 1000:03d}Z"


def viewer_url(app: str, files: list[str], layout: str, time_ns: int) -> str:
    parts = ["ds=remote-file"] + [f"ds.url={quote(f, safe='')}" for f in files]
    parts += [f"layoutUrl={quote(layout, safe='')}", f"time={rfc3339(time_ns)}"]
    return f"{app}/?" + "&".join(parts)


@dataclass
class ViewerRun:
    """What one browser session saw: problems as they happened, and the artefacts it left."""

    page_errors: list[str] = field(default_factory=list)
    failed_requests: list[str] = field(default_factory=list)
    console_errors: list[str] = field(default_factory=list)
    screenshots: list[Path] = field(default_factory=list)

    def watch(self, page) -> None:
        page.on("pageerror", lambda e: self.page_errors.append(str(e)))
        # the remote-file reader cancels its own first full GET once it has the header (net::ERR_ABORTED):
        # that is the app's choice, not a failed request
        page.on("requestfailed", lambda r: None if "ERR_ABORTED" in str(r.failure)
                else self.failed_requests.append(f"{r.url} ({r.failure})"))
        page.on("response", lambda r: r.status >= 400 and self.failed_requests.append(f"{r.url} (HTTP {r.status})"))
        page.on("console", lambda m: m.type == "error" and self.console_errors.append(m.text))


def open_url(page, url: str, settle_s: float) -> None:
    page.goto(url, wait_until="domcontentloaded", timeout=120_000)
    page.wait_for_selector(".mosaic-window", timeout=120_000)
    page.wait_for_timeout(settle_s * 1000)


def colourful_fraction(png: Path) -> float:
    """Share of clearly coloured pixels: drawn data (points, lines, images, JSON values) vs an empty panel."""
    import cv2

    hsv = cv2.cvtColor(cv2.imread(str(png)), cv2.COLOR_BGR2HSV)
    return float(((hsv[..., 1] > 80) & (hsv[..., 2] > 60)).mean())


def midtone_fraction(png: Path) -> float:
    """Share of mid-tone pixels below the panel's toolbar: the map's points (floor, walls, furniture) on the
    3D panel's light background. Measured on the demo: boxes, labels and grid alone 5 %, with the map 12-20 %."""
    import cv2

    value = cv2.cvtColor(cv2.imread(str(png))[40:], cv2.COLOR_BGR2HSV)[..., 2]
    return float(((value > 40) & (value < 200)).mean())


EMPTY_STATES = ("Waiting for", "do not exist", "No messages", "not found", "Select a topic", "Unsupported")
FILLED_FRACTION = 0.004  # measured: empty plots / images 0.05-0.2 %, drawn ones 0.75 % and more (the pose-error
# plot of a well-tracked demo: two thin lines, one flat on the axis)


def panel_looks_filled(text: str, shot: Path) -> bool:
    return not any(s in text for s in EMPTY_STATES) and colourful_fraction(shot) > FILLED_FRACTION


def capture_panels(page, run: ViewerRun, prefix: Path, wait_filled_s: float = 0.0) -> dict[str, tuple[str, Path]]:
    """Screenshot every panel, again each second until all look filled or `wait_filled_s` passed (rendering
    under SwiftShader lags the data), then the whole window; {panel title: (its text, its screenshot)}."""
    deadline = time.monotonic() + wait_filled_s
    while True:
        panels = {}
        for k, tile in enumerate(page.query_selector_all(".mosaic-window")):
            text = tile.inner_text()
            path = prefix.with_name(f"{prefix.name}_panel{k}.png")
            tile.screenshot(path=str(path), timeout=120_000)
            panels[text.split("\n", 1)[0].strip() or f"panel {k}"] = (text, path)
        if time.monotonic() > deadline or all(panel_looks_filled(t, p) for t, p in panels.values()):
            break
        page.wait_for_timeout(1000)
    run.screenshots.extend(p for _, p in panels.values())
    shot = prefix.with_name(prefix.name + "_layout.png")
    page.screenshot(path=str(shot), timeout=120_000)
    run.screenshots.append(shot)
    return panels


def read_alerts(page, run: ViewerRun, prefix: Path) -> str:
    """The Alerts tab's text, every entry expanded ("No alerts found" when there are none)."""
    tab = page.get_by_role("tab", name=re.compile(r"^Alerts"))
    if not tab.count():
        return ""
    tab.first.click()
    page.wait_for_timeout(800)
    for summary in page.query_selector_all('[role="tabpanel"]:not([hidden]) [aria-expanded="false"]'):
        summary.click()
    page.wait_for_timeout(300)
    shot = prefix.with_name(prefix.name + "_alerts.png")
    page.screenshot(path=str(shot), timeout=120_000)
    run.screenshots.append(shot)
    if page.get_by_text("No alerts found").count():
        return "No alerts found"
    return "\n".join(p.inner_text() for p in page.query_selector_all('[role="tabpanel"]'))


def seek_to_fraction(page, fraction: float, settle_s: float) -> None:
    """Click the playback bar's time slider at `fraction` of its length (a seek, as a user does it)."""
    box = page.locator('[data-testid="playback-slider"]').bounding_box()
    page.mouse.click(box["x"] + fraction * box["width"], box["y"] + box["height"] / 2)
    page.wait_for_timeout(settle_s * 1000)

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
                    raise RuntimeError(f"{serve_py} did not start serving {folder}")
                time.sleep(0.2)
        yield base
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def rfc3339(t_ns: int) -> str:
    whole = datetime.fromtimestamp(t_ns // 1_000_000_000, tz=timezone.utc)
    return whole.strftime("%Y-%m-%dT%H:%M:%S") + f".{(t_ns % 1_000_000_000) // 1_000_000:03d}Z"


def viewer_url(app: str, files: list[str], layout: str, time_ns: int) -> str:
    parts = ["ds=remote-file"] + [f"ds.url={quote(f, safe='')}" for f in files]
    parts += [f"layoutUrl={quote(layout, safe='')}", f"time={rfc3339(time_ns)}"]
    return f"{app}/?" + "&".join(parts)


@dataclass
class ViewerRun:
    page_errors: list[str] = field(default_factory=list)
    failed_requests: list[str] = field(default_factory=list)
    console_errors: list[str] = field(default_factory=list)
    alerts_text: str = ""
    panels: dict[str, str] = field(default_factory=dict)  # panel title -> its text
    screenshots: list[Path] = field(default_factory=list)
    panel_shots: dict[str, Path] = field(default_factory=dict)


def open_in_viewer(page, url: str, out_prefix: Path, settle_s: float) -> ViewerRun:
    """Load `url`, wait `settle_s`, screenshot the window and every panel, read the Alerts tab."""
    run = ViewerRun()
    page.on("pageerror", lambda e: run.page_errors.append(str(e)))
    page.on("requestfailed", lambda r: run.failed_requests.append(f"{r.url} ({r.failure})"))
    page.on("response", lambda r: r.status >= 400 and run.failed_requests.append(f"{r.url} (HTTP {r.status})"))
    page.on("console", lambda m: m.type == "error" and run.console_errors.append(m.text))
    page.goto(url, wait_until="domcontentloaded", timeout=120_000)
    page.wait_for_selector(".mosaic-tile", timeout=120_000)
    page.wait_for_timeout(settle_s * 1000)
    shot = out_prefix.with_name(out_prefix.name + "_layout.png")
    page.screenshot(path=str(shot))
    run.screenshots.append(shot)
    for k, tile in enumerate(page.query_selector_all(".mosaic-tile:has(.mosaic-window)")):
        text = tile.inner_text()
        name = text.split("\n", 1)[0].strip() or f"panel{k}"
        path = out_prefix.with_name(f"{out_prefix.name}_panel{k}.png")
        tile.screenshot(path=str(path))
        run.panels[name] = text
        run.panel_shots[name] = path
    alerts = page.get_by_role("tab", name=re.compile(r"^Alerts"))
    if alerts.count():
        alerts.first.click()
        page.wait_for_timeout(1000)
        for summary in page.query_selector_all('[role="tabpanel"]:not([hidden]) [aria-expanded="false"]'):
            summary.click()
        page.wait_for_timeout(500)
        panel = page.query_selector('[role="tabpanel"]:not([hidden])')
        run.alerts_text = panel.inner_text() if panel else ""
        shot = out_prefix.with_name(out_prefix.name + "_alerts.png")
        page.screenshot(path=str(shot))
        run.screenshots.append(shot)
    return run

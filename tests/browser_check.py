"""Open an HTML page from disk in a real headless Chromium (Debian's `chromium`, driven over CDP by
Playwright) and record what a user's browser would do: console errors, network requests, what Plotly drew,
and a screenshot."""

from __future__ import annotations

import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]


def chromium_path() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


@dataclass
class PageVisit:
    console_errors: list[str] = field(default_factory=list)
    requests: list[str] = field(default_factory=list)  # every URL but the page's own
    rendered: str | None = None  # body[data-rendered]: "ok" once every figure is drawn
    plot_titles: list[str] = field(default_factory=list)  # titles Plotly drew (SVG text)
    section_ids: list[str] = field(default_factory=list)
    screenshot: Path | None = None
    pixel_std: float = 0.0  # over the screenshot: ~0 for a blank page
    distinct_colours: int = 0
    seconds: float = 0.0  # from navigation to "rendered"


def visit(page_path: Path, work_dir: Path, timeout_s: float = 60.0, width: int = 1280,
          height: int = 2400) -> PageVisit:
    from PIL import Image
    from playwright.sync_api import sync_playwright

    out = PageVisit()
    url = page_path.resolve().as_uri()
    profile = work_dir / "chromium-profile"  # fresh for each visit
    shutil.rmtree(profile, ignore_errors=True)
    with sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(profile), executable_path=chromium_path(), headless=True, args=CHROMIUM_ARGS,
            viewport={"width": width, "height": height})
        try:
            page = context.new_page()
            page.on("console", lambda m: out.console_errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: out.console_errors.append(f"uncaught: {e}"))
            context.on("request", lambda r: out.requests.append(r.url) if r.url != url else None)
            t0 = time.perf_counter()
            page.goto(url)
            page.wait_for_selector("body[data-rendered]", timeout=timeout_s * 1000)
            out.seconds = time.perf_counter() - t0
            out.rendered = page.evaluate("document.body.dataset.rendered")
            out.plot_titles = page.evaluate("[...document.querySelectorAll('.gtitle')].map(e => e.textContent)")
            out.section_ids = page.evaluate("[...document.querySelectorAll('section')].map(e => e.id)")
            out.screenshot = work_dir / f"{page_path.stem}.png"
            page.screenshot(path=str(out.screenshot), full_page=False)
        finally:
            context.close()
    pixels = np.asarray(Image.open(out.screenshot).convert("RGB"), dtype=np.float64)
    out.pixel_std = float(pixels.std())
    out.distinct_colours = len(np.unique(pixels[::4, ::4].reshape(-1, 3), axis=0))
    return out

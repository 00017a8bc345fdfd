"""Open an HTML page from disk in a real headless Chromium (Debian's `chromium`, driven over CDP by
Playwright) and record what a user's browser would do: console errors, network requests, what Plotly drew,
and a screenshot."""

from __future__ import annotations

import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run"]


def chromium_path() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def browser_cpu_s(profile: Path) -> float:
    """CPU seconds used so far by the running Chromium processes of this profile (Linux /proc; 0 elsewhere): on
    a shared machine, a measure of the work a page costs that the other jobs do not change much."""
    total, tick, key = 0.0, os.sysconf("SC_CLK_TCK"), str(profile).encode()
    for pid in (p for p in os.listdir("/proc") if p.isdigit()) if os.path.isdir("/proc") else ():
        try:
            if key not in Path(f"/proc/{pid}/cmdline").read_bytes():
                continue
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        total += (int(fields[11]) + int(fields[12])) / tick  # utime, stime
    return total


@dataclass
class PageVisit:
    console_errors: list[str] = field(default_factory=list)
    requests: list[str] = field(default_factory=list)  # every URL but the page's own
    rendered: str | None = None  # body[data-rendered]: "ok" once the figures in the first view (and, after
    # scrolling, all the others) are drawn; "error" when one failed
    drawn_at_first: list[str] = field(default_factory=list)  # ids of the plot boxes drawn before any scrolling
    plots: list[str] = field(default_factory=list)  # ids of every plot box on the page
    plot_titles: list[str] = field(default_factory=list)  # titles Plotly drew (SVG text), after scrolling to each
    section_ids: list[str] = field(default_factory=list)
    screenshot: Path | None = None
    pixel_std: float = 0.0  # over the screenshot: ~0 for a blank page
    distinct_colours: int = 0
    seconds: float = 0.0  # from navigation to "rendered" (the first view drawn)
    drawn_after_print: list[str] = field(default_factory=list)  # with print_media
    all_seconds: float = 0.0  # from navigation to every figure drawn, scrolling to each in turn (0: not asked)
    cpu_seconds: float = 0.0  # CPU of the browser's processes over `seconds`
    all_cpu_seconds: float = 0.0  # ... over `all_seconds`


def visit(page_path: Path, work_dir: Path, timeout_s: float = 60.0, width: int = 1280,
          height: int = 2400, scroll: bool = True, print_media: bool = False) -> PageVisit:
    """With `scroll`, each plot box is scrolled into view in turn and waited for (figures are drawn when they come
    near the window), then the window goes back to the top for the screenshot. With `print_media` (instead of
    scrolling), the page is switched to print media after the first view, as printing it would."""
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
            cpu0, t0 = browser_cpu_s(profile), time.perf_counter()
            page.goto(url)
            page.wait_for_selector("body[data-rendered]", timeout=timeout_s * 1000)
            out.seconds, out.cpu_seconds = time.perf_counter() - t0, browser_cpu_s(profile) - cpu0
            out.rendered = page.evaluate("document.body.dataset.rendered")
            out.drawn_at_first = page.evaluate("[...document.querySelectorAll('.plot[data-drawn]')].map(e => e.id)")
            out.plots = page.evaluate("[...document.querySelectorAll('.plot')].map(e => e.id)")
            if print_media and out.rendered == "ok":
                page.emulate_media(media="print")
                page.wait_for_selector("body[data-all-drawn], body[data-rendered=error]", state="attached",
                                       timeout=timeout_s * 1000)
                out.drawn_after_print = page.evaluate("[...document.querySelectorAll('.plot[data-drawn]')].map(e => e.id)")
                page.emulate_media(media="screen")
            elif scroll and out.rendered == "ok":
                for div in out.plots:
                    page.evaluate(f"document.getElementById('{div}').scrollIntoView()")
                    page.wait_for_selector(f"#{div}[data-drawn], body[data-rendered=error]", state="attached",
                                           timeout=timeout_s * 1000)
                out.all_seconds, out.all_cpu_seconds = time.perf_counter() - t0, browser_cpu_s(profile) - cpu0
                out.rendered = page.evaluate("document.body.dataset.rendered")  # "error": a figure failed on the way
                page.evaluate("window.scrollTo(0, 0)")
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

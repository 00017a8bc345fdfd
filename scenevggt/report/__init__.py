"""`scenevggt report`: one self-contained HTML page per run (or per diff of two runs), for people who want
to look: trajectory and map, errors over time, objects, seats, diagnostics and provenance."""

from __future__ import annotations

import os
from pathlib import Path

from .data import ReportData, load_report_data
from .figures import run_panels
from .page import build_page
from .summary import summary_html

__all__ = ["ReportData", "load_report_data", "run_report_html", "write_html", "write_page", "write_run_report"]


def run_report_html(data: ReportData) -> str:
    panels = run_panels(data)
    subsampled = [s for p in panels for s in p.subsampled]
    return build_page(f"scenevggt report: {data.path.name}", summary_html(data, subsampled), panels)


def write_page(path: str | os.PathLike, text: str) -> None:
    """Write the page, readable by others as any file the user makes (a page is for sharing)."""
    Path(path).write_text(text, encoding="utf-8")
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


def write_html(path: str | os.PathLike, text: str, force: bool = False) -> Path:
    """Atomic: the target is only ever a complete page."""
    from data_schemas.atomic import AtomicOutput

    out = AtomicOutput(path, force=force)
    try:
        write_page(out.tmp_path, text)
        out.commit()
    finally:
        out.discard()
    return Path(path)


def write_run_report(output: str | os.PathLike, html: str | os.PathLike, gt: str | os.PathLike | None = None,
                     force: bool = False) -> Path:
    return write_html(html, run_report_html(load_report_data(output, gt)), force)

"""The layout against a fresh demo output: every topic, schema, field and frame it names exists; and the
files open in a real viewer (Lichtblick, ../shared/viewer) with no error, every panel showing data."""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

import pytest

from data_schemas import topics as T
from data_schemas.messages import decode_frame_transforms
from data_schemas.reader import McapFile

from conftest import REPO_ROOT, SHARED, skip_or_fail

LAYOUT = REPO_ROOT / "foxglove_layout.json"
VIEWER = SHARED / "viewer"
DEMO_FRAMES = 45


@pytest.fixture(scope="module")
def demo(tmp_path_factory) -> Path:
    """A fresh small `scenevggt demo` output and its input, with the layout beside them.

    The ideal sensor and exact masks: this file tests what the viewer shows of our channels, and its
    pixel thresholds were measured on that scene; tracking quality on the realistic one is measured elsewhere.
    """
    from scenevggt.cli import main

    folder = tmp_path_factory.mktemp("foxglove_demo")
    assert main(["demo", "-o", str(folder / "demo.mcap"), "--frames", str(DEMO_FRAMES), "--width", "320",
                 "--height", "240", "--threads", "1", "--no-progress", "--sensor", "ideal", "--masks", "exact"]) == 0
    shutil.copy(LAYOUT, folder / "foxglove_layout.json")
    return folder


def _layout_references(layout: dict) -> tuple[set[str], set[str], set[str]]:
    """(topics, message paths 'topic.field.field', frame ids) that the layout names."""
    topics, paths, frames = set(), set(), set()
    for panel_id, config in layout["configById"].items():
        kind = panel_id.split("!", 1)[0]
        if kind == "3D":
            topics |= set(config["topics"])
            frames |= {key.split(":", 1)[1] for key in config["transforms"]}
            frames.add(config["followTf"])
            frames |= {layer["frameId"] for layer in config["layers"].values() if "frameId" in layer}
        elif kind == "Image":
            topics |= {config["imageMode"][k] for k in ("imageTopic", "calibrationTopic") if k in config["imageMode"]}
        elif kind == "Plot":
            paths |= {p["value"] for p in config["paths"]}
        elif kind == "RawMessages":
            paths.add(config["topicPath"])
        else:
            raise AssertionError(f"{panel_id}: a panel kind this test does not know")
    return topics, paths, frames


def _split_path(path: str, known: set[str]) -> tuple[str, list[str]]:
    topic = max((t for t in known if path == t or path.startswith(t + ".")), key=len, default=None)
    assert topic is not None, f"layout path {path!r} names no topic of the files"
    return topic, [f for f in path[len(topic):].split(".") if f]


def _has_field(message, fields: list[str]) -> bool:
    value = message
    for name in fields:
        if isinstance(value, dict):
            if name not in value:
                return False
            value = value[name]
        elif hasattr(value, "DESCRIPTOR"):
            if name not in value.DESCRIPTOR.fields_by_name:
                return False
            value = getattr(value, name)
        else:
            return False
    return True


def test_layout_is_foxglove_layout_format_with_titles_for_both_viewers():
    layout = json.loads(LAYOUT.read_text())
    assert set(layout) >= {"configById", "layout", "globalVariables", "userNodes", "playbackConfig"}

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(layout["configById"])  # every panel placed once
    titles = []
    for panel_id, config in layout["configById"].items():
        assert config["foxglovePanelTitle"] == config["lichtblickPanelTitle"], panel_id
        titles.append(config["foxglovePanelTitle"])
    assert len(set(titles)) == len(titles)
    three_d = layout["configById"]["3D!scenevggt"]
    assert three_d["topics"][T.MAP_POINTS]["colorMode"] == "rgba-fields"
    assert three_d["layers"]["grid"]["frameId"] == T.MAP_FRAME


def test_every_topic_schema_field_and_frame_the_layout_names_is_in_a_demo_output(demo):
    files = [McapFile(demo / "demo.mcap"), McapFile(demo / "demo.input.mcap")]
    schema_of = {c.topic: c.schema_name for f in files for c in f.channels()}
    topics, paths, frames = _layout_references(json.loads(LAYOUT.read_text()))
    assert len(topics) >= 10 and len(paths) >= 8 and len(frames) >= 5
    for topic in topics | {_split_path(p, set(schema_of))[0] for p in paths}:
        assert topic in schema_of, f"layout names {topic}, which the demo output and input lack"
        assert schema_of[topic] == T.spec_for(topic).schema, topic
    for path in paths:
        topic, fields = _split_path(path, set(schema_of))
        file = next(f for f in files if topic in f.topics())
        message = next(iter(file.messages([topic]))).message
        if fields and isinstance(message, dict) and isinstance(message.get(fields[0]), list):
            message = {fields[0]: message[fields[0]][0]} if message[fields[0]] else message
        assert _has_field(message, fields), f"{path}: the message has no field {'.'.join(fields)}"
    tree = {T.MAP_FRAME}
    for f in files:
        for m in f.messages([t for t, s in schema_of.items() if s == "foxglove.FrameTransforms" and t in f.topics()]):
            tree |= {frame for parent, child, _ in decode_frame_transforms(m.message) for frame in (parent, child)}
    assert frames <= tree, f"layout frames missing from the transform tree: {frames - tree}"
    assert {T.GT_WORLD_FRAME, T.CAMERA_BODY_FRAME, T.WORLD_FRAME} <= tree


def test_demo_opens_in_a_real_viewer(demo):
    if not (VIEWER / "lichtblick-web" / "index.html").is_file():
        skip_or_fail(f"no viewer build at {VIEWER}/lichtblick-web (the shared test tools; see its README)")
    if not Path("/usr/bin/chromium").exists() and not shutil.which("chromium"):
        skip_or_fail("no chromium (Debian package `chromium`; .ci/run installs it)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        skip_or_fail("playwright is not installed (pip install -e '.[dev]')")
    from foxglove_browser import (CHROMIUM, CHROMIUM_ARGS, VIEWPORT, ViewerRun, capture_panels, midtone_fraction,
                                   open_url, panel_looks_filled, read_alerts, seek_to_fraction, serve, viewer_url)

    started = time.monotonic()
    stats = McapFile(demo / "demo.mcap").summary.statistics
    # kept out of pytest's temporary folders, which later runs rotate away
    artifacts = Path(os.environ.get("SCENEVGGT_ARTIFACTS", REPO_ROOT / ".artifacts")) / "foxglove_screenshots"
    artifacts.mkdir(parents=True, exist_ok=True)
    run = ViewerRun()
    with serve(VIEWER / "serve.py", VIEWER / "lichtblick-web") as app, serve(VIEWER / "serve.py", demo) as data:
        url = viewer_url(app, [f"{data}/demo.mcap", f"{data}/demo.input.mcap"], f"{data}/foxglove_layout.json",
                         stats.message_end_time)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            try:
                page = browser.new_page(viewport=VIEWPORT)
                run.watch(page)
                open_url(page, url, settle_s=3)
                at_end = capture_panels(page, run, artifacts / "end", wait_filled_s=40)
                alerts = read_alerts(page, run, artifacts / "end")
                seek_to_fraction(page, 0.5, settle_s=3)
                after_seek = capture_panels(page, run, artifacts / "seek")
            finally:
                browser.close()
    print("\nviewer screenshots:\n" + "\n".join(str(s) for s in run.screenshots))
    print(f"browser part took {time.monotonic() - started:.1f} s")
    assert run.page_errors == [] and run.failed_requests == []
    assert "No alerts found" in alerts, f"viewer alerts:\n{alerts}"
    layout = json.loads(LAYOUT.read_text())
    titles = {c["foxglovePanelTitle"] for c in layout["configById"].values()}
    shown = 0
    for name, (text, shot) in at_end.items():
        assert panel_looks_filled(text, shot), f"panel {name!r} looks empty at the end: {shot}\n{text[:200]}"
        shown += name in titles
    assert len(at_end) == len(layout["configById"]) and shown >= len(titles) - 3  # RawMessages show the path
    [(_, map_shot)] = [v for k, v in after_seek.items() if k.startswith("3D")]
    assert midtone_fraction(map_shot) > 0.09, f"little map after a seek: {map_shot}"

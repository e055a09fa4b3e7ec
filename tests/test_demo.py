"""The main job on the demo house (``make demo``) end to end: inputs, build from video, evaluation, answers.

The demo is built ONCE per test session (about a minute): every test here
reads the same build through the session-scoped :func:`demo_build` fixture.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import pytest

from tsm_kg.cli import main
from tsm_kg.evaluate import evaluate_dir
from tsm_kg.io import tsmjson


@pytest.fixture(scope="session")
def demo_build(tmp_path_factory) -> tuple[Path, Path, str]:
    """``tsm-kg demo`` (exploration mode, ``scannet-labels``) run once: (out folder, cache folder, printed text)."""
    root = tmp_path_factory.mktemp("demo")
    out, cache = root / "out", root / "cache"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["demo", "-o", str(out), "--cache", str(cache), "--quiet"])
    assert rc == 0, buf.getvalue()
    return out, cache, buf.getvalue()


def test_demo_builds_checks_and_answers(demo_build):
    out, _cache, text = demo_build
    assert "door-to-room links inferred: 7/7 match" in text
    routes_line = next(line for line in text.splitlines() if line.strip().startswith("routes:"))
    done, total = routes_line.split(":")[1].split()[0].split("/")
    assert done == total and int(total) > 0
    assert '"leave living_room_1, cross corridor_1, cross living_room_2, enter bedroom_2"' in text
    assert "Rooms with a bed: bedroom_1 (room_6) and bedroom_2 (room_8)." in text
    tsm = tsmjson.read(out / "tsm.json")
    assert [r.label for r in tsm.rooms.values()] == [
        "kitchen_1", "dining_room_1", "living_room_1", "corridor_1",
        "outdoor_1", "bedroom_1", "living_room_2", "bedroom_2",
    ]
    from tsm_kg.sim.explore import read_explore_truth

    n = read_explore_truth(_cache / "demo_house_explore").n_frames
    assert n > 500 and f"split: {n}/{n} frames right" in text
    assert "doors: 7/7 matched, rooms right 7/7" in text
    report = json.loads((out / "report.json").read_text())
    assert sorted(report["rooms"]) == sorted(tsm.rooms) and all(r["frame_ranges"] for r in report["rooms"].values())
    assert sum(len(r.scene_graph.objects) for r in tsm.rooms.values()) > 40
    assert sorted(p.stem for p in (out / "scene_graphs").glob("*.png")) == sorted(tsm.rooms)
    assert (out / "index.html").stat().st_size > 10000
    assert (out / "map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "tsm.ttl").stat().st_size > 1000
    assert not list(out.glob(".*tmp"))


def test_demo_figures_hold_issue_7_aims(demo_build):
    """Issue 7's held figures: objects P and R >= 0.9, ``on`` recall >= 0.7, split >= 0.9, every route exact.

    Measured (exploration mode, 160x120 rooms / 128x96 video at 3 frames a
    second): objects P 1.000 R 0.935, ``on`` P 1.000 R 0.789, split 637/637,
    routes 56/56.
    """
    out, cache, _text = demo_build
    s = evaluate_dir(out, cache / "demo_house" / "truth.json",
                     frames=cache / "demo_house_explore" / "exploration_truth.json")  # fmt: skip
    objects = s["objects"]
    assert objects["precision"] >= 0.9, objects
    assert objects["recall"] >= 0.9, objects
    on = s["relations"]["per_predicate"]["on"]
    assert on["recall"] >= 0.7, on
    assert s["split"] is not None and s["split"]["accuracy"] >= 0.9, s["split"]
    routes = s["routes"]
    assert routes["true"] > 0 and routes["exact"] == routes["true"], routes["wrong"]

"""index.html: embedded data and routes, escaping, the served page, and what headless Chromium shows."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import threading
import urllib.request
from pathlib import Path

import pytest

from tsm_kg.io import tsmjson
from tsm_kg.model import TSM, Behavior, Door, Edge, Relation, Room, SceneGraph, SceneObject, TopoMap
from tsm_kg.viz.html import all_routes, page_data, render_html, write_html

CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None)


def house() -> TSM:
    """kitchen_1 - door_1 - corridor_1 - door_2 - bedroom_1, and an unreachable room_4."""
    objs = (SceneObject("table_1", "table", (1.0, 1.0, 0.4), labels=(("table", 0.9), ("desk", 0.1))),
            SceneObject("cup_1", "cup", (1.0, 1.0, 0.8)))
    kitchen = Room("room_1", "kitchen_1", (1.0, 1.0), SceneGraph(objs, (Relation("cup_1", "on", "table_1", 0.75),)))
    corridor = Room("room_2", "corridor_1", (3.0, 1.0), label_confidence=0.7)
    bedroom = Room("room_3", "bedroom_1", (5.0, 1.0), SceneGraph((SceneObject("bed_1", "bed", (5.0, 1.0, 0.3)),)),
                   label_confidence=0.9)
    lonely = Room("room_4", "room_4", (9.0, 9.0))
    doors = {"door_1": Door("door_1", (2.0, 1.0), (2.0, 0.5), (2.0, 1.5), ("room_1", "room_2")),
             "door_2": Door("door_2", (4.0, 1.0), (4.0, 0.5), (4.0, 1.5), ("room_2", "room_3"))}
    edges = []
    for room, door, d in (("room_1", "door_1", 1.0), ("room_2", "door_1", 1.0), ("room_2", "door_2", 1.0), ("room_3", "door_2", 1.0)):
        edges += [Edge(room, door, Behavior.LR, d, room), Edge(door, room, Behavior.ER, d, room)]
    edges += [Edge("door_1", "door_2", Behavior.CR, 2.0, "room_2"), Edge("door_2", "door_1", Behavior.CR, 2.0, "room_2")]
    return TSM(TopoMap({r.id: r for r in (kitchen, corridor, bedroom, lonely)}, doors, tuple(edges)), "little_house")


def test_all_routes() -> None:
    routes = all_routes(house())
    assert routes["room_1"]["room_3"] == {"nodes": ["room_1", "door_1", "door_2", "room_3"], "distance": 4.0,
                                          "text": "leave kitchen_1, cross corridor_1, enter bedroom_1"}
    assert "no route" in routes["room_1"]["room_4"]["error"]
    assert sorted(routes["room_2"]) == ["room_1", "room_3", "room_4"]


def test_page_data_and_pictures(tmp_path: Path) -> None:
    (tmp_path / "scene_graphs").mkdir()
    (tmp_path / "scene_graphs" / "room_1.png").write_bytes(b"\x89PNG fake")
    (tmp_path / "thumbnails").mkdir()
    (tmp_path / "thumbnails" / "cup_1.jpg").write_bytes(b"\xff\xd8 fake")
    data = page_data(house(), tmp_path)
    k = data["rooms"][0]
    assert k["picture"].startswith("data:image/png;base64,")
    assert [o["thumbnail"] is not None for o in k["objects"]] == [False, True]
    assert k["objects"][1]["thumbnail"].startswith("data:image/jpeg;base64,")
    assert data["map"] is None and data["rooms"][1]["picture"] is None
    assert k["objects"][0]["labels"] == [["table", 0.9], ["desk", 0.1]]
    assert [r["confidence"] for r in data["rooms"]] == [None, 0.7, 0.9, None]


def test_embedded_json_cannot_end_the_script() -> None:
    t = house()
    rooms = dict(t.rooms)
    rooms["room_4"] = Room("room_4", "</script><b>x", (9.0, 9.0))
    page = render_html(page_data(TSM(TopoMap(rooms, dict(t.doors), t.edges), "a<b")))
    assert "</script><b>" not in page
    blob = re.search(r'<script id="tsm-data" type="application/json">(.*?)</script>', page, re.S).group(1)
    assert json.loads(blob)["rooms"][3]["label"] == "</script><b>x"
    assert "<title>a&lt;b: TSM</title>" in page
    assert "http://" not in page.replace("http://127.0.0.1:7878/", "") and "https://" not in page  # nothing remote


def chromium(args: list[str], tmp: Path) -> subprocess.CompletedProcess:
    if CHROMIUM is None:
        if os.environ.get("CI") == "true":
            pytest.fail("chromium is required under CI (Debian packages chromium, chromium-driver)")
        pytest.skip("chromium is not installed (apt install chromium)")
    profile = tmp / f"profile_{len(list(tmp.glob('profile_*')))}"
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--no-first-run",
           f"--user-data-dir={profile}", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=True)


def text_of(dom: str, element_id: str) -> str:
    m = re.search(rf'id="{element_id}"[^>]*>(.*?)</', dom, re.S)
    assert m, f"no element {element_id} in the page"
    return m.group(1)


def test_chromium_shows_rooms_objects_and_a_route(tmp_path: Path) -> None:
    from tsm_kg.viz.scenegraph import plot_scene_graph

    out = tmp_path / "out"
    out.mkdir()
    plot_scene_graph(house().rooms["room_1"], out / "scene_graphs" / "room_1.png")
    page = write_html(house(), out)
    url = page.as_uri() + "#room=room_1&from=room_3&to=room_1&q=where+is+the+bed"
    shot = tmp_path / "page.png"
    dom = chromium(["--virtual-time-budget=3000", "--window-size=1100,900", f"--screenshot={shot}", "--dump-dom", url],
                   tmp_path).stdout
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for name in ("kitchen_1 (room_1)", "corridor_1 (room_2)", "bedroom_1 (room_3)", "room_4 (room_4)"):
        assert f">{name}<" in dom
    assert text_of(dom, "room-title") == "kitchen_1 (room_1)"
    assert "<td>cup_1</td>" in dom and "<td>table 0.90, desk 0.10</td>" in dom
    assert "cup_1 on table_1 (0.75)" in dom
    assert text_of(dom, "route-text") == "leave bedroom_1, cross corridor_1, enter kitchen_1"
    assert text_of(dom, "route-nodes") == "room_3 → door_2 → door_1 → room_1 (4.00 m)"
    assert 'alt="scene graph of kitchen_1"' in dom
    assert text_of(dom, "summary") == "4 rooms, 2 doors, 10 edges, 3 objects"
    # Opened as a file, the question box explains that it needs the server.
    assert "Questions need the page served by tsm-kg serve" in text_of(dom, "answer")
    if os.environ.get("TSM_KG_KEEP_SCREENSHOT"):
        shutil.copy(shot, os.environ["TSM_KG_KEEP_SCREENSHOT"])


def test_served_page_answers_questions(tmp_path: Path) -> None:
    from tsm_kg.api import load
    from tsm_kg.server import make_server

    out = tmp_path / "out"
    out.mkdir()
    tsmjson.write(house(), out / "tsm.json")
    write_html(house(), out)
    server = make_server(load(out), port=0, workers=1, page=out / "index.html")
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        req = urllib.request.Request(server.url + "/", headers={"Accept": "text/html"})
        assert b'id="tsm-data"' in urllib.request.urlopen(req).read()
        assert b'id="tsm-data"' in urllib.request.urlopen(server.url + "/index.html").read()
        assert json.loads(urllib.request.urlopen(server.url + "/").read())["questions"] is True  # JSON clients as before
        url = server.url + "/#from=room_3&q=how+do+I+get+to+the+kitchen"
        dom = chromium(["--virtual-time-budget=8000", "--dump-dom", url], tmp_path).stdout
        answer = text_of(dom, "answer")
        assert "leave bedroom_1, cross corridor_1, enter kitchen_1" in answer and "(intent: route)" in answer
    finally:
        server.shutdown()
        server.server_close()


def test_no_page_is_404(tmp_path: Path) -> None:
    import urllib.error

    from tsm_kg.api import load
    from tsm_kg.server import make_server

    tsmjson.write(house(), tmp_path / "tsm.json")
    server = make_server(load(tmp_path), port=0, workers=1)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        with pytest.raises(urllib.error.HTTPError, match="404"):
            urllib.request.urlopen(server.url + "/index.html")
        req = urllib.request.Request(server.url + "/", headers={"Accept": "text/html"})
        assert b"tsm-kg SPARQL endpoint" in urllib.request.urlopen(req).read()  # the service description
    finally:
        server.shutdown()
        server.server_close()


def _living_page(tmp_path: Path) -> tuple[dict, Path]:
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from conftest import make_living_flat

    out = tmp_path / "living"
    out.mkdir()
    tsm = make_living_flat()
    return page_data(tsm), write_html(tsm, out)


def test_page_data_of_a_map_that_lives(tmp_path: Path) -> None:
    data, _ = _living_page(tmp_path)
    from conftest import T1, T2
    objects = {o["id"]: o for r in data["rooms"] for o in r["objects"]}
    cup = objects["obj_2"]
    assert (cup["status"], cup["first_seen"], cup["last_seen"]) == ("moved", T1, T2)
    assert cup["history"] == [{"time": T1, "room": "room_3", "position": [5.2, 6.1, 0.62]},
                              {"time": T2, "room": "room_1", "position": [1.1, 2.0, 0.8]}]
    assert objects["obj_10"]["status"] == "absent" and objects["obj_1"]["status"] is None  # never dated
    assert data["latest"] == T2
    assert {k: [c["object"] for c in v] for k, v in data["changes"].items()} == {
        "moved": ["obj_2"], "added": ["obj_8"], "removed": ["obj_10"]}
    plain = page_data(house())
    assert plain["latest"] is None and plain["changes"] == {"moved": [], "added": [], "removed": []}


def test_chromium_shows_status_history_and_changes(tmp_path: Path) -> None:
    _, page = _living_page(tmp_path)
    dom = chromium(["--virtual-time-budget=3000", "--dump-dom", page.as_uri() + "#room=room_1"], tmp_path).stdout
    assert '<li class="moved">moved: cup (obj_2) from bedroom_1 to kitchen_1, 5.80 m</li>' in dom
    assert '<li class="new">new: lamp (obj_8) in corridor_1</li>' in dom
    assert '<li class="absent">gone: lamp (obj_10) from bedroom_1</li>' in dom
    assert '<td class="moved">moved</td>' in dom
    assert "<td>2024-12-15 22:00 UTC bedroom_1 (5.20, 6.10); 2024-12-16 22:00 UTC kitchen_1 (1.10, 2.00)</td>" in dom
    assert '<td class="muted">no history</td>' in dom and "<th>status</th><th>history</th>" in dom
    plain = write_html(house(), tmp_path)
    dom = chromium(["--virtual-time-budget=3000", "--dump-dom", plain.as_uri()], tmp_path).stdout
    assert 'id="changes-section" style="display: none;"' in dom and "<th>status</th>" not in dom

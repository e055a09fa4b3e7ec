"""Scene-graph layout and pictures, map.png with objects, write_pictures and ``tsm-kg plot --objects``."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tsm_kg.io import tsmjson
from tsm_kg.io.rosmap import write_map
from tsm_kg.model import TSM, Behavior, Door, Edge, Relation, Room, SceneGraph, SceneObject, TopoMap
from tsm_kg.model.grid import FREE, OCCUPIED, OccupancyGrid
from tsm_kg.viz.scenegraph import draw_objects, layout
from tsm_kg.viz.pictures import write_pictures

PNG = b"\x89PNG\r\n\x1a\n"


def pixels_near(path: Path, colour: str, tolerance: int = 8) -> int:
    """How many pixels of a PNG are within ``tolerance`` (per channel) of a matplotlib colour."""
    from matplotlib.colors import to_rgb
    from PIL import Image

    rgb = np.asarray(Image.open(path).convert("RGB"), dtype=int)
    target = np.array([round(255 * c) for c in to_rgb(colour)])
    return int((np.abs(rgb - target).max(axis=2) <= tolerance).sum())


def kitchen() -> Room:
    objs = (SceneObject("table_1", "table", (1.0, 1.0, 0.4)), SceneObject("cup_1", "cup", (1.0, 1.0, 0.8)),
            SceneObject("chair_1", "chair", (1.6, 1.0, 0.45)), SceneObject("plate_1", "plate", (1.0, 1.0, 0.8)))
    rels = (Relation("cup_1", "on", "table_1"), Relation("plate_1", "on", "table_1"),
            Relation("chair_1", "next_to", "table_1"), Relation("table_1", "next_to", "chair_1"))
    return Room("room_1", "kitchen_1", (1.5, 1.5), SceneGraph(objs, rels))


def small_tsm() -> tuple[TSM, OccupancyGrid]:
    state = np.full((30, 50), OCCUPIED, dtype=np.int8)
    state[1:29, 1:24] = FREE
    state[1:29, 26:49] = FREE
    state[12:18, 24:26] = FREE
    grid = OccupancyGrid(state, 0.1)
    other = Room("room_2", "room_2", (3.5, 1.5), SceneGraph((SceneObject("bed_1", "bed", (3.8, 2.0, 0.3)),)),
                 frame="sequence")
    door = Door("door_1", (2.5, 1.5), (2.5, 1.2), (2.5, 1.8), ("room_1", "room_2"))
    edges = (Edge("room_1", "door_1", Behavior.LR, 1.0, "room_1"), Edge("door_1", "room_1", Behavior.ER, 1.0, "room_1"),
             Edge("room_2", "door_1", Behavior.LR, 1.0, "room_2"), Edge("door_1", "room_2", Behavior.ER, 1.0, "room_2"))
    return TSM(TopoMap({"room_1": kitchen(), "room_2": other}, {"door_1": door}, edges), "small"), grid


def test_layout_keeps_geometry_and_separates_stacked_objects() -> None:
    pos = layout(kitchen().scene_graph)
    assert pos == layout(kitchen().scene_graph)  # deterministic
    assert all(max(abs(x), abs(y)) <= 1.15 for x, y in pos.values())
    pts = list(pos.values())
    assert min(math.dist(a, b) for i, a in enumerate(pts) for b in pts[i + 1:]) >= 0.34 - 1e-6
    assert pos["cup_1"][1] > pos["table_1"][1]  # lifted by its height
    assert pos["chair_1"][0] > pos["table_1"][0]  # east of the table stays east
    assert layout(SceneGraph()) == {}
    assert layout(SceneGraph((SceneObject("a_1", "a", (5.0, 5.0, 0.0)),))) == {"a_1": (0.0, 0.0)}


def test_draw_objects_skips_sequence_frame_rooms() -> None:
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    tsm, _ = small_tsm()
    ax = Figure().add_subplot(1, 1, 1)
    assert draw_objects(ax, tsm) == 4  # room_2 is in its sequence frame
    assert sorted(t.get_text() for t in ax.texts) == ["chair", "cup", "plate", "table"]


def test_write_pictures(tmp_path: Path) -> None:
    from PIL import Image

    tsm, grid = small_tsm()
    written = write_pictures(tsm, grid, tmp_path)
    assert [p.relative_to(tmp_path).as_posix() for p in written] == [
        "map.png", "scene_graphs/room_1.png", "scene_graphs/room_2.png"]
    for p in written:
        assert p.read_bytes()[:8] == PNG
    w, h = Image.open(tmp_path / "scene_graphs" / "room_1.png").size
    assert w > h > 400
    # The pictures hold what they draw: the map its LR, ER arrows (no CR edge in this map) and door
    # nodes; the kitchen's scene graph its "on" and "next_to" arrows; the bedroom no arrow at all.
    from tsm_kg.viz.mapplot import COLORS
    from tsm_kg.viz.scenegraph import PREDICATE_COLORS

    map_png = tmp_path / "map.png"
    assert pixels_near(map_png, COLORS[Behavior.LR]) > 20 and pixels_near(map_png, COLORS[Behavior.ER]) > 20
    assert pixels_near(map_png, "tab:orange") > 20
    kitchen_png, bedroom_png = tmp_path / "scene_graphs" / "room_1.png", tmp_path / "scene_graphs" / "room_2.png"
    assert pixels_near(kitchen_png, PREDICATE_COLORS["on"]) > 20
    assert pixels_near(kitchen_png, PREDICATE_COLORS["next_to"]) > 20
    assert pixels_near(bedroom_png, PREDICATE_COLORS["on"]) == 0
    # Without a grid only the scene graphs are drawn.
    again = write_pictures(tsm, None, tmp_path / "nogrid")
    assert [p.name for p in again] == ["room_1.png", "room_2.png"]


def test_plot_cli_objects(tmp_path: Path) -> None:
    from tsm_kg.cli import main

    tsm, grid = small_tsm()
    write_map(grid, tmp_path / "map.yaml")
    tsmjson.write(TSM(tsm.topo, tsm.name, "map.yaml"), tmp_path / "tsm.json")
    assert main(["plot", str(tmp_path), "-o", str(tmp_path / "a.png"), "--objects"]) == 0
    assert main(["plot", str(tmp_path), "-o", str(tmp_path / "b.png")]) == 0
    a, b = (tmp_path / "a.png").read_bytes(), (tmp_path / "b.png").read_bytes()
    assert a[:8] == PNG and b[:8] == PNG and a != b
    # --objects draws room_1's four objects as diamonds in its room colour (room_2 is in its own frame)
    from tsm_kg.viz.scenegraph import ROOM_COLORS

    assert pixels_near(tmp_path / "a.png", ROOM_COLORS[0]) > pixels_near(tmp_path / "b.png", ROOM_COLORS[0]) + 10


def test_write_thumbnails(tmp_path: Path) -> None:
    from PIL import Image

    from tsm_kg.errors import FormatError
    from tsm_kg.viz.html import page_data
    from tsm_kg.viz.pictures import write_thumbnails

    crop = np.zeros((6, 8, 3), dtype=np.uint8)
    crop[:, :, 0] = 200
    paths = write_thumbnails({"cup_1": crop, "table_1": crop[:3]}, tmp_path)
    assert [p.name for p in paths] == ["cup_1.png", "table_1.png"]
    img = Image.open(paths[0])
    assert img.size == (8, 6) and img.getpixel((0, 0)) == (200, 0, 0)
    tsm, _ = small_tsm()
    objs = {o["id"]: o for r in page_data(tsm, tmp_path)["rooms"] for o in r["objects"]}
    assert objs["cup_1"]["thumbnail"].startswith("data:image/png;base64,") and objs["chair_1"]["thumbnail"] is None
    with pytest.raises(FormatError, match=r"thumbnail of cup_2 has shape \(6, 8\)"):
        write_thumbnails({"cup_2": crop[:, :, 0]}, tmp_path)
    with pytest.raises(FormatError, match="not a valid id"):
        write_thumbnails({"2cup": crop}, tmp_path)

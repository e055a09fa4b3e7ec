"""viz/mapplot: what the topology picture draws, what it leaves out, how it reduces a large grid."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from tsm_kg.errors import MapError
from tsm_kg.io import tsmjson
from tsm_kg.io.rosmap import write_map
from tsm_kg.model import TSM, Behavior, Door, Edge, Room, SceneGraph, SceneObject, TopoMap
from tsm_kg.model.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from tsm_kg.viz.mapplot import grid_image, plot_topology, plot_tsm_file, topology_figure


def _two_rooms(far: float | None = None) -> TSM:
    """Two rooms and a door on a 4 m x 2 m map; with ``far``, a third room at (far, far) and its door edges."""
    rooms = {"room_1": Room("room_1", "kitchen_1", (1.0, 1.0), SceneGraph((SceneObject("obj_1", "table", (1.2, 1.1, 0.4)),))),
             "room_2": Room("room_2", "hall_1", (3.0, 1.0))}
    doors = {"door_1": Door("door_1", (2.0, 1.0), (2.0, 0.6), (2.0, 1.4), ("room_1", "room_2"), {"door_1A_1": (2.0, 0.6)})}
    edges = [Edge("room_1", "door_1", Behavior.LR, 1.0, "room_1"), Edge("door_1", "room_1", Behavior.ER, 1.0, "room_1"),
             Edge("room_2", "door_1", Behavior.LR, 1.0, "room_2"), Edge("door_1", "room_2", Behavior.ER, 1.0, "room_2")]
    if far is not None:
        rooms["room_3"] = Room("room_3", "garage_1", (far, far), SceneGraph((SceneObject("obj_2", "car", (far, far, 0.5)),)))
        doors["door_2"] = Door("door_2", (far, 1.0), (far, 0.6), (far, 1.4), ("room_2", "room_3"), {})
        edges += [Edge("room_2", "door_2", Behavior.LR, abs(far), "room_2"), Edge("door_2", "room_3", Behavior.ER, 1.0, "room_3")]
    return TSM(TopoMap(rooms, doors, tuple(edges)), name="two", map="map.yaml")


def _grid() -> OccupancyGrid:
    state = np.full((20, 40), FREE, dtype=np.int8)
    state[:, 20] = OCCUPIED
    state[6:14, 20] = FREE
    state[0, :5] = UNKNOWN
    return OccupancyGrid(state, 0.1)


def _arrows(fig) -> int:
    from matplotlib.patches import FancyArrowPatch

    return sum(isinstance(p, FancyArrowPatch) for p in fig.axes[0].patches)


def _legend(fig) -> list[str]:
    return [t.get_text() for t in fig.axes[0].get_legend().get_texts()]


def test_every_edge_is_an_arrow_and_each_pair_one_distance_label() -> None:
    fig = topology_figure(_two_rooms(), _grid(), title="two", objects=True)
    assert _arrows(fig) == 4
    texts = [t.get_text() for t in fig.axes[0].texts]
    assert texts.count("1.00") == 2  # one label per node pair and room, not per direction
    assert "kitchen_1\n(room_1)" in texts and "door_1" in texts and "table" in texts
    assert _legend(fig)[-1] == "object (1; colour per room)"
    assert fig.axes[0].get_title() == "two"


@pytest.mark.parametrize("far", [1e9, -1e9, 1e6])
def test_nodes_far_off_the_map_are_counted_not_drawn_and_nothing_warns(far: float, tmp_path: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = topology_figure(_two_rooms(far), _grid(), objects=True)
        plot_topology(_two_rooms(far), _grid(), tmp_path / "far.png", objects=True)
    assert _arrows(fig) == 4  # the two edges to the far room are left out
    assert "2 node(s) far off the map, not drawn" in _legend(fig)
    assert "object (1; colour per room)" in _legend(fig)  # the car is not drawn or counted
    texts = [t.get_text() for t in fig.axes[0].texts]
    assert "car" not in texts and "garage_1\n(room_3)" not in texts
    assert (tmp_path / "far.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_grid_image_levels_and_block_reduction() -> None:
    state = np.full((5, 7), FREE, dtype=np.int8)
    state[1, 3] = OCCUPIED
    state[4, 6] = UNKNOWN
    image, step = grid_image(state)
    assert step == 1 and image.shape == (5, 7)
    assert (image[1, 3], image[4, 6], image[0, 0]) == (0.0, 0.75, 1.0)
    image, step = grid_image(state, max_cells=3)
    # step 3: blocks of 3 x 3 cells, padded with free; a block shows its darkest cell
    assert step == 3
    assert image.tolist() == [[1.0, 0.0, 1.0], [1.0, 1.0, 0.75]]


def test_a_large_grid_is_drawn_reduced_with_its_walls(tmp_path: Path) -> None:
    state = np.full((3000, 2000), FREE, dtype=np.int8)
    state[:, 1000] = OCCUPIED  # a wall one cell thick
    fig = topology_figure(TSM(TopoMap({}, {}), name="big"), OccupancyGrid(state, 0.05))
    image = fig.axes[0].images[0].get_array()
    assert image.shape == (750, 500)  # step 4: 3000 / 4 rows, 2000 / 4 columns
    assert (np.asarray(image)[:, 250] == 0.0).all()


def test_plot_tsm_file_reads_the_map_beside_the_tsm(tmp_path: Path) -> None:
    write_map(_grid(), tmp_path / "map.yaml")
    tsmjson.write(_two_rooms(), tmp_path / "tsm.json")
    plot_tsm_file(tmp_path, tmp_path / "out" / "map.png", title="t")
    from PIL import Image

    with Image.open(tmp_path / "out" / "map.png") as img:
        assert img.format == "PNG" and img.size[0] == 1200
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["map.png"]


def test_plot_tsm_file_without_a_map_field(tmp_path: Path) -> None:
    tsm = _two_rooms()
    tsmjson.write(TSM(tsm.topo, name="two", map=None), tmp_path / "tsm.json")
    with pytest.raises(MapError, match=r"tsm.json: no 'map' field"):
        plot_tsm_file(tmp_path / "tsm.json", tmp_path / "map.png")
    assert not (tmp_path / "map.png").exists()


def test_changes_are_marked_on_the_map() -> None:
    """A moved object is an arrow from its old place to its new one, a new one a plus, an absent one a cross."""
    from tsm_kg.changes import Diff
    from tsm_kg.viz.mapplot import CHANGE_COLORS

    changes = Diff(moved=[{"object": "obj_1", "label": "table", "from_room": "room_2", "to_room": "room_1",
                           "from": [3.2, 1.5, 0.4], "to": [1.2, 1.1, 0.4]}],
                   added=[{"object": "obj_5", "label": "box", "room": "room_2", "position": [3.5, 0.5, 0.2]},
                          {"object": "obj_6", "label": "bag", "room": "room_2", "position": [1e9, 0.5, 0.2]}],
                   removed=[{"object": "obj_7", "label": "cup", "room": "room_1", "position": [0.5, 1.5, 0.8]}])
    plain = topology_figure(_two_rooms(), _grid(), objects=True)
    fig = topology_figure(_two_rooms(), _grid(), objects=True, changes=changes)
    from matplotlib.patches import FancyArrowPatch

    moved = [p for p in fig.axes[0].patches if isinstance(p, FancyArrowPatch) and p.get_linestyle() == "--"]
    assert _arrows(fig) == _arrows(plain) + 1 and len(moved) == 1
    (start, end) = moved[0]._posA_posB
    assert (tuple(start), tuple(end)) == ((3.2, 1.5), (1.2, 1.1))
    marks = {}
    for c in fig.axes[0].collections:
        for kind, colour in CHANGE_COLORS.items():
            import matplotlib.colors as mc

            face = c.get_facecolor()
            if len(c.get_offsets()) and len(face) and np.allclose(face[0][:3], mc.to_rgb(colour)):
                marks[kind] = c.get_offsets().tolist()
    assert marks == {"added": [[3.5, 0.5]], "removed": [[0.5, 1.5]]}  # the bag far off the map is not drawn
    legend = _legend(fig)
    assert "moved, old place to new (1)" in legend and "new (1)" in legend and "absent: its place seen empty (1)" in legend
    assert not any("moved" in t for t in _legend(plain))

"""Door point groups (paper III-A-1 steps 3-5) and door-to-rooms inference."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tsm_kg.errors import AnnotationError
from tsm_kg.io import annotation as annotation_io
from tsm_kg.io.rosmap import load_map
from tsm_kg.model.annotation import Annotation, DoorSpec, RoomSpec
from tsm_kg.topology.doors import close_doors, infer_rooms, make_door, point_group, segment_cells
from tsm_kg.model.grid import FREE, OCCUPIED, OccupancyGrid

DATA = Path(__file__).parents[1] / "data" / "topology"


def _approx(points: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
    return {k: (round(x, 12), round(y, 12)) for k, (x, y) in points.items()}


# --------------------------------------------------------------------------- point groups


def test_points_every_b_from_the_midpoint_towards_each_jamb() -> None:
    # |MA| = |MB| = 1.0, b = 0.3: k = 1, 2, 3 (0.9 <= 1.0), gap 0.1 < b.
    pts = point_group("door_2", (0.0, 0.0), (2.0, 0.0), 0.3)
    assert _approx(pts) == {
        "door_2A_1": (0.7, 0.0),
        "door_2A_2": (0.4, 0.0),
        "door_2A_3": (0.1, 0.0),
        "door_2B_1": (1.3, 0.0),
        "door_2B_2": (1.6, 0.0),
        "door_2B_3": (1.9, 0.0),
    }
    assert list(pts) == ["door_2A_1", "door_2A_2", "door_2A_3", "door_2B_1", "door_2B_2", "door_2B_3"]


def test_boundary_k_times_b_equal_to_half_width_gives_the_jamb_itself() -> None:
    # |MA| = 0.4 = 1 * b: the last point is A (gap 0 < b); stopping before it would leave a gap of b.
    pts = point_group("door_1", (3.0, 1.2), (3.0, 2.0), 0.4)
    assert pts == {"door_1A_1": (3.0, 1.2), "door_1B_1": (3.0, 2.0)}
    # |MA| = 0.6 = 3 * 0.2 in floating point (0.6 / 0.2 = 2.9999999999999996).
    pts = point_group("d", (0.0, 0.0), (0.0, 1.2), 0.2)
    assert [k for k in pts] == ["dA_1", "dA_2", "dA_3", "dB_1", "dB_2", "dB_3"]
    assert pts["dA_3"] == (0.0, 0.0) and pts["dB_3"] == (0.0, 1.2)


def test_every_gap_to_the_jamb_is_below_b() -> None:
    rng = np.random.default_rng(7)
    for _ in range(200):
        a = tuple(rng.uniform(-5, 5, 2))
        b = tuple(rng.uniform(-5, 5, 2))
        spacing = float(rng.uniform(0.05, 1.5))
        pts = point_group("d", a, b, spacing)
        m = np.add(a, b) / 2
        for side, end in (("A", a), ("B", b)):
            mine = [np.array(p) for k, p in pts.items() if k.startswith(f"d{side}_")]
            half = np.linalg.norm(np.subtract(end, m))
            assert len(mine) == int(np.floor(half / spacing * (1 + 1e-9)))
            last = mine[-1] if mine else m
            assert np.linalg.norm(np.subtract(end, last)) < spacing
            for k, p in enumerate(mine, start=1):
                assert np.linalg.norm(p - m) == pytest.approx(k * spacing)


def test_narrow_door_has_no_points_and_midpoint_is_not_in_the_group() -> None:
    door = make_door(DoorSpec("door_9", (0.0, 0.0), (0.0, 0.3)), ("r1", "r2"), 0.4)
    assert door.position == (0.0, 0.15)
    assert door.points == {}


def test_point_group_rejects_bad_spacing() -> None:
    with pytest.raises(ValueError, match="must be > 0, got 0"):
        point_group("d", (0.0, 0.0), (1.0, 0.0), 0)


# --------------------------------------------------------------------------- rasterising


def test_segment_cells_form_a_4_connected_line() -> None:
    grid = OccupancyGrid(np.zeros((20, 20), dtype=np.int8), 0.1)
    rows, cols = segment_cells(grid, (0.23, 0.31), (1.71, 1.27))
    cells = set(zip(rows.tolist(), cols.tolist()))
    # Walking from one end, every cell has a 4-neighbour in the set (one component).
    start = next(iter(cells))
    seen, todo = {start}, [start]
    while todo:
        r, c = todo.pop()
        for n in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
            if n in cells and n not in seen:
                seen.add(n)
                todo.append(n)
    assert seen == cells
    # The door node's cell (the midpoint's) is on the line.
    r, c = grid.world2cell(0.97, 0.79)
    assert (int(r), int(c)) in cells
    # Half a cell beyond each end is included (the jambs meet the walls).
    r, c = grid.world2cell(0.23 - 0.04, 0.31 - 0.025)
    assert (int(r), int(c)) in cells


def test_closed_diagonal_door_separates_two_rooms() -> None:
    # A 2-cell thick wall along the world diagonal x = y - 0.5 (1 m cells), open in
    # rows 4-7: a diagonal opening, the hard case for an 8-connected flood.
    n = 12
    state = np.full((n, n), FREE, dtype=np.int8)
    for i in range(n):
        state[i, n - 1 - i] = OCCUPIED
        if i <= n - 2:
            state[i, n - 2 - i] = OCCUPIED
    for i in range(4, 8):
        state[i, n - 1 - i] = state[i, n - 2 - i] = FREE
    grid = OccupancyGrid(state, 1.0)
    rooms = (RoomSpec("r1", "a_1", (1.5, 10.5)), RoomSpec("r2", "b_1", (10.5, 1.5)))
    with pytest.raises(AnnotationError, match="rooms r1 and r2 lie in one free region"):
        close_doors(grid, Annotation("m.yaml", rooms, ()))
    ann = Annotation("m.yaml", rooms, (DoorSpec("d", (8.0, 8.5), (3.0, 3.5)),))
    regions = close_doors(grid, ann)
    assert regions.room_region["r1"] != regions.room_region["r2"]
    # a -> b runs south-west; its left is south-east, where r2 is.
    assert infer_rooms(grid, ann, regions) == {"d": ("r2", "r1")}


# --------------------------------------------------------------------------- inference on the test maps


def _load(name: str) -> tuple[OccupancyGrid, Annotation]:
    path = DATA / f"{name}_topology.yaml"
    ann = annotation_io.read(path)
    return load_map(annotation_io.map_path(path, ann)), ann


def test_inferred_rooms_of_three_rooms_in_a_row() -> None:
    grid, ann = _load("row")
    regions = close_doors(grid, ann)
    # room left of a -> b first: a -> b points north, so west (room_1) is left.
    assert infer_rooms(grid, ann, regions) == {"door_1": ("room_1", "room_2"), "door_2": ("room_2", "room_3")}
    assert len(set(regions.room_region.values())) == 3
    assert regions.room_cell == {"room_1": (5, 5), "room_2": (5, 15), "room_3": (2, 28)}


def test_inferred_and_written_rooms_of_the_hub() -> None:
    grid, ann = _load("hub")
    regions = close_doors(grid, ann)
    assert infer_rooms(grid, ann, regions) == {
        "door_1": ("room_a", "room_c"),
        "door_2": ("room_c", "room_b"),  # written order kept
        "door_3": ("room_b", "room_c"),  # a -> b points east: north (room_b) is left
        "door_4": ("room_b", "room_d"),
    }


def _with(ann: Annotation, rooms=None, doors=None) -> Annotation:
    return Annotation(ann.map, ann.rooms if rooms is None else rooms, ann.doors if doors is None else doors)


def test_side_without_an_annotated_room_is_an_error() -> None:
    grid, ann = _load("hub")
    no_d = _with(ann, rooms=tuple(r for r in ann.rooms if r.id != "room_d"))
    regions = close_doors(grid, no_d, "hub_topology.yaml")
    with pytest.raises(AnnotationError, match=r"hub_topology\.yaml: door door_4: its right side .* touches only free space that holds no annotated room"):
        infer_rooms(grid, no_d, regions, "hub_topology.yaml")


def test_side_against_a_wall_is_an_error() -> None:
    grid, ann = _load("row")
    # A "door" drawn along the inside of room_1's north wall: one side is all wall.
    bad = _with(ann, doors=ann.doors + (DoorSpec("door_9", (0.3, 0.95), (0.6, 0.95)),))
    regions = close_doors(grid, bad)
    with pytest.raises(AnnotationError, match=r"door door_9: its left side .* touches no free space \(only walls or unknown cells\)"):
        infer_rooms(grid, bad, regions)


def test_door_that_does_not_separate_is_an_error() -> None:
    grid, ann = _load("row")
    # A short segment in the middle of room_2: both sides are room_2.
    bad = _with(ann, doors=ann.doors + (DoorSpec("door_9", (1.5, 0.2), (1.5, 0.4)),))
    regions = close_doors(grid, bad)
    with pytest.raises(AnnotationError, match=r"door door_9: both sides lie in room room_2"):
        infer_rooms(grid, bad, regions)


def test_written_room_that_the_door_does_not_touch_is_an_error() -> None:
    grid, ann = _load("row")
    d1 = DoorSpec("door_1", (1.05, 0.4), (1.05, 0.7), ("room_1", "room_3"))
    bad = _with(ann, doors=(d1, ann.doors[1]))
    regions = close_doors(grid, bad)
    with pytest.raises(AnnotationError, match=r"door door_1 is written to join \['room_1', 'room_3'\], but its opening does not touch room room_3 \(it touches room_1, room_2\)"):
        infer_rooms(grid, bad, regions)


@pytest.mark.parametrize(
    ("position", "message"),
    [
        ((5.0, 0.5), r"room room_3 \(bedroom_1\) position \[5\.0, 0\.5\] is outside the map \(x in \[0, 3\.1\), y in \[0, 1\.1\)\)"),
        ((-0.01, 0.5), r"position \[-0\.01, 0\.5\] is outside the map"),
        ((2.05, 0.95), r"position \[2\.05, 0\.95\] is on an occupied cell \(row 1, col 20\)"),
        ((2.85, 0.25), r"position \[2\.85, 0\.25\] is on an unknown cell \(row 8, col 28\)"),
        ((2.05, 0.55), r"position \[2\.05, 0\.55\] lies on the segment of door door_2"),
    ],
)
def test_room_position_errors(position: tuple[float, float], message: str) -> None:
    grid, ann = _load("row")
    rooms = ann.rooms[:2] + (RoomSpec("room_3", "bedroom_1", position),)
    with pytest.raises(AnnotationError, match=r"row_topology\.yaml: .*" + message):
        close_doors(grid, _with(ann, rooms=rooms), "row_topology.yaml")


def test_two_rooms_in_one_region_is_an_error() -> None:
    grid, ann = _load("row")
    rooms = ann.rooms + (RoomSpec("room_4", "bathroom_1", (1.25, 0.25)),)
    with pytest.raises(AnnotationError, match=r"rooms room_2 and room_4 lie in one free region once the doors are closed"):
        close_doors(grid, _with(ann, rooms=rooms))
    # Without door_2, room_2 and room_3 flow into one another.
    with pytest.raises(AnnotationError, match=r"rooms room_2 and room_3 lie in one free region"):
        close_doors(grid, _with(ann, doors=ann.doors[:1]))

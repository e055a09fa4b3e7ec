"""Automatic rooms and doors from small hand-made occupancy grids."""

from __future__ import annotations

import numpy as np
import pytest

from tsm_kg.errors import MapError
from tsm_kg.io.truth import DoorRecord
from tsm_kg.topology.evaluate_segmentation import doors_of_annotation, evaluate_segmentation
from tsm_kg.model.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from tsm_kg.topology.segment import SegmentParams, auto_annotate, segment, segment_rooms

RES = 0.05


def _grid(state: np.ndarray) -> OccupancyGrid:
    return OccupancyGrid(state.astype(np.int8), RES, (0.0, 0.0), "test")


def two_rooms() -> np.ndarray:
    """Two 1.9 x 2.9 m rooms side by side, a two-cell wall at columns 40-41, a 0.8 m door in rows 20..35."""
    s = np.full((62, 84), UNKNOWN)
    s[1:61, 1:83] = OCCUPIED
    s[2:60, 2:40] = FREE
    s[2:60, 42:82] = FREE
    s[20:36, 40:42] = FREE
    return s


def test_two_rooms_one_door_exactly():
    grid = _grid(two_rooms())
    ann = auto_annotate(grid, "map.yaml")
    assert [r.id for r in ann.rooms] == ["room_1", "room_2"]
    assert [r.label for r in ann.rooms] == ["room_1", "room_2"]
    assert len(ann.doors) == 1
    door = ann.doors[0]
    assert door.id == "door_1" and door.rooms == ("room_1", "room_2")
    # Jambs on the wall faces at the opening's ends: rows 19 and 36 are wall,
    # so the faces are at y = (62 - 20) * 0.05 = 2.1 and (62 - 36) * 0.05 = 1.3.
    ys = sorted([door.a[1], door.b[1]])
    assert ys == pytest.approx([1.3, 2.1])
    assert door.a[0] == door.b[0] and 2.0 <= door.a[0] <= 2.1
    assert ann.map == "map.yaml" and ann.door_point_spacing == 0.4
    labels = segment_rooms(grid)
    assert set(np.unique(labels)) == {0, 1, 2}
    assert (labels[2:60, 2:40] == 1).all() and (labels[2:60, 42:82] == 2).all()
    for room in ann.rooms:
        r, c = grid.world2cell(*room.position)
        assert grid.state[r, c] == FREE
    # Room positions are the deepest cells: about the middle of each room.
    (x1, y1), (x2, y2) = ann.rooms[0].position, ann.rooms[1].position
    assert 0.9 <= x1 <= 1.1 and 3.0 <= x2 <= 3.2 and 1.4 <= y1 <= 1.8


def test_l_shaped_room_stays_one_room():
    s = np.full((80, 80), OCCUPIED)
    s[2:78, 2:30] = FREE  # the vertical arm, 1.4 m wide
    s[50:78, 2:78] = FREE  # the horizontal arm
    seg = segment(_grid(s))
    assert seg.n_rooms == 1 and seg.openings == ()
    assert (seg.labels[s == FREE] == 1).all()


def test_narrow_l_shaped_corridor_stays_one_room():
    # A 1.1 m wide corridor: its width is a door width, but it never widens.
    s = np.full((120, 120), OCCUPIED)
    s[2:118, 2:24] = FREE
    s[96:118, 2:118] = FREE
    assert segment(_grid(s)).n_rooms == 1


def corridor_three_rooms() -> np.ndarray:
    """A 1.5 m corridor along the bottom, three rooms above it, each with a 0.9 m door."""
    s = np.full((90, 200), OCCUPIED)
    s[60:88, 2:198] = FREE  # corridor, rows 60..87 (1.4 m)
    for c0, c1 in ((2, 60), (62, 140), (142, 198)):
        s[2:58, c0:c1] = FREE
    for c in (20, 90, 160):
        s[58:60, c : c + 18] = FREE
    return s


def test_corridor_with_three_rooms():
    grid = _grid(corridor_three_rooms())
    ann = auto_annotate(grid, "m.yaml")
    assert len(ann.rooms) == 4
    labels = segment_rooms(grid)
    # Rooms are numbered in scan order: the three rooms first, the corridor last.
    assert labels[30, 30] == 1 and labels[30, 100] == 2 and labels[30, 170] == 3 and labels[70, 100] == 4
    assert sorted(d.rooms for d in ann.doors) == [("room_1", "room_4"), ("room_2", "room_4"), ("room_3", "room_4")]
    for door in ann.doors:
        assert door.a[1] == door.b[1]
        assert abs(door.a[0] - door.b[0]) == pytest.approx(0.9)


def test_door_wider_than_max_is_no_door():
    s = corridor_three_rooms()
    assert len(segment(_grid(s), max_door_width=0.8).openings) == 0
    assert segment(_grid(s), max_door_width=0.8).n_rooms == 1


def test_noise_specks_and_wall_gaps_do_not_change_the_result():
    rng = np.random.default_rng(3)
    s = corridor_three_rooms()
    free = s == FREE
    s[free & (rng.random(s.shape) < 0.02)] = OCCUPIED  # specks
    s[58, 70] = FREE  # a one-cell gap through the wall of room 2
    s[59, 70] = FREE
    seg = segment(_grid(s))
    assert seg.n_rooms == 4 and len(seg.openings) == 3


def test_auto_annotate_merges_rooms_joined_through_a_gap():
    # The builder floods the raw map with the doors closed: room 2 and the
    # corridor, joined by a one-cell hole, would share a region there.
    s = corridor_three_rooms()
    s[58:60, 70] = FREE
    ann = auto_annotate(_grid(s), "m.yaml")
    assert len(ann.rooms) == 3
    # Scan order: room 1, then room 2 merged with the corridor, then room 3.
    assert sorted(d.rooms for d in ann.doors) == [("room_1", "room_2"), ("room_2", "room_3")]
    kept = auto_annotate(_grid(s), "m.yaml", merge_through_gaps=False)
    assert len(kept.rooms) == 4 and len(kept.doors) == 3


def test_small_region_merges_into_its_neighbour():
    # A 0.6 x 0.6 m alcove behind a 0.5 m opening is too small to be a room.
    s = two_rooms()
    s[2:60, 42:82] = OCCUPIED
    s[20:32, 42:54] = FREE
    s[20:36, 40:42] = OCCUPIED
    s[22:32, 40:42] = FREE
    seg = segment(_grid(s))
    assert seg.n_rooms == 1 and seg.openings == ()


def test_empty_and_bad_parameters():
    empty = _grid(np.full((20, 20), UNKNOWN))
    assert segment(empty).n_rooms == 0
    assert auto_annotate(empty, "m.yaml").rooms == ()
    with pytest.raises(MapError, match=r"unknown segmentation parameter\(s\) \['door_width'\]"):
        segment(empty, door_width=1.0)
    with pytest.raises(MapError, match="min_door_width=3.0 must be below max_door_width=2.5"):
        SegmentParams(min_door_width=3.0)
    with pytest.raises(MapError, match="segmentation method 'watershed' is not one of"):
        segment(empty, method="watershed")
    with pytest.raises(MapError, match="gap_width=-1"):
        SegmentParams(gap_width=-1)


# --------------------------------------------------------------------------- evaluation


def test_evaluation_counts_by_hand():
    truth = np.zeros((4, 10), dtype=int)
    truth[:, 0:4] = 1
    truth[:, 5:10] = 2
    pred = np.zeros_like(truth)
    pred[:, 0:3] = 1  # 12 of room 1's 16 cells
    pred[:, 3:10] = 2  # room 1's last column, the door column and room 2
    doors_true = [DoorRecord((4.5, 0.0), (4.5, 4.0), (1, 2))]
    doors_pred = [DoorRecord((3.5, 0.0), (3.5, 4.0), (1, 2)), DoorRecord((9.0, 0.0), (9.0, 1.0), (2, 1))]
    s = evaluate_segmentation(pred, doors_pred, truth, doors_true, resolution=1.0, door_tolerance=1.5)
    assert (s.rooms_true, s.rooms_found, s.rooms_matched) == (2, 2, 2)
    # IoU room 1: 12 / 16; room 2: 20 / (28 + 20 - 20) = 20 / 28.
    assert s.mean_iou == pytest.approx((12 / 16 + 20 / 28) / 2)
    # Area precision over cells in some true room: region 1 has 12 of 12, region 2 has
    # 20 of its 24 in-truth cells in room 2 -> 32 / 36; recall: 12 + 20 of 36.
    assert s.area_precision == pytest.approx(32 / 36)
    assert s.area_recall == pytest.approx(32 / 36)
    assert (s.doors_matched, s.door_precision, s.door_recall) == (1, 0.5, 1.0)
    assert s.door_rooms_correct == 1 and s.mean_door_error == pytest.approx(1.0)


def test_evaluation_iou_threshold_and_shape_error():
    truth = np.ones((2, 4), dtype=int)
    pred = np.zeros_like(truth)
    pred[:, :1] = 1  # IoU 0.25
    s = evaluate_segmentation(pred, [], truth, [], resolution=0.05)
    assert s.rooms_matched == 0 and s.room_recall == 0.0 and s.door_recall == 1.0
    with pytest.raises(MapError, match=r"predicted \(2, 3\), true \(2, 4\)"):
        evaluate_segmentation(pred[:, :3], [], truth, [], resolution=0.05)


def test_doors_of_annotation_map_rooms_to_label_ids():
    ann = auto_annotate(_grid(corridor_three_rooms()), "m.yaml")
    recs = doors_of_annotation(ann)
    assert sorted(r.rooms for r in recs) == [(1, 4), (2, 4), (3, 4)]


def test_auto_annotate_sealed_keeps_rooms_and_builds(tmp_path):
    from tsm_kg.io import annotation, rosmap
    from tsm_kg.topology.build import build_topomap
    from tsm_kg.topology.segment import auto_annotate_sealed

    s = corridor_three_rooms()
    s[58:60, 70] = FREE  # the hole of the test above
    s[30, 30] = OCCUPIED  # and a speck of clutter
    ann, sealed = auto_annotate_sealed(_grid(s), "map.yaml")
    assert len(ann.rooms) == 4 and len(ann.doors) == 3
    assert sealed.state[58, 70] == OCCUPIED or sealed.state[59, 70] == OCCUPIED
    assert sealed.state[30, 30] == FREE  # clutter the segmentation ignored is cleared
    assert ((s == OCCUPIED) & (sealed.state != OCCUPIED)).sum() == 1  # only the speck was opened
    rosmap.write_map(sealed, tmp_path / "map.yaml")
    annotation.write(ann, tmp_path / "topology.yaml")
    tsm = build_topomap(tmp_path / "topology.yaml")
    assert {d.id: frozenset(d.rooms) for d in tsm.doors.values()} == {d.id: frozenset(d.rooms) for d in ann.doors}

"""Objects filed under the room that holds them: regions from door-to-room inference, moves, merges, drops."""

from __future__ import annotations

import numpy as np

from tsm_kg.model import CoordinateFrame
from tsm_kg.model.annotation import Annotation, DoorSpec, RoomSpec
from tsm_kg.model.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from tsm_kg.perception.local_graph import LocalObject, voxel_cells
from tsm_kg.perception.pipeline import PerceptionParams, RoomGraphBuilder
from tsm_kg.perception.rooms import RoomRegions, assign_objects


def words(a, b):
    return 1.0 if a == b else 0.0


def _grid():
    """Two 3 m rooms side by side (0.1 m cells), a wall at x = 3 with a door in it, unknown all round."""
    state = np.full((40, 80), UNKNOWN, np.int8)
    state[4:36, 4:76] = OCCUPIED
    state[5:35, 5:29] = FREE   # room_1: x 0.5..2.9
    state[5:35, 31:75] = FREE  # room_2: x 3.1..7.5
    state[15:25, 29:31] = FREE  # the doorway through the wall
    return OccupancyGrid(state, 0.1, (0.0, 0.0))


def _regions():
    ann = Annotation("map.yaml", (RoomSpec("room_1", "kitchen_1", (1.5, 2.0)), RoomSpec("room_2", "bedroom_1", (5.0, 2.0))),
                     (DoorSpec("door_1", (3.0, 1.4), (3.0, 2.6), None),))  # fmt: skip
    return RoomRegions.from_annotation(_grid(), ann)


def test_regions_of_door_to_room_inference():
    r = _regions()
    assert [r.room_at(x, 2.0) for x in (1.0, 2.85, 3.0, 3.15, 6.0)] == ["room_1", "room_1", "room_1", "room_2", "room_2"]
    assert r.room_at(3.0, 0.8) in ("room_1", "room_2")  # in the wall: the nearer room within the margin
    assert r.room_at(0.2, 2.0) is None and r.room_at(-5.0, 2.0) is None  # unknown beyond the walls, off the map


def _obj(label, centre, temp=0):
    c = np.asarray(centre, float)
    pts = c + np.array([[dx, dy, dz] for dx in (-0.2, 0.2) for dy in (-0.2, 0.2) for dz in (-0.2, 0.2)])
    return LocalObject(temp, ((label, 1.0),), (0, 0, 10, 10), c, np.full(3, 0.01), 50, np.ones(8),
                       np.zeros((2, 2, 3), np.uint8), c - 0.2, c + 0.2, 0, None, voxel_cells(pts))  # fmt: skip


def test_an_object_seen_through_the_door_joins_the_node_of_its_own_room():
    frames = 3
    seen_from_1 = [[_obj("table", (1.5, 2.0, 0.4)), _obj("bed", (5.0, 2.0, 0.3), 1)] for _ in range(frames)]
    seen_from_2 = [[_obj("bed", (5.05, 2.0, 0.3))] for _ in range(frames)]
    r1 = _manual("room_1", seen_from_1)
    r2 = _manual("room_2", seen_from_2)
    out = assign_objects({"room_1": r1, "room_2": r2}, _regions())
    assert [o.label for o in out["room_1"].graph.objects] == ["table"]
    assert [o.label for o in out["room_2"].graph.objects] == ["bed"]  # one bed, not two
    bed = next(iter(out["room_2"].nodes.nodes.values()))
    assert bed.observations == 2 * frames
    assert out["room_1"].regions == {"regions_tested": True, "objects_moved_out": {"room_2": 1}, "objects_moved_in": 0,
                                     "objects_outside": 0}  # fmt: skip
    assert out["room_2"].regions["objects_moved_in"] == 1 and out["room_1"].report.objects == 1


def test_objects_outside_every_region_are_dropped_and_counted_and_sequence_frames_are_not_tested():
    r1 = _manual("room_1", [[_obj("plant", (0.2, 2.0, 0.5)), _obj("table", (1.5, 2.0, 0.4), 1)]] * 2)
    r2 = _manual("room_2", [[_obj("bed", (0.2, 2.0, 0.3))]] * 2, frame=CoordinateFrame.SEQUENCE)
    out = assign_objects({"room_1": r1, "room_2": r2}, _regions())
    assert [o.label for o in out["room_1"].graph.objects] == ["table"]
    assert out["room_1"].regions["objects_outside"] == 1
    assert [o.label for o in out["room_2"].graph.objects] == ["bed"]  # its own frame: nothing to test against
    assert out["room_2"].regions["regions_tested"] is False


def test_a_room_without_a_recording_receives_what_others_saw_of_it():
    r1 = _manual("room_1", [[_obj("table", (1.5, 2.0, 0.4)), _obj("bed", (5.0, 2.0, 0.3), 1)]] * 2)
    out = assign_objects({"room_1": r1}, _regions())
    assert sorted(out) == ["room_1", "room_2"] and [o.id for o in out["room_2"].graph.objects] == ["room_2_obj_1"]


def _manual(room, batches, frame=CoordinateFrame.MAP):
    """A RoomResult whose graph holds the merged batches (no frames, so no support test)."""
    from tsm_kg.perception.pipeline import RoomResult, RoomReport, compose

    builder = RoomGraphBuilder(PerceptionParams(), room_id=room, seq2out=np.eye(4), word_similarity=words)
    for k, batch in enumerate(batches):
        builder.graph.merge(batch, group=k)
    graph, ids = compose(builder.graph, [], builder.params, room)
    return RoomResult(room, graph, RoomReport(frame=frame, objects=len(graph.objects)), builder.graph, ids, [],
                      builder.params)  # fmt: skip


def test_a_rival_reading_brought_in_from_another_room_is_folded_into_the_better_seen_node():
    # room_2 saw its plant three times; room_1 read the same spot through the door as a vase, twice
    r1 = _manual("room_1", [[_obj("table", (1.5, 2.0, 0.4)), _obj("vase", (5.02, 2.0, 0.5), 1)]] * 2)
    r2 = _manual("room_2", [[_obj("plant", (5.0, 2.0, 0.5))]] * 3)
    out = assign_objects({"room_1": r1, "room_2": r2}, _regions())
    assert [o.label for o in out["room_2"].graph.objects] == ["plant"]
    plant = next(iter(out["room_2"].nodes.nodes.values()))
    assert plant.observations == 5 and set(plant.votes) == {"plant", "vase"}
    assert out["room_2"].report.rivals_folded == 1 and out["room_1"].report.rivals_folded == 0

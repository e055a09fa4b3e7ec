"""Change detection for a map that lives: association by hand, the visibility test, and three-frame recordings.

The three-frame recordings are rendered with the simulator's exact ray caster, in memory: a 4 x 3 m
kitchen with a table, a chair, a box and a plant, seen from its south wall. The second visit moves the
chair, takes the box away, brings a backpack and looks only at the east part of the room, so the plant
is not looked at.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from tsm_kg.errors import FormatError, UpdateError
from tsm_kg.model import TSM, ObjectStatus, Relation, Room, SceneGraph, SceneObject, Sighting, TopoMap
from tsm_kg.model.frame import Frame, intrinsics
from tsm_kg.perception.update import (Appearance, AssociationParams, Observation, PlaceEvidence, VisibilityCounter,
                                      appearances_from_json, appearances_to_json, associate, observe)

T1, T2 = 1000.0, 2000.0
RED, BLUE = np.eye(8)[2] * 50, np.eye(8)[6] * 50


def words(a, b):
    return 1.0 if a == b else 0.1


def obj(oid, label, pos, **kw):
    return SceneObject(oid, label, pos, (0.05, 0.05, 0.05), ((label, 1.0),), 100, **kw)


def look(pos, size=(0.4, 0.4, 0.4), hist=RED):
    return Appearance.around(pos, size, hist)


def seen(key, room, label, pos, size=(0.4, 0.4, 0.4), hist=RED, labels=None):
    return Observation(key, room, labels or ((label, 1.0),), pos, (0.05, 0.05, 0.05), 80, look(pos, size, hist))


def two_rooms():
    kitchen = SceneGraph((obj("room_1_obj_1", "table", (1.0, 1.0, 0.4)), obj("room_1_obj_3", "chair", (2.0, 1.0, 0.45)),
                          obj("room_1_obj_7", "cup", (1.0, 1.0, 0.8))),
                         (Relation("room_1_obj_7", "on", "room_1_obj_1", 0.9),
                          Relation("room_1_obj_3", "next_to", "room_1_obj_1", 0.8)))
    hall = SceneGraph((obj("room_2_obj_1", "plant", (6.0, 1.0, 0.5)),))
    rooms = {"room_1": Room("room_1", "kitchen_1", (1.5, 1.5), kitchen), "room_2": Room("room_2", "hall_1", (6.0, 1.5), hall)}
    tsm = TSM(TopoMap(rooms, {}), name="flat")
    looks = {o.id: look(o.position) for r in rooms.values() for o in r.scene_graph.objects}
    return tsm, looks


def outcome(result):
    return {c.object: c.kind for c in result.changes}


def find(tsm, oid):
    room = tsm.room_of_object(oid)
    return room.id, room.scene_graph.object(oid)


# --------------------------------------------------------------------------- association by hand


def test_kept_grows_support_votes_labels_and_keeps_the_id():
    old, looks = two_rooms()
    obs = [seen("k1", "room_1", "table", (1.02, 1.0, 0.4), labels=(("desk", 1.0), ("table", 0.9)))]
    ev = {"room_1_obj_3": PlaceEvidence(occupied=3)}
    r = associate(old, looks, {"room_1": obs}, ev, {"room_1": T2}, old_time=T1, word_similarity=words)
    assert outcome(r) == {"room_1_obj_1": "kept"}
    room, table = find(r.tsm, "room_1_obj_1")
    # the vote: each label keeps its best score (table 1.0 from the map, desk 1.0 now); ties go by name
    assert room == "room_1" and table.points == 180 and table.labels == (("desk", 1.0), ("table", 1.0))
    assert table.sightings == (Sighting(T1, "room_1", (1.0, 1.0, 0.4)), Sighting(T2, "room_1", (1.02, 1.0, 0.4)))
    assert (table.first_seen, table.last_seen, table.status) == (T1, T2, ObjectStatus.PRESENT)
    # the others were not looked at: dated by the old build, status unchanged, nothing else new
    assert sorted(r.not_seen) == ["room_1_obj_3", "room_1_obj_7", "room_2_obj_1"]
    assert find(r.tsm, "room_2_obj_1")[1].sightings == (Sighting(T1, "room_2", (6.0, 1.0, 0.5)),)
    assert r.counts() == {"kept": 1, "moved": 0, "new": 0, "absent": 0, "not_seen": 3}


def test_moved_to_another_room_keeps_its_id_and_lives_there_now():
    old, looks = two_rooms()
    obs = [seen("h1", "room_2", "chair", (7.0, 1.2, 0.45)), seen("h2", "room_2", "plant", (6.0, 1.0, 0.5))]
    ev = {"room_1_obj_3": PlaceEvidence(empty=4, occupied=1)}
    r = associate(old, looks, {"room_2": obs}, ev, {"room_2": T2}, old_time=T1, word_similarity=words)
    assert outcome(r) == {"room_1_obj_3": "moved", "room_2_obj_1": "kept"}
    room, chair = find(r.tsm, "room_1_obj_3")
    assert room == "room_2" and chair.status is ObjectStatus.MOVED and chair.position == (7.0, 1.2, 0.45)
    assert [s.room for s in chair.sightings] == ["room_1", "room_2"]
    assert [o.id for o in r.tsm.rooms["room_2"].scene_graph.objects] == ["room_2_obj_1", "room_1_obj_3"]
    # its relation in the kitchen went with it
    assert [(x.subject, x.object) for x in r.tsm.rooms["room_1"].scene_graph.relations] == [("room_1_obj_7", "room_1_obj_1")]
    move = next(c for c in r.changes if c.kind == "moved")
    assert (move.from_room, move.to_room, move.from_position) == ("room_1", "room_2", (2.0, 1.0, 0.45))


def test_moved_within_its_room():
    old, looks = two_rooms()
    obs = [seen("k1", "room_1", "chair", (3.0, 2.5, 0.45))]
    r = associate(old, looks, {"room_1": obs}, {"room_1_obj_3": PlaceEvidence(empty=3)}, {"room_1": T2},
                  old_time=T1, word_similarity=words)
    assert outcome(r)["room_1_obj_3"] == "moved" and find(r.tsm, "room_1_obj_3")[0] == "room_1"


def test_a_look_alike_elsewhere_is_new_while_the_old_place_was_not_seen():
    old, looks = two_rooms()
    obs = [seen("h1", "room_2", "chair", (7.0, 1.2, 0.45))]
    r = associate(old, looks, {"room_2": obs}, {}, {"room_2": T2}, old_time=T1, word_similarity=words)
    assert outcome(r) == {"room_2_obj_2": "new"}
    assert find(r.tsm, "room_1_obj_3")[1].status is ObjectStatus.PRESENT and "room_1_obj_3" in r.not_seen


@pytest.mark.parametrize("what, observation", [
    ("colour", seen("h1", "room_2", "chair", (7.0, 1.2, 0.45), hist=BLUE)),
    ("size", seen("h1", "room_2", "chair", (7.0, 1.2, 0.45), size=(1.2, 1.2, 1.2))),
    ("label", seen("h1", "room_2", "sofa", (7.0, 1.2, 0.45))),
])
def test_identity_needs_label_colour_and_size(what, observation):
    old, looks = two_rooms()
    r = associate(old, looks, {"room_2": [observation]}, {"room_1_obj_3": PlaceEvidence(empty=3)}, {"room_2": T2},
                  old_time=T1, word_similarity=words)
    assert outcome(r) == {"room_1_obj_3": "absent", "room_2_obj_2": "new"}, what


def test_absent_is_not_not_looked_at():
    old, looks = two_rooms()
    ev = {"room_1_obj_3": PlaceEvidence(empty=3, occupied=1), "room_1_obj_7": PlaceEvidence(empty=1, occupied=0),
          "room_1_obj_1": PlaceEvidence(empty=2, occupied=5)}
    r = associate(old, looks, {"room_1": []}, ev, {"room_1": T2}, old_time=T1, word_similarity=words)
    assert outcome(r) == {"room_1_obj_3": "absent"}  # one empty frame, or a mostly occupied place, is not enough
    room, chair = find(r.tsm, "room_1_obj_3")
    assert room == "room_1" and chair.status is ObjectStatus.ABSENT and chair.last_seen == T1
    assert sorted(r.not_seen) == ["room_1_obj_1", "room_1_obj_7", "room_2_obj_1"]
    # the absent chair's relation is gone, the cup on the table stays
    assert [(x.subject, x.object) for x in r.tsm.rooms["room_1"].scene_graph.relations] == [("room_1_obj_7", "room_1_obj_1")]


def test_an_absent_object_found_elsewhere_later_has_moved():
    old, looks = two_rooms()
    r1 = associate(old, looks, {"room_1": []}, {"room_1_obj_3": PlaceEvidence(empty=3)}, {"room_1": T2},
                   old_time=T1, word_similarity=words)
    r2 = associate(r1.tsm, r1.appearances, {"room_2": [seen("h1", "room_2", "chair", (7.0, 1.2, 0.45))]}, {},
                   {"room_2": T2 + 10}, word_similarity=words)
    assert outcome(r2) == {"room_1_obj_3": "moved"}
    assert find(r2.tsm, "room_1_obj_3")[1].status is ObjectStatus.MOVED


def test_new_ids_continue_the_rooms_numbering_and_relations_follow():
    old, looks = two_rooms()
    obs = [seen("k1", "room_1", "table", (1.0, 1.0, 0.4)), seen("k2", "room_1", "bowl", (1.1, 1.0, 0.8), size=(0.2, 0.2, 0.1)),
           seen("k3", "room_1", "lamp", (3.5, 2.5, 0.8))]
    rels = [Relation("k2", "on", "k1", 0.7), Relation("k3", "near", "k2", 0.2)]
    r = associate(old, looks, {"room_1": obs}, {}, {"room_1": T2}, relations={"room_1": rels}, old_time=T1,
                  word_similarity=words)
    assert outcome(r) == {"room_1_obj_1": "kept", "room_1_obj_8": "new", "room_1_obj_9": "new"}
    got = [(x.subject, x.predicate, x.object) for x in r.tsm.rooms["room_1"].scene_graph.relations]
    assert got == [("room_1_obj_8", "on", "room_1_obj_1"), ("room_1_obj_9", "near", "room_1_obj_8"),
                   ("room_1_obj_7", "on", "room_1_obj_1"), ("room_1_obj_3", "next_to", "room_1_obj_1")]
    new = find(r.tsm, "room_1_obj_8")[1]
    assert (new.first_seen, new.last_seen, len(new.sightings)) == (T2, T2, 1)


def test_association_errors_name_room_and_time():
    old, looks = two_rooms()
    with pytest.raises(UpdateError, match="room 'room_9', which the map lacks"):
        associate(old, looks, {"room_9": []}, {}, {"room_9": T2})
    seq = replace(old, topo=TopoMap({**old.rooms, "room_2": replace(old.rooms["room_2"], frame="sequence")}, {}))
    with pytest.raises(UpdateError, match="room room_2: its object positions are in its sequence's own frame"):
        associate(seq, looks, {"room_2": []}, {}, {"room_2": T2})
    r = associate(old, looks, {"room_1": [seen("k", "room_1", "table", (1.0, 1.0, 0.4))]}, {}, {"room_1": T2},
                  old_time=T1, word_similarity=words)
    with pytest.raises(UpdateError, match=r"time 1500.0 is earlier than the map's latest sighting 2000.0"):
        associate(r.tsm, r.appearances, {"room_1": [seen("k", "room_1", "table", (1.0, 1.0, 0.4))]}, {},
                  {"room_1": 1500.0}, word_similarity=words)


def test_appearance_file_round_trip_and_errors():
    looks = {"a": look((1.0, 2.0, 3.0)), "b": Appearance.guess(obj("b", "cup", (0.0, 0.0, 0.5)))}
    back, table = appearances_from_json(appearances_to_json(looks, {("sofa", "couch"): 0.86}), "x")
    assert table == {("couch", "sofa"): 0.86}
    for k in looks:
        for field in ("mean", "var", "lo", "hi"):
            assert np.array_equal(getattr(back[k], field), getattr(looks[k], field))
    assert np.array_equal(back["a"].hist, RED) and back["b"].hist is None
    with pytest.raises(FormatError, match=r"x: objects.a.lo: expected 3 finite numbers"):
        appearances_from_json('{"objects": {"a": {"mean": [0,0,0], "var": [0,0,0], "lo": [0], "hi": [0,0,0]}}}', "x")
    with pytest.raises(FormatError, match=r"x: label_similarity\[0\]: expected \[label, label, similarity\]"):
        appearances_from_json('{"objects": {}, "label_similarity": [["a", 1]]}', "x")
    with pytest.raises(FormatError, match="x: not valid JSON"):
        appearances_from_json("{", "x")


# --------------------------------------------------------------------------- the depth visibility test

K = intrinsics(40.0, 40.0, 31.5, 23.5)


def frame(depth, cam2map=np.eye(4)):
    return Frame(0, 0.0, np.zeros((48, 64, 3), np.uint8), np.asarray(depth, np.float32), cam2map, K, K)


#: A camera at the map's origin looking along +x (its x right = map -y, its y down = map -z).
EAST = np.eye(4)
EAST[:3, :3] = [[0, 0, 1], [-1, 0, 0], [0, -1, 0]]


def test_visibility_through_the_place_on_the_object_elsewhere_and_behind_an_occluder():
    place = Appearance.around((2.0, 0.0, 0.0), (0.4, 0.4, 0.4))  # 2 m ahead of the camera, at its height
    counter = VisibilityCounter({"box": place})
    counter.add(frame(np.full((48, 64), 4.0)), EAST)  # a wall 4 m away: the rays went through the place
    counter.add(frame(np.full((48, 64), 1.85)), EAST)  # the box's front face at 1.8-1.85 m: it is there
    counter.add(frame(np.full((48, 64), 0.8)), EAST)  # something at 0.8 m hides the place
    counter.add(frame(np.zeros((48, 64))), EAST)  # no depth at all
    west = EAST.copy()
    west[:3, :3] = [[0, 0, -1], [1, 0, 0], [0, -1, 0]]  # looking the other way
    counter.add(frame(np.full((48, 64), 4.0)), west)
    assert counter.evidence["box"] == PlaceEvidence(empty=1, occupied=1)
    assert not counter.evidence["box"].seen_empty(2, 0.6)


def test_visibility_sees_the_support_where_a_small_object_stood():
    # a camera 1 m above a table top, looking straight down at the place of a 10 cm cup on it
    down = np.eye(4)
    down[:3, :3] = [[1, 0, 0], [0, -1, 0], [0, 0, -1]]
    down[:3, 3] = [0.0, 0.0, 1.8]
    cup = Appearance.around((0.0, 0.0, 0.85), (0.08, 0.08, 0.1))  # standing on a top at z = 0.8
    counter = VisibilityCounter({"cup": cup})
    counter.add(frame(np.full((48, 64), 1.0)), down)  # depth 1.0: the table top, cup gone
    counter.add(frame(np.full((48, 64), 0.9)), down)  # depth 0.9: the cup's top at z = 0.9
    assert counter.evidence["cup"] == PlaceEvidence(empty=1, occupied=1)


# --------------------------------------------------------------------------- three-frame recordings, end to end


class _Recording(list):
    """Frames in memory, with what the pipeline reads of a sequence."""

    align = np.eye(4)
    label_names: dict = {}


def _render(pieces, views, t0):
    from tsm_kg.sim.house import House, HouseRoom, Rect
    from tsm_kg.sim.render import Caster, _intrinsics_for, camera_pose, room_scene, shade

    house = House("h", (HouseRoom("room_1", "kitchen_1", (Rect(0, 0, 4, 3),), (2.0, 1.5)),), (), tuple(pieces))
    scene = room_scene(house, "room_1")
    Kc, Kd = _intrinsics_for((128, 96)), _intrinsics_for((64, 48))
    color, depth = Caster(Kc, (128, 96)), Caster(Kd, (64, 48))
    rec = _Recording()
    rec.label_names = dict(scene.label_names)
    for i, yaw in enumerate(views):
        T = camera_pose([2.0, 0.2, 1.4], math.radians(yaw), math.radians(-25))
        hits = color.cast(scene, T)
        rec.append(Frame(i, t0 + i, shade(scene, hits), depth.cast(scene, T, surfaces=False).depth.astype(np.float32),
                         T, Kc, Kd, hits.labels, hits.instances))
    return rec


@pytest.fixture(scope="module")
def visits():
    from tsm_kg.perception.detectors import get_detector
    from tsm_kg.perception.pipeline import PerceptionParams
    from tsm_kg.sim.house import Furniture

    # bearings from the camera at (2.0, 0.2): table 90, chair 106 (later 124), box 59, plant 170, backpack 59 degrees
    table = Furniture("table_1", "table", "room_1", (2.0, 2.4, 0.375), (1.0, 0.6, 0.75))
    chair = Furniture("chair_1", "chair", "room_1", (1.6, 1.6, 0.45), (0.45, 0.45, 0.9))
    box = Furniture("box_1", "box", "room_1", (2.6, 1.2, 0.15), (0.4, 0.3, 0.3))
    plant = Furniture("plant_1", "plant", "room_1", (0.3, 0.5, 0.5), (0.4, 0.4, 1.0))
    bag = Furniture("backpack_1", "backpack", "room_1", (3.3, 2.4, 0.225), (0.35, 0.25, 0.45))
    params = PerceptionParams(use_abir=False)

    def run(rec, targets):
        return observe(rec, "room_1", targets, params=params, detector=get_detector("scannet-labels"), word_similarity=words)

    # views 25 degrees apart: the build's support rule keeps a node seen in two keyframes or more
    first = run(_render([table, chair, box, plant], (50, 75, 100, 125, 150, 175), 10.0), {})
    empty = TSM(TopoMap({"room_1": Room("room_1", "kitchen_1", (2.0, 1.5))}, {}), name="h")
    built = associate(empty, {}, {"room_1": first.observations}, {}, {"room_1": first.start},
                      relations={"room_1": first.relations}, word_similarity=words)
    # a day later: the chair stands by the table, the box is gone, a backpack came; the camera's views
    # (45 to 120 degrees, the chair's and the box's old places in two of them each) miss the plant
    moved_chair = replace(chair, centre=(0.6, 2.3, 0.45))
    second = run(_render([table, moved_chair, plant, bag], (45, 70, 95, 120), 86410.0), built.appearances)
    later = associate(built.tsm, built.appearances, {"room_1": second.observations}, second.evidence,
                      {"room_1": second.start}, relations={"room_1": second.relations}, word_similarity=words)
    return built, second, later


def test_three_frames_each_status(visits):
    built, second, later = visits
    before = {o.label: o.id for o in built.tsm.rooms["room_1"].scene_graph.objects}
    assert sorted(before) == ["box", "chair", "plant", "table"]
    kinds = {(c.kind, c.label) for c in later.changes}
    assert kinds == {("kept", "table"), ("moved", "chair"), ("absent", "box"), ("new", "backpack")}
    assert later.not_seen == [before["plant"]]  # turned away from it: not looked at, not absent
    objects = {o.label: o for o in later.tsm.rooms["room_1"].scene_graph.objects}
    assert objects["chair"].id == before["chair"] and objects["chair"].status is ObjectStatus.MOVED
    assert math.dist(objects["chair"].position[:2], (0.6, 2.3)) < 0.25
    assert objects["table"].id == before["table"] and objects["box"].status is ObjectStatus.ABSENT
    assert objects["plant"].status is ObjectStatus.PRESENT and objects["plant"].last_seen == 10.0
    assert objects["backpack"].first_seen == second.start == 86410.0
    assert second.evidence[before["box"]].seen_empty(2, 0.6)
    assert second.evidence[before["plant"]] == PlaceEvidence()


def test_three_frames_no_node_made_again_for_what_stayed(visits):
    built, _, later = visits
    ids_before = {o.id for o in built.tsm.rooms["room_1"].scene_graph.objects}
    ids_after = {o.id for o in later.tsm.rooms["room_1"].scene_graph.objects}
    assert ids_before <= ids_after and len(ids_after - ids_before) == 1


def test_default_params_are_the_papers():
    p = AssociationParams()
    assert (p.same_node_threshold, p.w_label, p.w_color, p.w_position) == (0.5, 0.375, 0.25, 0.375)


# --------------------------------------------------------------------------- two updates compose


def _untimed(tsm):
    """The TSM with every time field set to 0: what "equal up to timestamps" compares."""
    rooms = {}
    for rid, room in tsm.rooms.items():
        objs = tuple(replace(o, first_seen=0.0, last_seen=0.0, sightings=tuple(replace(s, time=0.0) for s in o.sightings))
                     for o in room.scene_graph.objects)
        rooms[rid] = replace(room, scene_graph=replace(room.scene_graph, objects=objs))
    return replace(tsm, topo=replace(tsm.topo, rooms=rooms))


def test_two_updates_compose():
    old, looks = two_rooms()
    # r1 sees the kitchen: the table kept, the chair's place empty; r2 sees the hall: the chair, the plant, a new lamp
    r1_obs = {"room_1": [seen("a1", "room_1", "table", (1.0, 1.02, 0.4))]}
    r1_ev = {"room_1_obj_3": PlaceEvidence(empty=3), "room_1_obj_7": PlaceEvidence(occupied=2)}
    r2_obs = {"room_2": [seen("b1", "room_2", "chair", (7.0, 1.2, 0.45)), seen("b2", "room_2", "plant", (6.0, 1.05, 0.5)),
                         seen("b3", "room_2", "lamp", (6.5, 2.0, 0.9), size=(0.3, 0.3, 1.5))]}
    r2_ev = {"room_2_obj_1": PlaceEvidence(occupied=4)}
    kw = dict(word_similarity=words)
    a1 = associate(old, looks, r1_obs, r1_ev, {"room_1": T2}, old_time=T1, **kw)
    composed = associate(a1.tsm, a1.appearances, r2_obs, r2_ev, {"room_2": T2 + 60}, **kw)
    joint = associate(old, looks, {**r1_obs, **r2_obs}, {**r1_ev, **r2_ev}, {"room_1": T2, "room_2": T2}, old_time=T1, **kw)
    assert outcome(a1) == {"room_1_obj_1": "kept", "room_1_obj_3": "absent"}
    assert outcome(joint) == {"room_1_obj_1": "kept", "room_1_obj_3": "moved", "room_2_obj_1": "kept", "room_2_obj_2": "new"}
    assert _untimed(composed.tsm) == _untimed(joint.tsm)
    assert composed.tsm != joint.tsm  # the times do differ
    for oid in ("room_1_obj_1", "room_1_obj_3", "room_2_obj_2"):
        a, b = composed.appearances[oid], joint.appearances[oid]
        assert np.array_equal(a.mean, b.mean) and np.array_equal(a.lo, b.lo) and np.array_equal(a.hist, b.hist)


# --------------------------------------------------------------------------- fragments


def test_a_fragment_of_a_recorded_object_is_joined_to_it_and_a_cup_on_a_table_is_not():
    old, looks = two_rooms()
    table = seen("k1", "room_1", "table", (1.0, 1.0, 0.4), size=(1.0, 0.6, 0.8))
    part = replace(seen("k2", "room_1", "table", (1.2, 1.0, 0.2), size=(0.2, 0.2, 0.3)), points=10)
    confused = replace(seen("k3", "room_1", "sofa", (0.8, 1.0, 0.3), size=(0.2, 0.2, 0.2)), points=5)  # same colour
    cup = replace(seen("k4", "room_1", "cup", (1.0, 1.0, 0.82), size=(0.08, 0.08, 0.1), hist=BLUE), points=5)
    rels = [Relation("k4", "on", "k2", 0.8)]
    r = associate(old, looks, {"room_1": [table, part, confused, cup]}, {}, {"room_1": T2},
                  relations={"room_1": rels}, old_time=T1, word_similarity=words)
    # the table with its two fragments is one kept node; the cup (its own label and colour) is the map's cup
    assert outcome(r) == {"room_1_obj_1": "kept", "room_1_obj_7": "kept"}
    _, kept = find(r.tsm, "room_1_obj_1")
    assert kept.points == 100 + 80 + 10 + 5 and dict(kept.labels) == {"table": 1.0, "sofa": 1.0}
    # the cup's relation to the fragment now names the table the fragment joined
    assert [(x.subject, x.predicate, x.object) for x in r.tsm.rooms["room_1"].scene_graph.relations][0] == \
        ("room_1_obj_7", "on", "room_1_obj_1")


def test_an_old_node_inside_a_kept_one_is_seen_again_not_absent():
    old, looks = two_rooms()
    # the first build split the table: a second node, its legs, inside the first one's extent
    legs = obj("room_1_obj_9", "table", (1.1, 1.0, 0.2))
    kitchen = old.rooms["room_1"]
    old = replace(old, topo=replace(old.topo, rooms={**old.rooms, "room_1": replace(kitchen, scene_graph=replace(
        kitchen.scene_graph, objects=kitchen.scene_graph.objects + (legs,)))}))
    looks = {**looks, "room_1_obj_1": look((1.0, 1.0, 0.4), (1.0, 0.6, 0.8)), "room_1_obj_9": look((1.1, 1.0, 0.2)),
             "room_1_obj_7": look((1.0, 1.0, 0.8), (0.08, 0.08, 0.1), BLUE)}  # the cup on it: not the table's colour
    obs = [seen("k1", "room_1", "table", (1.0, 1.0, 0.4), size=(1.0, 0.6, 0.8))]
    r = associate(old, looks, {"room_1": obs}, {"room_1_obj_9": PlaceEvidence(empty=5)}, {"room_1": T2},
                  old_time=T1, word_similarity=words)
    assert outcome(r) == {"room_1_obj_1": "kept", "room_1_obj_9": "kept"}
    _, part = find(r.tsm, "room_1_obj_9")
    assert part.status is ObjectStatus.PRESENT and part.last_seen == T2 and part.position == (1.1, 1.0, 0.2)


def test_the_halves_of_a_tall_object_are_one_and_two_chairs_side_by_side_are_two():
    old, looks = two_rooms()
    upper = seen("h1", "room_2", "bottle", (7.0, 2.0, 0.95), size=(0.0, 0.0, 0.1))  # a grazing view: no width
    lower = replace(seen("h2", "room_2", "bottle", (7.0, 2.0, 0.82), size=(0.08, 0.08, 0.12)), points=40)
    left = seen("h3", "room_2", "chair", (5.0, 2.0, 0.45), size=(0.45, 0.45, 0.9))
    right = seen("h4", "room_2", "chair", (5.46, 2.0, 0.45), size=(0.45, 0.45, 0.9))
    r = associate(old, looks, {"room_2": [upper, lower, left, right]}, {}, {"room_2": T2}, old_time=T1,
                  word_similarity=words)
    assert sorted(c.label for c in r.changes if c.kind == "new") == ["bottle", "chair", "chair"]

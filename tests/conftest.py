"""Shared fixtures of the test suite.

- ``make_flat`` / ``flat`` / ``flat_store``: one small, rich, hand-made TSM (two rooms, one door, objects
  with relations, unicode labels) for the RDF, store, API, command-line and server tests.
- ``make_living_flat`` / ``living_flat``: the same TSM after an update (FORMATS.md 10): a cup that moved
  between rooms, a kept bed, an absent lamp, a new lamp, and objects that stay untimed.
- ``small_house`` / ``small_inputs`` / ``kit``: a furnished house of three rooms in a row, rendered once per
  session at low resolution, with its build configurations (build, split and simulator tests)::

    3 +---------+---------+---------+
      | room_1  d1 room_2 d2 room_3 |
      | table   | sofa tv | bed     |
    0 +---------+---------+---------+
      0         3         6         9

- ``small_tsm`` / ``tsm`` / ``km`` / ``tsm_path``: a five-room house for the question tests::

    kitchen_1 (room_1) --door_1-- corridor_1 (room_2) --door_2-- bedroom_1 (room_3)
          |                         |        \\--door_3-- bedroom_2 (room_4)
        door_5                    door_4
          \\------ living_room_1 (room_5) ----/

  Edge lengths are picked by hand so that every shortest route is unique.
"""

from __future__ import annotations

import pytest
from pathlib import Path
from types import SimpleNamespace
from tsm_kg.model import TSM, Behavior, Door, Edge, Relation, Room, SceneGraph, SceneObject, Sighting, TopoMap
from tsm_kg.sim.explore import ExploreSettings, explore_cached
from tsm_kg.sim.house import Furniture, House, HouseDoor, HouseRoom, Rect
from tsm_kg.sim.render import render_house
from tsm_kg.sim.write import write_house


def make_flat() -> TSM:
    """Three rooms in a row (kitchen_1 - corridor_1 - bedroom_1), two doors, eleven objects.

    kitchen_1: a table with a cup and a teapot (unicode label) on it, a chair next to it, a box
    under it and an apple in the box. corridor_1 (automatic label, sequence frame): a table with
    a lamp on it. bedroom_1: a bed, a lamp leaning against it (a predicate without a property)
    and a picture above it.
    """
    kitchen = SceneGraph(
        (
            SceneObject("obj_1", "table", (1.0, 2.0, 0.1 + 0.2), (0.1, 0.2, 0.05), (("table", 0.9), ("desk", 0.1)), 420),
            SceneObject("obj_2", "cup", (1.1, 2.0, 0.8), (0.01, 0.01, 0.02), (("cup", 0.7), ("mug", 0.2), ("bowl", 0.1)), 35),
            SceneObject("obj_3", "chair", (1.6, 2.1, 0.45), (0.2, 0.2, 0.3), (("chair", 1.0),), 300),
            SceneObject("obj_4", "box", (1.0, 2.0, 0.1), (0.1, 0.1, 0.1), (("box", 0.55),), 80),
            SceneObject("obj_5", "apple", (1.0, 2.0, 0.12), (0.02, 0.02, 0.02), (("apple", 0.6), ("orange", 0.4)), 12),
            SceneObject("obj_6", "théière", (0.9, 2.1, 0.85), (0.05, 0.05, 0.05), (("théière", 0.5), ("vase 🏺", 0.25)), 40),
        ),
        (
            Relation("obj_2", "on", "obj_1", 0.83),
            Relation("obj_3", "next_to", "obj_1", 0.1 + 0.2),
            Relation("obj_4", "under", "obj_1", 0.7),
            Relation("obj_5", "in", "obj_4", 0.9),
            Relation("obj_6", "on", "obj_1", 0.5),
        ),
    )
    corridor = SceneGraph(
        (
            SceneObject("obj_7", "table", (5.0, 2.5, 0.4), (0.1, 0.1, 0.1), (("table", 0.8),), 200),
            SceneObject("obj_8", "lamp", (5.0, 2.5, 0.9), (0.05, 0.05, 0.1), (("lamp", 0.9),), 50),
        ),
        (Relation("obj_8", "on", "obj_7", 0.6),),
    )
    bedroom = SceneGraph(
        (
            SceneObject("obj_9", "bed", (5.0, 6.0, 0.3), (0.5, 0.9, 0.2), (("bed", 0.95),), 900),
            SceneObject("obj_10", "lamp", (4.0, 6.0, 0.5), (0.05, 0.05, 0.2), (("lamp", 0.7), ("vase", 0.3)), 60),
            SceneObject("obj_11", "picture", (5.0, 6.9, 1.5), (0.3, 0.02, 0.2), (), 0),
        ),
        (Relation("obj_10", "leaning against", "obj_9", 0.4), Relation("obj_11", "above", "obj_9", 0.8)),
    )
    rooms = {
        "room_1": Room("room_1", "kitchen_1", (1.5, 2.0), kitchen),
        "room_2": Room("room_2", "corridor_1", (5.0, 2.0), corridor, frame="sequence", label_confidence=0.61),
        "room_3": Room("room_3", "bedroom_1", (5.0, 6.0), bedroom),
    }
    doors = {
        "door_1": Door("door_1", (3.0, 1.6), (3.0, 1.2), (3.0, 2.0), ("room_1", "room_2"),
                       {"door_1A_1": (2.8, 1.6), "door_1B_1": (3.2, 1.6), "door 1/Ω": (3.0, 1.6)}),
        "door_2": Door("door_2", (5.0, 4.0), (4.6, 4.0), (5.4, 4.0), ("room_2", "room_3"), {}),
    }
    edges = (
        Edge("room_1", "door_1", Behavior.LR, 1.6213203435596424, "room_1"),
        Edge("door_1", "room_2", Behavior.ER, 2.0615528128088303, "room_2"),
        Edge("room_2", "door_1", Behavior.LR, 2.0615528128088303, "room_2"),
        Edge("door_1", "room_1", Behavior.ER, 1.6213203435596424, "room_1"),
        Edge("door_1", "door_2", Behavior.CR, 3.1, "room_2"),
        Edge("door_2", "door_1", Behavior.CR, 3.1, "room_2"),
        Edge("room_2", "door_2", Behavior.LR, 2.0, "room_2"),
        Edge("door_2", "room_3", Behavior.ER, 2.0, "room_3"),
        Edge("room_3", "door_2", Behavior.LR, 2.0, "room_3"),
        Edge("door_2", "room_2", Behavior.ER, 2.0, "room_2"),
    )
    return TSM(TopoMap(rooms, doors, edges), name="flat_7", map="map.yaml")


@pytest.fixture
def flat() -> TSM:
    return make_flat()


#: The two recordings of ``make_living_flat``: 2024-12-15 22:00:00 UTC and a day and a fraction later.
T1, T2 = 1734300000.0, 1734386400.0 + 0.1 + 0.2


def make_living_flat() -> TSM:
    """``make_flat`` after a second recording: every kind of history FORMATS.md 10 allows.

    obj_2 (cup) was in the bedroom at T1 and is on the kitchen table at T2 (moved, listed in the kitchen);
    obj_9 (bed) and obj_7 (table) were seen at both times (present); obj_10 (lamp) was seen at T1 and its
    place was empty at T2 (absent); obj_8 (lamp) is new at T2; obj_11 was seen once at T1 and not looked
    at since; the kitchen's other objects carry no time fields at all.
    """
    from dataclasses import replace

    tsm = make_flat()
    rooms = dict(tsm.rooms)

    def timed(room_id, oid, **kw):
        sg = rooms[room_id].scene_graph
        objects = tuple(replace(o, **kw) if o.id == oid else o for o in sg.objects)
        rooms[room_id] = replace(rooms[room_id], scene_graph=SceneGraph(objects, sg.relations))

    timed("room_1", "obj_2", status="moved", sightings=(
        Sighting(T1, "room_3", (5.2, 6.1, 0.62)), Sighting(T2, "room_1", (1.1, 2.0, 0.8))))
    timed("room_3", "obj_9", sightings=(Sighting(T1, "room_3", (5.0, 6.0, 0.3)), Sighting(T2, "room_3", (5.0, 6.0, 0.3))))
    timed("room_3", "obj_10", status="absent", sightings=(Sighting(T1, "room_3", (4.0, 6.0, 0.5)),))
    timed("room_2", "obj_8", sightings=(Sighting(T2, "room_2", (5.0, 2.5, 0.9)),))
    timed("room_2", "obj_7", sightings=(Sighting(T1, "room_2", (5.0, 2.5, 0.4)), Sighting(T2, "room_2", (5.0, 2.5, 0.4))))
    timed("room_3", "obj_11", first_seen=T1 - 3600.0, last_seen=T1, sightings=(Sighting(T1, "room_3", (5.0, 6.9, 1.5)),))
    return replace(tsm, topo=TopoMap(rooms, dict(tsm.doors), tsm.edges))


@pytest.fixture
def living_flat() -> TSM:
    return make_living_flat()


@pytest.fixture(scope="module")
def flat_store():
    from tsm_kg.kg.store import TsmStore

    return TsmStore.of(make_flat())


def small_house(labels=("kitchen_1", "living_room_1", "bedroom_1")) -> House:
    rooms = (
        HouseRoom("room_1", labels[0], (Rect(0, 0, 3, 3),), (1.5, 1.5)),
        HouseRoom("room_2", labels[1], (Rect(3, 0, 6, 3),), (4.5, 1.5)),
        HouseRoom("room_3", labels[2], (Rect(6, 0, 9, 3),), (7.5, 1.5)),
    )
    doors = (HouseDoor("door_1", (3.0, 1.0), (3.0, 1.9), ("room_1", "room_2")),
             HouseDoor("door_2", (6.0, 1.1), (6.0, 2.0), ("room_2", "room_3")))  # fmt: skip
    furniture = (
        Furniture("table_1", "table", "room_1", (1.0, 2.4, 0.375), (1.0, 0.6, 0.75)),
        Furniture("refrigerator_1", "refrigerator", "room_1", (0.45, 0.45, 0.9), (0.6, 0.6, 1.8)),
        Furniture("sofa_1", "sofa", "room_2", (4.5, 0.5, 0.425), (1.6, 0.7, 0.85)),
        Furniture("tv_1", "tv", "room_2", (4.5, 2.8, 0.9), (1.0, 0.1, 0.6)),
        Furniture("bed_1", "bed", "room_3", (8.0, 2.0, 0.275), (1.2, 1.6, 0.55)),
        Furniture("nightstand_1", "nightstand", "room_3", (8.7, 0.45, 0.275), (0.4, 0.4, 0.55)),
    )
    return House("small_house", rooms, doors, furniture)


#: Exploration of the small house: about a hundred frames at 96x72 (dense enough to see each piece twice).
SETTINGS = ExploreSettings(speed=0.4, fps=2.0, log_interval=1.0, size=(96, 72), turn_rate=45.0)


def words(a: str, b: str) -> float:
    """A stand-in for the sentence-model word vectors (module level, so that worker processes get it)."""
    return 1.0 if a == b else 0.2


@pytest.fixture(scope="session")
def small_inputs(tmp_path_factory) -> Path:
    """The small house's inputs and both build configs (paths relative to each config)."""
    root = tmp_path_factory.mktemp("small_house")
    house = small_house()
    write_house(house, root)
    render_house(house, root / "scans", n_frames=16, size=(96, 72), progress=False)
    explore_cached(house, root / "explore", SETTINGS)
    rooms = "".join(f"  {r.id}: scans/{r.id}\n" for r in house.rooms)
    (root / "rooms.yaml").write_text(f"name: small_house\ntopology: topology.yaml\nrooms:\n{rooms}"
                                     f"detector: scannet-labels\n")  # fmt: skip
    (root / "explore.yaml").write_text(
        "name: small_house\ntopology: topology.yaml\nexploration:\n  video: explore/video\n"
        f"  log: explore/trajectory.csv\n  robot_speed: {SETTINGS.speed}\n  log_interval: {SETTINGS.log_interval}\n"
        f"  fps: {SETTINGS.fps}\ndetector: scannet-labels\n"
    )
    return root


@pytest.fixture(scope="session")
def kit() -> SimpleNamespace:
    """The helpers above, for test modules (which cannot import this conftest by name)."""
    return SimpleNamespace(small_house=small_house, words=words, SETTINGS=SETTINGS)


def _objects(*items: tuple[str, str]) -> tuple[SceneObject, ...]:
    return tuple(
        SceneObject(oid, label, (float(i), 0.5, 0.5), (0.1, 0.1, 0.1), ((label, 1.0),), 100)
        for i, (oid, label) in enumerate(items)
    )


def small_tsm(name: str = "small") -> TSM:
    kitchen = SceneGraph(
        _objects(("obj_1", "table"), ("obj_2", "chair"), ("obj_3", "chair"), ("obj_4", "refrigerator"),
                 ("obj_5", "cup"), ("obj_6", "plate"), ("obj_7", "sink")),
        (Relation("obj_5", "on", "obj_1"), Relation("obj_6", "on", "obj_1"), Relation("obj_2", "next_to", "obj_1"),
         Relation("obj_3", "next_to", "obj_1"), Relation("obj_4", "next_to", "obj_7")),
    )
    corridor = SceneGraph(_objects(("obj_8", "plant")))
    bedroom_1 = SceneGraph(
        _objects(("obj_9", "bed"), ("obj_10", "nightstand"), ("obj_11", "lamp"), ("obj_12", "book")),
        (Relation("obj_10", "next_to", "obj_9"), Relation("obj_11", "on", "obj_10"),
         Relation("obj_12", "under", "obj_9")),
    )
    bedroom_2 = SceneGraph(
        _objects(("obj_13", "bed"), ("obj_14", "nightstand"), ("obj_15", "book"), ("obj_16", "wardrobe")),
        (Relation("obj_14", "next_to", "obj_13"), Relation("obj_15", "on", "obj_14")),
    )
    living = SceneGraph(
        _objects(("obj_17", "sofa"), ("obj_18", "tv"), ("obj_19", "tv_stand"), ("obj_20", "coffee_table"),
                 ("obj_21", "cup")),
        (Relation("obj_18", "on", "obj_19"), Relation("obj_21", "on", "obj_20"),
         Relation("obj_20", "in_front_of", "obj_17")),
    )
    rooms = {
        "room_1": Room("room_1", "kitchen_1", (0.0, 0.0), kitchen),
        "room_2": Room("room_2", "corridor_1", (5.0, 0.0), corridor),
        "room_3": Room("room_3", "bedroom_1", (10.0, 3.0), bedroom_1),
        "room_4": Room("room_4", "bedroom_2", (10.0, -3.0), bedroom_2),
        "room_5": Room("room_5", "living_room_1", (3.0, -5.0), living),
    }
    joins = {
        "door_1": ("room_1", "room_2"),
        "door_2": ("room_2", "room_3"),
        "door_3": ("room_2", "room_4"),
        "door_4": ("room_2", "room_5"),
        "door_5": ("room_1", "room_5"),
    }
    doors = {
        d: Door(d, (float(i), 1.0), (float(i), 0.5), (float(i), 1.5), pair, {})
        for i, (d, pair) in enumerate(joins.items())
    }
    # (room, door) -> length of the LR and ER edges; (room, door, door) -> CR length both ways.
    leave = {("room_1", "door_1"): 2.0, ("room_1", "door_5"): 3.0, ("room_2", "door_1"): 1.0,
             ("room_2", "door_2"): 1.0, ("room_2", "door_3"): 1.0, ("room_2", "door_4"): 1.0,
             ("room_3", "door_2"): 1.5, ("room_4", "door_3"): 2.5, ("room_5", "door_4"): 2.0,
             ("room_5", "door_5"): 1.0}
    cross = {("room_1", "door_1", "door_5"): 4.0, ("room_2", "door_1", "door_2"): 3.0,
             ("room_2", "door_1", "door_3"): 5.0, ("room_2", "door_1", "door_4"): 2.0,
             ("room_2", "door_2", "door_3"): 2.5, ("room_2", "door_2", "door_4"): 4.0,
             ("room_2", "door_3", "door_4"): 6.0, ("room_5", "door_4", "door_5"): 3.0}
    edges = []
    for (room, door), d in leave.items():
        edges.append(Edge(room, door, Behavior.LR, d, room))
        edges.append(Edge(door, room, Behavior.ER, d, room))
    for (room, a, b), d in cross.items():
        edges.append(Edge(a, b, Behavior.CR, d, room))
        edges.append(Edge(b, a, Behavior.CR, d, room))
    return TSM(TopoMap(rooms, doors, tuple(edges)), name=name)


@pytest.fixture(scope="session")
def tsm() -> TSM:
    return small_tsm()


@pytest.fixture(scope="session")
def km(tsm):
    from tsm_kg.api import KnowledgeMap

    return KnowledgeMap(tsm)


@pytest.fixture(scope="session")
def tsm_path(tmp_path_factory, tsm):
    from tsm_kg.io import tsmjson

    path = tmp_path_factory.mktemp("qa") / "tsm.json"
    tsmjson.write(tsm, path)
    return path

"""The named queries of the change questions (changes.rq, last_seen.rq) on a store holding an updated map."""

from __future__ import annotations

import pytest

from tsm_kg.kg.store import TsmStore, python_value
from tsm_kg.io.rdf.vocab import NS
from pyoxigraph import NamedNode

T1, T2 = 1734300000.0, 1734386400.0 + 0.1 + 0.2


def short(term):
    if isinstance(term, NamedNode):
        return "tsm:" + term.value[len(NS):] if term.value.startswith(NS) else term.value.rsplit("/", 1)[1]
    return python_value(term)


def rows(store, name, keys, **bindings):
    return [tuple(short(r[k]) if k in r else None for k in keys) for r in store.select(name, **bindings)]


@pytest.fixture(scope="module")
def store():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from conftest import make_flat, make_living_flat

    s = TsmStore.of(make_flat())
    s.update(make_living_flat())  # incrementally, as tsm-kg update leaves a served map
    return s


KEYS = ("change", "object", "label", "room", "toRoom", "fromRoom", "time", "lastSeen")


def test_changes_found_by_the_latest_recording(store):
    assert rows(store, "changes", KEYS) == [
        ("added", "obj_8", "lamp", "room_2", "room_2", None, T2, T2),
        ("moved", "obj_2", "cup", "room_1", "room_1", "room_3", T2, T2),
        ("moved", "obj_2", "cup", "room_3", "room_1", "room_3", T2, T2),
        ("removed", "obj_10", "lamp", "room_3", "room_3", None, T2, T1),
    ]


def test_changes_of_one_room_and_one_kind(store):
    assert rows(store, "changes", ("change", "object", "toRoom"), room="room_3") == [
        ("moved", "obj_2", "room_1"), ("removed", "obj_10", "room_3")]
    assert rows(store, "changes", ("change", "object"), room="bedroom_1", change="removed") == [("removed", "obj_10")]
    assert rows(store, "changes", ("object", "fromRoom"), change="moved", label="cup", room="kitchen_1") == [
        ("obj_2", "room_3")]
    assert rows(store, "changes", ("object",), room="room_2", change="moved") == []


def test_changes_since_a_time(store):
    assert rows(store, "changes", ("object",), since=T2 + 1.0) == []
    # since the start: the first sighting of every timed object is in its room's first recording, so nothing more
    assert {r[0] for r in rows(store, "changes", ("object",), since=0.0)} == {"obj_2", "obj_8", "obj_10"}


def test_changes_on_a_map_never_updated(flat_store):
    assert flat_store.select("changes") == []


def test_last_seen(store):
    keys = ("object", "room", "time", "status")
    assert rows(store, "last_seen", keys, label="cup") == [("obj_2", "room_1", T2, "moved")]
    # latest first: the new lamp in the corridor, then the bedroom's lamp, last seen a day before and gone since
    assert rows(store, "last_seen", keys, label="lamp") == [("obj_8", "room_2", T2, "present"),
                                                            ("obj_10", "room_3", T1, "absent")]
    # an object without sightings: the room that lists it, no time
    assert rows(store, "last_seen", keys, object="obj_1") == [("obj_1", "room_1", None, "present")]


def test_last_seen_gives_the_instant_as_a_date(store):
    (row,) = store.select("last_seen", object="obj_2")
    assert (short(row["room"]), row["when"].value, short(row["status"])) == ("room_1", "2024-12-16T22:00:00.3Z", "moved")
    assert python_value(row["time"]) == T2


def test_latest_changes_of_the_model_are_those_of_the_query(store):
    """tsm_kg.changes.latest_changes (the pictures' and the page's) and queries/changes.rq (the questions') agree."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from conftest import make_flat, make_living_flat

    from tsm_kg.changes import latest_changes

    got = latest_changes(make_living_flat()).to_json()
    assert {k: [c["object"] for c in v] for k, v in got.items()} == {"moved": ["obj_2"], "added": ["obj_8"],
                                                                     "removed": ["obj_10"]}
    assert got["moved"][0] == {"object": "obj_2", "label": "cup", "from_room": "room_3", "to_room": "room_1",
                               "from": [5.2, 6.1, 0.62], "to": [1.1, 2.0, 0.8]}
    rows = {(short(r["change"]), short(r["object"]), short(r["toRoom"])) for r in store.select("changes")}
    mine = {("moved", c["object"], c["to_room"]) for c in got["moved"]} | {
        (k, c["object"], c["room"]) for k in ("added", "removed") for c in got[k]}
    assert rows == mine
    assert not latest_changes(make_flat())

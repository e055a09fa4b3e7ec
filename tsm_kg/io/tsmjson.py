"""``tsm.json`` read and write (FORMATS.md section 6), loss-free.

The file is a dict keyed by node id under ``nodes``, plus the ``edges``
list. Two optional top-level keys extend the contract without breaking it:
``name`` (the map's name, default ``"tsm"``) and ``map`` (the ROS map YAML
the topology was built on, relative to the file). A room may carry
``frame`` (``"map"`` or ``"sequence"``, default ``"map"``) and
``label_confidence`` (absent or null for a label a person gave).

A map that lives (FORMATS.md 10, ``tsm-kg update``) adds to each object
``status``, ``first_seen``, ``last_seen`` and ``sightings`` (a list of
``{"time", "room", "position"}``). They are written only for an object that
carries them, and read only where present, so a map without them reads and
writes exactly as before.

Floats are written with ``repr`` precision, so ``read(write(tsm)) == tsm``.
Every missing or mistyped field is a :class:`~tsm_kg.errors.FormatError`
that names the file, the node and the field.

Examples
--------
>>> from tsm_kg.model import TSM, TopoMap, Room
>>> tsm = TSM(TopoMap({"room_1": Room("room_1", "kitchen_1", (1.0, 2.0))}, {}))
>>> from_dict(to_dict(tsm)) == tsm
True
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

from tsm_kg.errors import FormatError
from tsm_kg.io.atomic import atomic_write
from tsm_kg.io.files import MAX_COORDINATE, MAX_JSON_BYTES, loads_json, read_text, shown
from tsm_kg.model import (CoordinateFrame, TSM, Behavior, Door, Edge, Relation, Room, SceneGraph, SceneObject, Sighting,
                          TopoMap)

# --------------------------------------------------------------------------- writing


def to_dict(tsm: TSM) -> dict[str, Any]:
    """Return the JSON-ready dict of ``tsm`` (FORMATS.md section 6)."""
    nodes: dict[str, Any] = {}
    for room in tsm.rooms.values():
        node: dict[str, Any] = {
            "type": "room",
            "label": room.label,
            "position": list(room.position),
            "frame": room.frame,
            "scene_graph": {
                "objects": [_object_dict(o) for o in room.scene_graph.objects],
                "relations": [
                    {"subject": r.subject, "predicate": r.predicate, "object": r.object, "score": r.score}
                    for r in room.scene_graph.relations
                ],
            },
        }
        if room.label_confidence is not None:
            node["label_confidence"] = room.label_confidence
        nodes[room.id] = node
    for door in tsm.doors.values():
        nodes[door.id] = {
            "type": "door",
            "position": list(door.position),
            "a": list(door.a),
            "b": list(door.b),
            "rooms": list(door.rooms),
            "points": {k: list(v) for k, v in door.points.items()},
        }
    out: dict[str, Any] = {"name": tsm.name}
    if tsm.map is not None:
        out["map"] = tsm.map
    out["nodes"] = nodes
    out["edges"] = [
        {"source": e.source, "target": e.target, "behavior": e.behavior.value, "distance": e.distance, "room": e.room}
        for e in tsm.edges
    ]
    return out


def _object_dict(o: SceneObject) -> dict[str, Any]:
    out = {
        "id": o.id,
        "label": o.label,
        "position": list(o.position),
        "sigma": list(o.sigma),
        "labels": [[name, score] for name, score in o.labels],
        "points": o.points,
    }
    if o.timed:
        out["status"] = o.status.value
        out["first_seen"] = o.first_seen
        out["last_seen"] = o.last_seen
        out["sightings"] = [{"time": s.time, "room": s.room, "position": list(s.position)} for s in o.sightings]
    return out


def dumps(tsm: TSM) -> str:
    """Return ``tsm`` as ``tsm.json`` text."""
    return json.dumps(to_dict(tsm), indent=1, allow_nan=False) + "\n"


def write(tsm: TSM, path: str | os.PathLike[str]) -> None:
    """Write ``tsm`` to ``path`` atomically."""
    atomic_write(path, dumps(tsm))


# --------------------------------------------------------------------------- reading


class _Ctx:
    """Where a value came from, for messages: ``tsm.json: nodes.room_1.position``."""

    __slots__ = ("source", "parent", "key")

    def __init__(self, source: str, parent: _Ctx | None = None, key: str | int | None = None) -> None:
        self.source = source
        self.parent = parent
        self.key = key

    @property
    def where(self) -> str:
        # built only for a message: a big file makes millions of contexts and fails at most once
        parts = []
        ctx: _Ctx | None = self
        while ctx is not None and ctx.key is not None:
            parts.append(ctx.key)
            ctx = ctx.parent
        out = ""
        for key in reversed(parts):
            out += f"[{key}]" if isinstance(key, int) else (f".{key}" if out else str(key))
        return out

    def at(self, key: str | int) -> _Ctx:
        return _Ctx(self.source, self, key)

    def fail(self, message: str) -> FormatError:
        return FormatError(f"{self.source}: {self.where or 'top level'}: {message}")

    def get(self, obj: dict[str, Any], key: str, *, optional: bool = False, default: Any = None) -> Any:
        if key not in obj:
            if optional:
                return default
            return self._raise_missing(key)
        return obj[key]

    def _raise_missing(self, key: str) -> Any:
        raise self.at(key).fail("missing field")


def _dict(ctx: _Ctx, value: Any) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ctx.fail(f"expected an object, got {_kind(value)}")
    return value


def _list(ctx: _Ctx, value: Any) -> list[Any]:
    if not isinstance(value, list):
        raise ctx.fail(f"expected a list, got {_kind(value)}")
    return value


def _str(ctx: _Ctx, value: Any) -> str:
    if not isinstance(value, str):
        raise ctx.fail(f"expected a string, got {_kind(value)}")
    return value


def _num(ctx: _Ctx, value: Any, *, bounded: bool = True) -> float:
    """A finite number; ``bounded`` (positions, sizes, distances) also at most MAX_COORDINATE in size.

    Times (FORMATS.md 10) are seconds since 1970, past 1e9: the model checks their own range.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ctx.fail(f"expected a number, got {_kind(value)}")
    if not math.isfinite(value):
        raise ctx.fail(f"expected a finite number, got {value!r}")
    if bounded and abs(value) > MAX_COORDINATE:
        # positions, sizes and distances of a building; past it squares and sums could overflow
        raise ctx.fail(f"{value!r} is beyond the limit of {MAX_COORDINATE:g} (docs/limits.md)")
    return float(value)


def _int(ctx: _Ctx, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ctx.fail(f"expected an integer, got {_kind(value)}")
    return value


def _vec(ctx: _Ctx, value: Any, n: int) -> tuple[float, ...]:
    items = _list(ctx, value)
    if len(items) != n:
        raise ctx.fail(f"expected {n} numbers, got {len(items)}")
    return tuple(_num(ctx.at(i), v) for i, v in enumerate(items))


def _kind(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, dict):
        return "an empty object {}" if not value else f"an object of {len(value)} key(s)"
    if isinstance(value, list):
        return "an empty list []" if not value else f"a list of {len(value)} item(s)"
    return f"{type(value).__name__} {json.dumps(value[:40] if isinstance(value, str) else value)[:40]}"


def _wrap(ctx: _Ctx, build: Any, *args: Any, **kwargs: Any) -> Any:
    """Call a model constructor, re-raising its validation error with the location."""
    try:
        return build(*args, **kwargs)
    except FormatError as exc:
        raise ctx.fail(str(exc)) from None


def from_dict(data: Any, source: str = "tsm.json") -> TSM:
    """Build a :class:`TSM` from the parsed JSON of a ``tsm.json`` file."""
    top = _Ctx(source)
    data = _dict(top, data)
    nodes_ctx = top.at("nodes")
    nodes = _dict(nodes_ctx, top.get(data, "nodes"))
    rooms: dict[str, Room] = {}
    doors: dict[str, Door] = {}
    for node_id, raw in nodes.items():
        ctx = nodes_ctx.at(node_id)
        raw = _dict(ctx, raw)
        kind = _str(ctx.at("type"), ctx.get(raw, "type"))
        if kind == "room":
            rooms[node_id] = _room(ctx, node_id, raw)
        elif kind == "door":
            doors[node_id] = _door(ctx, node_id, raw)
        else:
            raise ctx.at("type").fail(f"expected 'room' or 'door', got {shown(kind)}")
    edges_ctx = top.at("edges")
    edges = tuple(_edge(edges_ctx.at(i), e) for i, e in enumerate(_list(edges_ctx, top.get(data, "edges"))))
    name = _str(top.at("name"), top.get(data, "name", optional=True, default="tsm"))
    map_path = top.get(data, "map", optional=True)
    if map_path is not None:
        map_path = _str(top.at("map"), map_path)
    topo = _wrap(top, TopoMap, rooms, doors, edges)
    return _wrap(top, TSM, topo, name=name, map=map_path)


def _room(ctx: _Ctx, node_id: str, raw: dict[str, Any]) -> Room:
    sg_ctx = ctx.at("scene_graph")
    sg = _dict(sg_ctx, ctx.get(raw, "scene_graph"))
    objs_ctx = sg_ctx.at("objects")
    objects = tuple(_object(objs_ctx.at(i), o) for i, o in enumerate(_list(objs_ctx, sg_ctx.get(sg, "objects"))))
    rels_ctx = sg_ctx.at("relations")
    relations = tuple(
        _relation(rels_ctx.at(i), r) for i, r in enumerate(_list(rels_ctx, sg_ctx.get(sg, "relations")))
    )
    conf = ctx.get(raw, "label_confidence", optional=True)
    return _wrap(
        ctx,
        Room,
        id=node_id,
        label=_str(ctx.at("label"), ctx.get(raw, "label")),
        position=_vec(ctx.at("position"), ctx.get(raw, "position"), 2),
        scene_graph=_wrap(sg_ctx, SceneGraph, objects, relations),
        frame=_str(ctx.at("frame"), ctx.get(raw, "frame", optional=True, default=CoordinateFrame.MAP)),
        label_confidence=None if conf is None else _num(ctx.at("label_confidence"), conf),
    )


def _object(ctx: _Ctx, raw: Any) -> SceneObject:
    raw = _dict(ctx, raw)
    labels_ctx = ctx.at("labels")
    labels = []
    for i, pair in enumerate(_list(labels_ctx, ctx.get(raw, "labels"))):
        pctx = labels_ctx.at(i)
        pair = _list(pctx, pair)
        if len(pair) != 2:
            raise pctx.fail("expected [label, score]")
        labels.append((_str(pctx.at(0), pair[0]), _num(pctx.at(1), pair[1])))
    return _wrap(
        ctx,
        SceneObject,
        id=_str(ctx.at("id"), ctx.get(raw, "id")),
        label=_str(ctx.at("label"), ctx.get(raw, "label")),
        position=_vec(ctx.at("position"), ctx.get(raw, "position"), 3),
        sigma=_vec(ctx.at("sigma"), ctx.get(raw, "sigma"), 3),
        labels=tuple(labels),
        points=_int(ctx.at("points"), ctx.get(raw, "points")),
        **_time_fields(ctx, raw),
    )


def _time_fields(ctx: _Ctx, raw: dict[str, Any]) -> dict[str, Any]:
    """The optional FORMATS.md 10 fields of an object, as keyword arguments of :class:`SceneObject`."""
    out: dict[str, Any] = {}
    if "status" in raw:
        out["status"] = _str(ctx.at("status"), raw["status"])
    for key in ("first_seen", "last_seen"):
        if key in raw:
            out[key] = _num(ctx.at(key), raw[key], bounded=False)
    if "sightings" in raw:
        s_ctx = ctx.at("sightings")
        sightings = []
        for i, item in enumerate(_list(s_ctx, raw["sightings"])):
            ictx = s_ctx.at(i)
            item = _dict(ictx, item)
            sightings.append(_wrap(
                ictx, Sighting,
                time=_num(ictx.at("time"), ictx.get(item, "time"), bounded=False),
                room=_str(ictx.at("room"), ictx.get(item, "room")),
                position=_vec(ictx.at("position"), ictx.get(item, "position"), 3),
            ))
        out["sightings"] = tuple(sightings)
    return out


def _relation(ctx: _Ctx, raw: Any) -> Relation:
    raw = _dict(ctx, raw)
    return _wrap(
        ctx,
        Relation,
        subject=_str(ctx.at("subject"), ctx.get(raw, "subject")),
        predicate=_str(ctx.at("predicate"), ctx.get(raw, "predicate")),
        object=_str(ctx.at("object"), ctx.get(raw, "object")),
        score=_num(ctx.at("score"), ctx.get(raw, "score")),
    )


def _door(ctx: _Ctx, node_id: str, raw: dict[str, Any]) -> Door:
    rooms_ctx = ctx.at("rooms")
    rooms = _list(rooms_ctx, ctx.get(raw, "rooms"))
    if len(rooms) != 2:
        raise rooms_ctx.fail(f"expected two room ids, got {len(rooms)}")
    points_ctx = ctx.at("points")
    points = {
        _str(points_ctx, k): _vec(points_ctx.at(k), v, 2)
        for k, v in _dict(points_ctx, ctx.get(raw, "points")).items()
    }
    return _wrap(
        ctx,
        Door,
        id=node_id,
        position=_vec(ctx.at("position"), ctx.get(raw, "position"), 2),
        a=_vec(ctx.at("a"), ctx.get(raw, "a"), 2),
        b=_vec(ctx.at("b"), ctx.get(raw, "b"), 2),
        rooms=(_str(rooms_ctx.at(0), rooms[0]), _str(rooms_ctx.at(1), rooms[1])),
        points=points,
    )


def _edge(ctx: _Ctx, raw: Any) -> Edge:
    raw = _dict(ctx, raw)
    behavior = _str(ctx.at("behavior"), ctx.get(raw, "behavior"))
    if behavior not in Behavior.__members__:
        raise ctx.at("behavior").fail(f"expected ER, LR or CR, got {shown(behavior)}")
    return _wrap(
        ctx,
        Edge,
        source=_str(ctx.at("source"), ctx.get(raw, "source")),
        target=_str(ctx.at("target"), ctx.get(raw, "target")),
        behavior=Behavior(behavior),
        distance=_num(ctx.at("distance"), ctx.get(raw, "distance")),
        room=_str(ctx.at("room"), ctx.get(raw, "room")),
    )


def loads(text: str | bytes, source: str = "tsm.json") -> TSM:
    """Parse ``tsm.json`` text (nesting deeper than 100 levels is an error, see :mod:`tsm_kg.io.files`)."""
    return from_dict(loads_json(text, source), source)


def read(path: str | os.PathLike[str]) -> TSM:
    """Read a ``tsm.json`` file; raise :class:`FormatError` naming the file and field on any fault."""
    p = Path(path)
    return loads(read_text(p, "tsm.json", limit=MAX_JSON_BYTES, missing="cannot read: no such file"), str(p))

"""RDF -> TSM: read the triples :mod:`tsm_kg.io.rdf.emit` writes back into an equal :class:`~tsm_kg.model.TSM`.

The reader works on plain triples indexed by subject, so it accepts any of
the export formats, a pyoxigraph store, or a list of triples. Triples the
reasoner inferred may be present (an exported TriG with both graphs, or a
store's union): only asserted facts are read, and where inference adds
values (``tsm:locatedIn`` of an object) the one that names a room of the map
is taken. Order is read from ``tsm:index`` and ``tsm:rank``, so the result
equals the TSM that was written, field for field.

Every missing, duplicated or mistyped value is a
:class:`~tsm_kg.errors.FormatError` naming the source, the resource and the
property.

Examples
--------
>>> from tsm_kg.model import TSM, TopoMap, Room
>>> from tsm_kg.io.rdf.emit import serialize
>>> tsm = TSM(TopoMap({"room_1": Room("room_1", "kitchen_1", (1.0, 2.0))}, {}), name="demo")
>>> loads(serialize(tsm, "ttl"), "ttl") == tsm
True
"""

from __future__ import annotations

import os
from collections import defaultdict
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from pyoxigraph import BlankNode, Literal, NamedNode, Quad, Store, Triple, parse

from tsm_kg.errors import FormatError
from tsm_kg.io.files import MAX_RDF_BYTES, read_bytes, shown
from tsm_kg.io.rdf import iris
from tsm_kg.io.rdf import formats
from tsm_kg.io.rdf.vocab import (BEHAVIORS, GRAPH_NS, RDF_TYPE, SOSA_HAS_FEATURE_OF_INTEREST, STATUSES, TSM, XSD_DECIMAL,
                                  XSD_DOUBLE, XSD_INTEGER, XSD_STRING)
from tsm_kg.model import TSM as TsmModel
from tsm_kg.model import Behavior, Door, Edge, Relation, Room, SceneGraph, SceneObject, Sighting, TopoMap

_BEHAVIOR_OF = {TSM[local].value: Behavior(code) for code, local in BEHAVIORS.items()}
_STATUS_OF = {TSM[local].value: value for value, local in STATUSES.items()}


class _Graph:
    """Triples indexed by subject, with typed getters whose errors name the resource and property."""

    def __init__(self, triples: Iterable[Triple], source: str) -> None:
        self.source = source
        self.by_subject: dict[Any, dict[str, list[Any]]] = defaultdict(lambda: defaultdict(list))
        for t in triples:
            objs = self.by_subject[t.subject][t.predicate.value]
            if t.object not in objs:
                objs.append(t.object)

    def fail(self, subject: Any, message: str) -> FormatError:
        return FormatError(f"{self.source}: {_show(subject)}: {message}")

    def values(self, subject: Any, prop: NamedNode) -> list[Any]:
        return self.by_subject.get(subject, {}).get(prop.value, [])

    def one(self, subject: Any, prop: NamedNode, *, optional: bool = False) -> Any:
        vals = self.values(subject, prop)
        if not vals:
            if optional:
                return None
            raise self.fail(subject, f"missing {_curie(prop)}")
        if len(vals) > 1:
            raise self.fail(subject, f"{_curie(prop)} has {len(vals)} values {sorted(_show(v) for v in vals)}")
        return vals[0]

    def node(self, subject: Any, prop: NamedNode) -> NamedNode:
        value = self.one(subject, prop)
        if not isinstance(value, NamedNode):
            raise self.fail(subject, f"{_curie(prop)} must be an IRI, got {_term_kind(value)} {_show(value)}")
        return value

    def string(self, subject: Any, prop: NamedNode, *, optional: bool = False) -> str | None:
        value = self.one(subject, prop, optional=optional)
        if value is None:
            return None
        if not isinstance(value, Literal) or value.datatype != XSD_STRING:
            raise self.fail(subject, f"{_curie(prop)} must be a string literal, got {_show(value)}")
        return value.value

    def number(self, subject: Any, prop: NamedNode, *, optional: bool = False) -> float | None:
        value = self.one(subject, prop, optional=optional)
        if value is None:
            return None
        if not isinstance(value, Literal) or value.datatype not in (XSD_DOUBLE, XSD_DECIMAL, XSD_INTEGER):
            raise self.fail(subject, f"{_curie(prop)} must be a number, got {_show(value)}")
        try:
            return float(value.value)
        except ValueError:
            raise self.fail(subject, f"{_curie(prop)} {shown(value.value)} is not a number") from None

    def integer(self, subject: Any, prop: NamedNode) -> int:
        value = self.one(subject, prop)
        if not isinstance(value, Literal) or value.datatype != XSD_INTEGER:
            raise self.fail(subject, f"{_curie(prop)} must be an xsd:integer, got {_show(value)}")
        try:
            return int(value.value)
        except ValueError:
            raise self.fail(subject, f"{_curie(prop)} {shown(value.value)} is not an integer") from None

    def nodes(self, subject: Any, prop: NamedNode) -> list[NamedNode]:
        """Every value of ``prop``, each of which must be an IRI (a literal, blank node or quoted triple names the triple)."""
        values = self.values(subject, prop)
        for v in values:
            if not isinstance(v, NamedNode):
                raise FormatError(f"{self.source}: triple {_show(subject)} {_curie(prop)} {_show(v)}: "
                                  f"the object must be an IRI, got {_term_kind(v)}")
        return values

    def ordered(self, subject: Any, prop: NamedNode, key: NamedNode = TSM.index) -> list[NamedNode]:
        items = self.nodes(subject, prop)
        keyed = sorted(((self.integer(v, key), v.value, v) for v in items), key=lambda t: t[:2])
        return [v for _, _, v in keyed]

    def subjects_of_type(self, cls: NamedNode) -> list[Any]:
        return [s for s, props in self.by_subject.items() if cls in props.get(RDF_TYPE.value, [])]


def _curie(term: NamedNode) -> str:
    value = term.value
    return "tsm:" + value[len(TSM.base):] if value.startswith(TSM.base) else f"<{value}>"


def _show(term: Any) -> str:
    text = f"<{term.value}>" if isinstance(term, NamedNode) else str(term)
    return text if len(text) <= 120 else text[:117] + "..."


def _term_kind(term: Any) -> str:
    if isinstance(term, Literal):
        return "a literal"
    if isinstance(term, BlankNode):
        return "a blank node"
    if isinstance(term, Triple):
        return "a quoted triple"
    return type(term).__name__


# --------------------------------------------------------------------------- entry points


def from_triples(triples: Iterable[Triple], name: str | None = None, source: str = "RDF") -> TsmModel:
    """Read the TSM named ``name`` (or the only map) from triples."""
    g = _Graph(triples, source)
    maps = g.subjects_of_type(TSM.Map)
    found = {g.string(m, TSM.name): m for m in maps}
    if not found:
        raise FormatError(f"{source}: no tsm:Map in the RDF (is it a TSM?)")
    if name is None:
        if len(found) > 1:
            raise FormatError(f"{source}: holds {len(found)} maps {shown(sorted(found), 200)}; name one")
        name = next(iter(found))
    elif name not in found:
        raise FormatError(f"{source}: no map named {shown(name)} (maps: {shown(sorted(found), 200)})")
    return _read_map(g, found[name], name)


def from_quads(quads: Iterable[Quad], name: str | None = None, source: str = "RDF") -> TsmModel:
    """Read a TSM from quads, skipping the inferred graphs."""
    return from_triples((q.triple for q in quads if not _is_inferred_graph(q.graph_name)), name, source)


def from_store(store: Store, name: str, source: str = "store") -> TsmModel:
    """Read map ``name`` from its asserted named graph in a pyoxigraph store."""
    graph = iris.graph_iri(name)
    return from_triples((q.triple for q in store.quads_for_pattern(None, None, None, graph)), name, source)


def loads(data: bytes | str, fmt: str, name: str | None = None, source: str = "RDF") -> TsmModel:
    """Parse RDF text or bytes in export format ``fmt`` (``ttl``, ``nt``, ``jsonld``, ``trig``, ``nq``)."""
    rdf_format = formats.by_name(fmt).rdf_format
    if isinstance(data, str):
        data = data.encode("utf-8")
    try:
        quads = list(parse(data, format=rdf_format))
    except SyntaxError as exc:
        raise FormatError(f"{source}: not valid {fmt}: {exc}") from None
    return from_quads(quads, name, source)


def read(path: str | os.PathLike[str], name: str | None = None, fmt: str | None = None) -> TsmModel:
    """Read a TSM from an RDF file; the format comes from the extension unless ``fmt`` is given."""
    p = Path(path)
    if fmt is None:
        info = formats.by_suffix(p.suffix)
        if info is None:
            raise FormatError(f"{p}: unknown RDF file extension {p.suffix!r}; expected one of {sorted(formats.suffixes())}")
        fmt = info.name
    data = read_bytes(p, f"{fmt} file", limit=MAX_RDF_BYTES, missing="cannot read: no such file")
    return loads(data, fmt, name, str(p))


def _is_inferred_graph(graph: Any) -> bool:
    return isinstance(graph, NamedNode) and graph.value.startswith(GRAPH_NS) and graph.value.endswith("/inferred")


# --------------------------------------------------------------------------- the map


def _read_map(g: _Graph, m: NamedNode, name: str) -> TsmModel:
    map_file = g.string(m, TSM.mapFile, optional=True)
    prefix = iris.map_prefix(name)
    for prop in (TSM.hasRoom, TSM.hasDoor):
        for node in g.nodes(m, prop):
            _id(g, node, name)
    g.nodes(m, TSM.hasEdge)
    room_nodes = g.ordered(m, TSM.hasRoom)
    room_ids = {r: _id(g, r, name) for r in room_nodes}
    objects_of: dict[NamedNode, list[NamedNode]] = defaultdict(list)
    room_set = set(room_nodes)
    for s in g.subjects_of_type(TSM.SceneObject):
        if not (isinstance(s, NamedNode) and s.value.startswith(prefix)):
            continue  # another map's object
        homes = [v for v in g.values(s, TSM.locatedIn) if v in room_set]
        if len(homes) != 1:
            raise g.fail(s, f"tsm:locatedIn must name exactly one room of map {name!r}, names {len(homes)}")
        objects_of[homes[0]].append(s)
    relations_of: dict[NamedNode, list[Any]] = defaultdict(list)
    for s in g.subjects_of_type(TSM.Relation):
        if not (isinstance(s, NamedNode) and s.value.startswith(prefix)):
            continue
        home = g.node(s, TSM.room)
        if home not in room_set:
            raise g.fail(s, f"tsm:room {_show(home)} is not a room of map {name!r}")
        relations_of[home].append(s)
    sightings_of = _sightings(g, prefix, name)

    rooms: dict[str, Room] = {}
    for r in room_nodes:
        rid = room_ids[r]
        objs = sorted(objects_of.get(r, []), key=lambda o: (g.integer(o, TSM.index), o.value))
        rels = sorted(relations_of.get(r, []), key=lambda x: (g.integer(x, TSM.index), _show(x)))
        sg = _model(g, r, SceneGraph, tuple(_object(g, o, name, sightings_of.get(o, ())) for o in objs),
                    tuple(_relation(g, x, name) for x in rels))
        conf = g.number(r, TSM.labelConfidence, optional=True)
        rooms[rid] = _model(
            g, r, Room,
            id=rid,
            label=g.string(r, TSM.label),
            position=(g.number(r, TSM.x), g.number(r, TSM.y)),
            scene_graph=sg,
            frame=g.string(r, TSM.frame),
            label_confidence=conf,
        )
    doors: dict[str, Door] = {}
    for d in g.ordered(m, TSM.hasDoor):
        door = _door(g, d, name)
        doors[door.id] = door
    edges = tuple(_edge(g, e, name) for e in g.ordered(m, TSM.hasEdge))
    topo = _model(g, m, TopoMap, rooms, doors, edges)
    return _model(g, m, TsmModel, topo, name=name, map=map_file)


def _id(g: _Graph, node: NamedNode, name: str) -> str:
    try:
        return iris.id_of(node, name)
    except FormatError as exc:
        raise FormatError(f"{g.source}: {exc}") from None


def _model(g: _Graph, subject: Any, build: Any, *args: Any, **kwargs: Any) -> Any:
    try:
        return build(*args, **kwargs)
    except FormatError as exc:
        raise g.fail(subject, str(exc)) from None


def _object(g: _Graph, o: NamedNode, name: str, sightings: tuple[Sighting, ...] = ()) -> SceneObject:
    hyps = g.ordered(o, TSM.hasLabelHypothesis, key=TSM.rank)
    timed: dict[str, Any] = {}
    status = g.one(o, TSM.status, optional=True)
    if status is not None:
        if status not in (TSM.Present, TSM.Moved, TSM.Absent):
            raise g.fail(o, f"tsm:status {_show(status)} is not tsm:Present, tsm:Moved or tsm:Absent")
        timed["status"] = _STATUS_OF[status.value]
    for key, prop in (("first_seen", TSM.firstSeen), ("last_seen", TSM.lastSeen)):
        value = g.number(o, prop, optional=True)
        if value is not None:
            timed[key] = value
    return _model(
        g, o, SceneObject,
        id=_id(g, o, name),
        label=g.string(o, TSM.label),
        position=(g.number(o, TSM.x), g.number(o, TSM.y), g.number(o, TSM.z)),
        sigma=(g.number(o, TSM.sigmaX), g.number(o, TSM.sigmaY), g.number(o, TSM.sigmaZ)),
        labels=tuple((g.string(h, TSM.label), g.number(h, TSM.score)) for h in hyps),
        points=g.integer(o, TSM.pointCount),
        sightings=sightings,
        **timed,
    )


def _sightings(g: _Graph, prefix: str, name: str) -> dict[NamedNode, tuple[Sighting, ...]]:
    """Each object's sightings (FORMATS.md 10), in ``tsm:index`` order, keyed by the object's IRI."""
    found: dict[NamedNode, list[tuple[int, str, Sighting]]] = defaultdict(list)
    for s in g.subjects_of_type(TSM.Sighting):
        if not (isinstance(s, NamedNode) and s.value.startswith(prefix)):
            continue
        of = g.node(s, SOSA_HAS_FEATURE_OF_INTEREST)
        sighting = _model(
            g, s, Sighting,
            time=g.number(s, TSM.time),
            room=_id(g, g.node(s, TSM.room), name),
            position=(g.number(s, TSM.x), g.number(s, TSM.y), g.number(s, TSM.z)),
        )
        found[of].append((g.integer(s, TSM.index), s.value, sighting))
    return {o: tuple(x for _, _, x in sorted(items, key=lambda t: t[:2])) for o, items in found.items()}


def _relation(g: _Graph, x: Any, name: str) -> Relation:
    return Relation(
        subject=_id(g, g.node(x, TSM.subject), name),
        predicate=g.string(x, TSM.predicateName),
        object=_id(g, g.node(x, TSM.object), name),
        score=g.number(x, TSM.score),
    )


def _point(g: _Graph, p: Any) -> tuple[float, float]:
    return (g.number(p, TSM.x), g.number(p, TSM.y))


def _door(g: _Graph, d: NamedNode, name: str) -> Door:
    points = {g.string(p, TSM.pointLabel): _point(g, p) for p in g.ordered(d, TSM.hasDoorPoint)}
    return _model(
        g, d, Door,
        id=_id(g, d, name),
        position=_point(g, d),
        a=_point(g, g.node(d, TSM.jambA)),
        b=_point(g, g.node(d, TSM.jambB)),
        rooms=(_id(g, g.node(d, TSM.firstRoom), name), _id(g, g.node(d, TSM.secondRoom), name)),
        points=points,
    )


def _edge(g: _Graph, e: NamedNode, name: str) -> Edge:
    behavior = g.node(e, TSM.behavior)
    if behavior.value not in _BEHAVIOR_OF:
        raise g.fail(e, f"tsm:behavior {_show(behavior)} is not tsm:EnterRoom, tsm:LeaveRoom or tsm:CrossRoom")
    return _model(
        g, e, Edge,
        source=_id(g, g.node(e, TSM.source), name),
        target=_id(g, g.node(e, TSM.target), name),
        behavior=_BEHAVIOR_OF[behavior.value],
        distance=g.number(e, TSM.distance),
        room=_id(g, g.node(e, TSM.room), name),
    )

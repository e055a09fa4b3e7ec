"""TSM -> RDF: every field of ``tsm.json`` (FORMATS.md 6) as triples under the TSM ontology.

:func:`emit` gives the asserted quads of one map, all in the map's named
graph (:func:`tsm_kg.io.rdf.iris.graph_iri`); :func:`serialize` writes them as
Turtle, N-Triples, JSON-LD, TriG or N-Quads with pyoxigraph's serialisers
(no rdflib). :mod:`tsm_kg.io.rdf.parse` reads them back into an equal TSM.

What is written, per resource (IRIs as in :mod:`tsm_kg.io.rdf.iris`):

- the map: ``a tsm:Map``, ``tsm:name``, ``tsm:mapFile`` (when set) and
  ``tsm:hasRoom`` / ``tsm:hasDoor`` / ``tsm:hasEdge`` for its parts;
- a room: ``a tsm:Room`` and its category class (``tsm:Kitchen``, ...),
  ``tsm:label``, ``tsm:category``, ``tsm:x``, ``tsm:y``, ``tsm:frame``,
  ``tsm:labelConfidence`` (automatic labels only), ``tsm:index``;
- an object: ``a tsm:SceneObject``, ``tsm:label``, ``tsm:locatedIn`` its
  room, ``tsm:x/y/z``, ``tsm:sigmaX/Y/Z``, ``tsm:pointCount``,
  ``tsm:index``, and one ``tsm:LabelHypothesis`` per top-k label
  (``tsm:label``, ``tsm:score``, ``tsm:rank``);
- a timed object (FORMATS.md 10) also: ``tsm:status`` (``tsm:Present``,
  ``tsm:Moved``, ``tsm:Absent``), ``tsm:firstSeen``, ``tsm:lastSeen``
  (seconds) and per sighting a ``tsm:Sighting``, a SOSA observation whose
  feature of interest is the object (``sosa:hasFeatureOfInterest``, and
  ``tsm:hasSighting`` back), with ``sosa:resultTime`` (``xsd:dateTime``),
  ``tsm:time`` (the exact seconds), ``tsm:room``, ``tsm:x/y/z``,
  ``tsm:index`` and ``prov:wasDerivedFrom`` its ``tsm:Recording``; each
  recording (``tsm:time``) is listed once, and the map
  ``prov:wasDerivedFrom`` each;
- a relation: the direct triple ``subject tsm:on object`` (or the
  property of its predicate name, ``tsm:relatedTo`` when there is none) and
  a reified ``tsm:Relation`` with ``tsm:subject``, ``tsm:object``,
  ``tsm:predicateName``, ``tsm:score``, ``tsm:room`` and ``tsm:index``;
- a door: ``a tsm:Door``, ``tsm:x``, ``tsm:y``, ``tsm:jambA`` /
  ``tsm:jambB`` points, ``tsm:firstRoom`` / ``tsm:secondRoom``, one
  ``tsm:DoorPoint`` per point of its group, ``tsm:index``;
- an edge: ``a tsm:NavigationEdge``, ``tsm:source``, ``tsm:target``,
  ``tsm:behavior`` (``tsm:EnterRoom`` ...), ``tsm:distance``, ``tsm:room``,
  ``tsm:index``.

Floats are ``xsd:double`` literals with the shortest digits that read back
bit for bit, in the canonical form the store itself writes (:func:`double`).

Examples
--------
>>> from tsm_kg.model import TSM, TopoMap, Room
>>> tsm = TSM(TopoMap({"room_1": Room("room_1", "kitchen_1", (1.0, 2.0))}, {}), name="demo")
>>> print(serialize(tsm, "nt").decode().splitlines()[0])
<https://w3id.org/tsm-kg/data/demo> <http://www.w3.org/1999/02/22-rdf-syntax-ns#type> <https://w3id.org/tsm-kg/ontology#Map> .
"""

from __future__ import annotations

from collections import Counter
from decimal import Decimal
from functools import lru_cache
from collections.abc import Iterable, Iterator
from typing import Any

from pyoxigraph import Literal, Quad, RdfFormat, Triple
from pyoxigraph import parse as _ox_parse
from pyoxigraph import serialize as _ox_serialize

from tsm_kg.io.rdf import formats, iris
from tsm_kg.io.rdf.vocab import (BEHAVIORS, PREFIXES, PROV_WAS_DERIVED_FROM, RDF_TYPE, RDFS_LABEL,
                                  SOSA_HAS_FEATURE_OF_INTEREST, SOSA_RESULT_TIME, STATUSES, TSM, XSD_DATETIME,
                                  XSD_DOUBLE, property_for, room_class)
from tsm_kg.model import TSM as TsmModel
from tsm_kg.model import Door, Room, SceneObject



def double(value: float) -> Literal:
    """An ``xsd:double`` literal in the lexical form Oxigraph stores (exact round trip).

    The digits are Python's shortest round-trip ``repr``, written without an
    exponent and without a trailing ``.0``, which is how the store writes
    doubles back (``2.0`` -> ``"2"``, ``1e20`` -> ``"100000000000000000000"``).
    Emitting that form means a triple reads back from the store equal to the
    one emitted, so asserted and inferred triples compare exactly.

    >>> double(2.0).value, double(0.1 + 0.2).value, double(-0.0).value, double(1e-7).value
    ('2', '0.30000000000000004', '-0', '0.0000001')
    """
    return Literal(_lexical(repr(float(value))), datatype=XSD_DOUBLE)


@lru_cache(maxsize=65536)
def _lexical(shortest: str) -> str:
    # keyed by the repr, not the float: 0.0 == -0.0 would share a cache entry
    if "e" not in shortest and "n" not in shortest:
        # repr's digits without an exponent are already plain decimal: only a ".0" tail goes
        return shortest[:-2] if shortest.endswith(".0") else shortest
    text = format(Decimal(shortest), "f")
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    return text


def emit(tsm: TsmModel) -> list[Quad]:
    """Return the asserted quads of ``tsm``, all in the named graph of its map."""
    return list(_ox_parse(nquads(tsm), format=RdfFormat.N_QUADS))


def triples(tsm: TsmModel) -> list[Triple]:
    """Return the asserted triples of ``tsm`` (the content of :func:`emit` without the graph)."""
    return [q.triple for q in _ox_parse(ntriples(tsm), format=RdfFormat.N_TRIPLES)]


def default_graph_quads(tsm: TsmModel) -> list[Quad]:
    """The asserted triples of ``tsm`` as quads of the default graph (for a scratch store)."""
    return list(_ox_parse(ntriples(tsm), format=RdfFormat.N_TRIPLES))


def emit_pair(tsm: TsmModel) -> tuple[list[Quad], list[Quad]]:
    """The asserted quads in the map's graph and the same triples in the default graph."""
    return emit(tsm), default_graph_quads(tsm)


def ntriples(tsm: TsmModel) -> bytes:
    """The asserted triples of ``tsm`` as N-Triples bytes, one line each, in emission order.

    This is the one place the triples are made: :func:`emit` and
    :func:`triples` parse these bytes (in Rust), and
    :meth:`tsm_kg.kg.store.TsmStore.add` bulk-loads them, so a large map
    costs one formatted string per triple in Python and no term objects.
    """
    return "".join(_blocks(tsm)).encode("utf-8")


def nquads(tsm: TsmModel) -> bytes:
    """The asserted quads of ``tsm`` (its map's named graph) as N-Quads bytes."""
    # a line ends in " .\n" only there: a literal's own newlines are escaped as \n
    return ntriples(tsm).replace(b" .\n", f" {iris.graph_iri(tsm.name)} .\n".encode("utf-8"))


# Terms are written in their N-Triples form. IRIs need no escaping: ids match
# ID_PATTERN and every free-text part of an IRI is percent-encoded by iris;
# plain literals are escaped by pyoxigraph itself (str of a Literal).
_T = {local: str(TSM[local]) for local in (
    "Map", "name", "mapFile", "hasRoom", "hasDoor", "hasEdge", "Room", "label", "category", "x", "y", "z",
    "frame", "labelConfidence", "index", "relatedTo", "Relation", "subject", "object", "predicateName", "score",
    "room", "SceneObject", "locatedIn", "sigmaX", "sigmaY", "sigmaZ", "pointCount", "hasLabelHypothesis",
    "LabelHypothesis", "rank", "Door", "jambA", "jambB", "Point", "firstRoom", "secondRoom", "hasDoorPoint",
    "DoorPoint", "pointLabel", "NavigationEdge", "source", "target", "behavior", "distance", "status", "firstSeen",
    "lastSeen", "hasSighting", "Sighting", "time", "Recording")}
_STATUS = {value: str(TSM[local]) for value, local in STATUSES.items()}
_FOI = str(SOSA_HAS_FEATURE_OF_INTEREST)
_RESULT_TIME = str(SOSA_RESULT_TIME)
_DERIVED = str(PROV_WAS_DERIVED_FROM)
_DATETIME_TAIL = f'"^^{XSD_DATETIME}'
_TYPE = str(RDF_TYPE)
_RDFS_LABEL = str(RDFS_LABEL)
_DOUBLE_TAIL = f'"^^{XSD_DOUBLE}'
_INTEGER_TAIL = '"^^<http://www.w3.org/2001/XMLSchema#integer>'


@lru_cache(maxsize=65536)
def _lit(text: str) -> str:
    return str(Literal(text))


def _dbl(value: float) -> str:
    return f'"{_lexical(repr(float(value)))}{_DOUBLE_TAIL}'


def _int(value: int) -> str:
    return f'"{int(value)}{_INTEGER_TAIL}'


def date_time(seconds: float) -> str:
    """Seconds since 1970 as an ``xsd:dateTime`` lexical form in UTC, to the millisecond.

    Milliseconds, no trailing zeros: HermiT rejects longer fractions
    (``tsm:time`` keeps the exact seconds).

    >>> date_time(1734300000.0), date_time(0.25), date_time(0.0004)
    ('2024-12-15T22:00:00Z', '1970-01-01T00:00:00.25Z', '1970-01-01T00:00:00Z')
    """
    from datetime import datetime, timedelta

    whole, ms = divmod(round(seconds * 1000), 1000)
    when = datetime(1970, 1, 1) + timedelta(seconds=whole)
    fraction = f".{ms:03d}".rstrip("0") if ms else ""
    return when.strftime("%Y-%m-%dT%H:%M:%S") + fraction + "Z"


@lru_cache(maxsize=4096)
def _property_term(predicate: str) -> str:
    return str(property_for(predicate) or TSM.relatedTo)


@lru_cache(maxsize=256)
def _room_class_term(category: str) -> str | None:
    cls = room_class(category)
    return None if cls is None else str(cls)


def _blocks(tsm: TsmModel) -> Iterator[str]:
    """N-Triples text of ``tsm`` in pieces of one or more whole lines."""
    for item in _lines(tsm):
        yield item
        yield " .\n"


def _lines(tsm: TsmModel) -> Iterator[str]:
    """The triples in order, each item one N-Triples line (or several) without the last line's " .\n"."""
    T = _T
    name = tsm.name
    prefix = "<" + iris.map_prefix(name)
    m = str(iris.map_iri(name))
    yield f"{m} {_TYPE} {T['Map']}"
    yield f"{m} {T['name']} {_lit(name)}"
    yield f"{m} {_RDFS_LABEL} {_lit(name)}"
    if tsm.map is not None:
        yield f"{m} {T['mapFile']} {_lit(tsm.map)}"
    for i, room in enumerate(tsm.rooms.values()):
        r = f"{prefix}{room.id}>"
        yield f"{m} {T['hasRoom']} {r}"
        yield from _room(prefix, r, room, i)
    for i, door in enumerate(tsm.doors.values()):
        d = f"{prefix}{door.id}>"
        yield f"{m} {T['hasDoor']} {d}"
        yield from _door(name, prefix, d, door, i)
    seen: Counter[tuple[str, str, str, str]] = Counter()
    for i, edge in enumerate(tsm.edges):
        key = (edge.source, edge.behavior.value, edge.target, edge.room)
        seen[key] += 1
        e = str(iris.edge_iri(name, *key, n=seen[key]))
        yield f"{m} {T['hasEdge']} {e}"
        yield f"{e} {_TYPE} {T['NavigationEdge']}"
        yield f"{e} {T['source']} {prefix}{edge.source}>"
        yield f"{e} {T['target']} {prefix}{edge.target}>"
        yield f"{e} {T['behavior']} {TSM[BEHAVIORS[edge.behavior.value]]}"
        yield f"{e} {T['distance']} {_dbl(edge.distance)}"
        yield f"{e} {T['room']} {prefix}{edge.room}>"
        yield f"{e} {T['index']} {_int(i)}"
    yield from _recordings(tsm, m)


def _recordings(tsm: TsmModel, m: str) -> Iterator[str]:
    """The map's recordings (one per sighting time), each derived into the map."""
    T = _T
    times = {s.time for room in tsm.rooms.values() for obj in room.scene_graph.objects for s in obj.sightings}
    for t in sorted(times):
        rec = str(iris.recording_iri(tsm.name, t))
        yield f"{m} {_DERIVED} {rec}"
        yield f"{rec} {_TYPE} {T['Recording']}"
        yield f"{rec} {T['time']} {_dbl(t)}"


def room_ntriples(tsm: TsmModel, room_ids: Iterable[str]) -> bytes:
    """The lines :func:`ntriples` writes for some rooms (their nodes, objects, histories, relations) and the recordings.

    Only these lines can differ between two versions of a map whose rooms
    (in the same order), doors, edges, name and map file agree except for
    the rooms named: comparing them is comparing the whole
    (:meth:`tsm_kg.kg.store.TsmStore.update`).
    """
    prefix = "<" + iris.map_prefix(tsm.name)
    m = str(iris.map_iri(tsm.name))
    wanted = set(room_ids)
    out = []
    for i, room in enumerate(tsm.rooms.values()):
        if room.id in wanted:
            out.extend(_room(prefix, f"{prefix}{room.id}>", room, i))
    out.extend(_recordings(tsm, m))
    return "".join(item + " .\n" for item in out).encode("utf-8")


def _room(prefix: str, r: str, room: Room, index: int) -> Iterator[str]:
    T = _T
    yield f"{r} {_TYPE} {T['Room']}"
    cls = _room_class_term(room.category)
    if cls is not None:
        yield f"{r} {_TYPE} {cls}"
    label = _lit(room.label)
    yield f"{r} {T['label']} {label}"
    yield f"{r} {_RDFS_LABEL} {label}"
    yield f"{r} {T['category']} {_lit(room.category)}"
    yield f"{r} {T['x']} {_dbl(room.position[0])}"
    yield f"{r} {T['y']} {_dbl(room.position[1])}"
    yield f"{r} {T['frame']} {_lit(room.frame)}"
    if room.label_confidence is not None:
        yield f"{r} {T['labelConfidence']} {_dbl(room.label_confidence)}"
    yield f"{r} {T['index']} {_int(index)}"
    for i, obj in enumerate(room.scene_graph.objects):
        yield from _object(prefix, r, obj, i)
        if obj.timed:
            yield from _history(prefix, obj)
    seen: Counter[tuple[str, str, str]] = Counter()
    for i, rel in enumerate(room.scene_graph.relations):
        key = (rel.subject, rel.predicate, rel.object)
        seen[key] += 1
        suffix = "" if seen[key] == 1 else f"/{seen[key]}"
        node = f"{prefix}{rel.subject}/rel/{iris._q(rel.predicate)}/{rel.object}{suffix}>"
        s, o = f"{prefix}{rel.subject}>", f"{prefix}{rel.object}>"
        yield (f"{s} {_property_term(rel.predicate)} {o} .\n"
               f"{node} {_TYPE} {T['Relation']} .\n"
               f"{node} {T['subject']} {s} .\n"
               f"{node} {T['object']} {o} .\n"
               f"{node} {T['predicateName']} {_lit(rel.predicate)} .\n"
               f"{node} {T['score']} {_dbl(rel.score)} .\n"
               f"{node} {T['room']} {r} .\n"
               f"{node} {T['index']} {_int(i)}")


def _object(prefix: str, r: str, obj: SceneObject, index: int) -> Iterator[str]:
    T = _T
    o = f"{prefix}{obj.id}>"
    label = _lit(obj.label)
    x, y, z = obj.position
    sx, sy, sz = obj.sigma
    # one string for the fixed part: most of a large map's triples are these
    yield (f"{o} {_TYPE} {T['SceneObject']} .\n"
           f"{o} {T['label']} {label} .\n"
           f"{o} {_RDFS_LABEL} {label} .\n"
           f"{o} {T['locatedIn']} {r} .\n"
           f"{o} {T['x']} {_dbl(x)} .\n"
           f"{o} {T['y']} {_dbl(y)} .\n"
           f"{o} {T['z']} {_dbl(z)} .\n"
           f"{o} {T['sigmaX']} {_dbl(sx)} .\n"
           f"{o} {T['sigmaY']} {_dbl(sy)} .\n"
           f"{o} {T['sigmaZ']} {_dbl(sz)} .\n"
           f"{o} {T['pointCount']} {_int(obj.points)} .\n"
           f"{o} {T['index']} {_int(index)}")
    for rank, (label_k, score) in enumerate(obj.labels, start=1):
        h = f"{prefix}{obj.id}/label/{rank}>"
        yield (f"{o} {T['hasLabelHypothesis']} {h} .\n"
               f"{h} {_TYPE} {T['LabelHypothesis']} .\n"
               f"{h} {T['label']} {_lit(label_k)} .\n"
               f"{h} {T['score']} {_dbl(score)} .\n"
               f"{h} {T['rank']} {_int(rank)}")


def _history(prefix: str, obj: SceneObject) -> Iterator[str]:
    """The FORMATS.md 10 fields of a timed object: status, first and last seen, one SOSA sighting each."""
    T = _T
    o = f"{prefix}{obj.id}>"
    yield (f"{o} {T['status']} {_STATUS[obj.status.value]} .\n"
           f"{o} {T['firstSeen']} {_dbl(obj.first_seen)} .\n"
           f"{o} {T['lastSeen']} {_dbl(obj.last_seen)}")
    for i, s in enumerate(obj.sightings):
        h = f"{prefix}{obj.id}/sighting/{i + 1}>"
        x, y, z = s.position
        yield (f"{o} {T['hasSighting']} {h} .\n"
               f"{h} {_TYPE} {T['Sighting']} .\n"
               f"{h} {_FOI} {o} .\n"
               f"{h} {_RESULT_TIME} \"{date_time(s.time)}{_DATETIME_TAIL} .\n"
               f"{h} {T['time']} {_dbl(s.time)} .\n"
               f"{h} {T['room']} {prefix}{s.room}> .\n"
               f"{h} {T['x']} {_dbl(x)} .\n"
               f"{h} {T['y']} {_dbl(y)} .\n"
               f"{h} {T['z']} {_dbl(z)} .\n"
               f"{h} {T['index']} {_int(i)} .\n"
               f"{h} {_DERIVED} {prefix}recording/{iris.time_key(s.time)}>")


def _door(name: str, prefix: str, d: str, door: Door, index: int) -> Iterator[str]:
    T = _T
    yield f"{d} {_TYPE} {T['Door']}"
    yield f"{d} {_RDFS_LABEL} {_lit(door.id)}"
    yield f"{d} {T['x']} {_dbl(door.position[0])}"
    yield f"{d} {T['y']} {_dbl(door.position[1])}"
    for which, prop, point in (("a", "jambA", door.a), ("b", "jambB", door.b)):
        j = f"{prefix}{door.id}/jamb/{which}>"
        yield f"{d} {T[prop]} {j}"
        yield f"{j} {_TYPE} {T['Point']}"
        yield f"{j} {T['x']} {_dbl(point[0])}"
        yield f"{j} {T['y']} {_dbl(point[1])}"
    yield f"{d} {T['firstRoom']} {prefix}{door.rooms[0]}>"
    yield f"{d} {T['secondRoom']} {prefix}{door.rooms[1]}>"
    yield f"{d} {T['index']} {_int(index)}"
    for i, (label, point) in enumerate(door.points.items()):
        p = str(iris.door_point_iri(name, door.id, label))
        yield f"{d} {T['hasDoorPoint']} {p}"
        yield f"{p} {_TYPE} {T['DoorPoint']}"
        yield f"{p} {T['pointLabel']} {_lit(label)}"
        yield f"{p} {T['x']} {_dbl(point[0])}"
        yield f"{p} {T['y']} {_dbl(point[1])}"
        yield f"{p} {T['index']} {_int(i)}"


# --------------------------------------------------------------------------- serialisation


def format_of(name: str) -> str:
    """Normalise an export format name (``"turtle"`` -> ``"ttl"``); :class:`FormatError` if unknown."""
    return formats.by_name(name).name


def prefixes_for(names: Iterable[str] = ()) -> dict[str, str]:
    """Serialiser prefixes: the standard ones plus ``map:`` for a single map's data IRIs."""
    out = dict(PREFIXES)
    names = list(names)
    if len(names) == 1:
        out["map"] = iris.map_prefix(names[0])
    return out


def serialize_quads(quads: Iterable[Quad], fmt: str, names: Iterable[str] = ()) -> bytes:
    """Serialise quads in export format ``fmt``; triple formats merge the graphs."""
    info = formats.by_name(fmt)
    rdf_format, has_graphs = info.rdf_format, info.has_graphs
    if rdf_format in (RdfFormat.TURTLE, RdfFormat.TRIG):
        quads = _grouped(quads)  # one block per subject reads better; order stays deterministic
    items: Iterable[Quad | Triple] = quads if has_graphs else _unique_triples(quads)
    prefixes = prefixes_for(names) if rdf_format in (RdfFormat.TURTLE, RdfFormat.TRIG) else None
    return _ox_serialize(items, format=rdf_format, prefixes=prefixes)


def _grouped(quads: Iterable[Quad]) -> list[Quad]:
    """Quads grouped by (graph, subject), groups in order of first appearance."""
    groups: dict[tuple[Any, Any], list[Quad]] = {}
    for q in quads:
        groups.setdefault((q.graph_name, q.subject), []).append(q)
    return [q for group in groups.values() for q in group]


def _unique_triples(quads: Iterable[Quad]) -> list[Triple]:
    seen: dict[Triple, None] = {}
    for q in quads:
        seen.setdefault(q.triple, None)
    return list(seen)


def serialize(tsm: TsmModel, fmt: str = "ttl") -> bytes:
    """Return the asserted triples of ``tsm`` as RDF bytes in ``fmt`` (``ttl``, ``nt``, ``jsonld``, ``trig`` or ``nq``).

    The reasoning rules' triples are not here: :func:`tsm_kg.kg.export.render`
    adds them (``inferred=True``).
    """
    return serialize_quads(emit(tsm), fmt, [tsm.name])

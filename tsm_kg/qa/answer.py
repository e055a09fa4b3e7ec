"""Intent -> answer: a route search on the topological map, or named SPARQL queries on the knowledge graph.

:class:`Answerer` holds what answering needs of one map (its place names,
object labels, route index and sentence-model vectors), built once; each
question then runs in a :class:`Session` of its own that logs the SPARQL
that ran and the readings it made ("I took 'kitchn' as kitchen_1").
:func:`ask` answers one question with a fresh answerer;
``KnowledgeMap.ask`` keeps one per map.

========================  ====================================================
intent                    how it is answered
========================  ====================================================
route, distance           :class:`~tsm_kg.topology.routes.RouteIndex`; no SPARQL
objects_on                ``objects_on_label``
objects_in                ``objects_in`` (``relation`` with ``tsm:in`` when
                          the words name an object, not a room)
relation                  ``relation`` (``near`` also asks ``next_to``,
                          ``under`` also ``below``); ``relation_of`` for "what
                          is the book on"; ``relations_between`` for "how is
                          the tv related to the tv stand"
where                     ``where``; for a purpose ``rooms_with`` of what serves it
rooms_with                ``rooms_with``
count                     ``count_objects``, ``count_rooms``; the seats around
                          a table by ``relation``
exists                    ``exists`` (ASK), ``count_rooms``
list_rooms                ``list_rooms``
describe                  ``describe_room``, ``describe_relations``, ``adjacent``
changes                   ``changes`` (what moved, is new or is gone; since a
                          time read by :mod:`tsm_kg.qa.when` against the latest
                          recording)
last_seen                 ``last_seen``
========================  ====================================================

An intent is one entry of :data:`HANDLERS`; adding one (a grammar rule, a
query in ``queries/``, one function here) touches nothing else.

User words never enter query text: they are resolved to labels and ids of
the map first, and the store binds those as RDF terms. The route path
imports neither the knowledge-graph store nor the sentence model.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from tsm_kg.errors import NoRouteError, QuestionError
from tsm_kg.model import TSM, Route
from tsm_kg.qa import phrase, when
from tsm_kg.qa.lexicon import ANY_OBJECT, SEATS
from tsm_kg.qa.parse import Intent
from tsm_kg.qa.purpose import Affordance
from tsm_kg.qa.resolve import ObjectIndex, ObjectMatch, PurposeMatch, Semantics
from tsm_kg.topology.names import PlaceMatch, PlaceNames, key, natural
from tsm_kg.topology.routes import RouteIndex

__all__ = ["Answer", "Answerer", "HANDLERS", "MapSource", "MapStore", "NEAR_METRES", "Session", "ask"]

#: The predicates asked for each predicate of a question: an object next to another is near it, under is below.
PREDICATE_QUERIES = {
    "near": ("near", "next_to"),
    "next_to": ("next_to", "near"),
    "under": ("under", "below"),
    "below": ("below", "under"),
}

#: Predicates whose relation holds both ways (the ontology's symmetric properties).
SYMMETRIC = frozenset({"next_to", "near"})

#: Where a room's scene graph states no next-to relation for an object, objects whose centres are at most
#: this far apart in the floor plane count as next to it (metres).
NEAR_METRES = 1.0


class MapStore(Protocol):
    """The named queries answering needs (:class:`tsm_kg.kg.store.TsmStore` has them)."""

    def select(self, query: str, *, maps: Sequence[str] | None = None, **bindings: Any) -> list[dict[str, Any]]: ...

    def ask(self, query: str, *, maps: Sequence[str] | None = None, **bindings: Any) -> bool: ...

    def query_text(self, name: str, *, maps: Sequence[str] | None = None, **bindings: Any) -> str: ...


class MapSource(Protocol):
    """What answering needs of a map: the model and, for all but routes, a store (built when first used)."""

    @property
    def tsm(self) -> TSM: ...

    @property
    def store(self) -> MapStore: ...


@dataclass(frozen=True)
class Answer:
    """One answered question, with the fields of FORMATS.md section 7.

    ``results`` is JSON-ready: ``{"nodes", "distance"}`` for routes and
    distances, a list of ``{"object", "label", "room"}`` for object
    questions, a list of ``{"room", "label"}`` for room questions,
    ``{"count"}``, ``{"exists"}``, a dict for ``describe``, an empty list
    (or count 0, or exists false) for a thing the map lacks, and ``None``
    where there is no answer (an ambiguous or unreachable place: the answer
    then asks or says why).
    """

    question: str
    intent: str
    answer: str
    sparql: str | None = None
    results: Any = None

    def to_dict(self) -> dict[str, Any]:
        """The answer as the JSON object of FORMATS.md section 7."""
        return {
            "question": self.question,
            "intent": self.intent,
            "answer": self.answer,
            "sparql": self.sparql,
            "results": self.results,
        }

    def to_json(self) -> str:
        """The answer as one line of JSON."""
        return json.dumps(self.to_dict(), ensure_ascii=False, allow_nan=False)


# --------------------------------------------------------------------------- the per-map answerer


class Answerer:
    """Answers questions about one map; keep one per map to build its indices once.

    Parameters
    ----------
    source : MapSource
        The map (``source.tsm``) and its store (``source.store``, reached
        only when a question needs SPARQL).
    """

    def __init__(self, source: MapSource) -> None:
        self.source = source
        self.tsm = source.tsm
        self.names = PlaceNames(self.tsm)
        self.semantics = Semantics()
        self.objects = ObjectIndex(self.tsm, self.names, self.semantics)
        self.routes = RouteIndex(self.tsm.topo)
        self._summary: str | None = None
        self._reader: Any = None

    def resolve_here(self, here: str | None) -> str | None:
        """The room id that ``here`` names; :class:`~tsm_kg.errors.UnknownNodeError` if none or several."""
        if here is None:
            return None
        return self.names.require(here, role="current room", rooms_only=True)

    def reader(self) -> Any:
        """The :class:`tsm_kg.qa.fallback.Reader` of this map (the grammar, then the fallback), built once."""
        if self._reader is None:
            from tsm_kg.qa.bank import examples
            from tsm_kg.qa.fallback import Reader

            self._reader = Reader(self.names, self.objects, self.semantics, examples)
        return self._reader

    def understand(self, question: str) -> Intent:
        """The intent of a question: the grammar, then the fallback of :mod:`tsm_kg.qa.fallback`."""
        return self.reader().read(question)

    def ask(self, question: str, here: str | None = None) -> Answer:
        """Answer one question in plain words (see :func:`ask`)."""
        here_id = self.resolve_here(here)
        intent = self.understand(question)
        session = Session(self, question, intent, here_id)
        return HANDLERS[intent.name](session)

    def summary(self) -> str:
        """What the map knows, in a sentence, for answers that found nothing."""
        if self._summary is None:
            rooms = sorted(self.tsm.rooms.values(), key=lambda r: natural(r.id))
            self._summary = phrase.summary([r.label for r in rooms], self.objects.labels)
        return self._summary


def ask(source: MapSource, question: str, here: str | None = None) -> Answer:
    """Answer one question in plain words about the map of ``source``.

    Parameters
    ----------
    source : MapSource
        The map, e.g. a :class:`tsm_kg.api.KnowledgeMap`.
    question : str
        Any text; a question that cannot be understood gives intent
        ``"unknown"``, never an exception.
    here : str, optional
        The current room (id, label or a category with one room): what "here"
        means, and the start of a route with no "from".

    Returns
    -------
    Answer

    Raises
    ------
    UnknownNodeError
        If ``here`` names no room of the map, or several.
    """
    return Answerer(source).ask(question, here)


# --------------------------------------------------------------------------- one question


@dataclass
class Session:
    """One question being answered: its intent, the queries that ran and what was read loosely."""

    answerer: Answerer
    question: str
    intent: Intent
    here: str | None
    log: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def tsm(self) -> TSM:
        return self.answerer.tsm

    @property
    def names(self) -> PlaceNames:
        return self.answerer.names

    @property
    def objects(self) -> ObjectIndex:
        return self.answerer.objects

    # ------------------------------------------------------------------ queries

    def select(self, name: str, **bindings: Any) -> list[dict[str, Any]]:
        """Run a named SELECT with bindings (``None`` ones left unbound), logging its text."""
        bound = {k: v for k, v in bindings.items() if v is not None}
        store = self.answerer.source.store
        self.log.append(store.query_text(name, maps=(self.tsm.name,), **bound))
        return store.select(name, maps=(self.tsm.name,), **bound)

    def ask_query(self, name: str, **bindings: Any) -> bool:
        """Run a named ASK with bindings, logging its text."""
        bound = {k: v for k, v in bindings.items() if v is not None}
        store = self.answerer.source.store
        self.log.append(store.query_text(name, maps=(self.tsm.name,), **bound))
        return bool(store.ask(name, maps=(self.tsm.name,), **bound))

    def select_in(self, name: str, rooms: Sequence[str] | None, **bindings: Any) -> list[dict[str, Any]]:
        """:meth:`select` once per room of ``rooms`` (``None``: once, for the whole map)."""
        if rooms is None:
            return self.select(name, **bindings)
        return [row for r in rooms for row in self.select(name, **bindings, room=r)]

    def sparql(self) -> str | None:
        """The SPARQL that ran: each distinct query text with its bound VALUES, or ``None``."""
        return "\n\n".join(dict.fromkeys(self.log)) or None

    # ------------------------------------------------------------------ answers

    def answer(self, text: str, results: Any, intent: str | None = None) -> Answer:
        """The answer, with what was read loosely said first."""
        notes = list(dict.fromkeys(self.notes))
        if self.intent.via == "fallback" and self.intent.name != "unknown":
            notes.insert(0, f"I read this as: {phrase.restate(self.intent)}.")
        full = " ".join([*notes, text]) if notes else text
        return Answer(self.question, intent or self.intent.name, full, self.sparql(), results)

    def unknown(self, text: str) -> Answer:
        """Intent ``unknown``: what was not understood, and what the map knows."""
        return Answer(self.question, "unknown", f"{text} {self.answerer.summary()}", None, None)

    # ------------------------------------------------------------------ words of the question

    def place(self, words: str) -> PlaceMatch:
        """Resolve place words, noting a loose reading (typo, ordinal, "the other")."""
        m = self.names.resolve(words, self.here)
        if m.status == "found" and m.how in ("typo", "ordinal", "other"):
            self.notes.append(phrase.took(words, self.names.label(m.node or "")))
        elif m.how == "typo" and m.took:
            self.notes.append(phrase.took(words, m.took))
        return m

    def thing(self, words: str, *, similarity: bool = True) -> ObjectMatch:
        """Resolve object words, noting a loose reading (typo, meaning, room modifier)."""
        m = self.objects.resolve(words, self.here, similarity=similarity)
        if m.found and m.how in ("typo", "similar"):
            self.notes.append(phrase.took(words, phrase.word(m.label or "")))
        elif m.found and m.how == "modifier" and m.rooms is not None:
            where = phrase.join([self.names.label(r) for r in m.rooms], "or")
            self.notes.append(phrase.took(words, f"the {phrase.word(m.label or '')} in {where}"))
        return m

    def purpose(self, words: str, *, similarity: bool = True) -> PurposeMatch | None:
        m = self.objects.purpose_match(words, similarity=similarity)
        if m is not None and m.how == "similar":
            self.notes.append(phrase.took(words, m.affordance.purpose))
        return m

    def named(self, node_id: str) -> str:
        return self.names.named(node_id)

    def label(self, node_id: str) -> str:
        return self.names.label(node_id)


# --------------------------------------------------------------------------- shared steps


def _node_id(term: Any) -> str:
    """The node or object id at the end of a data IRI (ids never hold ``/``)."""
    value = getattr(term, "value", term)
    return str(value).rsplit("/", 1)[-1]


def _value(term: Any) -> Any:
    return getattr(term, "value", term)


def _object_rows(rows: Iterable[dict[str, Any]]) -> list[dict[str, str]]:
    seen: dict[str, dict[str, str]] = {}
    for row in rows:
        oid = _node_id(row["object"])
        if oid not in seen:
            seen[oid] = {"object": oid, "label": str(_value(row["label"])), "room": _node_id(row["room"])}
    return list(seen.values())


def _room_list(s: Session, ids: Iterable[str]) -> list[dict[str, str]]:
    return [{"room": r, "label": s.label(r)} for r in dict.fromkeys(ids)]


def _by_room(s: Session, objects: list[dict[str, str]]) -> str:
    """``"2 chairs and table in dining_room_1; cup in kitchen_1"``."""
    rooms: dict[str, list[str]] = {}
    for o in objects:
        rooms.setdefault(o["room"], []).append(o["label"])
    return "; ".join(f"{phrase.counted(labels)} in {s.label(r)}" for r, labels in rooms.items())


def _listed(s: Session, objects: list[dict[str, str]], rooms: Sequence[str] | None) -> str:
    return phrase.counted(o["label"] for o in objects) if rooms is not None and len(rooms) == 1 else _by_room(s, objects)


def _in_rooms(s: Session, rooms: Sequence[str] | None) -> str:
    return f" in {phrase.join([s.label(r) for r in rooms], 'or')}" if rooms else ""


def _place_failure(s: Session, m: PlaceMatch) -> Answer:
    """The answer for place words that do not name one room: ask, say there is none, or say not understood."""
    if m.status == "ambiguous":
        return s.answer(phrase.which_one(m.words, [s.named(c) for c in m.candidates]), None)
    if m.status == "no_here":
        return s.answer(phrase.NO_HERE, None)
    if m.status == "map":
        return s.answer(f"{m.words!r} is the whole map; name one room.", None)
    if m.status == "absent":
        return s.answer(phrase.no_such_place(m.category or m.words), _empty(s.intent.name))
    return s.unknown(phrase.unknown_place(m.words, m.nearest, m.reason))


def _empty(intent: str) -> Any:
    """The results of a question about something the map lacks: empty, of the intent's own shape."""
    if intent == "changes":
        return {"moved": [], "added": [], "removed": []}
    return {"count": {"count": 0}, "exists": {"exists": False}}.get(intent, [] if intent not in (
        "route", "distance", "describe", "last_seen") else None)


def _rooms_of(s: Session, words: str | None) -> tuple[str, ...] | None | Answer:
    """A room restriction from place words: room ids, ``None`` for the whole map, or a failure Answer.

    A category with several rooms restricts to all of them ("in the bedroom" asks of every bedroom).
    """
    if words is None:
        return None
    m = s.place(words)
    if m.status == "found" and m.node is not None:
        if m.node not in s.tsm.rooms:
            return s.unknown(f"{m.node} is a door; doors hold no objects.")
        return (m.node,)
    if m.status == "map":
        return None
    if m.status == "ambiguous" and m.category is not None:
        return m.candidates
    return _place_failure(s, m)


def _restrict(a: tuple[str, ...] | None, b: tuple[str, ...] | None) -> tuple[str, ...] | None:
    if a is None:
        return b
    if b is None:
        return a
    return tuple(r for r in a if r in b)


def _object_failure(s: Session, m: ObjectMatch) -> Answer:
    """The answer for object words that name no label: the map lacks it (intent kept), or not understood."""
    if m.status == "absent":
        if m.place is not None:
            return s.answer(phrase.no_such_place(m.place.category or m.place.words), _empty(s.intent.name))
        return s.answer(phrase.no_such_object(m.words, m.suggest), _empty(s.intent.name))
    hint = phrase.did_you_mean(m.suggest)
    return s.unknown(f"I do not know any object called {m.words!r} in this map.{hint}")


def _split_place(s: Session, words: str) -> tuple[str, str | None]:
    """Purpose words with a trailing place taken off: ``"cook outside"`` -> ``("cook", "outside")``."""
    parts = key(words).split()
    for i in range(len(parts) - 1, 0, -1):
        tail = " ".join(parts[i:])
        m = s.names.resolve(tail, s.here)
        if m.status in ("found", "ambiguous", "absent") and m.how != "typo":
            head = parts[:i]
            while head and head[-1] in ("in", "at", "on", "inside", "around", "near"):
                head = head[:-1]
            if head:
                return " ".join(head), tail
    return words, None


def _serving_rooms(s: Session, a: Affordance, rooms: tuple[str, ...] | None, *, sparql: bool = True) -> list[str]:
    """The rooms where something serves the affordance (restricted to ``rooms``), in the map's order."""
    found: list[str] = []
    labels = [lbl for lbl in s.objects.labels if lbl in a.labels or key(lbl) in a.labels]
    for lbl in labels:
        if sparql:
            ids = [_node_id(r["room"]) for r in s.select("rooms_with", label=lbl)]
        else:
            ids = [r.id for r in s.tsm.rooms.values() if any(o.label == lbl for o in r.scene_graph.objects)]
        found += [r for r in ids if not a.within or key(s.tsm.rooms[r].category) in a.within]
    for cat in a.rooms:
        found += list(s.names.rooms_of_category(cat))
    found = list(dict.fromkeys(found))
    if rooms is not None:
        found = [r for r in found if r in rooms]
    return sorted(found, key=lambda r: natural(r))


def _servers(s: Session, a: Affordance, room: str) -> list[str]:
    """The labels in ``room`` that serve ``a``, then those named beside them (for saying why a room serves it)."""
    have = list(dict.fromkeys(o.label for o in s.tsm.rooms[room].scene_graph.objects))
    order = {w: i for i, w in enumerate((*a.labels, *a.also))}
    return sorted((lbl for lbl in have if key(lbl) in order), key=lambda lbl: order[key(lbl)])


def _purpose_of(s: Session, words: str | None, *, similarity: bool = True) -> tuple[PurposeMatch | None, str | None]:
    """The purpose said and a place said with it (``"sit outside"``)."""
    if words is None:
        return None, None
    head, place = _split_place(s, words)
    m = s.purpose(head, similarity=similarity)
    return m, place


def _no_purpose(s: Session, words: str) -> Answer:
    return s.answer(f"I know of nothing in this map for {phrase.quoted(words)}.", _empty(s.intent.name))


# --------------------------------------------------------------------------- route and distance


def _nearest_of(s: Session, source: str, rooms: Sequence[str]) -> str | None:
    best: tuple[float, str] | None = None
    for r in rooms:
        try:
            d = s.answerer.routes.route(source, r).distance
        except NoRouteError:
            continue
        if best is None or d < best[0]:
            best = (d, r)
    return None if best is None else best[1]


def _source(s: Session) -> str | Answer:
    m = s.place(s.intent.source or "here")
    if m.status == "found" and m.node is not None:
        return m.node
    return _place_failure(s, m)


def _target(s: Session, source: str | Answer) -> str | Answer:
    """The destination: a place, or the nearest room holding an object or serving a purpose."""
    intent = s.intent
    if intent.target is None:
        pm, _ = _purpose_of(s, intent.purpose, similarity=False)
        if pm is None:
            return _no_purpose(s, intent.purpose or "")
        if isinstance(source, Answer):
            return source
        rooms = _serving_rooms(s, pm.affordance, None, sparql=False)
        if not rooms:
            return s.answer(f"I know of no place to {pm.affordance.purpose} in this map.", None)
        best = _nearest_of(s, source, rooms)
        if best is None:
            return s.answer(f"No route leads from {s.named(source)} to a place to {pm.affordance.purpose}.", None)
        return best
    place = s.place(intent.target)
    if place.status == "found" and place.node is not None:
        return place.node
    if place.status != "unknown":
        return _place_failure(s, place)
    thing = s.thing(intent.target, similarity=False)  # routes never load the sentence model
    if not thing.found:
        return _object_failure(s, thing) if thing.status == "absent" else _place_failure(s, place)
    rooms = sorted({r.id for r in s.tsm.rooms.values() for o in r.scene_graph.objects if o.label == thing.label},
                   key=natural)
    if thing.rooms is not None:
        rooms = [r for r in rooms if r in thing.rooms]
    if not rooms:
        return s.answer(phrase.no_such_object(thing.label or thing.words), None)
    if len(rooms) == 1:
        return rooms[0]
    if isinstance(source, Answer):
        return source
    return _nearest_of(s, source, rooms) or rooms[0]


def _route(s: Session) -> Route | Answer:
    source = _source(s)
    target = _target(s, source)
    if isinstance(target, Answer):
        return target
    if isinstance(source, Answer):
        return source
    try:
        return s.answerer.routes.route(source, target)
    except NoRouteError:
        return s.answer(f"There is no route from {s.named(source)} to {s.named(target)}.", None)


def _route_results(r: Route) -> dict[str, Any]:
    return {"nodes": list(r.nodes), "distance": r.distance}


def answer_route(s: Session) -> Answer:
    r = _route(s)
    if isinstance(r, Answer):
        return r
    if len(r.nodes) <= 1:
        text = f"You are already in {s.named(r.nodes[0])}." if r.nodes else r.text
    else:
        text = f"{r.text} ({r.distance:.1f} m)."
    return s.answer(text, _route_results(r))


def answer_distance(s: Session) -> Answer:
    r = _route(s)
    if isinstance(r, Answer):
        return r
    source, target = s.label(r.nodes[0]), s.label(r.nodes[-1])
    if len(r.nodes) <= 1:
        text = f"0 m: that is where you are ({source})."
    else:
        text = f"{target} is {r.distance:.1f} m from {source} along the route: {r.text}."
    return s.answer(text, _route_results(r))


# --------------------------------------------------------------------------- object questions


def _thing_in(s: Session, words: str | None, room_words: str | None) -> tuple[ObjectMatch, tuple[str, ...] | None] | Answer:
    """Object words with an optional room restriction, both resolved; or the failure Answer."""
    assert words is not None
    m = s.thing(words)
    if not m.found:
        return _object_failure(s, m)
    rooms = _rooms_of(s, room_words)
    if isinstance(rooms, Answer):
        return rooms
    return m, _restrict(m.rooms, rooms)


def _none_there(s: Session, label: str, rooms: Sequence[str] | None) -> Answer | None:
    """"I know of no table in kitchen_1." where the rooms asked about hold no object of the label."""
    if rooms is None:
        return None
    if any(o.label == label for r in rooms for o in s.tsm.rooms[r].scene_graph.objects):
        return None
    return s.answer(f"I know of no {phrase.word(label)}{_in_rooms(s, rooms)}.", [])


def answer_objects_on(s: Session) -> Answer:
    got = _thing_in(s, s.intent.object, s.intent.room)
    if isinstance(got, Answer):
        return got
    m, rooms = got
    assert m.label is not None
    none = _none_there(s, m.label, rooms)
    if none is not None:
        return none
    rows = _object_rows(s.select_in("objects_on_label", rooms, targetLabel=m.label))
    where = _in_rooms(s, rooms)
    if not rows:
        return s.answer(f"Nothing is on the {phrase.word(m.label)}{where}.", rows)
    return s.answer(f"On the {phrase.word(m.label)}{where}: {_listed(s, rows, rooms)}.", rows)


def answer_objects_in(s: Session) -> Answer:
    words = s.intent.room
    assert words is not None
    m = s.place(words)
    if m.status == "unknown":
        thing = s.thing(words, similarity=False)
        if thing.found and thing.label is not None:  # "what is in the fridge": the in relation
            return _relation(s, "in", thing.label, thing.rooms)
    if m.status == "map":
        rows = [row for r in sorted(s.tsm.rooms, key=natural) for row in _object_rows(s.select("objects_in", room=r))]
        text = f"The map holds {len(rows)} objects: {_by_room(s, rows)}." if rows else "The map holds no objects."
        return s.answer(text, rows)
    if m.status != "found" or m.node is None:
        return _place_failure(s, m)
    if m.node not in s.tsm.rooms:
        return s.unknown(f"{m.node} is a door; doors hold no objects.")
    rows = _object_rows(s.select("objects_in", room=m.node))
    name = s.named(m.node)
    text = f"In {name}: {phrase.counted(o['label'] for o in rows)}." if rows else f"I know of no objects in {name}."
    return s.answer(text, rows)


def _near_by_position(s: Session, label: str, rooms: Sequence[str] | None) -> list[dict[str, str]]:
    """Objects within :data:`NEAR_METRES` of an object labelled ``label``, in rooms whose scene graph states
    no next-to relation for it (positions within one room share a frame)."""
    out: list[dict[str, str]] = []
    for room in s.tsm.rooms.values():
        if rooms is not None and room.id not in rooms:
            continue
        sg = room.scene_graph
        anchors = [o for o in sg.objects if o.label == label]
        stated = {r.subject for r in sg.relations if r.predicate in SYMMETRIC} | {
            r.object for r in sg.relations if r.predicate in SYMMETRIC}
        for a in anchors:
            if a.id in stated:
                continue
            for o in sg.objects:
                if o.id != a.id and math.dist(o.position[:2], a.position[:2]) <= NEAR_METRES:
                    out.append({"object": o.id, "label": o.label, "room": room.id})
    return list({o["object"]: o for o in out}.values())


def _relation(s: Session, predicate: str, label: str, rooms: Sequence[str] | None) -> Answer:
    rows: list[dict[str, Any]] = []
    for p in PREDICATE_QUERIES.get(predicate, (predicate,)):
        rows.extend(s.select_in("relation", rooms, predicate=p, targetLabel=label))
    objects = _object_rows(rows)
    words = phrase.predicate_words(predicate)
    where = _in_rooms(s, rooms)
    if objects:
        return s.answer(f"{words.capitalize()} the {phrase.word(label)}{where}: {_listed(s, objects, rooms)}.", objects)
    if predicate in SYMMETRIC:
        objects = _near_by_position(s, label, rooms)
        if objects:
            text = (f"No relation is recorded, but by position (within {NEAR_METRES:g} m) {words} the "
                    f"{phrase.word(label)}{where}: {_listed(s, objects, rooms)}.")
            return s.answer(text, objects)
    return s.answer(f"I know of nothing {words} the {phrase.word(label)}{where}.", objects)


def _relation_of(s: Session, predicate: str, subject: ObjectMatch, rooms: Sequence[str] | None) -> Answer:
    """"What is the book on": what objects labelled like the subject stand in the relation to."""
    assert subject.label is not None
    rows: list[dict[str, Any]] = []
    for p in PREDICATE_QUERIES.get(predicate, (predicate,)):
        rows.extend(s.select_in("relation_of", rooms, predicate=p, subjectLabel=subject.label))
    objects = _object_rows(rows)
    words = phrase.predicate_words(predicate)
    name = phrase.word(subject.label)
    if not objects:
        return s.answer(f"I know of nothing the {name} is {words}{_in_rooms(s, rooms)}.", objects)
    return s.answer(f"The {name} is {words}: {_listed(s, objects, rooms)}.", objects)


def _relations_between(s: Session, subject: ObjectMatch, obj: ObjectMatch, rooms: Sequence[str] | None) -> Answer:
    """"How is the tv related to the tv stand": the stated relations between the two, either way round."""
    assert subject.label is not None and obj.label is not None
    said: list[str] = []
    objects: list[dict[str, str]] = []
    for a, b in ((subject.label, obj.label), (obj.label, subject.label)):
        for row in s.select_in("relations_between", rooms, subjectLabel=a, objectLabel=b):
            room = _node_id(row["room"])
            pred = str(_value(row["predicate"]))
            said.append(f"the {phrase.word(a)} is {phrase.predicate_words(pred)} the {phrase.word(b)} in {s.label(room)}")
            sid = _node_id(row["subject"] if a == subject.label else row["object"])
            objects.append({"object": sid, "label": subject.label, "room": room})
    objects = list({o["object"]: o for o in objects}.values())
    if not said:
        text = f"I know of no relation between the {phrase.word(subject.label)} and the {phrase.word(obj.label)}."
        return s.answer(text, [])
    said = list(dict.fromkeys(said))
    return s.answer(phrase.join(said, "and").capitalize() + ".", objects)


def answer_relation(s: Session) -> Answer:
    intent = s.intent
    rooms = _rooms_of(s, intent.room)
    if isinstance(rooms, Answer):
        return rooms
    if intent.subject is not None:
        subject = s.thing(intent.subject)
        if not subject.found:
            return _object_failure(s, subject)
        rooms = _restrict(subject.rooms, rooms)
        if intent.object is None:
            return _relation_of(s, intent.predicate or "on", subject, rooms)
        obj = s.thing(intent.object)
        if not obj.found:
            return _object_failure(s, obj)
        return _relations_between(s, subject, obj, _restrict(obj.rooms, rooms))
    assert intent.object is not None and intent.predicate is not None
    m = s.thing(intent.object)
    if not m.found:
        return _object_failure(s, m)
    assert m.label is not None
    rooms = _restrict(m.rooms, rooms)
    return _none_there(s, m.label, rooms) or _relation(s, intent.predicate, m.label, rooms)


def _purpose_rooms(s: Session, pm: PurposeMatch, place_words: str | None) -> Answer:
    """``where`` and ``rooms_with`` for a purpose: the rooms where something serves it."""
    rooms = _rooms_of(s, place_words)
    if isinstance(rooms, Answer):
        return rooms
    a = pm.affordance
    found = _serving_rooms(s, a, rooms)
    listed = _room_list(s, found)
    if not found:
        return s.answer(f"I know of no place to {a.purpose}{_in_rooms(s, rooms)} in this map.", listed)
    parts = []
    for r in found:
        servers = _servers(s, a, r)
        parts.append(phrase.join([f"the {phrase.word(x)}" for x in servers]) + f" in {s.named(r)}" if servers
                     else f"{s.named(r)} itself")
    return s.answer(f"To {a.purpose}: {phrase.join(parts, 'or')}.", listed)


def _purpose_answer(s: Session) -> Answer:
    """``where`` and ``rooms_with`` for the purpose of the intent, in the rooms it names."""
    intent = s.intent
    assert intent.purpose is not None
    pm, place = _purpose_of(s, intent.purpose)
    if pm is None:
        return _no_purpose(s, intent.purpose)
    return _purpose_rooms(s, pm, place or intent.room)


def answer_where(s: Session) -> Answer:
    intent = s.intent
    if intent.purpose is not None:
        return _purpose_answer(s)
    assert intent.object is not None
    m = s.objects.resolve(intent.object, s.here, similarity=False)
    if not m.found:
        place = s.names.resolve(intent.object, s.here)
        if place.status == "found" and place.node is not None:
            s.place(intent.object)
            said = "You are in" if key(intent.object) == "here" else "That is"
            return s.answer(f"{said} {s.named(place.node)}.", _room_list(s, [place.node]))
        if place.status == "no_here":
            return _place_failure(s, place)
        if place.status == "ambiguous":
            text = f"There are {len(place.candidates)} of them: {phrase.join([s.named(c) for c in place.candidates])}."
            return s.answer(text, _room_list(s, place.candidates))
        if place.status == "absent":
            return _place_failure(s, place)
    found = _rooms_holding(s, "where")
    if isinstance(found, Answer):
        return found
    m, rows, rooms = found
    name = phrase.word(m.label)
    if not rooms:
        return s.answer(f"I know of no {name}{_in_rooms(s, m.rooms)} in this map.", rooms)
    subject = f"The {name}" if len(rows) == 1 else f"The {len(rows)} {phrase.plural(m.label, len(rows))}"
    return s.answer(f"{subject} {phrase.be(len(rows))} in {phrase.join([s.named(r['room']) for r in rooms])}.", rooms)


def _rooms_holding(s: Session, query: str) -> Any:
    """The object of the question and the rows of ``query`` (``where`` or ``rooms_with``) for its label.

    Returns ``(match, rows, rooms)``, the rows kept to the rooms the words
    named ("the kitchen table"), or the :class:`Answer` to give instead: the
    rooms serving a purpose when the words name no object but a purpose
    ("where can I sleep"), else why the object was not found.
    """
    assert s.intent.object is not None
    m = s.thing(s.intent.object)
    if not m.found:
        if m.status == "unknown":
            pm = s.purpose(s.intent.object)
            if pm is not None:
                return _purpose_rooms(s, pm, None)
        return _object_failure(s, m)
    assert m.label is not None
    rows = [r for r in s.select(query, label=m.label) if m.rooms is None or _node_id(r["room"]) in m.rooms]
    return m, rows, _room_list(s, (_node_id(r["room"]) for r in rows))


def answer_rooms_with(s: Session) -> Answer:
    intent = s.intent
    if intent.purpose is not None:
        return _purpose_answer(s)
    found = _rooms_holding(s, "rooms_with")
    if isinstance(found, Answer):
        return found
    m, _rows, rooms = found
    name = phrase.word(m.label)
    if not rooms:
        return s.answer(f"No room has a {name}.", rooms)
    return s.answer(f"Rooms with a {name}: {phrase.join([s.named(r['room']) for r in rooms])}.", rooms)


def _category_literal(s: Session, category_key: str) -> str:
    """The category string the map itself uses (``living_room``) for a category key (``living room``)."""
    return s.tsm.rooms[s.names.rooms_of_category(category_key)[0]].category


def _count_rooms(s: Session, category_key: str | None) -> int:
    cat = _category_literal(s, category_key) if category_key is not None else None
    return int(_value(s.select("count_rooms", category=cat)[0]["count"]))


def _count_labels(s: Session, labels: Iterable[str], rooms: Sequence[str] | None) -> int:
    return sum(int(_value(row["count"])) for lbl in labels for row in s.select_in("count_objects", rooms, label=lbl))


def _seats_at(s: Session, a: Affordance, anchor: ObjectMatch, rooms: Sequence[str] | None) -> Answer:
    """"How many people can sit at the table": the seats next to the table(s), by relation or else by position."""
    assert anchor.label is not None
    rows: list[dict[str, Any]] = []
    for p in PREDICATE_QUERIES["next_to"]:
        rows.extend(s.select_in("relation", rooms, predicate=p, targetLabel=anchor.label))
    near = _object_rows(rows) or _near_by_position(s, anchor.label, rooms)
    serving = a.labels if a.labels else SEATS
    seats = [o for o in near if o["label"] in serving or key(o["label"]) in serving]
    n = len(seats)
    where = _in_rooms(s, rooms)
    verb = a.purpose
    if not n:
        return s.answer(f"I know of nothing to {verb} on at the {phrase.word(anchor.label)}{where}.", {"count": 0})
    return s.answer(f"{n} {'person' if n == 1 else 'people'} can {verb} at the {phrase.word(anchor.label)}{where}: "
                    f"{phrase.counted(o['label'] for o in seats)}.", {"count": n})


def answer_count(s: Session) -> Answer:
    intent = s.intent
    rooms = _rooms_of(s, intent.room)
    if isinstance(rooms, Answer):
        return rooms
    if intent.purpose is not None:
        pm, place = _purpose_of(s, intent.purpose)
        if pm is None:
            return _no_purpose(s, intent.purpose)
        if place is not None:
            extra = _rooms_of(s, place)
            if isinstance(extra, Answer):
                return extra
            rooms = _restrict(rooms, extra)
        if intent.object is not None:
            anchor = s.thing(intent.object)
            if not anchor.found:
                return _object_failure(s, anchor)
            return _seats_at(s, pm.affordance, anchor, _restrict(anchor.rooms, rooms))
        return _count_purpose(s, pm.affordance, rooms)
    assert intent.object is not None
    words = key(intent.object)
    if words in ANY_OBJECT:
        ids = list(rooms) if rooms is not None else sorted(s.tsm.rooms, key=natural)
        n = sum(len(_object_rows(s.select("objects_in", room=r))) for r in ids)
        return s.answer(f"There {phrase.be(n)} {phrase.number(n, 'object')}{_in_rooms(s, rooms)}.", {"count": n})
    m = s.objects.resolve(intent.object, s.here, similarity=False)
    if not m.found:
        if words in ("room", "rooms", "place", "places"):
            n = _count_rooms(s, None)
            return s.answer(f"There {phrase.be(n)} {phrase.number(n, 'room')}.", {"count": n})
        place = s.names.resolve(intent.object, s.here)
        if place.category is not None and place.status in ("found", "ambiguous") and place.how in ("category", "typo"):
            n = _count_rooms(s, place.category)
            return s.answer(f"There {phrase.be(n)} {phrase.number(n, _category_literal(s, place.category))}.",
                            {"count": n})
        if place.status == "absent":
            return s.answer(phrase.no_such_place(place.category or place.words), {"count": 0})
    m = s.thing(intent.object)
    if not m.found:
        if m.status == "unknown":
            pm = s.purpose(intent.object)
            if pm is not None:
                return _count_purpose(s, pm.affordance, rooms)
        return _object_failure(s, m)
    assert m.label is not None
    rooms = _restrict(m.rooms, rooms)
    n = _count_labels(s, [m.label], rooms)
    return s.answer(f"There {phrase.be(n)} {phrase.number(n, m.label)}{_in_rooms(s, rooms)}.", {"count": n})


def _count_purpose(s: Session, a: Affordance, rooms: Sequence[str] | None) -> Answer:
    serving = _serving_rooms(s, a, rooms)
    labels = [lbl for lbl in s.objects.labels if lbl in a.labels or key(lbl) in a.labels]
    n = 0
    parts: list[str] = []
    for lbl in labels:
        k = _count_labels(s, [lbl], [r for r in serving] if a.within or rooms is not None else None)
        if k:
            n += k
            parts.append(f"{k} {phrase.plural(lbl, k)}")
    where = _in_rooms(s, rooms)
    if not n:
        return s.answer(f"I know of nothing to {a.purpose} on{where}.", {"count": 0})
    return s.answer(f"There {phrase.be(n)} {n} place{'' if n == 1 else 's'} to {a.purpose}{where}: "
                    f"{phrase.join(parts)}.", {"count": n})


def answer_exists(s: Session) -> Answer:
    intent = s.intent
    rooms = _rooms_of(s, intent.room)
    if isinstance(rooms, Answer):
        return rooms
    where = _in_rooms(s, rooms) or " in the map"
    if intent.purpose is not None:
        pm, place = _purpose_of(s, intent.purpose)
        if pm is None:
            return _no_purpose(s, intent.purpose)
        if place is not None:
            extra = _rooms_of(s, place)
            if isinstance(extra, Answer):
                return extra
            rooms = _restrict(rooms, extra)
            where = _in_rooms(s, rooms) or " in the map"
        found = _serving_rooms(s, pm.affordance, rooms)
        if found:
            servers = phrase.join([phrase.word(x) for r in found for x in _servers(s, pm.affordance, r)][:6])
            text = f"Yes, you can {pm.affordance.purpose}{where}" + (f": {servers}." if servers else ".")
        else:
            text = f"No, I know of nowhere to {pm.affordance.purpose}{where}."
        return s.answer(text, {"exists": bool(found)})
    assert intent.object is not None
    m = s.objects.resolve(intent.object, s.here, similarity=False)
    if not m.found:
        place = s.names.resolve(intent.object, s.here)
        if place.status in ("found", "ambiguous") and place.how in ("category", "typo") and place.category and rooms is None:
            n = _count_rooms(s, place.category)
            cat = _category_literal(s, place.category)
            return s.answer(f"Yes, there {phrase.be(n)} {n} {phrase.plural(cat, n)}.", {"exists": n > 0})
        if place.status == "absent" and rooms is None:
            return s.answer(f"No, there is no {phrase.word(place.category or place.words)} in this map.",
                            {"exists": False})
    m = s.thing(intent.object)
    if not m.found:
        if m.status == "absent" and m.place is None:
            return s.answer(f"No: {phrase.no_such_object(m.words, m.suggest)}", {"exists": False})
        if m.status == "unknown":
            pm = s.purpose(intent.object)
            if pm is not None:
                found = _serving_rooms(s, pm.affordance, rooms)
                return s.answer(f"{'Yes' if found else 'No'}, {'' if found else 'no '}place to {pm.affordance.purpose}"
                                f"{where}.", {"exists": bool(found)})
        return _object_failure(s, m)
    assert m.label is not None
    rooms = _restrict(m.rooms, rooms)
    where = _in_rooms(s, rooms) or " in the map"
    if rooms is None:
        found = s.ask_query("exists", label=m.label)
    else:
        found = any(s.ask_query("exists", label=m.label, room=r) for r in rooms) if rooms else False
    name = phrase.word(m.label)
    return s.answer(f"Yes, there is a {name}{where}." if found else f"No, there is no {name}{where}.", {"exists": found})


# --------------------------------------------------------------------------- rooms


def answer_list_rooms(s: Session) -> Answer:
    rows = s.select("list_rooms")
    rooms = [{"room": _node_id(r["room"]), "label": str(_value(r["label"]))} for r in rows]
    rooms.sort(key=lambda r: natural(r["room"]))
    noun = "rooms"
    if s.intent.category is not None:
        m = s.names.resolve(s.intent.category, s.here)
        cat = m.category if m.status in ("found", "ambiguous") else None
        if cat is None:
            if m.status == "absent":
                return s.answer(phrase.no_such_place(m.category or m.words), [])
            return s.unknown(f"I know no kind of room called {s.intent.category!r}.")
        if m.how == "typo":
            s.notes.append(phrase.took(s.intent.category, cat))
        wanted = set(s.names.rooms_of_category(cat))
        rooms = [r for r in rooms if r["room"] in wanted]
        noun = phrase.plural(_category_literal(s, cat), len(rooms))
    listed = phrase.join([f"{r['label']} ({r['room']})" for r in rooms])
    return s.answer(f"{len(rooms)} {noun}: {listed}." if rooms else "The map has no rooms.", rooms)


def answer_describe(s: Session) -> Answer:
    assert s.intent.room is not None
    m = s.place(s.intent.room)
    if m.status != "found" or m.node is None:
        return _place_failure(s, m)
    if m.node not in s.tsm.rooms:
        door = s.tsm.doors[m.node]
        text = f"{m.node} is a door between {phrase.join([s.named(r) for r in door.rooms])}."
        return s.answer(text, {"door": m.node, "rooms": _room_list(s, door.rooms)})
    room = m.node
    objects = [{"object": _node_id(r["object"]), "label": str(_value(r["label"])), "room": room}
               for r in s.select("describe_room", room=room)]
    relations = [
        {
            "subject": _node_id(r["subject"]),
            "predicate": str(_value(r["predicate"])),
            "object": _node_id(r["object"]),
        }
        for r in s.select("describe_relations", room=room)
    ]
    adjacent = _room_list(s, sorted((_node_id(r["room2"]) for r in s.select("adjacent", room=room)), key=natural))
    labels = {o["object"]: o["label"] for o in objects}
    head = f"{s.named(room)} has {len(objects)} object{'s' if len(objects) != 1 else ''}"
    parts = [head + (f": {phrase.counted(o['label'] for o in objects)}." if objects else ".")]
    said: set[tuple[str, frozenset[str]]] = set()  # a symmetric relation stated both ways is said once
    distinct = []
    for r in relations:
        k = (r["predicate"], frozenset((r["subject"], r["object"])))
        if r["predicate"] in SYMMETRIC and k in said:
            continue
        said.add(k)
        distinct.append(r)
    counts: dict[str, int] = {}
    for r in distinct:  # relations that read alike are counted, not repeated
        p = (f"{phrase.word(labels.get(r['subject'], r['subject']))} {phrase.predicate_words(r['predicate'])} "
             f"{phrase.word(labels.get(r['object'], r['object']))}")
        counts[p] = counts.get(p, 0) + 1
    shown = [p if n == 1 else f"{p} (x{n})" for p, n in list(counts.items())[:8]]
    if shown:
        more = f" (and {len(counts) - len(shown)} more)" if len(counts) > len(shown) else ""
        parts.append(f"Relations: {'; '.join(shown)}{more}.")
    if adjacent:
        parts.append(f"It adjoins {phrase.join([s.named(a['room']) for a in adjacent])}.")
    results = {"room": room, "label": s.label(room), "objects": objects, "relations": relations, "adjacent": adjacent}
    return s.answer(" ".join(parts), results)


# --------------------------------------------------------------------------- a map that lives (FORMATS.md 10)


def history_span(tsm: TSM) -> tuple[float, float] | None:
    """The first and the latest time the map's objects were seen, or ``None`` for a map never updated."""
    times = [t for r in tsm.rooms.values() for o in r.scene_graph.objects
             for t in (o.first_seen, o.last_seen) if t is not None]
    return (min(times), max(times)) if times else None


def _xyz(row: dict[str, Any], prefix: str) -> list[float]:
    return [float(_value(row[f"{prefix}{a}"])) for a in "XYZ"]


def _change_lists(rows: Iterable[dict[str, Any]]) -> tuple[dict[str, list[dict[str, Any]]], list[float]]:
    """The rows of ``changes`` as FORMATS.md 10's lists (each change once), and each change's time."""
    out: dict[str, list[dict[str, Any]]] = {"moved": [], "added": [], "removed": []}
    times: list[float] = []
    seen: set[tuple[str, str, float]] = set()
    for row in rows:
        change, oid, t = str(_value(row["change"])), _node_id(row["object"]), float(_value(row["time"]))
        if (change, oid, t) in seen:  # one row per room the change touched
            continue
        seen.add((change, oid, t))
        label = str(_value(row["label"]))
        if change == "moved":
            out["moved"].append({"object": oid, "label": label, "from_room": _node_id(row["fromRoom"]),
                                 "to_room": _node_id(row["toRoom"]), "from": _xyz(row, "from"), "to": _xyz(row, "to")})
        else:
            out[change].append({"object": oid, "label": label, "room": _node_id(row["toRoom"]),
                                "position": _xyz(row, "to")})
        times.append(t)
    return out, times


def _said_changes(s: Session, lists: dict[str, list[dict[str, Any]]]) -> list[str]:
    parts = []
    for m in lists["moved"]:
        d = math.dist(m["from"], m["to"])
        way = (f"within {s.label(m['to_room'])}" if m["from_room"] == m["to_room"]
               else f"from {s.label(m['from_room'])} to {s.label(m['to_room'])}")
        parts.append(f"the {phrase.word(m['label'])} ({m['object']}) moved {way} ({d:.1f} m)")
    for a in lists["added"]:
        parts.append(f"a {phrase.word(a['label'])} ({a['object']}) is new in {s.label(a['room'])}")
    for r in lists["removed"]:
        parts.append(f"the {phrase.word(r['label'])} ({r['object']}) is gone from {s.label(r['room'])}")
    return parts


_NOTHING = {None: "changed", "moved": "moved", "added": "is new", "removed": "is gone"}


def answer_changes(s: Session) -> Answer:
    intent = s.intent
    rooms = _rooms_of(s, intent.room)
    if isinstance(rooms, Answer):
        return rooms
    label = None
    if intent.object is not None:
        m = s.thing(intent.object)
        if not m.found:
            return _object_failure(s, m)
        label = m.label
        rooms = _restrict(m.rooms, rooms)
    span = history_span(s.tsm)
    since: float | None = None
    if intent.since is not None:
        try:
            since = when.since(intent.since, span[1] if span is not None else 0.0)
        except QuestionError as exc:
            return s.unknown(f"{exc}.")
    elif label is not None and span is not None:
        since = span[0]  # "has the sofa moved": over every recording, not only the latest
    rows = s.select_in("changes", rooms, change=intent.change, label=label, since=since)
    lists, times = _change_lists(rows)
    where = _in_rooms(s, rooms)
    if span is None:
        return s.answer("This map has no history: it was built from one recording and never updated "
                        "(tsm-kg update), so I know of no changes.", lists)
    if since is None:
        period = f"at the latest recording ({when.stamp(span[1])})"
    elif intent.since is None:
        period = f"since the first recording ({when.stamp(span[0])})"
    else:
        period = f"since {when.stamp(since)}"
    parts = _said_changes(s, lists)
    if label is not None and intent.change == "moved":
        name = phrase.word(label)
        if lists["moved"]:
            return s.answer(f"Yes: {'; '.join(parts)}, {period}.", lists)
        return s.answer(f"No, I have seen no {name}{where} move {period}.", lists)
    if not parts:
        thing = f"no {phrase.word(label)}" if label is not None else "nothing"
        return s.answer(f"{thing.capitalize()}{where} {_NOTHING[intent.change]} {period}.", lists)
    dated = f" (found {when.stamp(times[0])})" if since is not None and len(set(times)) == 1 else ""
    if since is not None and len(set(times)) > 1:
        parts = [f"{p} ({when.stamp(t)})" for p, t in zip(parts, times)]
    return s.answer(f"{period[0].upper()}{period[1:]}{where}{dated}: {'; '.join(parts)}.", lists)


def answer_last_seen(s: Session) -> Answer:
    intent = s.intent
    assert intent.object is not None
    m = s.thing(intent.object)
    if not m.found:
        return _object_failure(s, m)
    assert m.label is not None
    rows = [r for r in s.select("last_seen", label=m.label) if m.rooms is None or _node_id(r["room"]) in m.rooms]
    name = phrase.word(m.label)
    if not rows:
        return s.answer(f"I know of no {name}{_in_rooms(s, m.rooms)} in this map.", None)
    seen = [(_node_id(r["object"]), _node_id(r["room"]), float(_value(r["time"])) if "time" in r else None,
             str(_value(r["status"]))) for r in rows]
    oid, room, t, status = seen[0]
    results = {"object": oid, "room": room, "time": t}
    if t is None:
        text = (f"The {name} ({oid}) is in {s.named(room)}; this map was never updated, so it keeps no times of "
                f"when I saw it.")
        return s.answer(text, results)
    text = f"I last saw the {name} ({oid}) in {s.named(room)} at {when.stamp(t)}."
    if status == "absent":
        text += " Its place was empty when I looked again."
    elif status == "moved":
        text += " It had moved there."
    others = [f"{o} in {s.label(r)} at {when.stamp(x)}" for o, r, x, _ in seen[1:4] if x is not None]
    if others:
        more = f" (and {len(seen) - 4} more)" if len(seen) > 4 else ""
        text += f" Other {phrase.plural(m.label, 2)}: {phrase.join(others)}{more}."
    return s.answer(text, results)


def answer_unknown(s: Session) -> Answer:
    # a few distinct words are enough for a hint, and keep a flood of text cheap
    text = s.intent.text
    words = sorted((w for w in dict.fromkeys(text.split()) if 2 < len(w) <= 40), key=len, reverse=True)[:4]
    near: list[str] = []
    for w in words:
        near.extend(s.names.nearest(w, 1))
        near.extend(s.objects.nearest(w, 1))
    reason = s.intent.reason or "the question is not one I know"
    return s.unknown(phrase.not_understood(reason, list(dict.fromkeys(near))))


#: The answer function of each intent.
HANDLERS: dict[str, Callable[[Session], Answer]] = {
    "route": answer_route,
    "distance": answer_distance,
    "objects_on": answer_objects_on,
    "objects_in": answer_objects_in,
    "relation": answer_relation,
    "where": answer_where,
    "rooms_with": answer_rooms_with,
    "count": answer_count,
    "exists": answer_exists,
    "list_rooms": answer_list_rooms,
    "describe": answer_describe,
    "changes": answer_changes,
    "last_seen": answer_last_seen,
    "unknown": answer_unknown,
}

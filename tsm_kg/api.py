"""The Python API: open a TSM as a knowledge map and ask it things.

:func:`load` reads a build folder, a ``tsm.json`` or an RDF file
(``tsm.ttl``, ...) into a :class:`KnowledgeMap`. The map keeps the model
(``.tsm``) and builds its RDF store (``.store``, a
:class:`~tsm_kg.kg.store.TsmStore` with the reasoning rules applied) only
when a query first needs it, so a route question never pays for RDF.

Every helper returns model objects (:class:`~tsm_kg.model.SceneObject`,
:class:`~tsm_kg.model.Room`, :class:`~tsm_kg.model.Route`), not rows; the
queries behind them are the named queries of ``queries/``.

Examples
--------
>>> from tsm_kg.model import TSM, TopoMap, Room, SceneGraph, SceneObject, Relation
>>> table = SceneObject("obj_1", "table", (1.0, 2.0, 0.4))
>>> cup = SceneObject("obj_2", "cup", (1.0, 2.0, 0.8))
>>> sg = SceneGraph((table, cup), (Relation("obj_2", "on", "obj_1"),))
>>> km = KnowledgeMap(TSM(TopoMap({"room_1": Room("room_1", "kitchen_1", (1.0, 2.0), sg)}, {})))
>>> [o.id for o in km.objects_on("obj_1")]
['obj_2']
>>> [r.label for r in km.rooms_with("cup")]
['kitchen_1']
>>> km.sparql("count_objects", label="cup")
[{'count': 1}]
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tsm_kg.errors import UnknownNodeError
from tsm_kg.model import TSM, Room, Route, SceneObject
from tsm_kg.topology.names import PlaceNames

if TYPE_CHECKING:  # pragma: no cover
    from tsm_kg.kg.store import TsmStore
    from tsm_kg.qa.answer import Answer, Answerer

def load(path: str | os.PathLike[str]) -> KnowledgeMap:
    """Open a TSM: a build folder, a ``tsm.json`` or an RDF file (:func:`tsm_kg.io.tsmfile.read_tsm`).

    Raises
    ------
    FormatError
        The path does not exist, is not a TSM file, or the file is invalid;
        the message names the path.
    """
    from tsm_kg.io.tsmfile import read_tsm, tsm_file

    return KnowledgeMap(read_tsm(path), source=tsm_file(path))


class KnowledgeMap:
    """A TSM together with its (lazily built) RDF store, reasoning applied.

    Parameters
    ----------
    tsm : TSM
        The map.
    source : path, optional
        Where it was read from (for messages).
    """

    def __init__(self, tsm: TSM, source: str | os.PathLike[str] | None = None) -> None:
        self.tsm = tsm
        self.source = None if source is None else Path(source)
        self._store: TsmStore | None = None
        self._objects = {o.id: o for r in tsm.rooms.values() for o in r.scene_graph.objects}
        self._names: PlaceNames | None = None
        self._answerer: Answerer | None = None

    def __repr__(self) -> str:
        return f"KnowledgeMap({self.tsm.name!r}, {len(self.tsm.rooms)} rooms, {len(self._objects)} objects)"

    @property
    def store(self) -> TsmStore:
        """The RDF store of this map (asserted and inferred graphs), built on first use."""
        if self._store is None:
            from tsm_kg.kg.store import TsmStore

            self._store = TsmStore.of(self.tsm)
        return self._store

    # ------------------------------------------------------------------ resolving arguments

    @property
    def names(self) -> PlaceNames:
        """The place names of this map (:class:`tsm_kg.topology.names.PlaceNames`), built on first use."""
        if self._names is None or self._names.topo is not self.tsm.topo:
            self._names = PlaceNames(self.tsm)
        return self._names

    def room_id(self, room: str | Room, here: str | None = None) -> str:
        """The id of a room given by id, label, :class:`Room` or place words (``"bedroom two"``, ``"kitchn"``).

        Words are resolved by :mod:`tsm_kg.topology.names`, as ``tsm-ask`` and
        ``tsm-kg route`` resolve them; ``here`` is the current room, for
        ``"here"`` and ``"the other bedroom"``. Raises
        :class:`UnknownNodeError` naming the value and the known rooms.
        """
        if isinstance(room, Room):
            room = room.id
        if room in self.tsm.rooms:
            return room
        return self.names.require(room, here=here, rooms_only=True)

    def object_id(self, obj: str | SceneObject) -> str:
        """The id of an object given by id or :class:`SceneObject`; :class:`UnknownNodeError` otherwise."""
        if isinstance(obj, SceneObject):
            obj = obj.id
        if obj not in self._objects:
            sample = ", ".join(sorted(self._objects)[:12]) + (", ..." if len(self._objects) > 12 else "")
            raise UnknownNodeError(f"no object {obj!r} in map {self.tsm.name!r} (objects: {sample or 'none'})")
        return obj

    # ------------------------------------------------------------------ queries

    def sparql(self, query_or_name: str, **bindings: Any) -> list[dict[str, Any]] | bool:
        """Run a named query or SPARQL text; rows of Python values (a bool for ASK).

        Literals become Python values (``str``, ``int``, ``float``, ``bool``);
        IRIs of this map's rooms, doors and objects become their ids; other
        IRIs (ontology terms, edges) stay :class:`pyoxigraph.NamedNode`.
        Bindings are as for :meth:`tsm_kg.kg.store.TsmStore.select`, and a
        ``room`` may also be given by label.
        """
        from tsm_kg.kg.store import is_ask

        if "room" in bindings and isinstance(bindings["room"], (str, Room)):
            bindings["room"] = self.room_id(bindings["room"])
        if is_ask(query_or_name):
            return self.store.ask(query_or_name, **bindings)
        return [{k: self._value(v) for k, v in row.items()} for row in self.store.select(query_or_name, **bindings)]

    def _value(self, term: Any) -> Any:
        from tsm_kg.io.rdf.iris import map_prefix
        from tsm_kg.kg.store import python_value

        value = python_value(term)
        if not isinstance(value, str) and hasattr(value, "value"):
            prefix = map_prefix(self.tsm.name)
            iri = value.value
            if isinstance(iri, str) and iri.startswith(prefix):
                tail = iri[len(prefix):]
                if tail in self._objects or tail in self.tsm.rooms or tail in self.tsm.doors:
                    return tail
        return value

    def _ids(self, rows: list[dict[str, Any]], column: str) -> list[str]:
        from tsm_kg.io.rdf.iris import id_of

        return list(dict.fromkeys(id_of(row[column], self.tsm.name) for row in rows))

    def objects_in(self, room: str | Room) -> list[SceneObject]:
        """The objects located in a room (with those on or in other objects there), by label."""
        rows = self.store.select("objects_in", room=self.room_id(room))
        return [self._objects[i] for i in self._ids(rows, "object")]

    def objects_on(self, obj: str | SceneObject) -> list[SceneObject]:
        """The objects on an object, by label."""
        rows = self.store.select("objects_on", target=self.object_id(obj))
        return [self._objects[i] for i in self._ids(rows, "object")]

    def rooms_with(self, label: str) -> list[Room]:
        """The rooms holding at least one object whose label is ``label``, by room label."""
        rows = self.store.select("rooms_with", label=label)
        return [self.tsm.rooms[i] for i in self._ids(rows, "room")]

    def adjacent(self, room: str | Room) -> list[Room]:
        """The rooms a door joins to ``room``, by label."""
        rows = self.store.select("adjacent", room=self.room_id(room))
        return [self.tsm.rooms[i] for i in self._ids(rows, "room2")]

    def route(self, a: str, b: str, here: str | None = None) -> Route:
        """The shortest route from ``a`` to ``b``: node ids or place words (``"bedroom two"``, ``"the garden"``).

        Both ends are resolved by :mod:`tsm_kg.topology.names` (``here`` is the
        current room), then searched by :func:`tsm_kg.topology.routes.route`.
        """
        from tsm_kg.topology import routes

        names = self.names
        return routes.route(self.tsm.topo, names.require(a, here=here), names.require(b, here=here))

    def answerer(self) -> Answerer:
        """The question answerer of this map (:class:`tsm_kg.qa.answer.Answerer`), built once."""
        if self._answerer is None or self._answerer.tsm is not self.tsm:
            from tsm_kg.qa.answer import Answerer

            self._answerer = Answerer(self)
        return self._answerer

    def ask(self, question: str, here: str | None = None) -> Answer:
        """Answer a plain-language question (see :func:`tsm_kg.qa.answer.ask`); ``here`` is the current room."""
        return self.answerer().ask(question, here=here)

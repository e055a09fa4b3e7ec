"""An in-process RDF store of one or many TSMs, with named queries and safely bound terms.

:class:`TsmStore` wraps a pyoxigraph :class:`~pyoxigraph.Store` (in memory,
or on disk in a folder that ``oxigraph serve --location DIR`` opens). Each
map lives in two named graphs of its own: the asserted graph
(:func:`~tsm_kg.io.rdf.iris.graph_iri`) that :mod:`tsm_kg.io.rdf.emit` writes, and
the inferred graph that :mod:`tsm_kg.kg.reason` materialises beside it.

Queries run over a dataset built per call: its default graph is the union of
the asserted and inferred graphs of the chosen maps (all maps unless
``maps=`` names some), so one query can span many buildings while a
question about one map sees only that map. The same graphs are available as
named graphs for ``GRAPH ?g`` patterns.

Named queries are the files ``queries/<name>.rq``; a query is given either
by name or as SPARQL text. Keyword bindings are turned into RDF terms and
written into the query as a VALUES block of escaped terms, never formatted into the
text: ``room="room_1"`` becomes the room's IRI, ``label="table"`` a literal,
``predicate="under"`` the ontology property ``tsm:under``.

Examples
--------
>>> from tsm_kg.model import TSM, TopoMap, Room, SceneGraph, SceneObject
>>> table = SceneObject("obj_1", "table", (1.0, 2.0, 0.4))
>>> room = Room("room_1", "kitchen_1", (1.0, 2.0), SceneGraph((table,)))
>>> store = TsmStore.of(TSM(TopoMap({"room_1": room}, {}), name="demo"))
>>> [row["label"].value for row in store.select("objects_in", room="room_1")]
['table']
>>> store.ask("exists", label="sofa")
False
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Mapping, Sequence
from functools import cache, lru_cache
from typing import Any

from pyoxigraph import (BlankNode, Literal, NamedNode, Quad, QueryBoolean, QuerySolutions, RdfFormat, Store, Triple,
                        parse,
                        Variable)

from tsm_kg.errors import QueryError, UnknownNodeError
from tsm_kg.io.rdf import iris
from tsm_kg.io.rdf.emit import double, ntriples, room_ntriples
from tsm_kg.kg.reason import Increment, Inference, materialize, update_inferred
from tsm_kg.io.rdf.vocab import NS, PREFIXES, RELATION_PROPERTIES, TSM, property_for
from tsm_kg.model import TSM as TsmModel
from tsm_kg.resources import data_dir

Term = NamedNode | Literal | BlankNode | Triple

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
#: Binding names whose string values are room ids.
ROOM_VARIABLES = frozenset({"room", "room2"})
#: Binding names whose string values are object ids.
OBJECT_VARIABLES = frozenset({"target", "object", "subject"})
#: Binding names whose string values are any node id (room or door).
NODE_VARIABLES = frozenset({"source", "node", "door"})


@cache
def query_names() -> tuple[str, ...]:
    """The names of the query catalogue: the ``.rq`` files of ``queries/``."""
    return tuple(sorted(p.stem for p in data_dir("queries").glob("*.rq")))


@cache
def named_query(name: str) -> str:
    """The SPARQL text of the named query ``name``; :class:`QueryError` naming the catalogue otherwise."""
    if name not in query_names():
        raise QueryError(f"unknown query {name!r}; named queries: {', '.join(query_names())}")
    return (data_dir("queries") / f"{name}.rq").read_text(encoding="utf-8")


def _is_name(query: str) -> bool:
    return bool(_NAME.match(query))


def inject_values(text: str, terms: Mapping[Variable, Term]) -> str:
    """Put ``VALUES (?a ?b) { (t1 t2) }`` at the start of the query's outermost group.

    The terms are written in their N-Triples form by pyoxigraph (IRIs and
    literals escaped), so no user word can change the query's structure;
    binding at the start of the WHERE group also reaches variables that are
    not projected (aggregates, ASK), which SEP-0007 substitution does not.

    >>> from pyoxigraph import Literal
    >>> print(inject_values("SELECT ?x WHERE { ?x ?p ?label }", {Variable("label"): Literal('a "b"')}))
    SELECT ?x WHERE { VALUES (?label) { ("a \\"b\\"") }
     ?x ?p ?label }
    """
    if not terms:
        return text
    at = _outer_brace(text)
    if at < 0:
        raise QueryError("cannot bind variables: the query has no WHERE group")
    names = " ".join(f"?{v.value}" for v in terms)
    row = " ".join(str(t) for t in terms.values())
    return f"{text[:at + 1]} VALUES ({names}) {{ ({row}) }}\n{text[at + 1:]}"


@lru_cache(maxsize=256)
def _outer_brace(text: str) -> int:
    """Index of the first ``{`` that is not in a comment, a string or an IRI, or -1."""
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == "#":
            end = text.find("\n", i)
            i = n if end < 0 else end + 1
            continue
        if c in "\"'":
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            i = j + 1
            continue
        if c == "<":
            m = _IRI.match(text, i)
            if m:
                i = m.end()
                continue
        if c == "{":
            return i
        i += 1
    return -1


_PROLOGUE = re.compile(r"(\s+|#[^\n]*\n?|(?i:PREFIX)\s+[^\s:]*:\s*<[^>]*>|(?i:BASE)\s*<[^>]*>)*")
_INTEGER_TYPES = frozenset(
    f"http://www.w3.org/2001/XMLSchema#{t}"
    for t in ("integer", "int", "long", "short", "byte", "nonNegativeInteger", "positiveInteger",
              "nonPositiveInteger", "negativeInteger", "unsignedInt", "unsignedLong", "unsignedShort", "unsignedByte")
)
_FLOAT_TYPES = frozenset(f"http://www.w3.org/2001/XMLSchema#{t}" for t in ("double", "float", "decimal"))
_BOOLEAN = "http://www.w3.org/2001/XMLSchema#boolean"


def is_ask(query: str) -> bool:
    """Whether a named query or query text is an ASK query.

    >>> is_ask("exists"), is_ask("PREFIX ex: <http://e/> ask { ?s ?p ?o }"), is_ask("list_rooms")
    (True, True, False)
    """
    text = named_query(query) if _is_name(query) else query
    rest = text[_PROLOGUE.match(text).end():]
    return rest[:3].upper() == "ASK"


def python_value(term: Any) -> Any:
    """A literal as a Python value (``int``, ``float``, ``bool`` or ``str``); other terms unchanged.

    >>> python_value(Literal(3)), python_value(double(0.5)), python_value(Literal("table"))
    (3, 0.5, 'table')
    """
    if not isinstance(term, Literal):
        return term
    dt = term.datatype.value
    try:
        if dt in _INTEGER_TYPES:
            return int(term.value)
        if dt in _FLOAT_TYPES:
            return float(term.value)
    except ValueError:
        return term.value
    if dt == _BOOLEAN:
        return term.value in ("true", "1")
    return term.value


_IRI = re.compile(r"<[^<>\"{}|^`\\\s]*>")


def _parse_lines(lines: Iterable[bytes]) -> list[Triple]:
    """Triples of N-Triples lines, in a fixed order."""
    text = b"\n".join(sorted(lines))
    return [q.triple for q in parse(text + b"\n", format=RdfFormat.N_TRIPLES)] if text else []


class TsmStore:
    """One or many TSMs in a pyoxigraph store, queried by named query with bound terms.

    Parameters
    ----------
    path : path, optional
        A folder for an on-disk store (created if missing; reopened with its
        maps if it holds some). ``None`` keeps the store in memory.
    read_only : bool
        Open an existing on-disk store read-only.
    """

    def __init__(self, path: str | os.PathLike[str] | None = None, *, read_only: bool = False) -> None:
        if path is None:
            self._store = Store()
        elif read_only:
            self._store = Store.read_only(str(path))
        else:
            self._store = Store(str(path))
        self._maps: dict[str, TsmModel | None] = {}
        #: (map, "room" / "object" / "node") -> (the TSM it was made from, ids, unique room labels -> id)
        self._id_cache: dict[tuple[str, str], tuple[TsmModel, frozenset[str], dict[str, str]]] = {}
        if path is not None:
            for name in self._stored_names():
                self._maps[name] = None

    @classmethod
    def of(cls, *tsms: TsmModel, reason: bool = True) -> TsmStore:
        """A new in-memory store holding ``tsms``."""
        store = cls()
        for tsm in tsms:
            store.add(tsm, reason=reason)
        return store

    # ------------------------------------------------------------------ maps

    @property
    def store(self) -> Store:
        """The underlying pyoxigraph store."""
        return self._store

    @property
    def names(self) -> tuple[str, ...]:
        """The names of the maps held, in the order they were added."""
        return tuple(self._maps)

    def add(self, tsm: TsmModel, *, reason: bool = True) -> Inference | None:
        """Add (or replace) a map: its asserted graph and, with ``reason``, its inferred graph."""
        if tsm.name in self._maps:
            self.remove(tsm.name)
        graph = iris.graph_iri(tsm.name)
        # N-Triples text parsed and loaded in Rust: no Python term object per triple
        data = ntriples(tsm)
        self._store.add_graph(graph)
        self._store.bulk_load(data, format=RdfFormat.N_TRIPLES, to_graph=graph, lenient=True)
        self._maps[tsm.name] = tsm
        return materialize(self._store, tsm.name, asserted=data) if reason else None

    def update(self, tsm: TsmModel) -> Increment:
        """Replace a map by a later version of it (``tsm-kg update``), reasoning only about what changed.

        The asserted graph changes by the triples the two versions do not
        share; the inferred graph follows incrementally
        (:func:`~tsm_kg.kg.reason.update_inferred`) and ends equal to that
        of :meth:`add`. A map not held yet is added.
        """
        if tsm.name not in self._maps:
            self.add(tsm)
            return Increment(0, 0, (), None, True, 0.0)
        before = self._maps[tsm.name]
        if before is not None:
            # both versions' lines come from one emitter: compare them as bytes, parse only the lines that differ;
            # when only some rooms changed, only their lines (and the recordings') can differ
            if (list(before.rooms) == list(tsm.rooms) and before.topo.doors == tsm.topo.doors
                    and before.edges == tsm.edges and before.map == tsm.map):
                changed = [rid for rid in tsm.rooms if before.rooms[rid] != tsm.rooms[rid]]
                old_text, new_text = room_ntriples(before, changed), room_ntriples(tsm, changed)
            else:
                old_text, new_text = ntriples(before), ntriples(tsm)
            old_lines, new_lines = set(old_text.splitlines()), set(new_text.splitlines())
            removed = _parse_lines(old_lines - new_lines)
            added = _parse_lines(new_lines - old_lines)
        else:
            graph = iris.graph_iri(tsm.name)
            old = {q.triple for q in self._store.quads_for_pattern(None, None, None, graph)}
            new = {q.triple for q in parse(ntriples(tsm), format=RdfFormat.N_TRIPLES)}
            added, removed = sorted(new - old, key=str), sorted(old - new, key=str)
        step = update_inferred(self._store, tsm.name, added, removed)
        self._maps[tsm.name] = tsm
        self._id_cache = {k: v for k, v in self._id_cache.items() if k[0] != tsm.name}
        return step

    def reason(self, name: str | None = None) -> Inference:
        """Recompute the inferred graph of map ``name`` (the only map when ``None``)."""
        return materialize(self._store, self._one_name(name))

    def remove(self, name: str) -> None:
        """Remove a map's asserted and inferred graphs."""
        self._check_name(name)
        for graph in (iris.graph_iri(name), iris.inferred_graph_iri(name)):
            if self._store.contains_named_graph(graph):
                self._store.remove_graph(graph)
        del self._maps[name]

    def tsm(self, name: str | None = None) -> TsmModel:
        """The TSM of map ``name`` (read back from the store if it was opened from disk)."""
        name = self._one_name(name)
        tsm = self._maps[name]
        if tsm is None:
            from tsm_kg.io.rdf.parse import from_store

            tsm = self._maps[name] = from_store(self._store, name)
        return tsm

    def graphs(self, maps: Iterable[str] | None = None) -> list[NamedNode]:
        """The asserted and inferred graphs of ``maps`` (all maps when ``None``)."""
        chosen = self.names if maps is None else tuple(maps)
        out = []
        for name in chosen:
            self._check_name(name)
            out += [iris.graph_iri(name), iris.inferred_graph_iri(name)]
        return out

    def __len__(self) -> int:
        return len(self._store)

    def flush(self) -> None:
        """Write an on-disk store's buffers to disk."""
        self._store.flush()

    def _stored_names(self) -> list[str]:
        rows = self._store.query(
            "SELECT DISTINCT ?name WHERE { GRAPH ?g { ?m a tsm:Map ; tsm:name ?name } } ORDER BY ?name",
            prefixes={"tsm": NS},
        )
        return [row["name"].value for row in rows]

    def _check_name(self, name: str) -> None:
        if name not in self._maps:
            raise UnknownNodeError(f"no map {name!r} in the store (maps: {', '.join(self._maps) or 'none'})")

    def _one_name(self, name: str | None) -> str:
        if name is not None:
            self._check_name(name)
            return name
        if len(self._maps) != 1:
            raise QueryError(f"the store holds {len(self._maps)} maps ({', '.join(self._maps) or 'none'}); name one")
        return next(iter(self._maps))

    # ------------------------------------------------------------------ queries

    def query_text(self, name: str, *, maps: Sequence[str] | None = None, **bindings: Any) -> str:
        """The SPARQL text that runs for a named query (or query text) with these bindings.

        Without bindings this is the file's text; with bindings, the same
        text with the bound terms as a ``VALUES`` block at the start of its
        WHERE clause, exactly as :meth:`select` and :meth:`ask` run it.
        """
        text = named_query(name) if _is_name(name) else name
        return inject_values(text, self.bind(bindings, maps)) if bindings else text

    def bind(self, bindings: Mapping[str, Any], maps: Sequence[str] | None = None) -> dict[Variable, Term]:
        """Turn keyword bindings into SPARQL substitutions (variable -> RDF term).

        Raises
        ------
        UnknownNodeError
            A room, object or node id the map does not hold.
        QueryError
            A predicate word without an ontology property, an id binding while
            several maps are chosen, or a value of an unsupported type.
        """
        return {Variable(var): self._term(var, value, maps) for var, value in bindings.items()}

    def _term(self, var: str, value: Any, maps: Sequence[str] | None) -> Term:
        if isinstance(value, (NamedNode, Literal, BlankNode, Triple)):
            return value
        if isinstance(value, bool):
            return Literal(value)
        if isinstance(value, int):
            return Literal(value)
        if isinstance(value, float):
            return double(value)
        if not isinstance(value, str):
            raise QueryError(f"cannot bind ?{var} to {value!r} ({type(value).__name__})")
        if var == "predicate":
            prop = property_for(value)
            if prop is None:
                raise QueryError(
                    f"no ontology property for predicate {value!r}; known: {', '.join(RELATION_PROPERTIES)}"
                )
            return prop
        if var in ROOM_VARIABLES | OBJECT_VARIABLES | NODE_VARIABLES:
            return self._node(var, value, maps)
        return Literal(value)

    def _node(self, var: str, value: str, maps: Sequence[str] | None) -> NamedNode:
        chosen = self.names if maps is None else tuple(maps)
        if len(chosen) != 1:
            raise QueryError(
                f"?{var} = {value!r} is an id, which needs exactly one map; "
                f"choose one with maps=[...] or bind an IRI (maps: {', '.join(chosen) or 'none'})"
            )
        name = chosen[0]
        what = "room" if var in ROOM_VARIABLES else "object" if var in OBJECT_VARIABLES else "node"
        known, by_label = self._ids(name, what)
        if value not in known and value in by_label:
            # a room may also be named by its label (kitchen_1), when only one room has it
            value = by_label[value]
        if value not in known:
            sample = ", ".join(sorted(known)[:12]) + (", ..." if len(known) > 12 else "")
            raise UnknownNodeError(f"no {what} {value!r} in map {name!r} ({what}s: {sample or 'none'})")
        return iris.node_iri(name, value)

    def _ids(self, name: str, what: str) -> tuple[frozenset[str], dict[str, str]]:
        """The ids of map ``name``'s rooms, objects or nodes, and (rooms) the unique labels' ids; cached per map."""
        key = (name, what)
        hit = self._id_cache.get(key)
        tsm = self.tsm(name)
        if hit is not None and hit[0] is tsm:
            return hit[1], hit[2]
        by_label: dict[str, str] = {}
        if what == "room":
            known = frozenset(tsm.rooms)
            counts: dict[str, int] = {}
            for r in tsm.rooms.values():
                counts[r.label] = counts.get(r.label, 0) + 1
                by_label[r.label] = r.id
            by_label = {lbl: rid for lbl, rid in by_label.items() if counts[lbl] == 1}
        elif what == "object":
            known = frozenset(o.id for r in tsm.rooms.values() for o in r.scene_graph.objects)
        else:
            known = frozenset(tsm.topo.node_ids())
        self._id_cache[key] = (tsm, known, by_label)
        return known, by_label

    def _run(self, query: str, maps: Sequence[str] | None, bindings: Mapping[str, Any]) -> Any:
        subs = self.bind(bindings, maps)
        text = named_query(query) if _is_name(query) else query
        if subs:
            text = inject_values(text, subs)
        graphs = self.graphs(maps)
        kwargs: dict[str, Any] = {"prefixes": PREFIXES}
        if graphs:
            kwargs["default_graph"] = graphs
            kwargs["named_graphs"] = graphs
        try:
            return self._store.query(text, **kwargs), subs
        except SyntaxError as exc:
            where = f"query {query!r}" if _is_name(query) else "query"
            raise QueryError(f"{where}: {exc}") from None
        except OSError as exc:
            raise QueryError(f"query failed: {exc}") from None

    def select(self, query: str, *, maps: Sequence[str] | None = None, **bindings: Any) -> list[dict[str, Term]]:
        """Run a SELECT (by name or text); one dict per row, variable name -> RDF term.

        Unbound variables are left out of a row.
        """
        result, _ = self._run(query, maps, bindings)
        if not isinstance(result, QuerySolutions):
            raise QueryError("select() needs a SELECT query; use ask() for ASK")
        names = [v.value for v in result.variables]
        rows = []
        for solution in result:
            row: dict[str, Term] = {}
            for n in names:
                value = solution[n]
                if value is not None:
                    row[n] = value
            rows.append(row)
        return rows

    def ask(self, query: str, *, maps: Sequence[str] | None = None, **bindings: Any) -> bool:
        """Run an ASK query (by name or text)."""
        result, _ = self._run(query, maps, bindings)
        if not isinstance(result, QueryBoolean):
            raise QueryError("ask() needs an ASK query; use select() for SELECT")
        return bool(result)

    def construct(self, query: str, *, maps: Sequence[str] | None = None, **bindings: Any) -> list[Triple]:
        """Run a CONSTRUCT or DESCRIBE query (by name or text)."""
        result, _ = self._run(query, maps, bindings)
        if isinstance(result, (QuerySolutions, QueryBoolean)):
            raise QueryError("construct() needs a CONSTRUCT or DESCRIBE query")
        return list(result)

    def quads(self, maps: Iterable[str] | None = None, *, inferred: bool = True) -> list[Quad]:
        """The quads of ``maps`` (all when ``None``): asserted graphs, and inferred ones if asked."""
        out: list[Quad] = []
        for graph in self.graphs(maps):
            if inferred or not graph.value.endswith("/inferred"):
                out += self._store.quads_for_pattern(None, None, None, graph)
        return out


__all__ = ["TsmStore", "named_query", "query_names", "TSM"]

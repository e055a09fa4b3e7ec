"""Run one SPARQL query against a store and write its answer, every byte by pyoxigraph's serialisers.

SELECT rows go through :meth:`pyoxigraph.QuerySolutions.serialize` (SPARQL
results JSON, XML, CSV, TSV), an ASK answer through
:meth:`pyoxigraph.QueryBoolean.serialize`, CONSTRUCT and DESCRIBE triples
through :func:`pyoxigraph.serialize` (Turtle, N-Triples, JSON-LD, RDF/XML).

An answer carries at most ``max_results`` rows or triples. pyoxigraph
writes a whole result, so a SELECT that could be longer is written first as
TSV (one row a line) into a writer that stops the query after
``max_results + 1`` rows; the kept rows are then read back and written in
the format asked for. A SELECT whose own top-level ``LIMIT`` is within the
cap cannot be cut and is written straight in that format.

Examples
--------
>>> store = ox.Store()
>>> for i in range(3):
...     store.add(ox.Quad(ox.NamedNode(f"http://ex/s{i}"), ox.NamedNode("http://ex/p"), ox.Literal("a,b")))
>>> r = execute(store, Query("SELECT ?o WHERE { ?s ?p ?o }", "text/csv", "text/turtle", max_results=2))
>>> r.status, r.body, r.headers
(200, b'o\\r\\n"a,b"\\r\\n"a,b"\\r\\n', (('TSM-Max-Results', '2'), ('TSM-Results-Truncated', 'true')))
>>> execute(store, Query("ASK { ?s ?p 'a,b' }", "application/sparql-results+json", None)).body
b'{"head":{},"boolean":true}'
>>> execute(store, Query("SELECT * { SERVICE <http://10.1.1.1/> { ?s ?p ?o } }", None, None)).status
400
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import pyoxigraph as ox

from tsm_kg.server import policy
from tsm_kg.server.negotiate import GRAPH_TYPES, RESULT_FORMATS, SOLUTION_TYPES, content_type, rdf_format

__all__ = ["Query", "Response", "text", "not_acceptable", "execute", "COMMON_PREFIXES"]

#: Prefixes every Turtle answer declares (the server adds its own, tsm: and bot: under ``tsm-kg serve``).
COMMON_PREFIXES = {
    "rdf": "http://www.w3.org/1999/02/22-rdf-syntax-ns#",
    "rdfs": "http://www.w3.org/2000/01/rdf-schema#",
    "owl": "http://www.w3.org/2002/07/owl#",
    "xsd": "http://www.w3.org/2001/XMLSchema#",
}


class Query(NamedTuple):
    """One query of the protocol, as a worker runs it.

    ``solutions`` and ``graph`` are the negotiated media types for a row
    result and for a graph result (``None``: the client accepts none).
    """

    text: str
    solutions: str | None
    graph: str | None
    default_graphs: tuple[str, ...] | None = None
    named_graphs: tuple[str, ...] | None = None
    union_default_graph: bool = True
    max_results: int = 10000


class Response(NamedTuple):
    """An HTTP answer: status, Content-Type, body and extra headers."""

    status: int
    content_type: str
    body: bytes
    headers: tuple[tuple[str, str], ...] = ()


def text(status: int, message: str, headers: tuple[tuple[str, str], ...] = ()) -> Response:
    """A plain-text answer of one message line."""
    return Response(status, "text/plain; charset=utf-8", (message.rstrip("\n") + "\n").encode("utf-8"), headers)


def not_acceptable(offered: Sequence[str]) -> Response:
    """406, naming the types this result could have been written in."""
    return text(406, "none of the requested media types can be produced; this result is available as " + ", ".join(offered))


def _dataset(q: Query) -> dict[str, Any]:
    if q.default_graphs is None and q.named_graphs is None:
        # A query's own FROM or FROM NAMED defines its dataset (SPARQL 1.1, 13.2); the union
        # default graph stands in only for a query that names none.
        return {"use_default_graph_as_union": q.union_default_graph and not policy.has_dataset_clause(q.text)}
    # SPARQL 1.1 Protocol 2.1.4: when either parameter is given, the two together define the dataset.
    return {
        "default_graph": [ox.NamedNode(g) for g in q.default_graphs or ()],
        "named_graphs": [ox.NamedNode(g) for g in q.named_graphs or ()],
    }


class _Enough(Exception):
    """Raised by :class:`_RowWriter` to stop a serialisation once it holds enough rows."""


class _RowWriter:
    """A binary sink for a one-row-a-line serialisation that stops it after ``keep`` lines and one more."""

    __slots__ = ("chunks", "lines", "keep")

    def __init__(self, keep: int) -> None:
        self.chunks: list[bytes] = []
        self.lines = 0
        self.keep = keep

    def write(self, data: bytes) -> int:
        self.chunks.append(bytes(data))
        self.lines += data.count(b"\n")
        if self.lines > self.keep:
            raise _Enough
        return len(data)

    def flush(self) -> None:
        pass

    def first_lines(self) -> tuple[bytes, bool]:
        """The first ``keep`` lines, and whether there were more."""
        body = b"".join(self.chunks)
        if self.lines <= self.keep:
            return body, False
        end = -1
        for _ in range(self.keep):
            end = body.index(b"\n", end + 1)
        return body[: end + 1], True


def _cap_headers(truncated: bool, cap: int) -> tuple[tuple[str, str], ...]:
    headers = (("TSM-Max-Results", str(cap)),)
    return headers + ((("TSM-Results-Truncated", "true"),) if truncated else ())


def _solutions(result: ox.QuerySolutions, q: Query, media: str) -> Response:
    fmt = RESULT_FORMATS[media]
    limit = policy.outer_limit(q.text)
    if limit is not None and limit <= q.max_results:
        return Response(200, content_type(media), result.serialize(format=fmt), _cap_headers(False, q.max_results))
    # TSV: a header line, then one line per row (N-Triples syntax escapes newlines in terms).
    sink = _RowWriter(q.max_results + 1)
    try:
        result.serialize(sink, format=ox.QueryResultsFormat.TSV)
    except _Enough:  # pyoxigraph passes the writer's exception on, and the query stops there
        pass
    tsv, truncated = sink.first_lines()
    if fmt is not ox.QueryResultsFormat.TSV:
        tsv = ox.parse_query_results(tsv, format=ox.QueryResultsFormat.TSV).serialize(format=fmt)
    return Response(200, content_type(media), tsv, _cap_headers(truncated, q.max_results))


def _graph(result: ox.QueryTriples, q: Query, media: str, prefixes: Mapping[str, str]) -> Response:
    triples = []
    truncated = False
    for triple in result:
        if len(triples) == q.max_results:
            truncated = True
            break
        triples.append(triple)
    # Turtle gets the usual prefixes and the server's own for readability.
    short = {**COMMON_PREFIXES, **prefixes} if media == "text/turtle" else None
    body = ox.serialize(triples, format=rdf_format(media), prefixes=short)
    return Response(200, content_type(media), body, _cap_headers(truncated, q.max_results))


def execute(store: ox.Store, q: Query, prefixes: Mapping[str, str] | None = None) -> Response:
    """Run ``q`` against ``store`` and write the answer; every failure is an answer too, never an exception.

    ``prefixes`` are predeclared for the query text (a query's own PREFIX wins).
    A refused query (:func:`tsm_kg.server.policy.refusal`) never reaches the store.
    """
    refused = policy.refusal(q.text)
    if refused is not None:
        return text(*refused)
    try:
        dataset = _dataset(q)
    except ValueError as exc:
        return text(400, f"bad default-graph-uri or named-graph-uri: {exc}")
    try:
        result = store.query(q.text, prefixes=dict(prefixes) if prefixes else None, **dataset)
    except SyntaxError as exc:
        return text(400, f"query syntax error: {exc}")
    except OSError as exc:
        return text(500, f"store error: {exc}")
    try:
        if isinstance(result, ox.QueryBoolean):
            if q.solutions is None:
                return not_acceptable(SOLUTION_TYPES)
            return Response(200, content_type(q.solutions), result.serialize(format=RESULT_FORMATS[q.solutions]))
        if isinstance(result, ox.QuerySolutions):
            if q.solutions is None:
                return not_acceptable(SOLUTION_TYPES)
            return _solutions(result, q, q.solutions)
        if q.graph is None:
            return not_acceptable(GRAPH_TYPES)
        return _graph(result, q, q.graph, prefixes or {})
    except OSError as exc:
        # Evaluation is lazy: a failure while rows are read (a type error in the store, an
        # unreachable SERVICE in a worker that may not open sockets) surfaces here.
        return text(500, f"query failed while its answer was written: {exc}")

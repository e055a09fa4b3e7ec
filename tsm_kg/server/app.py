"""A read-only SPARQL 1.1 Protocol endpoint over a TSM's knowledge graph.

Routes
------
``/sparql``
    The `SPARQL 1.1 Protocol <https://www.w3.org/TR/sparql11-protocol/>`_
    query operation: ``GET ?query=``, ``POST`` of an HTML form
    (``application/x-www-form-urlencoded``) and ``POST`` of the query itself
    (``application/sparql-query``), with the ``default-graph-uri`` and
    ``named-graph-uri`` dataset parameters. ``SELECT`` and ``ASK`` answer in
    SPARQL results JSON, XML, CSV or TSV; ``CONSTRUCT`` and ``DESCRIBE`` in
    Turtle, N-Triples, JSON-LD or RDF/XML, chosen by the ``Accept`` header
    (q-values honoured) or a ``format=`` parameter.
``/ontology``
    The TSM ontology (``ontology/tsm.ttl``), Turtle by default.
``/ask?q=...&here=...``
    A plain-language question, answered as FORMATS.md section 7 JSON.
``/``
    A short description of the service (JSON, or HTML for a browser); for a
    browser, the build's report page instead when the server was given one
    (``tsm-kg serve`` on a build folder holding ``index.html``).
``/index.html``
    That report page (404 without one); its question box calls ``/ask``.

Design
------
The HTTP side is the standard library's :class:`~http.server.ThreadingHTTPServer`
(one thread per connection, HTTP/1.1 keep-alive), so the endpoint adds no
dependency. Queries do not run in those threads: pyoxigraph evaluates a
query inside one native call that no Python code can interrupt, so a time
limit needs a process that can be killed. When the server is made, after
the store is loaded, it forks a small single-threaded *zygote* process; the
zygote forks *workers*, each of which shares the loaded store with the
server copy-on-write (no reload, no copy). A request thread takes an idle
worker, sends it the query over a socket pair and waits at most the time
limit. A worker that overruns is killed with ``SIGKILL`` and the zygote forks
a fresh one, so one explosive query costs one fork, never the service.
Forking from the zygote rather than from the threaded server keeps every
fork single-threaded (no lock held by another thread can be inherited).
Reads in the workers never touch the server's copy, and the server never
writes: the endpoint is read-only by construction, since only
:meth:`pyoxigraph.Store.query` (which parses queries, never updates) is
called; update requests are refused up front with a message.

Results are capped at ``max_results`` rows (or triples); a capped answer is
still a complete, valid document and carries the headers
``TSM-Results-Truncated: true`` and ``TSM-Max-Results: N``.

Examples
--------
>>> import pyoxigraph as ox, urllib.request, threading
>>> store = ox.Store()
>>> store.add(ox.Quad(ox.NamedNode("http://ex/a"), ox.NamedNode("http://ex/p"), ox.Literal("x"),
...                   ox.NamedNode("http://ex/g")))
>>> server = make_server(store, port=0, workers=1)
>>> thread = threading.Thread(target=server.serve_forever, daemon=True); thread.start()
>>> url = server.url + "/sparql?query=" + urllib.parse.quote("SELECT ?o WHERE { ?s ?p ?o }")
>>> request = urllib.request.Request(url, headers={"Accept": "text/csv"})
>>> urllib.request.urlopen(request).read()
b'o\\r\\nx\\r\\n'
>>> server.shutdown(); server.server_close()
"""

from __future__ import annotations

import html
import json
import logging
import os
import queue
import re
import signal
import socket
import stat
import threading
import time
import urllib.parse
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any, NamedTuple
from xml.sax.saxutils import escape as _xml_escape
from xml.sax.saxutils import quoteattr as _xml_attr

import pyoxigraph as ox

from tsm_kg.errors import QueryError, QueryTimeout, ServerError, TsmError

__all__ = [
    "SparqlServer",
    "QueryTimeout",
    "ServerError",
    "make_server",
    "serve",
    "negotiate",
    "SOLUTION_TYPES",
    "GRAPH_TYPES",
]

log = logging.getLogger("tsm_kg.server")

XSD_STRING = "http://www.w3.org/2001/XMLSchema#string"
RDF_LANG_STRING = "http://www.w3.org/1999/02/22-rdf-syntax-ns#langString"

#: Media types offered for SELECT and ASK, in the server's order of preference.
SOLUTION_TYPES: tuple[str, ...] = (
    "application/sparql-results+json",
    "application/sparql-results+xml",
    "text/csv",
    "text/tab-separated-values",
)
#: Media types offered for CONSTRUCT and DESCRIBE, in the server's order of preference.
GRAPH_TYPES: tuple[str, ...] = (
    "text/turtle",
    "application/n-triples",
    "application/ld+json",
    "application/rdf+xml",
)
# Other names clients use for the same documents: accepted, answered with the canonical type.
_SOLUTION_ALIASES = {
    "application/json": "application/sparql-results+json",
    "application/xml": "application/sparql-results+xml",
    "text/xml": "application/sparql-results+xml",
    "text/tsv": "text/tab-separated-values",
}
_GRAPH_ALIASES = {
    "application/x-turtle": "text/turtle",
    "text/plain": "application/n-triples",
    "application/json": "application/ld+json",
    "application/xml": "application/rdf+xml",
    "text/xml": "application/rdf+xml",
}
# Short names for the ``format=`` parameter; each has a meaning for solutions and for graphs.
_FORMAT_NAMES = {
    "json": ("application/sparql-results+json", "application/ld+json"),
    "xml": ("application/sparql-results+xml", "application/rdf+xml"),
    "csv": ("text/csv", None),
    "tsv": ("text/tab-separated-values", None),
    "turtle": (None, "text/turtle"),
    "ttl": (None, "text/turtle"),
    "ntriples": (None, "application/n-triples"),
    "nt": (None, "application/n-triples"),
    "n-triples": (None, "application/n-triples"),
    "jsonld": (None, "application/ld+json"),
    "json-ld": (None, "application/ld+json"),
    "rdfxml": (None, "application/rdf+xml"),
    "rdf+xml": (None, "application/rdf+xml"),
}
_RDF_FORMATS = {
    "text/turtle": ox.RdfFormat.TURTLE,
    "application/n-triples": ox.RdfFormat.N_TRIPLES,
    "application/ld+json": ox.RdfFormat.JSON_LD,
    "application/rdf+xml": ox.RdfFormat.RDF_XML,
}
_PREFIXES = {
    "rdf": "http://www.w3.org/1999/02/22-rdf-syntax-ns#",
    "rdfs": "http://www.w3.org/2000/01/rdf-schema#",
    "owl": "http://www.w3.org/2002/07/owl#",
    "xsd": "http://www.w3.org/2001/XMLSchema#",
}
_UPDATE_KEYWORDS = ("INSERT", "DELETE", "LOAD", "CLEAR", "CREATE", "DROP", "COPY", "MOVE", "ADD", "WITH")
_READ_ONLY_MESSAGE = "this endpoint is read-only: SPARQL Update is refused"
MAX_BODY_BYTES = 1 << 20
# How long, and how many bytes, a connection refused for its body size is drained before it closes.
_LINGER_S = 2.0
_LINGER_BYTES = 4 * MAX_BODY_BYTES


# --------------------------------------------------------------------------- content negotiation


def _parse_accept(header: str) -> list[tuple[str, float]]:
    """Split an Accept header into ``(media range, q)`` pairs; malformed q-values count as 1."""
    ranges = []
    for part in header.split(","):
        fields = [f.strip() for f in part.split(";")]
        media = fields[0].lower()
        if not media:
            continue
        if "/" not in media:
            media = "*/*" if media == "*" else media + "/*"
        q = 1.0
        for param in fields[1:]:
            key, _, value = param.partition("=")
            if key.strip().lower() == "q":
                try:
                    q = min(1.0, max(0.0, float(value)))
                except ValueError:
                    q = 1.0
        ranges.append((media, q))
    return ranges


def _quality(media: str, ranges: Sequence[tuple[str, float]]) -> tuple[float, int]:
    """The q of the most specific range matching ``media`` (RFC 9110 12.5.1), and that specificity."""
    kind = media.split("/")[0]
    best = (-1.0, -1)
    for rng, q in ranges:
        if rng == media:
            specificity = 2
        elif rng == kind + "/*":
            specificity = 1
        elif rng == "*/*":
            specificity = 0
        else:
            continue
        if specificity > best[1]:
            best = (q, specificity)
    return best


def negotiate(accept: str | None, offered: Sequence[str], aliases: Mapping[str, str] | None = None) -> str | None:
    """Choose the media type to answer with, or ``None`` if the client accepts none of ``offered``.

    A missing or empty Accept header accepts anything and gets ``offered[0]``.
    Each offered type takes the q-value of the most specific media range that
    matches it or one of its aliases; the highest q wins, ties go to the
    earlier offered type, and q = 0 refuses a type.

    Examples
    --------
    >>> negotiate("text/csv;q=0.5, application/sparql-results+xml", SOLUTION_TYPES)
    'application/sparql-results+xml'
    >>> negotiate("text/*", SOLUTION_TYPES)
    'text/csv'
    >>> negotiate("application/json", SOLUTION_TYPES, {"application/json": SOLUTION_TYPES[0]})
    'application/sparql-results+json'
    >>> negotiate("image/png", SOLUTION_TYPES) is None
    True
    """
    if not accept or not accept.strip():
        return offered[0]
    ranges = _parse_accept(accept)
    names: list[tuple[str, str]] = [(m, m) for m in offered]
    names += [(alias, target) for alias, target in (aliases or {}).items() if target in offered]
    # Per offered type, the most specific match over its own name and its aliases decides
    # (so "text/*" reaching the alias text/xml cannot outvote an explicit q for the XML type).
    scores: dict[str, tuple[int, float]] = {}
    for name, target in names:
        q, specificity = _quality(name, ranges)
        if (specificity, q) > scores.get(target, (-1, -1.0)):
            scores[target] = (specificity, q)
    best, best_q = None, 0.0
    for media in offered:
        q = scores.get(media, (-1, -1.0))[1]
        if q > best_q:
            best, best_q = media, q
    return best


def _choose(kind: str, accept: str | None, formats: Sequence[str] = ()) -> str | None:
    """The media type for a result of ``kind`` ("solutions" or "graph"): ``format=`` first, then Accept."""
    offered, aliases = (SOLUTION_TYPES, _SOLUTION_ALIASES) if kind == "solutions" else (GRAPH_TYPES, _GRAPH_ALIASES)
    for fmt in formats:
        name = fmt.strip().lower()
        if name in _FORMAT_NAMES:
            media = _FORMAT_NAMES[name][0 if kind == "solutions" else 1]
        else:
            media = aliases.get(name, name)
        # A format that has no meaning for this kind of result (a client asking
        # "csv" for a CONSTRUCT) falls back to the Accept header.
        if media in offered:
            return media
    return negotiate(accept, offered, aliases)


# --------------------------------------------------------------------------- result serialisation


def _json_term(term: Any) -> dict[str, Any]:
    if isinstance(term, ox.NamedNode):
        return {"type": "uri", "value": term.value}
    if isinstance(term, ox.BlankNode):
        return {"type": "bnode", "value": term.value}
    if isinstance(term, ox.Literal):
        out: dict[str, Any] = {"type": "literal", "value": term.value}
        if term.language:
            out["xml:lang"] = term.language
        elif term.datatype.value != XSD_STRING:
            out["datatype"] = term.datatype.value
        return out
    if isinstance(term, ox.Triple):
        return {
            "type": "triple",
            "value": {k: _json_term(getattr(term, k)) for k in ("subject", "predicate", "object")},
        }
    raise TypeError(f"cannot serialise RDF term {term!r}")


_json_string = json.encoder.encode_basestring  # a JSON string literal, quotes included, non-ASCII kept


def _json_term_text(term: Any) -> str:
    """:func:`_json_term` already written as JSON text."""
    kind = type(term)
    if kind is ox.NamedNode:
        return '{"type":"uri","value":' + _json_string(term.value) + "}"
    if kind is ox.Literal:
        if term.language:
            return '{"type":"literal","value":' + _json_string(term.value) + ',"xml:lang":' + _json_string(term.language) + "}"
        datatype = term.datatype.value
        if datatype == XSD_STRING:
            return '{"type":"literal","value":' + _json_string(term.value) + "}"
        return '{"type":"literal","value":' + _json_string(term.value) + ',"datatype":' + _json_string(datatype) + "}"
    if kind is ox.BlankNode:
        return '{"type":"bnode","value":' + _json_string(term.value) + "}"
    return json.dumps(_json_term(term), ensure_ascii=False, separators=(",", ":"))


def _xml_term(term: Any) -> str:
    if isinstance(term, ox.NamedNode):
        return f"<uri>{_xml_escape(term.value)}</uri>"
    if isinstance(term, ox.BlankNode):
        return f"<bnode>{_xml_escape(term.value)}</bnode>"
    if isinstance(term, ox.Literal):
        if term.language:
            return f"<literal xml:lang={_xml_attr(term.language)}>{_xml_escape(term.value)}</literal>"
        if term.datatype.value != XSD_STRING:
            return f"<literal datatype={_xml_attr(term.datatype.value)}>{_xml_escape(term.value)}</literal>"
        return f"<literal>{_xml_escape(term.value)}</literal>"
    if isinstance(term, ox.Triple):
        parts = "".join(f"<{k}>{_xml_term(getattr(term, k))}</{k}>" for k in ("subject", "predicate", "object"))
        return f"<triple>{parts}</triple>"
    raise TypeError(f"cannot serialise RDF term {term!r}")


def _csv_field(term: Any) -> str:
    # SPARQL 1.1 CSV: IRIs and literals as their bare value, blank nodes as _:label.
    if term is None:
        return ""
    if isinstance(term, ox.BlankNode):
        text = "_:" + term.value
    elif isinstance(term, (ox.NamedNode, ox.Literal)):
        text = term.value
    else:
        text = str(term)
    if any(c in text for c in '",\r\n'):
        return '"' + text.replace('"', '""') + '"'
    return text


def _tsv_field(term: Any) -> str:
    # SPARQL 1.1 TSV: terms in Turtle/N-Triples syntax, which is what str() of a pyoxigraph term gives.
    return "" if term is None else str(term)


def serialize_solutions(variables: Sequence[str], rows: Iterable[Sequence[Any]], media: str) -> bytes:
    """Write SELECT solutions (``rows`` of terms or ``None``, in ``variables`` order) in ``media``.

    Examples
    --------
    >>> serialize_solutions(["x"], [[ox.Literal("a,b")], [None]], "text/csv")
    b'x\\r\\n"a,b"\\r\\n\\r\\n'
    >>> serialize_solutions(["x"], [[ox.NamedNode("http://ex/a")]], "text/tab-separated-values")
    b'?x\\n<http://ex/a>\\n'
    """
    if media == "application/sparql-results+json":
        # Written piecewise rather than through json.dumps of nested dicts: the same
        # document at about half the cost, which matters at hundreds of answers a second.
        keys = [_json_string(v) + ":" for v in variables]
        out = ['{"head":{"vars":[', ",".join(map(_json_string, variables)), ']},"results":{"bindings":[']
        out.append(",".join(
            "{" + ",".join(k + _json_term_text(t) for k, t in zip(keys, row) if t is not None) + "}" for row in rows
        ))
        out.append("]}}")
        return "".join(out).encode("utf-8")
    if media == "application/sparql-results+xml":
        out = ['<?xml version="1.0"?>\n<sparql xmlns="http://www.w3.org/2005/sparql-results#"><head>']
        out += [f"<variable name={_xml_attr(v)}/>" for v in variables]
        out.append("</head><results>")
        for row in rows:
            out.append("<result>")
            out += [f"<binding name={_xml_attr(v)}>{_xml_term(t)}</binding>" for v, t in zip(variables, row) if t is not None]
            out.append("</result>")
        out.append("</results></sparql>\n")
        return "".join(out).encode("utf-8")
    if media == "text/csv":
        lines = [",".join(_csv_field(ox.Literal(v)) for v in variables)]
        lines += [",".join(_csv_field(t) for t in row) for row in rows]
        return ("\r\n".join(lines) + "\r\n").encode("utf-8")
    if media == "text/tab-separated-values":
        lines = ["\t".join("?" + v for v in variables)]
        lines += ["\t".join(_tsv_field(t) for t in row) for row in rows]
        return ("\n".join(lines) + "\n").encode("utf-8")
    raise ValueError(f"no solution serialiser for media type {media!r}")


def serialize_boolean(value: bool, media: str) -> bytes:
    """Write an ASK answer in ``media`` (CSV and TSV as the bare word, as Oxigraph does)."""
    word = "true" if value else "false"
    if media == "application/sparql-results+json":
        return f'{{"head":{{}},"boolean":{word}}}'.encode()
    if media == "application/sparql-results+xml":
        return (
            '<?xml version="1.0"?>\n<sparql xmlns="http://www.w3.org/2005/sparql-results#">'
            f"<head/><boolean>{word}</boolean></sparql>\n"
        ).encode()
    if media in ("text/csv", "text/tab-separated-values"):
        return (word + "\n").encode()
    raise ValueError(f"no boolean serialiser for media type {media!r}")


# --------------------------------------------------------------------------- query execution (in a worker)


class _Request(NamedTuple):
    # NamedTuples, not dataclasses: they cross a process boundary per query and pickle several times faster.
    query: str
    accept: str | None
    formats: tuple[str, ...]
    default_graphs: tuple[str, ...] | None
    named_graphs: tuple[str, ...] | None
    union_default_graph: bool
    max_results: int


class _Response(NamedTuple):
    status: int
    content_type: str
    body: bytes
    headers: tuple[tuple[str, str], ...] = ()


def _text(status: int, message: str, headers: tuple[tuple[str, str], ...] = ()) -> _Response:
    return _Response(status, "text/plain; charset=utf-8", (message.rstrip("\n") + "\n").encode("utf-8"), headers)


def _dataset_kwargs(req: _Request) -> dict[str, Any]:
    if req.default_graphs is None and req.named_graphs is None:
        return {"use_default_graph_as_union": req.union_default_graph}
    # SPARQL 1.1 Protocol 2.1.4: when either parameter is given, the two together define the dataset.
    return {
        "default_graph": [ox.NamedNode(g) for g in req.default_graphs or ()],
        "named_graphs": [ox.NamedNode(g) for g in req.named_graphs or ()],
    }


def execute(store: ox.Store, req: _Request, prefixes: Mapping[str, str] | None = None) -> _Response:
    """Run one protocol request against ``store`` and render the answer; never raises.

    ``prefixes`` are predeclared for the query text (a query's own PREFIX wins).
    """
    try:
        try:
            dataset = _dataset_kwargs(req)
        except ValueError as exc:
            return _text(400, f"bad default-graph-uri or named-graph-uri: {exc}")
        try:
            result = store.query(req.query, prefixes=dict(prefixes) if prefixes else None, **dataset)
        except SyntaxError as exc:
            return _text(400, f"query syntax error: {exc}")
        cap = req.max_results
        if isinstance(result, ox.QueryBoolean):
            media = _choose("solutions", req.accept, req.formats)
            if media is None:
                return _not_acceptable(SOLUTION_TYPES)
            return _Response(200, _content_type(media), serialize_boolean(bool(result), media))
        if isinstance(result, ox.QuerySolutions):
            media = _choose("solutions", req.accept, req.formats)
            if media is None:
                return _not_acceptable(SOLUTION_TYPES)
            variables = [v.value for v in result.variables]
            rows = []
            truncated = False
            for solution in result:
                if len(rows) == cap:
                    truncated = True
                    break
                # Iterating a solution yields its terms in ``variables`` order (None when
                # unbound), about 20 times faster than looking each variable up by name.
                rows.append(list(solution))
            body = serialize_solutions(variables, rows, media)
            return _Response(200, _content_type(media), body, _cap_headers(truncated, cap))
        media = _choose("graph", req.accept, req.formats)
        if media is None:
            return _not_acceptable(GRAPH_TYPES)
        triples = []
        truncated = False
        for triple in result:
            if len(triples) == cap:
                truncated = True
                break
            triples.append(triple)
        # Turtle gets the usual prefixes and the server's own (tsm: under tsm-kg serve) for readability.
        short = {**_PREFIXES, **(prefixes or {})} if media == "text/turtle" else None
        body = ox.serialize(triples, format=_RDF_FORMATS[media], prefixes=short)
        return _Response(200, _content_type(media), body, _cap_headers(truncated, cap))
    except OSError as exc:
        return _text(500, f"store error: {exc}")
    except Exception as exc:  # noqa: BLE001 - a worker must answer, whatever happens
        return _text(500, f"internal error: {type(exc).__name__}: {exc}")


def _content_type(media: str) -> str:
    return media + "; charset=utf-8" if media.startswith("text/") else media


def _cap_headers(truncated: bool, cap: int) -> tuple[tuple[str, str], ...]:
    headers = (("TSM-Max-Results", str(cap)),)
    return headers + ((("TSM-Results-Truncated", "true"),) if truncated else ())


def _not_acceptable(offered: Sequence[str]) -> _Response:
    return _text(406, "none of the requested media types can be produced; this result is available as " + ", ".join(offered))


# --------------------------------------------------------------------------- worker processes


def _close_inherited_sockets(keep: int) -> None:
    # A forked child inherits the parent's listening and client sockets; holding
    # them would keep ports bound after the server closes. Files (an on-disk
    # store's database) are left open because the store needs them.
    try:
        fds = [int(name) for name in os.listdir("/proc/self/fd")]
    except OSError:
        fds = list(range(3, 1024))
    for fd in fds:
        if fd <= 2 or fd == keep:
            continue
        try:
            if stat.S_ISSOCK(os.fstat(fd).st_mode):
                os.close(fd)
        except OSError:
            pass


def _worker_loop(sock: socket.socket, store: ox.Store, prefixes: Mapping[str, str] | None) -> None:
    conn = Connection(sock.detach())
    while True:
        try:
            req = conn.recv()
        except (EOFError, OSError):
            return
        conn.send(execute(store, req, prefixes))


def _zygote_loop(ctrl: socket.socket, store: ox.Store, prefixes: Mapping[str, str] | None) -> None:
    # Children are reaped automatically; Ctrl-C reaches the server, which kills us.
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while True:
        try:
            msg = ctrl.recv(1)
        except OSError:
            return
        if not msg:
            return
        ours, theirs = socket.socketpair()
        pid = os.fork()
        if pid == 0:
            try:
                ctrl.close()
                ours.close()
                signal.signal(signal.SIGCHLD, signal.SIG_DFL)
                _worker_loop(theirs, store, prefixes)
            finally:
                os._exit(0)
        theirs.close()
        socket.send_fds(ctrl, [pid.to_bytes(8, "little")], [ours.fileno()])
        ours.close()


@dataclass
class _Worker:
    pid: int
    conn: Connection

    def kill(self) -> None:
        try:
            os.kill(self.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.conn.close()


class WorkerPool:
    """Worker processes that share a loaded store and can be killed on a deadline.

    Parameters
    ----------
    store : pyoxigraph.Store
        The loaded store; workers see it as it is when the pool is made.
    workers : int
        How many queries may run at once.
    prefixes : mapping, optional
        Prefixes predeclared for every query.
    """

    def __init__(self, store: ox.Store, workers: int, prefixes: Mapping[str, str] | None = None) -> None:
        if workers < 1:
            raise ValueError(f"workers must be >= 1, not {workers}")
        self._lock = threading.Lock()
        self._idle: queue.Queue[_Worker] = queue.Queue()
        self._all: dict[int, _Worker] = {}
        self._closed = False
        self.respawned = 0
        ctrl, child = socket.socketpair()
        pid = os.fork()
        if pid == 0:
            try:
                ctrl.close()
                _close_inherited_sockets(keep=child.fileno())
                _zygote_loop(child, store, prefixes)
            finally:
                os._exit(0)
        child.close()
        self._zygote_pid = pid
        self._ctrl = ctrl
        for _ in range(workers):
            self._idle.put(self._spawn())

    @property
    def worker_pids(self) -> tuple[int, ...]:
        """Process ids of the live workers (for monitoring and benchmarks)."""
        with self._lock:
            return tuple(self._all)

    def _spawn(self) -> _Worker:
        with self._lock:
            if self._closed:
                raise QueryError("the query worker pool is closed")
            self._ctrl.sendall(b"w")
            msg, fds, _flags, _addr = socket.recv_fds(self._ctrl, 8, 1)
            if not fds:
                raise QueryError("the query zygote process is gone; restart the server")
            worker = _Worker(int.from_bytes(msg, "little"), Connection(fds[0]))
            self._all[worker.pid] = worker
            return worker

    def _replace(self, worker: _Worker) -> None:
        worker.kill()
        with self._lock:
            self._all.pop(worker.pid, None)
        if not self._closed:
            self.respawned += 1
            self._idle.put(self._spawn())

    def run(self, req: _Request, timeout_s: float) -> _Response:
        """Run ``req`` in an idle worker; raise :class:`QueryTimeout` past ``timeout_s`` (waiting included).

        A worker found dead before it took the query (killed from outside
        while idle) is replaced and the query goes to another one; a worker
        that dies while running a query gives :class:`QueryError`, since the
        query itself may be what killed it.
        """
        deadline = time.monotonic() + timeout_s
        for _attempt in range(2):
            try:
                worker = self._idle.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                raise QueryTimeout(f"no query worker became free within the time limit of {timeout_s:g} s") from None
            try:
                worker.conn.send(req)
            except OSError:
                self._replace(worker)
                continue
            try:
                if worker.conn.poll(max(0.0, deadline - time.monotonic())):
                    response = worker.conn.recv()
                    self._idle.put(worker)
                    return response
            except (EOFError, OSError) as exc:
                self._replace(worker)
                raise QueryError(f"the query worker died while running the query ({exc or 'no answer'}); "
                                 "it has been replaced") from None
            self._replace(worker)
            raise QueryTimeout(f"query stopped: it ran past the time limit of {timeout_s:g} s")
        raise QueryError("two query workers in a row were found dead; the server may be short of memory")

    def close(self) -> None:
        """Kill every worker and the zygote."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            workers = list(self._all.values())
            self._all.clear()
        for worker in workers:
            worker.kill()
        self._ctrl.close()
        try:
            os.kill(self._zygote_pid, signal.SIGKILL)
            os.waitpid(self._zygote_pid, 0)
        except (ProcessLookupError, ChildProcessError):
            pass


# --------------------------------------------------------------------------- HTTP


def _is_update(text: str) -> bool:
    """Whether ``text`` reads as a SPARQL Update (after its prologue and comments)."""
    body = re.sub(r"#[^\n]*", " ", text)
    body = re.sub(r"(?is)\s*(BASE\s*<[^>]*>|PREFIX\s+[^\s:]*:\s*<[^>]*>)", " ", body)
    words = body.split(None, 1)
    return bool(words) and words[0].upper() in _UPDATE_KEYWORDS


class _BadRequest(Exception):
    def __init__(self, status: int, message: str, headers: tuple[tuple[str, str], ...] = ()) -> None:
        super().__init__(message)
        self.response = _text(status, message, headers)


def _parse_params(text: str, where: str) -> dict[str, list[str]]:
    try:
        return urllib.parse.parse_qs(text, keep_blank_values=True, strict_parsing=False, errors="strict")
    except UnicodeDecodeError as exc:
        raise _BadRequest(400, f"the {where} is not valid UTF-8: {exc}") from None


def _single(params: Mapping[str, list[str]], name: str) -> str | None:
    values = params.get(name)
    if not values:
        return None
    if len(values) > 1:
        raise _BadRequest(400, f"the {name!r} parameter is given {len(values)} times; give it once")
    return values[0]


class _Handler(BaseHTTPRequestHandler):
    server: SparqlServer
    protocol_version = "HTTP/1.1"
    server_version = "tsm-kg"
    # Headers and body leave in two writes; with Nagle's algorithm on, a keep-alive
    # client's delayed ACK would hold the body back about 40 ms.
    disable_nagle_algorithm = True

    # -- dispatch

    def do_GET(self) -> None:
        self._guarded(lambda: self._dispatch(head=False))

    def do_HEAD(self) -> None:
        self._guarded(lambda: self._dispatch(head=True))

    def do_POST(self) -> None:
        self._guarded(self._post)

    def _guarded(self, handle: Any) -> None:
        # A bug must still give the client an answer, not a dropped connection.
        try:
            handle()
        except (BrokenPipeError, ConnectionResetError):
            self.close_connection = True
        except Exception as exc:  # noqa: BLE001
            log.exception("internal error on %s %s", self.command, self.path)
            self.close_connection = True
            self._send(_text(500, f"internal error: {type(exc).__name__}: {exc}"))

    def _post(self) -> None:
        path = urllib.parse.urlsplit(self.path).path
        try:
            if path not in ("/sparql", "/sparql/"):
                self._drain()
                if path in self.server.routes:
                    raise _BadRequest(405, f"{path} answers GET only", (("Allow", "GET, HEAD"),))
                raise _BadRequest(404, f"no resource {path}; see / for the routes")
            self._sparql_post()
        except _BadRequest as exc:
            self._send(exc.response)

    def _refuse_method(self) -> None:
        self._drain()
        self._send(_text(405, f"method {self.command} is not allowed; this endpoint is read-only", (("Allow", "GET, POST, HEAD"),)))

    do_PUT = do_DELETE = do_PATCH = do_OPTIONS = _refuse_method

    def _dispatch(self, head: bool) -> None:
        split = urllib.parse.urlsplit(self.path)
        try:
            params = _parse_params(split.query, "query string")
            if split.path in ("/sparql", "/sparql/"):
                response = self._sparql(params, params)
            elif split.path == "/ontology":
                response = self.server.ontology(self.headers.get("Accept"), tuple(params.get("format", ())))
            elif split.path == "/ask":
                response = self._ask(params)
            elif split.path == "/index.html" or (
                split.path == "/" and self.server.page is not None
                and negotiate(self.headers.get("Accept"), ("application/json", "text/html")) == "text/html"
            ):
                response = self.server.report_page()
            elif split.path == "/":
                response = self.server.describe(self.headers.get("Accept"))
            else:
                raise _BadRequest(404, f"no resource {split.path}; see / for the routes")
        except _BadRequest as exc:
            response = exc.response
        self._send(response, head=head)

    # -- SPARQL protocol

    def _sparql_post(self) -> None:
        split = urllib.parse.urlsplit(self.path)
        url_params = _parse_params(split.query, "query string")
        body = self._body()
        ctype, _, ctype_params = (self.headers.get("Content-Type") or "").partition(";")
        ctype = ctype.strip().lower()
        charset = re.search(r"charset\s*=\s*\"?([^\";\s]+)", ctype_params, re.IGNORECASE)
        if charset and charset.group(1).lower() not in ("utf-8", "utf8"):
            raise _BadRequest(415, f"charset {charset.group(1)!r} is not supported: SPARQL requests are UTF-8")
        if ctype == "application/x-www-form-urlencoded":
            try:
                form = _parse_params(body.decode("utf-8"), "form body")
            except UnicodeDecodeError as exc:
                raise _BadRequest(400, f"the form body is not valid UTF-8: {exc}") from None
            merged = {k: list(v) for k, v in url_params.items()}
            for key, values in form.items():
                merged.setdefault(key, []).extend(values)
            self._send(self._sparql(merged, merged))
        elif ctype == "application/sparql-query":
            if "query" in url_params:
                raise _BadRequest(400, "a POSTed query body must not also carry a 'query' URL parameter")
            try:
                text = body.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise _BadRequest(400, f"the query body is not valid UTF-8: {exc}") from None
            self._send(self._sparql({**url_params, "query": [text]}, url_params))
        elif ctype == "application/sparql-update":
            raise _BadRequest(403, _READ_ONLY_MESSAGE)
        elif not ctype:
            raise _BadRequest(400, "a POST to /sparql needs a Content-Type: application/x-www-form-urlencoded or application/sparql-query")
        else:
            raise _BadRequest(415, f"unsupported Content-Type {ctype!r}; use application/x-www-form-urlencoded or application/sparql-query")

    def _sparql(self, params: Mapping[str, list[str]], dataset: Mapping[str, list[str]]) -> _Response:
        if "update" in params or "using-graph-uri" in params or "using-named-graph-uri" in params:
            raise _BadRequest(403, _READ_ONLY_MESSAGE)
        query = _single(params, "query")
        if query is None:
            raise _BadRequest(400, "missing the 'query' parameter (GET /sparql?query=..., or POST a form or application/sparql-query body)")
        if _is_update(query):
            raise _BadRequest(403, _READ_ONLY_MESSAGE)
        req = _Request(
            query=query,
            accept=self.headers.get("Accept"),
            # SPARQLWrapper sends format= twice (a short name and a media type): the first known one wins.
            formats=tuple(params.get("format", ())),
            default_graphs=tuple(dataset["default-graph-uri"]) if "default-graph-uri" in dataset else None,
            named_graphs=tuple(dataset["named-graph-uri"]) if "named-graph-uri" in dataset else None,
            union_default_graph=self.server.union_default_graph,
            max_results=self.server.max_results,
        )
        try:
            return self.server.pool.run(req, self.server.timeout_s)
        except QueryTimeout as exc:
            return _text(503, str(exc), (("Retry-After", "1"),))
        except QueryError as exc:
            return _text(500, str(exc))

    # -- questions

    def _ask(self, params: Mapping[str, list[str]]) -> _Response:
        km = self.server.knowledge_map
        if km is None or not hasattr(km, "ask"):
            raise _BadRequest(404, "this server was given a bare store: /ask needs a knowledge map (tsm-kg serve PATH)")
        question = _single(params, "q")
        if question is None or not question.strip():
            raise _BadRequest(400, "missing the 'q' parameter: /ask?q=where is the bed")
        here = _single(params, "here") or None
        try:
            answer = km.ask(question, here=here)
        except TsmError as exc:
            return _text(400, str(exc))
        body = json.dumps(answer.to_dict(), ensure_ascii=False).encode("utf-8")
        return _Response(200, "application/json", body)

    # -- plumbing

    def _body(self) -> bytes:
        length = self.headers.get("Content-Length")
        if length is None:
            if self.headers.get("Transfer-Encoding", "").lower() == "chunked":
                raise _BadRequest(411, "chunked request bodies are not supported; send a Content-Length")
            raise _BadRequest(411, "a POST needs a Content-Length header")
        try:
            size = int(length)
        except ValueError:
            raise _BadRequest(400, f"bad Content-Length {length!r}") from None
        if size > MAX_BODY_BYTES:
            self.close_connection = True
            self._linger = True
            raise _BadRequest(413, f"request body of {size} bytes is over the limit of {MAX_BODY_BYTES}",
                              (("Connection", "close"),))
        return self.rfile.read(size)

    def _drain(self) -> None:
        try:
            size = int(self.headers.get("Content-Length") or 0)
        except ValueError:
            size = 0
        if 0 < size <= MAX_BODY_BYTES:
            self.rfile.read(size)
        elif size:
            self.close_connection = True

    def _send(self, response: _Response, head: bool = False) -> None:
        self.send_response(response.status)
        self.send_header("Content-Type", response.content_type)
        self.send_header("Content-Length", str(len(response.body)))
        for name, value in response.headers:
            self.send_header(name, value)
        if response.status in (200, 406):
            self.send_header("Vary", "Accept")
        self.end_headers()
        if not head:
            self.wfile.write(response.body)

    def finish(self) -> None:
        # Closing a socket with unread bytes in its receive buffer makes the kernel send a
        # reset, which can destroy a 413 answer before the client has read it. So stop
        # writing, then read and drop what the client still sends, for a bounded time.
        if getattr(self, "_linger", False):
            try:
                self.wfile.flush()
                self.connection.shutdown(socket.SHUT_WR)
                self.connection.settimeout(_LINGER_S)
                deadline = time.monotonic() + _LINGER_S
                dropped = 0
                while time.monotonic() < deadline and dropped < _LINGER_BYTES:
                    chunk = self.connection.recv(65536)
                    if not chunk:
                        break
                    dropped += len(chunk)
            except OSError:
                pass
        super().finish()

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 - the base class's name
        log.info("%s %s", self.address_string(), format % args)


class SparqlServer(ThreadingHTTPServer):
    """The endpoint: a threading HTTP server, a worker pool and the answer settings.

    Made by :func:`make_server`; run it with ``serve_forever()`` and stop it
    with ``shutdown()`` then ``server_close()`` (which also ends the workers).
    """

    daemon_threads = True
    request_queue_size = 128
    routes = ("/", "/sparql", "/ontology", "/ask")

    def __init__(
        self,
        address: tuple[str, int],
        store: ox.Store,
        knowledge_map: Any,
        *,
        timeout_s: float,
        max_results: int,
        workers: int,
        union_default_graph: bool,
        prefixes: Mapping[str, str] | None = None,
        page: str | os.PathLike[str] | None = None,
    ) -> None:
        self.page = None if page is None else Path(page)
        self.store = store
        self.knowledge_map = knowledge_map
        self.timeout_s = timeout_s
        self.max_results = max_results
        self.union_default_graph = union_default_graph
        self.prefixes = dict(prefixes or {})
        self.graphs = sorted(g.value for g in store.named_graphs() if isinstance(g, ox.NamedNode))
        self.triples = len(store)
        self._ontology_cache: dict[str, bytes] = {}
        # The pool forks before the listening socket exists, so no worker holds the port.
        self.pool = WorkerPool(store, workers, self.prefixes)
        try:
            super().__init__(address, _Handler)
        except BaseException:
            self.pool.close()
            raise

    @property
    def url(self) -> str:
        """The base URL, e.g. ``http://127.0.0.1:7878`` (the endpoint is ``url + "/sparql"``)."""
        host, port = self.server_address[:2]
        host = f"[{host}]" if ":" in str(host) else host
        return f"http://{host}:{port}"

    def server_close(self) -> None:
        super().server_close()
        self.pool.close()

    def handle_error(self, request: Any, client_address: Any) -> None:
        # A client that hangs up mid-answer is routine, not worth a traceback on stderr.
        log.debug("connection from %s ended with an error", client_address, exc_info=True)

    def ontology(self, accept: str | None, formats: Sequence[str] = ()) -> _Response:
        """The ontology document, Turtle by default, other RDF syntaxes by Accept."""
        media = _choose("graph", accept, formats)
        if media is None:
            return _not_acceptable(GRAPH_TYPES)
        if media not in self._ontology_cache:
            from tsm_kg.resources import data_file

            try:
                path = data_file("ontology", "tsm.ttl")
            except TsmError as exc:
                return _text(404, str(exc))
            if media == "text/turtle":
                self._ontology_cache[media] = path.read_bytes()
            else:
                triples = [q.triple for q in ox.parse(path=str(path), format=ox.RdfFormat.TURTLE)]
                self._ontology_cache[media] = ox.serialize(triples, format=_RDF_FORMATS[media])
        return _Response(200, _content_type(media), self._ontology_cache[media])

    def report_page(self) -> _Response:
        """The build's ``index.html`` (read on every request, so a rebuild shows at once)."""
        if self.page is None:
            raise _BadRequest(404, "no report page: serve a build folder that holds index.html")
        try:
            body = self.page.read_bytes()
        except OSError as exc:
            return _text(404, f"{self.page}: {exc.strerror or exc}")
        return _Response(200, "text/html; charset=utf-8", body)

    def describe(self, accept: str | None) -> _Response:
        """A description of the service, HTML for browsers and JSON otherwise."""
        info = {
            "service": "tsm-kg read-only SPARQL 1.1 endpoint over a Topological Scene Map",
            "routes": {
                "/sparql": "SPARQL 1.1 Protocol query operation (GET ?query=, POST form, POST application/sparql-query)",
                "/ontology": "the TSM ontology (Turtle; N-Triples, JSON-LD, RDF/XML by Accept)",
                "/ask?q=...&here=...": "a plain-language question, answered as JSON",
            },
            "graphs": self.graphs,
            "triples": self.triples,
            "union_default_graph": self.union_default_graph,
            "prefixes": self.prefixes,
            "timeout_s": self.timeout_s,
            "max_results": self.max_results,
            "result_formats": list(SOLUTION_TYPES),
            "graph_formats": list(GRAPH_TYPES),
            "questions": self.knowledge_map is not None and hasattr(self.knowledge_map, "ask"),
        }
        if negotiate(accept, ("application/json", "text/html")) == "text/html":
            rows = "".join(f"<li><code>{html.escape(k)}</code>: {html.escape(v)}</li>" for k, v in info["routes"].items())
            graphs = "".join(f"<li><code>{html.escape(g)}</code></li>" for g in self.graphs)
            page = (
                f"<!doctype html><html><head><meta charset='utf-8'><title>tsm-kg endpoint</title></head><body>"
                f"<h1>tsm-kg SPARQL endpoint</h1><p>{html.escape(info['service'])}; {self.triples} triples, "
                f"time limit {self.timeout_s:g} s, at most {self.max_results} results.</p><ul>{rows}</ul>"
                f"<h2>Named graphs</h2><ul>{graphs}</ul></body></html>"
            )
            return _Response(200, "text/html; charset=utf-8", page.encode("utf-8"))
        return _Response(200, "application/json", json.dumps(info, indent=2).encode("utf-8"))


def _unwrap(source: Any) -> tuple[ox.Store, Any]:
    """The pyoxigraph store inside a KnowledgeMap, a TsmStore or a bare Store, and the map if any."""
    if isinstance(source, ox.Store):
        return source, None
    km = source if hasattr(source, "ask") else None
    inner = getattr(source, "store", None)
    for _ in range(3):
        if isinstance(inner, ox.Store):
            return inner, km
        if inner is None:
            break
        inner = getattr(inner, "store", None) or getattr(inner, "_store", None)
    raise TypeError(f"expected a KnowledgeMap, a TsmStore or a pyoxigraph.Store, not {type(source).__name__}")


def make_server(
    knowledge_map_or_store: Any,
    host: str = "127.0.0.1",
    port: int = 7878,
    *,
    timeout_s: float = 10.0,
    max_results: int = 10000,
    workers: int | None = None,
    union_default_graph: bool = True,
    prefixes: Mapping[str, str] | None = None,
    page: str | os.PathLike[str] | None = None,
) -> SparqlServer:
    """Make (not start) the endpoint over a knowledge map or a store.

    Parameters
    ----------
    knowledge_map_or_store : KnowledgeMap, TsmStore or pyoxigraph.Store
        What to serve. ``/ask`` needs a knowledge map (anything with ``ask``).
    host, port : str, int
        Where to listen; loopback by default. Port 0 picks a free port
        (read it back from ``server.url``).
    timeout_s : float
        Time limit of one query, waiting for a free worker included; past it
        the query's worker is killed and the client gets 503.
    max_results : int
        The most solutions (or triples) one answer carries.
    workers : int, optional
        Queries that may run at once (default: the CPU count, 2 to 8).
    union_default_graph : bool
        Whether the default graph is the union of every named graph (the TSM
        graphs), unless the request names its dataset.
    prefixes : mapping, optional
        Prefixes every query may use without declaring them (``tsm-kg
        serve`` predeclares the TSM ontology's: ``tsm:``, ``bot:``, ...).
    page : path-like, optional
        An HTML page (a build's ``index.html``) served at ``/index.html``,
        and at ``/`` to browsers.

    Returns
    -------
    SparqlServer
    """
    if not (timeout_s > 0):
        raise ServerError(f"the query time limit must be > 0 s, not {timeout_s!r}")
    if max_results < 1:
        raise ServerError(f"max_results must be >= 1, not {max_results!r}")
    if workers is not None and workers < 1:
        raise ServerError(f"workers must be >= 1, not {workers!r}")
    store, km = _unwrap(knowledge_map_or_store)
    if workers is None:
        workers = min(8, max(2, os.cpu_count() or 2))
    try:
        return SparqlServer(
            (host, port),
            store,
            km,
            timeout_s=timeout_s,
            max_results=max_results,
            workers=workers,
            union_default_graph=union_default_graph,
            prefixes=prefixes,
            page=page,
        )
    except OSError as exc:
        raise ServerError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None


def serve(
    path: str | os.PathLike[str],
    host: str = "127.0.0.1",
    port: int = 7878,
    *,
    timeout_s: float = 10.0,
    max_results: int = 10000,
    workers: int | None = None,
    ready: Any = None,
) -> None:
    """Load the TSM at ``path`` (build folder, ``tsm.ttl`` or ``tsm.json``) and serve it until interrupted.

    ``ready``, if given, is called with the server's base URL once it listens.
    Ctrl-C (``KeyboardInterrupt``) or SIGTERM stops the server and its workers
    cleanly and raises ``KeyboardInterrupt`` for the caller to report.
    """
    from tsm_kg.api import load
    from tsm_kg.io.rdf.vocab import PREFIXES

    km = load(path)
    page = Path(path) / "index.html"
    server = make_server(km, host, port, timeout_s=timeout_s, max_results=max_results, workers=workers,
                         prefixes=PREFIXES, page=page if page.is_file() else None)
    previous = {}
    if threading.current_thread() is threading.main_thread():
        # SIGTERM (a service manager stopping us) ends the server like Ctrl-C. SIGINT gets our
        # handler too: a process started with SIGINT ignored (a shell's background job) has no
        # KeyboardInterrupt handler from Python, and would not stop on Ctrl-C otherwise.
        previous = {sig: signal.signal(sig, _interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        if ready is not None:
            ready(server.url)
        server.serve_forever()
    finally:
        server.server_close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt

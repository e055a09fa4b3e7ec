"""The HTTP side of the endpoint: a strict HTTP/1.1 reader on one asyncio loop, the routes, the server.

Routes
------
``/sparql``
    The `SPARQL 1.1 Protocol <https://www.w3.org/TR/sparql11-protocol/>`_
    query operation: ``GET ?query=``, ``POST`` of a form
    (``application/x-www-form-urlencoded``) and ``POST`` of the query itself
    (``application/sparql-query``), with ``default-graph-uri`` and
    ``named-graph-uri``. Answers by ``Accept`` (q-values honoured) or
    ``format=`` (:mod:`tsm_kg.server.negotiate`), written by pyoxigraph
    (:mod:`tsm_kg.server.results`) in a query worker
    (:mod:`tsm_kg.server.workers`).
``/ontology``
    The TSM ontology, Turtle by default.
``/ask?q=...&here=...``
    A plain-language question, answered as FORMATS.md section 7 JSON by the
    answerer process, under the same time limit as a query.
``/`` and ``/index.html``
    A description of the service (JSON, or HTML for a browser); the build's
    report page when the server was given one.

Connections
-----------
One event loop reads every connection, so a thousand idle or half-sent
connections cost a thousand sockets, not a thousand threads. Past
``max_connections`` a new connection gets 503 and is closed. A request must
arrive whole (head and body) within ``read_timeout_s`` of its first byte
(else 408: a slowloris client is dropped), an idle keep-alive connection is
closed after ``idle_timeout_s``, and a client that does not read its answer
for ``write_timeout_s`` is cut off. The reader is strict where a lenient
one could be fooled about where a request ends (request smuggling): two
``Content-Length`` headers, a length that is not a plain number,
``Content-Length`` with ``Transfer-Encoding``, a folded or malformed
header line, all give 400 and the connection is closed. A connection closed
on an error is drained for a moment first, so the client reads the answer
rather than a reset.

Examples
--------
>>> import pyoxigraph as ox, urllib.request
>>> store = ox.Store()
>>> store.add(ox.Quad(ox.NamedNode("http://ex/a"), ox.NamedNode("http://ex/p"), ox.Literal("x"),
...                   ox.NamedNode("http://ex/g")))
>>> with make_server(store, port=0, workers=1) as server:
...     url = server.start() + "/sparql?query=" + urllib.parse.quote("SELECT ?o WHERE { ?s ?p ?o }")
...     urllib.request.urlopen(urllib.request.Request(url, headers={"Accept": "text/csv"})).read()
b'o\\r\\nx\\r\\n'
"""

from __future__ import annotations

import asyncio
import email.utils
import html
import json
import logging
import os
import re
import resource
import signal
import socket
import threading
import time
import urllib.parse
from collections.abc import Mapping, Sequence
from http import HTTPStatus
from pathlib import Path
from typing import Any

import pyoxigraph as ox

from tsm_kg.errors import ServerError, TsmError
from tsm_kg.server import policy
from tsm_kg.server.negotiate import GRAPH_TYPES, SOLUTION_TYPES, choose, content_type, negotiate, rdf_format
from tsm_kg.server.results import Query, Response, not_acceptable, text
from tsm_kg.server.workers import ANSWER, QUERY, WorkerPool, Zygote, _frame, encode_query

__all__ = ["SparqlServer", "make_server", "serve", "MAX_BODY_BYTES", "MAX_WORKERS", "MAX_RESULTS"]

log = logging.getLogger("tsm_kg.server")

MAX_BODY_BYTES = 1 << 20
MAX_HEAD_BYTES = 64 * 1024
MAX_LINE_BYTES = 8 * 1024
MAX_HEADERS = 100
MAX_WORKERS = 64
MAX_RESULTS = (1 << 31) - 1
MAX_PARAMS = 1000
# A connection closed on an error is drained this long, or this many bytes, before it closes.
LINGER_S = 2.0
LINGER_BYTES = 4 * MAX_BODY_BYTES
ROUTES = ("/", "/sparql", "/sparql/", "/ontology", "/ask", "/index.html")

_TOKEN = re.compile(rb"[!#$%&'*+\-.^_`|~0-9A-Za-z]+")
_TARGET = re.compile(rb"[\x21-\x7e]+")
_VERSION = re.compile(rb"HTTP/(\d)\.(\d)")
_CONTROL = re.compile(rb"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")
_DIGITS = re.compile(r"[0-9]{1,18}")
_KNOWN_METHODS = {"GET", "HEAD", "POST", "PUT", "DELETE", "PATCH", "OPTIONS", "CONNECT", "TRACE"}


class HttpError(Exception):
    """A request refused before it reaches a route; the connection is closed after the answer when ``close``."""

    def __init__(self, status: int, message: str, headers: tuple[tuple[str, str], ...] = (), close: bool = False) -> None:
        super().__init__(message)
        self.response = text(status, message, headers)
        self.close = close


class Request:
    """One parsed request head (the body is read after it)."""

    __slots__ = ("method", "target", "path", "query", "version", "headers", "length", "keep_alive", "expect_continue")

    def __init__(self, method: str, target: str, version: tuple[int, int], headers: dict[str, str], length: int,
                 keep_alive: bool, expect_continue: bool) -> None:
        self.method = method
        self.target = target
        if target.startswith("/"):
            path, _, query = target.partition("?")
        else:  # absolute form (RFC 9112 3.2.2): only its path and query matter here
            split = urllib.parse.urlsplit(target)
            path, query = split.path or "/", split.query
        self.path = path
        self.query = query
        self.version = version
        self.headers = headers
        self.length = length
        self.keep_alive = keep_alive
        self.expect_continue = expect_continue


def parse_head(head: bytes) -> Request:
    """Read a request line and header fields (lines end in CRLF, or LF); :class:`HttpError` if malformed.

    Examples
    --------
    >>> r = parse_head(b"POST /sparql?x=1 HTTP/1.1\\r\\nHost: h\\r\\nContent-Length: 5")
    >>> r.method, r.path, r.query, r.length, r.keep_alive
    ('POST', '/sparql', 'x=1', 5, True)
    >>> parse_head(b"POST / HTTP/1.1\\r\\nHost: h\\r\\nContent-Length: 5\\r\\nContent-Length: 5")
    Traceback (most recent call last):
    ...
    tsm_kg.server.http.HttpError: two Content-Length headers: the request's length is ambiguous
    """
    if _CONTROL.search(head):
        raise HttpError(400, "the request head holds a control character", close=True)
    lines = head.split(b"\n")
    if b"\r" in head:
        lines = [line[:-1] if line.endswith(b"\r") else line for line in lines]
        if any(b"\r" in line for line in lines):
            raise HttpError(400, "a bare CR in the request head", close=True)
    request_line = lines[0]
    if len(request_line) > MAX_LINE_BYTES:
        raise HttpError(414, f"request line of {len(request_line)} bytes is over the limit of {MAX_LINE_BYTES}", close=True)
    parts = request_line.split(b" ")
    if len(parts) != 3 or not _TOKEN.fullmatch(parts[0]) or not _TARGET.fullmatch(parts[1]):
        raise HttpError(400, "malformed request line: expected METHOD TARGET HTTP/1.1", close=True)
    version = _VERSION.fullmatch(parts[2])
    if version is None:
        raise HttpError(400, "malformed request line: expected METHOD TARGET HTTP/1.1", close=True)
    major, minor = int(version.group(1)), int(version.group(2))
    if major != 1:
        raise HttpError(505, f"HTTP/{major}.{minor} is not supported; use HTTP/1.1", close=True)
    if len(lines) - 1 > MAX_HEADERS:
        raise HttpError(431, f"{len(lines) - 1} header lines are over the limit of {MAX_HEADERS}", close=True)
    headers: dict[str, str] = {}
    lengths: list[str] = []
    hosts = 0
    for line in lines[1:]:
        name, colon, value = line.partition(b":")
        if not colon or not _TOKEN.fullmatch(name):
            if line[:1] in (b" ", b"\t"):
                raise HttpError(400, "folded header lines (obs-fold) are not accepted", close=True)
            raise HttpError(400, "malformed header line: expected NAME: VALUE, with no space before the colon", close=True)
        key = name.lower().decode("ascii")
        text_value = value.strip(b" \t").decode("latin-1")
        if key == "content-length":
            lengths.append(text_value)
        elif key == "host":
            hosts += 1
        # Repeated fields join with commas (RFC 9110 5.3); the framing ones are checked apart.
        headers[key] = headers[key] + ", " + text_value if key in headers else text_value
    if len(lengths) > 1:
        raise HttpError(400, "two Content-Length headers: the request's length is ambiguous", close=True)
    if "transfer-encoding" in headers:
        if lengths:
            raise HttpError(400, "both Content-Length and Transfer-Encoding: the request's length is ambiguous", close=True)
        if headers["transfer-encoding"].strip().lower() == "chunked":
            raise HttpError(411, "chunked request bodies are not supported; send a Content-Length", close=True)
        raise HttpError(501, f"unsupported Transfer-Encoding {headers['transfer-encoding']!r}", close=True)
    length = 0
    if lengths:
        if not _DIGITS.fullmatch(lengths[0]):
            raise HttpError(400, f"bad Content-Length {lengths[0][:40]!r}: expected a number of bytes", close=True)
        length = int(lengths[0])
        if length > MAX_BODY_BYTES:
            raise HttpError(413, f"request body of {length} bytes is over the limit of {MAX_BODY_BYTES}", close=True)
    if not lengths and parts[0] == b"POST":
        raise HttpError(411, "a POST needs a Content-Length header", close=True)
    if minor >= 1 and hosts != 1:
        raise HttpError(400, "an HTTP/1.1 request needs exactly one Host header", close=True)
    tokens = {t.strip().lower() for t in headers.get("connection", "").split(",")}
    keep_alive = "close" not in tokens if minor >= 1 else "keep-alive" in tokens
    expect = headers.get("expect", "").strip().lower()
    if expect and expect != "100-continue":
        raise HttpError(417, f"unsupported Expect {headers['expect'][:40]!r}", close=True)
    return Request(parts[0].decode("ascii"), parts[1].decode("ascii"), (major, minor), headers, length, keep_alive,
                   expect == "100-continue" and length > 0)


def _head_end(buf: bytearray) -> tuple[int, int]:
    """Where the head in ``buf`` ends and how long its blank-line separator is, or (-1, 0)."""
    crlf = buf.find(b"\r\n\r\n")
    lf = buf.find(b"\n\n")
    if lf >= 0 and (crlf < 0 or lf < crlf):
        return lf, 2
    return (crlf, 4) if crlf >= 0 else (-1, 0)


_date_cache: list[Any] = [0, ""]


def _http_date() -> str:
    now = int(time.time())
    if _date_cache[0] != now:
        _date_cache[0], _date_cache[1] = now, email.utils.formatdate(now, usegmt=True)
    return _date_cache[1]


def _status_line(status: int) -> bytes:
    try:
        reason = HTTPStatus(status).phrase
    except ValueError:
        reason = "Unknown"
    return f"HTTP/1.1 {status} {reason}\r\n".encode("ascii")


_STATUS_LINES = {s.value: _status_line(s.value) for s in HTTPStatus}


def render(response: Response, *, head: bool = False, close: bool = False, keep_alive_10: bool = False) -> bytes:
    """The bytes of an answer: status line, headers and (unless ``head``) body."""
    lines = [
        _STATUS_LINES.get(response.status) or _status_line(response.status),
        b"Server: tsm-kg\r\nDate: ", _http_date().encode("ascii"),
        b"\r\nContent-Type: ", response.content_type.encode("latin-1"),
        b"\r\nContent-Length: ", str(len(response.body)).encode("ascii"), b"\r\n",
    ]
    for name, value in response.headers:
        if name.lower() != "connection":
            lines += [name.encode("latin-1"), b": ", value.encode("latin-1"), b"\r\n"]
    if response.status in (200, 406):
        lines.append(b"Vary: Accept\r\n")
    if close:
        lines.append(b"Connection: close\r\n")
    elif keep_alive_10:
        lines.append(b"Connection: keep-alive\r\n")
    lines.append(b"\r\n")
    if not head:
        lines.append(response.body)
    return b"".join(lines)


class _Connection(asyncio.Protocol):
    """One client connection: reads requests one at a time, in order, and writes their answers."""

    def __init__(self, server: SparqlServer) -> None:
        self.server = server
        self.loop = server._loop
        self.buf = bytearray()
        self.head: Request | None = None
        self.busy = False
        self.closing = False
        self.lingering = 0
        self.reading = False  # the read deadline runs: a request has begun
        self.eof = False
        self.paused_writing = False
        self.transport: asyncio.Transport | None = None
        # One deadline at a time (idle, read or linger), checked by the server's sweep: a timer
        # per request would cost more than the rest of the request's handling.
        self.deadline = 0.0
        self.on_deadline: Any = None
        self.write_timer: asyncio.TimerHandle | None = None

    # -- connection events

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]
        conns = self.server._connections
        conns.add(self)
        if len(conns) > self.server.max_connections:
            self._answer(None, text(503, f"too many open connections (the limit is {self.server.max_connections}); "
                                         "try again shortly", (("Retry-After", "1"),)), close=True)
            return
        self._arm(self.server.idle_timeout_s, self._on_idle)

    def connection_lost(self, exc: Exception | None) -> None:
        self.server._connections.discard(self)
        self._disarm()
        if self.write_timer is not None:
            self.write_timer.cancel()
        self.transport = None
        self.closing = True

    def pause_writing(self) -> None:
        self.paused_writing = True
        self.write_timer = self.loop.call_later(self.server.write_timeout_s, self._on_write_timeout)

    def resume_writing(self) -> None:
        self.paused_writing = False
        if self.write_timer is not None:
            self.write_timer.cancel()
            self.write_timer = None
        if not self.busy and not self.closing:
            self._advance()

    def data_received(self, data: bytes) -> None:
        if self.lingering:
            self.lingering += len(data)
            if self.lingering > LINGER_BYTES and self.transport is not None:
                self.transport.abort()
            return
        if self.closing:
            return
        self.buf += data
        if self.busy or self.paused_writing:
            if len(self.buf) > MAX_HEAD_BYTES + MAX_BODY_BYTES and self.transport is not None:
                self.transport.pause_reading()
            return
        self._advance()

    def eof_received(self) -> bool | None:
        # A client that half-closes after its request still gets the answer, then the
        # connection closes; a request cut short by the end of file can never complete.
        self.eof = True
        if (self.lingering or not self.busy) and self.transport is not None:
            self.transport.close()
        return True

    # -- timers

    def _arm(self, seconds: float, callback: Any) -> None:
        self.deadline = self.loop.time() + seconds
        self.on_deadline = callback
        self.reading = callback == self._on_read_timeout

    def _disarm(self) -> None:
        self.deadline = 0.0
        self.on_deadline = None
        self.reading = False

    def _on_idle(self) -> None:
        if self.transport is not None and not self.busy:
            self.transport.close()

    def _on_read_timeout(self) -> None:
        if not self.busy:
            seconds = f"{self.server.read_timeout_s:g}"
            self._answer(None, text(408, f"the request did not arrive whole within {seconds} s"), close=True)

    def _on_write_timeout(self) -> None:
        if self.transport is not None:
            self.transport.abort()

    # -- requests

    def _advance(self) -> None:
        while not self.busy and not self.closing and not self.paused_writing:
            if self.head is None:
                # RFC 9112 2.2: blank lines before a request line are ignored.
                while self.buf[:2] == b"\r\n" or self.buf[:1] == b"\n":
                    del self.buf[: 2 if self.buf[:1] == b"\r" else 1]
                if not self.buf:
                    return
                if not self.reading:
                    self._arm(self.server.read_timeout_s, self._on_read_timeout)
                end, sep = _head_end(self.buf)
                if end < 0:
                    if len(self.buf) > MAX_HEAD_BYTES:
                        first = self.buf.find(b"\n")
                        if first < 0 or first > MAX_LINE_BYTES:
                            self._answer(None, text(414, f"request line over the limit of {MAX_LINE_BYTES} bytes"), close=True)
                        else:
                            self._answer(None, text(431, f"request head over the limit of {MAX_HEAD_BYTES} bytes"), close=True)
                    return
                raw = bytes(self.buf[:end])
                del self.buf[: end + sep]
                try:
                    self.head = parse_head(raw)
                except HttpError as exc:
                    self._answer(None, exc.response, close=True)
                    return
                if self.head.expect_continue and self.transport is not None:
                    self.transport.write(b"HTTP/1.1 100 Continue\r\n\r\n")
            req = self.head
            if len(self.buf) < req.length:
                return
            body = bytes(self.buf[: req.length])
            del self.buf[: req.length]
            self.head = None
            self._disarm()
            self.busy = True
            self._dispatch(req, body)

    def _dispatch(self, req: Request, body: bytes) -> None:
        try:
            result = self.server.route(req, body)
        except HttpError as exc:
            self._answer(req, exc.response, close=exc.close)
            return
        except Exception as exc:  # noqa: BLE001 - a bug still gives the client an answer
            log.exception("internal error on %s %s", req.method, req.path)
            self._answer(req, text(500, f"internal error: {type(exc).__name__}: {exc}"), close=True)
            return
        if isinstance(result, asyncio.Future):
            result.add_done_callback(lambda fut: self._answer_future(req, fut))
        else:
            self._answer(req, result)

    def _answer_future(self, req: Request, fut: asyncio.Future) -> None:
        if fut.cancelled() or fut.exception() is not None:
            self._answer(req, text(503, "the server is stopping"), close=True)
        else:
            self._answer(req, fut.result())

    def _answer(self, req: Request | None, response: Response, close: bool = False) -> None:
        self.busy = False
        if self.transport is None or self.lingering:
            return
        close = close or req is None or not req.keep_alive or self.eof or self.server._stopping
        self.transport.write(render(response, head=req is not None and req.method == "HEAD", close=close,
                                    keep_alive_10=req is not None and req.version == (1, 0) and not close))
        if log.isEnabledFor(logging.INFO):
            log.info("%s %s %d", req.method if req else "-", req.target[:200] if req else "-", response.status)
        if close:
            self._close(drain=response.status >= 400)
            return
        self._arm(self.server.idle_timeout_s, self._on_idle)
        self.transport.resume_reading()
        if self.buf:
            self._advance()

    def _close(self, drain: bool) -> None:
        self.closing = True
        self._disarm()
        transport = self.transport
        if transport is None:
            return
        if not drain or self.eof or not transport.can_write_eof():
            transport.close()  # nothing more can come (or nothing was left unread): no reset to fear
            return
        # Closing with unread bytes makes the kernel send a reset, which can destroy the
        # answer before the client reads it. So send the answer and an end of file, then
        # read and drop what the client still sends, for a bounded time.
        self.lingering = 1
        self.buf.clear()
        transport.write_eof()
        transport.resume_reading()
        self.deadline = self.loop.time() + LINGER_S
        self.on_deadline = transport.close


_BAD_PERCENT = re.compile(r"%(?![0-9A-Fa-f]{2})")


def _unquote(value: str) -> str:
    """``urllib.parse.unquote_plus`` with strict UTF-8, through C codecs where the text allows.

    A query is percent-encoded nearly char by char, and the pure-Python
    unquote costs more than the query's own parse. For ASCII text whose every
    ``%`` starts an escape, the escapes become ``\\xHH`` (backslashes first made
    escapes themselves) and the codecs do the rest.
    """
    if "%" not in value:
        return value.replace("+", " ")
    if value.isascii() and not _BAD_PERCENT.search(value):
        escaped = value.replace("\\", "%5C").replace("+", " ").replace("%", "\\x")
        return escaped.encode("ascii").decode("unicode_escape").encode("latin-1").decode("utf-8")
    return urllib.parse.unquote_plus(value, errors="strict")


def _parse_params(text_: str, where: str) -> dict[str, list[str]]:
    """``urllib.parse.parse_qs(text_, keep_blank_values=True)``, strict UTF-8, at most MAX_PARAMS fields.

    Examples
    --------
    >>> _parse_params("query=ASK%20%7B%7D&format=json&format=&x", "query string")
    {'query': ['ASK {}'], 'format': ['json', ''], 'x': ['']}
    """
    if not text_:
        return {}
    parts = text_.split("&")
    if len(parts) > MAX_PARAMS:
        raise HttpError(400, f"the {where} has more than {MAX_PARAMS} parameters")
    params: dict[str, list[str]] = {}
    try:
        for part in parts:
            if not part:
                continue
            name, _, value = part.partition("=")
            params.setdefault(_unquote(name), []).append(_unquote(value))
    except UnicodeDecodeError as exc:
        raise HttpError(400, f"the {where} is not valid UTF-8: {exc}") from None
    return params


def _single(params: Mapping[str, list[str]], name: str) -> str | None:
    values = params.get(name)
    if not values:
        return None
    if len(values) > 1:
        raise HttpError(400, f"the {name!r} parameter is given {len(values)} times; give it once")
    return values[0]


class SparqlServer:
    """The endpoint: a listening socket, the worker processes and the answer settings.

    Made by :func:`make_server`. Run it with :meth:`serve_forever` (in this
    thread) or :meth:`start` (in a new one); stop it with :meth:`shutdown`
    and free it with :meth:`server_close`, or use it as a context manager.
    """

    def __init__(
        self,
        address: tuple[str, int],
        store: ox.Store,
        knowledge_map: Any,
        *,
        timeout_s: float,
        max_results: int,
        workers: int,
        memory_mb: float | None,
        union_default_graph: bool,
        prefixes: Mapping[str, str] | None,
        page: str | os.PathLike[str] | None,
        max_connections: int,
        idle_timeout_s: float,
        read_timeout_s: float,
        write_timeout_s: float,
        preload_model: bool,
    ) -> None:
        self.page = None if page is None else Path(page)
        self.store = store
        self.knowledge_map = knowledge_map
        self.timeout_s = timeout_s
        self.max_results = max_results
        self.memory_mb = memory_mb
        self.union_default_graph = union_default_graph
        self.prefixes = dict(prefixes or {})
        self.idle_timeout_s = idle_timeout_s
        self.read_timeout_s = read_timeout_s
        self.write_timeout_s = write_timeout_s
        self.graphs = sorted(g.value for g in store.named_graphs() if isinstance(g, ox.NamedNode))
        self.triples = len(store)
        self.max_connections = self._descriptors_for(max_connections, workers)
        self._ontology_cache: dict[str, bytes] = {}
        self._connections: set[_Connection] = set()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._stopping = False
        self._started = threading.Event()
        self._stopped = threading.Event()
        self._thread: threading.Thread | None = None
        self.stopped_by: int | None = None
        # The zygote is forked before the listening socket exists and before any thread of
        # ours, so no worker holds the port and every fork is of a single-threaded process.
        self.zygote = Zygote(store, knowledge_map, self.prefixes, memory_mb, preload_model)
        try:
            self.pool = WorkerPool(self.zygote, workers, QUERY, memory_mb)
            self.answerer = WorkerPool(self.zygote, 1, ANSWER) if knowledge_map is not None else None
            self.socket = _listen(address)
        except BaseException:
            self.zygote.close()
            raise
        self.server_address = self.socket.getsockname()

    @staticmethod
    def _descriptors_for(max_connections: int, workers: int) -> int:
        # Each connection is one descriptor, each worker three; raise the soft limit where it is short.
        reserve = 3 * (workers + 1) + 64
        soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
        want = max_connections + reserve
        if soft != resource.RLIM_INFINITY and soft < want:
            new = want if hard == resource.RLIM_INFINITY else min(hard, want)
            try:
                resource.setrlimit(resource.RLIMIT_NOFILE, (new, hard))
                soft = new
            except (ValueError, OSError):
                pass
        if soft != resource.RLIM_INFINITY:
            max_connections = max(1, min(max_connections, soft - reserve))
        return max_connections

    @property
    def url(self) -> str:
        """The base URL, e.g. ``http://127.0.0.1:7878`` (the endpoint is ``url + "/sparql"``)."""
        host, port = self.server_address[:2]
        host = f"[{host}]" if ":" in str(host) else host
        return f"http://{host}:{port}"

    # -- running

    def serve_forever(self, handle_signals: bool = False) -> int | None:
        """Serve in this thread until :meth:`shutdown` (or, with ``handle_signals``, SIGINT or SIGTERM).

        Returns the signal that stopped the server, or ``None``.
        """
        loop = asyncio.new_event_loop()
        self._loop = loop
        try:
            loop.run_until_complete(self._main(handle_signals))
        finally:
            try:
                loop.run_until_complete(loop.shutdown_asyncgens())
            finally:
                loop.close()
                self._loop = None
                self._stopped.set()
        return self.stopped_by

    def start(self) -> str:
        """Serve from a new daemon thread; returns :attr:`url` once the server answers."""
        self._thread = threading.Thread(target=self.serve_forever, name="tsm-kg-server", daemon=True)
        self._thread.start()
        self._started.wait(30)
        return self.url

    async def _main(self, handle_signals: bool) -> None:
        loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        self.zygote.attach(loop)
        await self.pool.attach(loop)
        if self.answerer is not None:
            await self.answerer.attach(loop)
        server = await loop.create_server(lambda: _Connection(self), sock=self.socket, backlog=1024)
        sweep = loop.create_task(self._sweep())
        signals = (signal.SIGINT, signal.SIGTERM) if handle_signals else ()
        for sig in signals:
            # Set here even when the signal came ignored: a shell starts background jobs with
            # SIGINT ignored, and the server must still stop on it.
            loop.add_signal_handler(sig, self._on_signal, sig)
        self._started.set()
        try:
            await self._stop.wait()
        finally:
            self._stopping = True
            sweep.cancel()
            for sig in signals:
                loop.remove_signal_handler(sig)
            server.close()
            for conn in list(self._connections):
                if conn.transport is not None:
                    conn.transport.abort()
            self.pool.close()
            if self.answerer is not None:
                self.answerer.close()
            self.zygote.detach()
            await asyncio.sleep(0)

    async def _sweep(self) -> None:
        """Fire the connections' deadlines (idle, read, linger), a few times a second."""
        loop = asyncio.get_running_loop()
        period = min(0.25, self.idle_timeout_s / 4, self.read_timeout_s / 4, LINGER_S / 4)
        while True:
            await asyncio.sleep(period)
            now = loop.time()
            for conn in [c for c in self._connections if 0.0 < c.deadline <= now]:
                callback, conn.deadline = conn.on_deadline, 0.0
                conn.reading = False
                if callback is not None:
                    try:
                        callback()
                    except Exception:  # noqa: BLE001 - one connection's failure must not stop the sweep
                        log.exception("closing a connection past its deadline failed")

    def _on_signal(self, sig: int) -> None:
        self.stopped_by = sig
        if self._stop is not None:
            self._stop.set()

    def shutdown(self) -> None:
        """Stop serving (from any thread) and wait until the loop has ended."""
        loop, stop = self._loop, self._stop
        if loop is None or stop is None:
            return
        try:
            loop.call_soon_threadsafe(stop.set)
        except RuntimeError:  # the loop has just closed
            return
        if threading.current_thread() is not self._thread:
            self._stopped.wait(30)

    def server_close(self) -> None:
        """Close the socket and end every worker process (stops serving first if needed)."""
        self.shutdown()
        self.pool.close()
        if self.answerer is not None:
            self.answerer.close()
        self.zygote.close()
        self.socket.close()

    def __enter__(self) -> SparqlServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.server_close()

    # -- routes

    def route(self, req: Request, body: bytes) -> Response | asyncio.Future:
        """The answer to one request, or a future of it (queries and questions run in workers)."""
        path, method = req.path, req.method
        if path in ("/sparql", "/sparql/"):
            if method in ("GET", "HEAD"):
                params = _parse_params(req.query, "query string")
                return self._sparql(req, params, params)
            if method == "POST":
                return self._sparql_post(req, body)
            return self._refuse_method(method, "GET, POST, HEAD")
        if method not in ("GET", "HEAD"):
            if method == "POST" and path in ROUTES:
                raise HttpError(405, f"{path} answers GET only", (("Allow", "GET, HEAD"),))
            if method != "POST":
                return self._refuse_method(method, "GET, POST, HEAD")
            raise HttpError(404, f"no resource {path}; see / for the routes")
        params = _parse_params(req.query, "query string")
        accept = req.headers.get("accept")
        if path == "/ontology":
            return self.ontology(accept, tuple(params.get("format", ())))
        if path == "/ask":
            return self._ask(params)
        if path == "/index.html" or (path == "/" and self.page is not None
                                     and negotiate(accept, ("application/json", "text/html")) == "text/html"):
            return self.report_page()
        if path == "/":
            return self.describe(accept)
        raise HttpError(404, f"no resource {path[:200]}; see / for the routes")

    @staticmethod
    def _refuse_method(method: str, allow: str) -> Response:
        if method not in _KNOWN_METHODS:
            return text(501, f"method {method[:40]} is not implemented", (("Allow", allow),))
        return text(405, f"method {method} is not allowed; this endpoint is read-only", (("Allow", allow),))

    def _sparql_post(self, req: Request, body: bytes) -> Response | asyncio.Future:
        url_params = _parse_params(req.query, "query string")
        ctype, _, ctype_params = req.headers.get("content-type", "").partition(";")
        ctype = ctype.strip().lower()
        charset = re.search(r"charset\s*=\s*\"?([^\";\s]+)", ctype_params, re.IGNORECASE)
        if charset and charset.group(1).lower() not in ("utf-8", "utf8"):
            raise HttpError(415, f"charset {charset.group(1)[:40]!r} is not supported: SPARQL requests are UTF-8")
        if ctype == "application/x-www-form-urlencoded":
            try:
                form = _parse_params(body.decode("utf-8"), "form body")
            except UnicodeDecodeError as exc:
                raise HttpError(400, f"the form body is not valid UTF-8: {exc}") from None
            merged = {k: list(v) for k, v in url_params.items()}
            for key, values in form.items():
                merged.setdefault(key, []).extend(values)
            return self._sparql(req, merged, merged)
        if ctype == "application/sparql-query":
            if "query" in url_params:
                raise HttpError(400, "a POSTed query body must not also carry a 'query' URL parameter")
            try:
                query = body.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise HttpError(400, f"the query body is not valid UTF-8: {exc}") from None
            return self._sparql(req, {**url_params, "query": [query]}, url_params)
        if ctype == "application/sparql-update":
            raise HttpError(403, policy.READ_ONLY_MESSAGE)
        if not ctype:
            raise HttpError(400, "a POST to /sparql needs a Content-Type: application/x-www-form-urlencoded or "
                                 "application/sparql-query")
        raise HttpError(415, f"unsupported Content-Type {ctype[:80]!r}; use application/x-www-form-urlencoded or "
                             "application/sparql-query")

    def _sparql(self, req: Request, params: Mapping[str, list[str]],
                dataset: Mapping[str, list[str]]) -> Response | asyncio.Future:
        if "update" in params or "using-graph-uri" in params or "using-named-graph-uri" in params:
            raise HttpError(403, policy.READ_ONLY_MESSAGE)
        query = _single(params, "query")
        if query is None:
            raise HttpError(400, "missing the 'query' parameter (GET /sparql?query=..., or POST a form or "
                                 "application/sparql-query body)")
        accept = req.headers.get("accept")
        formats = tuple(params.get("format", ()))[:8]
        q = Query(
            query,
            choose("solutions", accept, formats),
            choose("graph", accept, formats),
            tuple(dataset["default-graph-uri"]) if "default-graph-uri" in dataset else None,
            tuple(dataset["named-graph-uri"]) if "named-graph-uri" in dataset else None,
            self.union_default_graph,
            self.max_results,
        )
        return self.pool.submit(encode_query(q), self.timeout_s)

    def _ask(self, params: Mapping[str, list[str]]) -> Response | asyncio.Future:
        if self.answerer is None:
            raise HttpError(404, "this server was given a bare store: /ask needs a knowledge map (tsm-kg serve PATH)")
        question = _single(params, "q")
        if question is None or not question.strip():
            raise HttpError(400, "missing the 'q' parameter: /ask?q=where is the bed")
        here = _single(params, "here") or None
        frame = _frame(json.dumps([question, here], ensure_ascii=False).encode("utf-8"))
        return self.answerer.submit(frame, self.timeout_s)

    def ontology(self, accept: str | None, formats: Sequence[str] = ()) -> Response:
        """The ontology document, Turtle by default, other RDF syntaxes by Accept."""
        media = choose("graph", accept, tuple(formats)[:8])
        if media is None:
            return not_acceptable(GRAPH_TYPES)
        if media not in self._ontology_cache:
            from tsm_kg.resources import data_file

            try:
                path = data_file("ontology", "tsm.ttl")
            except TsmError as exc:
                return text(404, str(exc))
            if media == "text/turtle":
                self._ontology_cache[media] = path.read_bytes()
            else:
                triples = [q.triple for q in ox.parse(path=str(path), format=ox.RdfFormat.TURTLE)]
                self._ontology_cache[media] = ox.serialize(triples, format=rdf_format(media))
        return Response(200, content_type(media), self._ontology_cache[media])

    def report_page(self) -> Response:
        """The build's ``index.html`` (read on every request, so a rebuild shows at once)."""
        if self.page is None:
            raise HttpError(404, "no report page: serve a build folder that holds index.html")
        try:
            body = self.page.read_bytes()
        except OSError as exc:
            return text(404, f"{self.page}: {exc.strerror or exc}")
        return Response(200, "text/html; charset=utf-8", body)

    def describe(self, accept: str | None) -> Response:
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
            "workers": self.pool.size,
            "memory_mb": self.memory_mb,
            "max_connections": self.max_connections,
            "result_formats": list(SOLUTION_TYPES),
            "graph_formats": list(GRAPH_TYPES),
            "questions": self.answerer is not None,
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
            return Response(200, "text/html; charset=utf-8", page.encode("utf-8"))
        return Response(200, "application/json", json.dumps(info, indent=2).encode("utf-8"))


def _listen(address: tuple[str, int]) -> socket.socket:
    host, port = address
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as exc:
        raise ServerError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None
    family, _, _, _, sockaddr = infos[0]
    sock = socket.socket(family, socket.SOCK_STREAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(sockaddr)
        sock.listen(1024)
    except OSError as exc:
        sock.close()
        raise ServerError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from None
    sock.setblocking(False)
    return sock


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


def _check_number(name: str, value: Any, low: float, high: float | None = None, *, whole: bool = False) -> None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and value == value
    if ok and whole:
        ok = float(value).is_integer()
    if ok:
        ok = value >= low if high is None else low <= value <= high
    if not ok:
        def show(x: float) -> str:
            return str(int(x)) if float(x).is_integer() else f"{x:g}"

        span = f">= {show(low)}" if high is None else f"from {show(low)} to {show(high)}"
        kind = "a whole number" if whole else "a number"
        raise ServerError(f"{name} must be {kind} {span}, not {value!r}")


def make_server(
    knowledge_map_or_store: Any,
    host: str = "127.0.0.1",
    port: int = 7878,
    *,
    timeout_s: float = 10.0,
    max_results: int = 10000,
    workers: int | None = None,
    memory_mb: float | None = 1024,
    union_default_graph: bool = True,
    prefixes: Mapping[str, str] | None = None,
    page: str | os.PathLike[str] | None = None,
    max_connections: int = 512,
    idle_timeout_s: float = 15.0,
    read_timeout_s: float = 10.0,
    write_timeout_s: float = 30.0,
    preload_model: bool = False,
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
        Time limit of one query or question, waiting for a free worker
        included; past it the worker is killed and the client gets 503.
    max_results : int
        The most solutions (or triples) one answer carries.
    workers : int, optional
        Queries that may run at once, 1 to 64 (default: twice the CPU count).
    memory_mb : float or None
        What a query worker may add to its address space; past it the query
        gets 503 and a fresh worker takes its place (None: no limit).
    union_default_graph : bool
        Whether the default graph is the union of every named graph (the TSM
        graphs), unless the request names its dataset.
    prefixes : mapping, optional
        Prefixes every query may use without declaring them.
    page : path-like, optional
        An HTML page (a build's ``index.html``) served at ``/index.html``,
        and at ``/`` to browsers.
    max_connections : int
        Connections open at once; more get 503.
    idle_timeout_s, read_timeout_s, write_timeout_s : float
        How long a keep-alive connection may idle, a request may take to
        arrive whole, and a client may leave its answer unread.
    preload_model : bool
        Whether the answerer loads the offline sentence model at start
        (where it is installed), so the first fallback question is quick.

    Returns
    -------
    SparqlServer
    """
    _check_number("the query time limit (seconds)", timeout_s, 0.001, 86400.0)
    _check_number("max_results", max_results, 1, MAX_RESULTS, whole=True)
    if workers is not None:
        _check_number("workers", workers, 1, MAX_WORKERS, whole=True)
    if memory_mb is not None:
        _check_number("the worker memory limit (MB)", memory_mb, 16, 1 << 22)
    _check_number("the port", port, 0, 65535, whole=True)
    _check_number("max_connections", max_connections, 1, 1 << 20, whole=True)
    for name, value in (("idle_timeout_s", idle_timeout_s), ("read_timeout_s", read_timeout_s),
                        ("write_timeout_s", write_timeout_s)):
        _check_number(name, value, 0.001, 86400.0)
    store, km = _unwrap(knowledge_map_or_store)
    if workers is None:
        workers = min(MAX_WORKERS, 2 * (os.cpu_count() or 1))
    return SparqlServer(
        (host, int(port)),
        store,
        km,
        timeout_s=float(timeout_s),
        max_results=int(max_results),
        workers=int(workers),
        memory_mb=None if memory_mb is None else float(memory_mb),
        union_default_graph=union_default_graph,
        prefixes=prefixes,
        page=page,
        max_connections=int(max_connections),
        idle_timeout_s=float(idle_timeout_s),
        read_timeout_s=float(read_timeout_s),
        write_timeout_s=float(write_timeout_s),
        preload_model=preload_model,
    )


def serve(
    tsm: Any,
    host: str = "127.0.0.1",
    port: int = 7878,
    *,
    page_dir: str | os.PathLike[str] | None = None,
    ready: Any = None,
    **settings: Any,
) -> int | None:
    """Serve a TSM until SIGINT or SIGTERM; returns the signal that stopped it.

    ``page_dir`` is a build folder whose ``index.html`` becomes the report
    page. ``ready``, if given, is called with the base URL once the server
    listens. Other keywords are :func:`make_server`'s settings; the TSM
    ontology's prefixes (``tsm:``, ``bot:``, ...) are predeclared.
    """
    from tsm_kg.api import KnowledgeMap
    from tsm_kg.io.rdf.vocab import PREFIXES

    page = None if page_dir is None else Path(page_dir) / "index.html"
    settings.setdefault("prefixes", PREFIXES)
    settings.setdefault("preload_model", True)
    server = make_server(KnowledgeMap(tsm), host, port, page=page if page is not None and page.is_file() else None,
                         **settings)
    try:
        if ready is not None:
            ready(server.url)
        return server.serve_forever(handle_signals=threading.current_thread() is threading.main_thread())
    finally:
        server.server_close()

"""Hostile HTTP requests against a running endpoint: every answer well formed, no traceback, still up.

Hypothesis builds request lines, header fields and bodies that break the
rules in the ways a parser can be fooled by: methods and targets of
odd bytes, versions that are not HTTP/1.x, bare CR and LF line ends, NUL
and other control bytes, folded and nameless headers, Content-Length
repeated, negative, signed, huge or wrong, Transfer-Encoding beside it,
Expect, and SPARQL texts made of keywords (SERVICE and LOAD among them)
for the routes that run queries. Each case goes over a raw socket; the
bytes that come back must be zero or more complete HTTP/1.1 answers (a
status line, header lines, exactly Content-Length bytes of body), never
a 500, and nothing may reach the log at ERROR level or with a traceback.

The default run is short; ``TSM_KG_FUZZ_EXAMPLES=N`` makes it longer, and
``bench/fuzz_server.py`` runs thousands of cases and prints how many held.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import socket
import urllib.parse

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tsm_kg.server import make_server

EXAMPLES = int(os.environ.get("TSM_KG_FUZZ_EXAMPLES", "60"))

METHODS = [b"GET", b"POST", b"HEAD", b"PUT", b"DELETE", b"OPTIONS", b"PATCH", b"TRACE", b"CONNECT", b"BREW",
           b"get", b"G\x00T", b"POST ", b"", b"\xff\xfe"]
PATHS = [b"/sparql", b"/sparql/", b"/ask", b"/ontology", b"/", b"/index.html", b"/nowhere", b"*", b"sparql",
         b"http://x/sparql", b"/%00", b"/sparql#frag", b"//", b"/" + b"a" * 9000]
VERSIONS = [b"HTTP/1.1", b"HTTP/1.0", b"HTTP/2.0", b"HTTP/0.9", b"HTTP/1.10", b"http/1.1", b"HTTP/1", b"", b"HTTP/1.1 x"]
NAMES = [b"Host", b"Content-Length", b"Transfer-Encoding", b"Content-Type", b"Accept", b"Connection", b"Expect",
         b"content-length", b"X-Any", b"Bad Name", b"", b" Host", b"Host ", b"\x00", b"Accept\t"]
VALUES = [b"x", b"0", b"5", b"-5", b"+5", b"5, 5", b"0x10", b"99999999999999999999", b"1048577", b"chunked",
          b"gzip, chunked", b"close", b"keep-alive", b"100-continue", b"application/sparql-query",
          b"application/x-www-form-urlencoded", b"text/csv;q=0.5, */*;q=nan", b"a\rb", b"a\x00b", b"\xe9\xff",
          b"application/sparql-query; charset=latin-1", b"text/turtle;q=0"]
LINE_ENDS = [b"\r\n", b"\n", b"\r", b"\r\r\n"]
KEYWORDS = ["SELECT", "ASK", "CONSTRUCT", "DESCRIBE", "WHERE", "{", "}", "?s", "?p", "?o", "SERVICE", "SILENT",
            "<http://127.0.0.1:9/x>", "LOAD", "INSERT", "DATA", "FROM", "NAMED", "GRAPH", "LIMIT", "10", "OFFSET",
            "FILTER", "(", ")", "GROUP_CONCAT", "COUNT", "*", ".", ";", '"SERVICE"', "#", "\n", "PREFIX", "ex:",
            "\\u0053ERVICE", "VALUES", "OPTIONAL", "UNION", "'", '"""']


@st.composite
def sparql_texts(draw) -> str:
    return " ".join(draw(st.lists(st.sampled_from(KEYWORDS), max_size=14)))


@st.composite
def targets(draw) -> bytes:
    path = draw(st.sampled_from(PATHS))
    if draw(st.booleans()):
        fields = draw(st.lists(st.tuples(st.sampled_from(["query", "q", "format", "default-graph-uri", "update", "here",
                                                           "named-graph-uri", "%zz", ""]),
                                         st.one_of(sparql_texts(), st.text(max_size=20))), max_size=4))
        query = "&".join(f"{urllib.parse.quote(k, safe='%')}={urllib.parse.quote(v)}" for k, v in fields)
        if draw(st.booleans()):
            query += draw(st.sampled_from(["%", "%G1", "%ff%fe", "&&", "=", "+", "%C3"]))
        path += b"?" + query.encode("ascii")
    return path


ROUTES = [b"/sparql", b"/sparql/", b"/ask", b"/ontology", b"/", b"/index.html"]
ACCEPTS = [b"*/*", b"application/sparql-results+json", b"text/csv", b"text/tab-separated-values",
           b"application/sparql-results+xml", b"text/turtle", b"application/ld+json", b"application/rdf+xml",
           b"image/png", b"text/*;q=0.2, application/json", b"text/csv;q=oops", b""]


@st.composite
def broken_request(draw) -> bytes:
    """A request broken anywhere: request line, line ends, header names and values, framing."""
    end = draw(st.sampled_from(LINE_ENDS)) if draw(st.integers(0, 4)) == 0 else b"\r\n"
    line = draw(st.sampled_from(METHODS)) + b" " + draw(targets()) + b" " + draw(st.sampled_from(VERSIONS))
    if draw(st.integers(0, 5)) == 0:
        line = draw(st.binary(max_size=40))
    headers = [(b"Host", b"x")] if draw(st.integers(0, 5)) else []
    headers += draw(st.lists(st.tuples(st.sampled_from(NAMES), st.one_of(st.sampled_from(VALUES),
                                                                          st.binary(max_size=12))), max_size=5))
    body = draw(st.one_of(sparql_texts().map(lambda t: t.encode("utf-8")), st.binary(max_size=64)))
    if draw(st.booleans()):
        headers.append((b"Content-Length", str(len(body) + draw(st.integers(-3, 3))).encode()))
    text = line + end + b"".join(n + b":" + (b" " if draw(st.booleans()) else b"") + v + end for n, v in headers)
    if draw(st.integers(0, 6)) == 0:
        text += b" folded" + end
    return text + end + body


@st.composite
def plausible_request(draw) -> bytes:
    """A well-framed request to a real route with hostile contents: odd SPARQL, parameters, Accept."""
    method = draw(st.sampled_from([b"GET", b"HEAD", b"POST"]))
    path = draw(st.sampled_from(ROUTES))
    query = draw(sparql_texts())
    params = {"query": query} if draw(st.integers(0, 3)) else {}
    if path == b"/ask":
        params = {"q": draw(st.one_of(st.text(max_size=30), sparql_texts()))}
    for name in draw(st.lists(st.sampled_from(["format", "default-graph-uri", "named-graph-uri", "here", "update"]),
                              max_size=3)):
        params[name] = draw(st.sampled_from(["json", "csv", "tsv", "xml", "turtle", "", "http://127.0.0.1:9/g",
                                             "not an iri", "text/csv"]))
    headers = [(b"Host", b"x"), (b"Accept", draw(st.sampled_from(ACCEPTS)))]
    body = b""
    if method == b"POST":
        kind = draw(st.sampled_from([b"application/sparql-query", b"application/x-www-form-urlencoded",
                                     b"application/sparql-update", b"text/plain", b"application/sparql-query; charset=utf-16"]))
        body = (query.encode("utf-8") if kind.startswith(b"application/sparql-query")
                else urllib.parse.urlencode(params).encode("ascii"))
        headers += [(b"Content-Type", kind), (b"Content-Length", str(len(body)).encode())]
        target = path
    else:
        target = path + (b"?" + urllib.parse.urlencode(params).encode("ascii") if params else b"")
    if draw(st.integers(0, 3)) == 0:
        headers.append((b"Connection", draw(st.sampled_from([b"close", b"keep-alive", b"upgrade, close"]))))
    return method + b" " + target + b" HTTP/1.1\r\n" + b"".join(n + b": " + v + b"\r\n" for n, v in headers) + b"\r\n" + body


@st.composite
def hostile_requests(draw) -> bytes:
    """One to three requests on one connection, pipelined: plausible ones and broken ones."""
    return b"".join(draw(st.lists(st.one_of(plausible_request(), broken_request()), min_size=1, max_size=3)))


class Harness:
    """A running endpoint and what its loggers said."""

    def __init__(self, **kwargs) -> None:
        from tsm_kg.api import KnowledgeMap
        from tsm_kg.io.tsmfile import read_tsm
        from tsm_kg.resources import package_file

        # The demo house, so that /ask answers too; the answerer is forked with the sentence
        # model switched off, as the question tests run it.
        km = KnowledgeMap(read_tsm(package_file("demo_tsm.json")))
        saved = os.environ.get("TSM_KG_EMBEDDINGS")
        os.environ["TSM_KG_EMBEDDINGS"] = "0"
        try:
            self.server = make_server(km, port=0, workers=2, timeout_s=5.0, read_timeout_s=2.0, idle_timeout_s=2.0,
                                      **kwargs)
        finally:
            if saved is None:
                del os.environ["TSM_KG_EMBEDDINGS"]
            else:
                os.environ["TSM_KG_EMBEDDINGS"] = saved
        self.server.start()
        self.records: list[logging.LogRecord] = []
        self.handler = logging.Handler(logging.DEBUG)
        self.handler.emit = self.records.append  # type: ignore[method-assign]
        for name in ("tsm_kg.server", "asyncio"):
            logger = logging.getLogger(name)
            logger.addHandler(self.handler)
            logger.setLevel(logging.DEBUG)
        self.tried = 0
        self.held = 0

    def close(self) -> None:
        for name in ("tsm_kg.server", "asyncio"):
            logging.getLogger(name).removeHandler(self.handler)
        self.server.server_close()

    def exchange(self, raw: bytes) -> bytes:
        """Send ``raw``, end the sending side, and read until the server closes."""
        with socket.create_connection(self.server.server_address[:2], timeout=15) as sock:
            with contextlib.suppress(BrokenPipeError, ConnectionResetError):
                sock.sendall(raw)
                sock.shutdown(socket.SHUT_WR)
            reply = b""
            with contextlib.suppress(ConnectionResetError):
                while chunk := sock.recv(65536):
                    reply += chunk
        return reply

    def bad_records(self) -> list[str]:
        return [r.getMessage() for r in self.records if r.levelno >= logging.ERROR or r.exc_info]


_STATUS_LINE = re.compile(rb"HTTP/1\.1 ([1-5][0-9][0-9]) [^\r\n]*\r\n")


def answers_in(reply: bytes, heads: int = 0) -> list[int]:
    """The statuses of the complete HTTP/1.1 answers ``reply`` consists of; AssertionError if it is not that.

    Up to ``heads`` answers may stop after their head, as an answer to HEAD does: the head
    announces the length of a body it does not send.
    """
    statuses = []
    at = 0
    while at < len(reply):
        m = _STATUS_LINE.match(reply, at)
        assert m, f"not an HTTP/1.1 status line at byte {at}: {reply[at:at + 80]!r}"
        head_end = reply.find(b"\r\n\r\n", m.start())
        assert head_end > 0, f"an answer head that never ends: {reply[at:at + 200]!r}"
        fields = reply[m.end():head_end].split(b"\r\n") if head_end > m.end() else []
        lengths = [f.split(b":", 1)[1].strip() for f in fields if f.lower().startswith(b"content-length:")]
        status = int(m.group(1))
        at = head_end + 4
        if status == 100:
            assert not lengths
        else:
            assert len(lengths) == 1 and lengths[0].isdigit(), f"an answer without one Content-Length: {fields!r}"
            if heads and int(lengths[0]) and (at == len(reply) or reply.startswith(b"HTTP/1.1 ", at)):
                heads -= 1
            else:
                at += int(lengths[0])
                assert at <= len(reply), "a body shorter than its Content-Length"
        statuses.append(status)
    return statuses


def exercise(harness: Harness, raw: bytes) -> list[int]:
    """One case: the checks every answer must pass; returns the statuses."""
    harness.tried += 1
    reply = harness.exchange(raw)
    statuses = answers_in(reply, heads=raw.count(b"HEAD "))
    assert 500 not in statuses, reply[:300]
    assert harness.bad_records() == []
    harness.held += 1
    return statuses


@pytest.fixture(scope="module")
def harness():
    h = Harness()
    yield h
    h.close()


@settings(max_examples=EXAMPLES, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow, HealthCheck.data_too_large])
@given(raw=hostile_requests())
def test_hostile_requests_get_well_formed_answers(harness, raw):
    exercise(harness, raw)


def test_after_the_hostile_requests_the_server_answers_and_logged_no_error(harness):
    assert harness.tried >= min(EXAMPLES, 10) and harness.held == harness.tried
    reply = harness.exchange(b"GET /sparql?query=ASK%7B%3Fs%20%3Fp%20%3Fo%7D&format=csv HTTP/1.1\r\nHost: x\r\n\r\n")
    assert answers_in(reply) == [200] and reply.endswith(b"\r\n\r\ntrue")
    reply = harness.exchange(b"GET /ask?q=where+is+the+bed HTTP/1.1\r\nHost: x\r\n\r\n")
    assert answers_in(reply) == [200] and b'"intent": "where"' in reply
    assert harness.bad_records() == []
    assert len(harness.server.pool.worker_pids) == 2


def test_a_well_framed_request_always_gets_exactly_one_answer(harness):
    # The oracle of the checks above: hand-made requests, each complete, each one answer.
    cases = {
        b"GET / HTTP/1.1\r\nHost: x\r\n\r\n": [200],
        b"POST /sparql HTTP/1.1\r\nHost: x\r\nContent-Length: 6\r\nContent-Type: application/sparql-query\r\n\r\nASK {}": [200],
        b"PUT /sparql HTTP/1.1\r\nHost: x\r\nContent-Length: 1\r\n\r\nx": [405],
        b"BREW /sparql HTTP/1.1\r\nHost: x\r\n\r\n": [501],
        b"GET /sparql?query=SELECT%20*%20%7BSERVICE%20%3Chttp://127.0.0.1:9/%3E%7B%7D%7D HTTP/1.1\r\nHost: x\r\n\r\n": [400],
        b"POST /sparql HTTP/1.1\r\nHost: x\r\nContent-Length: 3\r\nExpect: 100-continue\r\n"
        b"Content-Type: application/sparql-query\r\n\r\nASK": [100, 400],
    }
    for raw, expected in cases.items():
        assert exercise(harness, raw) == expected, raw

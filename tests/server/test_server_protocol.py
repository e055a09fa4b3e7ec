"""Protocol conformance of the endpoint, modelled on the W3C SPARQL 1.1 Protocol test manifest.

The manifest (rdf-tests, ``sparql/sparql11/protocol/manifest.ttl``) has 34
cases and no runner. Each is re-stated here as a raw HTTP exchange over
loopback with ``http.client`` against data of our own (the manifest's
``kasei.us`` graphs become the two graphs of ``two_maps.trig``):

Covered as written (query side):
  query_get, query_post_form, query_post_direct,
  query_dataset_default_graph, query_dataset_default_graphs_get,
  query_dataset_default_graphs_post, query_dataset_named_graphs_post,
  query_dataset_named_graphs_get, query_dataset_full, query_multiple_dataset,
  query_content_type_select, query_content_type_ask,
  query_content_type_describe, query_content_type_construct,
  bad_query_method, bad_multiple_queries, bad_query_wrong_media_type,
  bad_query_missing_form_type, bad_query_missing_direct_type,
  bad_query_non_utf8, bad_query_syntax.
Covered as refusals, because the endpoint is read-only (each must give a 4xx
and leave the data untouched):
  update_dataset_default_graph, update_dataset_default_graphs,
  update_dataset_named_graphs, update_dataset_full, update_post_form,
  update_post_direct, update_base_uri, bad_update_get, bad_multiple_updates,
  bad_update_wrong_media_type, bad_update_missing_form_type,
  bad_update_non_utf8, bad_update_syntax, bad_update_dataset_conflict.
"""

from __future__ import annotations

import contextlib
import http.client
import json
import socket
import threading
import urllib.parse
from pathlib import Path

import pyoxigraph as ox
import pytest

from tsm_kg.server import GRAPH_TYPES, SOLUTION_TYPES, make_server
from tsm_kg.server.negotiate import negotiate

DATA = Path(__file__).resolve().parents[1] / "data" / "kg" / "two_maps.trig"
GA = "https://example.org/graph/house_a"
GB = "https://example.org/graph/house_b"
A1 = "https://example.org/map/a_room_1"
B1 = "https://example.org/map/b_room_1"
Q = urllib.parse.quote


@pytest.fixture(scope="module")
def server():
    store = ox.Store()
    store.load(path=str(DATA), format=ox.RdfFormat.TRIG)
    srv = make_server(store, port=0, workers=2)
    thread = threading.Thread(target=srv.serve_forever, daemon=True)
    thread.start()
    yield srv
    srv.shutdown()
    srv.server_close()
    thread.join(5)


def call(server, method: str, path: str, body: bytes | str | None = None, headers: dict | None = None):
    """One raw request; returns (status, headers, body)."""
    conn = http.client.HTTPConnection(*server.server_address[:2], timeout=30)
    try:
        if isinstance(body, str):
            body = body.encode("utf-8")
        # http.client would add a form Content-Type for none: send exactly what the case says.
        conn.putrequest(method, path, skip_accept_encoding=True)
        for name, value in (headers or {}).items():
            conn.putheader(name, value)
        if body is not None:
            conn.putheader("Content-Length", str(len(body)))
        conn.endheaders(body)
        response = conn.getresponse()
        return response.status, {k.lower(): v for k, v in response.getheaders()}, response.read()
    finally:
        conn.close()


def boolean(headers, body) -> bool:
    ctype = headers["content-type"].split(";")[0]
    assert ctype in ("application/sparql-results+json", "application/sparql-results+xml")
    parsed = ox.parse_query_results(body, format=ox.QueryResultsFormat.from_media_type(ctype))
    assert isinstance(parsed, ox.QueryBoolean)
    return bool(parsed)


def direct(server, query: str, url_params: str = "", accept: str | None = None):
    headers = {"Content-Type": "application/sparql-query"}
    if accept:
        headers["Accept"] = accept
    return call(server, "POST", "/sparql" + (("?" + url_params) if url_params else ""), query, headers)


FORM = {"Content-Type": "application/x-www-form-urlencoded"}

# --------------------------------------------------------------------------- positive cases


def test_query_get(server):
    status, headers, body = call(server, "GET", "/sparql?query=ASK%20%7B%7D")
    assert status == 200 and boolean(headers, body) is True


def test_query_post_form(server):
    status, headers, body = call(server, "POST", "/sparql/", "query=ASK%20%7B%7D", FORM)
    assert status == 200 and boolean(headers, body) is True


def test_query_post_direct(server):
    status, headers, body = direct(server, "ASK {}")
    assert status == 200 and boolean(headers, body) is True


def test_query_dataset_default_graph(server):
    status, headers, body = direct(server, f"ASK {{ <{A1}> ?p ?o }}", f"default-graph-uri={Q(GA, safe='')}")
    assert status == 200 and boolean(headers, body) is True
    status, headers, body = direct(server, f"ASK {{ <{A1}> ?p ?o }}", f"default-graph-uri={Q(GB, safe='')}")
    assert status == 200 and boolean(headers, body) is False


def test_query_dataset_default_graphs_get(server):
    query = f"ASK {{ <{A1}> a ?type . <{B1}> a ?type . }}"
    path = "/sparql?" + urllib.parse.urlencode([("query", query), ("default-graph-uri", GA), ("default-graph-uri", GB)])
    status, headers, body = call(server, "GET", path)
    assert status == 200 and boolean(headers, body) is True


def test_query_dataset_default_graphs_post(server):
    query = f"ASK {{ <{A1}> ?p ?o . <{B1}> ?p ?o }}"
    params = urllib.parse.urlencode([("default-graph-uri", GA), ("default-graph-uri", GB)])
    status, headers, body = direct(server, query, params)
    assert status == 200 and boolean(headers, body) is True


def test_query_dataset_named_graphs_get(server):
    query = f"ASK {{ GRAPH ?g1 {{ <{A1}> a ?type }} GRAPH ?g2 {{ <{B1}> a ?type }} }}"
    path = "/sparql?" + urllib.parse.urlencode([("query", query), ("named-graph-uri", GA), ("named-graph-uri", GB)])
    status, headers, body = call(server, "GET", path)
    assert status == 200 and boolean(headers, body) is True
    # Only house_a named: no graph holds b_room_1.
    path = "/sparql?" + urllib.parse.urlencode([("query", query), ("named-graph-uri", GA)])
    assert boolean(*call(server, "GET", path)[1:]) is False


def test_query_dataset_named_graphs_post(server):
    params = urllib.parse.urlencode([("named-graph-uri", GA), ("named-graph-uri", GB)])
    status, headers, body = direct(server, "ASK { GRAPH ?g { ?s ?p ?o } }", params)
    assert status == 200 and boolean(headers, body) is True


def test_query_dataset_full(server):
    # Default graph house_b, named graph house_a: ?g can only be house_a, ?x only from house_b.
    params = urllib.parse.urlencode([("default-graph-uri", GB), ("named-graph-uri", GA)])
    query = "SELECT DISTINCT ?g ?x WHERE { ?x ?y ?o GRAPH ?g { ?s ?p ?o } }"
    status, headers, body = direct(server, query, params, accept="application/sparql-results+json")
    assert status == 200
    rows = json.loads(body)["results"]["bindings"]
    assert rows and {r["g"]["value"] for r in rows} == {GA}
    assert all(r["x"]["value"].startswith("https://example.org/map/b_") for r in rows)


def test_query_multiple_dataset(server):
    # The protocol's dataset overrides the query's FROM (SPARQL 1.1 Protocol 2.1.4).
    query = f"ASK FROM <{GA}> {{ <{B1}> ?p ?o }}"
    status, headers, body = direct(server, query, f"default-graph-uri={Q(GB, safe='')}")
    assert status == 200 and boolean(headers, body) is True


def test_query_content_type_select(server):
    status, headers, _ = direct(server, "SELECT (1 AS ?value) {}")
    assert status == 200 and headers["content-type"].split(";")[0] in SOLUTION_TYPES


def test_query_content_type_ask(server):
    status, headers, _ = direct(server, "ASK {}")
    assert status == 200 and headers["content-type"] in ("application/sparql-results+json", "application/sparql-results+xml")


def test_query_content_type_describe(server):
    status, headers, body = direct(server, "DESCRIBE <http://example.org/>")
    assert status == 200 and headers["content-type"].split(";")[0] in ("application/rdf+xml", "text/turtle")


def test_query_content_type_construct(server):
    status, headers, body = direct(server, "CONSTRUCT { <http://ex/s> <http://ex/p> 1 } WHERE {}")
    assert status == 200 and headers["content-type"].startswith("text/turtle")
    triples = list(ox.parse(body, format=ox.RdfFormat.TURTLE))
    assert [str(t.triple) for t in triples] == ['<http://ex/s> <http://ex/p> "1"^^<http://www.w3.org/2001/XMLSchema#integer>']


# --------------------------------------------------------------------------- negative cases


def test_bad_query_method(server):
    for method in ("PUT", "DELETE", "PATCH"):
        status, headers, body = call(server, method, "/sparql?query=ASK%20%7B%7D")
        assert status == 405 and "GET" in headers["allow"] and b"read-only" in body


def test_bad_multiple_queries(server):
    status, _, body = call(server, "GET", "/sparql?query=ASK%20%7B%7D&query=SELECT%20%2A%20%7B%7D")
    assert status == 400 and b"'query' parameter is given 2 times" in body
    status, _, body = call(server, "POST", "/sparql?query=ASK%20%7B%7D", "ASK {}", {"Content-Type": "application/sparql-query"})
    assert status == 400 and b"must not also carry" in body


def test_bad_query_wrong_media_type(server):
    status, _, body = call(server, "POST", "/sparql/", "ASK {}", {"Content-Type": "text/plain"})
    assert status == 415 and b"'text/plain'" in body


def test_bad_query_missing_form_type(server):
    status, _, body = call(server, "POST", "/sparql/", "query=ASK%20%7B%7D")
    assert status == 400 and b"needs a Content-Type" in body


def test_bad_query_missing_direct_type(server):
    status, _, body = call(server, "POST", "/sparql/", "ASK {}")
    assert status == 400 and b"needs a Content-Type" in body


def test_bad_query_non_utf8(server):
    status, _, body = call(server, "POST", "/sparql/", "ASK {}".encode("utf-16"),
                           {"Content-Type": "application/sparql-query; charset=UTF-16"})
    assert status == 415 and b"UTF-16" in body
    # Without the charset label the bytes themselves are refused.
    status, _, body = call(server, "POST", "/sparql/", "ASK {}".encode("utf-16"), {"Content-Type": "application/sparql-query"})
    assert status == 400 and b"not valid UTF-8" in body
    status, _, body = call(server, "GET", "/sparql?query=ASK%20%7B%FF%7D")
    assert status == 400 and b"not valid UTF-8" in body


def test_bad_query_syntax(server):
    status, headers, body = call(server, "GET", "/sparql?query=ASK%20%7B")
    # The parser's own message, with its position.
    assert status == 400 and headers["content-type"].startswith("text/plain")
    assert body.startswith(b"query syntax error: error at 1:")


def test_missing_query(server):
    status, _, body = call(server, "GET", "/sparql")
    assert status == 400 and b"missing the 'query' parameter" in body
    status, _, body = call(server, "POST", "/sparql", "format=json", FORM)
    assert status == 400 and b"missing the 'query' parameter" in body


# --------------------------------------------------------------------------- updates are refused

UPDATES = {
    "update_post_form": ("POST", "/sparql", "update=" + Q("CLEAR ALL"), FORM),
    "update_post_direct": ("POST", "/sparql", "CLEAR ALL", {"Content-Type": "application/sparql-update"}),
    "update_dataset_default_graph": ("POST", "/sparql?using-graph-uri=" + Q(GA, safe=""),
                                     f"INSERT {{ GRAPH <{GB}> {{ ?s a <http://ex/X> }} }} WHERE {{ ?s ?p ?o }}",
                                     {"Content-Type": "application/sparql-update"}),
    "update_dataset_default_graphs": ("POST", "/sparql?using-graph-uri=" + Q(GA, safe="") + "&using-graph-uri=" + Q(GB, safe=""),
                                      "CLEAR ALL", {"Content-Type": "application/sparql-update"}),
    "update_dataset_named_graphs": ("POST", "/sparql?using-named-graph-uri=" + Q(GA, safe=""), "CLEAR ALL",
                                    {"Content-Type": "application/sparql-update"}),
    "update_dataset_full": ("POST", "/sparql", urllib.parse.urlencode(
        [("using-graph-uri", GA), ("using-named-graph-uri", GB), ("update", "CLEAR ALL")]), FORM),
    "update_base_uri": ("POST", "/sparql", "BASE <http://ex/> INSERT DATA { <s> <p> <o> }",
                        {"Content-Type": "application/sparql-update"}),
    "bad_update_get": ("GET", "/sparql?update=CLEAR%20ALL", None, {}),
    "bad_multiple_updates": ("POST", "/sparql", "update=CLEAR%20NAMED&update=CLEAR%20DEFAULT", FORM),
    "bad_update_wrong_media_type": ("POST", "/sparql", "CLEAR NAMED", {"Content-Type": "text/plain"}),
    "bad_update_missing_form_type": ("POST", "/sparql", "update=CLEAR%20NAMED", {}),
    "bad_update_non_utf8": ("POST", "/sparql", "CLEAR NAMED".encode("utf-16"),
                            {"Content-Type": "application/sparql-update; charset=UTF-16"}),
    "bad_update_syntax": ("POST", "/sparql", "update=CLEAR%20XYZ", FORM),
    "bad_update_dataset_conflict": ("POST", "/sparql", urllib.parse.urlencode(
        [("using-named-graph-uri", GA), ("update", f"WITH <{GB}> DELETE {{ ?s ?p ?o }} WHERE {{ ?s ?p ?o }}")]), FORM),
    # Not in the manifest: an update smuggled in as a query, with and without a prologue.
    "update_as_query": ("GET", "/sparql?query=" + Q("PREFIX ex: <http://ex/> # comment\nDELETE WHERE { ?s ?p ?o }"), None, {}),
    "update_as_query_form": ("POST", "/sparql", "query=" + Q("drop all"), FORM),
}


@pytest.mark.parametrize("case", list(UPDATES))
def test_updates_are_refused_and_change_nothing(server, case):
    method, path, body, headers = UPDATES[case]
    before = len(server.store)
    status, _, text = call(server, method, path, body, headers)
    assert 400 <= status < 500, (status, text)
    if case not in ("bad_update_wrong_media_type", "bad_update_missing_form_type", "bad_update_non_utf8"):
        assert status == 403 and b"read-only" in text
    assert len(server.store) == before == 51
    count = direct(server, "SELECT (COUNT(*) AS ?n) { GRAPH ?g { ?s ?p ?o } }", accept="text/csv")[2]
    assert count == b"n\r\n51\r\n"


# --------------------------------------------------------------------------- negotiation and other routes


@pytest.mark.parametrize(("accept", "expected"), [
    (None, "application/sparql-results+json"),
    ("*/*", "application/sparql-results+json"),
    ("application/sparql-results+xml", "application/sparql-results+xml"),
    ("text/csv;q=0.9, text/tab-separated-values", "text/tab-separated-values"),
    ("text/*;q=0.5, application/sparql-results+xml;q=0.4", "text/csv"),
    ("application/json", "application/sparql-results+json"),
    ("application/sparql-results+json;q=0, */*;q=0.1", "application/sparql-results+xml"),
])
def test_select_negotiation(server, accept, expected):
    status, headers, body = call(server, "GET", "/sparql?query=" + Q("SELECT ?x { VALUES ?x { 1 } }"),
                                 headers={"Accept": accept} if accept else {})
    assert status == 200 and headers["content-type"].split(";")[0] == expected
    assert headers["vary"] == "Accept"


@pytest.mark.parametrize(("accept", "expected"), [
    (None, "text/turtle"),
    ("application/n-triples", "application/n-triples"),
    ("application/ld+json;q=1, text/turtle;q=0.5", "application/ld+json"),
    ("application/rdf+xml", "application/rdf+xml"),
    ("text/plain", "application/n-triples"),
])
def test_construct_negotiation(server, accept, expected):
    query = f"CONSTRUCT {{ ?s ?p ?o }} WHERE {{ GRAPH <{GB}> {{ ?s ?p ?o }} }}"
    status, headers, body = call(server, "GET", "/sparql?query=" + Q(query), headers={"Accept": accept} if accept else {})
    assert status == 200 and headers["content-type"].split(";")[0] == expected
    fmt = ox.RdfFormat.from_media_type(expected)
    assert len(list(ox.parse(body, format=fmt))) == 23


def test_format_parameter_beats_accept_and_falls_back(server):
    query = Q("SELECT ?x { VALUES ?x { 1 } }")
    status, headers, body = call(server, "GET", f"/sparql?query={query}&format=tsv", headers={"Accept": "application/sparql-results+json"})
    assert headers["content-type"].startswith("text/tab-separated-values")
    # pyoxigraph (and Oxigraph's server) write TSV terms in their short Turtle form.
    assert body == b'?x\n1\n'
    status, headers, _ = call(server, "GET", f"/sparql?query={query}&format=application/sparql-results%2Bxml")
    assert headers["content-type"] == "application/sparql-results+xml"
    # "turtle" means nothing for a SELECT: the Accept header decides.
    status, headers, _ = call(server, "GET", f"/sparql?query={query}&format=turtle", headers={"Accept": "text/csv"})
    assert headers["content-type"].startswith("text/csv")
    construct = Q("CONSTRUCT { <http://ex/s> <http://ex/p> 1 } WHERE {}")
    status, headers, _ = call(server, "GET", f"/sparql?query={construct}&format=json")
    assert headers["content-type"] == "application/ld+json"


def test_not_acceptable(server):
    status, headers, body = call(server, "GET", "/sparql?query=ASK%20%7B%7D", headers={"Accept": "image/png"})
    assert status == 406 and b"application/sparql-results+json" in body
    status, _, body = call(server, "GET", "/sparql?query=" + Q("CONSTRUCT WHERE { ?s ?p ?o }"),
                           headers={"Accept": "application/sparql-results+xml"})
    assert status == 406 and b"text/turtle" in body


def test_bad_graph_iri(server):
    status, _, body = direct(server, "ASK {}", "default-graph-uri=" + Q("not an iri"))
    assert status == 400 and b"default-graph-uri" in body


def test_other_routes(server):
    status, headers, body = call(server, "GET", "/")
    info = json.loads(body)
    assert status == 200 and info["graphs"] == [GA, GB] and info["triples"] == 51
    assert info["questions"] is False
    status, headers, body = call(server, "GET", "/", headers={"Accept": "text/html,*/*;q=0.8"})
    assert headers["content-type"].startswith("text/html") and GA.encode() in body
    status, _, body = call(server, "GET", "/nowhere")
    assert status == 404 and b"/nowhere" in body
    status, headers, _ = call(server, "POST", "/ontology", "x", FORM)
    assert status == 405
    status, _, body = call(server, "GET", "/ask?q=where+is+the+cup")
    assert status == 404 and b"bare store" in body
    status, headers, body = call(server, "HEAD", "/sparql?query=ASK%20%7B%7D")
    assert status == 200 and body == b"" and int(headers["content-length"]) > 0


def test_body_limits(server):
    # The client announces a body over the limit and reads the answer before sending it, as a client
    # that honours an early answer does; the server answers 413 at once and closes politely.
    with socket.create_connection(server.server_address[:2], timeout=30) as sock:
        sock.sendall(b"POST /sparql HTTP/1.1\r\nHost: x\r\nContent-Type: application/sparql-query\r\n"
                     b"Content-Length: %d\r\n\r\n" % ((1 << 20) + 1))
        response = http.client.HTTPResponse(sock)
        response.begin()
        assert response.status == 413 and response.getheader("Connection") == "close"
        assert b"over the limit of 1048576" in response.read()
    # A client that sends the whole body anyway still reads the 413: the server drains what it sends
    # before closing, so no reset destroys the answer.
    with socket.create_connection(server.server_address[:2], timeout=30) as sock:
        head = b"POST /sparql HTTP/1.1\r\nHost: x\r\nContent-Type: application/sparql-query\r\nContent-Length: %d\r\n\r\n"
        sock.sendall(head % ((1 << 20) + 1) + b"x" * ((1 << 20) + 1))
        response = http.client.HTTPResponse(sock)
        response.begin()
        assert response.status == 413 and b"over the limit" in response.read()
    conn = http.client.HTTPConnection(*server.server_address[:2], timeout=30)
    with contextlib.closing(conn):
        conn.putrequest("POST", "/sparql")
        conn.putheader("Content-Type", "application/sparql-query")
        conn.endheaders()
        assert conn.getresponse().status == 411


def test_keep_alive_serves_many_requests_on_one_connection(server):
    conn = http.client.HTTPConnection(*server.server_address[:2], timeout=30)
    with contextlib.closing(conn):
        for expected in (b"true", b"false", b"true"):
            query = "ASK {}" if expected == b"true" else "ASK { <http://nothing> ?p ?o }"
            conn.request("GET", "/sparql?query=" + Q(query), headers={"Accept": "text/csv"})
            response = conn.getresponse()
            assert response.read().strip() == expected
            assert response.getheader("Connection") != "close"


def test_negotiate_rules():
    assert negotiate("", GRAPH_TYPES) == "text/turtle"
    # Types the header does not name are not acceptable at all.
    assert negotiate("text/turtle;q=0", GRAPH_TYPES) is None
    assert negotiate("text/turtle;q=0, */*;q=0.3", GRAPH_TYPES) == "application/n-triples"
    assert negotiate("text/turtle;q=0, */*;q=0", GRAPH_TYPES) is None
    # The most specific range decides: */* at 1 does not lift text/csv refused by name.
    assert negotiate("text/csv;q=0, */*", ["text/csv"]) is None
    assert negotiate("application/n-triples;q=0.2, application/*;q=0.5", GRAPH_TYPES) == "application/ld+json"
    assert negotiate("text/turtle;q=oops", GRAPH_TYPES) == "text/turtle"


def test_binds_to_loopback_by_default():
    srv = make_server(ox.Store(), port=0, workers=1)
    try:
        assert srv.server_address[0] == "127.0.0.1" and srv.url.startswith("http://127.0.0.1:")
    finally:
        srv.server_close()


def test_a_worker_killed_from_outside_is_replaced(server):
    import os
    import signal
    import time

    before = server.pool.respawned
    victim = server.pool.worker_pids[0]
    os.kill(victim, signal.SIGKILL)
    time.sleep(0.2)
    # Every query is answered: an idle dead worker is found at send time and the query goes elsewhere.
    for _ in range(6):
        status, headers, body = call(server, "GET", "/sparql?query=ASK%20%7B%7D", headers={"Accept": "text/csv"})
        assert (status, body) == (200, b"true")  # an ASK in CSV is the bare word, as pyoxigraph writes it
    assert server.pool.respawned == before + 1 and victim not in server.pool.worker_pids
    assert len(server.pool.worker_pids) == 2


def test_bad_settings_are_user_errors():
    from tsm_kg.errors import ServerError

    with pytest.raises(ServerError, match=r"the query time limit \(seconds\) must be a number from 0.001 to 86400, not 0"):
        make_server(ox.Store(), port=0, timeout_s=0)
    with pytest.raises(ServerError, match="max_results must be a whole number from 1 to 2147483647, not 0"):
        make_server(ox.Store(), port=0, max_results=0)
    for workers in (0, 65, 100000, 2.5):
        with pytest.raises(ServerError, match=f"workers must be a whole number from 1 to 64, not {workers}"):
            make_server(ox.Store(), port=0, workers=workers)
    for port in (-1, 65536, 70000):
        with pytest.raises(ServerError, match=f"the port must be a whole number from 0 to 65535, not {port}"):
            make_server(ox.Store(), port=port)
    with pytest.raises(ServerError, match=r"the worker memory limit \(MB\) must be a number from 16"):
        make_server(ox.Store(), port=0, memory_mb=0)
    srv = make_server(ox.Store(), port=0, workers=1)
    try:
        with pytest.raises(ServerError, match=f"cannot listen on 127.0.0.1:{srv.server_address[1]}"):
            make_server(ox.Store(), port=srv.server_address[1], workers=1)
    finally:
        srv.server_close()
    with pytest.raises(TypeError, match="expected a KnowledgeMap, a TsmStore or a pyoxigraph.Store, not int"):
        make_server(42, port=0)


def test_a_querys_own_from_wins_over_the_union_default_graph(server):
    # Without FROM the default graph is the union of both maps (51 triples); FROM names one of them.
    count = "SELECT (COUNT(*) AS ?n) {} WHERE {{ ?s ?p ?o }}"
    assert direct(server, count.format(""), accept="text/csv")[2] == b"n\r\n51\r\n"
    assert direct(server, count.format(f"FROM <{GB}>"), accept="text/csv")[2] == b"n\r\n23\r\n"
    assert direct(server, count.format(f"FROM <{GA}> FROM <{GB}>"), accept="text/csv")[2] == b"n\r\n51\r\n"
    # "from" inside an IRI is no dataset clause.
    assert direct(server, "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o FILTER(?s != <http://ex/from>) }",
                  accept="text/csv")[2] == b"n\r\n51\r\n"

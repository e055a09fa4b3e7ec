"""The SPARQL endpoint driven by real clients, answers compared with Oxigraph's own server.

Every client (SPARQLWrapper, rdflib's SPARQLStore, Debian's ``roqet``) asks
the same question of ``tsm_kg.server`` and of ``oxigraph
serve-read-only`` started on the same data, and the parsed answers must be
equal. The data is ``tests/data/kg/two_maps.trig``: two small maps in two
named graphs, with literals that exercise CSV quoting, language tags,
typed literals and non-ASCII text.
"""

from __future__ import annotations

import contextlib
import csv
import http.client
import io
import json
import os
import shutil
import socket
import subprocess
import threading
import time
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

import pyoxigraph as ox
import pytest

from tsm_kg.server import make_server

DATA = Path(__file__).resolve().parents[1] / "data" / "kg" / "two_maps.trig"
OXIGRAPH = Path(os.environ.get("VIRTUAL_ENV", Path(__file__).resolve().parents[2] / ".venv")) / "bin" / "oxigraph"
GA = "https://example.org/graph/house_a"
GB = "https://example.org/graph/house_b"
PREFIX = "PREFIX tsm: <https://example.org/tsm#> PREFIX ex: <https://example.org/map/> " \
         "PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#> "

SELECTS = {
    "objects_on_tables": PREFIX + "SELECT ?o ?l WHERE { ?o tsm:on ?t . ?t tsm:label 'table' . ?o tsm:label ?l }",
    "rooms": PREFIX + "SELECT ?room ?label ?cat WHERE { ?room a tsm:Room ; rdfs:label ?label ; tsm:category ?cat }",
    "comments": PREFIX + "SELECT ?o ?c WHERE { ?o rdfs:comment ?c }",
    "graphs": "SELECT ?g (COUNT(*) AS ?n) WHERE { GRAPH ?g { ?s ?p ?o } } GROUP BY ?g",
    "optional": PREFIX + "SELECT ?o ?t WHERE { ?o a tsm:Object OPTIONAL { ?o tsm:on ?t } }",
    "numbers": PREFIX + "SELECT ?o ?n WHERE { ?o tsm:points ?n FILTER(?n > 100) } ORDER BY ?n",
}
ASKS = {
    "cup_on_table": PREFIX + "ASK { ?c tsm:label 'cup' ; tsm:on ?t . ?t tsm:label 'table' }",
    "no_piano": PREFIX + "ASK { ?p tsm:label 'piano' }",
}
GRAPHS = {
    "construct": PREFIX + "CONSTRUCT { ?o tsm:inRoomLabel ?rl } WHERE { ?o tsm:locatedIn ?r . ?r rdfs:label ?rl }",
    "describe": PREFIX + "DESCRIBE ex:a_note_1",
}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_port(port: int, proc: subprocess.Popen | None = None, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc is not None and proc.poll() is not None:
            raise RuntimeError(f"server exited with {proc.returncode}: {proc.stderr.read() if proc.stderr else ''}")
        with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), timeout=0.5):
            return
        time.sleep(0.05)
    raise RuntimeError(f"nothing listens on port {port} after {timeout} s")


def load_store() -> ox.Store:
    store = ox.Store()
    store.load(path=str(DATA), format=ox.RdfFormat.TRIG)
    return store


@contextlib.contextmanager
def running(store, **kwargs):
    server = make_server(store, port=0, **kwargs)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield server
    finally:
        server.shutdown()
        server.server_close()
        thread.join(5)


@pytest.fixture(scope="module")
def ours():
    with running(load_store(), timeout_s=5.0) as server:
        yield server.url + "/sparql"


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """``oxigraph serve-read-only --union-default-graph`` on the same data: the oracle."""
    if not OXIGRAPH.exists():
        pytest.fail(f"{OXIGRAPH} is missing: install the 'oxigraph' PyPI package into the venv")
    location = tmp_path_factory.mktemp("oxigraph")
    subprocess.run([str(OXIGRAPH), "load", "--location", str(location), "--file", str(DATA)], check=True,
                   capture_output=True, timeout=60)
    port = free_port()
    proc = subprocess.Popen(
        [str(OXIGRAPH), "serve-read-only", "--location", str(location), "--bind", f"127.0.0.1:{port}",
         "--union-default-graph"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )
    try:
        wait_for_port(port, proc)
        yield f"http://127.0.0.1:{port}/query"
    finally:
        proc.terminate()
        proc.wait(10)


# --------------------------------------------------------------------------- canonical forms of answers

RESULT_FORMATS = {
    "application/sparql-results+json": ox.QueryResultsFormat.JSON,
    "application/sparql-results+xml": ox.QueryResultsFormat.XML,
    "text/tab-separated-values": ox.QueryResultsFormat.TSV,
}


def canonical_results(body: bytes, media: str):
    """A result document as a sorted list of rows (dicts of N-Triples strings), or a bool for ASK."""
    media = media.split(";")[0].strip()
    if media == "text/csv":
        text = body.decode("utf-8")
        if text.strip() in ("true", "false"):
            return text.strip() == "true"
        rows = list(csv.reader(io.StringIO(text, newline="")))
        header = rows[0]
        return sorted(tuple(sorted((h, v) for h, v in zip(header, r) if v)) for r in rows[1:])
    if media == "text/tab-separated-values" and body.strip() in (b"true", b"false"):
        return body.strip() == b"true"
    parsed = ox.parse_query_results(body, format=RESULT_FORMATS[media])
    if isinstance(parsed, ox.QueryBoolean):
        return bool(parsed)
    names = [v.value for v in parsed.variables]
    rows = []
    for solution in parsed:
        rows.append(tuple(sorted((n, str(solution[n])) for n in names if solution[n] is not None)))
    return sorted(rows)


RDF_FORMATS = {
    "text/turtle": ox.RdfFormat.TURTLE,
    "application/n-triples": ox.RdfFormat.N_TRIPLES,
    "application/ld+json": ox.RdfFormat.JSON_LD,
    "application/rdf+xml": ox.RdfFormat.RDF_XML,
}


def canonical_graph(body: bytes, media: str) -> set[str]:
    media = media.split(";")[0].strip()
    return {str(q.triple) for q in ox.parse(body, format=RDF_FORMATS[media])}


def fetch(url: str, query: str, accept: str) -> tuple[bytes, str, dict]:
    request = urllib.request.Request(url + "?" + urllib.parse.urlencode({"query": query}), headers={"Accept": accept})
    with urllib.request.urlopen(request, timeout=30) as response:
        return response.read(), response.headers["Content-Type"], dict(response.headers)


# --------------------------------------------------------------------------- SPARQLWrapper

SW_METHODS = ["GET", "POST_FORM", "POST_DIRECT"]
SW_RESULT_FORMATS = {"json": "application/sparql-results+json", "xml": "application/sparql-results+xml",
                     "csv": "text/csv", "tsv": "text/tab-separated-values"}


def sparqlwrapper(url: str, query: str, method: str, fmt: str, *, conneg_only: bool = False):
    from SPARQLWrapper import GET, POST, POSTDIRECTLY, URLENCODED, SPARQLWrapper

    sw = SPARQLWrapper(url)
    sw.setQuery(query)
    sw.setMethod(GET if method == "GET" else POST)
    if method != "GET":
        sw.setRequestMethod(POSTDIRECTLY if method == "POST_DIRECT" else URLENCODED)
    sw.setOnlyConneg(conneg_only)
    sw.setReturnFormat(fmt)
    sw.setTimeout(30)
    return sw.query()


def sw_body(result, fmt: str) -> bytes:
    """The document SPARQLWrapper converted, back as bytes, so that both servers' answers parse alike."""
    converted = result.convert()
    if fmt == "json":
        assert isinstance(converted, dict)
        return json.dumps(converted).encode()
    if fmt == "xml":
        return converted.toxml("utf-8")
    return converted


@pytest.mark.parametrize("method", SW_METHODS)
@pytest.mark.parametrize("fmt", list(SW_RESULT_FORMATS))
def test_sparqlwrapper_select_and_ask_match_oxigraph(ours, reference, method, fmt):
    media = SW_RESULT_FORMATS[fmt]
    for query in [*SELECTS.values(), *ASKS.values()]:
        mine = sparqlwrapper(ours, query, method, fmt)
        assert mine.response.headers["Content-Type"].startswith(media)
        theirs = sparqlwrapper(reference, query, method, fmt)
        assert canonical_results(sw_body(mine, fmt), media) == canonical_results(sw_body(theirs, fmt), media), query


def test_sparqlwrapper_json_answer_is_the_expected_one(ours):
    result = sparqlwrapper(ours, SELECTS["objects_on_tables"], "GET", "json").convert()
    got = sorted((b["o"]["value"], b["l"]["value"]) for b in result["results"]["bindings"])
    assert got == [("https://example.org/map/a_cup_1", "cup"), ("https://example.org/map/b_cup_1", "cup")]
    assert sparqlwrapper(ours, ASKS["cup_on_table"], "POST_DIRECT", "json").convert()["boolean"] is True
    assert sparqlwrapper(ours, ASKS["no_piano"], "POST_FORM", "xml").convert().getElementsByTagName(
        "boolean")[0].firstChild.data == "false"


GRAPH_FORMATS = {"turtle": "text/turtle", "n-triples": "application/n-triples", "json-ld": "application/ld+json"}


@pytest.mark.parametrize("method", SW_METHODS)
@pytest.mark.parametrize("fmt", list(GRAPH_FORMATS))
def test_sparqlwrapper_construct_and_describe_match_oxigraph(ours, reference, method, fmt):
    from SPARQLWrapper import JSONLD, TURTLE

    media = GRAPH_FORMATS[fmt]
    for query in GRAPHS.values():
        if fmt == "n-triples":
            # SPARQLWrapper has no N-Triples constant: ask by Accept only.
            answers = []
            for url in (ours, reference):
                from SPARQLWrapper import GET, POST, POSTDIRECTLY, URLENCODED, SPARQLWrapper

                sw = SPARQLWrapper(url)
                sw.setQuery(query)
                sw.setMethod(GET if method == "GET" else POST)
                if method != "GET":
                    sw.setRequestMethod(POSTDIRECTLY if method == "POST_DIRECT" else URLENCODED)
                sw.setOnlyConneg(True)
                sw.addCustomHttpHeader("Accept", media)
                response = sw.query().response
                assert response.headers["Content-Type"].startswith(media)
                answers.append(canonical_graph(response.read(), media))
        else:
            answers = []
            for url in (ours, reference):
                result = sparqlwrapper(url, query, method, TURTLE if fmt == "turtle" else JSONLD)
                assert result.response.headers["Content-Type"].startswith(media)
                answers.append(canonical_graph(result.response.read(), media))
        assert answers[0] == answers[1], query
        assert answers[0], f"empty graph for {query}"


def test_construct_rdflib_graph_via_sparqlwrapper(ours):
    from SPARQLWrapper import RDFXML

    graph = sparqlwrapper(ours, GRAPHS["construct"], "GET", RDFXML).convert()  # an rdflib Graph
    assert len(graph) == 7


# --------------------------------------------------------------------------- rdflib SPARQLStore


def test_rdflib_sparqlstore_matches_oxigraph(ours, reference):
    import rdflib
    from rdflib.plugins.stores.sparqlstore import SPARQLStore

    answers = []
    for url in (ours, reference):
        graph = rdflib.Graph(store=SPARQLStore(query_endpoint=url, returnFormat="xml"))
        rows = {tuple(str(t) for t in row) for row in graph.query(SELECTS["rooms"])}
        triples = set(graph.triples((None, rdflib.URIRef("https://example.org/tsm#on"), None)))
        asked = graph.query(ASKS["cup_on_table"]).askAnswer
        constructed = set(graph.query(GRAPHS["construct"]).graph)
        answers.append((rows, triples, asked, constructed))
    assert answers[0] == answers[1]
    rows, triples, asked, constructed = answers[0]
    assert ("https://example.org/map/b_room_1", "living_room_1", "living_room") in rows
    assert len(rows) == 4 and len(triples) == 2 and asked is True and len(constructed) == 7


# --------------------------------------------------------------------------- roqet (Debian rasqal-utils)


def roqet_or_skip() -> str:
    path = shutil.which("roqet")
    if path is None:
        if os.environ.get("CI") == "true":
            pytest.fail("roqet is missing under CI: install Debian's rasqal-utils")
        pytest.skip("roqet (Debian package rasqal-utils) is not installed")
    return path


def run_roqet(roqet: str, url: str, query: str, fmt: str) -> subprocess.CompletedProcess:
    return subprocess.run([roqet, "-q", "-i", "sparql11-query", "-p", url, "-e", query, "-r", fmt],
                          capture_output=True, timeout=30)


@pytest.mark.parametrize("fmt", ["simple", "xml", "csv", "tsv"])
def test_roqet_matches_oxigraph(ours, reference, fmt):
    # roqet 0.9.33 offers json in its help but rejects it at run time: simple, xml, csv and tsv remain.
    roqet = roqet_or_skip()
    media = {"xml": "application/sparql-results+xml", "csv": "text/csv", "tsv": "text/tab-separated-values"}.get(fmt)
    for query in (SELECTS["rooms"], SELECTS["comments"], SELECTS["numbers"], ASKS["cup_on_table"]):
        outputs = []
        for url in (ours, reference):
            done = run_roqet(roqet, url, query, fmt)
            assert done.returncode == 0, done.stderr.decode()
            outputs.append(done.stdout)
        if media is None or query.startswith(PREFIX + "ASK"):
            # roqet prints its own text (and nothing for an ASK over the protocol): compare it line by line.
            assert sorted(outputs[0].splitlines()) == sorted(outputs[1].splitlines()), query
        else:
            assert canonical_results(outputs[0], media) == canonical_results(outputs[1], media), query
    assert b"living_room_1" in run_roqet(roqet, ours, SELECTS["rooms"], fmt).stdout


def test_roqet_construct_is_refused_like_oxigraph(ours, reference):
    # roqet 0.9.33 asks for application/sparql-results+xml even for a CONSTRUCT; a graph cannot be
    # written in that format, so both servers answer 406 Not Acceptable.
    roqet = roqet_or_skip()
    for url in (ours, reference):
        done = run_roqet(roqet, url, GRAPHS["construct"], "simple")
        assert done.returncode != 0 and b"406" in done.stderr


# --------------------------------------------------------------------------- limits and concurrency

EXPLOSIVE = "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i . ?j ?k ?l . ?m ?n2 ?o . ?p ?q ?r }"


def test_explosive_query_is_stopped_and_the_server_recovers():
    with running(load_store(), timeout_s=1.0, workers=2) as server:
        url = server.url + "/sparql"
        request = urllib.request.Request(url + "?" + urllib.parse.urlencode({"query": EXPLOSIVE}))
        # The client gives up well after the 1 s limit: an answer at all proves the limit acted.
        with pytest.raises(urllib.error.HTTPError) as caught:
            urllib.request.urlopen(request, timeout=15)
        assert caught.value.code == 503
        assert b"time limit of 1 s" in caught.value.read()
        assert server.pool.respawned == 1
        # Healthy after: every worker answers, with the right answer.
        for _ in range(4):
            body, ctype, _ = fetch(url, ASKS["cup_on_table"], "application/sparql-results+json")
            assert json.loads(body)["boolean"] is True


def test_results_are_capped_with_a_header():
    with running(load_store(), max_results=3) as server:
        url = server.url + "/sparql"
        body, ctype, headers = fetch(url, "SELECT * WHERE { GRAPH ?g { ?s ?p ?o } }", "application/sparql-results+json")
        assert len(json.loads(body)["results"]["bindings"]) == 3
        assert headers["TSM-Results-Truncated"] == "true" and headers["TSM-Max-Results"] == "3"
        body, ctype, headers = fetch(url, "CONSTRUCT { ?s ?p ?o } WHERE { GRAPH ?g { ?s ?p ?o } }", "application/n-triples")
        assert len(canonical_graph(body, ctype)) == 3 and headers["TSM-Results-Truncated"] == "true"
        body, ctype, headers = fetch(url, SELECTS["objects_on_tables"], "text/csv")
        assert "TSM-Results-Truncated" not in headers and body.count(b"\r\n") == 3


def test_concurrent_clients_get_correct_answers(ours):
    expected = canonical_results(*fetch(ours, SELECTS["rooms"], "application/sparql-results+json")[:2])
    errors: list[str] = []

    def client() -> None:
        conn = http.client.HTTPConnection(urllib.parse.urlsplit(ours).netloc, timeout=30)
        try:
            for _ in range(15):
                conn.request("GET", "/sparql?" + urllib.parse.urlencode({"query": SELECTS["rooms"]}),
                             headers={"Accept": "application/sparql-results+json"})
                response = conn.getresponse()
                body = response.read()
                if response.status != 200 or canonical_results(body, response.headers["Content-Type"]) != expected:
                    errors.append(f"{response.status} {body[:80]!r}")
        finally:
            conn.close()

    threads = [threading.Thread(target=client) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert errors == [] and len(expected) == 4


def test_default_graph_is_the_union_and_dataset_parameters_narrow_it(ours):
    count = "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }"
    body, _, _ = fetch(ours, count, "application/sparql-results+json")
    assert json.loads(body)["results"]["bindings"][0]["n"]["value"] == "51"
    query = urllib.parse.urlencode({"query": count, "default-graph-uri": GB})
    with urllib.request.urlopen(ours + "?" + query, timeout=30) as response:
        assert json.loads(response.read())["results"]["bindings"][0]["n"]["value"] == "23"


# --------------------------------------------------------------------------- a real knowledge map: /ask, /ontology, the CLI


def small_map():
    from tsm_kg.model import TSM, Behavior, Door, Edge, Relation, Room, SceneGraph, SceneObject, TopoMap

    table = SceneObject("obj_1", "table", (1.0, 2.0, 0.4))
    cup = SceneObject("obj_2", "cup", (1.0, 2.0, 0.8))
    bed = SceneObject("obj_3", "bed", (5.0, 2.0, 0.3))
    rooms = {
        "room_1": Room("room_1", "kitchen_1", (1.0, 2.0), SceneGraph((table, cup), (Relation("obj_2", "on", "obj_1"),))),
        "room_2": Room("room_2", "bedroom_1", (5.0, 2.0), SceneGraph((bed,))),
    }
    doors = {"door_1": Door("door_1", (3.0, 2.0), (3.0, 1.5), (3.0, 2.5), ("room_1", "room_2"))}
    edges = (Edge("room_1", "door_1", Behavior.LR, 2.0, "room_1"), Edge("door_1", "room_2", Behavior.ER, 2.0, "room_2"),
             Edge("room_2", "door_1", Behavior.LR, 2.0, "room_2"), Edge("door_1", "room_1", Behavior.ER, 2.0, "room_1"))
    return TSM(TopoMap(rooms, doors, edges), name="flat")


@pytest.fixture(scope="module")
def km_server():
    from tsm_kg.api import KnowledgeMap

    km = KnowledgeMap(small_map())
    with running(km, prefixes={"tsm": "https://w3id.org/tsm-kg/ontology#"}) as server:
        yield km, server


def get_json(url: str):
    with urllib.request.urlopen(url, timeout=30) as response:
        assert response.headers["Content-Type"] == "application/json"
        return json.loads(response.read())


def test_ask_returns_the_formats_7_answer(km_server):
    km, server = km_server
    got = get_json(server.url + "/ask?" + urllib.parse.urlencode({"q": "where is the cup"}))
    assert got == km.ask("where is the cup").to_dict()
    assert got["intent"] == "where" and got["results"] == [{"room": "room_1", "label": "kitchen_1"}]
    assert "SELECT" in got["sparql"]
    route = get_json(server.url + "/ask?" + urllib.parse.urlencode({"q": "how do I get to the bedroom", "here": "room_1"}))
    assert route["intent"] == "route" and route["results"] == {"nodes": ["room_1", "door_1", "room_2"], "distance": 4.0}
    assert route["sparql"] is None
    unknown = get_json(server.url + "/ask?q=" + urllib.parse.quote("blah blah"))
    assert unknown["intent"] == "unknown" and "blah blah" in unknown["answer"]
    with pytest.raises(urllib.error.HTTPError) as caught:
        urllib.request.urlopen(server.url + "/ask", timeout=30)
    assert caught.value.code == 400 and b"missing the 'q' parameter" in caught.value.read()


def test_the_knowledge_maps_graphs_are_served_with_reasoning(km_server):
    km, server = km_server
    info = get_json(server.url + "/")
    assert info["graphs"] == ["https://w3id.org/tsm-kg/graph/flat", "https://w3id.org/tsm-kg/graph/flat/inferred"]
    assert info["questions"] is True
    # No PREFIX in the text: tsm: is predeclared. The cup's room comes from the inferred graph
    # (it is on the table), and the union default graph sees both.
    body, _, _ = fetch(server.url + "/sparql", "SELECT ?o WHERE { ?o tsm:locatedIn ?r . ?r tsm:label 'kitchen_1' }", "text/csv")
    assert sorted(body.decode().split("\r\n")[1:-1]) == ["https://w3id.org/tsm-kg/data/flat/obj_1",
                                                         "https://w3id.org/tsm-kg/data/flat/obj_2"]


def test_ontology_route(km_server):
    from tsm_kg.resources import data_file

    _, server = km_server
    request = urllib.request.Request(server.url + "/ontology")
    with urllib.request.urlopen(request, timeout=30) as response:
        assert response.headers["Content-Type"].startswith("text/turtle")
        turtle = response.read()
    assert turtle == data_file("ontology", "tsm.ttl").read_bytes()
    expected = canonical_graph(turtle, "text/turtle")
    assert "<https://w3id.org/tsm-kg/ontology> <http://www.w3.org/1999/02/22-rdf-syntax-ns#type> " \
           "<http://www.w3.org/2002/07/owl#Ontology>" in expected
    import rdflib
    from rdflib.compare import isomorphic

    # The ontology has blank nodes (OWL lists and restrictions): compare graphs up to their labels.
    reference = rdflib.Graph().parse(data=turtle, format="turtle")
    names = {"application/n-triples": "nt", "application/ld+json": "json-ld", "application/rdf+xml": "xml"}
    for media, rdflib_format in names.items():
        request = urllib.request.Request(server.url + "/ontology", headers={"Accept": media})
        with urllib.request.urlopen(request, timeout=30) as response:
            assert response.headers["Content-Type"].startswith(media)
            served = rdflib.Graph().parse(data=response.read(), format=rdflib_format)
        assert len(served) == len(reference) > 100 and isomorphic(served, reference), media


def descendants(pid: int) -> set[int]:
    """Child processes of ``pid``, recursively (Linux /proc)."""
    out: set[int] = set()
    try:
        children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    except OSError:
        return out
    for child in map(int, children):
        out |= {child} | descendants(child)
    return out


def alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.parametrize(("signame", "inherited"), [("SIGINT", "default"), ("SIGTERM", "default"),
                                                   ("SIGINT", "ignored")])
def test_cli_serve_prints_the_url_answers_and_stops_on_a_signal(tmp_path, signame, inherited):
    import signal
    import sys

    from tsm_kg.io import tsmjson

    tsmjson.write(small_map(), tmp_path / "tsm.json")
    exe = Path(sys.executable).with_name("tsm-kg")

    def start() -> None:
        # A shell starts a background job (`make test &`) with SIGINT ignored, and Python then
        # installs no Ctrl-C handler of its own: the server must still stop on SIGINT.
        if inherited == "ignored":
            signal.signal(signal.SIGINT, signal.SIG_IGN)

    proc = subprocess.Popen([str(exe), "serve", str(tmp_path), "--port", "0", "--timeout", "3", "--max-results", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=start,
                            env=dict(os.environ, TSM_KG_EMBEDDINGS="0"))
    try:
        line = proc.stdout.readline()
        assert line.startswith(f"serving {tmp_path} at http://127.0.0.1:") and "/sparql" in line
        url = line.split(" at ")[1].split()[0]
        body, _, headers = fetch(url, "SELECT ?r WHERE { ?r a tsm:Room } ORDER BY ?r", "text/csv")
        assert body == (b"r\r\nhttps://w3id.org/tsm-kg/data/flat/room_1\r\nhttps://w3id.org/tsm-kg/data/flat/room_2\r\n")
        body, _, headers = fetch(url, "SELECT ?o WHERE { ?o a tsm:SceneObject }", "text/csv")
        assert headers["TSM-Results-Truncated"] == "true" and body.count(b"\r\n") == 3
        base = url.rsplit("/", 1)[0]
        assert get_json(base + "/?x")["timeout_s"] == 3.0
        helpers = descendants(proc.pid)
        assert len(helpers) >= 3  # the zygote and its workers
    finally:
        proc.send_signal(getattr(signal, signame))
        out, err = proc.communicate(timeout=5)
    assert proc.returncode == 0 and "stopped" in err
    deadline = time.monotonic() + 10
    while any(alive(p) for p in helpers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [p for p in helpers if alive(p)]


def test_cli_serve_bad_path_is_one_line_exit_2(tmp_path):
    import sys

    exe = Path(sys.executable).with_name("tsm-kg")
    done = subprocess.run([str(exe), "serve", str(tmp_path / "missing.json")], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and done.stderr.startswith("tsm-kg: error:") and "missing.json" in done.stderr
    done = subprocess.run([str(exe), "serve", str(tmp_path), "--timeout", "0"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2


def test_cli_push(tmp_path):
    import sys

    from tsm_kg.io import tsmjson

    tsmjson.write(small_map(), tmp_path / "tsm.json")
    exe = Path(sys.executable).with_name("tsm-kg")
    done = subprocess.run([str(exe), "push", str(tmp_path), "--store", f"http://127.0.0.1:{free_port()}"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "cannot reach the store" in done.stderr and "PUT http://127.0.0.1:" in done.stderr


def test_turtle_answers_use_the_servers_prefixes(km_server):
    _, server = km_server
    body, ctype, _ = fetch(server.url + "/sparql", "CONSTRUCT { ?o tsm:label ?l } WHERE { ?o a tsm:SceneObject ; tsm:label ?l }",
                           "text/turtle")
    text = body.decode()
    assert "@prefix tsm: <https://w3id.org/tsm-kg/ontology#> ." in text and "tsm:label" in text
    assert len(canonical_graph(body, ctype)) == 3

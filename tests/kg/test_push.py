"""``push`` into a real ``oxigraph serve`` over the SPARQL 1.1 Graph Store HTTP Protocol."""

from __future__ import annotations

import contextlib
import json
import os
import socket
import subprocess
import time
import urllib.parse
import urllib.request
from pathlib import Path

import pytest

from tsm_kg.kg.push import PushError, gsp_url, push
from tsm_kg.model import TSM, Door, Relation, Room, SceneGraph, SceneObject, TopoMap

OXIGRAPH = Path(os.environ.get("VIRTUAL_ENV", Path(__file__).resolve().parents[2] / ".venv")) / "bin" / "oxigraph"
GRAPH = "https://w3id.org/tsm-kg/graph/"
TSMNS = "https://w3id.org/tsm-kg/ontology#"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def oxigraph(location: Path, *args: str):
    port = free_port()
    proc = subprocess.Popen([str(OXIGRAPH), *args, "--location", str(location), "--bind", f"127.0.0.1:{port}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 20
        while True:
            if proc.poll() is not None:
                raise RuntimeError(f"oxigraph exited with {proc.returncode}: {proc.stderr.read()}")
            with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), timeout=0.5):
                break
            if time.monotonic() > deadline:
                raise RuntimeError("oxigraph did not start")
            time.sleep(0.05)
        yield f"http://127.0.0.1:{port}"
    finally:
        proc.terminate()
        proc.wait(10)


@pytest.fixture
def store(tmp_path):
    if not OXIGRAPH.exists():
        pytest.fail(f"{OXIGRAPH} is missing: install the 'oxigraph' PyPI package into the venv")
    with oxigraph(tmp_path / "db", "serve") as url:
        yield url


def house(name: str, kitchen_objects: tuple[SceneObject, ...], relations: tuple[Relation, ...] = ()) -> TSM:
    rooms = {
        "room_1": Room("room_1", "kitchen_1", (1.0, 1.0), SceneGraph(kitchen_objects, relations)),
        "room_2": Room("room_2", "bedroom_1", (4.0, 1.0),
                       SceneGraph((SceneObject(f"{name}_bed", "bed", (4.0, 1.0, 0.3)),))),
    }
    doors = {"door_1": Door("door_1", (2.5, 1.0), (2.5, 0.5), (2.5, 1.5), ("room_1", "room_2"))}
    return TSM(TopoMap(rooms, doors), name=name)


TABLE = SceneObject("table_1", "table", (1.0, 1.0, 0.4))
CUP = SceneObject("cup_1", "cup", (1.0, 1.0, 0.8))
HOUSE_A = house("house_a", (TABLE, CUP), (Relation("cup_1", "on", "table_1"),))
HOUSE_B = house("house_b", (SceneObject("sofa_1", "sofa", (0.5, 0.5, 0.4)),))


def select(url: str, query: str) -> list[dict[str, str]]:
    request = urllib.request.Request(url + "/query?" + urllib.parse.urlencode({"query": query}),
                                     headers={"Accept": "application/sparql-results+json"})
    with urllib.request.urlopen(request, timeout=30) as response:
        rows = json.loads(response.read())["results"]["bindings"]
    return [{k: v["value"] for k, v in row.items()} for row in rows]


def test_two_maps_in_two_graphs_and_a_query_across_both(store):
    pushed_a = push(HOUSE_A, store)
    pushed_b = push(HOUSE_B, store)
    assert [p.graph for p in pushed_a] == [GRAPH + "house_a", GRAPH + "house_a/inferred"]
    assert [p.graph for p in pushed_b] == [GRAPH + "house_b", GRAPH + "house_b/inferred"]
    assert all(p.status in (200, 201, 204) and p.triples > 0 for p in pushed_a + pushed_b[:1])
    graphs = select(store, "SELECT ?g (COUNT(*) AS ?n) WHERE { GRAPH ?g { ?s ?p ?o } } GROUP BY ?g")
    counts = {row["g"]: int(row["n"]) for row in graphs}
    assert counts == {p.graph: p.triples for p in pushed_a + pushed_b if p.triples}
    # One query spans both maps: every bed, with the graph (building) it lies in.
    beds = select(store, f"""PREFIX tsm: <{TSMNS}>
        SELECT ?g ?o WHERE {{ GRAPH ?g {{ ?o tsm:label "bed" }} }} ORDER BY ?g""")
    assert beds == [{"g": GRAPH + "house_a", "o": "https://w3id.org/tsm-kg/data/house_a/house_a_bed"},
                    {"g": GRAPH + "house_b", "o": "https://w3id.org/tsm-kg/data/house_b/house_b_bed"}]
    kitchens = select(store, f"""PREFIX tsm: <{TSMNS}>
        SELECT (COUNT(DISTINCT ?r) AS ?n) WHERE {{ GRAPH ?g {{ ?r tsm:category "kitchen" }} }}""")
    assert kitchens == [{"n": "2"}]


def test_push_replaces_the_graph(store):
    push(HOUSE_A, store, inferred=False)
    smaller = house("house_a", (TABLE,))
    pushed = push(smaller, store, inferred=False)
    assert len(pushed) == 1
    labels = select(store, f"""PREFIX tsm: <{TSMNS}>
        SELECT ?l WHERE {{ GRAPH <{GRAPH}house_a> {{ ?o a tsm:SceneObject ; tsm:label ?l }} }} ORDER BY ?l""")
    assert labels == [{"l": "bed"}, {"l": "table"}]


def test_explicit_graph_iri_and_full_gsp_endpoint_url(store):
    pushed = push(HOUSE_B, store + "/store", graph_iri="urn:building:42")
    assert [p.graph for p in pushed] == ["urn:building:42", "urn:building:42/inferred"]
    rows = select(store, "SELECT (COUNT(*) AS ?n) WHERE { GRAPH <urn:building:42> { ?s ?p ?o } }")
    assert int(rows[0]["n"]) == pushed[0].triples


def test_push_of_a_map_read_from_a_file(store, tmp_path):
    from tsm_kg.io import tsmjson
    from tsm_kg.io.tsmfile import read_tsm

    path = tmp_path / "tsm.json"
    tsmjson.write(HOUSE_A, path)
    pushed = push(read_tsm(path), store)
    assert pushed[0].graph == GRAPH + "house_a" and pushed[0].triples == push(HOUSE_A, store)[0].triples > 0


def test_errors_name_the_url_and_status(tmp_path, store):
    with pytest.raises(PushError, match=r"PUT http://127\.0\.0\.1:\d+/store\?graph=.* cannot reach the store"):
        push(HOUSE_A, f"http://127.0.0.1:{free_port()}")
    with pytest.raises(PushError, match=r"PUT .*/nothing/here\?graph=.* failed with HTTP 404"):
        push(HOUSE_A, store + "/nothing/here")
    with pytest.raises(PushError, match="not an http"):
        push(HOUSE_A, "ftp://example.org/store")
    with pytest.raises(PushError, match="'not an iri' is not an absolute IRI"):
        push(HOUSE_A, store, graph_iri="not an iri")


def test_read_only_store_refuses(tmp_path):
    if not OXIGRAPH.exists():
        pytest.fail(f"{OXIGRAPH} is missing")
    location = tmp_path / "ro"
    subprocess.run([str(OXIGRAPH), "load", "--location", str(location), "--format", "nt"], input=b"", check=True,
                   capture_output=True, timeout=60)
    with oxigraph(location, "serve-read-only") as url:
        with pytest.raises(PushError, match=r"PUT .*/store\?graph=.*house_a failed with HTTP 4\d\d"):
            push(HOUSE_A, url)


def test_gsp_url_forms():
    assert gsp_url("http://h:1/", "urn:g") == "http://h:1/store?graph=urn%3Ag"
    assert gsp_url("https://h/ds/data", "urn:g") == "https://h/ds/data?graph=urn%3Ag"

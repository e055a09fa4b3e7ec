"""kg/export: RDF files and on-disk Oxigraph stores; replacing maps; a kill never leaves a store half replaced."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from pyoxigraph import NamedNode, Store

from tsm_kg.errors import FormatError
from tsm_kg.io import tsmjson
from tsm_kg.io.rdf import emit, iris, parse
from tsm_kg.kg import export
from tsm_kg.model import TSM, Room, SceneGraph, SceneObject, TopoMap

ONTOLOGY = NamedNode(export.ONTOLOGY_GRAPH)


def _small(name: str, label: str = "mug") -> TSM:
    room = Room("r", "kitchen_1", (0.0, 0.0), SceneGraph((SceneObject("o", label, (0.0, 0.0, 0.0)),)))
    return TSM(TopoMap({"r": room}, {}), name=name)


def _graph_sizes(folder: Path) -> dict[str, int]:
    store = Store.read_only(str(folder))
    sizes: dict[str, int] = {}
    for q in store.quads_for_pattern(None, None, None):
        sizes[q.graph_name.value] = sizes.get(q.graph_name.value, 0) + 1
    del store
    return sizes


def test_render_counts_and_round_trips(flat) -> None:
    data, report = export.render([flat], "nt")
    assert report.maps == {"flat_7": {"asserted": len(emit.emit(flat)), "inferred": 0}}
    assert parse.loads(data, "nt") == flat
    data, report = export.render([flat], "trig", inferred=True)
    assert report.maps["flat_7"]["inferred"] > 0
    assert parse.loads(data, "trig") == flat  # the inferred graph is skipped on reading


def test_names_must_differ_and_something_must_be_given(flat) -> None:
    with pytest.raises(FormatError, match=r"b.json: map name 'flat_7' is also the name of a.json; names must differ"):
        export.render([flat, flat], "ttl", sources=["a.json", "b.json"])
    with pytest.raises(FormatError, match="no TSM given to export"):
        export.render([], "ttl")


def test_export_file_writes_whole_files_only(flat, tmp_path: Path) -> None:
    report = export.export_file([flat], tmp_path / "out.ttl", "ttl")
    assert report.target == str(tmp_path / "out.ttl") and report.format_text().startswith(f"wrote {tmp_path / 'out.ttl'} (ttl): flat_7: ")
    assert parse.read(tmp_path / "out.ttl") == flat
    with pytest.raises(FormatError):
        export.export_file([flat, flat], tmp_path / "bad.ttl", "ttl")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.ttl"]


def test_store_keeps_other_maps_and_replaces_these(tmp_path: Path) -> None:
    db = tmp_path / "db"
    export.export_oxigraph([_small("a"), _small("b")], db)
    first = _graph_sizes(db)
    assert set(first) == {iris.graph_iri("a").value, iris.inferred_graph_iri("a").value, iris.graph_iri("b").value,
                          iris.inferred_graph_iri("b").value, export.ONTOLOGY_GRAPH}
    report = export.export_oxigraph([_small("b", "teapot")], db)
    second = _graph_sizes(db)
    assert report.maps["b"]["asserted"] == second[iris.graph_iri("b").value]
    for graph in (iris.graph_iri("a").value, iris.inferred_graph_iri("a").value, export.ONTOLOGY_GRAPH):
        assert second[graph] == first[graph]  # map a and the ontology, once, untouched
    store = Store.read_only(str(db))
    labels = {str(r["l"].value) for r in store.query(
        "SELECT ?l WHERE { GRAPH <https://w3id.org/tsm-kg/graph/b> { ?o <https://w3id.org/tsm-kg/ontology#label> ?l } }")}
    del store
    assert "teapot" in labels and "mug" not in labels
    assert sorted(p.name for p in tmp_path.iterdir()) == ["db"]


def test_store_target_checks(tmp_path: Path) -> None:
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "notes.txt").write_text("x")
    with pytest.raises(FormatError, match=r"junk: folder is not empty and is not an Oxigraph store \(use --force"):
        export.export_oxigraph([_small("a")], tmp_path / "junk")
    assert (tmp_path / "junk" / "notes.txt").read_text() == "x"
    (tmp_path / "file").write_text("x")
    with pytest.raises(FormatError, match=r"file: exists and is not a folder \(use --force to replace it\)"):
        export.export_oxigraph([_small("a")], tmp_path / "file")
    export.export_oxigraph([_small("a")], tmp_path / "file", force=True)
    assert iris.graph_iri("a").value in _graph_sizes(tmp_path / "file")


def test_kill_9_during_an_export_leaves_the_old_store_whole(tmp_path: Path) -> None:
    db = tmp_path / "db"
    export.export_oxigraph([_small("a"), _small("b")], db)
    before = _graph_sizes(db)
    tsmjson.write(_small("b", "teapot"), tmp_path / "b.json")
    script = textwrap.dedent(f"""
        import time
        from tsm_kg.io import tsmjson
        from tsm_kg.kg import export, store

        add = store.TsmStore.add
        def slow_add(self, tsm, **kw):
            result = add(self, tsm, **kw)
            print("added", flush=True)  # the new store is half built now
            time.sleep(60)
            return result
        store.TsmStore.add = slow_add
        export.export_oxigraph([tsmjson.read({str(tmp_path / 'b.json')!r})], {str(db)!r})
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline() == "added\n"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert _graph_sizes(db) == before
    left = sorted(p.name for p in tmp_path.iterdir() if p.name not in ("db", "b.json"))
    assert len(left) == 1 and left[0].startswith(f".db.{proc.pid}-")
    export.export_oxigraph([tsmjson.read(tmp_path / "b.json")], db)  # the next export cleans up
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.json", "db"]
    assert _graph_sizes(db)[iris.graph_iri("a").value] == before[iris.graph_iri("a").value]

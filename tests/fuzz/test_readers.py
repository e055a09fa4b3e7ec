"""Every reader against hypothesis-made hostile files: accept, or raise one TsmError naming the file; never a
traceback, a warning or a hang. ``bench/fuzz.py`` runs the same strategies thousands of times."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

_spec = importlib.util.spec_from_file_location("tsm_fuzz_hostile", Path(__file__).with_name("hostile.py"))
hostile = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(hostile)

#: Derandomised and without an example database: the same cases on every run, nothing written to the checkout.
CI = settings(max_examples=40, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def _test(reader: str, examples: int = 40):
    @settings(CI, max_examples=examples)
    @given(files=hostile.READERS[reader][0]())
    def test(files: dict[str, bytes]) -> None:
        ok, detail = hostile.run_case(reader, files)
        assert ok, f"{reader} broke on {sorted(files)}: {detail}"

    return test


test_map = _test("map")
test_topology = _test("topology", 25)
test_config = _test("config")
test_matrix = _test("matrix")
test_labels = _test("labels")
test_tsmjson = _test("tsmjson")
test_turtle = _test("turtle")
test_explog = _test("explog")
test_mrpt = _test("mrpt")
test_truth = _test("truth")


@pytest.mark.parametrize("reader", sorted(hostile.READERS))
def test_the_unmodified_base_case_is_accepted(reader: str) -> None:
    # the strategies start from valid files: make sure the valid ones are read, or the harness tests nothing
    from tsm_kg.io import tsmjson
    from tsm_kg.io.rdf.emit import serialize

    base = {
        "map": {"map.yaml": hostile._yaml_text(hostile.MAP_YAML).encode(), "map.pgm": hostile._pgm(3, 3, 255, bytes(9))},
        "topology": {"topology.yaml": hostile.TOPOLOGY.replace("map: hub.yaml", f"map: {hostile.DATA / 'hub.yaml'}").encode()},
        "config": {"build.yaml": b"topology: t.yaml\nrooms: {room_1: scans/a}\ndetector: scannet-labels\n",
                   "t.yaml": b"map: m.yaml\n", "scans/a/x": b""},
        "matrix": {"pose/3.txt": b"1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"},
        "labels": {"labels.tsv": b"id\tcategory\n1\tchair\n"},
        "tsmjson": {"tsm.json": tsmjson.dumps(hostile._flat()).encode()},
        "turtle": {"tsm.ttl": serialize(hostile._flat(), "ttl")},
        "explog": {"log.csv": b"t,x,y\n0,1,1\n1,1,2\n"},
        "mrpt": {"m.gridmap.gz": hostile.gzip.compress(bytes([0x80 | 19]) + b"COccupancyGridMap2D" + bytes([3, 8])
                                                        + hostile.struct.pack("<II5f", 2, 1, 0.0, 1.0, 0.0, 0.5, 0.5)
                                                        + bytes([127, 0x80]))},
        "truth": {"truth.json": hostile.json.dumps(hostile.TRUTH).encode(), "tsm.json": tsmjson.dumps(hostile._flat()).encode()},
    }[reader]
    assert hostile.run_case(reader, base) == (True, "accepted")

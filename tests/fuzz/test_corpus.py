"""The hostile corpus through the real ``tsm-kg`` and ``tsm-ask`` processes under ``ulimit -v`` 2 GB.

Every case: exit 2, one stderr line ``<prog>: error: ...`` with the expected words, no traceback, no warning,
nothing written, no hang, under the limit (see ``tests/fuzz/cli_corpus.py``). Two cases run at a time.
"""

from __future__ import annotations

import importlib.util
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location("tsm_fuzz_corpus", Path(__file__).with_name("cli_corpus.py"))
corpus = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = corpus  # dataclasses look their module up there
_spec.loader.exec_module(corpus)

CASES = corpus.load_cases()


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    before = sorted(p.relative_to(corpus.CORPUS) for p in corpus.CORPUS.rglob("*"))

    def one(case):
        return case["name"], corpus.run_cli_case(case, tmp_path_factory.mktemp(case["name"]))

    with ThreadPoolExecutor(max_workers=2) as pool:
        out = dict(pool.map(one, CASES))
    assert sorted(p.relative_to(corpus.CORPUS) for p in corpus.CORPUS.rglob("*")) == before, "a case wrote into the corpus"
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="ulimit -v and FIFOs as on Linux")
@pytest.mark.parametrize("name", [c["name"] for c in CASES])
def test_case_is_one_line_exit_2_nothing_written(results, name):
    result = results[name]
    assert result.ok, f"{name}: {result.why}"


def test_the_corpus_names_every_reader():
    named = " ".join(" ".join(c["args"]) for c in CASES)
    for piece in ("tsm_deep.json", ".ttl", "topo_", "map_", "topo_bomb", "gridmap", "explore_bad_log", "intrinsics",
                  "labels", "truth_", "fifo"):
        assert piece in named, piece

"""Shared by the question tests: the embedding switch (only tests marked ``embeddings`` may load the sentence
model) and the check that an answer's SPARQL is the named queries with bound terms only."""

from __future__ import annotations

import re

import pytest

from tsm_kg.kg.store import named_query, query_names
from tsm_kg.qa.parse import CHANGES


def pytest_configure(config):
    config.addinivalue_line("markers", "embeddings: the test may load the sentence-embedding model")


@pytest.fixture(autouse=True)
def _no_embeddings(request, monkeypatch):
    """Only tests marked ``embeddings`` may load the sentence-embedding model (about 9 s)."""
    if "embeddings" not in request.keywords:
        monkeypatch.setenv("TSM_KG_EMBEDDINGS", "0")


XSD_DOUBLE = "<http://www.w3.org/2001/XMLSchema#double>"
NUMBER = re.compile(r"-?[0-9.]+(?:e[+-]?[0-9]+)?", re.I)
VALUES = re.compile(r" VALUES \((?:\?\w+ ?)+\) \{ \((.*)\) \}\n")
HEADER = re.compile(r"^# (\w+):", re.M)


def _check_sparql(km, sparql):
    """The text is the named queries joined, plus VALUES lines of map terms only."""
    names = [n for n in HEADER.findall(sparql) if n in query_names()]
    assert names, sparql
    labels = {o.label for r in km.tsm.rooms.values() for o in r.scene_graph.objects}
    categories = {r.category for r in km.tsm.rooms.values()}
    iri_prefix = f"<https://w3id.org/tsm-kg/data/{km.tsm.name}/"
    for terms in VALUES.findall(sparql):
        for term in re.findall(r'<[^>]*>|"[^"]*"', terms):
            if term.startswith("<"):
                assert term.startswith(iri_prefix) or term.startswith("<https://w3id.org/tsm-kg/ontology#") \
                    or term == XSD_DOUBLE, term
            else:
                # a change question also binds the kind of change and a time (seconds, as xsd:double)
                assert term.strip('"') in labels | categories | set(CHANGES) or NUMBER.fullmatch(term.strip('"')), term
    # the store inserts each VALUES line right after the first "{"; taking it out gives the files back
    assert VALUES.sub("", sparql) == "\n\n".join(named_query(n) for n in names)


@pytest.fixture(scope="session")
def check_sparql():
    """``check_sparql(km, text)``: the text is the named queries joined, plus VALUES lines of map terms only."""
    return _check_sparql

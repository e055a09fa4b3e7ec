"""The embedding switch of the question tests: only tests marked ``embeddings`` may load the sentence model."""

from __future__ import annotations

import pytest


def pytest_configure(config):
    config.addinivalue_line("markers", "embeddings: the test may load the sentence-embedding model")


@pytest.fixture(autouse=True)
def _no_embeddings(request, monkeypatch):
    """Only tests marked ``embeddings`` may load the sentence-embedding model (about 9 s)."""
    if "embeddings" not in request.keywords:
        monkeypatch.setenv("TSM_KG_EMBEDDINGS", "0")

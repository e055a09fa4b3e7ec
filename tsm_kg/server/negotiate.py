"""Content negotiation: which media type answers a request, from its ``Accept`` header or ``format=``.

SELECT and ASK answers are SPARQL result documents (:data:`SOLUTION_TYPES`),
CONSTRUCT and DESCRIBE answers are RDF graphs (:data:`GRAPH_TYPES`, looked
up in the one RDF format table :mod:`tsm_kg.io.rdf.formats`). The server
does not know which of the two a query gives before it runs, so it picks
one type of each kind per request and the worker uses the one that fits.

Examples
--------
>>> choose("solutions", "text/csv;q=0.5, application/sparql-results+xml")
'application/sparql-results+xml'
>>> choose("graph", "application/json")
'application/ld+json'
>>> choose("solutions", "text/html", ("tsv",))
'text/tab-separated-values'
>>> choose("graph", "image/png") is None
True
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import lru_cache

import pyoxigraph as ox

from tsm_kg.io.rdf import formats

__all__ = ["SOLUTION_TYPES", "GRAPH_TYPES", "RESULT_FORMATS", "rdf_format", "negotiate", "choose", "content_type"]

#: Media types offered for SELECT and ASK, in the server's order of preference, with pyoxigraph's format.
RESULT_FORMATS: dict[str, ox.QueryResultsFormat] = {
    "application/sparql-results+json": ox.QueryResultsFormat.JSON,
    "application/sparql-results+xml": ox.QueryResultsFormat.XML,
    "text/csv": ox.QueryResultsFormat.CSV,
    "text/tab-separated-values": ox.QueryResultsFormat.TSV,
}
SOLUTION_TYPES: tuple[str, ...] = tuple(RESULT_FORMATS)
#: Media types offered for CONSTRUCT and DESCRIBE, in the server's order of preference.
GRAPH_TYPES: tuple[str, ...] = ("text/turtle", "application/n-triples", "application/ld+json", "application/rdf+xml")

# Other names clients use for the same documents: accepted, answered with the canonical type.
_SOLUTION_ALIASES = {
    "application/json": "application/sparql-results+json",
    "application/xml": "application/sparql-results+xml",
    "text/xml": "application/sparql-results+xml",
    "text/tsv": "text/tab-separated-values",
}
_GRAPH_ALIASES = {
    "application/x-turtle": "text/turtle",
    "text/plain": "application/n-triples",
    "application/json": "application/ld+json",
    "application/xml": "application/rdf+xml",
    "text/xml": "application/rdf+xml",
}
# Short names for ``format=``: each means one type for solutions and one for graphs (None: no meaning).
_FORMAT_NAMES = {
    "json": ("application/sparql-results+json", "application/ld+json"),
    "xml": ("application/sparql-results+xml", "application/rdf+xml"),
    "csv": ("text/csv", None),
    "tsv": ("text/tab-separated-values", None),
    "turtle": (None, "text/turtle"),
    "ttl": (None, "text/turtle"),
    "ntriples": (None, "application/n-triples"),
    "nt": (None, "application/n-triples"),
    "n-triples": (None, "application/n-triples"),
    "jsonld": (None, "application/ld+json"),
    "json-ld": (None, "application/ld+json"),
    "rdfxml": (None, "application/rdf+xml"),
    "rdf+xml": (None, "application/rdf+xml"),
}


def rdf_format(media: str) -> ox.RdfFormat:
    """The pyoxigraph format of a graph media type, from the project's RDF format table."""
    info = formats.by_media_type(media)
    if info is None:
        raise ValueError(f"no RDF format for media type {media!r}")
    return info.rdf_format


def _parse_accept(header: str) -> list[tuple[str, float]]:
    """Split an Accept header into ``(media range, q)`` pairs; malformed q-values count as 1."""
    ranges = []
    for part in header.split(","):
        fields = [f.strip() for f in part.split(";")]
        media = fields[0].lower()
        if not media:
            continue
        if "/" not in media:
            media = "*/*" if media == "*" else media + "/*"
        q = 1.0
        for param in fields[1:]:
            key, _, value = param.partition("=")
            if key.strip().lower() == "q":
                try:
                    q = min(1.0, max(0.0, float(value)))
                except ValueError:
                    q = 1.0
                if q != q:  # "nan" parses as a float
                    q = 1.0
        ranges.append((media, q))
    return ranges


def _quality(media: str, ranges: Sequence[tuple[str, float]]) -> tuple[float, int]:
    """The q of the most specific range matching ``media`` (RFC 9110 12.5.1), and that specificity."""
    kind = media.split("/")[0]
    best = (-1.0, -1)
    for rng, q in ranges:
        if rng == media:
            specificity = 2
        elif rng == kind + "/*":
            specificity = 1
        elif rng == "*/*":
            specificity = 0
        else:
            continue
        if specificity > best[1]:
            best = (q, specificity)
    return best


def negotiate(accept: str | None, offered: Sequence[str], aliases: Mapping[str, str] | None = None) -> str | None:
    """Choose the media type to answer with, or ``None`` if the client accepts none of ``offered``.

    A missing or empty Accept header accepts anything and gets ``offered[0]``.
    Each offered type takes the q-value of the most specific media range that
    matches it or one of its aliases; the highest q wins, ties go to the
    earlier offered type, and q = 0 refuses a type.

    Examples
    --------
    >>> negotiate("text/csv;q=0.5, application/sparql-results+xml", SOLUTION_TYPES)
    'application/sparql-results+xml'
    >>> negotiate("text/*", SOLUTION_TYPES)
    'text/csv'
    >>> negotiate("application/json", SOLUTION_TYPES, {"application/json": SOLUTION_TYPES[0]})
    'application/sparql-results+json'
    >>> negotiate("image/png", SOLUTION_TYPES) is None
    True
    """
    if not accept or not accept.strip():
        return offered[0]
    ranges = _parse_accept(accept)
    names: list[tuple[str, str]] = [(m, m) for m in offered]
    names += [(alias, target) for alias, target in (aliases or {}).items() if target in offered]
    # Per offered type, the most specific match over its own name and its aliases decides
    # (so "text/*" reaching the alias text/xml cannot outvote an explicit q for the XML type).
    scores: dict[str, tuple[int, float]] = {}
    for name, target in names:
        q, specificity = _quality(name, ranges)
        if (specificity, q) > scores.get(target, (-1, -1.0)):
            scores[target] = (specificity, q)
    best, best_q = None, 0.0
    for media in offered:
        q = scores.get(media, (-1, -1.0))[1]
        if q > best_q:
            best, best_q = media, q
    return best


@lru_cache(maxsize=512)
def choose(kind: str, accept: str | None, formats: tuple[str, ...] = ()) -> str | None:
    """The media type for a result of ``kind`` ("solutions" or "graph"): ``format=`` first, then Accept.

    A ``format=`` value is a short name (``json``, ``tsv``, ``ttl``, ...) or a
    media type; one with no meaning for this kind of result (``csv`` for a
    CONSTRUCT) falls back to the Accept header. SPARQLWrapper sends
    ``format=`` twice (a short name and a media type): the first known one
    wins. Answers are cached: clients send the same few headers again and
    again.
    """
    offered, aliases = (SOLUTION_TYPES, _SOLUTION_ALIASES) if kind == "solutions" else (GRAPH_TYPES, _GRAPH_ALIASES)
    for fmt in formats:
        name = fmt.strip().lower()
        if name in _FORMAT_NAMES:
            media = _FORMAT_NAMES[name][0 if kind == "solutions" else 1]
        else:
            media = aliases.get(name, name)
        if media in offered:
            return media
    return negotiate(accept, offered, aliases)


def content_type(media: str) -> str:
    """The Content-Type header for ``media``: text types say they are UTF-8."""
    return media + "; charset=utf-8" if media.startswith("text/") else media

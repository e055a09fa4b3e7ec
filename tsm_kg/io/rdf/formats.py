"""The one table of RDF formats: names, aliases, file suffixes, media types and pyoxigraph formats.

Everything that writes or reads RDF looks a format up here: the export
command (by name), :func:`tsm_kg.io.tsmfile.read_tsm` (by file suffix), and
the SPARQL endpoint (by media type, for CONSTRUCT and DESCRIBE results).

Examples
--------
>>> by_name("turtle").name, by_suffix(".NQ").name, by_media_type("application/ld+json").name
('ttl', 'nq', 'jsonld')
>>> [f.name for f in EXPORT_FORMATS]
['ttl', 'nt', 'jsonld', 'trig', 'nq']
"""

from __future__ import annotations

from dataclasses import dataclass

from pyoxigraph import RdfFormat

from tsm_kg.errors import FormatError

__all__ = ["RdfFormatInfo", "FORMATS", "EXPORT_FORMATS", "by_name", "by_suffix", "by_media_type", "suffixes"]


@dataclass(frozen=True)
class RdfFormatInfo:
    """One RDF format: its short name, other names, file suffixes, media type, and whether it holds graphs."""

    name: str
    rdf_format: RdfFormat
    media_type: str
    suffixes: tuple[str, ...]
    aliases: tuple[str, ...] = ()
    has_graphs: bool = False
    export: bool = True  # offered by ``tsm-kg export --format``


FORMATS: tuple[RdfFormatInfo, ...] = (
    RdfFormatInfo("ttl", RdfFormat.TURTLE, "text/turtle", (".ttl",), ("turtle",)),
    RdfFormatInfo("nt", RdfFormat.N_TRIPLES, "application/n-triples", (".nt",), ("ntriples", "n-triples")),
    RdfFormatInfo("jsonld", RdfFormat.JSON_LD, "application/ld+json", (".jsonld", ".json-ld"), ("json-ld",), True),
    RdfFormatInfo("trig", RdfFormat.TRIG, "application/trig", (".trig",), (), True),
    RdfFormatInfo("nq", RdfFormat.N_QUADS, "application/n-quads", (".nq",), ("nquads", "n-quads"), True),
    RdfFormatInfo("rdfxml", RdfFormat.RDF_XML, "application/rdf+xml", (".rdf", ".owl"), ("xml", "rdf/xml"),
                  export=False),
)
EXPORT_FORMATS = tuple(f for f in FORMATS if f.export)

_BY_NAME = {n: f for f in FORMATS for n in (f.name, *f.aliases)}
_BY_SUFFIX = {s: f for f in FORMATS for s in f.suffixes}
_BY_MEDIA = {f.media_type: f for f in FORMATS}


def by_name(name: str, *, export: bool = True) -> RdfFormatInfo:
    """The format called ``name`` (any case, aliases too); :class:`FormatError` if none."""
    info = _BY_NAME.get(str(name).lower())
    if info is None or (export and not info.export):
        known = EXPORT_FORMATS if export else FORMATS
        raise FormatError(f"unknown RDF format {name!r}; expected one of {', '.join(f.name for f in known)}")
    return info


def by_suffix(suffix: str) -> RdfFormatInfo | None:
    """The format of a file suffix (``".ttl"``), None if it is not an RDF suffix the project reads."""
    info = _BY_SUFFIX.get(suffix.lower())
    return info if info is not None and info.export else None


def by_media_type(media_type: str) -> RdfFormatInfo | None:
    """The format of a media type (``"text/turtle"``), None if unknown."""
    return _BY_MEDIA.get(media_type)


def suffixes() -> tuple[str, ...]:
    """Every file suffix :func:`by_suffix` knows."""
    return tuple(s for f in EXPORT_FORMATS for s in f.suffixes)

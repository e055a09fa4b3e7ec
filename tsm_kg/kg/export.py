"""Scale-out: write maps as RDF files, or into an on-disk Oxigraph store that ``oxigraph serve`` opens.

:func:`export_file` writes one or many maps in one of the export formats
(Turtle, N-Triples, JSON-LD, TriG, N-Quads), atomically. :func:`export_oxigraph`
puts each map's asserted and inferred named graphs (and the ontology, in its
own graph ``https://w3id.org/tsm-kg/ontology``) into an on-disk pyoxigraph
store: a new folder is built aside, with the other maps of an existing store
copied in, and swapped into place only when complete, so many buildings live
in one store, one query can span them, and a kill never leaves a store half
replaced.
"""

from __future__ import annotations

import gc
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pyoxigraph import NamedNode, Quad

from tsm_kg.errors import FormatError
from tsm_kg.io.atomic import atomic_dir, atomic_write
from tsm_kg.model import TSM

#: Named graph of the ontology inside an exported store.
ONTOLOGY_GRAPH = "https://w3id.org/tsm-kg/ontology"


@dataclass(frozen=True)
class ExportReport:
    """What an export wrote: per map, its asserted and inferred triple counts."""

    target: str
    format: str
    maps: dict[str, dict[str, int]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"target": self.target, "format": self.format, "maps": self.maps}

    def format_text(self) -> str:
        parts = [f"{name}: {c['asserted']} asserted, {c['inferred']} inferred" for name, c in self.maps.items()]
        return f"wrote {self.target} ({self.format}): " + "; ".join(parts)


def _checked(tsms: Sequence[TSM], sources: Sequence[str] | None) -> list[TSM]:
    """The maps, if their names differ; ``sources`` (where each was read) only name them in messages."""
    if not tsms:
        raise FormatError("no TSM given to export")
    names = list(sources) if sources is not None else [f"map {i + 1}" for i in range(len(tsms))]
    seen: dict[str, str] = {}
    for src, tsm in zip(names, tsms):
        if tsm.name in seen:
            raise FormatError(f"{src}: map name {tsm.name!r} is also the name of {seen[tsm.name]}; names must differ")
        seen[tsm.name] = src
    return list(tsms)


def render(tsms: Sequence[TSM], fmt: str, *, inferred: bool = False,
           sources: Sequence[str] | None = None) -> tuple[bytes, ExportReport]:
    """Serialise ``tsms`` in ``fmt``; return the bytes and a report.

    With ``inferred=True`` the triples the reasoning rules infer are added
    (in their own named graph for the dataset formats, merged otherwise).
    """
    from tsm_kg.io.rdf.emit import emit, format_of, serialize_quads
    from tsm_kg.kg.reason import infer

    key = format_of(fmt)
    quads: list[Quad] = []
    counts: dict[str, dict[str, int]] = {}
    tsms = _checked(tsms, sources)
    for tsm in tsms:
        asserted = emit(tsm)
        extra = infer(tsm).quads if inferred else []
        quads += asserted + extra
        counts[tsm.name] = {"asserted": len(asserted), "inferred": len(extra)}
    return serialize_quads(quads, key, [t.name for t in tsms]), ExportReport("-", key, counts)


def export_file(tsms: Sequence[TSM], output: str | os.PathLike[str], fmt: str, *, inferred: bool = False,
                sources: Sequence[str] | None = None) -> ExportReport:
    """Write ``tsms`` to ``output`` in ``fmt``, atomically."""
    data, report = render(tsms, fmt, inferred=inferred, sources=sources)
    atomic_write(output, data)
    return ExportReport(str(output), report.format, report.maps)


def export_oxigraph(tsms: Sequence[TSM], directory: str | os.PathLike[str], *,
                    sources: Sequence[str] | None = None, force: bool = False) -> ExportReport:
    """Put ``tsms`` (asserted + inferred graphs) and the ontology into an on-disk store.

    The new store is built in a folder beside ``directory``: the graphs of an
    existing store there are copied in, less those of the maps being
    replaced and the ontology's, then the new maps are added, and the two
    folders swap places (:func:`tsm_kg.io.atomic.atomic_dir`). A kill at any
    moment leaves the old store whole or the new one complete.

    Raises
    ------
    FormatError
        Two maps share a name, or ``directory`` is a non-empty folder that is
        not an Oxigraph store, or a regular file (without ``force``).
    OutputError
        ``directory`` cannot be written.
    """
    target = Path(directory)
    tsms = _checked(tsms, sources)
    previous = None
    if os.path.lexists(target) and not target.is_dir():
        if not force:
            raise FormatError(f"{target}: exists and is not a folder (use --force to replace it)")
    elif target.is_dir() and any(target.iterdir()):
        if (target / "CURRENT").is_file():
            previous = target
        elif not force:
            raise FormatError(f"{target}: folder is not empty and is not an Oxigraph store (use --force to replace it)")
    with atomic_dir(target, force=True) as tmp:
        counts = _fill(tmp, tsms, previous)
    return ExportReport(str(target), "oxigraph", counts)


def _fill(folder: Path, tsms: list[TSM], previous: Path | None) -> dict[str, dict[str, int]]:
    from pyoxigraph import Store, parse

    from tsm_kg.io.rdf import iris
    from tsm_kg.kg.store import TsmStore
    from tsm_kg.resources import data_file

    graph = NamedNode(ONTOLOGY_GRAPH)
    store = TsmStore(folder)
    if previous is not None:
        replaced = {graph} | {g for t in tsms for g in (iris.graph_iri(t.name), iris.inferred_graph_iri(t.name))}
        try:
            old = Store.read_only(str(previous))
        except OSError as exc:
            raise FormatError(f"{previous}: cannot open the Oxigraph store: {' '.join(str(exc).split())}") from None
        store.store.bulk_extend(q for q in old.quads_for_pattern(None, None, None) if q.graph_name not in replaced)
        del old
    counts: dict[str, dict[str, int]] = {}
    for tsm in tsms:
        inference = store.add(tsm)
        asserted = sum(1 for _ in store.store.quads_for_pattern(None, None, None, iris.graph_iri(tsm.name)))
        counts[tsm.name] = {"asserted": asserted, "inferred": len(inference.quads) if inference else 0}
    onto = parse(path=str(data_file("ontology", "tsm.ttl")))
    store.store.extend([Quad(q.subject, q.predicate, q.object, graph) for q in onto])
    store.flush()
    # RocksDB holds a lock on the folder until the store is dropped; drop it before the move.
    del store
    gc.collect()
    return counts

"""HermiT (through owlready2 and Java) on a map with the ontology: consistency and classification.

For tests and ``tsm-kg reason --check``, never for the question path: it
starts a JVM and takes seconds. :func:`check` takes a TSM or asserted
triples; the runtime rules of :mod:`tsm_kg.kg.reason` are checked against it
in the tests.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pyoxigraph import NamedNode, Triple

from tsm_kg.errors import FormatError, TsmError
from tsm_kg.model import TSM
from tsm_kg.resources import data_dir

__all__ = ["CheckReport", "JAVA_MEMORY", "java_available", "check"]



@dataclass(frozen=True)
class CheckReport:
    """HermiT's verdict on a map with the ontology.

    ``consistent`` is HermiT's answer; ``inferred_classes`` maps each data
    individual's IRI to every named class HermiT puts it in (asserted ones and
    superclasses included, ``owl:Thing`` left out); ``property_values`` the
    entailed values of the object properties asked for (IRI -> property local
    name -> sorted IRIs, asserted ones included); ``message`` says why when
    inconsistent. ``unsatisfiable`` lists the ontology's classes HermiT finds
    equivalent to ``owl:Nothing`` (none, for a sound ontology), and
    ``superclasses`` maps each ``tsm:`` class to all its named superclasses
    after classification.
    """

    consistent: bool
    inferred_classes: dict[str, list[str]] = field(default_factory=dict)
    property_values: dict[str, dict[str, list[str]]] = field(default_factory=dict)
    message: str = ""
    seconds: float = 0.0
    unsatisfiable: list[str] = field(default_factory=list)
    superclasses: dict[str, list[str]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "consistent": self.consistent,
            "unsatisfiable": self.unsatisfiable,
            "inferred_classes": self.inferred_classes,
            "property_values": self.property_values,
            "message": self.message,
            "seconds": self.seconds,
        }


#: Megabytes of heap for HermiT's JVM: owlready2's 2000 MB default is far more than a map needs.
JAVA_MEMORY = 512


def java_available() -> bool:
    """Whether a ``java`` executable is on the PATH (HermiT needs one)."""
    import shutil

    return shutil.which("java") is not None


def check(source: TSM | Iterable[Triple], *, properties: Iterable[str] = (), extra: Iterable[Triple] = ()) -> CheckReport:
    """Check a map with HermiT: consistency and the classes of every individual.

    Parameters
    ----------
    source : TSM or iterable of Triple
        A map, or asserted triples.
    properties : iterable of str
        Local names of ``tsm:`` object properties whose entailed values to
        report in ``property_values``; each costs one probe class per
        individual, so keep this for small maps.
    extra : iterable of Triple
        More triples to add (tests use this to make a map inconsistent).

    Raises
    ------
    TsmError
        When Java is missing or owlready2 cannot read the ontology.
    """
    from tsm_kg.io.rdf.emit import triples as emit_triples

    data = list(emit_triples(source)) if isinstance(source, TSM) else list(source)
    data += list(extra)
    if not java_available():
        raise TsmError("HermiT needs Java (a 'java' executable on the PATH); none was found")
    return _hermit(data, tuple(properties))


def _ontology_triples() -> list[Triple]:
    from pyoxigraph import parse

    path = data_dir("ontology") / "tsm.ttl"
    try:
        return [q.triple for q in parse(path=str(path))]
    except SyntaxError as exc:
        raise FormatError(f"{path}: {exc}") from None


def _probes(data: list[Triple], properties: tuple[str, ...]) -> tuple[list[Triple], dict[str, tuple[str, str]]]:
    """Classes that turn property-value entailment into classification.

    HermiT's own listing of property instances (``-Y``) leaves out values that
    follow from subproperties and inverses, so each question "which ``s`` have
    ``p`` value ``o``?" is asked as a class ``Probe ≡ p value o``: the
    individuals HermiT realises as members are exactly those for which
    ``s p o`` is entailed.
    """
    from pyoxigraph import BlankNode

    from tsm_kg.io.rdf.vocab import OWL_NS, RDF_TYPE, TSM

    owl = {n: NamedNode(OWL_NS + n) for n in ("Class", "Restriction", "equivalentClass", "onProperty", "hasValue")}
    individuals = sorted({t.subject for t in data if t.predicate == RDF_TYPE and isinstance(t.subject, NamedNode)}, key=str)
    extra: list[Triple] = []
    probes: dict[str, tuple[str, str]] = {}
    for prop in properties:
        for k, ind in enumerate(individuals):
            probe = NamedNode(f"urn:x-tsm-kg:probe:{prop}:{k}")
            restriction = BlankNode()
            extra += [
                Triple(probe, RDF_TYPE, owl["Class"]),
                Triple(probe, owl["equivalentClass"], restriction),
                Triple(restriction, RDF_TYPE, owl["Restriction"]),
                Triple(restriction, owl["onProperty"], TSM[prop]),
                Triple(restriction, owl["hasValue"], ind),
            ]
            probes[probe.value] = (prop, ind.value)
    return extra, probes


def _hermit(data: list[Triple], properties: tuple[str, ...]) -> CheckReport:
    import owlready2
    from pyoxigraph import RdfFormat, serialize

    start = time.perf_counter()
    owlready2.reasoning.JAVA_MEMORY = JAVA_MEMORY
    probe_triples, probes = _probes(data, properties)
    world = owlready2.World()
    nt = serialize(_ontology_triples() + data + probe_triples, format=RdfFormat.N_TRIPLES)
    individuals = {s.value for s in {t.subject for t in data} if isinstance(s, NamedNode)}
    with tempfile.TemporaryDirectory(prefix="tsm-hermit-") as tmp:
        path = Path(tmp) / "map.nt"
        path.write_bytes(nt)
        onto = world.get_ontology(path.as_uri()).load(format="ntriples")
        try:
            with onto:
                owlready2.sync_reasoner_hermit(world, debug=0)
        except owlready2.OwlReadyInconsistentOntologyError as exc:
            return CheckReport(False, message=_one_line(str(exc)) or "inconsistent", seconds=time.perf_counter() - start)
        except owlready2.OwlReadyJavaError as exc:
            raise TsmError(f"HermiT failed: {_one_line(str(exc))}") from None
    from tsm_kg.io.rdf.vocab import CLASSES, TSM

    unsatisfiable = sorted(
        c.iri for c in world.inconsistent_classes()
        if hasattr(c, "iri") and c.iri not in probes and c.iri != "http://www.w3.org/2002/07/owl#Nothing"
    )
    supers: dict[str, list[str]] = {}
    for local in CLASSES:
        cls = world[TSM[local].value]
        if cls is not None:
            supers[cls.iri] = sorted(
                a.iri for a in cls.ancestors(include_self=False)
                if isinstance(a, owlready2.ThingClass) and a.iri != _OWL_THING
            )
    classes: dict[str, list[str]] = {}
    values: dict[str, dict[str, list[str]]] = {}
    for iri in sorted(individuals):
        ind = world[iri]
        if ind is None or not isinstance(ind, owlready2.Thing):
            continue
        found = {c.iri for c in ind.INDIRECT_is_a if isinstance(c, owlready2.ThingClass)}
        classes[iri] = sorted(c for c in found if c not in probes and not c.startswith(_OWL_THING))
        for c in found & probes.keys():
            prop, obj = probes[c]
            values.setdefault(iri, {}).setdefault(prop, []).append(obj)
    for per in values.values():
        for prop in per:
            per[prop].sort()
    return CheckReport(True, classes, values, seconds=time.perf_counter() - start,
                       unsatisfiable=unsatisfiable, superclasses=supers)


_OWL_THING = "http://www.w3.org/2002/07/owl#Thing"


def _one_line(text: str) -> str:
    return " ".join(text.split())[:500]


def _one_line(text: str) -> str:
    return " ".join(text.split())[:500]

"""The terms of the TSM ontology (``ontology/tsm.ttl``) as a closed namespace.

``TSM.Room`` is the :class:`pyoxigraph.NamedNode` of ``tsm:Room``; a term the
ontology does not define raises :class:`AttributeError` (a misspelt term
fails where it is written, as with rdflib's ``DefinedNamespace`` and
``_fail = True``). A test checks :data:`TERMS` against the ontology file in
both directions. This module imports pyoxigraph, never rdflib, so the
question path stays fast; :func:`rdflib_namespace` builds the rdflib flavour
for ontology work.

The module also holds the two lookup tables that tie model values to
ontology terms: scene-graph predicate names to object properties
(:func:`property_for`) and room categories to room classes
(:func:`room_class`).

Examples
--------
>>> TSM.Room.value
'https://w3id.org/tsm-kg/ontology#Room'
>>> TSM["in"] == TSM.in_
True
>>> TSM.Rooom
Traceback (most recent call last):
...
AttributeError: tsm:Rooom is not a term of the TSM ontology
>>> property_for("next to").value
'https://w3id.org/tsm-kg/ontology#nextTo'
>>> property_for("leaning on") is None
True
>>> room_class("living_room").value
'https://w3id.org/tsm-kg/ontology#LivingRoom'
"""

from __future__ import annotations

import keyword
import re
from collections.abc import Iterator
from typing import Any

from pyoxigraph import NamedNode

#: The ontology namespace (prefix ``tsm:``).
NS = "https://w3id.org/tsm-kg/ontology#"
#: The ontology's own IRI.
ONTOLOGY_IRI = "https://w3id.org/tsm-kg/ontology"
#: Base of data IRIs: ``DATA_NS + <map name> + "/" + <id>``.
DATA_NS = "https://w3id.org/tsm-kg/data/"
#: Base of named-graph IRIs: ``GRAPH_NS + <map name>`` (asserted) and ``... + "/inferred"``.
GRAPH_NS = "https://w3id.org/tsm-kg/graph/"

RDF_NS = "http://www.w3.org/1999/02/22-rdf-syntax-ns#"
RDFS_NS = "http://www.w3.org/2000/01/rdf-schema#"
OWL_NS = "http://www.w3.org/2002/07/owl#"
XSD_NS = "http://www.w3.org/2001/XMLSchema#"
BOT_NS = "https://w3id.org/bot#"
SOSA_NS = "http://www.w3.org/ns/sosa/"
PROV_NS = "http://www.w3.org/ns/prov#"

#: Prefixes for serialisers and query text.
PREFIXES: dict[str, str] = {
    "tsm": NS,
    "rdf": RDF_NS,
    "rdfs": RDFS_NS,
    "owl": OWL_NS,
    "xsd": XSD_NS,
    "bot": BOT_NS,
    "sosa": SOSA_NS,
    "prov": PROV_NS,
}

CLASSES = (
    "Map", "Node", "Room", "Door", "Point", "DoorPoint",
    "Kitchen", "Bedroom", "LivingRoom", "DiningRoom", "Bathroom", "Toilet", "Corridor", "Office",
    "StorageRoom", "Garage", "Outdoor",
    "NavigationEdge", "Behavior", "SceneObject", "Relation", "Observation", "Detection", "LabelHypothesis",
    "Sighting", "Recording", "ObjectStatus",
)
OBJECT_PROPERTIES = (
    "hasRoom", "hasDoor", "hasEdge", "connects", "firstRoom", "secondRoom", "isFirstRoomOf", "connectedBy",
    "adjacentTo", "jambA", "jambB", "hasDoorPoint", "source", "target", "behavior", "room",
    "locatedIn", "contains",
    "relatedTo", "on", "under", "above", "below", "nextTo", "near", "in", "behind", "inFrontOf", "hasPart",
    "subject", "object", "hasLabelHypothesis", "observedObject", "hasSighting", "status",
)
DATATYPE_PROPERTIES = (
    "name", "mapFile", "label", "category", "labelConfidence", "frame", "code", "x", "y", "z",
    "sigmaX", "sigmaY", "sigmaZ", "pointCount", "score", "rank", "predicateName", "evidenceCount",
    "distance", "pointLabel", "index", "firstSeen", "lastSeen", "time",
)
INDIVIDUALS = ("EnterRoom", "LeaveRoom", "CrossRoom", "Present", "Moved", "Absent")

#: Every term the ontology defines in its namespace (local names).
TERMS: frozenset[str] = frozenset(CLASSES + OBJECT_PROPERTIES + DATATYPE_PROPERTIES + INDIVIDUALS)


class ClosedNamespace:
    """A namespace that knows its terms: attribute or item access gives a NamedNode, else raises.

    A Python keyword takes a trailing underscore (``TSM.in_`` is ``tsm:in``);
    ``TSM["in"]`` works too.
    """

    def __init__(self, base: str, names: frozenset[str], prefix: str) -> None:
        self._base = base
        self._prefix = prefix
        self._names = names
        self._nodes = {n: NamedNode(base + n) for n in names}
        # Terms are plain instance attributes, so ``TSM.Room`` is an ordinary (fast)
        # attribute read; __getattr__ only runs for a name that is not a term.
        for n, node in self._nodes.items():
            if n.isidentifier() and not keyword.iskeyword(n) and not hasattr(type(self), n):
                self.__dict__[n] = node

    @property
    def base(self) -> str:
        """The namespace IRI."""
        return self._base

    def __getattr__(self, name: str) -> NamedNode:
        if name.startswith("__"):
            raise AttributeError(name)
        local = name[:-1] if name.endswith("_") and keyword.iskeyword(name[:-1]) else name
        try:
            return self._nodes[local]
        except KeyError:
            raise AttributeError(f"{self._prefix}:{local} is not a term of the TSM ontology") from None

    def __getitem__(self, name: str) -> NamedNode:
        try:
            return self._nodes[name]
        except KeyError:
            raise KeyError(f"{self._prefix}:{name} is not a term of the TSM ontology") from None

    def __contains__(self, item: object) -> bool:
        if isinstance(item, NamedNode):
            item = item.value
        if isinstance(item, str) and item.startswith(self._base):
            item = item[len(self._base):]
        return item in self._names

    def __iter__(self) -> Iterator[NamedNode]:
        return iter(self._nodes[n] for n in sorted(self._names))

    def __len__(self) -> int:
        return len(self._names)

    def iri(self, name: str) -> str:
        """The IRI string of term ``name``."""
        return self[name].value

    def local(self, iri: str | NamedNode) -> str:
        """The local name of one of this namespace's IRIs; :class:`KeyError` for any other IRI."""
        value = iri.value if isinstance(iri, NamedNode) else iri
        if not value.startswith(self._base) or value[len(self._base):] not in self._names:
            raise KeyError(f"{value} is not a term of the TSM ontology")
        return value[len(self._base):]

    def __repr__(self) -> str:
        return f"ClosedNamespace({self._base!r}, {len(self._names)} terms)"


#: The TSM ontology's terms.
TSM = ClosedNamespace(NS, TERMS, "tsm")


class _Fixed:
    """The few terms of other vocabularies that emit and parse write."""

    type = NamedNode(RDF_NS + "type")
    label = NamedNode(RDFS_NS + "label")
    double = NamedNode(XSD_NS + "double")
    integer = NamedNode(XSD_NS + "integer")
    string = NamedNode(XSD_NS + "string")
    boolean = NamedNode(XSD_NS + "boolean")
    decimal = NamedNode(XSD_NS + "decimal")
    date_time = NamedNode(XSD_NS + "dateTime")
    has_feature_of_interest = NamedNode(SOSA_NS + "hasFeatureOfInterest")
    result_time = NamedNode(SOSA_NS + "resultTime")
    was_derived_from = NamedNode(PROV_NS + "wasDerivedFrom")


RDF_TYPE = _Fixed.type
RDFS_LABEL = _Fixed.label
XSD_DOUBLE = _Fixed.double
XSD_INTEGER = _Fixed.integer
XSD_STRING = _Fixed.string
XSD_BOOLEAN = _Fixed.boolean
XSD_DECIMAL = _Fixed.decimal
XSD_DATETIME = _Fixed.date_time
SOSA_HAS_FEATURE_OF_INTEREST = _Fixed.has_feature_of_interest
SOSA_RESULT_TIME = _Fixed.result_time
PROV_WAS_DERIVED_FROM = _Fixed.was_derived_from

# --------------------------------------------------------------------------- model values -> terms

#: Behaviour code (``Behavior.value``) -> individual local name.
BEHAVIORS: dict[str, str] = {"ER": "EnterRoom", "LR": "LeaveRoom", "CR": "CrossRoom"}

#: Object status (``ObjectStatus.value``) -> individual local name.
STATUSES: dict[str, str] = {"present": "Present", "moved": "Moved", "absent": "Absent"}

#: Room category (``Room.category``) -> room class local name. Other categories stay plain ``tsm:Room``.
ROOM_CLASSES: dict[str, str] = {
    "kitchen": "Kitchen",
    "bedroom": "Bedroom",
    "living_room": "LivingRoom",
    "dining_room": "DiningRoom",
    "bathroom": "Bathroom",
    "toilet": "Toilet",
    "corridor": "Corridor",
    "office": "Office",
    "storage": "StorageRoom",
    "garage": "Garage",
    "outdoor": "Outdoor",
}

#: Normalised scene-graph predicate name -> object property local name.
PREDICATES: dict[str, str] = {
    "on": "on", "on_top_of": "on", "lying_on": "on", "standing_on": "on", "sitting_on": "on",
    "under": "under", "beneath": "under", "underneath": "under",
    "above": "above", "over": "above",
    "below": "below",
    "next_to": "nextTo", "beside": "nextTo",
    "near": "near", "close_to": "near",
    "in": "in", "inside": "in", "inside_of": "in", "within": "in",
    "behind": "behind",
    "in_front_of": "inFrontOf",
    "has": "hasPart", "has_part": "hasPart",
    "related_to": "relatedTo",
}

#: The object properties that hold between scene objects (subproperties of tsm:relatedTo and itself).
RELATION_PROPERTIES: tuple[str, ...] = (
    "relatedTo", "on", "under", "above", "below", "nextTo", "near", "in", "behind", "inFrontOf", "hasPart",
)

_CAMEL = re.compile(r"(?<=[a-z0-9])(?=[A-Z])")


def normalize_predicate(name: str) -> str:
    """Normalise a predicate name for lookup: ``"Next to"``, ``"next-to"``, ``"nextTo"`` -> ``"next_to"``.

    >>> normalize_predicate("  In Front-Of ")
    'in_front_of'
    >>> normalize_predicate("nextTo")
    'next_to'
    """
    snake = _CAMEL.sub("_", name.strip())
    return re.sub(r"[\s\-_]+", "_", snake).lower()


def property_for(predicate: str) -> NamedNode | None:
    """The object property of a scene-graph predicate name, or ``None`` when the ontology has none.

    Both the normalised name (``next_to``) and the property's own local name
    (``nextTo``) are accepted.
    """
    local = PREDICATES.get(normalize_predicate(predicate))
    if local is None and predicate in RELATION_PROPERTIES:
        local = predicate
    return None if local is None else TSM[local]


def room_class(category: str) -> NamedNode | None:
    """The room class of a room category, or ``None`` for a category without a class of its own."""
    local = ROOM_CLASSES.get(category)
    return None if local is None else TSM[local]


def rdflib_namespace() -> Any:
    """Return the ontology as an rdflib ``DefinedNamespace`` (imports rdflib: not for the question path).

    >>> ns = rdflib_namespace()
    >>> str(ns.Room)
    'https://w3id.org/tsm-kg/ontology#Room'
    """
    from rdflib.namespace import DefinedNamespace, Namespace
    from rdflib.term import URIRef

    annotations = {name: URIRef for name in sorted(TERMS)}
    body: dict[str, Any] = {"__annotations__": annotations, "_NS": Namespace(NS), "_fail": True}
    return type("TSMNamespace", (DefinedNamespace,), body)

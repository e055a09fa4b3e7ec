"""The data IRI scheme: every resource of a TSM gets an IRI derived from the map name and ids.

The same TSM always gives the same IRIs, so two builds of one house can be
compared triple by triple and many maps share one store without clashes:

===========================  =====================================================
resource                     IRI (``D`` = ``https://w3id.org/tsm-kg/data/<name>``)
===========================  =====================================================
the map                      ``D``
room, door, object           ``D/<id>``
door jamb                    ``D/<door>/jamb/a``, ``D/<door>/jamb/b``
door point                   ``D/<door>/point/<point label>``
label hypothesis             ``D/<object>/label/<rank>`` (rank 1 is the best label)
relation                     ``D/<subject>/rel/<predicate>/<object>``
navigation edge              ``D/edge/<source>/<behaviour>/<target>/<room>``
sighting of an object        ``D/<object>/sighting/<n>`` (n from 1, oldest first)
recording                    ``D/recording/<time>`` (its time in seconds, plain decimal)
asserted graph               ``https://w3id.org/tsm-kg/graph/<name>``
inferred graph               ``https://w3id.org/tsm-kg/graph/<name>/inferred``
===========================  =====================================================

The map name, point labels and predicate names are percent-encoded (they
may hold any character); ids need no encoding (``[A-Za-z][A-Za-z0-9_]*``).
A second relation or edge with the same key gets ``/2``, ``/3``, ... in the
order of the TSM.

Examples
--------
>>> node_iri("flat 7", "room_1").value
'https://w3id.org/tsm-kg/data/flat%207/room_1'
>>> id_of(node_iri("flat 7", "room_1"), "flat 7")
'room_1'
>>> relation_iri("tsm", "obj_2", "next to", "obj_1").value
'https://w3id.org/tsm-kg/data/tsm/obj_2/rel/next%20to/obj_1'
"""

from __future__ import annotations

from decimal import Decimal
from functools import lru_cache
from urllib.parse import quote

from pyoxigraph import NamedNode

from tsm_kg.errors import FormatError
from tsm_kg.io.rdf.vocab import DATA_NS, GRAPH_NS
from tsm_kg.model import ID_PATTERN


@lru_cache(maxsize=4096)
def _q(text: str) -> str:
    return quote(text, safe="")


def map_prefix(name: str) -> str:
    """The IRI prefix of every node of map ``name`` (ends with ``/``)."""
    return f"{DATA_NS}{_q(name)}/"


def map_iri(name: str) -> NamedNode:
    """The IRI of the map itself (a ``tsm:Map``)."""
    return NamedNode(DATA_NS + _q(name))


def graph_iri(name: str) -> NamedNode:
    """The named graph holding the asserted triples of map ``name``."""
    return NamedNode(GRAPH_NS + _q(name))


def inferred_graph_iri(name: str) -> NamedNode:
    """The named graph holding the triples the reasoning rules inferred for map ``name``."""
    return NamedNode(GRAPH_NS + _q(name) + "/inferred")


@lru_cache(maxsize=65536)
def node_iri(name: str, node_id: str) -> NamedNode:
    """The IRI of a room, door or object (cached: emitting names each node many times)."""
    return NamedNode(map_prefix(name) + node_id)


def jamb_iri(name: str, door_id: str, which: str) -> NamedNode:
    """The IRI of jamb ``"a"`` or ``"b"`` of a door."""
    return NamedNode(f"{map_prefix(name)}{door_id}/jamb/{which}")


def door_point_iri(name: str, door_id: str, label: str) -> NamedNode:
    """The IRI of one point of a door's point group."""
    return NamedNode(f"{map_prefix(name)}{door_id}/point/{_q(label)}")


def label_iri(name: str, object_id: str, rank: int) -> NamedNode:
    """The IRI of an object's label hypothesis of rank ``rank`` (1 = best)."""
    return NamedNode(f"{map_prefix(name)}{object_id}/label/{rank}")


def relation_iri(name: str, subject: str, predicate: str, obj: str, n: int = 1) -> NamedNode:
    """The IRI of the ``n``-th reified relation ``subject predicate obj`` of a map."""
    suffix = "" if n == 1 else f"/{n}"
    return NamedNode(f"{map_prefix(name)}{subject}/rel/{_q(predicate)}/{obj}{suffix}")


def edge_iri(name: str, source: str, behavior: str, target: str, room: str, n: int = 1) -> NamedNode:
    """The IRI of the ``n``-th navigation edge with this source, behaviour, target and room."""
    suffix = "" if n == 1 else f"/{n}"
    return NamedNode(f"{map_prefix(name)}edge/{source}/{behavior}/{target}/{room}{suffix}")


def sighting_iri(name: str, object_id: str, n: int) -> NamedNode:
    """The IRI of an object's ``n``-th sighting (1 is the oldest)."""
    return NamedNode(f"{map_prefix(name)}{object_id}/sighting/{n}")


def time_key(seconds: float) -> str:
    """A time as plain decimal digits, no exponent and no trailing zeros (``1e-05`` -> ``"0.00001"``).

    >>> time_key(1734300000.0), time_key(1e-5), time_key(0.1 + 0.2)
    ('1734300000', '0.00001', '0.30000000000000004')
    """
    text = format(Decimal(repr(float(seconds))), "f")
    return text.rstrip("0").rstrip(".") if "." in text else text


def recording_iri(name: str, seconds: float) -> NamedNode:
    """The IRI of the recording of map ``name`` made at ``seconds`` (the time its sightings carry)."""
    return NamedNode(f"{map_prefix(name)}recording/{time_key(seconds)}")


def id_of(iri: NamedNode | str, name: str) -> str:
    """The node or object id in one of map ``name``'s node IRIs; :class:`FormatError` otherwise."""
    if not isinstance(iri, (NamedNode, str)):
        raise FormatError(f"{iri} is not a node IRI of map {name!r} (expected {map_prefix(name)}<id>)")
    value = iri.value if isinstance(iri, NamedNode) else iri
    prefix = map_prefix(name)
    tail = value[len(prefix):] if value.startswith(prefix) else None
    if tail is None or not ID_PATTERN.match(tail):
        raise FormatError(f"<{value}> is not a node IRI of map {name!r} (expected {prefix}<id>)")
    return tail

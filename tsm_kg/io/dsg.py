"""Spark-DSG scene graphs (Hydra's 3-D scene graphs): a TSM written as one, and one read back as records.

:func:`write_dsg` saves a TSM as a ``spark_dsg.DynamicSceneGraph`` with
spark_dsg's own serialisation (``.json``, ``.sparkdsg`` or ``.bson``, by
the file's suffix), in the layers Hydra uses:

objects (layer 2)
    one node ``O(k)`` per scene object: ``name`` the object id,
    ``semantic_label`` its label's id in the objects' labelspace,
    ``position`` its mean, ``bounding_box`` an axis-aligned box about it
    whose sides are ``sqrt(12) * sigma`` (the box over which a uniform
    spread has the object's standard deviations); each object is a child
    of its room's place, as Hydra hangs objects under places. Relations are
    edges between the two objects.
places (layer 3)
    one node ``p(k)`` per room node and per door node of the topological
    map, at the node's position (z 0); a door place's ``distance`` (the
    free radius, Hydra's clearance) is half its opening. Navigation edges
    join them: each edge of the DSG stands for the TSM's directed edges
    between its two nodes (LR/ER or the two CRs), its weight the distance.
    A room's place is a child of the room; a door's place belongs to no
    room, since it joins two.
rooms (layer 4)
    one node ``R(k)`` per room: ``name`` the room id, ``semantic_label``
    its category's id in the rooms' labelspace, ``position`` the room node.
building (layer 5)
    one node ``B(0)`` named after the TSM, parent of every room.

Every node and edge also carries what the TSM knows beyond Spark-DSG's
fields under ``metadata["tsm"]`` (ids, labels, top-k labels, sigmas, point
counts, door jambs and point groups, edge behaviours), so reading the file
back gives the TSM exactly; a reader that ignores metadata (Hydra's tools)
sees an ordinary scene graph.

:func:`read_dsg` reads any such file, Hydra's included, into a
:class:`DsgGraph` of plain records; turning those into a TSM (and finding
doors, which Hydra does not have) is
:func:`tsm_kg.topology.infer_doors.tsm_from_dsg`.

spark_dsg is imported only by these functions.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tsm_kg.errors import DsgError
from tsm_kg.model import TSM, category_of

__all__ = ["DsgObject", "DsgPlace", "DsgRoom", "DsgGraph", "read_dsg", "write_dsg", "to_dsg", "SUFFIXES",
           "OBJECTS", "PLACES", "ROOMS", "BUILDINGS"]

OBJECTS, PLACES, ROOMS, BUILDINGS = 2, 3, 4, 5
SUFFIXES = (".json", ".sparkdsg", ".bson")
#: sides of the box whose uniform spread has standard deviation sigma: sqrt(12) * sigma
BOX_PER_SIGMA = math.sqrt(12.0)
_KEY = "tsm"


@dataclass(frozen=True)
class DsgRoom:
    """A room node: its symbol (``R(3)``), name, category from the labelspace, position, tsm metadata."""

    symbol: str
    name: str
    category: str | None
    position: tuple[float, float, float]
    meta: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class DsgPlace:
    """A place node: its symbol, position, clearance (``distance``), parent room symbol, tsm metadata."""

    symbol: str
    name: str
    position: tuple[float, float, float]
    distance: float
    room: str | None
    meta: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class DsgObject:
    """An object node: symbol, name, label, position, bounding-box sides, parent symbol, tsm metadata."""

    symbol: str
    name: str
    label: str
    position: tuple[float, float, float]
    box: tuple[float, float, float] | None
    parent: str | None
    meta: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class DsgGraph:
    """The layers of a scene graph that a TSM is made of, as plain records.

    ``place_edges`` join places (symbols) with the tsm metadata of each edge;
    ``object_edges`` join objects likewise; ``name`` is the building's name.
    """

    source: str
    rooms: tuple[DsgRoom, ...]
    places: tuple[DsgPlace, ...]
    objects: tuple[DsgObject, ...]
    place_edges: tuple[tuple[str, str, float, Mapping[str, Any]], ...]
    object_edges: tuple[tuple[str, str, Mapping[str, Any]], ...]
    name: str | None
    meta: Mapping[str, Any] = field(default_factory=dict)


def _dsg():
    try:
        import spark_dsg
    except ImportError as exc:  # pragma: no cover - spark-dsg is the dsg extra
        raise DsgError(f"Spark-DSG files need the spark-dsg package (pip install 'tsm-kg[dsg]'): {exc}") from None
    return spark_dsg


def _check_suffix(path: Path) -> None:
    if path.suffix not in SUFFIXES:
        raise DsgError(f"{path}: a scene graph file ends in {', '.join(SUFFIXES)} (spark_dsg picks the format by it)")


def _tsm_part(data: Any) -> dict[str, Any]:
    # spark_dsg hands metadata out as a read-only mappingproxy
    value = data.get(_KEY) if isinstance(data, Mapping) else None
    return dict(value) if isinstance(value, Mapping) else {}


def _meta(attrs: Any) -> dict[str, Any]:
    return _tsm_part(attrs.metadata.get())


# --------------------------------------------------------------------------- writing


def to_dsg(tsm: TSM):
    """The :class:`spark_dsg.DynamicSceneGraph` of ``tsm`` (see the module docstring)."""
    import numpy as np

    dsg = _dsg()
    g = dsg.DynamicSceneGraph()
    Sym = dsg.NodeSymbol

    def add(layer: int, symbol, attrs) -> None:
        if not g.add_node(layer, symbol, attrs):  # spark_dsg answers False rather than raising
            raise DsgError(f"spark_dsg refused node {symbol} in layer {layer}")

    def link(a, b, info=None) -> None:
        ok = g.insert_edge(a, b) if info is None else g.insert_edge(a, b, info)
        if not ok:
            raise DsgError(f"spark_dsg refused the edge {a} - {b}")

    def metadata(attrs, value: dict[str, Any]) -> None:
        attrs.metadata.set({_KEY: value})

    object_labels = sorted({o.label for r in tsm.rooms.values() for o in r.scene_graph.objects})
    object_ids = {name: k for k, name in enumerate(object_labels)}
    room_categories = sorted({category_of(r.label) for r in tsm.rooms.values() if r.label})
    room_ids = {name: k for k, name in enumerate(room_categories)}

    place_of: dict[str, Any] = {}
    for k, node_id in enumerate(tsm.topo.node_ids()):
        node = tsm.topo.node(node_id)
        p = dsg.PlaceNodeAttributes()
        p.name = node_id
        p.position = np.array([node.position[0], node.position[1], 0.0])
        if node_id in tsm.doors:
            p.distance = math.dist(node.a, node.b) / 2.0
            metadata(p, {"kind": "door", "id": node_id, "a": list(node.a), "b": list(node.b), "rooms": list(node.rooms),
                         "points": [[key, *v] for key, v in node.points.items()]})  # fmt: skip
        else:
            metadata(p, {"kind": "room", "id": node_id})
        place_of[node_id] = Sym("p", k)
        add(PLACES, place_of[node_id], p)

    building = Sym("B", 0)
    b = dsg.SemanticNodeAttributes()
    b.name = tsm.name
    rooms = list(tsm.rooms.values())
    centre = [sum(r.position[i] for r in rooms) / len(rooms) for i in (0, 1)] if rooms else [0.0, 0.0]
    b.position = np.array([centre[0], centre[1], 0.0])
    add(BUILDINGS, building, b)

    n_obj = 0
    for k, room in enumerate(rooms):
        r = dsg.RoomNodeAttributes()
        r.name = room.id
        r.position = np.array([room.position[0], room.position[1], 0.0])
        if room.label:
            r.semantic_label = room_ids[category_of(room.label)]
        metadata(r, {"id": room.id, "label": room.label, "frame": room.frame.value,
                     "label_confidence": room.label_confidence})  # fmt: skip
        symbol = Sym("R", k)
        add(ROOMS, symbol, r)
        link(building, symbol)
        link(symbol, place_of[room.id])
        obj_symbols = {}
        for o in room.scene_graph.objects:
            a = dsg.ObjectNodeAttributes()
            a.name = o.id
            a.semantic_label = object_ids[o.label]
            a.position = np.array(o.position, dtype=np.float64)
            sides = np.maximum(np.asarray(o.sigma, dtype=np.float32) * np.float32(BOX_PER_SIGMA), np.float32(0))
            a.bounding_box = dsg.BoundingBox(sides, np.asarray(o.position, dtype=np.float32))
            metadata(a, {"id": o.id, "label": o.label, "sigma": list(o.sigma), "labels": [list(p) for p in o.labels],
                         "points": o.points})  # fmt: skip
            obj_symbols[o.id] = Sym("O", n_obj)
            n_obj += 1
            add(OBJECTS, obj_symbols[o.id], a)
            link(place_of[room.id], obj_symbols[o.id])
        pairs: dict[tuple[str, str], list[dict[str, Any]]] = {}
        for k_rel, rel in enumerate(room.scene_graph.relations):
            key = tuple(sorted((rel.subject, rel.object)))
            # "order": the relation's place in its scene graph, as the DSG's edges have none
            pairs.setdefault(key, []).append({"subject": rel.subject, "predicate": rel.predicate,
                                              "object": rel.object, "score": rel.score, "order": k_rel})  # fmt: skip
        for (s, t), rels in pairs.items():
            info = dsg.EdgeAttributes()
            info.metadata.set({_KEY: {"relations": rels}})
            link(obj_symbols[s], obj_symbols[t], info)

    joined: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for k_edge, e in enumerate(tsm.edges):
        key = tuple(sorted((e.source, e.target)))
        joined.setdefault(key, []).append({"source": e.source, "target": e.target, "behavior": e.behavior.value,
                                           "distance": e.distance, "room": e.room, "order": k_edge})  # fmt: skip
    for (s, t), edges in joined.items():
        info = dsg.EdgeAttributes()
        info.weighted = True
        info.weight = min(e["distance"] for e in edges)
        info.metadata.set({_KEY: {"edges": edges}})
        link(place_of[s], place_of[t], info)

    if object_labels:
        g.set_labelspace(dsg.Labelspace(dict(enumerate(object_labels))), OBJECTS, 0)
    if room_categories:
        g.set_labelspace(dsg.Labelspace(dict(enumerate(room_categories))), ROOMS, 0)
    g.metadata.add({_KEY: {"name": tsm.name, "map": tsm.map, "format": 1}})
    return g


def write_dsg(tsm: TSM, path: str | os.PathLike[str]) -> Path:
    """Save ``tsm`` as a Spark-DSG file at ``path`` (format by suffix), atomically."""
    import tempfile

    out = Path(path)
    _check_suffix(out)
    g = to_dsg(tsm)
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.stem}.", suffix=out.suffix, dir=out.parent)
    os.close(fd)
    try:
        g.save(tmp, include_mesh=False)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp made it private; the graph is an ordinary output file
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return out


# --------------------------------------------------------------------------- reading


def _symbol(dsg: Any, node_id: int) -> str:
    return str(dsg.NodeSymbol(node_id))


def _category(space: Any, label: int) -> str | None:
    if space is None:
        return None
    name = space.get_category(int(label))
    return str(name) if name else None


def read_dsg(path: str | os.PathLike[str]) -> DsgGraph:
    """Read a Spark-DSG file (ours or Hydra's) into a :class:`DsgGraph`.

    Raises
    ------
    DsgError
        The file is missing, has a suffix spark_dsg does not read, or cannot be parsed.
    """
    dsg = _dsg()
    p = Path(path)
    if not p.is_file():
        raise DsgError(f"{p}: scene graph file not found")
    _check_suffix(p)
    try:
        g = dsg.DynamicSceneGraph.load(str(p))
    except Exception as exc:  # noqa: BLE001 - spark_dsg raises RuntimeError or its json library's errors
        raise DsgError(f"{p}: cannot be read as a Spark-DSG scene graph ({' '.join(str(exc).split())})") from None
    layers = set(g.layer_ids)
    object_space = g.get_labelspace(OBJECTS, 0) if OBJECTS in layers else None
    room_space = g.get_labelspace(ROOMS, 0) if ROOMS in layers else None

    def parent(node: Any) -> str | None:
        pid = node.get_parent()
        return _symbol(dsg, pid) if pid is not None else None

    rooms: list[DsgRoom] = []
    if ROOMS in layers:
        for node in g.get_layer(ROOMS).nodes:
            a = node.attributes
            label = None
            if a.semantic_label != a.NO_SEMANTIC_LABEL:
                label = _category(room_space, a.semantic_label)
            rooms.append(DsgRoom(_symbol(dsg, node.id.value), a.name, label, tuple(float(v) for v in a.position),
                                 _meta(a)))  # fmt: skip
    room_symbols = {r.symbol for r in rooms}
    places: list[DsgPlace] = []
    edges: list[tuple[str, str, float, dict[str, Any]]] = []
    if PLACES in layers:
        for partition in (0, 1):  # 3-D places, and Hydra's 2-D places (partition 1)
            try:
                layer = g.get_layer(PLACES, partition)
            except Exception:  # noqa: BLE001 - no such partition
                continue
            for node in layer.nodes:
                a = node.attributes
                up = parent(node)
                places.append(DsgPlace(_symbol(dsg, node.id.value), a.name, tuple(float(v) for v in a.position),
                                       float(getattr(a, "distance", 0.0)), up if up in room_symbols else None,
                                       _meta(a)))  # fmt: skip
            for e in layer.edges:
                info = e.info
                meta = _tsm_part(info.metadata.get())
                edges.append((_symbol(dsg, e.source), _symbol(dsg, e.target), float(info.weight), meta))
    objects: list[DsgObject] = []
    object_edges: list[tuple[str, str, dict[str, Any]]] = []
    if OBJECTS in layers:
        layer = g.get_layer(OBJECTS)
        for node in layer.nodes:
            a = node.attributes
            label = None
            if a.semantic_label != a.NO_SEMANTIC_LABEL:
                label = _category(object_space, a.semantic_label) or f"label_{int(a.semantic_label)}"
            box = a.bounding_box
            sides = tuple(float(v) for v in box.dimensions) if box.is_valid() else None
            objects.append(DsgObject(_symbol(dsg, node.id.value), a.name, label or "object",
                                     tuple(float(v) for v in a.position), sides, parent(node), _meta(a)))  # fmt: skip
        for e in layer.edges:
            meta = _tsm_part(e.info.metadata.get())
            object_edges.append((_symbol(dsg, e.source), _symbol(dsg, e.target), meta))
    name = None
    if BUILDINGS in layers:
        for node in g.get_layer(BUILDINGS).nodes:
            name = node.attributes.name or name
    return DsgGraph(str(p), tuple(rooms), tuple(places), tuple(objects), tuple(edges), tuple(object_edges), name,
                    _tsm_part(g.metadata.get()))  # fmt: skip


def export_dsg(source: str | os.PathLike[str], out: str | os.PathLike[str]) -> tuple[TSM, Path]:
    """Read a TSM (a build folder, ``tsm.json`` or RDF file) and save it as a Spark-DSG file at ``out``."""
    from tsm_kg.io.tsmfile import read_tsm

    tsm = read_tsm(source)
    return tsm, write_dsg(tsm, out)

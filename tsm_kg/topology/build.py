"""Build the navigation-behaviour topological map from an annotation and its map (paper III-A-2).

The steps of the paper's construction process, in order: load the metric
map (step 1, the Gmapping map saved as an occupancy grid), take the
annotated room and door nodes with their labels (steps 2-3), find each
door's rooms and its point group, attach the behaviours LR/ER/CR to the
edges (step 4) and their grid shortest-path lengths (step 5). Storing the
result (step 6) is :func:`tsm_kg.io.tsmjson.write`.
"""

from __future__ import annotations

import os
from pathlib import Path

from tsm_kg.errors import MapError, NoRouteError
from tsm_kg.model import TSM, Door, Room, TopoMap


def build_topomap(
    annotation_path: str | os.PathLike[str],
    *,
    robot_radius: float = 0.0,
    progress: bool = False,
    out_dir: str | os.PathLike[str] | None = None,
    name: str = "tsm",
) -> TSM:
    """Build the TSM's topological layer (rooms with empty scene graphs, doors, edges).

    Parameters
    ----------
    annotation_path : path-like
        The topology annotation (FORMATS.md section 2).
    robot_radius : float
        Metres; obstacles and unknown cells are inflated by it for the edge
        distances (0: the robot is a point).
    progress : bool
        Show progress bars.
    out_dir : path-like, optional
        The folder ``tsm.json`` will be written to. The TSM's ``map`` is the
        map YAML's path relative to it; by default relative to the
        annotation's folder (right for a ``tsm.json`` beside the annotation).
    name : str
        The TSM's name.

    Returns
    -------
    TSM

    Raises
    ------
    AnnotationError
        The annotation is invalid, a room position is off the free space,
        two rooms share a region, or a door's rooms cannot be resolved.
    MapError
        The map cannot be loaded.
    NoRouteError
        Two nodes of one room are not connected inside it.
    """
    from tsm_kg.io import annotation as annotation_io
    from tsm_kg.io.rosmap import load_map
    from tsm_kg.topology.distances import traversable
    from tsm_kg.topology.doors import close_doors, infer_rooms, make_door
    from tsm_kg.topology.edges import build_edges

    if robot_radius < 0:
        raise ValueError(f"robot_radius must be >= 0, got {robot_radius!r}")
    ann_path = Path(annotation_path)
    ann = annotation_io.read(ann_path)
    map_yaml = annotation_io.map_path(ann_path, ann)
    if not os.path.lexists(map_yaml):
        raise MapError(f"{ann_path}: map: {map_yaml}: cannot read map YAML: no such file")
    grid = load_map(map_yaml)
    source = str(ann_path)
    regions = close_doors(grid, ann, source)
    door_rooms = infer_rooms(grid, ann, regions, source)
    rooms = {r.id: Room(r.id, r.label, (float(r.position[0]), float(r.position[1]))) for r in ann.rooms}
    doors: dict[str, Door] = {d.id: make_door(d, door_rooms[d.id], ann.door_point_spacing) for d in ann.doors}
    mask = traversable(grid, robot_radius)
    try:
        edges = build_edges(grid, regions, rooms, doors, mask, robot_radius=robot_radius, progress=progress)
    except NoRouteError as exc:  # name the annotation whose nodes cannot be joined
        raise NoRouteError(f"{source}: {exc}") from None
    base = Path(out_dir) if out_dir is not None else ann_path.parent
    map_ref = Path(os.path.relpath(map_yaml.absolute(), base.absolute())).as_posix()
    return TSM(TopoMap(rooms, doors, edges), name=name, map=map_ref)


def build_topomap_file(
    annotation_path: str | os.PathLike[str],
    out_path: str | os.PathLike[str],
    *,
    robot_radius: float = 0.0,
    progress: bool = False,
) -> TSM:
    """Build the topological map of an annotation and write it as ``tsm.json`` to ``out_path`` (atomically).

    The TSM's ``map`` is relative to ``out_path``'s folder. Raises as
    :func:`build_topomap`; nothing is written on an error.
    """
    from tsm_kg.io import tsmjson

    out = Path(out_path)
    tsm = build_topomap(annotation_path, robot_radius=robot_radius, progress=progress, out_dir=out.parent)
    tsmjson.write(tsm, out)
    return tsm


def auto_annotation_file(
    map_yaml: str | os.PathLike[str], out_path: str | os.PathLike[str], *, seal: bool = False,
    method: str = "passage",
):
    """Propose a topology annotation for a ROS map (automatic segmentation) and write it to ``out_path``.

    Uses :func:`tsm_kg.topology.segment.auto_annotate`; the annotation's
    ``map`` is the map YAML relative to ``out_path``'s folder. With
    ``seal=True`` it uses :func:`~tsm_kg.topology.segment.auto_annotate_sealed`
    instead, which keeps rooms apart that noisy walls join through small
    gaps: the gaps are walled up in a copy of the map, written beside the
    annotation as ``<stem>.map.yaml`` / ``<stem>.map.pgm``, and the annotation
    points at that copy. ``method`` names the segmentation method
    (:data:`tsm_kg.topology.segment.METHODS`). Returns the
    :class:`~tsm_kg.model.Annotation`.
    """
    from tsm_kg.io import annotation as annotation_io
    from tsm_kg.io.rosmap import load_map, write_map
    from tsm_kg.topology.segment import auto_annotate, auto_annotate_sealed

    out = Path(out_path)
    grid = load_map(map_yaml)
    if seal:
        sealed_yaml = out.with_name(f"{out.stem}.map.yaml")
        ann, sealed = auto_annotate_sealed(grid, sealed_yaml.name, method=method)
        write_map(sealed, sealed_yaml)
    else:
        map_ref = Path(os.path.relpath(Path(map_yaml).absolute(), out.parent.absolute())).as_posix()
        ann = auto_annotate(grid, map_ref, method=method)
    annotation_io.write(ann, out)
    return ann


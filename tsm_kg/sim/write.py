"""Write a synthetic house as the inputs of FORMATS.md plus its ground truth.

``write_house(house, out)`` writes::

    out/map.yaml, out/map.pgm       the occupancy grid (ROS map_server, FORMATS.md 1)
    out/topology.yaml               rooms with labels and positions, doors WITHOUT rooms:
                                    the door -> room links must be inferred from the map
    out/topology_rooms.yaml         the same with every door's rooms given
    out/truth.json                  the ground truth (docs/sim.md)

Same house, ``noise`` and ``seed`` give identical bytes. :func:`write_house_dir`
(what ``tsm-kg sim`` calls) writes the same files into a fresh folder that
replaces ``out`` as a whole, so a kill never leaves a half-written house.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from tsm_kg.io.atomic import atomic_dir, atomic_write
from tsm_kg.model.annotation import Annotation, DoorSpec, RoomSpec
from tsm_kg.sim.house import House, rasterise
from tsm_kg.sim.truth import truth_dict

#: File names ``write_house`` writes, by role.
FILES = {
    "map": "map.yaml",
    "image": "map.pgm",
    "topology": "topology.yaml",
    "topology_rooms": "topology_rooms.yaml",
    "truth": "truth.json",
}


def annotation_of(house: House, *, with_rooms: bool, door_point_spacing: float = 0.4) -> Annotation:
    """The topology annotation a person would draw on the house's map.

    ``with_rooms=False`` leaves every door's ``rooms`` out, so that a
    builder has to infer them from the grid.
    """
    return Annotation(
        map=FILES["map"],
        rooms=tuple(RoomSpec(r.id, r.label, r.position) for r in house.rooms),
        doors=tuple(DoorSpec(d.id, d.a, d.b, d.rooms if with_rooms else None) for d in house.doors),
        door_point_spacing=door_point_spacing,
    )


def truth_json(house: House) -> str:
    """The text of ``truth.json``."""
    return json.dumps(truth_dict(house), indent=1, allow_nan=False) + "\n"


def write_house(house: House, out_dir: str | os.PathLike[str], *, noise: float = 0.0, seed: int = 0) -> dict[str, Path]:
    """Write the map, both annotations and ``truth.json`` of ``house`` into ``out_dir``.

    Parameters
    ----------
    house : House
    out_dir : path-like
        Created if missing; files in it are replaced atomically one by one.
    noise, seed : float, int
        Passed to :func:`tsm_kg.sim.house.rasterise` (noise off by default).

    Returns
    -------
    dict
        Path per role: ``map``, ``image``, ``topology``, ``topology_rooms``, ``truth``.
    """
    from tsm_kg.io import annotation, rosmap

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {role: out / name for role, name in FILES.items()}
    rosmap.write_map(rasterise(house, noise=noise, seed=seed), paths["map"], FILES["image"])
    annotation.write(annotation_of(house, with_rooms=False), paths["topology"])
    annotation.write(annotation_of(house, with_rooms=True), paths["topology_rooms"])
    atomic_write(paths["truth"], truth_json(house))
    return paths


def write_house_dir(house: House, out_dir: str | os.PathLike[str], *, noise: float = 0.0, seed: int = 0,
                    force: bool = False) -> dict[str, Path]:
    """:func:`write_house` into a new folder that replaces ``out_dir`` whole, atomically.

    An earlier house folder there (one holding ``truth.json`` or ``map.yaml``) is
    replaced with everything in it; a regular file, or a folder of other
    files, only with ``force`` (:func:`tsm_kg.io.atomic.check_output`).
    """
    out = Path(out_dir)
    with atomic_dir(out, force=force, ours=(FILES["truth"], FILES["map"])) as tmp:
        write_house(house, tmp, noise=noise, seed=seed)
    return {role: out / name for role, name in FILES.items()}

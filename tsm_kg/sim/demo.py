"""The demo house: its input files (cached) and its ground-truth TSM.

:func:`demo_tsm` is the *ground-truth demo map*: the topological map the
project's own builder makes from the demo house's map and annotation
(doors' rooms inferred, edge lengths from grid shortest paths), whose rooms
carry scene graphs taken straight from the furniture boxes rather than from
perception. The question-answering command uses it as its default map until
the perception pipeline builds one from video. A pre-built copy ships as
``tsm_kg/data/demo_tsm.json`` (see :func:`embedded_demo_path`) so that
loading it takes milliseconds; a test checks it equals what the generator
builds now. Refresh it with::

    python -m tsm_kg.sim.demo --write-embedded

The inputs (``map.yaml``, ``topology.yaml``, ``truth.json``...) are
generated into a cache folder by :func:`demo_dir` and regenerated whenever
the generator changes.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from tsm_kg.io import tsmjson
from tsm_kg.io.atomic import atomic_dir
from tsm_kg.model import TSM, Room, TopoMap
from tsm_kg.sim.house import House
from tsm_kg.sim.layouts import demo_house
from tsm_kg.sim.truth import scene_graphs
from tsm_kg.sim.write import FILES, truth_json, write_house

__all__ = ["demo_house", "demo_dir", "demo_tsm", "embedded_demo_path", "load_embedded_demo", "GENERATOR_VERSION"]

#: Bump when the writer or the builder's output changes in a way the house's
#: own fingerprint cannot see; the cache key also hashes the house and truth.
GENERATOR_VERSION = "1"

#: Name of the demo TSM (and its RDF graph).
DEMO_NAME = "demo_house"

_VERSION_FILE = "generator_version.txt"


def embedded_demo_path() -> Path:
    """Path of the committed ground-truth demo map ``tsm_kg/data/demo_tsm.json``."""
    from tsm_kg.resources import package_file

    return package_file("demo_tsm.json", must_exist=False)


def load_embedded_demo() -> TSM:
    """Read the committed demo map (fast: no grid work)."""
    return tsmjson.read(embedded_demo_path())


def _fingerprint(house: House) -> str:
    digest = hashlib.sha256((repr(house) + truth_json(house)).encode("utf-8")).hexdigest()[:16]
    return f"{GENERATOR_VERSION}-{digest}"


def default_cache() -> Path:
    """``$TSM_KG_CACHE``, else ``$XDG_CACHE_HOME/tsm-kg``, else ``~/.cache/tsm-kg``."""
    if os.environ.get("TSM_KG_CACHE"):
        return Path(os.environ["TSM_KG_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "tsm-kg"


def demo_dir(cache: str | os.PathLike[str] | None = None) -> Path:
    """Return a folder holding the demo house's inputs, generating it if needed.

    The folder ``<cache>/demo_house`` holds ``map.yaml``, ``map.pgm``,
    ``topology.yaml`` (doors without rooms), ``topology_rooms.yaml``,
    ``truth.json`` and ``tsm.json`` (the ground-truth demo map, with
    ``map: map.yaml``). It is rebuilt, atomically, when its recorded
    generator version differs from the current one.
    """
    house = demo_house()
    version = _fingerprint(house)
    folder = Path(cache) if cache is not None else default_cache()
    target = folder / DEMO_NAME
    stamp = target / _VERSION_FILE
    if stamp.is_file() and stamp.read_text(encoding="utf-8").strip() == version:
        return target
    with atomic_dir(target) as tmp:
        write_house(house, tmp)
        tsm = _ground_truth_tsm(house, tmp / FILES["topology"])
        tsmjson.write(TSM(tsm.topo, tsm.name, FILES["map"]), tmp / "tsm.json")
        (tmp / _VERSION_FILE).write_text(version + "\n", encoding="utf-8")
    return target


def _ground_truth_tsm(house: House, annotation_path: Path) -> TSM:
    from tsm_kg.topology.build import build_topomap

    built = build_topomap(annotation_path, robot_radius=0.0)
    graphs = scene_graphs(house)
    rooms = {
        rid: Room(r.id, r.label, r.position, graphs[rid], r.frame, r.label_confidence)
        for rid, r in built.topo.rooms.items()
    }
    return TSM(TopoMap(rooms, dict(built.topo.doors), built.topo.edges), name=house.name, map=None)


def demo_tsm(cache: str | os.PathLike[str] | None = None) -> TSM:
    """The ground-truth demo map: the built topology of the demo house with furniture scene graphs.

    Rooms, doors and edges come from :func:`tsm_kg.topology.build.build_topomap`
    on the demo's ``topology.yaml`` (door rooms inferred); each room's
    scene graph is :func:`tsm_kg.sim.truth.scene_graphs` of the furniture.
    ``map`` is ``None`` (the map lives in :func:`demo_dir`).
    """
    return _ground_truth_tsm(demo_house(), demo_dir(cache) / FILES["topology"])


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tsm_kg.sim.demo", description=__doc__.splitlines()[0])
    parser.add_argument("--write-embedded", action="store_true", help=f"rewrite {embedded_demo_path()}")
    parser.add_argument("--out", type=Path, help="also write the demo inputs into this folder")
    args = parser.parse_args(argv)
    if args.out is not None:
        for role, path in write_house(demo_house(), args.out).items():
            print(f"{role}: {path}")
    if args.write_embedded:
        tsmjson.write(demo_tsm(), embedded_demo_path())
        print(f"wrote {embedded_demo_path()}")
    if args.out is None and not args.write_embedded:
        print(demo_dir())
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Write the hostile corpus of this folder (run from the repository root: ``python tests/fuzz/corpus/make_corpus.py``).

Each file is a known way to break a reader: decompression bombs, deep nesting, alias bombs, huge numbers,
literals where IRIs belong, samples above maxval, a door point spacing of 1e-9. ``cases.json`` says which
command reads each one and what its one error line must say. The files are checked in; this script says how
they were made, and makes the same bytes again.
"""

from __future__ import annotations

import gzip
import json
import struct
import zlib
from pathlib import Path

HERE = Path(__file__).resolve().parent
HUB = "../../data/topology/hub.yaml"  # the small real map of tests/data, relative to this folder


def tsm_dict(map_ref: str | None = HUB) -> dict:
    room = {"type": "room", "label": "kitchen_1", "position": [0.55, 0.55], "frame": "map",
            "scene_graph": {"objects": [{"id": "obj_1", "label": "table", "position": [0.5, 0.5, 0.4],
                                         "sigma": [0.1, 0.1, 0.1], "labels": [["table", 0.9]], "points": 10}],
                            "relations": []}}
    hall = {"type": "room", "label": "corridor_1", "position": [1.55, 1.55], "frame": "map",
            "scene_graph": {"objects": [], "relations": []}}
    door = {"type": "door", "position": [1.05, 0.55], "a": [1.05, 0.4], "b": [1.05, 0.7], "rooms": ["room_a", "room_b"],
            "points": {}}
    edges = [{"source": "room_a", "target": "door_1", "behavior": "LR", "distance": 0.5, "room": "room_a"},
             {"source": "door_1", "target": "room_b", "behavior": "ER", "distance": 1.2, "room": "room_b"}]
    out = {"name": "corpus", "nodes": {"room_a": room, "room_b": hall, "door_1": door}, "edges": edges}
    if map_ref:
        out["map"] = map_ref
    return out


def png(width: int, height: int) -> bytes:
    """A complete 8-bit greyscale PNG of width x height black pixels, compressed as far as zlib goes."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    comp = zlib.compressobj(9)
    row = b"\x00" * (width + 1)
    body = b"".join(comp.compress(row) for _ in range(height)) + comp.flush()
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", body) + chunk(b"IEND", b"")


def map_yaml(image: str) -> str:
    return (f"image: {image}\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\n"
            "free_thresh: 0.196\n")


def topology(map_ref: str, spacing: str = "0.15", door_a: str = "[1.05, 0.4]") -> str:
    return (f"map: {map_ref}\ndoor_point_spacing: {spacing}\nrooms:\n"
            "  - {id: room_a, label: kitchen_1, position: [0.55, 0.55]}\n"
            "  - {id: room_b, label: corridor_1, position: [1.55, 1.55]}\n"
            "  - {id: room_c, label: living_room_1, position: [1.55, 0.55]}\n"
            "  - {id: room_d, label: bedroom_1, position: [2.55, 0.55]}\n"
            f"doors:\n  - {{id: door_1, a: {door_a}, b: [1.05, 0.7]}}\n"
            "  - {id: door_2, a: [1.3, 1.05], b: [1.6, 1.05], rooms: [room_c, room_b]}\n"
            "  - {id: door_3, a: [1.7, 1.05], b: [2.0, 1.05]}\n"
            "  - {id: door_4, a: [2.4, 1.05], b: [2.7, 1.05]}\n")


def video(folder: Path, *, intrinsics: str = "500 0 48 0\n0 500 36 0\n0 0 1 0\n0 0 0 1\n",
          labels: str | None = None) -> None:
    (folder / "intrinsic").mkdir(parents=True, exist_ok=True)
    (folder / "color").mkdir(exist_ok=True)
    (folder / "color" / ".keep").write_text("")
    for name in ("intrinsic_color.txt", "intrinsic_depth.txt"):
        (folder / "intrinsic" / name).write_text(intrinsics)
    if labels is not None:
        (folder / "labels.tsv").write_text(labels)


def explore_config(video_dir: str, log: str) -> str:
    return (f"topology: explore_topology.yaml\nexploration:\n  video: {video_dir}\n  log: {log}\n"
            "  robot_speed: 0.2\n  log_interval: 1.0\ndetector: scannet-labels\n")


def main() -> None:
    w = lambda name, data: (HERE / name).write_bytes(data if isinstance(data, bytes) else data.encode("utf-8"))  # noqa: E731

    # tsm.json
    w("tsm_good.json", json.dumps(tsm_dict(), indent=1))
    w("tsm_deep.json", '{"nodes": ' + "[" * 100_000 + "]" * 100_000 + ', "edges": []}')
    bad = tsm_dict()
    text = json.dumps(bad).replace('"distance": 0.5', '"distance": NaN')
    w("tsm_nan.json", text)
    huge = tsm_dict()
    huge["nodes"]["room_b"]["position"] = [1e308, -1e308]
    w("tsm_1e308.json", json.dumps(huge))
    w("tsm_nodes_list.json", '{"nodes": [], "edges": []}')
    w("tsm_big_int.json", json.dumps(tsm_dict()).replace('"points": 10', '"points": ' + "9" * 5000))

    # Turtle
    import sys

    sys.path.insert(0, str(HERE.parents[1]))
    from conftest import make_flat  # noqa: E402 - the shared hand-made map of the suite

    from tsm_kg.io.rdf.emit import serialize

    ttl = serialize(make_flat(), "ttl").decode()
    w("literal_iri.ttl", ttl + '\n<https://w3id.org/tsm-kg/data/flat_7> tsm:hasDoor "x" .\n')
    w("blank_jamb.ttl", ttl.replace("tsm:jambA map:door_1\\/a", "tsm:jambA _:b0", 1) if "tsm:jambA map:door_1\\/a" in ttl
      else ttl + "\nmap:door_1 tsm:jambA _:b0 .\n")
    w("broken.ttl", ttl[: len(ttl) // 2])

    # topology annotations
    w("topo_rooms_dict.yaml", f"map: {HUB}\nrooms: {{}}\n")
    w("topo_tiny_spacing.yaml", topology(HUB, spacing="0.000000001"))
    w("topo_far_jamb.yaml", topology(HUB, door_a="[200.0, 0.4]"))
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 10)]
    w("topo_alias_bomb.yaml", f"map: {HUB}\n" + "\n".join(lines) + "\nrooms: []\n")
    w("topo_deep.yaml", f"map: {HUB}\nrooms: " + "[" * 5000 + "]" * 5000 + "\n")

    # maps
    w("map_above_maxval.pgm", b"P5\n31 21\n100\n" + bytes([100] * (31 * 21 - 1)) + bytes([205]))
    w("map_above_maxval.yaml", map_yaml("map_above_maxval.pgm"))
    w("topo_maxval.yaml", topology("map_above_maxval.yaml"))
    w("bomb.png", png(12000, 12000))
    w("map_bomb.yaml", map_yaml("bomb.png"))
    w("topo_bomb.yaml", topology("map_bomb.yaml"))
    w("map_deep.yaml", "image: " + "[" * 3000 + "]" * 3000 + "\n")
    w("topo_map_deep.yaml", topology("map_deep.yaml"))

    # MRPT
    name = b"COccupancyGridMap2D"
    head = bytes([0x80 | len(name)]) + name + bytes([3, 8]) + struct.pack("<II5f", 20000, 20000, 0.0, 1000.0, 0.0, 1000.0, 0.05)
    comp = zlib.compressobj(9, zlib.DEFLATED, 16 + zlib.MAX_WBITS)
    w("bomb.gridmap.gz", comp.compress(head) + b"".join(comp.compress(b"\x00" * (1 << 20)) for _ in range(32)) + comp.flush())
    w("short.gridmap.gz", gzip.compress(head + b"\x00" * 64, mtime=0)[:40])

    # build configurations (paths relative to this folder)
    w("explore_topology.yaml", topology(HUB))
    w("build_rooms_dict.yaml", "topology: explore_topology.yaml\nrooms: {}\ndetector: scannet-labels\n")
    video(HERE / "video")
    w("log_1e300.csv", "t,x,y\n0,0.55,0.55\n1,0.55,1.0e300\n")
    w("log_nul.csv", "t,x,y\n0,0.55,0.55\n1,0.55,\x000.6\n")
    w("explore_bad_log.yaml", explore_config("video", "log_1e300.csv"))
    w("explore_nul_log.yaml", explore_config("video", "log_nul.csv"))
    w("log_good.csv", "t,x,y\n0,0.55,0.55\n1,0.6,0.55\n")
    video(HERE / "video_intrinsics", intrinsics="1e308 0 48 0\n0 500 36 0\n0 0 1 0\n0 0 0 1\n")
    w("explore_bad_intrinsics.yaml", explore_config("video_intrinsics", "log_good.csv"))
    video(HERE / "video_labels", labels="id\tcategory\nchair\t5\n")
    w("explore_bad_labels.yaml", explore_config("video_labels", "log_good.csv"))

    # truth
    w("truth_deep.json", '{"rooms": ' + "{\"a\": " * 3000 + "1" + "}" * 3000 + "}")
    w("truth_routes.json", json.dumps({"rooms": {"room_a": {"label": "kitchen_1", "position": [0.5, 0.5]}},
                                       "routes": [{"source": "room_a", "nodes": "room_a"}]}))


if __name__ == "__main__":
    main()

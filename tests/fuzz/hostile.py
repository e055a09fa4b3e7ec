"""Hostile inputs for every reader, as hypothesis strategies, and the rule each case must keep.

A case *holds* when the reader either accepts the input or raises a
:class:`~tsm_kg.errors.TsmError` whose message is one line's worth of text
naming the file, and no warning was issued on the way. Anything else (another
exception, a warning, a message that names no file) *breaks*.

``tests/fuzz/test_readers.py`` runs a few dozen derandomised cases per reader in
every ``make test``; ``bench/fuzz.py`` runs thousands and prints cases tried and
held. Both load this file by path (tests are not a package).

Readers (name -> what is written and read):

``map``          a map YAML and its PGM or PNG, through :func:`tsm_kg.io.rosmap.load_map`
``topology``     an annotation over a small real map, read and built (:func:`tsm_kg.topology.build.build_topomap`)
``config``       a build configuration (:func:`tsm_kg.io.config.read`)
``matrix``       a pose or intrinsics file (:func:`tsm_kg.io.scannet.read_matrix4`, intrinsics checks)
``labels``       a ``labels.tsv`` (:func:`tsm_kg.io.scannet.read_labels_tsv`)
``tsmjson``      a ``tsm.json`` (:func:`tsm_kg.io.tsmfile.read_tsm`)
``turtle``       a ``tsm.ttl`` (:func:`tsm_kg.io.tsmfile.read_tsm`)
``explog``       an exploration log (:func:`tsm_kg.io.explog.read`)
``mrpt``         an MRPT grid map, gzip or not (:func:`tsm_kg.io.mrpt.load_mrpt_gridmap`)
``truth``        a truth file, read and scored (:func:`tsm_kg.evaluate.evaluate`)
"""

from __future__ import annotations

import gzip
import io
import json
import struct
import tempfile
import traceback
import warnings
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hypothesis import strategies as st

DATA = Path(__file__).parents[1] / "data" / "topology"

# --------------------------------------------------------------------------- values

NUMBERS = st.one_of(
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -0.0, 1e-9, 1e-300, 5e-324, 1e308, -1e308, 1e9, 1e9 + 1, 2**31, 2**63, 0.196, 0.65, 255, 65536]),
)
TEXT = st.one_of(
    st.text(max_size=20),
    st.sampled_from(["", " ", "\x00", "\n", "room_1", "door_1", "../../etc/passwd", "/dev/zero", "nan", "inf",
                     "1e400", "-", "~", "{", "[", "*a", "&a", "!!python/object:os.system", "x" * 5000]),
)
SCALARS = st.one_of(st.none(), st.booleans(), NUMBERS, TEXT)
VALUES = st.recursive(SCALARS, lambda inner: st.lists(inner, max_size=5) | st.dictionaries(TEXT, inner, max_size=4),
                      max_leaves=12)
NUMBER_TEXT = st.one_of(NUMBERS.map(repr), st.sampled_from(["1e308", "-1e308", "1e999", "nan", "-inf", "0x10", "1_0",
                                                             "", "١", "\x00", "1e-400", "9" * 400]))


def mutate(text: str) -> st.SearchStrategy[str]:
    """``text`` with a few characters replaced, inserted or removed, or lines dropped or repeated."""
    lines = text.splitlines(keepends=True)

    @st.composite
    def edit(draw: Any) -> str:
        out = text
        for _ in range(draw(st.integers(1, 4))):
            kind = draw(st.sampled_from(["replace", "insert", "delete", "drop_line", "dup_line"]))
            if not out:
                break
            i = draw(st.integers(0, len(out) - 1))
            piece = draw(st.sampled_from(["\x00", "[", "]", "{", "}", ":", ",", "-", "\"", "'", "#", "\n", " ", "9",
                                          "e308", "nan", "*", "&", "\t", "é", "\\", "<", ">", "_:", "^^"]))
            if kind == "replace":
                out = out[:i] + piece + out[i + 1:]
            elif kind == "insert":
                out = out[:i] + piece + out[i:]
            elif kind == "delete":
                out = out[:i] + out[i + draw(st.integers(1, 20)):]
            else:
                ls = out.splitlines(keepends=True) or lines
                j = draw(st.integers(0, len(ls) - 1))
                ls = ls[:j] + ls[j + 1:] if kind == "drop_line" else ls[:j] + [ls[j]] * draw(st.integers(2, 50)) + ls[j:]
                out = "".join(ls)
        return out

    return edit()


@st.composite
def replace_somewhere(draw: Any, data: Any) -> Any:
    """A deep copy of JSON-like ``data`` with one node (picked by walking down) replaced by a hostile value."""
    data = json.loads(json.dumps(data))
    if not isinstance(data, (dict, list)) or not data:
        return draw(VALUES)
    node = data
    while True:
        keys = list(node.keys()) if isinstance(node, dict) else list(range(len(node)))
        if not keys:
            return data
        key = draw(st.sampled_from(keys))
        child = node[key]
        if isinstance(child, (dict, list)) and child and draw(st.booleans()):
            node = child
            continue
        choice = draw(st.integers(0, 3))
        if choice == 0 and isinstance(node, dict):
            del node[key]
        else:
            node[key] = draw(VALUES)
        return data


# --------------------------------------------------------------------------- the rule


def held(run: Callable[[], Any], names: list[str]) -> tuple[bool, str]:
    """Run a reader; (True, what happened) if it accepted or raised a TsmError naming one of ``names``."""
    from tsm_kg.errors import TsmError

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            run()
            outcome = None
        except TsmError as exc:
            outcome = exc
        except RecursionError:
            return False, "RecursionError:\n" + traceback.format_exc(limit=-8)
        except Exception as exc:  # noqa: BLE001 - that is what the harness looks for
            return False, f"{type(exc).__name__}: {exc}\n" + traceback.format_exc(limit=-8)
    if caught:
        return False, "warning: " + "; ".join(f"{w.category.__name__}: {w.message}" for w in caught[:3])
    if outcome is None:
        return True, "accepted"
    message = " ".join(str(outcome).split())
    if not message or not any(name in message for name in names):
        return False, f"{type(outcome).__name__} names no file: {message[:300]!r}"
    if len(message) > 2000:
        return False, f"message of {len(message)} characters"
    return True, message


# --------------------------------------------------------------------------- readers

MAP_YAML = {"image": "map.pgm", "resolution": 0.1, "origin": [0.0, 0.0, 0.0], "negate": 0,
            "occupied_thresh": 0.65, "free_thresh": 0.196}


def _yaml_text(value: Any) -> str:
    import yaml

    return yaml.safe_dump(value, allow_unicode=True)


def _pgm(width: int, height: int, maxval: int, samples: bytes) -> bytes:
    return f"P5\n{width} {height}\n{maxval}\n".encode() + samples


def _png(width: int, height: int, body: bytes | None = None) -> bytes:
    """A PNG whose header says ``width`` x ``height`` (a real one when the data matches, a bomb when it is huge)."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    raw = body if body is not None else zlib.compress((b"\x00" + b"\xfe" * min(width, 64)) * min(height, 64))
    ihdr = struct.pack(">IIBBBBB", width & 0xFFFFFFFF, height & 0xFFFFFFFF, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", raw) + chunk(b"IEND", b"")


@st.composite
def map_image(draw: Any) -> tuple[str, bytes]:
    kind = draw(st.sampled_from(["pgm", "pgm_raw", "png_real", "png_header", "junk"]))
    if kind == "pgm":
        w, h = draw(st.integers(-1, 6)), draw(st.integers(-1, 6))
        maxval = draw(st.sampled_from([0, 1, 100, 205, 255, 256, 1000, 65535, 65536, 10**12]))
        n = max(w, 0) * max(h, 0) * (2 if maxval > 255 else 1)
        samples = draw(st.binary(min_size=0, max_size=n + 4))
        return "map.pgm", _pgm(w, h, maxval, samples)
    if kind == "pgm_raw":
        return "map.pgm", b"P5" + draw(st.binary(max_size=40))
    if kind == "png_real":
        from PIL import Image

        mode = draw(st.sampled_from(["L", "LA", "RGB", "RGBA", "P", "1", "I;16", "I", "F", "CMYK"]))
        w, h = draw(st.integers(1, 5)), draw(st.integers(1, 5))
        buf = io.BytesIO()
        img = Image.new(mode, (w, h))
        img.save(buf, format="TIFF" if mode in ("F", "CMYK", "I") else "PNG")
        return "map.png", buf.getvalue()
    if kind == "png_header":
        side = draw(st.sampled_from([1, 3, 9999, 10001, 12000, 20000, 70000, 2**31 - 1, 2**32 - 1]))
        return "map.png", _png(side, draw(st.sampled_from([1, 3, side])))
    return "map.png", draw(st.binary(max_size=64))


@st.composite
def map_case(draw: Any) -> dict[str, bytes]:
    meta = dict(MAP_YAML)
    name, image = draw(map_image()) if draw(st.booleans()) else ("map.pgm", _pgm(3, 3, 255, bytes([254, 0, 205] * 3)))
    meta["image"] = name
    meta = draw(replace_somewhere(meta)) if draw(st.booleans()) else meta
    text = _yaml_text(meta)
    if draw(st.integers(0, 3)) == 0:
        text = draw(mutate(text))
    return {"map.yaml": text.encode("utf-8", "surrogatepass"), name: image}


def run_map(folder: Path, files: dict[str, bytes]) -> tuple[bool, str]:
    from tsm_kg.io.rosmap import load_map

    return held(lambda: load_map(folder / "map.yaml"), ["map.yaml", "map.pgm", "map.png"])


TOPOLOGY = (DATA / "hub_topology.yaml").read_text()


@st.composite
def topology_case(draw: Any) -> dict[str, bytes]:
    import yaml

    data = yaml.safe_load(TOPOLOGY)
    data["map"] = str(DATA / "hub.yaml")
    choice = draw(st.integers(0, 4))
    if choice == 0:
        text = draw(mutate(_yaml_text(data)))
    elif choice == 1:
        data["door_point_spacing"] = draw(NUMBERS)
        text = _yaml_text(data)
    elif choice == 2:
        door = draw(st.sampled_from(data["doors"]))
        door[draw(st.sampled_from(["a", "b"]))] = [draw(NUMBERS), draw(NUMBERS)]
        text = _yaml_text(data)
    else:
        text = _yaml_text(draw(replace_somewhere(data)))
    return {"topology.yaml": text.encode("utf-8", "surrogatepass")}


def run_topology(folder: Path, files: dict[str, bytes]) -> tuple[bool, str]:
    from tsm_kg.topology.build import build_topomap

    return held(lambda: build_topomap(folder / "topology.yaml"), ["topology.yaml", "hub.yaml", "hub.pgm"])


CONFIG = {"topology": "t.yaml", "rooms": {"room_1": "scans/a"}, "detector": "scannet-labels",
          "exploration": {"video": "scans/a", "log": "log.csv", "robot_speed": 0.2, "log_interval": 2.0},
          "robot_radius": 0.0, "name": "house", "perception": {}}


@st.composite
def config_case(draw: Any) -> dict[str, bytes]:
    data = json.loads(json.dumps(CONFIG))
    data.pop(draw(st.sampled_from(["rooms", "exploration"])))
    data = draw(replace_somewhere(data))
    text = _yaml_text(data)
    if draw(st.integers(0, 3)) == 0:
        text = draw(mutate(text))
    return {"build.yaml": text.encode("utf-8", "surrogatepass"), "t.yaml": b"map: m.yaml\n", "scans/a/x": b"",
            "log.csv": b"t,x,y\n0,1,1\n"}


def run_config(folder: Path, files: dict[str, bytes]) -> tuple[bool, str]:
    from tsm_kg.io import config

    return held(lambda: config.read(folder / "build.yaml"), ["build.yaml"])


@st.composite
def matrix_case(draw: Any) -> dict[str, bytes]:
    n = draw(st.sampled_from([16, 16, 16, 15, 17, 0]))
    tokens = [draw(NUMBER_TEXT) if draw(st.integers(0, 4)) == 0 else repr(float(i % 5 == 0)) for i in range(n)]
    text = "\n".join(" ".join(tokens[i:i + 4]) for i in range(0, n, 4))
    if draw(st.booleans()):
        text = "axisAlignment = " + " ".join(tokens)
    return {"pose/3.txt": text.encode("utf-8", "surrogatepass")}


def run_matrix(folder: Path, files: dict[str, bytes]) -> tuple[bool, str]:
    from tsm_kg.io.scannet import _read_intrinsics, read_matrix4

    path = folder / "pose" / "3.txt"

    def both() -> None:
        read_matrix4(path)
        _read_intrinsics(path)

    return held(both, ["pose/3.txt"])


@st.composite
def labels_case(draw: Any) -> dict[str, bytes]:
    header = draw(st.sampled_from(["id\tcategory", "category\tid\tnyu40id", "id", "raw_category\tcategory", ""]))
    rows = draw(st.lists(st.tuples(NUMBER_TEXT, TEXT), max_size=6))
    text = header + "\n" + "".join(f"{a}\t{b}\n" for a, b in rows)
    return {"labels.tsv": text.encode("utf-8", "surrogatepass")}


def run_labels(folder: Path, files: dict[str, bytes]) -> tuple[bool, str]:
    from tsm_kg.io.scannet import read_labels_tsv

    return held(lambda: read_labels_tsv(folder / "labels.tsv"), ["labels.tsv"])


def _flat() -> Any:
    from tsm_kg.model import TSM, Behavior, Door, Edge, Relation, Room, SceneGraph, SceneObject, TopoMap

    sg = SceneGraph((SceneObject("obj_1", "table", (1.0, 2.0, 0.4), (0.1, 0.2, 0.05), (("table", 0.9),), 420),
                     SceneObject("obj_2", "cup", (1.1, 2.0, 0.8))), (Relation("obj_2", "on", "obj_1", 0.8),))
    rooms = {"room_1": Room("room_1", "kitchen_1", (1.5, 2.0), sg), "room_2": Room("room_2", "hall_1", (5.0, 2.0))}
    doors = {"door_1": Door("door_1", (3.0, 1.6), (3.0, 1.2), (3.0, 2.0), ("room_1", "room_2"), {"door_1A_1": (3.0, 1.2)})}
    edges = (Edge("room_1", "door_1", Behavior.LR, 1.6, "room_1"), Edge("door_1", "room_2", Behavior.ER, 2.0, "room_2"))
    return TSM(TopoMap(rooms, doors, edges), name="flat", map="map.yaml")


@st.composite
def tsmjson_case(draw: Any) -> dict[str, bytes]:
    from tsm_kg.io import tsmjson

    data = tsmjson.to_dict(_flat())
    choice = draw(st.integers(0, 3))
    if choice == 0:
        text = draw(mutate(json.dumps(data)))
    elif choice == 1:
        depth = draw(st.sampled_from([99, 101, 1000, 100_000]))
        text = json.dumps(data).replace('"edges": [', '"edges": [' + "[" * depth + "]" * depth + ",", 1)
    else:
        text = json.dumps(draw(replace_somewhere(data)), allow_nan=True)
    return {"tsm.json": text.encode("utf-8", "surrogatepass")}


def run_tsmjson(folder: Path, files: dict[str, bytes]) -> tuple[bool, str]:
    from tsm_kg.io.tsmfile import read_tsm

    return held(lambda: read_tsm(folder / "tsm.json"), ["tsm.json"])


TERMS = st.sampled_from(['"x"', "_:b1", "<<( <https://w3id.org/a> <https://w3id.org/b> <https://w3id.org/c> )>>",
                         '"1e400"^^<http://www.w3.org/2001/XMLSchema#double>', '"-1"^^<http://www.w3.org/2001/XMLSchema#integer>',
                         '"99999999999999999999999"^^<http://www.w3.org/2001/XMLSchema#integer>', "<x>", "()",
                         "<https://w3id.org/tsm-kg/data/flat/room_9>", '"NaN"^^<http://www.w3.org/2001/XMLSchema#double>'])


@st.composite
def turtle_case(draw: Any) -> dict[str, bytes]:
    from tsm_kg.io.rdf.emit import serialize

    text = serialize(_flat(), "ttl").decode()
    if draw(st.booleans()):
        lines = text.splitlines()
        i = draw(st.integers(0, len(lines) - 1))
        line = lines[i].rstrip(" ;.,")
        head, _, _ = line.rpartition(" ")
        lines[i] = f"{head} {draw(TERMS)} {lines[i][-1] if lines[i][-1:] in ';.,' else ''}"
        text = "\n".join(lines) + "\n"
    else:
        text = draw(mutate(text))
    return {"tsm.ttl": text.encode("utf-8", "surrogatepass")}


def run_turtle(folder: Path, files: dict[str, bytes]) -> tuple[bool, str]:
    from tsm_kg.io.tsmfile import read_tsm

    return held(lambda: read_tsm(folder / "tsm.ttl"), ["tsm.ttl"])


@st.composite
def explog_case(draw: Any) -> dict[str, bytes]:
    header = draw(st.sampled_from(["t,x,y", "t,x,y,yaw", "x,t,y", "t,x", "t,x,y,z", "t,t,x,y", "", "t;x;y"]))
    rows = draw(st.lists(st.lists(NUMBER_TEXT, min_size=0, max_size=5), max_size=6))
    text = header + "\n" + "".join(",".join(r) + "\n" for r in rows)
    return {"log.csv": text.encode("utf-8", "surrogatepass")}


def run_explog(folder: Path, files: dict[str, bytes]) -> tuple[bool, str]:
    from tsm_kg.io import explog

    return held(lambda: explog.read(folder / "log.csv"), ["log.csv"])


@st.composite
def mrpt_case(draw: Any) -> dict[str, bytes]:
    name = b"COccupancyGridMap2D"
    version = draw(st.sampled_from([0, 2, 3, 7, 8]))
    bits = draw(st.sampled_from([8, 16, 0, 32]))
    sx, sy = draw(st.sampled_from([0, 1, 3, 20000, 2**32 - 1])), draw(st.sampled_from([0, 1, 2, 20000]))
    limits = [draw(st.floats(width=32, allow_nan=True, allow_infinity=True)) for _ in range(4)]
    if draw(st.booleans()):
        limits = [0.0, sx * 0.5, 0.0, sy * 0.5]
    res = draw(st.sampled_from([0.5, 0.0, -1.0, 1e-9, float("nan"), 1e30]))
    head = bytes([0x80 | len(name)]) + name + bytes([version]) + (bytes([bits % 256]) if version >= 2 else b"")
    head += struct.pack("<II5f", sx, sy, *limits, res)
    body = head + draw(st.binary(max_size=16))
    if draw(st.booleans()):
        body = gzip.compress(body)[: draw(st.integers(2, 200))] if draw(st.booleans()) else gzip.compress(body)
    return {"m.gridmap.gz": body}


def run_mrpt(folder: Path, files: dict[str, bytes]) -> tuple[bool, str]:
    from tsm_kg.io.mrpt import load_mrpt_gridmap

    return held(lambda: load_mrpt_gridmap(folder / "m.gridmap.gz"), ["m.gridmap.gz"])


TRUTH = {"rooms": {"room_1": {"label": "kitchen_1", "position": [1.5, 2.0], "rects": [[0.0, 0.0, 3.0, 4.0]]},
                   "room_2": {"label": "hall_1", "position": [5.0, 2.0]}},
         "doors": {"door_1": {"a": [3.0, 1.2], "b": [3.0, 2.0], "position": [3.0, 1.6], "rooms": ["room_1", "room_2"]}},
         "objects": [{"id": "o1", "label": "table", "room": "room_1", "center": [1.0, 2.0, 0.4], "size": [1, 1, 1]},
                     {"id": "o2", "label": "cup", "room": "room_1", "center": [1.1, 2.0, 0.8], "size": [0.1, 0.1, 0.1]}],
         "relations": [{"subject": "o2", "predicate": "on", "object": "o1"}],
         "edges": [{"source": "room_1", "target": "door_1", "behavior": "LR", "room": "room_1"}],
         "routes": [{"source": "room_1", "target": "room_2", "nodes": ["room_1", "door_1", "room_2"]}]}


@st.composite
def truth_case(draw: Any) -> dict[str, bytes]:
    from tsm_kg.io import tsmjson

    text = json.dumps(draw(replace_somewhere(TRUTH)), allow_nan=True)
    return {"truth.json": text.encode("utf-8", "surrogatepass"), "tsm.json": tsmjson.dumps(_flat()).encode()}


def run_truth(folder: Path, files: dict[str, bytes]) -> tuple[bool, str]:
    from tsm_kg.evaluate import evaluate_dir

    # what `tsm-kg evaluate OUT --truth TRUTH` runs: the truth read, checked and scored
    return held(lambda: evaluate_dir(folder / "tsm.json", folder / "truth.json"), ["truth.json"])


READERS: dict[str, tuple[Callable[[], st.SearchStrategy[dict[str, bytes]]], Callable[..., tuple[bool, str]]]] = {
    "map": (map_case, run_map),
    "topology": (topology_case, run_topology),
    "config": (config_case, run_config),
    "matrix": (matrix_case, run_matrix),
    "labels": (labels_case, run_labels),
    "tsmjson": (tsmjson_case, run_tsmjson),
    "turtle": (turtle_case, run_turtle),
    "explog": (explog_case, run_explog),
    "mrpt": (mrpt_case, run_mrpt),
    "truth": (truth_case, run_truth),
}


def run_case(reader: str, files: dict[str, bytes]) -> tuple[bool, str]:
    """Write ``files`` into a fresh folder and run ``reader`` on them."""
    with tempfile.TemporaryDirectory(prefix="tsm-fuzz-") as tmp:
        folder = Path(tmp)
        for name, data in files.items():
            path = folder / name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
        return READERS[reader][1](folder, files)

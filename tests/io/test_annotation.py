"""Topology annotation read/write (FORMATS.md section 2)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tsm_kg.errors import AnnotationError
from tsm_kg.io import annotation
from tsm_kg.model.annotation import Annotation, DoorSpec, RoomSpec

GOOD = """\
map: maps/map.yaml
door_point_spacing: 0.25
rooms:
  - id: room_1
    label: kitchen_1
    position: [1.5, 2]
  - id: room_2
    label: living_room_1
    position: [4.0, 2.0]
doors:
  - id: door_1
    a: [3.0, 1.2]
    b: [3.0, 2.0]
    rooms: [room_1, room_2]
  - id: door_2
    a: [3.0, 3.2]
    b: [3.0, 4.0]
"""


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "topology.yaml"
    path.write_text(text)
    return path


def test_read_gives_the_model(tmp_path: Path) -> None:
    ann = annotation.read(_write(tmp_path, GOOD))
    assert ann == Annotation(
        "maps/map.yaml",
        (RoomSpec("room_1", "kitchen_1", (1.5, 2.0)), RoomSpec("room_2", "living_room_1", (4.0, 2.0))),
        (
            DoorSpec("door_1", (3.0, 1.2), (3.0, 2.0), ("room_1", "room_2")),
            DoorSpec("door_2", (3.0, 3.2), (3.0, 4.0), None),
        ),
        0.25,
    )
    assert annotation.map_path(tmp_path / "topology.yaml", ann) == tmp_path / "maps" / "map.yaml"


def test_round_trip_is_exact(tmp_path: Path) -> None:
    ann = Annotation(
        "map.yaml",
        (RoomSpec("r1", "hall 1", (0.1 + 0.2, -1e-17)), RoomSpec("r2", "yes", (1.0, 2.0))),
        (DoorSpec("d1", (1 / 3, 2.0), (1.0, 2 / 3), ("r2", "r1")),),
        0.4,
    )
    path = tmp_path / "out" / "t.yaml"
    annotation.write(ann, path)
    assert annotation.read(path) == ann


def test_defaults_spacing_and_doors(tmp_path: Path) -> None:
    ann = annotation.read(_write(tmp_path, "map: m.yaml\nrooms:\n  - {id: r, label: hall_1, position: [0, 0]}\n"))
    assert ann.door_point_spacing == 0.4
    assert ann.doors == ()


def test_write_refuses_an_invalid_annotation_and_leaves_no_file(tmp_path: Path) -> None:
    bad = Annotation("m.yaml", (RoomSpec("r", "a", (0.0, 0.0)),), (DoorSpec("d", (0.0, 0.0), (1.0, 0.0), ("r", "x")),))
    with pytest.raises(AnnotationError, match=r"doors\[0\] \(d\): rooms: unknown room 'x'"):
        annotation.write(bad, tmp_path / "t.yaml")
    assert not (tmp_path / "t.yaml").exists()


def test_absolute_map_path(tmp_path: Path) -> None:
    ann = Annotation(str(tmp_path / "x" / "map.yaml"), (), ())
    assert annotation.map_path("/somewhere/else/t.yaml", ann) == tmp_path / "x" / "map.yaml"


ROOM = "  - {id: room_1, label: kitchen_1, position: [1, 2]}\n"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("- 1\n", r"expected a mapping with map, rooms and doors"),
        ("rooms: []\n", r"top level: missing key 'map'"),
        ("map: m.yaml\n", r"top level: missing key 'rooms'"),
        ("map: 3\nrooms: []\n", r"map: expected a file name, got int 3"),
        ("map: m.yaml\nrooms: {}\n", r"rooms: expected a list"),
        ("map: m.yaml\nrooms: []\ndoors: 3\n", r"doors: expected a list"),
        ("map: m.yaml\nroms: []\n", r"top level: unknown key 'roms'"),
        ("map: m.yaml\ndoor_point_spacing: 0\nrooms: []\n", r"door_point_spacing: must be > 0, got 0"),
        ("map: m.yaml\ndoor_point_spacing: -0.4\nrooms: []\n", r"door_point_spacing: must be > 0, got -0.4"),
        ("map: m.yaml\ndoor_point_spacing: wide\nrooms: []\n", r"door_point_spacing: expected a number"),
        ("map: m.yaml\nrooms:\n  - 5\n", r"rooms\[0\]: expected a mapping"),
        ("map: m.yaml\nrooms:\n  - {label: k, position: [0, 0]}\n", r"rooms\[0\]: missing key 'id'"),
        ("map: m.yaml\nrooms:\n  - {id: 1room, label: k, position: [0, 0]}\n", r"rooms\[0\]: id: '1room' is not a valid id"),
        ("map: m.yaml\nrooms:\n  - {id: room-1, label: k, position: [0, 0]}\n", r"id: 'room-1' is not a valid id"),
        ("map: m.yaml\nrooms:\n  - {id: room_1, position: [0, 0]}\n", r"rooms\[0\] \(room_1\): missing key 'label'"),
        ("map: m.yaml\nrooms:\n  - {id: room_1, label: 7, position: [0, 0]}\n", r"\(room_1\): label: expected a non-empty string"),
        ("map: m.yaml\nrooms:\n  - {id: room_1, label: k}\n", r"\(room_1\): missing key 'position'"),
        ("map: m.yaml\nrooms:\n  - {id: room_1, label: k, position: [0]}\n", r"\(room_1\): position: expected \[x, y\]"),
        ("map: m.yaml\nrooms:\n  - {id: room_1, label: k, position: [0, x]}\n", r"\(room_1\): position: expected \[x, y\]"),
        ("map: m.yaml\nrooms:\n  - {id: room_1, label: k, position: [0, .inf]}\n", r"position: expected \[x, y\]"),
        ("map: m.yaml\nrooms:\n  - {id: room_1, label: k, position: [0, 0], size: 3}\n", r"\(room_1\): unknown key 'size'"),
        ("map: m.yaml\nrooms:\n" + ROOM + ROOM, r"rooms\[1\]: duplicate id 'room_1' \(already used by rooms\[0\]\)"),
        (
            "map: m.yaml\nrooms:\n" + ROOM + "  - {id: room_2, label: kitchen_1, position: [1, 2]}\n",
            r"rooms\[1\] \(room_2\): label: 'kitchen_1' is already the label of room_1",
        ),
        ("map: m.yaml\nrooms:\n" + ROOM + "doors:\n  - {id: room_1, a: [0, 0], b: [1, 0]}\n", r"doors\[0\]: duplicate id 'room_1'"),
        ("map: m.yaml\nrooms:\n" + ROOM + "doors:\n  - {id: d, b: [1, 0]}\n", r"doors\[0\] \(d\): missing key 'a'"),
        ("map: m.yaml\nrooms:\n" + ROOM + "doors:\n  - {id: d, a: [1, 0]}\n", r"doors\[0\] \(d\): missing key 'b'"),
        ("map: m.yaml\nrooms:\n" + ROOM + "doors:\n  - {id: d, a: [1, 0], b: [1, 0]}\n", r"\(d\): a and b are the same point"),
        ("map: m.yaml\nrooms:\n" + ROOM + "doors:\n  - {id: d, a: 1, b: [1, 0]}\n", r"\(d\): a: expected \[x, y\]"),
        (
            "map: m.yaml\nrooms:\n" + ROOM + "doors:\n  - {id: d, a: [0, 0], b: [1, 0], rooms: [room_1, room_9]}\n",
            r"doors\[0\] \(d\): rooms: unknown room 'room_9' \(rooms: room_1\)",
        ),
        (
            "map: m.yaml\nrooms:\n" + ROOM + "doors:\n  - {id: d, a: [0, 0], b: [1, 0], rooms: [room_1, room_1]}\n",
            r"\(d\): rooms: a door joins two distinct rooms",
        ),
        (
            "map: m.yaml\nrooms:\n" + ROOM + "doors:\n  - {id: d, a: [0, 0], b: [1, 0], rooms: [room_1]}\n",
            r"\(d\): rooms: expected a list of two room ids",
        ),
        (
            "map: m.yaml\nrooms:\n" + ROOM + "doors:\n  - {id: d, a: [0, 0], b: [1, 0], rooms: room_1}\n",
            r"\(d\): rooms: expected a list of two room ids",
        ),
        ("map: m.yaml\nrooms:\n" + ROOM + "doors:\n  - {id: d, a: [0, 0], b: [1, 0], width: 1}\n", r"\(d\): unknown key 'width'"),
        ("map: [unclosed\n", r"not valid YAML"),
    ],
)
def test_errors_name_file_key_and_node(tmp_path: Path, text: str, message: str) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(AnnotationError, match=r"topology\.yaml: .*" + message):
        annotation.read(path)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(AnnotationError, match=r"absent\.yaml: cannot read topology annotation"):
        annotation.read(tmp_path / "absent.yaml")


def test_a_tiny_door_point_spacing_is_refused_with_the_door_and_the_count(tmp_path: Path) -> None:
    text = GOOD.replace("door_point_spacing: 0.25", "door_point_spacing: 0.000000001")
    with pytest.raises(AnnotationError, match=r"topology.yaml: doors\[0\] \(door_1\): door_point_spacing 1e-09 m gives "
                                              r"800,000,000 door points, more than the limit of 100,000"):
        annotation.read(_write(tmp_path, text))
    # at the limit it is read
    ok = GOOD.replace("door_point_spacing: 0.25", "door_point_spacing: 0.000016")
    assert annotation.read(_write(tmp_path, ok)).door_point_spacing == 0.000016


def test_coordinates_beyond_1e9_m_are_refused(tmp_path: Path) -> None:
    text = GOOD.replace("position: [1.5, 2]", "position: [1.5, 1.0e+300]")
    with pytest.raises(AnnotationError, match=r"rooms\[0\] \(room_1\): position: .* lies beyond the limit of 1e\+09 m"):
        annotation.read(_write(tmp_path, text))


@pytest.mark.parametrize(("text", "message"), [
    ("map: m.yaml\nrooms: {}\n", r"rooms: expected a list of rooms \(- id: room_1, .*\), got an empty mapping \{\}"),
    ("map: m.yaml\nrooms: []\ndoors: {a: 1}\n", r"doors: expected a list of doors .*, got a mapping of 1 key\(s\)"),
])
def test_a_mapping_where_a_list_belongs_says_what_was_expected(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(AnnotationError, match=message):
        annotation.read(_write(tmp_path, text))

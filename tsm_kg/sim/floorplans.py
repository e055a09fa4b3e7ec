"""Building floor plans with true room regions, for scoring automatic room segmentation.

A :class:`FloorPlan` is a set of room polygons drawn on wall centre lines
(so two rooms share an edge where a wall stands between them), doors on
those lines from jamb *a* to jamb *b*, and optional furniture footprints.
:func:`rasterise_plan` turns it into an occupancy grid as a laser map of the
building would look, at any resolution and rotation, with optional laser
noise, and returns the true region image and the true doors with it.

Conventions of the truth (they follow the room-segmentation benchmark of
Bormann et al., ICRA 2016, whose ground truth closes each doorway with a
line):

* a region is a room polygon's free cells; wall and furniture cells belong
  to no region;
* a door is split on the wall's centre line between its two rooms;
* a corridor is cut where a side corridor branches off (an *open*
  doorway across the branch's mouth, jambs at the two wall ends), and where
  it opens into a hall;
* an outdoor part (``PlanRoom.outdoor``) has walls only where it meets the
  building; elsewhere its free space ends in unknown cells.

:data:`PLANS` names the hand-designed buildings, :func:`random_office` makes
a seeded office floor, and :func:`segmentation_set` lists the whole scoring
set, with the cases held back from tuning marked.

Examples
--------
>>> plan = two_room_plan()
>>> grid, truth, doors = rasterise_plan(plan, resolution=0.1)
>>> sorted(int(v) for v in set(truth.ravel())), len(doors)
([0, 1, 2], 1)
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from tsm_kg.errors import FormatError
from tsm_kg.io.truth import DoorRecord
from tsm_kg.model.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid

Point = tuple[float, float]

__all__ = [
    "FloorPlan", "PlanRoom", "PlanDoor", "Noise", "SegCase", "rasterise_plan", "random_office",
    "furnish", "PLANS", "segmentation_set", "two_room_plan", "write_case", "case_named",
]


@dataclass(frozen=True)
class PlanRoom:
    """A room: its polygon on the wall centre lines (metres, counter-clockwise or not)."""

    id: str
    polygon: tuple[Point, ...]
    outdoor: bool = False


@dataclass(frozen=True)
class PlanDoor:
    """A door on a wall centre line, from jamb ``a`` to jamb ``b``, between two room ids."""

    a: Point
    b: Point
    rooms: tuple[str, str]


@dataclass(frozen=True)
class FloorPlan:
    """Rooms, doors, wall thickness (metres) and furniture footprints (polygons)."""

    name: str
    rooms: tuple[PlanRoom, ...]
    doors: tuple[PlanDoor, ...]
    wall: float = 0.15
    furniture: tuple[tuple[Point, ...], ...] = ()

    def __post_init__(self) -> None:
        ids = [r.id for r in self.rooms]
        if len(set(ids)) != len(ids):
            raise FormatError(f"plan {self.name}: duplicate room ids")
        for d in self.doors:
            if not set(d.rooms) <= set(ids):
                raise FormatError(f"plan {self.name}: door {d.a}-{d.b} names unknown rooms {d.rooms}")
        if not self.wall > 0:
            raise FormatError(f"plan {self.name}: wall thickness {self.wall!r} must be positive")


@dataclass(frozen=True)
class Noise:
    """Laser-map artefacts; every probability is per cell, every count per map.

    ``specks``: free cells seen occupied; ``dropouts``: wall-face cells never
    seen (unknown); ``rays``: single-cell free rays through windows into the
    unknown outside (glass); ``fringe``: scattered free and occupied cells in
    the unknown band just outside the walls; ``blind``: unseen unknown discs
    inside rooms; ``jitter``: wall faces shifted by up to one cell.
    """

    specks: float = 0.004
    dropouts: float = 0.03
    rays: int = 12
    fringe: float = 0.05
    blind: int = 3
    jitter: float = 0.15


def _rect(x0: float, y0: float, x1: float, y1: float) -> tuple[Point, ...]:
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def two_room_plan() -> FloorPlan:
    """The smallest plan: two 4 x 3 m rooms and one 0.9 m door."""
    return FloorPlan(
        "two_rooms",
        (PlanRoom("a", _rect(0, 0, 4, 3)), PlanRoom("b", _rect(4, 0, 8, 3))),
        (PlanDoor((4, 1.0), (4, 1.9), ("a", "b")),),
    )


# --------------------------------------------------------------------------- designed buildings


def corridor_office() -> FloorPlan:
    """A 24 m corridor with offices on both sides; two doors share a partition's end as jamb."""
    rooms = [PlanRoom("corridor", _rect(0, 5, 24, 7))]
    doors = []
    north = [0, 4, 8, 12, 16, 20, 24]
    for i, (x0, x1) in enumerate(zip(north, north[1:])):
        rooms.append(PlanRoom(f"n{i}", _rect(x0, 7, x1, 12)))
    south = [0, 5, 10, 14, 19, 24]
    for i, (x0, x1) in enumerate(zip(south, south[1:])):
        rooms.append(PlanRoom(f"s{i}", _rect(x0, 0, x1, 5)))
    # North doors: ordinary ones, and n2/n3 side by side on the partition at x = 12.
    for i, x in ((0, 1.5), (1, 5.0), (4, 17.5), (5, 21.0)):
        doors.append(PlanDoor((x, 7), (x + 0.9, 7), ("corridor", f"n{i}")))
    doors.append(PlanDoor((11.05, 7), (12.0, 7), ("corridor", "n2")))
    doors.append(PlanDoor((12.0, 7), (12.95, 7), ("corridor", "n3")))
    # South doors: s1 with a jamb at the partition x = 5 (a wall end), s4 a double door.
    doors += [
        PlanDoor((2.0, 5), (3.0, 5), ("corridor", "s0")),
        PlanDoor((5.0, 5), (6.0, 5), ("corridor", "s1")),
        PlanDoor((11.5, 5), (12.5, 5), ("corridor", "s2")),
        PlanDoor((15.5, 5), (16.4, 5), ("corridor", "s3")),
        PlanDoor((20.5, 5), (22.1, 5), ("corridor", "s4")),
        PlanDoor((14, 1.0), (14, 1.9), ("s2", "s3")),
    ]
    return FloorPlan("corridor_office", tuple(rooms), tuple(doors), wall=0.15)


def junction_office() -> FloorPlan:
    """A corridor with two open side branches at T-junctions (no narrowing) and a wide open end into a hall."""
    rooms = [
        PlanRoom("main", _rect(0, 8, 20, 10)),
        PlanRoom("north", _rect(9, 10, 11, 18)),
        PlanRoom("south", _rect(13, 0, 15, 8)),
        PlanRoom("hall", _rect(20, 4, 27, 14)),
        PlanRoom("nw", _rect(0, 10, 9, 18)),
        PlanRoom("sw1", _rect(0, 0, 4.5, 8)),
        PlanRoom("sw2", _rect(4.5, 0, 13, 8)),
        PlanRoom("ne1", _rect(11, 10, 15.5, 18)),
        PlanRoom("ne2", _rect(15.5, 10, 20, 18)),
        PlanRoom("se", _rect(15, 0, 20, 8)),
    ]
    doors = [
        PlanDoor((9, 10), (11, 10), ("main", "north")),
        PlanDoor((13, 8), (15, 8), ("main", "south")),
        PlanDoor((20, 8), (20, 10), ("main", "hall")),
        PlanDoor((3.0, 10), (4.0, 10), ("main", "nw")),
        PlanDoor((9, 14.0), (9, 15.2), ("north", "nw")),
        PlanDoor((1.6, 8), (2.5, 8), ("main", "sw1")),
        PlanDoor((13, 3.0), (13, 4.0), ("south", "sw2")),
        PlanDoor((11, 13.0), (11, 14.0), ("north", "ne1")),
        PlanDoor((17.0, 10), (18.0, 10), ("main", "ne2")),
        PlanDoor((7.0, 8), (8.1, 8), ("main", "sw2")),
        PlanDoor((15, 2.0), (15, 3.0), ("south", "se")),
        PlanDoor((20, 5.0), (20, 6.0), ("se", "hall")),
    ]
    return FloorPlan("junction_office", tuple(rooms), tuple(doors), wall=0.2)


def pentagon_building() -> FloorPlan:
    """A pentagonal hall ringed by five rooms between oblique radial walls; no wall is axis-aligned."""
    def ring(radius: float, k: int) -> Point:
        t = math.radians(90 + 72 * k + 17)
        return (round(radius * math.cos(t), 6), round(radius * math.sin(t), 6))

    inner = [ring(4.0, k) for k in range(5)]
    outer = [ring(10.0, k) for k in range(5)]
    rooms = [PlanRoom("hall", tuple(inner))]
    doors = []
    for k in range(5):
        j = (k + 1) % 5
        rooms.append(PlanRoom(f"r{k}", (inner[k], outer[k], outer[j], inner[j])))
        (ax, ay), (bx, by) = inner[k], inner[j]
        f0, f1 = (0.42, 0.58) if k % 2 == 0 else (0.15, 0.32)
        doors.append(PlanDoor((ax + (bx - ax) * f0, ay + (by - ay) * f0),
                              (ax + (bx - ax) * f1, ay + (by - ay) * f1), ("hall", f"r{k}")))
    # A door through the radial wall between r0 and r1, near the outer ring.
    (px, py), (qx, qy) = inner[1], outer[1]
    doors.append(PlanDoor((px + (qx - px) * 0.6, py + (qy - py) * 0.6),
                          (px + (qx - px) * 0.75, py + (qy - py) * 0.75), ("r0", "r1")))
    return FloorPlan("pentagon", tuple(rooms), tuple(doors), wall=0.2)


def curved_building() -> FloorPlan:
    """A round auditorium on a corridor, a room with a 30-degree wall, a curved gallery."""
    arc = tuple((round(8 + 5 * math.cos(t), 6), round(6 + 5 * math.sin(t), 6))
                for t in np.linspace(0, math.pi, 25))
    rooms = [
        PlanRoom("corridor", _rect(0, 4, 16, 6)),
        PlanRoom("auditorium", ((13, 6),) + arc[1:-1] + ((3, 6),)),
        PlanRoom("slant", ((0, 0), (6, 0), (8.3, 4), (0, 4))),
        PlanRoom("trap", ((6, 0), (16, 0), (16, 4), (8.3, 4))),
    ]
    doors = [
        PlanDoor((7.4, 6), (8.6, 6), ("corridor", "auditorium")),
        PlanDoor((2.0, 4), (2.9, 4), ("corridor", "slant")),
        PlanDoor((12.0, 4), (13.0, 4), ("corridor", "trap")),
        PlanDoor((6.575, 1.0), (7.15, 2.0), ("slant", "trap")),
    ]
    return FloorPlan("curved", tuple(rooms), tuple(doors), wall=0.15)


def open_house() -> FloorPlan:
    """A house with wide openings (1.8-2.4 m), a hall, small bathroom and an outdoor garden."""
    rooms = [
        PlanRoom("living", _rect(0, 0, 6, 5)),
        PlanRoom("dining", _rect(6, 0, 10, 5)),
        PlanRoom("kitchen", _rect(10, 0, 13, 5)),
        PlanRoom("hall", _rect(0, 5, 13, 6.5)),
        PlanRoom("bed1", _rect(0, 6.5, 4.5, 10.5)),
        PlanRoom("bath", _rect(4.5, 6.5, 7, 9)),
        PlanRoom("bed2", _rect(7, 6.5, 13, 10.5)),
        PlanRoom("garden", ((-1.5, 0), (-1.5, -6), (15, -6), (15, 0)), outdoor=True),
    ]
    doors = [
        PlanDoor((6, 1.2), (6, 3.6), ("living", "dining")),
        PlanDoor((10, 1.6), (10, 3.4), ("dining", "kitchen")),
        PlanDoor((1.0, 5), (2.6, 5), ("living", "hall")),
        PlanDoor((11.0, 5), (11.9, 5), ("kitchen", "hall")),
        PlanDoor((1.5, 6.5), (2.3, 6.5), ("hall", "bed1")),
        PlanDoor((5.2, 6.5), (5.9, 6.5), ("hall", "bath")),
        PlanDoor((8.0, 6.5), (8.9, 6.5), ("hall", "bed2")),
        PlanDoor((2.5, 0), (4.1, 0), ("living", "garden")),
    ]
    return FloorPlan("open_house", tuple(rooms), tuple(doors), wall=0.12)


def thick_lab() -> FloorPlan:
    """Labs with 0.35 m walls, doors hard against perpendicular walls, a 2.2 m double door."""
    rooms = [
        PlanRoom("corr", _rect(0, 6, 26, 8.2)),
        PlanRoom("lab1", _rect(0, 0, 9, 6)),
        PlanRoom("lab2", _rect(9, 0, 17, 6)),
        PlanRoom("lab3", _rect(17, 0, 26, 6)),
        PlanRoom("office1", _rect(0, 8.2, 6, 13)),
        PlanRoom("office2", _rect(6, 8.2, 12, 13)),
        PlanRoom("store", _rect(12, 8.2, 15, 13)),
        PlanRoom("seminar", _rect(15, 8.2, 26, 13)),
    ]
    doors = [
        PlanDoor((7.8, 6), (9.0, 6), ("corr", "lab1")),        # jamb = the partition at x = 9
        PlanDoor((9.0, 6), (10.2, 6), ("corr", "lab2")),
        PlanDoor((21.0, 6), (23.2, 6), ("corr", "lab3")),
        PlanDoor((0.0 + 0.175, 8.2), (1.4, 8.2), ("corr", "office1")),  # jamb = the outer wall
        PlanDoor((10.6, 8.2), (12.0, 8.2), ("corr", "office2")),
        PlanDoor((13.0, 8.2), (14.0, 8.2), ("corr", "store")),
        PlanDoor((16.0, 8.2), (17.4, 8.2), ("corr", "seminar")),
        PlanDoor((17, 2.0), (17, 3.2), ("lab2", "lab3")),
    ]
    return FloorPlan("thick_lab", tuple(rooms), tuple(doors), wall=0.35)


def hospital_wing() -> FloorPlan:
    """A held-back plan: two parallel corridors joined by open cross links, wards on the outside."""
    rooms = [
        PlanRoom("c_north", _rect(0, 10, 30, 12.4)),
        PlanRoom("c_south", _rect(0, 4, 30, 6.4)),
        PlanRoom("link_w", _rect(6, 6.4, 8.4, 10)),
        PlanRoom("link_e", _rect(21, 6.4, 23.4, 10)),
        PlanRoom("core", _rect(8.4, 6.4, 21, 10)),
    ]
    doors = [
        PlanDoor((6, 10), (8.4, 10), ("c_north", "link_w")),
        PlanDoor((6, 6.4), (8.4, 6.4), ("c_south", "link_w")),
        PlanDoor((21, 10), (23.4, 10), ("c_north", "link_e")),
        PlanDoor((21, 6.4), (23.4, 6.4), ("c_south", "link_e")),
        PlanDoor((14, 6.4), (15.2, 6.4), ("c_south", "core")),
    ]
    xs = [0, 4, 8, 12, 16, 20, 25, 30]
    for i, (x0, x1) in enumerate(zip(xs, xs[1:])):
        rooms.append(PlanRoom(f"wn{i}", _rect(x0, 12.4, x1, 17)))
        rooms.append(PlanRoom(f"ws{i}", _rect(x0, 0, x1, 4)))
        d = 0.9 if i % 3 else 1.3
        off = 0.0 if i % 4 == 1 else 1.0
        doors.append(PlanDoor((x0 + off + 0.08 * (off == 0), 12.4), (x0 + off + d, 12.4), ("c_north", f"wn{i}")))
        doors.append(PlanDoor((x1 - 1.0 - d, 4), (x1 - 1.0, 4), ("c_south", f"ws{i}")))
    return FloorPlan("hospital", tuple(rooms), tuple(doors), wall=0.18)


PLANS = {
    "corridor_office": corridor_office,
    "junction_office": junction_office,
    "pentagon": pentagon_building,
    "curved": curved_building,
    "open_house": open_house,
    "thick_lab": thick_lab,
    "hospital": hospital_wing,
}


def random_office(seed: int) -> FloorPlan:
    """A seeded office floor: a spine corridor, an optional open branch, rooms of random sizes.

    Corridor width 1.4-2.4 m, rooms 2.8-6 m wide and 3.5-6 m deep, doors
    0.8-1.3 m (a third of them hard against a partition), some wide openings
    (1.8-2.4 m) and doors between neighbouring rooms, walls 0.1-0.3 m.
    """
    rng = np.random.default_rng(seed)
    cw = float(rng.uniform(1.4, 2.4))
    length = float(rng.uniform(16, 30))
    wall = float(rng.uniform(0.1, 0.3))
    rooms = [PlanRoom("corridor", _rect(0, 0, length, cw))]
    doors: list[PlanDoor] = []
    branch_at = None
    if rng.random() < 0.6:
        branch_at = float(rng.uniform(0.35, 0.65) * length)
        blen = float(rng.uniform(6, 12))
        rooms.append(PlanRoom("branch", _rect(branch_at, cw, branch_at + cw, cw + blen)))
        doors.append(PlanDoor((branch_at, cw), (branch_at + cw, cw), ("corridor", "branch")))

    def side(y0: float, y1_sign: int, tag: str, lo: float, hi: float) -> None:
        x = lo
        prev = None
        prev_depth = 0.0
        k = 0
        while hi - x >= 2.8:
            w = float(min(rng.uniform(2.8, 6.0), hi - x))
            if hi - (x + w) < 2.8:
                w = hi - x
            depth = float(rng.uniform(3.5, 6.0))
            y1 = y0 + y1_sign * depth
            rid = f"{tag}{k}"
            rooms.append(PlanRoom(rid, _rect(x, min(y0, y1), x + w, max(y0, y1))))
            u = rng.random()
            if u < 0.12 and w > 3.2:
                dw = float(rng.uniform(1.8, min(2.4, w - 0.8)))
            else:
                dw = float(rng.uniform(0.8, 1.3))
            if rng.random() < 0.33:
                s = x + (wall / 2 if k == 0 and x == 0 else 0.0) if rng.random() < 0.5 else x + w - dw
            else:
                s = float(rng.uniform(x + 0.4, x + w - dw - 0.4))
            doors.append(PlanDoor((round(s, 3), y0), (round(s + dw, 3), y0), ("corridor" if y0 in (0, cw) else "branch", rid)))
            shared = min(depth, prev_depth)
            if prev is not None and shared > 2.5 and rng.random() < 0.25:
                # Within the wall the two rooms share, clear of both ends.
                t = y0 + y1_sign * shared * float(rng.uniform(0.3, 0.6))
                doors.append(PlanDoor((x, round(t, 3)), (x, round(t + 0.9 * y1_sign, 3)), (prev, rid)))
            prev, prev_depth = rid, depth
            x += w
            k += 1

    if branch_at is None:
        side(cw, 1, "n", 0.0, length)
    else:
        side(cw, 1, "n", 0.0, branch_at)
        side(cw, 1, "m", branch_at + cw, length)
    side(0.0, -1, "s", 0.0, length)
    return FloorPlan(f"office_{seed}", tuple(rooms), tuple(doors), wall=round(wall, 3))


# --------------------------------------------------------------------------- furniture


def furnish(plan: FloorPlan, seed: int, per_room: tuple[int, int] = (2, 5)) -> FloorPlan:
    """The plan with furniture footprints added: desks, tables, cupboards, some against walls.

    Pieces keep 0.9 m from doors and 0.6 m from each other; corridors and
    outdoor parts stay empty. Seeded.
    """
    rng = np.random.default_rng(seed)
    res = 0.05
    grid, truth, _ = rasterise_plan(replace(plan, furniture=()), resolution=res)
    free = grid.state == FREE
    from scipy import ndimage

    door_cells = np.zeros_like(free)
    for d in plan.doors:
        for t in np.linspace(0, 1, 12):
            x = d.a[0] + (d.b[0] - d.a[0]) * t
            y = d.a[1] + (d.b[1] - d.a[1]) * t
            r, c = _cell(grid, x, y)
            if 0 <= r < free.shape[0] and 0 <= c < free.shape[1]:
                door_cells[r, c] = True
    near_door = ndimage.distance_transform_edt(~door_cells) * res < 0.9
    placed = np.zeros_like(free)
    pieces = list(plan.furniture)
    for k, room in enumerate(plan.rooms, start=1):
        if room.outdoor or room.id.startswith(("corr", "c_", "main", "north", "south", "branch", "link", "hall")):
            continue
        full = (truth == k) & free
        if full.sum() * res * res < 6:
            continue
        # Work in the room's box (plus a margin): whole-map morphology per try is slow.
        rows_, cols_ = np.nonzero(full)
        m = int(1.0 / res)
        box = (slice(max(0, rows_.min() - m), rows_.max() + m + 1), slice(max(0, cols_.min() - m), cols_.max() + m + 1))
        inside = np.zeros_like(full)
        inside[box] = full[box]
        clear = np.zeros(full.shape)
        clear[box] = ndimage.distance_transform_edt(full[box]) * res
        n = int(rng.integers(per_room[0], per_room[1] + 1))
        tries = 0
        while n > 0 and tries < 60:
            tries += 1
            w, h = float(rng.uniform(0.5, 2.0)), float(rng.uniform(0.4, 1.0))
            rows, cols = np.nonzero(inside[box] & (clear[box] > 0.05))
            rows, cols = rows + box[0].start, cols + box[1].start
            if rows.size == 0:
                break
            i = int(rng.integers(rows.size))
            cx, cy = grid.cell2world(rows[i], cols[i])
            ang = _room_angle(room) + (math.pi / 2 if rng.random() < 0.5 else 0.0)
            poly = _box((float(cx), float(cy)), w, h, ang)
            mask = _poly_mask(grid, poly)
            if not mask.any() or (mask & ~inside).sum() > 0.25 * mask.sum():
                continue
            mask &= inside
            grown = np.zeros_like(mask)
            grown[box] = ndimage.binary_dilation(mask[box], iterations=int(0.6 / res))
            if (grown & placed).any() or (mask & near_door).any():
                continue
            # Off the wall by 0 (against it) or by a passable 0.6 m or more.
            gap = clear[mask].min()
            if 0.1 < gap < 0.6:
                continue
            placed |= mask
            pieces.append(poly)
            n -= 1
    return replace(plan, name=f"{plan.name}_f", furniture=tuple(pieces))


def _room_angle(room: PlanRoom) -> float:
    (x0, y0), (x1, y1) = room.polygon[0], room.polygon[1]
    return math.atan2(y1 - y0, x1 - x0)


def _box(centre: Point, w: float, h: float, angle: float) -> tuple[Point, ...]:
    c, s = math.cos(angle), math.sin(angle)
    out = []
    for dx, dy in ((-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2)):
        out.append((round(centre[0] + c * dx - s * dy, 4), round(centre[1] + s * dx + c * dy, 4)))
    return tuple(out)


# --------------------------------------------------------------------------- rasterising


def _rotate(p: Point, angle: float, about: Point) -> Point:
    c, s = math.cos(angle), math.sin(angle)
    x, y = p[0] - about[0], p[1] - about[1]
    return (about[0] + c * x - s * y, about[1] + s * x + c * y)


def rotated(plan: FloorPlan, degrees: float) -> FloorPlan:
    """The plan turned by ``degrees`` about the centre of its bounding box."""
    pts = [p for r in plan.rooms for p in r.polygon]
    about = ((min(p[0] for p in pts) + max(p[0] for p in pts)) / 2, (min(p[1] for p in pts) + max(p[1] for p in pts)) / 2)
    a = math.radians(degrees)
    rot = lambda poly: tuple(_rotate(p, a, about) for p in poly)  # noqa: E731
    return replace(
        plan,
        name=f"{plan.name}_r{degrees:g}",
        rooms=tuple(replace(r, polygon=rot(r.polygon)) for r in plan.rooms),
        doors=tuple(replace(d, a=_rotate(d.a, a, about), b=_rotate(d.b, a, about)) for d in plan.doors),
        furniture=tuple(rot(f) for f in plan.furniture),
    )


def _cell(grid: OccupancyGrid, x: float, y: float) -> tuple[int, int]:
    c = int(math.floor((x - grid.origin[0]) / grid.resolution))
    r = int(math.floor(grid.height - (y - grid.origin[1]) / grid.resolution))
    return r, c


def _poly_mask(grid: OccupancyGrid, poly: Sequence[Point]) -> np.ndarray:
    """Cells whose centres lie inside ``poly`` (world metres)."""
    from skimage.draw import polygon as draw_polygon

    res = grid.resolution
    cols = [(x - grid.origin[0]) / res - 0.5 for x, _ in poly]
    rows = [grid.height - (y - grid.origin[1]) / res - 0.5 for _, y in poly]
    mask = np.zeros(grid.state.shape, dtype=bool)
    rr, cc = draw_polygon(np.array(rows), np.array(cols), shape=mask.shape)
    mask[rr, cc] = True
    return mask


def _band(a: Point, b: Point, half: float) -> tuple[Point, ...]:
    """The rectangle of half-width ``half`` around segment a-b (no end caps)."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    n = math.hypot(dx, dy) or 1.0
    nx, ny = -dy / n * half, dx / n * half
    return ((a[0] + nx, a[1] + ny), (b[0] + nx, b[1] + ny), (b[0] - nx, b[1] - ny), (a[0] - nx, a[1] - ny))


def _disc(grid: OccupancyGrid, p: Point, radius: float) -> np.ndarray:
    from skimage.draw import disk

    res = grid.resolution
    c = (p[0] - grid.origin[0]) / res - 0.5
    r = grid.height - (p[1] - grid.origin[1]) / res - 0.5
    mask = np.zeros(grid.state.shape, dtype=bool)
    rr, cc = disk((r, c), max(radius / res, 0.5), shape=mask.shape)
    mask[rr, cc] = True
    return mask


def rasterise_plan(
    plan: FloorPlan,
    *,
    resolution: float = 0.05,
    noise: Noise | None = None,
    seed: int = 0,
    margin: float = 1.5,
) -> tuple[OccupancyGrid, np.ndarray, list[DoorRecord]]:
    """Draw ``plan`` as a trinary occupancy grid, with its true regions and doors.

    Returns
    -------
    grid : OccupancyGrid
        Walls and furniture occupied, rooms free, unknown outside.
    truth : ndarray of int32, shape (H, W)
        ``k`` on the free cells of ``plan.rooms[k - 1]``, 0 elsewhere.
    doors : list of DoorRecord
        Jambs as drawn; ``rooms`` are region ids of ``truth``.
    """
    if not (isinstance(resolution, (int, float)) and 0.005 <= resolution <= 1.0):
        raise FormatError(f"resolution {resolution!r} must be between 0.005 and 1 m per cell")
    pts = [p for r in plan.rooms for p in r.polygon]
    x0 = min(p[0] for p in pts) - margin
    y0 = min(p[1] for p in pts) - margin
    w = int(math.ceil((max(p[0] for p in pts) + margin - x0) / resolution))
    h = int(math.ceil((max(p[1] for p in pts) + margin - y0) / resolution))
    grid = OccupancyGrid(np.full((h, w), UNKNOWN, dtype=np.int8), float(resolution), (x0, y0), f"<plan {plan.name}>")
    rng = np.random.default_rng(seed)
    half = plan.wall / 2
    truth = np.zeros((h, w), dtype=np.int32)
    inside = np.zeros((h, w), dtype=bool)
    walls = np.zeros((h, w), dtype=bool)
    for k, room in enumerate(plan.rooms, start=1):
        m = _poly_mask(grid, room.polygon)
        truth[m] = k
        inside |= m
        if room.outdoor:
            continue
        poly = room.polygon
        for p, q in zip(poly, poly[1:] + poly[:1]):
            jit = half + (float(rng.uniform(-1, 1)) * resolution if noise and noise.jitter and rng.random() < noise.jitter else 0.0)
            walls |= _poly_mask(grid, _band(p, q, max(jit, resolution * 0.6)))
            walls |= _disc(grid, p, half)
    outdoor_ids = [k for k, r in enumerate(plan.rooms, start=1) if r.outdoor]
    # Outdoor parts have walls only where they meet the building.
    state = np.full((h, w), UNKNOWN, dtype=np.int8)
    state[inside] = FREE
    state[walls] = OCCUPIED
    door_recs = []
    index = {r.id: k for k, r in enumerate(plan.rooms, start=1)}
    for d in plan.doors:
        cut = _poly_mask(grid, _band(d.a, d.b, half + 1.5 * resolution)) & walls & inside
        state[cut] = FREE
        door_recs.append(DoorRecord(d.a, d.b, (index[d.rooms[0]], index[d.rooms[1]])))
    for poly in plan.furniture:
        state[_poly_mask(grid, poly) & (state == FREE)] = OCCUPIED
    # A slanted wall drawn by cell centres (or cut by a door's band) can touch
    # itself only at corners; a real wall is solid, so close those gaps.
    for _ in range(2):
        occ = state == OCCUPIED
        d1 = occ[:-1, :-1] & occ[1:, 1:] & ~occ[:-1, 1:] & ~occ[1:, :-1]
        d2 = occ[:-1, 1:] & occ[1:, :-1] & ~occ[:-1, :-1] & ~occ[1:, 1:]
        state[:-1, 1:][d1] = OCCUPIED
        state[:-1, :-1][d2] = OCCUPIED
    if outdoor_ids and noise is not None:
        # The laser's reach ends raggedly outdoors.
        out = np.isin(truth, outdoor_ids) & (state == FREE)
        from scipy import ndimage

        edge = out & ~ndimage.binary_erosion(out, iterations=max(1, int(0.6 / resolution)))
        state[edge & (rng.random(state.shape) < 0.5)] = UNKNOWN
    if noise is not None:
        _add_noise(state, truth, grid, noise, rng)
    truth[state != FREE] = 0
    return replace(grid, state=state), truth, door_recs


def _add_noise(state: np.ndarray, truth: np.ndarray, grid: OccupancyGrid, noise: Noise, rng: np.random.Generator) -> None:
    from scipy import ndimage

    res = grid.resolution
    free = state == FREE
    occ = state == OCCUPIED
    near_free = ndimage.binary_dilation(free, structure=np.ones((3, 3), bool))
    face = occ & near_free
    state[face & (rng.random(state.shape) < noise.dropouts)] = UNKNOWN
    unknown = state == UNKNOWN
    band = unknown & ndimage.binary_dilation(occ, iterations=max(1, int(0.5 / res))) & ~near_free
    u = rng.random(state.shape)
    state[band & (u < noise.fringe)] = FREE
    state[band & (u > 1 - noise.fringe / 2)] = OCCUPIED
    # Rays through glass: a free line from inside a room through the outer wall into the unknown.
    rows, cols = np.nonzero(free & (truth > 0))
    outside = ~ndimage.binary_fill_holes(state != UNKNOWN)
    for _ in range(noise.rays if rows.size else 0):
        i = int(rng.integers(rows.size))
        ang = float(rng.uniform(0, 2 * math.pi))
        dr, dc = -math.sin(ang), math.cos(ang)
        r, c = float(rows[i]), float(cols[i])
        length = int(rng.uniform(2.0, 6.0) / res)
        through = False
        travelled = 0
        for _step in range(int(40 / res)):
            r += dr
            c += dc
            ri, ci = int(round(r)), int(round(c))
            if not (0 <= ri < state.shape[0] and 0 <= ci < state.shape[1]):
                break
            if not through:
                if state[ri, ci] == OCCUPIED:
                    through = True  # the window pane
                    state[ri, ci] = FREE
                continue
            if state[ri, ci] == OCCUPIED and not outside[ri, ci]:
                break  # another wall: the ray stops
            state[ri, ci] = FREE
            travelled += 1
            if travelled >= length:
                break
    free = state == FREE
    state[free & (truth > 0) & (rng.random(state.shape) < noise.specks)] = OCCUPIED
    for _ in range(noise.blind):
        rows, cols = np.nonzero((state == FREE) & (truth > 0))
        if rows.size == 0:
            break
        i = int(rng.integers(rows.size))
        x, y = grid.cell2world(rows[i], cols[i])
        state[_disc(grid, (float(x), float(y)), float(rng.uniform(0.2, 0.5))) & (state == FREE)] = UNKNOWN


# --------------------------------------------------------------------------- the scoring set


@dataclass(frozen=True)
class SegCase:
    """One map of the scoring set: a plan, how it is drawn, and whether it is held back from tuning."""

    name: str
    plan: FloorPlan
    resolution: float = 0.05
    noise: Noise | None = None
    seed: int = 0
    held_back: bool = False
    tags: tuple[str, ...] = field(default=())

    @property
    def furnished(self) -> bool:
        return bool(self.plan.furniture)

    def draw(self) -> tuple[OccupancyGrid, np.ndarray, list[DoorRecord]]:
        return rasterise_plan(self.plan, resolution=self.resolution, noise=self.noise, seed=self.seed)


def segmentation_set(held_back: bool | None = None) -> list[SegCase]:
    """The scoring set: designed buildings, seeded offices, furniture and laser-noise variants.

    ``held_back=None`` gives every case, ``False`` the tuning part, ``True``
    the part kept out of tuning (its own seeds, angles and a plan of its own).
    """
    cases = _all_cases()
    return [c for c in cases if held_back is None or c.held_back == held_back]


@functools.lru_cache(maxsize=1)
def _all_cases() -> tuple[SegCase, ...]:
    n = Noise()
    tune: list[SegCase] = [
        SegCase("corridor_office", corridor_office()),
        SegCase("junction_office", junction_office()),
        SegCase("pentagon", pentagon_building()),
        SegCase("curved", curved_building()),
        SegCase("open_house", open_house()),
        SegCase("thick_lab", thick_lab(), resolution=0.025),
        SegCase("corridor_office_r27", rotated(corridor_office(), 27), resolution=0.05),
        SegCase("junction_office_r63", rotated(junction_office(), 63), resolution=0.08),
        SegCase("office_1", random_office(1)),
        SegCase("office_2", random_office(2), resolution=0.1),
        SegCase("office_3_r14", rotated(random_office(3), 14), resolution=0.04),
        SegCase("corridor_office_f", furnish(corridor_office(), 1)),
        SegCase("open_house_f", furnish(open_house(), 2)),
        SegCase("thick_lab_f", furnish(thick_lab(), 3), resolution=0.05),
        SegCase("office_1_f", furnish(random_office(1), 4)),
        SegCase("corridor_office_n", corridor_office(), noise=n, seed=5),
        SegCase("pentagon_n", pentagon_building(), noise=n, seed=6),
        SegCase("open_house_n", open_house(), noise=n, seed=7),
        SegCase("junction_office_fn", furnish(junction_office(), 8), noise=n, seed=8),
    ]
    held: list[SegCase] = [
        SegCase("hospital", hospital_wing(), held_back=True),
        SegCase("hospital_r41_n", rotated(hospital_wing(), 41), noise=n, seed=21, held_back=True),
        SegCase("office_11", random_office(11), held_back=True),
        SegCase("office_12_r72", rotated(random_office(12), 72), resolution=0.03, held_back=True),
        SegCase("office_13", random_office(13), resolution=0.08, held_back=True),
        SegCase("office_14_n", random_office(14), noise=n, seed=24, held_back=True),
        SegCase("pentagon_r33", rotated(pentagon_building(), 33), resolution=0.04, held_back=True),
        SegCase("thick_lab_r52_n", rotated(thick_lab(), 52), noise=n, seed=25, held_back=True),
        SegCase("office_11_f", furnish(random_office(11), 31), held_back=True),
        SegCase("hospital_f", furnish(hospital_wing(), 32), held_back=True),
        SegCase("curved_f_n", furnish(curved_building(), 33), noise=n, seed=26, held_back=True),
    ]
    return tuple(tune + held)


def case_named(name: str) -> SegCase:
    """The case of :func:`segmentation_set` called ``name``; a :class:`FormatError` lists the names otherwise."""
    cases = {c.name: c for c in segmentation_set()}
    if name not in cases:
        raise FormatError(f"unknown floor plan {name!r}; known: {', '.join(sorted(cases))}")
    return cases[name]


def write_case(case: SegCase, out_dir: str | os.PathLike[str], *, force: bool = False) -> dict[str, Path]:
    """Write a case as ``map.yaml`` + ``map.pgm`` (ROS map) and ``regions.png`` (its true regions, one colour each).

    The folder is written whole, atomically (:func:`tsm_kg.io.atomic.atomic_dir`):
    an earlier case folder there is replaced; anything else only with ``force``.
    """
    from tsm_kg.io.atomic import atomic_dir
    from tsm_kg.io.regions import write_regions
    from tsm_kg.io.rosmap import write_map

    out = Path(out_dir)
    grid, truth, _ = case.draw()
    with atomic_dir(out, force=force, ours=("map.yaml", "regions.png")) as tmp:
        write_map(grid, tmp / "map.yaml")
        write_regions(tmp / "regions.png", truth)
    return {"map": out / "map.yaml", "regions": out / "regions.png"}

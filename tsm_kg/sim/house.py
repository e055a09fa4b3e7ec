"""A synthetic house as plain data: rooms, doors and furniture, and its occupancy grid.

A :class:`House` is what a floor plan says: rooms made of axis-aligned
rectangles (metres, map frame), doors given by their two jambs on a wall,
and furniture as labelled 3-D boxes, some standing on others (``on``). It
knows nothing about files; :mod:`tsm_kg.sim.write` turns it into the
inputs of FORMATS.md and the ground truth, and :func:`rasterise` turns it
into the occupancy grid a laser would have mapped.

Walls follow the room rectangles: a shared edge of two rooms becomes an
interior wall ``interior_wall`` thick (centred on the edge); the outline of
the house becomes an exterior wall ``exterior_wall`` thick (half of an
interior wall inside the rooms, the rest outside). A door carves its
opening, from jamb ``a`` to jamb ``b``, through the wall it sits on.

Examples
--------
>>> house = House(
...     name="two_rooms",
...     rooms=(HouseRoom("room_1", "kitchen_1", (Rect(0, 0, 3, 3),), (1.5, 1.5)),
...            HouseRoom("room_2", "bedroom_1", (Rect(3, 0, 6, 3),), (4.5, 1.5))),
...     doors=(HouseDoor("door_1", (3.0, 1.0), (3.0, 1.9), ("room_1", "room_2")),),
... )
>>> grid = rasterise(house)
>>> grid.state.shape, grid.origin
((100, 160), (-1.0, -1.0))
>>> labels = room_labels(house, grid)
>>> [int((labels == i).sum()) for i in (1, 2)]   # 58 x 58 free cells per room
[3364, 3364]
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from tsm_kg.errors import FormatError
from tsm_kg.model import Point2, Point3, check_id
from tsm_kg.model.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid


@dataclass(frozen=True, slots=True)
class Rect:
    """An axis-aligned rectangle ``[x0, x1] x [y0, y1]`` in metres."""

    x0: float
    y0: float
    x1: float
    y1: float

    def __post_init__(self) -> None:
        for name in ("x0", "y0", "x1", "y1"):
            object.__setattr__(self, name, float(getattr(self, name)))
        if not (self.x0 < self.x1 and self.y0 < self.y1):
            raise FormatError(f"rectangle {self.as_list()} must have x0 < x1 and y0 < y1")

    @property
    def width(self) -> float:
        return self.x1 - self.x0

    @property
    def height(self) -> float:
        return self.y1 - self.y0

    @property
    def area(self) -> float:
        return self.width * self.height

    @property
    def centre(self) -> Point2:
        return ((self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2)

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Whether ``(x, y)`` lies inside the rectangle shrunk by ``margin``."""
        return self.x0 + margin <= x <= self.x1 - margin and self.y0 + margin <= y <= self.y1 - margin

    def contains_rect(self, other: Rect, margin: float = 0.0) -> bool:
        """Whether ``other`` lies inside this rectangle shrunk by ``margin``."""
        return self.contains(other.x0, other.y0, margin) and self.contains(other.x1, other.y1, margin)

    def overlaps(self, other: Rect) -> bool:
        """Whether the interiors of the two rectangles intersect."""
        return self.x0 < other.x1 and other.x0 < self.x1 and self.y0 < other.y1 and other.y0 < self.y1

    def gap(self, other: Rect) -> float:
        """Euclidean distance between the two rectangles (0 when they touch or overlap)."""
        dx = max(other.x0 - self.x1, self.x0 - other.x1, 0.0)
        dy = max(other.y0 - self.y1, self.y0 - other.y1, 0.0)
        return math.hypot(dx, dy)

    def as_list(self) -> list[float]:
        return [self.x0, self.y0, self.x1, self.y1]


@dataclass(frozen=True, slots=True)
class HouseRoom:
    """A room: the union of ``rects``, a semantic label and the position of its room node."""

    id: str
    label: str
    rects: tuple[Rect, ...]
    position: Point2

    def __post_init__(self) -> None:
        check_id(self.id, "room id")
        if not self.rects:
            raise FormatError(f"room {self.id} has no rectangles")
        if not any(r.contains(*self.position) for r in self.rects):
            raise FormatError(f"room {self.id} position {list(self.position)} lies outside its rectangles")

    @property
    def area(self) -> float:
        """Floor area in m^2 (the rectangles of one room must not overlap)."""
        return sum(r.area for r in self.rects)

    def contains(self, x: float, y: float) -> bool:
        return any(r.contains(x, y) for r in self.rects)


@dataclass(frozen=True, slots=True)
class HouseDoor:
    """A door opening on a wall, from jamb ``a`` to jamb ``b``, joining two rooms.

    The opening must be axis-aligned (``a`` and ``b`` share x or y) and lie
    on the wall between its two rooms.
    """

    id: str
    a: Point2
    b: Point2
    rooms: tuple[str, str]

    def __post_init__(self) -> None:
        check_id(self.id, "door id")
        if self.a[0] != self.b[0] and self.a[1] != self.b[1]:
            raise FormatError(f"door {self.id} jambs {list(self.a)} and {list(self.b)} are not on one axis-aligned wall")
        if self.a == self.b:
            raise FormatError(f"door {self.id} has zero width")
        if len(self.rooms) != 2 or self.rooms[0] == self.rooms[1]:
            raise FormatError(f"door {self.id} must join two distinct rooms, not {list(self.rooms)}")

    @property
    def position(self) -> Point2:
        """The door node: the midpoint of the jambs (paper III-A-1 step 3)."""
        return ((self.a[0] + self.b[0]) / 2, (self.a[1] + self.b[1]) / 2)

    @property
    def width(self) -> float:
        return math.dist(self.a, self.b)

    @property
    def vertical(self) -> bool:
        """Whether the door sits on a wall parallel to y (``a`` and ``b`` share x)."""
        return self.a[0] == self.b[0]


@dataclass(frozen=True, slots=True)
class Furniture:
    """A piece of furniture: a labelled box standing on the floor or on another piece.

    ``centre`` is the box centre and ``size`` its full extent along x, y, z
    (metres, map frame; ``yaw`` rotates about z, 0 = axis-aligned). ``on`` is
    the id of the piece it stands on (its bottom rests on that piece's top),
    or ``None`` for the floor. Labels are ScanNet-like category names with
    ``_`` for spaces (``coffee_table``).
    """

    id: str
    label: str
    room: str
    centre: Point3
    size: Point3
    on: str | None = None
    yaw: float = 0.0

    def __post_init__(self) -> None:
        check_id(self.id, "furniture id")
        if min(self.size) <= 0:
            raise FormatError(f"furniture {self.id} size {list(self.size)} must be positive")

    @property
    def bottom(self) -> float:
        return self.centre[2] - self.size[2] / 2

    @property
    def top(self) -> float:
        return self.centre[2] + self.size[2] / 2

    @property
    def footprint(self) -> Rect:
        """The box's floor rectangle (for ``yaw`` 0)."""
        cx, cy, _ = self.centre
        sx, sy, _ = self.size
        return Rect(cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2)


@dataclass(frozen=True, slots=True)
class House:
    """A house: rooms, doors, furniture and how its walls are drawn.

    Attributes
    ----------
    name : str
        Names the house (and the TSM built from it).
    rooms, doors, furniture : tuples of :class:`HouseRoom`, :class:`HouseDoor`, :class:`Furniture`
    wall_height : float
        Metres, for renderers.
    interior_wall, exterior_wall : float
        Wall thicknesses in metres.
    resolution : float
        Metres per cell of the rasterised grid.
    margin : float
        Unknown border around the outline, metres.
    """

    name: str
    rooms: tuple[HouseRoom, ...]
    doors: tuple[HouseDoor, ...]
    furniture: tuple[Furniture, ...] = ()
    wall_height: float = 2.6
    interior_wall: float = 0.1
    exterior_wall: float = 0.2
    resolution: float = 0.05
    margin: float = 1.0
    _index: dict[str, HouseRoom] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        index = {r.id: r for r in self.rooms}
        if len(index) != len(self.rooms):
            raise FormatError(f"house {self.name} has duplicate room ids")
        door_ids = [d.id for d in self.doors]
        if len(set(door_ids)) != len(door_ids):
            raise FormatError(f"house {self.name} has duplicate door ids")
        for d in self.doors:
            for r in d.rooms:
                if r not in index:
                    raise FormatError(f"door {d.id} joins unknown room {r!r}")
        ids = [f.id for f in self.furniture]
        if len(set(ids)) != len(ids):
            raise FormatError(f"house {self.name} has duplicate furniture ids")
        known = set(ids)
        for f in self.furniture:
            if f.room not in index:
                raise FormatError(f"furniture {f.id} is in unknown room {f.room!r}")
            if f.on is not None and f.on not in known:
                raise FormatError(f"furniture {f.id} stands on unknown furniture {f.on!r}")
        object.__setattr__(self, "_index", index)

    def room(self, room_id: str) -> HouseRoom:
        try:
            return self._index[room_id]
        except KeyError:
            raise FormatError(f"house {self.name} has no room {room_id!r}") from None

    def piece(self, furniture_id: str) -> Furniture:
        for f in self.furniture:
            if f.id == furniture_id:
                return f
        raise FormatError(f"house {self.name} has no furniture {furniture_id!r}")

    def furniture_in(self, room_id: str) -> tuple[Furniture, ...]:
        return tuple(f for f in self.furniture if f.room == room_id)

    def doors_of(self, room_id: str) -> tuple[HouseDoor, ...]:
        return tuple(d for d in self.doors if room_id in d.rooms)

    def bounds(self) -> Rect:
        """The bounding rectangle of all rooms (the outline without its exterior wall)."""
        rects = [r for room in self.rooms for r in room.rects]
        return Rect(min(r.x0 for r in rects), min(r.y0 for r in rects), max(r.x1 for r in rects), max(r.y1 for r in rects))

    def rects(self) -> Iterator[tuple[str, Rect]]:
        for room in self.rooms:
            for r in room.rects:
                yield room.id, r


# --------------------------------------------------------------------------- rasterising


def _cell_centres(house: House) -> tuple[np.ndarray, np.ndarray, tuple[float, float], int, int]:
    """Cell-centre coordinates of the grid around ``house``: xs (W,), ys (H,), origin, H, W."""
    res = house.resolution
    b = house.bounds()
    ox = b.x0 - house.margin
    oy = b.y0 - house.margin
    width = int(round((b.width + 2 * house.margin) / res))
    height = int(round((b.height + 2 * house.margin) / res))
    xs = ox + (np.arange(width) + 0.5) * res
    ys = oy + (height - np.arange(height) - 0.5) * res
    return xs, ys, (ox, oy), height, width


def _rect_mask(rect: Rect, xs: np.ndarray, ys: np.ndarray, grow: float = 0.0) -> np.ndarray:
    """Cells whose centres lie inside ``rect`` grown by ``grow`` (negative shrinks)."""
    inx = (xs > rect.x0 - grow) & (xs < rect.x1 + grow)
    iny = (ys > rect.y0 - grow) & (ys < rect.y1 + grow)
    return iny[:, None] & inx[None, :]


def _room_free_masks(house: House, xs: np.ndarray, ys: np.ndarray) -> list[np.ndarray]:
    """Free cells of each room: the union of its rectangles, eroded by half an interior wall.

    Eroding the union (not each rectangle) keeps an L-shaped room one open
    space, while two rooms sharing an edge end up ``interior_wall`` apart.
    """
    from scipy import ndimage

    k = int(round(house.interior_wall / 2 / house.resolution))
    masks = []
    for room in house.rooms:
        m = np.zeros((ys.size, xs.size), dtype=bool)
        for r in room.rects:
            m |= _rect_mask(r, xs, ys)
        if k > 0:
            m = ndimage.binary_erosion(m, structure=np.ones((3, 3), bool), iterations=k, border_value=0)
        masks.append(m)
    return masks


def _door_mask(house: House, door: HouseDoor, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Cells of a door's opening: between the jambs, across the whole wall thickness."""
    t = max(house.interior_wall, house.exterior_wall)
    if door.vertical:
        x = door.a[0]
        lo, hi = sorted((door.a[1], door.b[1]))
        rect = Rect(x - t, lo, x + t, hi)
    else:
        y = door.a[1]
        lo, hi = sorted((door.a[0], door.b[0]))
        rect = Rect(lo, y - t, hi, y + t)
    return _rect_mask(rect, xs, ys)


def rasterise(house: House, *, noise: float = 0.0, seed: int = 0, furniture: bool = False) -> OccupancyGrid:
    """Draw the house as a trinary occupancy grid, as a laser map of it would look.

    Parameters
    ----------
    house : House
    noise : float
        Optional sensor noise, off by default: the probability that a free
        cell becomes an occupied speck, and (times 5) that a wall cell on a
        room's face is missed (a small gap). Seeded, so the same ``seed``
        gives the same grid.
    seed : int
        Seed of the noise generator.
    furniture : bool
        Also draw the footprints of the pieces standing on the floor as
        occupied, as a laser at knee height would see beds, sofas and
        cupboards (off by default: the demo map is the bare floor plan).

    Returns
    -------
    OccupancyGrid
        Rooms free, walls occupied, a ``margin`` of unknown outside, origin
        at the lower-left corner of the margin.
    """
    from scipy import ndimage

    if not (isinstance(noise, (int, float)) and 0.0 <= noise <= 1.0):
        raise FormatError(f"noise {noise!r} must be a probability in [0, 1]")
    xs, ys, origin, height, width = _cell_centres(house)
    state = np.full((height, width), UNKNOWN, dtype=np.int8)
    outline = np.zeros((height, width), dtype=bool)
    outside = house.exterior_wall - house.interior_wall / 2
    for _, r in house.rects():
        outline |= _rect_mask(r, xs, ys, grow=outside)
    state[outline] = OCCUPIED
    free = np.zeros((height, width), dtype=bool)
    for m in _room_free_masks(house, xs, ys):
        free |= m
    for d in house.doors:
        free |= _door_mask(house, d, xs, ys) & outline
    state[free] = FREE
    if furniture:
        for piece in house.furniture:
            if piece.on is None:
                state[_rect_mask(piece.footprint, xs, ys) & free] = OCCUPIED
    if noise > 0:
        rng = np.random.default_rng(seed)
        specks = free & (rng.random(state.shape) < noise)
        # A wall face is a wall cell next to free space: the cells a laser sees.
        face = (state == OCCUPIED) & ndimage.binary_dilation(free, structure=np.ones((3, 3), bool))
        gaps = face & (rng.random(state.shape) < min(1.0, 5 * noise))
        state[specks] = OCCUPIED
        state[gaps] = FREE
    return OccupancyGrid(state=state, resolution=house.resolution, origin=origin, source=f"<house {house.name}>")


def room_labels(house: House, grid: OccupancyGrid | None = None) -> np.ndarray:
    """The ground-truth room label image: ``i + 1`` on the free cells of ``house.rooms[i]``, 0 elsewhere.

    Door openings are 0 (they belong to no room). ``grid`` only fixes the
    shape and must come from :func:`rasterise` of the same house.
    """
    xs, ys, _, height, width = _cell_centres(house)
    if grid is not None and grid.state.shape != (height, width):
        raise FormatError(f"grid of shape {grid.state.shape} does not belong to house {house.name} ({height}, {width})")
    labels = np.zeros((height, width), dtype=np.int32)
    for i, m in enumerate(_room_free_masks(house, xs, ys)):
        labels[m] = i + 1
    return labels


# --------------------------------------------------------------------------- checks


def free_rects(house: House, room: HouseRoom) -> tuple[Rect, ...]:
    """The room's rectangles shrunk by half an interior wall on every side facing a wall.

    A side shared with another rectangle of the same room is not shrunk, so
    the union stays the room's open floor.
    """
    h = house.interior_wall / 2
    out = []
    for r in room.rects:
        sides = []
        for name, value in (("x0", r.x0), ("y0", r.y0), ("x1", r.x1), ("y1", r.y1)):
            shared = any(o is not r and _shares_side(r, o, name) for o in room.rects)
            sides.append(value if shared else value + (h if name in ("x0", "y0") else -h))
        out.append(Rect(*sides))
    return tuple(out)


def _shares_side(r: Rect, o: Rect, side: str) -> bool:
    if side == "x0":
        return o.x1 == r.x0 and o.y0 < r.y1 and r.y0 < o.y1
    if side == "x1":
        return o.x0 == r.x1 and o.y0 < r.y1 and r.y0 < o.y1
    if side == "y0":
        return o.y1 == r.y0 and o.x0 < r.x1 and r.x0 < o.x1
    return o.y0 == r.y1 and o.x0 < r.x1 and r.x0 < o.x1

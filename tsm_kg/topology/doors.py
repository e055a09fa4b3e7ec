"""Door nodes: point groups (paper III-A-1, steps 3-5) and which two rooms a door joins.

Point groups
    A door is annotated by its two jambs ``A`` and ``B``. Its node sits at the
    midpoint ``M`` (step 3). Walking from ``M`` towards ``A`` we take a point
    every ``b`` metres, ``M + k * b * u_A`` for ``k = 1, 2, ...`` while
    ``k * b <= |MA|`` (step 4), and likewise towards ``B``; the k-th point
    towards ``A`` of ``door_2`` is labelled ``door_2A_k``. The paper asks that
    "the distance between the last point in a direction and the endpoint is
    less than b": with ``k * b <= |MA|`` the gap ``|MA| - K * b`` lies in
    ``[0, b)``. When ``k * b == |MA|`` exactly, the last point *is* the jamb
    (gap 0 < b); stopping one point earlier would leave a gap of exactly
    ``b``, which the paper's strict "less than" forbids. (A relative
    tolerance of 1e-9 absorbs rounding, so a 0.8 m door with b = 0.4 gets
    its jambs even though ``hypot`` may return 0.39999999999999997.)

    The dictionary of step 5 holds the side points only, A side first;
    ``M`` itself is not in it, because ``M`` is the door node and already
    stored as :attr:`~tsm_kg.model.Door.position`. Together they are "all
    points between A and B".

Door-to-rooms inference (FORMATS.md section 2)
    Every door segment is closed in the grid (:func:`segment_cells`: a
    4-connected raster line, so that an 8-connected flood cannot slip
    diagonally between two of its cells, lengthened by half a cell at each
    end so that a jamb placed on a wall's face still meets the wall). The
    remaining free space is labelled into 8-connected regions
    (:func:`close_doors`). Each annotated room must sit on a free cell, off
    every door segment, and no two rooms may share a region: the doors are
    what separates rooms. A door's two sides are the free cells beside its
    free segment cells, split by the sign of their offset along the normal
    ``n = rot90(B - A)``; the rooms of those regions are its rooms, the room
    left of ``A -> B`` first (:func:`infer_rooms`).

Examples
--------
>>> pts = point_group("door_2", (0.0, 0.0), (0.0, 2.0), 0.4)
>>> {k: (round(x, 9), round(y, 9)) for k, (x, y) in pts.items()}
{'door_2A_1': (0.0, 0.6), 'door_2A_2': (0.0, 0.2), 'door_2B_1': (0.0, 1.4), 'door_2B_2': (0.0, 1.8)}
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from tsm_kg.errors import AnnotationError
from tsm_kg.io.annotation import MAX_DOOR_POINTS, door_point_count
from tsm_kg.model import Door, Point2
from tsm_kg.model.annotation import Annotation, DoorSpec
from tsm_kg.model.grid import FREE, OCCUPIED, OccupancyGrid

_REL_TOL = 1e-9


def midpoint(a: Point2, b: Point2) -> Point2:
    """The door node's position: the midpoint of the jambs (paper III-A-1 step 3)."""
    return ((a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0)


def point_group(door_id: str, a: Point2, b: Point2, spacing: float) -> dict[str, Point2]:
    """The point group of a door (paper III-A-1 steps 4-5): label -> position, A side first.

    Points lie every ``spacing`` metres from the midpoint ``M`` towards each
    jamb, ``M + k * spacing * u`` for ``k >= 1`` while ``k * spacing <= |MA|``
    (see the module notes for the boundary case and why ``M`` is absent).

    Examples
    --------
    A 0.8 m door with ``b = 0.4``: each half is exactly one step long, so the
    single point of each side is the jamb itself.

    >>> point_group("door_1", (1.0, 0.0), (1.0, 0.8), 0.4)
    {'door_1A_1': (1.0, 0.0), 'door_1B_1': (1.0, 0.8)}
    >>> point_group("door_1", (0.0, 0.0), (0.7, 0.0), 0.4)
    {}
    """
    if not spacing > 0:
        raise ValueError(f"door point spacing must be > 0, got {spacing!r}")
    count = door_point_count(a, b, spacing)
    if count > MAX_DOOR_POINTS:
        raise AnnotationError(f"door {door_id}: door_point_spacing {spacing!r} m gives {count:,} door points, "
                              f"more than the limit of {MAX_DOOR_POINTS:,} (docs/limits.md)")
    m = midpoint(a, b)
    points: dict[str, Point2] = {}
    for side, end in (("A", a), ("B", b)):
        dx, dy = end[0] - m[0], end[1] - m[1]
        half = math.hypot(dx, dy)
        if half == 0.0:
            continue
        count = math.floor(half / spacing * (1.0 + _REL_TOL))
        for k in range(1, count + 1):
            if k * spacing >= half * (1.0 - _REL_TOL):
                points[f"{door_id}{side}_{k}"] = (float(end[0]), float(end[1]))  # the jamb itself
            else:
                t = k * spacing / half
                points[f"{door_id}{side}_{k}"] = (m[0] + t * dx, m[1] + t * dy)
    return points


def make_door(spec: DoorSpec, rooms: tuple[str, str], spacing: float) -> Door:
    """The :class:`Door` node of an annotated door joining ``rooms``."""
    return Door(
        id=spec.id,
        position=midpoint(spec.a, spec.b),
        a=(float(spec.a[0]), float(spec.a[1])),
        b=(float(spec.b[0]), float(spec.b[1])),
        rooms=rooms,
        points=point_group(spec.id, spec.a, spec.b, spacing),
    )


# --------------------------------------------------------------------------- rasterising


def segment_cells(grid: OccupancyGrid, a: Point2, b: Point2) -> tuple[np.ndarray, np.ndarray]:
    """Cells ``(rows, cols)`` of the segment ``a``-``b``: a 4-connected line inside the grid.

    The segment is lengthened by half a cell at both ends and sampled every
    quarter cell; wherever two consecutive cells touch only at a corner the
    cell beside both is added, so no 8-connected path can cross the line
    between two of its cells. Cells outside the grid are dropped.

    Examples
    --------
    >>> g = OccupancyGrid(np.zeros((4, 4), dtype=np.int8), 1.0)
    >>> rows, cols = segment_cells(g, (0.5, 0.5), (2.5, 2.5))
    >>> sorted(zip(rows.tolist(), cols.tolist()))
    [(1, 2), (2, 1), (2, 2), (3, 0), (3, 1)]
    """
    ax, ay = float(a[0]), float(a[1])
    bx, by = float(b[0]), float(b[1])
    length = math.hypot(bx - ax, by - ay)
    res = grid.resolution
    if length > 0:
        ux, uy = (bx - ax) / length, (by - ay) / length
        ax, ay, bx, by = ax - ux * res / 2, ay - uy * res / 2, bx + ux * res / 2, by + uy * res / 2
        length += res
    n = max(2, int(math.ceil(length / (res / 4.0))) + 1)
    t = np.linspace(0.0, 1.0, n)
    rows, cols = grid.world2cell(ax + t * (bx - ax), ay + t * (by - ay))
    # The door node's own cell must be on the line (a quarter-cell sampling
    # could step over a cell the segment only clips).
    mr, mc = grid.world2cell((a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0)
    keep = np.ones(n, dtype=bool)
    keep[1:] = (rows[1:] != rows[:-1]) | (cols[1:] != cols[:-1])
    rows, cols = rows[keep], cols[keep]
    # A diagonal step leaves a corner gap: fill it with the cell at (old row, new col).
    diag = (rows[1:] != rows[:-1]) & (cols[1:] != cols[:-1])
    fill_r, fill_c = rows[:-1][diag], cols[1:][diag]
    rows = np.concatenate([rows, fill_r, np.atleast_1d(mr)])
    cols = np.concatenate([cols, fill_c, np.atleast_1d(mc)])
    inside = (rows >= 0) & (rows < grid.height) & (cols >= 0) & (cols < grid.width)
    cells = np.unique(np.stack([rows[inside], cols[inside]], axis=1), axis=0)
    return cells[:, 0].astype(np.intp), cells[:, 1].astype(np.intp)


# --------------------------------------------------------------------------- regions


@dataclass(frozen=True, eq=False)
class Regions:
    """The free space of a map cut into regions by its closed door segments.

    Attributes
    ----------
    labels : ndarray, shape (H, W), int32
        Region number per cell (1, 2, ...), 0 for occupied, unknown and door cells.
    door_cells : dict of str to (ndarray, ndarray)
        Each door's segment cells ``(rows, cols)`` (see :func:`segment_cells`).
    room_region : dict of str to int
        The region of each room.
    room_cell : dict of str to (int, int)
        The cell of each room's position.
    """

    labels: np.ndarray
    door_cells: Mapping[str, tuple[np.ndarray, np.ndarray]]
    room_region: Mapping[str, int]
    room_cell: Mapping[str, tuple[int, int]]


def close_doors(grid: OccupancyGrid, annotation: Annotation, source: str = "") -> Regions:
    """Close every door segment, label the free regions and place the rooms in them.

    Parameters
    ----------
    grid : OccupancyGrid
        The map.
    annotation : Annotation
        Its rooms and doors.
    source : str
        The annotation file, for messages.

    Raises
    ------
    AnnotationError
        A door jamb lies outside the grid (by more than a cell), a room
        position lies outside the grid, on an occupied or unknown cell, or on
        a door segment; or two rooms lie in one region.
    """
    from scipy import ndimage

    pre = f"{source}: " if source else ""
    x0, y0 = grid.origin
    x1, y1 = x0 + grid.width * grid.resolution, y0 + grid.height * grid.resolution
    margin = grid.resolution  # a jamb may sit on the outer face of a wall at the map's edge
    for d in annotation.doors:
        for name, (x, y) in (("a", d.a), ("b", d.b)):
            if not (x0 - margin <= x <= x1 + margin and y0 - margin <= y <= y1 + margin):
                # refused before rasterising: a jamb far outside would make a segment of millions of cells
                raise AnnotationError(f"{pre}door {d.id}: jamb {name} {list((x, y))} is outside the map "
                                      f"(x in [{x0:g}, {x1:g}], y in [{y0:g}, {y1:g}])")
    closed = np.zeros(grid.state.shape, dtype=bool)
    door_cells: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for d in annotation.doors:
        rows, cols = segment_cells(grid, d.a, d.b)
        door_cells[d.id] = (rows, cols)
        closed[rows, cols] = True
    open_free = (grid.state == FREE) & ~closed
    labels, _ = ndimage.label(open_free, structure=np.ones((3, 3), dtype=bool))
    labels = labels.astype(np.int32, copy=False)

    room_region: dict[str, int] = {}
    room_cell: dict[str, tuple[int, int]] = {}
    owner: dict[int, str] = {}
    for room in annotation.rooms:
        r, c = (int(v) for v in grid.world2cell(*room.position))
        where = f"{pre}room {room.id} ({room.label}) position {list(room.position)}"
        if not grid.contains(r, c):
            x0, y0 = grid.origin
            x1, y1 = x0 + grid.width * grid.resolution, y0 + grid.height * grid.resolution
            raise AnnotationError(f"{where} is outside the map (x in [{x0:g}, {x1:g}), y in [{y0:g}, {y1:g}))")
        state = int(grid.state[r, c])
        if state != FREE:
            kind = "an occupied" if state == OCCUPIED else "an unknown"
            raise AnnotationError(f"{where} is on {kind} cell (row {r}, col {c}): a room position must be free")
        if closed[r, c]:
            on = [d for d, (rr, cc) in door_cells.items() if np.any((rr == r) & (cc == c))]
            raise AnnotationError(f"{where} lies on the segment of door {', '.join(on)}: move it into the room")
        region = int(labels[r, c])
        if region in owner:
            other = owner[region]
            raise AnnotationError(
                f"{pre}rooms {other} and {room.id} lie in one free region once the doors are closed: "
                "a door between them is missing or its segment does not close the opening "
                "(its a and b must reach the walls)"
            )
        owner[region] = room.id
        room_region[room.id] = region
        room_cell[room.id] = (r, c)
    return Regions(labels, door_cells, room_region, room_cell)


def door_side_regions(grid: OccupancyGrid, regions: Regions, spec: DoorSpec) -> tuple[set[int], set[int]]:
    """Regions touching the door's free segment cells on its left and right of ``a -> b``."""
    rows, cols = regions.door_cells[spec.id]
    free = grid.state[rows, cols] == FREE
    rows, cols = rows[free], cols[free]
    ax, ay = spec.a
    bx, by = spec.b
    length = math.hypot(bx - ax, by - ay)
    nx, ny = -(by - ay) / length, (bx - ax) / length  # left normal of a -> b
    mx, my = midpoint(spec.a, spec.b)
    left: set[int] = set()
    right: set[int] = set()
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr == 0 and dc == 0:
                continue
            r, c = rows + dr, cols + dc
            ok = (r >= 0) & (r < grid.height) & (c >= 0) & (c < grid.width)
            r, c = r[ok], c[ok]
            lab = regions.labels[r, c]
            x, y = grid.cell2world(r, c)
            offset = (x - mx) * nx + (y - my) * ny
            # Cells almost on the line (beyond its ends) belong to neither side.
            margin = 0.25 * grid.resolution
            left.update(int(v) for v in np.unique(lab[(offset > margin) & (lab > 0)]))
            right.update(int(v) for v in np.unique(lab[(offset < -margin) & (lab > 0)]))
    return left, right


def infer_rooms(
    grid: OccupancyGrid, annotation: Annotation, regions: Regions, source: str = ""
) -> dict[str, tuple[str, str]]:
    """The two rooms of every door: inferred where ``rooms`` is omitted, checked where given.

    Returns
    -------
    dict of str to (str, str)
        Door id -> its rooms; an inferred pair lists the room left of
        ``a -> b`` first, a written pair keeps its written order.

    Raises
    ------
    AnnotationError
        A side of an inferred door touches no annotated room (only walls,
        unknown space, or free space without a room position) or two of
        them; both sides give the same room; or a written room's region
        does not touch the door's opening.
    """
    pre = f"{source}: " if source else ""
    room_of = {region: room for room, region in regions.room_region.items()}
    out: dict[str, tuple[str, str]] = {}
    for spec in annotation.doors:
        left, right = door_side_regions(grid, regions, spec)
        sides = []
        for name, found in (("left", left), ("right", right)):
            rooms = sorted({room_of[g] for g in found if g in room_of})
            sides.append((name, found, rooms))
        if spec.rooms is not None:
            touching = {r for _, _, rooms in sides for r in rooms}
            for r in spec.rooms:
                if r not in touching:
                    seen = ", ".join(sorted(touching)) or "no annotated room"
                    raise AnnotationError(
                        f"{pre}door {spec.id} is written to join {list(spec.rooms)}, but its opening "
                        f"does not touch room {r} (it touches {seen})"
                    )
            out[spec.id] = spec.rooms
            continue
        chosen = []
        for name, found, rooms in sides:
            if len(rooms) == 1:
                chosen.append(rooms[0])
                continue
            if rooms:
                what = f"several rooms ({', '.join(rooms)})"
            elif found:
                what = "only free space that holds no annotated room"
            else:
                what = "no free space (only walls or unknown cells)"
            raise AnnotationError(
                f"{pre}door {spec.id}: its {name} side (of a {list(spec.a)} -> b {list(spec.b)}) touches {what}; "
                "a door must join two annotated rooms (add the room, or give the door's rooms)"
            )
        if chosen[0] == chosen[1]:
            raise AnnotationError(
                f"{pre}door {spec.id}: both sides lie in room {chosen[0]}; the door's segment does not "
                "separate two rooms"
            )
        out[spec.id] = (chosen[0], chosen[1])
    return out


def doors_of_rooms(door_rooms: Mapping[str, Sequence[str]]) -> dict[str, list[str]]:
    """Invert door -> rooms into room -> doors, keeping door order."""
    out: dict[str, list[str]] = {}
    for door, rooms in door_rooms.items():
        for r in rooms:
            out.setdefault(r, []).append(door)
    return out

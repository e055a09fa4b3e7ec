"""Automatic topology: rooms and doors from the occupancy grid alone.

The paper picks room and door nodes by hand ("manual assistance", IV-B);
this module proposes them, as an annotation a person can then edit.
``SegmentParams.method`` chooses how:

* ``passage`` (the default, this module's own): doors are the shortest
  crossings between two jambs, at any angle, where the jambs are wall ends
  (:func:`_passage_lines` says exactly when); the free space is cut along
  them and weak regions are merged as in steps 1, 5 and 6 below.
* ``neck``: the earlier method of this module, steps 1-6 below (critical
  lines at narrowings of the medial axis, with a widening test).
* ``voronoi``, ``morphological``, ``distance``: the survey's methods
  (Bormann et al., ICRA 2016), in :mod:`tsm_kg.topology.segment_survey`;
  their doors are the boundary runs between regions.

docs/topology-auto.md compares them on a ground-truth set. The ``neck``
method, a Voronoi-style segmentation in the spirit of ipa_room_segmentation,
with a geometric door test of its own:

1. **Clean** the free space: occupied specks smaller than ``clutter_area``
   count as free (laser noise, chair legs), and a morphological opening
   with a disc of diameter ``gap_width`` drops passages a robot cannot use
   (gaps in walls, slivers along them). Unknown cells are obstacles. Only
   the largest connected part is kept (what the robot could reach).
2. **Critical points**: on the skeleton (medial axis) of the cleaned free
   space, keep the cells whose clearance (distance to the nearest obstacle)
   is a local minimum within ``critical_radius`` and lies within the door
   widths ``[min_door_width, max_door_width] / 2``.
3. **Critical lines**: from each critical point to its nearest obstacle
   cell (jamb *a*) and straight on, the other way, to the first obstacle
   (jamb *b*); the opening ``|a - b|`` must be a door width, the point
   midway, and both jambs on walls (obstacle pieces at least
   ``min_wall_length`` long, not pillars).
4. **Door test**, the part that keeps an L-shaped room or a narrow
   corridor whole: measured parallel to the critical line, the free width a
   little way out on *both* sides must be at least ``widen_ratio`` times
   the opening. A door is a narrow neck between two wider spaces; a
   uniform corridor or the arm of an L never narrows that way.
   Of critical lines closer than ``suppress_distance`` only the narrowest
   stays.
5. **Regions**: cut the free space along the critical lines and label the
   4-connected components of its core (farther than ``gap_width / 2`` from
   obstacles, so a hole in a wall joins nothing), spread back over the free
   space. A cut with the same region on both sides was not a separator and
   is dropped; a region smaller than ``min_room_area``, or bordered less
   than ``min_wall_fraction`` by walls (mostly by unknown space), merges
   into the neighbour across its widest cut; a region left without a door
   is dropped unless it is the largest. With ``merge_through_gaps`` (what
   :func:`auto_annotate` uses), rooms the raw map still joins once the
   doors are closed are merged, so that the builder accepts the result;
   :func:`auto_annotate_sealed` instead walls those gaps up in a copy of
   the map (:func:`seal_gaps`).
6. **Annotation**: each region is a room ``room_<n>`` (label ``room_<n>``,
   numbered in scan order, position at the maximum of the region's
   distance transform, the cell "deepest" inside it); each remaining cut
   is a door ``door_<n>`` whose jambs are the faces of the two wall cells
   at its ends and whose ``rooms`` are the regions on its two sides.

Examples
--------
>>> import numpy as np
>>> from tsm_kg.model.grid import OccupancyGrid
>>> state = np.ones((40, 81), dtype=np.int8)          # walls all round
>>> state[1:-1, 1:40] = 0; state[1:-1, 41:80] = 0     # two 1.9 x 1.9 m rooms ...
>>> state[15:25, 40] = 0                              # ... and a 0.5 m opening
>>> ann = auto_annotate(OccupancyGrid(state, 0.05), "map.yaml")
>>> [r.id for r in ann.rooms], [(d.id, d.rooms) for d in ann.doors]
(['room_1', 'room_2'], [('door_1', ('room_1', 'room_2'))])
>>> ann.doors[0].a, ann.doors[0].b
((2.025, 0.75), (2.025, 1.25))
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from tsm_kg.errors import MapError
from tsm_kg.model.annotation import Annotation, DoorSpec, RoomSpec
from tsm_kg.model.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from tsm_kg.topology.fastgrid import dilate8, edt, first_occurrence, nearest_at, parts

#: The segmentation methods by name (see the module docstring and docs/topology-auto.md).
METHODS = ("passage", "neck", "voronoi", "morphological", "distance")


@dataclass(frozen=True)
class SegmentParams:
    """Parameters of the automatic segmentation, in metres and square metres.

    The defaults suit houses and offices mapped at 0.02-0.1 m per cell.
    """

    #: Which method finds the rooms: ``passage`` (this module's own, the
    #: default), ``neck`` (the earlier critical-line method), or one of the
    #: survey's: ``voronoi``, ``morphological``, ``distance``.
    method: str = "passage"
    #: Narrowest and widest opening taken for a door (jamb to jamb).
    min_door_width: float = 0.5
    max_door_width: float = 2.5
    #: Free width beside a door, on both sides, over the opening width.
    widen_ratio: float = 1.25
    #: How far from a door's line the widening is looked for.
    widen_reach: float = 1.2
    #: Radius of the local-minimum test on the skeleton.
    critical_radius: float = 0.3
    #: Critical lines closer than this: keep only the narrowest.
    suppress_distance: float = 0.6
    #: Smallest room; smaller regions merge into a neighbour.
    min_room_area: float = 1.0
    #: Largest room for the survey's methods (their upper area limit).
    max_room_area: float = 150.0
    #: Occupied blobs smaller than this count as free (clutter, noise).
    clutter_area: float = 0.04
    #: Free passages narrower than this are closed (gaps in walls).
    gap_width: float = 0.3
    #: Least share of a room's border that is wall (occupied) rather than unknown.
    min_wall_fraction: float = 0.5
    #: The wall-fraction rule applies to regions smaller than this (glimpses
    #: through a door); a larger space bordered by unknown (outdoors) stays a room.
    max_glimpse_area: float = 10.0
    #: A door jamb must lie on an obstacle piece at least this long (a wall, not a pillar).
    min_wall_length: float = 0.6
    #: ``passage``: an obstacle piece that touches no unknown space and is
    #: shorter than this stands free (furniture, a pillar): no jamb.
    island_extent: float = 2.5
    #: ``passage``: a free-standing piece at least 1 m long and thinner than this is a wall stub, not furniture.
    wall_max_thickness: float = 0.45
    #: ``passage``: how far past a jamb, along the door line, free space must
    #: reach for the wall to count as ending there (the jamb is a wall end).
    end_reach: float = 0.25
    #: ``passage``: how far from the door line, into each room, a wall end is looked for
    #: (more than the thickest wall).
    end_depth: float = 0.7
    #: ``passage``: how far at least one jamb's wall must run on along the door line, outward.
    inline_length: float = 0.5
    #: Merge rooms the raw map joins other than through a door. Off for
    #: :func:`segment`; :func:`auto_annotate` turns it on by default so that
    #: its annotations always build (see :func:`_merge_through_gaps`).
    merge_through_gaps: bool = False
    #: Keep only the free space connected to its largest part (what the robot could reach).
    largest_component_only: bool = True

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "method":
                if value not in METHODS:
                    raise MapError(f"segmentation method {value!r} is not one of {sorted(METHODS)}")
                continue
            if f.type == "bool":
                if not isinstance(value, bool):
                    raise MapError(f"segmentation parameter {f.name}={value!r} must be true or false")
                continue
            if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise MapError(f"segmentation parameter {f.name}={value!r} must be a finite number >= 0")
        if not self.min_door_width < self.max_door_width:
            raise MapError(
                f"segmentation parameter min_door_width={self.min_door_width} must be below "
                f"max_door_width={self.max_door_width}"
            )


@dataclass(frozen=True)
class Opening:
    """A door found by the segmentation: jambs in world coordinates and the two region labels."""

    a: tuple[float, float]
    b: tuple[float, float]
    regions: tuple[int, int]
    width: float


@dataclass(frozen=True, eq=False)
class Segmentation:
    """Result of :func:`segment`: the label image, its doors and the rooms' positions.

    ``labels`` has the grid's shape: 0 outside any room, ``1..n`` per room.
    """

    labels: np.ndarray
    openings: tuple[Opening, ...]
    positions: tuple[tuple[float, float], ...]

    @property
    def n_rooms(self) -> int:
        return len(self.positions)


def _params(params: SegmentParams | None, overrides: dict[str, Any]) -> SegmentParams:
    base = params if params is not None else SegmentParams()
    known = {f.name for f in fields(SegmentParams)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise MapError(f"unknown segmentation parameter(s) {unknown}; known: {sorted(known)}")
    return replace(base, **overrides) if overrides else base


def segment_rooms(grid: OccupancyGrid, params: SegmentParams | None = None, **overrides: Any) -> np.ndarray:
    """The room label image of ``grid``: shape (H, W), 0 = no room, ``1..n`` = room ``room_<i>``.

    Keyword arguments override fields of :class:`SegmentParams`.
    """
    return segment(grid, params, **overrides).labels


def auto_annotate(
    grid: OccupancyGrid,
    map_ref: str,
    *,
    door_point_spacing: float = 0.4,
    params: SegmentParams | None = None,
    **overrides: Any,
) -> Annotation:
    """Propose a topology annotation (FORMATS.md 2) for ``grid``: rooms and doors found automatically.

    Parameters
    ----------
    grid : OccupancyGrid
    map_ref : str
        The ``map:`` entry of the annotation (the map YAML, relative to
        where the annotation will be written).
    door_point_spacing : float
        *b* of paper III-A-1 step 4, copied into the annotation.
    params : SegmentParams, optional
    **overrides
        Fields of :class:`SegmentParams`, e.g. ``max_door_width=2.0``.

    Returns
    -------
    Annotation
        Rooms ``room_1..room_n`` labelled ``room_<i>``, each at the free cell
        farthest from the region's border; doors ``door_1..`` with jambs on
        the walls at the opening's ends and ``rooms`` filled.
    """
    if params is None:
        overrides.setdefault("merge_through_gaps", True)
    return _annotation(segment(grid, params, **overrides), map_ref, door_point_spacing)


def seal_gaps(grid: OccupancyGrid, seg: Segmentation, params: SegmentParams | None = None, **overrides: Any) -> OccupancyGrid:
    """The map with every passage between rooms that is not a door walled up.

    A laser map often has holes in its walls; the topology builder floods
    the raw free space, so two rooms joined through a hole would share a
    region. This returns a copy of ``grid`` in which the free cells that
    belong to no room, and the cells where two rooms' regions touch away
    from a door, are occupied, and the clutter specks the segmentation
    ignored are free (a speck may sit on a door's midpoint). An annotation
    of the sealed map then keeps the rooms of ``seg``. ``params`` must be
    those ``seg`` was made with.
    """
    from scipy import ndimage

    from tsm_kg.topology.doors import segment_cells

    labels = seg.labels
    if labels.shape != grid.state.shape:
        raise MapError(f"segmentation of shape {labels.shape} does not belong to the grid of shape {grid.state.shape}")
    free = grid.state == FREE
    # Cells whose 3 x 3 neighbourhood (itself included) holds two different rooms.
    big = np.iinfo(np.int32).max
    high = ndimage.maximum_filter(labels, size=3, mode="constant", cval=0)
    low = ndimage.minimum_filter(np.where(labels > 0, labels, big), size=3, mode="constant", cval=big)
    touching = (high > 0) & (low < big) & (low != high)
    door = np.zeros_like(free)
    for o in seg.openings:
        rows, cols = segment_cells(grid, o.a, o.b)
        door[rows, cols] = True
    door = ndimage.binary_dilation(door, structure=np.ones((3, 3), dtype=bool))
    state = grid.state.copy()
    # Clutter lies inside the cleaned free space; it has no label, being occupied in the grid.
    clutter = (grid.state == OCCUPIED) & _clean(grid, _params(params, overrides))
    state[clutter] = FREE
    free = state == FREE
    state[(free & (labels == 0) & ~clutter) | (free & touching & ~door)] = OCCUPIED
    return OccupancyGrid(state, grid.resolution, grid.origin, grid.source)


def auto_annotate_sealed(
    grid: OccupancyGrid,
    map_ref: str,
    *,
    door_point_spacing: float = 0.4,
    params: SegmentParams | None = None,
    **overrides: Any,
) -> tuple[Annotation, OccupancyGrid]:
    """Segment, wall up the non-door gaps (:func:`seal_gaps`), and annotate the sealed map.

    Returns the annotation and the sealed grid; save the grid as the map
    ``map_ref`` names, so that the builder reads the sealed map. On noisy
    laser maps this keeps rooms apart that :func:`auto_annotate` on the raw
    map would have to merge.
    """
    seg, sealed = segment_sealed(grid, params, **overrides)
    return _annotation(seg, map_ref, door_point_spacing), sealed


def segment_sealed(
    grid: OccupancyGrid, params: SegmentParams | None = None, **overrides: Any
) -> tuple[Segmentation, OccupancyGrid]:
    """:func:`segment`, then :func:`seal_gaps`; the segmentation as the builder will see it on the sealed map."""
    from scipy import ndimage

    seg = segment(grid, params, **overrides)
    sealed = seal_gaps(grid, seg, params, **overrides)
    # Check against the builder's view of the sealed map (normally a no-op).
    labels, openings = _merge_through_gaps(seg.labels, list(seg.openings), sealed)
    openings.sort(key=lambda o: (o.regions, o.a, o.b))
    n = int(labels.max())
    boxes = ndimage.find_objects(labels, max_label=n)
    positions = tuple(_deepest(labels, i, boxes[i - 1], grid) for i in range(1, n + 1))
    return Segmentation(labels, tuple(openings), positions), sealed


def _annotation(seg: Segmentation, map_ref: str, door_point_spacing: float) -> Annotation:
    rooms = tuple(RoomSpec(f"room_{i}", f"room_{i}", pos) for i, pos in enumerate(seg.positions, start=1))
    doors = tuple(
        DoorSpec(f"door_{k}", o.a, o.b, (f"room_{o.regions[0]}", f"room_{o.regions[1]}"))
        for k, o in enumerate(seg.openings, start=1)
    )
    return Annotation(map=map_ref, rooms=rooms, doors=doors, door_point_spacing=door_point_spacing)


# --------------------------------------------------------------------------- the method


def segment(grid: OccupancyGrid, params: SegmentParams | None = None, **overrides: Any) -> Segmentation:
    """Segment ``grid`` into rooms and doors (steps 1-6 of the module docstring)."""
    p = _params(params, overrides)
    res = float(grid.resolution)
    if not (math.isfinite(res) and res > 0):
        raise MapError(f"{grid.source or 'grid'}: resolution {res!r} must be positive")
    # Laser maps are mostly unknown: work on the free cells' bounding box
    # (plus a border), then put the labels back into the full frame.
    rows = np.flatnonzero((grid.state == FREE).any(axis=1))
    cols = np.flatnonzero((grid.state == FREE).any(axis=0))
    if rows.size == 0:
        return Segmentation(np.zeros(grid.state.shape, np.int32), (), ())
    m = 2
    r0, r1 = max(0, rows[0] - m), min(grid.height, rows[-1] + m + 1)
    c0, c1 = max(0, cols[0] - m), min(grid.width, cols[-1] + m + 1)
    sub = OccupancyGrid(
        grid.state[r0:r1, c0:c1],
        res,
        (grid.origin[0] + c0 * res, grid.origin[1] + (grid.height - r1) * res),
        grid.source,
    )
    seg = _segment(sub, p)
    labels = np.zeros(grid.state.shape, np.int32)
    labels[r0:r1, c0:c1] = seg.labels
    return Segmentation(labels, seg.openings, seg.positions)


def _segment(grid: OccupancyGrid, p: SegmentParams) -> Segmentation:
    res = float(grid.resolution)
    free = _clean(grid, p)
    if not free.any():
        return Segmentation(np.zeros(grid.state.shape, np.int32), (), ())
    if p.method in ("voronoi", "morphological", "distance"):
        return _from_labels(grid, free, p)
    from concurrent.futures import ThreadPoolExecutor

    from skimage.morphology import skeletonize

    # The thinning is the longest single step and releases the GIL: it runs
    # beside the distance transforms and the wall tests, which do not need it.
    with ThreadPoolExecutor(max_workers=1) as pool:
        thinning = pool.submit(skeletonize, free)
        dist_cells = edt(free)

        def nearest(rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
            # Asked at a few thousand cells, not transformed for millions.
            return nearest_at(free, dist_cells, rows, cols)

        if p.method == "neck":
            lines = _critical_lines(free, dist_cells, nearest, res, p, thinning.result())
        else:
            islands = _island_mask(grid, free, p)
            # Unknown space behind an outer wall is no part of a wall's thickness.
            inner = edt(~free & (grid.state == OCCUPIED))
            lines = _passage_lines(grid, free, dist_cells, nearest, p, thinning.result(), islands, inner)
    return _regions(grid, free, dist_cells, lines, p)


def _regions(grid: OccupancyGrid, free: np.ndarray, dist_cells: np.ndarray, lines: list[_Line],
             p: SegmentParams) -> Segmentation:
    """Cut the free space along ``lines``, merge weak regions, and number rooms and doors (steps 5-6)."""
    from scipy import ndimage

    res = float(grid.resolution)
    cut = np.zeros_like(free)
    for line in lines:
        cut[line.rows, line.cols] = True
    four = ndimage.generate_binary_structure(2, 1)
    # Regions are connected through the *core* of the free space, the cells
    # farther than gap_width / 2 from any obstacle: a gap in a wall that the
    # opening could not close (a digital disc has one-cell tips) connects
    # nothing there. The regions then spread back over all the free space.
    core = free & (dist_cells > p.gap_width / 2 / res)
    core_labels, _ = ndimage.label(core & ~cut, structure=four)
    sides = [_sides(core_labels, line) for line in lines]
    raw = _fill_labels(core_labels, free, p, res)
    n_raw = int(raw.max())
    parent = list(range(n_raw + 1))
    area = {i: float(a) * res * res for i, a in enumerate(np.bincount(raw.ravel(), minlength=n_raw + 1))}
    walled, open_ = _border_counts(raw, grid.state, n_raw)

    def weak(r: int) -> bool:
        # Too small, or mostly bordered by unknown space (a glimpse through a
        # door, the fringe of laser rays): not a room of its own.
        border = walled[r] + open_[r]
        glimpse = area[r] < p.max_glimpse_area and border > 0 and walled[r] / border < p.min_wall_fraction
        return area[r] < p.min_room_area or glimpse

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    # Smallest first; each merge goes across the small region's widest cut.
    while True:
        roots = {find(i) for i in range(1, n_raw + 1)}
        small = sorted((area[r], r) for r in roots if weak(r))
        merged_one = False
        for _, r in small:
            if find(r) != r or not weak(r):
                continue
            best: tuple[float, int] | None = None
            for line, side in zip(lines, sides):
                if side is None:
                    continue
                u, v = find(side[0]), find(side[1])
                if u != v and r in (u, v):
                    other = v if u == r else u
                    if best is None or line.width > best[0]:
                        best = (line.width, other)
            if best is not None:
                target = find(best[1])
                parent[r] = target
                area[target] += area[r]
                walled[target] += walled[r]
                open_[target] += open_[r]
                merged_one = True
        if not merged_one:
            break

    # Final labels: merged regions big enough to be rooms, numbered in scan order.
    root_of = np.array([find(i) for i in range(n_raw + 1)], dtype=np.int64)
    merged = root_of[raw]
    merged[raw == 0] = 0
    uniq, first_index = first_occurrence(merged)
    # A region with no door is reachable only through a gap narrower than
    # gap_width (the inside of a table's outline, a pocket of laser fringe):
    # not a room, unless it is the largest, the room of a door-less map.
    with_door: set[int] = set()
    for side in sides:
        if side is not None and find(side[0]) != find(side[1]):
            with_door.update((find(side[0]), find(side[1])))
    sized = {int(r): area[int(r)] for r in uniq if r != 0 and area[int(r)] >= p.min_room_area}
    largest = max(sized, key=lambda r: (sized[r], -r)) if sized else None
    order = [
        int(r)
        for _, r in sorted((int(f), int(r)) for r, f in zip(uniq, first_index) if int(r) in sized)
        if r in with_door or r == largest
    ]
    lut = np.zeros(n_raw + 1, dtype=np.int32)
    for new_id, r in enumerate(order, start=1):
        lut[r] = new_id
    labels = lut[merged]
    grid_free = grid.state == FREE
    labels = _fill_labels(labels, grid_free, p, res)
    labels[~grid_free] = 0  # a room's cells are the free cells of its region

    openings = []
    for line, side in zip(lines, sides):
        if side is None:
            continue
        u, v = int(lut[find(side[0])]), int(lut[find(side[1])])
        if u == 0 or v == 0 or u == v:
            continue
        a, b = line.jamb_a, line.jamb_b
        if u > v:
            u, v = v, u
        openings.append(Opening(_world(grid, *a), _world(grid, *b), (u, v), round(line.width, 6)))
    if p.merge_through_gaps:
        labels, openings = _merge_through_gaps(labels, openings, grid)
    openings.sort(key=lambda o: (o.regions, o.a, o.b))
    n_rooms = int(labels.max())
    boxes = ndimage.find_objects(labels, max_label=n_rooms)
    positions = tuple(_deepest(labels, i, boxes[i - 1], grid) for i in range(1, n_rooms + 1))
    return Segmentation(labels, tuple(openings), positions)


def _merge_through_gaps(labels: np.ndarray, openings: list[Opening], grid: OccupancyGrid) -> tuple[np.ndarray, list[Opening]]:
    """Merge rooms that the map still joins once every door is closed.

    The topology builder (:func:`tsm_kg.topology.doors.close_doors`) closes
    the door segments and floods the *raw* free space, 8-connected; two
    rooms joined there by anything but a door (a hole in a wall, a passage
    narrower than ``gap_width``) would share a region, and the annotation
    would be rejected. Merging them keeps the annotation buildable.
    """
    from scipy import ndimage

    from tsm_kg.topology.doors import segment_cells

    free = grid.state == FREE
    closed = np.zeros_like(free)
    for o in openings:
        rows, cols = segment_cells(grid, o.a, o.b)
        closed[rows, cols] = True
    comp, n_comp = ndimage.label(free & ~closed, structure=np.ones((3, 3), dtype=bool))
    n = int(labels.max())
    parent = list(range(n + 1))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    # A room lives in the builder's region holding most of its cells; a few
    # cells leaking past a jamb into a neighbour's region do not matter (the
    # builder asks only that no two room positions share a region).
    has = (labels > 0) & (comp > 0)
    main: dict[int, tuple[int, int]] = {}
    if (n + 1) * (n_comp + 1) <= 1 << 24:
        # Count the (room, component) pairs in one table rather than sorting
        # millions of pairs; the first largest component per room wins, as below.
        table = np.bincount(labels[has].astype(np.int64) * (n_comp + 1) + comp[has],
                            minlength=(n + 1) * (n_comp + 1)).reshape(n + 1, n_comp + 1)
        for k in np.flatnonzero(table.any(axis=1)).tolist():
            c = int(np.argmax(table[k]))
            main[k] = (c, int(table[k, c]))
    else:
        pairs, counts = np.unique(np.stack([labels[has], comp[has]]), axis=1, return_counts=True)
        for (k, c), m in zip(pairs.T.tolist(), counts.tolist()):
            if k not in main or m > main[k][1]:
                main[k] = (c, m)
    owner: dict[int, int] = {}
    for k in sorted(main):
        c = main[k][0]
        if c in owner:
            a, b = find(owner[c]), find(k)
            if a != b:
                parent[max(a, b)] = min(a, b)
        else:
            owner[c] = k
    roots = np.array([find(i) for i in range(n + 1)], dtype=np.int64)
    if (roots == np.arange(n + 1)).all():
        return labels, openings
    merged = roots[labels]
    uniq, first = first_occurrence(merged)
    order = [int(r) for _, r in sorted((int(f), int(r)) for r, f in zip(uniq, first) if r != 0)]
    lut = np.zeros(n + 1, dtype=np.int32)
    for new_id, r in enumerate(order, start=1):
        lut[r] = new_id
    out = []
    for o in openings:
        u, v = int(lut[roots[o.regions[0]]]), int(lut[roots[o.regions[1]]])
        if u != v:
            out.append(Opening(o.a, o.b, (min(u, v), max(u, v)), o.width))
    return lut[merged], out


def _clean(grid: OccupancyGrid, p: SegmentParams) -> np.ndarray:
    """Free space for segmenting: small occupied blobs removed, narrow gaps closed, tiny islands dropped."""
    res = grid.resolution
    occupied = grid.state == OCCUPIED
    free = grid.state == FREE
    if p.clutter_area > 0 and occupied.any():
        blobs, n = parts(occupied, eight=True)  # blob by blob: their numbering does not matter
        sizes = np.bincount(blobs.ravel()) * res * res
        # A blob touching unknown space is the edge of the map, not clutter.
        unknown_near = dilate8(~(free | occupied))
        touching = np.zeros(n + 1, dtype=bool)
        touching[np.unique(blobs[unknown_near & occupied])] = True
        small = (sizes < p.clutter_area) & ~touching
        small[0] = False
        free = free | small[blobs]
    r = int(round(p.gap_width / 2 / res))
    if r > 0:
        # An opening with the disc of radius r + 1/2 (the half rounds the
        # disc's tips to three cells rather than one), by two distance
        # transforms: much faster than the morphology with a large disc.
        reach = r + 0.5
        inside = edt(np.pad(free, 1))[1:-1, 1:-1] > reach
        free = free & (edt(~inside) <= reach) if inside.any() else inside
    islands, _ = parts(free, eight=False)
    sizes = np.bincount(islands.ravel()) * res * res
    sizes[0] = 0
    if p.largest_component_only and sizes.size > 1:
        # Free pockets the robot could not have reached (the inside of a round
        # table's outline, a sealed-off patch) are not rooms.
        keep = sizes == sizes.max()
    else:
        keep = sizes >= p.min_room_area
    keep[0] = False
    return keep[islands]


@dataclass(frozen=True)
class _Line:
    """A critical line: its cells, jamb cells (row, col, as the faces' float positions) and opening width."""

    rows: np.ndarray
    cols: np.ndarray
    jamb_a: tuple[float, float]
    jamb_b: tuple[float, float]
    centre: tuple[float, float]
    normal: tuple[float, float]
    width: float


def _critical_lines(
    free: np.ndarray, dist_cells: np.ndarray, nearest: Callable[[np.ndarray, np.ndarray], np.ndarray],
    res: float, p: SegmentParams, skeleton: np.ndarray,
) -> list[_Line]:
    from scipy import ndimage
    from skimage.draw import line as draw_line

    clearance = np.where(skeleton, dist_cells * res, np.inf)
    k = max(1, int(round(p.critical_radius / res)))
    local_min = clearance <= ndimage.minimum_filter(clearance, size=2 * k + 1, mode="constant", cval=np.inf)
    lo, hi = p.min_door_width / 2, p.max_door_width / 2 + res
    cand = np.argwhere(skeleton & local_min & (clearance >= lo) & (clearance <= hi))
    jambs = nearest(cand[:, 0], cand[:, 1])
    narrow = _narrows(cand, dist_cells, jambs, p, res)
    cand, jambs = cand[narrow], jambs[:, narrow]
    walls = _wall_mask(free, p, res)
    found: list[_Line] = []
    h, w = free.shape
    for (r, c), ar, ac in zip(cand, jambs[0], jambs[1]):
        d = math.hypot(r - ar, c - ac)
        if d == 0:
            continue
        ur, uc = (r - ar) / d, (c - ac) / d
        # Walk on from the critical point, away from jamb a, to the first obstacle: jamb b.
        t = 1
        limit = int(math.ceil(2 * hi / res)) + 2
        while t <= limit:
            br, bc = int(round(r + ur * t)), int(round(c + uc * t))
            if not (0 <= br < h and 0 <= bc < w) or not free[br, bc]:
                break
            t += 1
        else:
            continue
        if not (0 <= br < h and 0 <= bc < w):
            continue
        # The critical point must sit midway (it is on the medial axis).
        db = math.hypot(br - r, bc - c)
        if db > 1.35 * d + 1.5:
            continue
        # The opening: from the face of one jamb cell to the face of the other.
        span = math.hypot(br - ar, bc - ac)
        width = (span - 1) * res
        if not (p.min_door_width <= width <= p.max_door_width):
            continue
        nr, nc = -uc, ur
        if not _widens(free, (r, c), (ur, uc), (nr, nc), width / res, p, res):
            continue
        if not (walls[ar, ac] and walls[br, bc]):
            continue  # a jamb on a pillar or a speck of clutter, not on a wall
        rows, cols = draw_line(int(ar), int(ac), int(br), int(bc))
        inside = free[rows, cols]
        if not inside.any():
            continue
        half = 0.5
        jamb_a = (ar + ur * half, ac + uc * half)
        jamb_b = (br - ur * half, bc - uc * half)
        found.append(_Line(rows[inside], cols[inside], jamb_a, jamb_b, (float(r), float(c)), (nr, nc), width))
    # Non-maximum suppression: the narrowest opening wins among close ones.
    found.sort(key=lambda ln: (ln.width, ln.centre))
    kept: list[_Line] = []
    sup = p.suppress_distance / res
    for ln in found:
        if all(math.dist(ln.centre, o.centre) >= sup for o in kept):
            kept.append(ln)
    kept.sort(key=lambda ln: ln.centre)
    return kept


def _border_counts(labels: np.ndarray, state: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Per label, how many of its 4-neighbour steps hit an occupied cell and how many hit unknown."""
    walled = np.zeros(n + 1, dtype=np.int64)
    open_ = np.zeros(n + 1, dtype=np.int64)
    for axis in (0, 1):
        for shift in (1, -1):
            near = np.roll(state, shift, axis=axis)
            lab = labels
            # np.roll wraps around; the map border is a wall-less edge, so drop the wrapped line.
            edge = (slice(None),) * axis + ((0,) if shift == 1 else (-1,))
            near = near.copy()
            near[edge] = FREE
            has = lab > 0
            walled += np.bincount(lab[has & (near == OCCUPIED)], minlength=n + 1)
            open_ += np.bincount(lab[has & (near == UNKNOWN)], minlength=n + 1)
    return walled, open_


def _narrows(cand: np.ndarray, dist_cells: np.ndarray, jambs: np.ndarray, p: SegmentParams, res: float) -> np.ndarray:
    """Cheap first test: the clearance grows on both sides of the candidate, across its critical line.

    In a corridor of constant width every skeleton cell ties as a local
    minimum; this drops them before the exact (and slower) widening test.
    """
    if len(cand) == 0:
        return np.zeros(0, dtype=bool)
    h, w = dist_cells.shape
    r = cand[:, 0].astype(float)
    c = cand[:, 1].astype(float)
    dr = r - jambs[0]
    dc = c - jambs[1]
    norm = np.maximum(np.hypot(dr, dc), 1e-9)
    nr, nc = -dc / norm, dr / norm
    here = dist_cells[cand[:, 0], cand[:, 1]]
    steps = np.arange(1, max(2, int(round(p.widen_reach / res))) + 1)
    ok = np.ones(len(cand), dtype=bool)
    for sign in (1.0, -1.0):
        rr = np.clip(np.rint(r[:, None] + sign * nr[:, None] * steps), 0, h - 1).astype(np.int64)
        cc = np.clip(np.rint(c[:, None] + sign * nc[:, None] * steps), 0, w - 1).astype(np.int64)
        ok &= dist_cells[rr, cc].max(axis=1) > here + 0.5
    return ok


def _wall_mask(free: np.ndarray, p: SegmentParams, res: float) -> np.ndarray:
    """Obstacle cells that belong to a wall: an 8-connected obstacle piece at least ``min_wall_length`` long."""
    from scipy import ndimage

    pieces, n = ndimage.label(~free, structure=np.ones((3, 3), dtype=bool))
    long_enough = np.zeros(n + 1, dtype=bool)
    for i, sl in enumerate(ndimage.find_objects(pieces), start=1):
        if sl is not None:
            extent = max(sl[0].stop - sl[0].start, sl[1].stop - sl[1].start) * res
            long_enough[i] = extent >= p.min_wall_length
    return long_enough[pieces]


def _widens(
    free: np.ndarray,
    centre: tuple[int, int],
    along: tuple[float, float],
    normal: tuple[float, float],
    width_cells: float,
    p: SegmentParams,
    res: float,
) -> bool:
    """Whether the free width parallel to the opening grows to ``widen_ratio`` x on both sides."""
    need = p.widen_ratio * width_cells
    reach = max(2, int(round(p.widen_reach / res)))
    cap = int(math.ceil(need)) + 2
    start = max(2, int(round(0.15 / res)))
    for sign in (1, -1):
        ok = False
        for s in range(start, reach + 1, max(1, reach // 12)):
            qr = centre[0] + sign * normal[0] * s
            qc = centre[1] + sign * normal[1] * s
            if not _is_free(free, qr, qc):
                break
            run = _run(free, qr, qc, along, cap) + _run(free, qr, qc, (-along[0], -along[1]), cap) + 1
            if run >= need:
                ok = True
                break
        if not ok:
            return False
    return True


def _is_free(free: np.ndarray, r: float, c: float) -> bool:
    ri, ci = int(round(r)), int(round(c))
    return 0 <= ri < free.shape[0] and 0 <= ci < free.shape[1] and bool(free[ri, ci])


def _run(free: np.ndarray, r: float, c: float, direction: tuple[float, float], cap: int) -> int:
    """Free cells from ``(r, c)`` along ``direction`` (not counting the start), up to ``cap``."""
    n = 0
    while n < cap and _is_free(free, r + direction[0] * (n + 1), c + direction[1] * (n + 1)):
        n += 1
    return n


def _sides(raw: np.ndarray, line: _Line) -> tuple[int, int] | None:
    """The two region labels on either side of a critical line, or ``None`` if it separates nothing."""
    counts: dict[int, int] = {}
    h, w = raw.shape
    for r, c in zip(line.rows, line.cols):
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            rr, cc = r + dr, c + dc
            if 0 <= rr < h and 0 <= cc < w and raw[rr, cc] > 0:
                counts[int(raw[rr, cc])] = counts.get(int(raw[rr, cc]), 0) + 1
    if len(counts) < 2:
        return None
    top = sorted(counts, key=lambda k: (-counts[k], k))[:2]
    return (min(top), max(top))


def _fill_labels(labels: np.ndarray, free: np.ndarray, p: SegmentParams, res: float) -> np.ndarray:
    """Give free cells the cleaning or the cuts left unlabelled the label of the nearest room cell nearby."""
    missing = free & (labels == 0)
    if not missing.any() or not (labels > 0).any():
        return labels
    unlabelled = labels == 0
    dist = edt(unlabelled)
    reach = max(p.gap_width, 2 * res) / res + 1
    take = missing & (dist <= reach)
    out = labels.copy()
    tr, tc = np.nonzero(take)
    ir, ic = nearest_at(unlabelled, dist, tr, tc)
    out[tr, tc] = labels[ir, ic]
    return out


def _world(grid: OccupancyGrid, r: float, c: float) -> tuple[float, float]:
    """World position of a fractional cell position ``(r, c)`` (cell centres at integers)."""
    x = grid.origin[0] + (c + 0.5) * grid.resolution
    y = grid.origin[1] + (grid.height - r - 0.5) * grid.resolution
    return (round(float(x), 6), round(float(y), 6))


def _deepest(labels: np.ndarray, label: int, box: tuple[slice, slice], grid: OccupancyGrid) -> tuple[float, float]:
    """The cell of region ``label`` farthest from the region's border (first in scan order on ties)."""
    mask = labels[box] == label
    dist = edt(np.pad(mask, 1))[1:-1, 1:-1]
    r, c = np.unravel_index(int(np.argmax(dist)), dist.shape)
    return _world(grid, float(r + box[0].start), float(c + box[1].start))


# --------------------------------------------------------------------------- passage: this module's own method


def _island_mask(grid: OccupancyGrid, free: np.ndarray, p: SegmentParams) -> np.ndarray:
    """Obstacle cells of free-standing pieces: no unknown cell or map edge touches them, and they are short."""
    from scipy import ndimage

    res = float(grid.resolution)
    pieces, n = parts(~free, eight=True)  # each piece is judged on its own
    if n == 0:
        return np.zeros_like(free)
    anchored = np.zeros(n + 1, dtype=bool)
    anchored[np.unique(pieces[grid.state == UNKNOWN])] = True
    edge = np.concatenate([pieces[0], pieces[-1], pieces[:, 0], pieces[:, -1]])
    anchored[np.unique(edge)] = True
    for i, sl in enumerate(ndimage.find_objects(pieces), start=1):
        if sl is not None and not anchored[i]:
            extent = math.hypot(sl[0].stop - sl[0].start, sl[1].stop - sl[1].start) * res
            if extent < 1.0 or extent >= p.island_extent:
                anchored[i] = extent >= p.island_extent
                continue
            # A wall stub between doors is thin; furniture is a solid block.
            inner = edt(np.pad(pieces[sl] == i, 1))
            anchored[i] = 2 * float(inner.max()) * res < p.wall_max_thickness
    anchored[0] = True
    return ~anchored[pieces]


def _free_at(free: np.ndarray, rr: np.ndarray, cc: np.ndarray) -> np.ndarray:
    """``free`` at rounded positions; outside the array counts as obstacle."""
    ri = np.rint(rr).astype(np.int64)
    ci = np.rint(cc).astype(np.int64)
    inside = (ri >= 0) & (ri < free.shape[0]) & (ci >= 0) & (ci < free.shape[1])
    out = np.zeros(ri.shape, dtype=bool)
    out[inside] = free[ri[inside], ci[inside]]
    return out


def _passage_lines(grid: OccupancyGrid, free: np.ndarray, dist_cells: np.ndarray,
                   nearest: Callable[[np.ndarray, np.ndarray], np.ndarray],
                   p: SegmentParams, skeleton: np.ndarray, islands: np.ndarray, inner: np.ndarray) -> list[_Line]:
    """Door lines as the shortest crossings between two jambs, at any angle.

    Every medial-axis cell whose clearance is half a door width proposes the
    crossing through it: from its nearest obstacle cell (jamb *a*) straight
    on to the first obstacle on the far side (jamb *b*). A crossing is a door
    when both jambs are on walls (no free-standing piece) and either

    * both jambs are **wall ends** on the same side of the line: seen from a
      point up to ``end_depth`` into that side, free space reaches
      ``end_reach`` past each jamb along the line (a door in a wall, two
      doors sharing a partition's end, the mouth of a side corridor, a wide
      opening), or
    * the crossing is a **neck** (the free width parallel to it grows to
      ``widen_ratio`` times the opening on both sides within
      ``widen_reach``) and at least one jamb is a wall end (a door hard
      against a perpendicular wall).

    A uniform corridor (no wall end), the elbow of an L (one end, no neck on
    one side) and a gap between furniture and a wall (a neck, but on an
    island or with no end) are no doors. Among crossings closer than
    ``suppress_distance``, or crossing each other, the wall-end pairs win,
    then the narrowest.
    """
    from skimage.draw import line as draw_line

    res = float(grid.resolution)
    lo = p.min_door_width / 2 / res - 1.0
    hi = p.max_door_width / 2 / res + 1.5
    cand = np.argwhere(skeleton & (dist_cells >= max(lo, 1.0)) & (dist_cells <= hi))
    if len(cand) == 0:
        return []
    s = cand.astype(float)
    a = nearest(cand[:, 0], cand[:, 1]).T.astype(float)
    d = s - a
    dn = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)
    u = d / dn[:, None]
    # March from the medial cell, away from jamb a, to the far wall's first boundary cell.
    steps = np.arange(1, int(2 * hi) + 5, dtype=float)
    pr = s[:, 0, None] + u[:, 0, None] * steps
    pc = s[:, 1, None] + u[:, 1, None] * steps
    ri = np.clip(np.rint(pr).astype(np.int64), 0, free.shape[0] - 1)
    ci = np.clip(np.rint(pc).astype(np.int64), 0, free.shape[1] - 1)
    hit = ~free[ri, ci] | (dist_cells[ri, ci] <= 1.0)
    has = hit.any(axis=1)
    first = np.argmax(hit, axis=1)
    k = np.arange(len(cand))
    br, bc = ri[k, first], ci[k, first]
    on_free = free[br, bc]
    near_b = nearest(br, bc)
    b = np.stack([np.where(on_free, near_b[0], br), np.where(on_free, near_b[1], bc)], axis=1).astype(float)
    ab = b - a
    span = np.hypot(ab[:, 0], ab[:, 1])
    width = (span - 1.0) * res
    db = np.hypot(b[:, 0] - s[:, 0], b[:, 1] - s[:, 1])
    # The medial cell sits midway and the crossing is as short as its clearance allows
    # (a slanted line across a corridor is longer than twice the clearance).
    ok = has & (span > 1) & (db <= dn + 2.0) & (width >= p.min_door_width) & (width <= p.max_door_width)
    ai, bi = a.astype(np.int64), b.astype(np.int64)
    ok &= ~islands[ai[:, 0], ai[:, 1]] & ~islands[bi[:, 0], bi[:, 1]]
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return []
    # A jamb is on a wall, not on a block of furniture standing against one:
    # near it, the obstacle is no thicker than a wall (``inner``: depth into walls).
    thin = (_thickness(inner, a[idx], 0.45 / res) * res < p.wall_max_thickness) & \
           (_thickness(inner, b[idx], 0.45 / res) * res < p.wall_max_thickness)
    idx = idx[thin]
    if idx.size == 0:
        return []
    a, b, s, width, span = a[idx], b[idx], s[idx], width[idx], span[idx]
    v = (b - a) / span[:, None]          # along the door line, a -> b
    n = np.stack([-v[:, 1], v[:, 0]], axis=1)  # across it

    depths = np.arange(max(2.0, 0.1 / res), p.end_depth / res + 1e-9, max(1.0, 0.1 / res))
    reach = np.arange(0.0, p.end_reach / res + 2.0)

    def ends(jamb: np.ndarray, outward: np.ndarray, side: float) -> np.ndarray:
        # From the free cell next to the jamb, go `depth` to one side, then
        # look back past the jamb along the line: all free = the wall ended.
        # Returns the least such depth (inf: the wall goes on).
        f = jamb - outward
        qr = f[:, 0, None, None] + side * n[:, 0, None, None] * depths[None, :, None] + outward[:, 0, None, None] * reach
        qc = f[:, 1, None, None] + side * n[:, 1, None, None] * depths[None, :, None] + outward[:, 1, None, None] * reach
        clear = _free_at(free, qr, qc).all(axis=2)
        return np.where(clear.any(axis=1), depths[np.argmax(clear, axis=1)], np.inf)

    tol = p.wall_max_thickness / res + 1.0
    out_steps = np.arange(0.0, p.inline_length / res + 1.0)

    def walled(jamb: np.ndarray, direction: np.ndarray, shifts: np.ndarray | None = None) -> np.ndarray:
        # Obstacle (or a cell beside it) all the way from the jamb along
        # `direction`, on a path through the jamb or shifted across by one of `shifts`.
        shifts = np.zeros(1) if shifts is None else shifts
        side_r = np.array([-direction[:, 1], direction[:, 0]]).T
        rr = (jamb[:, 0, None, None] + side_r[:, 0, None, None] * shifts[None, :, None]
              + direction[:, 0, None, None] * out_steps)
        cc = (jamb[:, 1, None, None] + side_r[:, 1, None, None] * shifts[None, :, None]
              + direction[:, 1, None, None] * out_steps)
        ri_ = np.clip(np.rint(rr).astype(np.int64), 0, free.shape[0] - 1)
        ci_ = np.clip(np.rint(cc).astype(np.int64), 0, free.shape[1] - 1)
        return ((~free[ri_, ci_]) | (dist_cells[ri_, ci_] <= 1.5)).all(axis=2).any(axis=1)

    # The crossing found may lie a little inside a doorway or a branch, off
    # the line of the wall it opens: look for that wall up to 0.3 m across.
    shift = np.arange(-0.3 / res, 0.3 / res + 1e-9)

    depth_a = {side: ends(a, -v, side) for side in (1.0, -1.0)}
    depth_b = {side: ends(b, v, side) for side in (1.0, -1.0)}
    # In line: the jamb's wall runs on outward along the door line (the
    # opening is in that wall). Across: a wall runs through the jamb at a
    # right angle to the line, both ways.
    inline_a, inline_b = walled(a, -v, shift), walled(b, v, shift)
    across_a = walled(a, n) & walled(a, -n)
    across_b = walled(b, n) & walled(b, -n)
    pair = np.zeros(len(idx), dtype=bool)
    for side in (1.0, -1.0):
        da, dbb = depth_a[side], depth_b[side]
        # Both walls end at the same depth: the two jambs of one opening (a
        # door, two doors sharing a partition's end, a branch's mouth). A
        # door farther along the opposite wall ends it deeper: no jamb.
        with np.errstate(invalid="ignore"):
            pair |= np.isfinite(da) & np.isfinite(dbb) & (np.abs(da - dbb) <= tol)
    # ... and one jamb's wall runs on along the line, so that two doors
    # facing each other across a corridor do not make a crossing of it.
    pair &= inline_a | inline_b
    # A door hard against a perpendicular wall: one jamb a wall end seen from
    # both sides with its wall in line, the other jamb on the perpendicular wall.
    both_a = np.isfinite(depth_a[1.0]) & np.isfinite(depth_a[-1.0])
    both_b = np.isfinite(depth_b[1.0]) & np.isfinite(depth_b[-1.0])
    corner = (both_a & inline_a & across_b) | (both_b & inline_b & across_a)
    mid = (a + b) / 2
    accept = pair | corner
    double = pair & inline_a & inline_b
    # Of equally narrow crossings, the one nearest where the walls end: the
    # mouth of a branch, not a line somewhere inside it.
    depth = np.minimum(np.minimum(depth_a[1.0], depth_a[-1.0]), np.inf) + np.minimum(depth_b[1.0], depth_b[-1.0])
    depth = np.where(np.isfinite(depth), depth, 1e9)
    order = sorted(np.flatnonzero(accept),
                   key=lambda i: (not double[i], not pair[i], int(round(float(width[i]) / res)), float(depth[i]),
                                  tuple(s[i])))
    kept = _suppress(order, mid, a, b, v, p.suppress_distance / res, 0.25 / res)
    found = []
    for i in sorted(kept, key=lambda i: tuple(s[i])):
        ar, ac = int(a[i, 0]), int(a[i, 1])
        br_, bc_ = int(b[i, 0]), int(b[i, 1])
        rows, cols = draw_line(ar, ac, br_, bc_)
        inside = free[rows, cols]
        if not inside.any():
            continue
        jamb_a = (a[i, 0] + v[i, 0] * 0.5, a[i, 1] + v[i, 1] * 0.5)
        jamb_b = (b[i, 0] - v[i, 0] * 0.5, b[i, 1] - v[i, 1] * 0.5)
        found.append(_Line(rows[inside], cols[inside], jamb_a, jamb_b, (float(s[i, 0]), float(s[i, 1])),
                           (float(n[i, 0]), float(n[i, 1])), float(width[i])))
    return found


def _suppress(order: list[int], mid: np.ndarray, a: np.ndarray, b: np.ndarray, v: np.ndarray,
              sup: float, share: float) -> list[int]:
    """Keep crossings in ``order`` unless one kept before is too close, crosses it, or shares its jamb at an angle.

    A crossing is dropped when a kept one has its midpoint nearer than
    ``sup`` cells or crosses it, or when the two have jambs within ``share``
    cells and are not in line (|cos| < 0.87): a partition's end is the shared
    jamb of the doors on either side of it, in line with each other; a
    crossing from it at an angle (across the corridor to the wall opposite)
    is no door of its own.

    Each candidate is tested against all kept ones at once. Jambs sit on
    cells and midpoints on half cells, so the squared distances and the
    crossing tests are exact in floating point; only where a distance or a
    cosine falls within rounding of its threshold is the one pair measured
    again the scalar way (``math.dist``, ``@``), so the result is that of the
    pairwise loop.
    """
    n = len(order)
    k_mid = np.empty((n, 2))
    k_a = np.empty((n, 2))
    k_b = np.empty((n, 2))
    k_v = np.empty((n, 2))
    kept: list[int] = []
    m = 0

    def near(d2: np.ndarray, limit: float, scalar) -> np.ndarray:
        d = np.sqrt(d2)
        close = np.abs(d - limit) <= 1e-9 * max(limit, 1.0)
        out = d < limit
        for t in np.flatnonzero(close):
            out[t] = scalar(int(t)) < limit
        return out

    for i in order:
        if m:
            dm2 = (k_mid[:m, 0] - mid[i, 0]) ** 2 + (k_mid[:m, 1] - mid[i, 1]) ** 2
            too_close = near(dm2, sup, lambda t: math.dist(mid[i], mid[kept[t]]))
            if too_close.any() or _crosses_many(a[i], b[i], k_a[:m], k_b[:m]).any():
                continue
            jd2 = np.minimum.reduce([(e[0] - f[:m, 0]) ** 2 + (e[1] - f[:m, 1]) ** 2
                                     for e in (a[i], b[i]) for f in (k_a, k_b)])
            sharing = _share_exact(np.sqrt(jd2) <= share, jd2, share, i, kept, a, b)
            cos = np.abs(v[i, 0] * k_v[:m, 0] + v[i, 1] * k_v[:m, 1])
            angled = cos < 0.87
            for t in np.flatnonzero(np.abs(cos - 0.87) <= 1e-12):
                angled[t] = abs(float(v[i] @ v[kept[t]])) < 0.87
            if (sharing & angled).any():
                continue
        k_mid[m], k_a[m], k_b[m], k_v[m] = mid[i], a[i], b[i], v[i]
        kept.append(i)
        m += 1
    return kept


def _share_exact(sharing: np.ndarray, jd2: np.ndarray, share: float, i: int, kept: list[int],
                 a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``sharing`` with the pairs whose jamb distance lies within rounding of ``share`` measured with ``math.dist``."""
    d = np.sqrt(jd2)
    for t in np.flatnonzero(np.abs(d - share) <= 1e-9 * max(share, 1.0)):
        j = kept[int(t)]
        sharing[t] = min(math.dist(e, f) for e in (a[i], b[i]) for f in (a[j], b[j])) <= share
    return sharing


def _crosses_many(p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Whether segment p1-p2 crosses each segment q1-q2 (rows); touching ends do not count."""
    def orient(a0, a1, b0, b1, c0, c1):
        return (b0 - a0) * (c1 - a1) - (b1 - a1) * (c0 - a0)

    d1 = orient(q1[:, 0], q1[:, 1], q2[:, 0], q2[:, 1], p1[0], p1[1])
    d2 = orient(q1[:, 0], q1[:, 1], q2[:, 0], q2[:, 1], p2[0], p2[1])
    d3 = orient(p1[0], p1[1], p2[0], p2[1], q1[:, 0], q1[:, 1])
    d4 = orient(p1[0], p1[1], p2[0], p2[1], q2[:, 0], q2[:, 1])
    return (d1 * d2 < 0) & (d3 * d4 < 0)


# --------------------------------------------------------------------------- the survey's methods


def _from_labels(grid: OccupancyGrid, free: np.ndarray, p: SegmentParams) -> Segmentation:
    """Run one of the survey's label methods, then take doors as the region boundaries' crossings."""
    from scipy import ndimage

    from tsm_kg.topology import segment_survey as survey

    res = float(grid.resolution)
    limits = dict(min_area=p.min_room_area, max_area=p.max_room_area)
    if p.method == "morphological":
        raw = survey.morphological(free, res, **limits)
    elif p.method == "distance":
        raw = survey.distance(free, res, **limits)
    else:
        raw = survey.voronoi(free, res, min_area=p.min_room_area, neighbourhood=p.critical_radius * 3,
                             max_door_width=p.max_door_width)
    grid_free = grid.state == FREE
    labels = _fill_labels(raw, grid_free, p, res)
    labels[~grid_free] = 0
    labels = survey.renumber(labels)
    openings = [Opening(_world(grid, *ja), _world(grid, *jb), (u, v), round(w * res, 6))
                for ja, jb, (u, v), w in survey.boundary_doors(labels, grid_free)]
    if p.merge_through_gaps:
        labels, openings = _merge_through_gaps(labels, openings, grid)
    openings.sort(key=lambda o: (o.regions, o.a, o.b))
    n_rooms = int(labels.max())
    boxes = ndimage.find_objects(labels, max_label=n_rooms)
    positions = tuple(_deepest(labels, i, boxes[i - 1], grid) for i in range(1, n_rooms + 1))
    return Segmentation(labels, tuple(openings), positions)


def _necks(free: np.ndarray, mid: np.ndarray, v: np.ndarray, n: np.ndarray, need: np.ndarray,
           p: SegmentParams, res: float) -> np.ndarray:
    """Whether the free width parallel to each line (direction ``v``) reaches ``need`` cells on both sides."""
    cap = int(math.ceil(need.max())) + 2
    along = np.arange(1, cap + 1, dtype=float)
    offsets = np.arange(max(2.0, 0.15 / res), p.widen_reach / res + 1e-9, max(1.0, p.widen_reach / res / 10))
    out = np.ones(len(mid), dtype=bool)
    for side in (1.0, -1.0):
        grows = np.zeros(len(mid), dtype=bool)
        for off in offsets:
            qr = mid[:, 0] + side * n[:, 0] * off
            qc = mid[:, 1] + side * n[:, 1] * off
            run = np.ones(len(mid))
            for sign in (1.0, -1.0):
                blocked = ~_free_at(free, qr[:, None] + sign * v[:, 0, None] * along,
                                    qc[:, None] + sign * v[:, 1, None] * along)
                run += np.where(blocked.any(axis=1), np.argmax(blocked, axis=1), cap)
            grows |= _free_at(free, qr, qc) & (run >= need)
        out &= grows
    return out


def _thickness(inner: np.ndarray, points: np.ndarray, radius: float) -> np.ndarray:
    """Twice the largest obstacle depth (``inner``: distance to free space) within ``radius`` cells of each point."""
    step = max(1.0, radius / 8)
    g = np.arange(-radius, radius + 1e-9, step)
    dr, dc = np.meshgrid(g, g, indexing="ij")
    keep = dr ** 2 + dc ** 2 <= radius ** 2
    dr, dc = dr[keep], dc[keep]
    rr = np.clip(np.rint(points[:, 0, None] + dr).astype(np.int64), 0, inner.shape[0] - 1)
    cc = np.clip(np.rint(points[:, 1, None] + dc).astype(np.int64), 0, inner.shape[1] - 1)
    return 2 * inner[rr, cc].max(axis=1)

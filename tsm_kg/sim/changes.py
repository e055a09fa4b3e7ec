"""A house's second visit: a seeded set of changes, rendered again, with the truth of every change.

:func:`second_visit` changes a :class:`~tsm_kg.sim.house.House` as a day
in a home would: ``moved`` pieces (``across`` of them into another room),
``removed`` pieces taken away and ``added`` new ones. Only *leaf* pieces
change (nothing stands on them), low enough not to block the camera (at
most 1.2 m tall, its top at most 1.1 m, no side over 1 m). The pieces that change have labels of
their own among the changes (no two moved or removed chairs, no added cup
beside a moved one): the renderer gives every piece of a label the same
colour and the same shape, so which of two identical chairs moved and
which was taken away could not be told from any recording, and a truth
that says so could not be scored. A piece that stood on another goes onto
the top of a support (a table, a counter, a desk...), a floor piece onto
free floor: clear of the walls, of the other pieces, of the doors and of
the room's node (where the exploring robot turns on the spot), and never
in a room narrower than 2.5 m (a corridor), whose floor the robot needs. A piece
that moves within its room lands at least ``min_move`` metres from where it
was. The same house and seed give the same changes.

:func:`write_second_visit` films the changed house as the first visit was
filmed (:func:`tsm_kg.sim.render.render_house` per room, and
:func:`tsm_kg.sim.explore.explore_house`), every timestamp ``offset``
seconds later (a day, by default), and writes the ground truth:
``truth.json`` of the changed house (docs/sim.md) and ``changes.json``::

    {"offset": 86400.0,
     "objects": [{"id": "cup_2", "label": "cup", "status": "moved",
                  "before": {"room": "room_2", "center": [x, y, z]},
                  "after": {"room": "room_3", "center": [x, y, z]}}, ...]}

with ``status`` one of ``stayed``, ``moved``, ``added`` (``before`` is
null) and ``removed`` (``after`` is null), for every piece of either
visit. :func:`tsm_kg.evaluate_changes.evaluate_changes` scores an
updated build against it.

Examples
--------
>>> from tsm_kg.sim.layouts import demo_house
>>> house, changes = second_visit(demo_house(), seed=0)
>>> sorted(c.status for c in changes if c.status != "stayed")
['added', 'added', 'added', 'moved', 'moved', 'moved', 'moved', 'moved', 'removed', 'removed', 'removed']
>>> sum(1 for c in changes if c.status == "moved" and c.before[0] != c.after[0])
2
>>> second_visit(demo_house(), seed=0)[1] == changes
True
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tsm_kg.errors import FormatError
from tsm_kg.sim.house import Furniture, House, Rect, free_rects

__all__ = ["DAY", "TrueChange", "second_visit", "changes_dict", "write_second_visit", "write_visit", "demo_second_visit",
           "CHANGES_VERSION", "SUPPORTS", "ADDABLE"]

#: Bump when the changes or files a given house, seed and settings produce change.
CHANGES_VERSION = "3"

#: Seconds from the first visit to the second.
DAY = 86400.0

#: Labels whose tops take small pieces.
SUPPORTS = frozenset({"table", "counter", "coffee_table", "desk", "nightstand", "cabinet", "tv_stand", "dresser",
                      "kitchen_cabinet", "bench", "shelf"})

#: What a second visit may bring: label, size (x, y, z), whether it stands on a support.
ADDABLE = (
    ("backpack", (0.35, 0.25, 0.45), False),
    ("box", (0.45, 0.35, 0.3), False),
    ("basket", (0.35, 0.35, 0.3), False),
    ("bottle", (0.08, 0.08, 0.25), True),
    ("plant", (0.4, 0.4, 1.0), False),
    ("bag", (0.3, 0.15, 0.25), True),
)

_MARGIN_WALL = 0.45
_MARGIN_PIECE = 0.35
_MARGIN_DOOR = 1.0
_MARGIN_NODE = 0.9
_MIN_FLOOR_SIDE = 2.5


@dataclass(frozen=True)
class TrueChange:
    """What happened to one piece between the visits: ``before`` / ``after`` are ``(room, centre)`` or ``None``."""

    id: str
    label: str
    status: str
    before: tuple[str, tuple[float, float, float]] | None
    after: tuple[str, tuple[float, float, float]] | None

    def to_json(self) -> dict:
        def place(p):
            return None if p is None else {"room": p[0], "center": [round(v, 6) for v in p[1]]}

        return {"id": self.id, "label": self.label, "status": self.status, "before": place(self.before),
                "after": place(self.after)}


def _is_leaf(house: House, piece: Furniture) -> bool:
    return not any(f.on == piece.id for f in house.furniture)


def _movable(house: House, piece: Furniture) -> bool:
    # its top well below the camera's eye (1.3-1.45 m, looking down): a piece on a tall shelf is barely seen at all
    return (_is_leaf(house, piece) and piece.size[2] <= 1.2 and piece.top <= 1.1 and max(piece.size[:2]) <= 1.0
            and not piece.yaw)


class _Placer:
    """Free spots for a box of a given size on a support's top or on a room's floor."""

    def __init__(self, house: House, pieces: list[Furniture], rng: np.random.Generator) -> None:
        self.house = house
        self.pieces = pieces
        self.rng = rng

    def _clear(self, rect: Rect, level: str | None, room: str, ignore: str | None, margin: float) -> bool:
        """Whether ``rect`` keeps ``margin`` from every other piece standing on ``level`` (a piece id, None: floor)."""
        for f in self.pieces:
            if f.id == ignore or f.room != room or f.on != level:
                continue
            if rect.overlaps(f.footprint) or rect.gap(f.footprint) < margin:
                return False
        return True

    def on_support(self, room: str, size: tuple[float, float, float], ignore: str | None,
                   avoid: tuple[float, float, float] | None, min_move: float) -> tuple[str, tuple[float, float, float]] | None:
        supports = [f for f in self.pieces if f.room == room and f.label in SUPPORTS and f.top <= 1.25 and f.id != ignore
                    and f.size[0] >= size[0] + 0.1 and f.size[1] >= size[1] + 0.1 and not f.yaw]
        for _ in range(200):
            if not supports:
                return None
            s = supports[int(self.rng.integers(len(supports)))]
            fp = s.footprint
            x = self.rng.uniform(fp.x0 + size[0] / 2 + 0.03, fp.x1 - size[0] / 2 - 0.03)
            y = self.rng.uniform(fp.y0 + size[1] / 2 + 0.03, fp.y1 - size[1] / 2 - 0.03)
            rect = Rect(x - size[0] / 2, y - size[1] / 2, x + size[0] / 2, y + size[1] / 2)
            if not self._clear(rect, s.id, room, ignore, 0.05):
                continue
            centre = (round(x, 3), round(y, 3), round(s.top + size[2] / 2, 6))
            if avoid is not None and math.dist(centre[:2], avoid[:2]) < min_move:
                continue
            return s.id, centre
        return None

    def on_floor(self, room: str, size: tuple[float, float, float], ignore: str | None,
                 avoid: tuple[float, float, float] | None, min_move: float) -> tuple[float, float, float] | None:
        house = self.house
        r = house.room(room)
        # a room narrower than this (a corridor) keeps its floor free: a piece there could block the robot's way
        rects = [q for q in free_rects(house, r) if min(q.width, q.height) >= _MIN_FLOOR_SIDE]
        if not rects:
            return None
        doors = [d.position for d in house.doors_of(room)]
        for _ in range(400):
            q = rects[int(self.rng.integers(len(rects)))]
            lo_x, hi_x = q.x0 + _MARGIN_WALL + size[0] / 2, q.x1 - _MARGIN_WALL - size[0] / 2
            lo_y, hi_y = q.y0 + _MARGIN_WALL + size[1] / 2, q.y1 - _MARGIN_WALL - size[1] / 2
            if lo_x >= hi_x or lo_y >= hi_y:
                continue
            x, y = self.rng.uniform(lo_x, hi_x), self.rng.uniform(lo_y, hi_y)
            rect = Rect(x - size[0] / 2, y - size[1] / 2, x + size[0] / 2, y + size[1] / 2)
            if any(math.dist((x, y), d) < _MARGIN_DOOR + max(size[:2]) / 2 for d in doors):
                continue
            if math.dist((x, y), r.position) < _MARGIN_NODE + max(size[:2]) / 2:
                continue
            if avoid is not None and math.dist((x, y), avoid[:2]) < min_move:
                continue
            if not self._clear(rect, None, room, ignore, _MARGIN_PIECE):
                continue
            return (round(x, 3), round(y, 3), round(size[2] / 2, 6))
        return None


def second_visit(house: House, *, seed: int = 0, moved: int = 5, across: int = 2, removed: int = 3, added: int = 3,
                 min_move: float = 1.0) -> tuple[House, list[TrueChange]]:
    """The house on its second visit and the truth of every piece (see the module notes).

    Raises
    ------
    FormatError
        The house has too few movable pieces, or no free spot for a change.
    """
    rng = np.random.default_rng(seed)
    if across > moved:
        raise FormatError(f"across ({across}) cannot exceed moved ({moved})")
    candidates = [c for c in sorted((f for f in house.furniture if _movable(house, f)), key=lambda f: f.id)]
    order = [candidates[i] for i in rng.permutation(len(candidates))]
    pieces = list(house.furniture)
    placer = _Placer(house, pieces, rng)
    changes: dict[str, TrueChange] = {}
    room_ids = [r.id for r in house.rooms]
    used: set[str] = set()

    def move(piece: Furniture, other_room: bool) -> bool:
        for _attempt in range(50):
            room = piece.room
            if other_room:
                room = room_ids[int(rng.integers(len(room_ids)))]
                if room == piece.room:
                    continue
            avoid = piece.centre if room == piece.room else None
            if piece.on is not None:
                spot = placer.on_support(room, piece.size, piece.id, avoid, min_move)
                if spot is None:
                    continue
                support, centre = spot
            else:
                support, centre = None, placer.on_floor(room, piece.size, piece.id, avoid, min_move)
                if centre is None:
                    continue
            pieces[[f.id for f in pieces].index(piece.id)] = Furniture(piece.id, piece.label, room, centre, piece.size,
                                                                      support, piece.yaw)
            changes[piece.id] = TrueChange(piece.id, piece.label, "moved", (piece.room, piece.centre), (room, centre))
            return True
        return False

    n_moved = 0
    for piece in order:  # a piece with no free spot to go to is passed over for the next
        if n_moved < moved and piece.label not in used and move(piece, n_moved < across):
            used.add(piece.label)
            n_moved += 1
    # what is removed must still carry nothing (a moved piece may have been put on it)
    to_remove = [p for p in order if p.label not in used and p.id not in changes
                 and not any(f.on == p.id for f in pieces)]
    picked_remove: list[Furniture] = []
    for piece in to_remove:
        if len(picked_remove) < removed and piece.label not in {p.label for p in picked_remove}:
            picked_remove.append(piece)
    if n_moved < moved or len(picked_remove) < removed:
        raise FormatError(f"house {house.name} has too few movable pieces of distinct labels with room to move: "
                          f"{n_moved} moved of {moved}, {len(picked_remove)} removed of {removed}")
    used |= {p.label for p in picked_remove}
    pieces[:] = [f for f in pieces if f.id not in {p.id for p in picked_remove}]
    to_remove = picked_remove
    picked = [p for p in house.furniture if p.label in used]
    for piece in to_remove:
        changes[piece.id] = TrueChange(piece.id, piece.label, "removed", (piece.room, piece.centre), None)
    counts: dict[str, int] = {}
    for f in house.furniture:
        counts[f.label] = counts.get(f.label, 0) + 1
    changed_labels = {p.label for p in picked}
    addable = [a for a in ADDABLE if a[0] not in changed_labels]
    if len(addable) < added:
        raise FormatError(f"only {len(addable)} kinds of piece can be added; {added} are needed")
    kinds = [addable[i] for i in rng.choice(len(addable), size=added, replace=False)]
    for label, size, on_top in kinds:
        for _attempt in range(50):
            room = room_ids[int(rng.integers(len(room_ids)))]
            if on_top:
                spot = placer.on_support(room, size, None, None, 0.0)
                if spot is None:
                    continue
                support, centre = spot
            else:
                support, centre = None, placer.on_floor(room, size, None, None, 0.0)
                if centre is None:
                    continue
            counts[label] = counts.get(label, 0) + 1
            fid = f"{label}_{counts[label]}"
            pieces.append(Furniture(fid, label, room, centre, size, support))
            changes[fid] = TrueChange(fid, label, "added", None, (room, centre))
            break
        else:
            raise FormatError(f"no free spot to add a {label}")
    for f in house.furniture:
        if f.id not in changes:
            changes[f.id] = TrueChange(f.id, f.label, "stayed", (f.room, f.centre), (f.room, f.centre))
    changed = House(house.name, house.rooms, house.doors, tuple(pieces), house.wall_height, house.interior_wall,
                    house.exterior_wall, house.resolution, house.margin)
    return changed, [changes[k] for k in sorted(changes)]


def changes_dict(changes: list[TrueChange], offset: float) -> dict:
    """The content of ``changes.json``."""
    return {"offset": offset, "objects": [c.to_json() for c in changes]}


def _shift_timestamps(folder: Path, offset: float) -> None:
    """Add ``offset`` seconds to a ScanNet folder's ``timestamps.txt``."""
    from tsm_kg.io.scannet import read_timestamps

    path = folder / "timestamps.txt"
    values = read_timestamps(path)
    path.write_text("".join(f"{t + offset!r}\n" for t in values), encoding="utf-8")


def write_second_visit(house: House, out_dir: str | os.PathLike[str], *, seed: int = 0, offset: float = DAY,
                       n_frames: int = 48, size: tuple[int, int] = (160, 120), render_seed: int = 0,
                       explore_settings=None, rooms: bool = True, exploration: bool = True,
                       progress: bool = False) -> list[TrueChange]:
    """Film ``house``'s second visit into ``out_dir`` (replaced atomically).

    ``out_dir`` receives ``scans/<room>/`` (one sequence per room, as
    :func:`~tsm_kg.sim.render.render_house` with ``n_frames``, ``size`` and
    ``render_seed``), ``explore/`` (video, log and truth, as
    :func:`~tsm_kg.sim.explore.explore_house`), ``truth.json`` and
    ``changes.json``; every timestamp is ``offset`` seconds later than the
    renderer's own. Returns the changes.
    """
    changed, changes = second_visit(house, seed=seed)
    write_visit(changed, changes, out_dir, offset=offset, n_frames=n_frames, size=size, render_seed=render_seed,
                explore_settings=explore_settings, rooms=rooms, exploration=exploration, progress=progress)
    return changes


def write_visit(changed: House, changes: list[TrueChange], out_dir: str | os.PathLike[str], *, offset: float = DAY,
                n_frames: int = 48, size: tuple[int, int] = (160, 120), render_seed: int = 0, explore_settings=None,
                rooms: bool = True, exploration: bool = True, progress: bool = False) -> None:
    """Film an already changed house with the truth of its changes (the work of :func:`write_second_visit`)."""
    from tsm_kg.io import explog
    from tsm_kg.io.atomic import atomic_dir
    from tsm_kg.sim.explore import ExploreSettings, explore_house
    from tsm_kg.sim.render import render_house
    from tsm_kg.sim.write import truth_json

    with atomic_dir(out_dir) as tmp:
        if rooms:
            render_house(changed, tmp / "scans", n_frames=n_frames, size=size, seed=render_seed, progress=progress)
            for r in changed.rooms:
                _shift_timestamps(tmp / "scans" / r.id, offset)
        if exploration:
            explore_house(changed, tmp / "explore", explore_settings or ExploreSettings())
            _shift_timestamps(tmp / "explore" / "video", offset)
            log = explog.read(tmp / "explore" / "trajectory.csv")
            explog.write(explog.ExplorationLog(tuple(t + offset for t in log.t), log.x, log.y, log.yaw),
                         tmp / "explore" / "trajectory.csv")
        (tmp / "truth.json").write_text(truth_json(changed), encoding="utf-8")
        (tmp / "changes.json").write_text(json.dumps(changes_dict(changes, offset), indent=1) + "\n", encoding="utf-8")


#: File names of the second visit's build configurations, in the cache root.
VISIT2_CONFIGS = {"rooms": "demo_house_visit2_rooms.yaml", "exploration": "demo_house_visit2_exploration.yaml"}


def demo_second_visit(cache: str | os.PathLike[str] | None = None, *, seed: int = 0, progress: bool = False
                      ) -> dict[str, Path]:
    """The demo house's second visit in ``<cache>/demo_house_visit2/`` (reused while current), and its configs.

    Returns the paths of the two build configurations (``"rooms"``,
    ``"exploration"``, beside the first visit's in the cache root),
    ``"changes"`` (``changes.json``) and ``"truth"`` (the second visit's
    ``truth.json``). The first visit's inputs are made too
    (:func:`tsm_kg.sim.explore.write_demo_configs`): the configs share its
    topology.
    """
    from tsm_kg.io.atomic import atomic_write
    from tsm_kg.sim.demo import default_cache, demo_house
    from tsm_kg.sim.explore import EXPLORE_VERSION, ExploreSettings, write_demo_configs
    from tsm_kg.sim.render import RENDER_VERSION

    root = Path(cache) if cache is not None else default_cache()
    first = write_demo_configs(root, progress=progress)
    house = demo_house()
    settings = ExploreSettings()
    folder = root / "demo_house_visit2"
    key = hashlib.sha256(repr((CHANGES_VERSION, RENDER_VERSION, EXPLORE_VERSION, repr(house), seed,
                               repr(settings))).encode()).hexdigest()
    stamp = folder / "visit_key.txt"
    if not (stamp.is_file() and stamp.read_text(encoding="utf-8").strip() == key):
        write_second_visit(house, folder, seed=seed, explore_settings=settings, progress=progress)
        atomic_write(stamp, key + "\n")
    topology = next(line for line in first["rooms"].read_text(encoding="utf-8").splitlines()
                    if line.startswith("topology:"))
    rooms = "\n".join(f"  {r.id}: demo_house_visit2/scans/{r.id}" for r in house.rooms)
    texts = {
        "rooms": f"# the demo house a day later, one rendered sequence per room\nname: demo_house\n{topology}\n"
                 f"rooms:\n{rooms}\ndetector: scannet-labels\n",
        "exploration": f"# the demo house a day later, one exploration video split by its log\nname: demo_house\n"
                       f"{topology}\nexploration:\n  video: demo_house_visit2/explore/video\n"
                       f"  log: demo_house_visit2/explore/trajectory.csv\n  robot_speed: {settings.speed}\n"
                       f"  log_interval: {settings.log_interval}\n  fps: {settings.fps}\ndetector: scannet-labels\n",
    }
    out = {}
    for mode, text in texts.items():
        path = root / VISIT2_CONFIGS[mode]
        if not path.is_file() or path.read_text(encoding="utf-8") != text:
            atomic_write(path, text)
        out[mode] = path
    out["changes"] = folder / "changes.json"
    out["truth"] = folder / "truth.json"
    return out

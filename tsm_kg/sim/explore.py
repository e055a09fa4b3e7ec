"""An exploration drive through a synthetic house, filmed as ONE ScanNet-layout video with its log.

The paper's robot explores the whole house once, filming as it goes and
logging its position every *n* seconds (III-D); the video is then split by
room with the doors' point groups. :func:`explore_house` makes that input
for a :class:`~tsm_kg.sim.house.House`:

``<out>/video/``
    the video in ScanNet's export layout (FORMATS.md 4): colour, depth,
    ``label-filt``, ``instance-filt`` (instance ids unique house-wide),
    ``labels.tsv``, poses **in the map frame** (no ``align.txt``),
    ``timestamps.txt`` (``i / fps``);
``<out>/trajectory.csv``
    the exploration log (FORMATS.md 3): ``t,x,y,yaw`` every ``log_interval`` s;
``<out>/exploration_truth.json``
    the true room of every frame (and its pose), see :class:`ExploreTruth`.

The drive
    A depth-first tour of the rooms from ``start`` by their doors: into
    each room through a door, to a view point near the room node, a full
    turn on the spot (so every wall and piece is seen; with ``look="loop"``
    instead once round the room on the largest ellipse about its centre
    that clears the furniture, facing the centre, so that pieces are seen
    from all sides), and on to the next room -- back through the door it came by when a branch of the house is
    done, so doors are passed twice. Between way points the robot follows
    grid shortest paths around walls and furniture (clearance
    ``clearance``), drives straight at ``speed`` and turns on the spot
    (never faster than ``turn_rate``) where its path bends. Two hard cases
    of splitting are built in: at the first door of the tour it *lingers*
    in the doorway, stepping to and fro across the door line, and at the
    second it *turns back* in the doorway before going through.

The camera
    looks along the robot's heading from ``eye`` metres, tilted down by
    ``pitch`` degrees. A frame is rendered with the room the camera is in
    and, through each of its open doorways, the room behind it with its
    furniture (``open_doors``, the default), as a real drive sees them: the
    video of a corridor shows the beds of the bedrooms along it, and the
    build must file those under their own rooms. While the camera is inside
    a wall's opening it sees both rooms. With ``open_doors=False`` every
    frame shows only the furniture of the room the camera is in. A few
    frames are blurred and a couple lose their pose (written as ``-inf``),
    and ``appearance`` sets the look of the frames, as in :mod:`tsm_kg.sim.render`.

:func:`explore_demo_house` films the demo house into the cache (reused
while current) and :func:`write_demo_configs` writes the two build
configurations of the demo, one per mode of FORMATS.md 5.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from tsm_kg.errors import FormatError
from tsm_kg.io.atomic import atomic_dir, atomic_write
from tsm_kg.sim.appearance import Look
from tsm_kg.sim.house import House, HouseDoor, Rect

__all__ = [
    "EXPLORE_VERSION",
    "ExploreSettings",
    "ExploreTruth",
    "plan_tour",
    "explore_house",
    "explore_demo_house",
    "write_demo_configs",
    "read_explore_truth",
]

#: Bump when the files a given house and settings produce change.
EXPLORE_VERSION = "4"

_TRUTH_FILE = "exploration_truth.json"
_KEY_FILE = "explore_key.txt"


@dataclass(frozen=True)
class ExploreSettings:
    """How the robot drives and films (the defaults keep the demo house to a few hundred small frames)."""

    speed: float = 0.4  #: m/s while driving (the config's robot_speed)
    turn_rate: float = 60.0  #: degrees per second while turning on the spot
    fps: float = 3.0  #: video frames per second (3: at the turn rate, 20 degrees a frame, each piece is seen twice)
    log_interval: float = 1.0  #: seconds between logged positions (the config's log_interval)
    size: tuple[int, int] = (128, 96)  #: colour resolution (W, H); depth is half of it
    eye: float = 1.3  #: camera height, m
    pitch: float = -15.0  #: camera tilt, degrees (negative looks down)
    clearance: float = 0.3  #: m kept from walls and furniture
    spin: bool = True  #: look round every room (see ``look``)
    look: str = "spin"  #: "spin": a turn on the spot; "loop": once round the room facing its centre
    loop_speed: float = 1.0  #: speed on the loop, as a fraction of ``speed``
    hard_cases: bool = True  #: linger in the first doorway, turn back in the second
    start: str | None = None  #: first room (default: the house's first)
    seed: int = 0  #: which frames are blurred or lose their pose
    n_blurred: int | None = None  #: default: one frame in 20
    n_no_pose: int = 2
    open_doors: bool = True  #: see through doorways into the next room (as a real drive does)
    appearance: Look = Look()  #: appearance style, blur and sensor noise (:class:`tsm_kg.sim.appearance.Look`)


@dataclass(frozen=True)
class ExploreTruth:
    """Ground truth of an exploration video (``exploration_truth.json``).

    ``frame_rooms`` holds the true room of every frame (by its camera
    position on the plan), ``positions``/``yaws`` the camera's map-frame
    pose per frame, ``tour`` the rooms in the order visited and ``doors``
    the doors passed, in order.
    """

    fps: float
    speed: float
    log_interval: float
    n_frames: int
    frame_rooms: tuple[str, ...]
    positions: tuple[tuple[float, float], ...]
    yaws: tuple[float, ...]
    tour: tuple[str, ...]
    doors: tuple[str, ...]
    blurred: tuple[int, ...]
    no_pose: tuple[int, ...]
    linger: tuple[float, float] | None
    turn_back: tuple[float, float] | None
    instances: dict[str, int]

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=1)

    @staticmethod
    def from_json(text: str) -> ExploreTruth:
        d = json.loads(text)
        for key in ("frame_rooms", "tour", "doors", "blurred", "no_pose", "yaws"):
            d[key] = tuple(d[key])
        d["positions"] = tuple(tuple(p) for p in d["positions"])
        for key in ("linger", "turn_back"):
            d[key] = tuple(d[key]) if d[key] is not None else None
        return ExploreTruth(**d)


def read_explore_truth(folder: str | os.PathLike[str]) -> ExploreTruth:
    """The :class:`ExploreTruth` of an exploration folder written by :func:`explore_house`."""
    return ExploreTruth.from_json((Path(folder) / _TRUTH_FILE).read_text(encoding="utf-8"))


# --------------------------------------------------------------------------- planning


class _Planner:
    """Grid shortest paths around walls and furniture, kept ``clearance`` away from both."""

    def __init__(self, house: House, clearance: float) -> None:
        from scipy import ndimage

        from tsm_kg.sim.house import rasterise
        from tsm_kg.model.grid import FREE

        grid = rasterise(house)
        self.grid = grid
        free = grid.state == FREE
        res = grid.resolution
        xs, ys = self._centres()
        for f in house.furniture:
            c = f.footprint if not f.yaw else _rotated_bounds(f)
            inside = (xs[None, :] > c.x0) & (xs[None, :] < c.x1) & (ys[:, None] > c.y0) & (ys[:, None] < c.y1)
            free &= ~inside
        self.clear = ndimage.distance_transform_edt(free) * res
        self.ok = self.clear > clearance
        # prefer the middle of the free space: cost grows near obstacles
        self.cost = np.where(self.ok, 1.0 + 0.5 / np.maximum(self.clear, res), np.inf)

    def _centres(self) -> tuple[np.ndarray, np.ndarray]:
        g = self.grid
        h, w = g.state.shape
        xs = g.origin[0] + (np.arange(w) + 0.5) * g.resolution
        ys = g.origin[1] + (h - np.arange(h) - 0.5) * g.resolution
        return xs, ys

    def cell(self, p: tuple[float, float]) -> tuple[int, int]:
        g = self.grid
        h = g.state.shape[0]
        c = int(math.floor((p[0] - g.origin[0]) / g.resolution))
        r = h - 1 - int(math.floor((p[1] - g.origin[1]) / g.resolution))
        return r, c

    def point(self, rc: tuple[int, int]) -> tuple[float, float]:
        g = self.grid
        h = g.state.shape[0]
        return (g.origin[0] + (rc[1] + 0.5) * g.resolution, g.origin[1] + (h - rc[0] - 0.5) * g.resolution)

    def free_at(self, p: tuple[float, float]) -> bool:
        r, c = self.cell(p)
        return 0 <= r < self.ok.shape[0] and 0 <= c < self.ok.shape[1] and bool(self.ok[r, c])

    def visible(self, p: tuple[float, float], q: tuple[float, float]) -> bool:
        n = max(2, int(math.dist(p, q) / (self.grid.resolution / 2)) + 1)
        return all(self.free_at((p[0] + (q[0] - p[0]) * s, p[1] + (q[1] - p[1]) * s)) for s in np.linspace(0, 1, n))

    def path(self, p: tuple[float, float], q: tuple[float, float]) -> list[tuple[float, float]]:
        """Way points from ``p`` to ``q`` (both included): a grid shortest path, pulled straight."""
        from skimage.graph import route_through_array

        for name, x in (("start", p), ("goal", q)):
            if not self.free_at(x):
                raise FormatError(f"exploration way point {name} {[round(v, 2) for v in x]} is too close to a wall "
                                  f"or furniture")
        if self.visible(p, q):
            return [p, q]
        cells, _ = route_through_array(self.cost, self.cell(p), self.cell(q), fully_connected=True, geometric=True)
        pts = [p] + [self.point(tuple(rc)) for rc in cells[1:-1]] + [q]
        # string pulling: from each kept point jump to the farthest point still in sight
        out = [pts[0]]
        i = 0
        while i < len(pts) - 1:
            j = len(pts) - 1
            while j > i + 1 and not self.visible(pts[i], pts[j]):
                j -= 1
            out.append(pts[j])
            i = j
        return out


def _rotated_bounds(f) -> Rect:
    cx, cy, _ = f.centre
    sx, sy, _ = f.size
    c, s = abs(math.cos(f.yaw)), abs(math.sin(f.yaw))
    hx, hy = (sx * c + sy * s) / 2, (sx * s + sy * c) / 2
    return Rect(cx - hx, cy - hy, cx + hx, cy + hy)


def _normal_into(door: HouseDoor, house: House, room_id: str) -> np.ndarray:
    """Unit normal of the door line pointing into ``room_id``."""
    n = np.array([1.0, 0.0]) if door.vertical else np.array([0.0, 1.0])
    m = np.asarray(door.position)
    probe = m + 0.3 * n
    return n if house.room(room_id).contains(*probe) else -n


def _view_point(house: House, planner: _Planner, room_id: str) -> tuple[float, float]:
    """A free point for the turn on the spot: the room node, or the free cell nearest it with most room around."""
    room = house.room(room_id)
    p = tuple(room.position)
    if planner.free_at(p) and planner.clear[planner.cell(p)] > 0.6:
        return p
    xs, ys = planner._centres()
    inside = np.zeros(planner.ok.shape, bool)
    for r in room.rects:
        inside |= (xs[None, :] > r.x0) & (xs[None, :] < r.x1) & (ys[:, None] > r.y0) & (ys[:, None] < r.y1)
    score = np.where(inside & planner.ok, planner.clear, -np.inf)
    d = np.hypot(xs[None, :] - p[0], ys[:, None] - p[1])
    score = np.where(np.isfinite(score), np.minimum(score, 0.8) - 0.1 * d, -np.inf)
    r, c = np.unravel_index(int(np.argmax(score)), score.shape)
    if not np.isfinite(score[r, c]):
        raise FormatError(f"room {room_id} has no free spot for the exploring robot")
    return planner.point((int(r), int(c)))


def _loop_points(house: House, planner: _Planner, room_id: str, start: tuple[float, float]):
    """Twelve points of the largest ellipse round the room's centre that the robot can drive, from ``start``'s side.

    Returns ``(centre, points)`` or ``None`` when no ellipse of at least a
    tenth of the room's size fits between the walls and the furniture.
    """
    r = max(house.room(room_id).rects, key=lambda q: q.area)
    cx, cy = r.centre
    phase0 = math.atan2(start[1] - cy, start[0] - cx)
    for scale in np.linspace(0.34, 0.1, 13):
        phases = phase0 + 2 * math.pi * np.arange(12) / 12
        pts = [(cx + scale * r.width * math.cos(f), cy + scale * r.height * math.sin(f)) for f in phases]
        if all(planner.free_at(p) for p in pts) and all(
            planner.visible(pts[k], pts[(k + 1) % 12]) for k in range(12)
        ):
            return (cx, cy), pts
    return None


def plan_tour(house: House, start: str | None = None) -> tuple[list[str], list[tuple[str, str, str]]]:
    """The depth-first tour: rooms in visiting order, and the door passes ``(door, from_room, to_room)``.

    Every room is visited; the robot returns through the door it came by
    when a branch is done, except after the last room.

    >>> from tsm_kg.sim.layouts import demo_house
    >>> rooms, passes = plan_tour(demo_house())
    >>> rooms
    ['room_1', 'room_2', 'room_4', 'room_3', 'room_5', 'room_6', 'room_7', 'room_8']
    >>> [d for d, _, _ in passes]
    ['door_1', 'door_2', 'door_3', 'door_6', 'door_6', 'door_3', 'door_4', 'door_4', 'door_5', 'door_7']
    """
    first = start or house.rooms[0].id
    house.room(first)
    order: list[str] = []
    passes: list[tuple[str, str, str]] = []
    seen = {first}

    def visit(room_id: str) -> None:
        order.append(room_id)
        for door in house.doors_of(room_id):
            other = door.rooms[1] if door.rooms[0] == room_id else door.rooms[0]
            if other in seen:
                continue
            seen.add(other)
            passes.append((door.id, room_id, other))
            visit(other)
            passes.append((door.id, other, room_id))

    visit(first)
    if len(order) != len(house.rooms):
        missing = sorted({r.id for r in house.rooms} - set(order))
        raise FormatError(f"house {house.name}: rooms {missing} cannot be reached by doors from {first}")
    # the drive ends in the last room visited: drop the walk back from it
    last = next(k for k, (_, _, to) in enumerate(passes) if to == order[-1]) if len(order) > 1 else -1
    return order, passes[: last + 1]


# --------------------------------------------------------------------------- the drive


class _Drive:
    """A robot's timeline: key states (t, x, y, yaw) joined by straight drives and turns on the spot."""

    def __init__(self, p: tuple[float, float], yaw: float, speed: float, turn_rate: float) -> None:
        self.keys: list[tuple[float, float, float, float]] = [(0.0, p[0], p[1], yaw)]
        self.speed = speed
        self.turn = math.radians(turn_rate)

    @property
    def here(self) -> tuple[float, float]:
        return self.keys[-1][1], self.keys[-1][2]

    @property
    def now(self) -> float:
        return self.keys[-1][0]

    def turn_to(self, yaw: float) -> None:
        t, x, y, y0 = self.keys[-1]
        d = (yaw - y0 + math.pi) % (2 * math.pi) - math.pi
        if abs(d) > 1e-9:
            self.keys.append((t + abs(d) / self.turn, x, y, y0 + d))

    def spin(self, turns: float = 1.0) -> None:
        t, x, y, y0 = self.keys[-1]
        total = 2 * math.pi * turns
        for k in (1, 2, 3, 4):  # in quarters, so yaw interpolation keeps the direction
            self.keys.append((t + total * k / 4 / self.turn, x, y, y0 + total * k / 4))

    def drive_to(self, q: tuple[float, float], *, face: bool = True, speed: float | None = None) -> None:
        x, y = self.here
        dist = math.dist((x, y), q)
        if dist < 1e-9:
            return
        if face:
            self.turn_to(math.atan2(q[1] - y, q[0] - x))
        t, _, _, yaw = self.keys[-1]
        self.keys.append((t + dist / (speed or self.speed), q[0], q[1], yaw))

    def glide_to(self, q: tuple[float, float], yaw: float, speed: float | None = None) -> None:
        """Drive straight to ``q`` while turning (the shorter way) to ``yaw``."""
        t, x, y, y0 = self.keys[-1]
        d = (yaw - y0 + math.pi) % (2 * math.pi) - math.pi
        dt = max(math.dist((x, y), q) / (speed or self.speed), abs(d) / self.turn)
        if dt > 0:
            self.keys.append((t + dt, q[0], q[1], y0 + d))

    def wait(self, seconds: float) -> None:
        t, x, y, yaw = self.keys[-1]
        self.keys.append((t + seconds, x, y, yaw))

    def sample(self, times: np.ndarray) -> np.ndarray:
        """States at ``times``: (n, 3) array of x, y, yaw."""
        k = np.asarray(self.keys)
        return np.column_stack([np.interp(times, k[:, 0], k[:, c]) for c in (1, 2, 3)])


def _drive_house(house: House, s: ExploreSettings) -> tuple[_Drive, list[str], list[str], dict[str, tuple]]:
    planner = _Planner(house, s.clearance)
    order, passes = plan_tour(house, s.start)
    views = {rid: _view_point(house, planner, rid) for rid in order}
    doors = {d.id: d for d in house.doors}
    first = views[order[0]]
    drive = _Drive(first, 0.0, s.speed, s.turn_rate)
    cases: dict[str, tuple] = {}
    approach = max(0.55, s.clearance + 0.25)

    def go(q: tuple[float, float]) -> None:
        for w in planner.path(drive.here, q)[1:]:
            drive.drive_to(w)

    def look_round(room_id: str) -> None:
        if not s.spin:
            return
        loop = _loop_points(house, planner, room_id, drive.here) if s.look == "loop" else None
        if loop is None:
            drive.spin()
            return
        centre, pts = loop
        go(pts[0])
        drive.turn_to(math.atan2(centre[1] - pts[0][1], centre[0] - pts[0][0]))
        for q in pts[1:] + pts[:1]:
            drive.glide_to(q, math.atan2(centre[1] - q[1], centre[0] - q[0]), speed=s.speed * s.loop_speed)

    if s.look not in ("loop", "spin"):
        raise ValueError(f"look must be 'loop' or 'spin', got {s.look!r}")
    look_round(order[0])
    visited = {order[0]}
    for k, (door_id, src, dst) in enumerate(passes):
        door = doors[door_id]
        m = np.asarray(door.position)
        n_src, n_dst = _normal_into(door, house, src), _normal_into(door, house, dst)
        before = tuple(m + approach * n_src)
        after = tuple(m + approach * n_dst)
        go(before)
        if s.hard_cases and k == 1:
            # turn back: into the doorway, short of its line, and back out
            t0 = drive.now
            drive.drive_to(tuple(m + 0.12 * n_src))
            drive.wait(1.0)
            drive.drive_to(before, face=False, speed=s.speed / 2)
            cases["turn_back"] = (t0, drive.now)
        drive.drive_to(tuple(m))
        if s.hard_cases and k == 0:
            # linger: stand in the doorway, stepping to and fro across the line
            t0 = drive.now
            for step in (0.1, -0.08, 0.12, -0.1, 0.05):
                drive.drive_to(tuple(m + step * n_dst), face=False, speed=s.speed / 4)
                drive.wait(0.8)
            cases["linger"] = (t0, drive.now)
        drive.drive_to(after)
        if dst not in visited:
            visited.add(dst)
            go(views[dst])
            look_round(dst)
    return drive, order, [p[0] for p in passes], cases


# --------------------------------------------------------------------------- rendering


def _scenes(house: House, open_doors: bool = True):
    """Per room and per door the renderable scene, with house-wide instance ids.

    With ``open_doors`` a room's scene also holds, through each of its
    doorways, the neighbouring room behind it and that room's furniture, as
    a camera sees them through an open door; a doorway's scene holds both of
    its rooms. Without it every scene holds the furniture of the room the
    camera is in only (doors "shut" for what is seen).
    """
    from tsm_kg.sim.render import RoomScene, SceneBox, house_label_ids

    names = house_label_ids(house)
    ids = {name: k for k, name in names.items()}
    pieces = sorted(house.furniture, key=lambda f: f.id)
    instance = {f.id: k for k, f in enumerate(pieces, start=1)}
    n = len(pieces)
    structure = {"wall": n + 1, "floor": n + 2, "ceiling": n + 3}
    inset = house.interior_wall / 2

    def boxes(room_ids):
        out = []
        for f in pieces:
            if f.room in room_ids:
                c, sz = np.asarray(f.centre), np.asarray(f.size)
                out.append(SceneBox(tuple(c - sz / 2), tuple(c + sz / 2), ids[f.label], instance[f.id], f.yaw))
        return tuple(out)

    def rects(room_id):
        return tuple(Rect(r.x0 + inset, r.y0 + inset, r.x1 - inset, r.y1 - inset) for r in house.room(room_id).rects)

    def passage(d):
        t = max(house.interior_wall, house.exterior_wall) + 0.2
        if d.vertical:
            lo, hi = sorted((d.a[1], d.b[1]))
            return Rect(d.a[0] - t, lo + 0.02, d.a[0] + t, hi - 0.02)
        lo, hi = sorted((d.a[0], d.b[0]))
        return Rect(lo + 0.02, d.a[1] - t, hi - 0.02, d.a[1] + t)

    fids = {v: k for k, v in instance.items()} | {v: k for k, v in structure.items()}
    rooms = {}
    for r in house.rooms:
        rs, seen = rects(r.id), {r.id}
        if open_doors:
            for d in house.doors_of(r.id):
                other = d.rooms[1] if d.rooms[0] == r.id else d.rooms[0]
                rs += (passage(d),) + rects(other)
                seen.add(other)
        rooms[r.id] = RoomScene(r.id, rs, house.wall_height, boxes(seen), names, fids)
    doors = {}
    for d in house.doors:
        rs = rects(d.rooms[0]) + (passage(d),) + rects(d.rooms[1])
        for side in d.rooms:
            seen = set(d.rooms) if open_doors else {side}
            doors[d.id, side] = RoomScene(d.id, rs, house.wall_height, boxes(seen), names, fids)
    own = {r.id: rects(r.id) for r in house.rooms}
    return rooms, doors, structure, names, instance, own


def _scene_for(house: House, rooms: dict, doors: dict, own: dict, x: float, y: float):
    for rid, scene in rooms.items():
        if any(r.x0 + 0.02 < x < r.x1 - 0.02 and r.y0 + 0.02 < y < r.y1 - 0.02 for r in own[rid]):
            return scene
    side = _true_room(house, x, y)
    for d in house.doors:
        scene = doors.get((d.id, side))
        if scene is not None and any(r.x0 < x < r.x1 and r.y0 < y < r.y1 for r in scene.rects):
            return scene
    raise FormatError(f"exploration camera at ({x:.2f}, {y:.2f}) is in no room and no doorway")


def _true_room(house: House, x: float, y: float) -> str:
    """The room whose plan rectangles hold the point (a door line goes to the nearer room centre)."""
    hits = [r.id for r in house.rooms if r.contains(x, y)]
    if len(hits) == 1:
        return hits[0]
    if not hits:
        raise FormatError(f"exploration position ({x:.2f}, {y:.2f}) is in no room")
    return min(hits, key=lambda rid: math.dist(house.room(rid).position, (x, y)))


def explore_house(house: House, out_dir: str | os.PathLike[str], settings: ExploreSettings | None = None) -> ExploreTruth:
    """Drive through ``house``, film it and write ``video/``, ``trajectory.csv`` and the truth into ``out_dir``.

    The folder is replaced atomically. Returns the :class:`ExploreTruth`.
    """
    from tsm_kg.io import explog
    from tsm_kg.io.scannet import ScanNetWriter
    from tsm_kg.sim import appearance
    from tsm_kg.sim.render import Caster, _intrinsics_for, _shade_float, camera_pose

    s = settings or ExploreSettings()
    drive, order, passed, cases = _drive_house(house, s)
    end = drive.now
    n_frames = int(math.floor(end * s.fps)) + 1
    times = np.arange(n_frames) / s.fps
    states = drive.sample(times)
    log_times = np.arange(0.0, end + 1e-9, s.log_interval)
    log_states = drive.sample(log_times)
    rooms, doors, structure, names, instance, own = _scenes(house, s.open_doors)
    rng = np.random.default_rng(s.seed)
    n_blurred = max(1, n_frames // 20) if s.n_blurred is None else s.n_blurred
    picked = rng.choice(n_frames, size=min(n_frames, n_blurred + s.n_no_pose), replace=False)
    blurred = tuple(sorted(int(i) for i in picked[:n_blurred]))
    no_pose = tuple(sorted(int(i) for i in picked[n_blurred:]))
    W, H = s.size
    dsize = (max(1, W // 2), max(1, H // 2))
    Kc, Kd = _intrinsics_for((W, H)), _intrinsics_for(dsize)
    color_caster, depth_caster = Caster(Kc, (W, H)), Caster(Kd, dsize)
    pitch = math.radians(s.pitch)
    frame_rooms = []
    with atomic_dir(out_dir) as tmp:
        with ScanNetWriter(tmp / "video", Kc, Kd, label_names=names) as w:
            for i, (x, y, yaw) in enumerate(states):
                scene = _scene_for(house, rooms, doors, own, x, y)
                cam2map = camera_pose([x, y, s.eye], yaw, pitch)
                hits = color_caster.cast(scene, cam2map)
                # the caster numbers wall/floor/ceiling after the scene's own boxes: make them house-wide
                for label_id, name in ((1, "wall"), (2, "floor"), (3, "ceiling")):
                    hits.instances[hits.labels == label_id] = structure[name]
                exposure = appearance.room_exposure(_true_room(house, float(x), float(y)), s.seed)
                rgb = _shade_float(scene, hits, style=s.appearance.style, fx=Kc[0, 0], exposure=exposure)
                if i in blurred:
                    rgb, _ = s.appearance.blur_frame(rgb, W, rng)
                color = appearance.sensor(rgb, rng, s.appearance.sensor_noise)
                depth = depth_caster.cast(scene, cam2map, surfaces=False).depth
                pose = np.full((4, 4), -np.inf) if i in no_pose else cam2map
                w.write(i, color, depth, pose, labels=hits.labels, instances=hits.instances, timestamp=i / s.fps)
                frame_rooms.append(_true_room(house, float(x), float(y)))
        log = explog.ExplorationLog(tuple(float(t) for t in log_times), tuple(float(v) for v in log_states[:, 0]),
                                    tuple(float(v) for v in log_states[:, 1]),
                                    tuple(float(v) for v in log_states[:, 2]))  # fmt: skip
        explog.write(log, tmp / "trajectory.csv")
        truth = ExploreTruth(
            fps=s.fps, speed=s.speed, log_interval=s.log_interval, n_frames=n_frames,
            frame_rooms=tuple(frame_rooms),
            positions=tuple((round(float(x), 4), round(float(y), 4)) for x, y, _ in states),
            yaws=tuple(round(float(v), 4) for v in states[:, 2]),
            tour=tuple(order), doors=tuple(passed), blurred=blurred, no_pose=no_pose,
            linger=cases.get("linger"), turn_back=cases.get("turn_back"), instances=dict(instance),
        )  # fmt: skip
        (tmp / _TRUTH_FILE).write_text(truth.to_json(), encoding="utf-8")
    return truth


def _key(house: House, s: ExploreSettings) -> str:
    return hashlib.sha256(repr((EXPLORE_VERSION, repr(house), repr(s))).encode()).hexdigest()


def explore_cached(house: House, out_dir: str | os.PathLike[str], settings: ExploreSettings | None = None) -> ExploreTruth:
    """:func:`explore_house`, unless ``out_dir`` already holds the same house filmed with the same settings."""
    s = settings or ExploreSettings()
    folder = Path(out_dir)
    key = _key(house, s)
    stamp = folder / _KEY_FILE
    if stamp.is_file() and stamp.read_text(encoding="utf-8").strip() == key and (folder / _TRUTH_FILE).is_file():
        return read_explore_truth(folder)
    truth = explore_house(house, folder, s)
    atomic_write(stamp, key + "\n")
    return truth


def explore_demo_house(cache: str | os.PathLike[str] | None = None, settings: ExploreSettings | None = None) -> Path:
    """Film the demo house's exploration into ``<cache>/demo_house_explore/`` (reused while current)."""
    from tsm_kg.sim.demo import default_cache, demo_house

    root = Path(cache) if cache is not None else default_cache()
    folder = root / "demo_house_explore"
    explore_cached(demo_house(), folder, settings)
    return folder


#: File names of the demo's build configurations, in the cache root.
DEMO_CONFIGS = {"rooms": "demo_house_rooms.yaml", "exploration": "demo_house_exploration.yaml",
                "auto": "demo_house_auto.yaml"}


def write_demo_configs(
    cache: str | os.PathLike[str] | None = None,
    *,
    settings: ExploreSettings | None = None,
    n_frames: int = 72,
    size: tuple[int, int] = (160, 120),
    topology: str = "topology.yaml",
    detector: str = "scannet-labels",
    progress: bool = False,
    auto: bool = False,
) -> dict[str, Path]:
    """Make every input of the demo house (cached) and write its two build configurations beside them.

    ``<cache>/demo_house/`` (map, annotations, truth: :func:`tsm_kg.sim.demo.demo_dir`),
    ``<cache>/demo_house_scans/<room>/`` (one sequence per room:
    :func:`tsm_kg.sim.render.render_demo_house` with ``n_frames`` and ``size``),
    ``<cache>/demo_house_explore/`` (:func:`explore_demo_house`), and the
    configurations ``<cache>/demo_house_rooms.yaml`` (per-room mode) and
    ``<cache>/demo_house_exploration.yaml`` (exploration mode), both on the
    annotation ``topology`` of ``demo_house/``. With ``auto``, also
    ``<cache>/demo_house_auto/topology.yaml``, the topology segmented from
    the map alone (:func:`tsm_kg.topology.build.auto_annotation_file`: rooms
    ``room_N`` with no names), and the config ``<cache>/demo_house_auto.yaml``
    of the exploration on it.

    Returns
    -------
    dict
        ``"rooms"`` and ``"exploration"`` (and ``"auto"``): the config paths.
    """
    from tsm_kg.sim.demo import default_cache, demo_dir, demo_house
    from tsm_kg.sim.render import render_demo_house

    root = Path(cache) if cache is not None else default_cache()
    s = settings or ExploreSettings()
    inputs = demo_dir(root)
    render_demo_house(root, n_frames=n_frames, size=size, progress=progress)
    explore_demo_house(root, s)
    spacing = _spacing(inputs / topology)
    topo_rel = f"{inputs.name}/{topology}"
    rooms = "\n".join(f"  {r.id}: demo_house_scans/{r.id}" for r in demo_house().rooms)
    texts = {
        "rooms": f"# the demo house, one rendered sequence per room (the paper's experiment)\n"
                 f"name: demo_house\ntopology: {topo_rel}\nrooms:\n{rooms}\ndetector: {detector}\n",
        "exploration": f"# the demo house, one exploration video split by its log (door point spacing {spacing} m)\n"
                       f"name: demo_house\ntopology: {topo_rel}\nexploration:\n"
                       f"  video: demo_house_explore/video\n  log: demo_house_explore/trajectory.csv\n"
                       f"  robot_speed: {s.speed}\n  log_interval: {s.log_interval}\n  fps: {s.fps}\n"
                       f"detector: {detector}\n",
    }  # fmt: skip
    if auto:
        from tsm_kg.topology.build import auto_annotation_file

        auto_topology = root / "demo_house_auto" / "topology.yaml"
        stamp = auto_topology.with_name("map_version.txt")
        version = (inputs / "generator_version.txt").read_text(encoding="utf-8")
        if not (auto_topology.is_file() and stamp.is_file() and stamp.read_text(encoding="utf-8") == version):
            auto_annotation_file(inputs / "map.yaml", auto_topology)
            atomic_write(stamp, version)
        texts["auto"] = texts["exploration"].replace(
            "# the demo house, one exploration video split by its log",
            "# the demo house's exploration on a topology segmented from the map alone, rooms unnamed",
        ).replace(f"topology: {topo_rel}", "topology: demo_house_auto/topology.yaml")
    out = {}
    for mode, text in texts.items():
        path = root / DEMO_CONFIGS[mode]
        if not path.is_file() or path.read_text(encoding="utf-8") != text:
            atomic_write(path, text)
        out[mode] = path
    return out


def _spacing(annotation_path: Path) -> float:
    from tsm_kg.io import annotation

    return annotation.read(annotation_path).door_point_spacing

"""Film the rooms of a synthetic house as ScanNet-layout RGB-D sequences with ground truth.

Each room of a :class:`~tsm_kg.sim.house.House` is a closed box of walls,
floor and ceiling (its rectangles, shrunk by half a wall) holding its
furniture boxes. :func:`render_room_sequence` moves a camera around inside
it and writes what a ScanNet export of that video holds (FORMATS.md section
4): colour JPEGs and uint16 depth PNGs at *different* resolutions with their
own intrinsics, ``label-filt`` and ``instance-filt`` at colour resolution,
``labels.tsv``, camera-to-world poses, ``timestamps.txt`` and ``align.txt``.
It returns (and stores as ``render_truth.json``) the ground truth: the true
poses, the frames it blurred, the frames whose pose it wrote as ``-inf``,
the still-camera stretch, and every object with its instance id, label and
box in both frames.

The renderer is an exact ray caster in numpy: every pixel's ray is
intersected with the room's inside and with each furniture box (slab
method), only over the screen rectangle the box can cover. It is exact,
deterministic and needs no OpenGL; the cost grows with pixels times boxes
on screen (a 160x120 frame of a furnished room takes a few milliseconds).

The camera, per frame ``i`` of ``n_frames``:

- frames ``0 .. still-1`` (``still = n_frames // 6``): standing still;
- then walking once round an ellipse about the room's centre, facing
  inwards (with a slow sway of 35 degrees either way), at 1.35-1.45 m,
  looking down 12-24 degrees, so the view turns through a full circle and
  every wall and piece is seen;
- a few frames (about one in twelve, never in the still stretch, chosen by
  ``seed``) are motion-blurred, a couple have their pose written as ``-inf``.

Frames: the map frame is the house's (x, y on the plan, z up). The
sequence's own frame differs from it by a known rigid motion (a turn about
z and a shift, chosen by ``seed``), as a ScanNet scan differs from its
aligned version: poses are written in the sequence frame and ``align.txt``
holds ``seq2map``.

Appearance: :mod:`tsm_kg.sim.appearance` colours each pixel in one of its
styles (``checker`` by default: label colours, a fixed light and a
world-space checker; also ``flat``, ``textured`` and ``photo``), blurs the
chosen frames (motion blur, or defocus for a share of them) and adds sensor
noise after the blur; a :class:`~tsm_kg.sim.appearance.Look` says which.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from tsm_kg.errors import FormatError
from tsm_kg.io.atomic import atomic_dir
from tsm_kg.sim import appearance
from tsm_kg.sim.appearance import Look
from tsm_kg.sim.house import House, Rect

__all__ = [
    "RENDER_VERSION",
    "STRUCTURE_LABELS",
    "TruthObject",
    "RenderTruth",
    "SceneBox",
    "RoomScene",
    "room_scene",
    "Caster",
    "camera_pose",
    "render_room_sequence",
    "render_house",
    "render_demo_house",
    "read_truth",
]

#: Bump when the pictures or files a given house and seed produce change.
RENDER_VERSION = "2"

#: Label ids of the room's own surfaces; furniture labels follow from 4 on.
STRUCTURE_LABELS = {1: "wall", 2: "floor", 3: "ceiling"}

_TRUTH_FILE = "render_truth.json"


# --------------------------------------------------------------------------- scene


@dataclass(frozen=True)
class SceneBox:
    """A box to render: ``lo``/``hi`` corners in its own axes, rotated by ``yaw`` about its centre."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    label_id: int
    instance: int
    yaw: float = 0.0

    @property
    def centre(self) -> np.ndarray:
        return (np.asarray(self.lo) + np.asarray(self.hi)) / 2

    def corners(self) -> np.ndarray:
        """The 8 corners in the map frame, shape (8, 3)."""
        cached = self.__dict__.get("_corners")
        if cached is not None:
            return cached
        lo, hi = np.asarray(self.lo), np.asarray(self.hi)
        pts = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        if self.yaw:
            c = self.centre
            R = _rot_z(self.yaw)
            pts = (pts - c) @ R.T + c
        object.__setattr__(self, "_corners", pts)  # a cache: the box is frozen
        return pts


@dataclass(frozen=True)
class RoomScene:
    """What the camera of one room can see: its inside as boxes (``rects`` x ``[0, height]``) and furniture."""

    room_id: str
    rects: tuple[Rect, ...]
    height: float
    boxes: tuple[SceneBox, ...]
    label_names: dict[int, str]
    furniture_ids: dict[int, str]  # instance -> furniture id

    def instance_of(self, name: str) -> int:
        """Instance id of a furniture id or of ``wall``/``floor``/``ceiling``."""
        for k, v in self.furniture_ids.items():
            if v == name:
                return k
        raise KeyError(name)


def _rot_z(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def house_label_ids(house: House) -> dict[int, str]:
    """Label id -> name for every room of ``house``: the structure labels, then furniture labels sorted."""
    names = dict(STRUCTURE_LABELS)
    for k, label in enumerate(sorted({f.label for f in house.furniture}), start=len(names) + 1):
        names[k] = label
    return names


def room_scene(house: House, room_id: str) -> RoomScene:
    """The renderable scene of one room: walls half a wall thick inside its rectangles, its furniture.

    Instance ids: the room's furniture 1..n (by furniture id), then wall,
    floor and ceiling.
    """
    room = house.room(room_id)
    inset = house.interior_wall / 2
    rects = tuple(Rect(r.x0 + inset, r.y0 + inset, r.x1 - inset, r.y1 - inset) for r in room.rects)
    label_names = house_label_ids(house)
    ids = {name: k for k, name in label_names.items()}
    boxes = []
    furniture_ids: dict[int, str] = {}
    for instance, f in enumerate(sorted(house.furniture_in(room_id), key=lambda p: p.id), start=1):
        c, s = np.asarray(f.centre), np.asarray(f.size)
        boxes.append(SceneBox(tuple(c - s / 2), tuple(c + s / 2), ids[f.label], instance, f.yaw))
        furniture_ids[instance] = f.id
    n = len(boxes)
    for k, name in enumerate(("wall", "floor", "ceiling"), start=1):
        furniture_ids[n + k] = name
    return RoomScene(room_id, rects, house.wall_height, tuple(boxes), label_names, furniture_ids)


# --------------------------------------------------------------------------- ray casting


@dataclass
class Hits:
    """Per-pixel result of a cast: depth (z in the camera), label, instance, hit points, face normals."""

    depth: np.ndarray  # (H, W) float32 metres, 0 = nothing
    labels: np.ndarray  # (H, W) uint16
    instances: np.ndarray  # (H, W) uint16
    points: np.ndarray | None = None  # (H, W, 3) float32 map frame
    normals: np.ndarray | None = None  # (H, W, 3) float32 map frame


class Caster:
    """Exact ray caster for one camera: intrinsics ``K`` and image ``size`` (W, H).

    Rays are kept with camera z = 1, so the ray parameter of a hit *is* its
    depth.
    """

    def __init__(self, K: np.ndarray, size: tuple[int, int]) -> None:
        self.K = np.asarray(K, dtype=np.float64)
        self.W, self.H = size
        u, v = np.meshgrid(np.arange(self.W, dtype=np.float64), np.arange(self.H, dtype=np.float64))
        self.rays_cam = np.stack(
            [(u - self.K[0, 2]) / self.K[0, 0], (v - self.K[1, 2]) / self.K[1, 1], np.ones_like(u)], axis=-1
        )

    def cast(self, scene: RoomScene, cam2map: np.ndarray, *, surfaces: bool = True) -> Hits:
        """Cast every pixel's ray into ``scene`` from the camera at ``cam2map``.

        With ``surfaces`` the hit points and normals come back too (for shading).

        Raises
        ------
        FormatError
            If the camera is not inside the room.
        """
        T = np.asarray(cam2map, dtype=np.float64)
        o = T[:3, 3]
        d = (self.rays_cam @ T[:3, :3].T).astype(np.float64)  # (H, W, 3)
        H, W = self.H, self.W
        depth = np.full((H, W), np.inf)
        labels = np.zeros((H, W), np.uint16)
        instances = np.zeros((H, W), np.uint16)
        axis = np.zeros((H, W), np.int8)  # hit face: axis 0/1/2 of the box frame
        sign = np.zeros((H, W), np.int8)  # +1/-1 outward normal along that axis
        yaw = np.zeros((H, W), np.float32)
        self._room(scene, o, d, depth, labels, instances, axis, sign, len(scene.boxes))
        d32 = d.astype(np.float32)
        with np.errstate(divide="ignore"):
            # a direction component of exactly 0 becomes tiny: its slab then bounds by +-inf as it should
            inv = [1.0 / np.where(d32[..., k] == 0, np.float32(1e-30), d32[..., k]) for k in range(3)]
        for box in scene.boxes:
            win = self._window(box, T)
            if win is None:
                continue
            r0, r1, c0, c1 = win
            self._box(box, o, d32[r0:r1, c0:c1], [a[r0:r1, c0:c1] for a in inv],
                      depth[r0:r1, c0:c1], labels[r0:r1, c0:c1],
                      instances[r0:r1, c0:c1], axis[r0:r1, c0:c1], sign[r0:r1, c0:c1], yaw[r0:r1, c0:c1])
        hit = np.isfinite(depth)
        out = Hits(np.where(hit, depth, 0.0).astype(np.float32), labels, instances)
        if surfaces:
            pts = o + d * np.where(hit, depth, 0.0)[..., None]
            normal = np.zeros((H, W, 3))
            for a in range(3):
                normal[..., a] = np.where(axis == a, sign, 0)
            if np.any(yaw):
                c, s = np.cos(yaw), np.sin(yaw)
                nx, ny = normal[..., 0].copy(), normal[..., 1].copy()
                normal[..., 0], normal[..., 1] = c * nx - s * ny, s * nx + c * ny
            out.points, out.normals = pts.astype(np.float32), normal.astype(np.float32)
        return out

    def _room(self, scene, o, d, depth, labels, instances, axis, sign, n_furniture) -> None:
        inside = [r for r in scene.rects if r.x0 < o[0] < r.x1 and r.y0 < o[1] < r.y1]
        if not inside or not 0.0 < o[2] < scene.height:
            raise FormatError(f"camera at {o.round(3).tolist()} is not inside room {scene.room_id}")
        if len(scene.rects) == 1:
            r = scene.rects[0]
            t = exit_dir = exit_axis = None
            for k, (lo_k, hi_k) in enumerate(((r.x0, r.x1), (r.y0, r.y1), (0.0, scene.height))):
                dk = d[..., k]
                with np.errstate(divide="ignore", invalid="ignore"):
                    tk = np.where(dk > 0, (hi_k - o[k]) / dk, np.where(dk < 0, (lo_k - o[k]) / dk, np.inf))
                if t is None:
                    t, exit_axis, exit_dir = tk, np.zeros(tk.shape, np.int8), dk
                else:
                    sooner = tk < t
                    t = np.where(sooner, tk, t)
                    exit_axis[sooner] = k
                    exit_dir = np.where(sooner, dk, exit_dir)
            self._room_labels(t, exit_axis, exit_dir, depth, labels, instances, axis, sign, n_furniture)
            return
        # Walk from rectangle to rectangle of the room: leave the one the point is
        # in; if the exit point lies inside another of the room's rectangles, go on.
        t = np.zeros(d.shape[:2])
        exit_axis = np.zeros(d.shape[:2], np.int8)
        exit_dir = np.zeros(d.shape[:2])
        active = np.ones(d.shape[:2], bool)
        eps = 1e-7
        for _ in range(max(1, len(scene.rects))):
            p = o + d * t[..., None]
            best_t = np.full(t.shape, -np.inf)
            best_axis = np.zeros(t.shape, np.int8)
            for r in scene.rects:
                lo = np.array([r.x0, r.y0, 0.0])
                hi = np.array([r.x1, r.y1, scene.height])
                inr = np.all((p >= lo - eps) & (p <= hi + eps), axis=-1) & active
                if not inr.any():
                    continue
                with np.errstate(divide="ignore", invalid="ignore"):
                    te = np.where(d > 0, (hi - o) / d, np.where(d < 0, (lo - o) / d, np.inf))
                ax = np.argmin(te, axis=-1).astype(np.int8)
                tm = np.take_along_axis(te, ax[..., None].astype(np.intp), axis=-1)[..., 0]
                better = inr & (tm > best_t)
                best_t = np.where(better, tm, best_t)
                best_axis = np.where(better, ax, best_axis)
            moved = active & (best_t > t + 1e-6)
            t = np.where(moved, best_t, t)
            exit_axis = np.where(moved, best_axis, exit_axis)
            exit_dir = np.where(moved, np.take_along_axis(d, exit_axis[..., None].astype(np.intp), -1)[..., 0], exit_dir)
            active = moved
            if not active.any():
                break
        self._room_labels(t, exit_axis, exit_dir, depth, labels, instances, axis, sign, n_furniture)

    @staticmethod
    def _room_labels(t, exit_axis, exit_dir, depth, labels, instances, axis, sign, n_furniture) -> None:
        depth[...] = t
        axis[...] = exit_axis
        sign[...] = np.where(exit_dir > 0, -1, 1)  # the face looks back at the camera
        is_z = exit_axis == 2
        floor = is_z & (exit_dir < 0)
        ceiling = is_z & (exit_dir > 0)
        labels[...] = np.where(floor, 2, np.where(ceiling, 3, 1))
        instances[...] = np.where(floor, n_furniture + 2, np.where(ceiling, n_furniture + 3, n_furniture + 1))

    def _window(self, box: SceneBox, cam2map: np.ndarray) -> tuple[int, int, int, int] | None:
        """The pixel rectangle the box can cover, None if it is wholly behind the camera."""
        R, o = cam2map[:3, :3], cam2map[:3, 3]
        pc = (box.corners() - o) @ R  # map -> camera
        z = pc[:, 2]
        if np.all(z <= 1e-6):
            return None
        if np.any(z <= 1e-6):
            return 0, self.H, 0, self.W
        u = self.K[0, 0] * pc[:, 0] / z + self.K[0, 2]
        v = self.K[1, 1] * pc[:, 1] / z + self.K[1, 2]
        c0, c1 = max(0, int(math.floor(u.min())) - 1), min(self.W, int(math.ceil(u.max())) + 2)
        r0, r1 = max(0, int(math.floor(v.min())) - 1), min(self.H, int(math.ceil(v.max())) + 2)
        if c0 >= c1 or r0 >= r1:
            return None
        return r0, r1, c0, c1

    @staticmethod
    def _box(box: SceneBox, o, d, inv, depth, labels, instances, axis, sign, yaw) -> None:
        lo, hi = box.lo, box.hi
        if box.yaw:
            c = box.centre
            R = _rot_z(-box.yaw)
            o = (o - c) @ R.T + c
            d = (d @ R.T).astype(np.float32)
            with np.errstate(divide="ignore"):
                inv = [1.0 / np.where(d[..., k] == 0, np.float32(1e-30), d[..., k]) for k in range(3)]
        # slab method, one axis at a time on float32 windows
        tn = tf = None
        face = None
        for k in range(3):
            t1 = (np.float32(lo[k] - o[k])) * inv[k]
            t2 = (np.float32(hi[k] - o[k])) * inv[k]
            near = np.minimum(t1, t2)
            far = np.maximum(t1, t2)
            if tn is None:
                tn, tf, face = near, far, np.zeros(near.shape, np.int8)
            else:
                later = near > tn
                tn = np.where(later, near, tn)
                face[later] = k
                tf = np.minimum(tf, far)
        hit = (tn <= tf) & (tn > 1e-6) & (tn < depth)
        if not hit.any():
            return
        dn = np.where(face == 0, d[..., 0], np.where(face == 1, d[..., 1], d[..., 2]))
        depth[hit] = tn[hit]
        labels[hit] = box.label_id
        instances[hit] = box.instance
        axis[hit] = face[hit]
        sign[hit] = np.where(dn[hit] > 0, -1, 1)
        yaw[hit] = box.yaw


def shade(scene: RoomScene, hits: Hits, *, style: str = "checker", fx: float = 1.0,
          exposure: float = 1.0) -> np.ndarray:
    """(H, W, 3) uint8 RGB of a cast in an appearance style (:mod:`tsm_kg.sim.appearance`), without sensor noise.

    ``fx`` is the camera's focal length in pixels (the textures' band limit);
    the ``photo`` style's lamp hangs 0.3 m below the ceiling over the middle
    of the scene's largest rectangle, and ``exposure`` is its gain.
    """
    return appearance.sensor(_shade_float(scene, hits, style=style, fx=fx, exposure=exposure))


def _shade_float(scene: RoomScene, hits: Hits, *, style: str, fx: float, exposure: float) -> np.ndarray:
    r = max(scene.rects, key=lambda q: q.area)
    lamp = (*r.centre, scene.height - 0.3)
    return appearance.shade(scene.label_names, hits.labels, hits.depth, hits.points, hits.normals, style=style,
                            fx=fx, lamp=lamp, exposure=exposure)  # fmt: skip


# --------------------------------------------------------------------------- camera


def camera_pose(position: Sequence[float], yaw: float, pitch: float) -> np.ndarray:
    """cam2map of a camera (x right, y down, z forward) at ``position`` looking along ``yaw``, tilted by ``pitch``.

    ``yaw`` turns about the map's z axis from +x; a negative ``pitch`` looks down.

    >>> camera_pose([0, 0, 1], 0.0, 0.0)[:3, 2].round(6).tolist()   # optical axis along +x
    [1.0, 0.0, 0.0]
    """
    f = np.array([math.cos(yaw) * math.cos(pitch), math.sin(yaw) * math.cos(pitch), math.sin(pitch)])
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    down = np.cross(f, r)
    T = np.eye(4)
    T[:3, :3] = np.stack([r, down, f], axis=1)
    T[:3, 3] = position
    return T


def _path_ok(scene: RoomScene, points: np.ndarray, wall: float, clearance: float, eye: float) -> bool:
    """Whether every camera position keeps ``wall`` from the walls and ``clearance`` from tall furniture."""
    x, y = points[:, 0], points[:, 1]
    in_room = np.zeros(len(points), bool)
    for r in scene.rects:
        in_room |= (x > r.x0 + wall) & (x < r.x1 - wall) & (y > r.y0 + wall) & (y < r.y1 - wall)
    if not in_room.all():
        return False
    for b in scene.boxes:
        cs = b.corners()
        if cs[:, 2].max() < eye - 0.25:  # the camera passes above low furniture
            continue
        dx = np.maximum(np.maximum(cs[:, 0].min() - x, x - cs[:, 0].max()), 0.0)
        dy = np.maximum(np.maximum(cs[:, 1].min() - y, y - cs[:, 1].max()), 0.0)
        if np.hypot(dx, dy).min() < clearance:
            return False
    return True


def _trajectory(scene: RoomScene, n_frames: int, rng: np.random.Generator) -> tuple[list[np.ndarray], int]:
    """Camera poses (cam2map): still for the first ``n_frames // 6``, then once round the room looking inwards.

    The camera walks an ellipse about the centre of the room's largest
    rectangle, facing the centre give or take a slow 35-degree sway, so
    its view turns through a full circle and takes in the far side of the
    room from every side. The ellipse shrinks until it clears the walls
    (0.4 m) and any furniture taller than the camera's eye (0.3 m).
    """
    r = max(scene.rects, key=lambda q: q.area)
    cx, cy = r.centre
    eye = 1.4
    still = n_frames // 6
    phase0 = rng.uniform(0, 2 * math.pi)
    s = np.array([0.0 if i < still else (i - still + 1) / max(1, n_frames - still) for i in range(n_frames)])
    phase = phase0 + 2 * math.pi * s
    for scale in np.linspace(0.32, 0.05, 12):
        pts = np.stack([cx + scale * r.width * np.cos(phase), cy + scale * r.height * np.sin(phase)], axis=1)
        if _path_ok(scene, pts, 0.4, 0.3, eye):
            break
    else:
        raise FormatError(f"room {scene.room_id} has no clear path for the camera")
    poses = []
    for i in range(n_frames):
        to_centre = math.atan2(cy - pts[i, 1], cx - pts[i, 0])
        yaw = to_centre + math.radians(35.0) * math.sin(4 * math.pi * s[i])
        pitch = math.radians(-18.0 + 6.0 * math.sin(6 * math.pi * s[i]))
        z = eye + 0.05 * math.sin(2 * math.pi * s[i])
        poses.append(camera_pose([pts[i, 0], pts[i, 1], z], yaw, pitch))
    return poses, still


# --------------------------------------------------------------------------- truth


@dataclass(frozen=True)
class TruthObject:
    """A rendered object: its ids, label and box (centre and full size; ``yaw`` about z)."""

    instance: int
    furniture_id: str
    label: str
    label_id: int
    centre_map: tuple[float, float, float]
    centre_seq: tuple[float, float, float]
    size: tuple[float, float, float]
    on: str | None
    yaw: float = 0.0


@dataclass(frozen=True)
class RenderTruth:
    """Ground truth of one rendered room sequence (also stored as ``render_truth.json``).

    Poses are lists of (4, 4) nested lists; ``cam2seq`` is what the pose
    files would hold without the ``-inf`` frames; ``align`` = ``seq2map``.
    """

    room_id: str
    path: str
    n_frames: int
    seed: int
    color_size: tuple[int, int]
    depth_size: tuple[int, int]
    color_intrinsics: list
    depth_intrinsics: list
    align: list
    cam2map: list
    cam2seq: list
    blurred: tuple[int, ...]
    no_pose: tuple[int, ...]
    still: tuple[int, int]
    objects: tuple[TruthObject, ...]
    label_names: dict[int, str] = field(default_factory=dict)
    style: str = "checker"
    blur: dict[int, list] = field(default_factory=dict)

    def to_json(self) -> str:
        data = asdict(self)
        data["label_names"] = {str(k): v for k, v in self.label_names.items()}
        data["blur"] = {str(k): v for k, v in self.blur.items()}
        return json.dumps(data, indent=1)

    @staticmethod
    def from_json(text: str) -> RenderTruth:
        data = json.loads(text)
        data["objects"] = tuple(TruthObject(**{**o, "centre_map": tuple(o["centre_map"]),
                                               "centre_seq": tuple(o["centre_seq"]), "size": tuple(o["size"])})
                                for o in data["objects"])
        data["label_names"] = {int(k): v for k, v in data["label_names"].items()}
        data["blur"] = {int(k): v for k, v in data.get("blur", {}).items()}
        for key in ("color_size", "depth_size", "blurred", "no_pose", "still"):
            data[key] = tuple(data[key])
        return RenderTruth(**data)

    def object(self, furniture_id: str) -> TruthObject:
        for o in self.objects:
            if o.furniture_id == furniture_id:
                return o
        raise KeyError(furniture_id)


def read_truth(sequence_dir: str | os.PathLike[str]) -> RenderTruth:
    """The :class:`RenderTruth` stored in a rendered sequence folder."""
    return RenderTruth.from_json((Path(sequence_dir) / _TRUTH_FILE).read_text(encoding="utf-8"))


def _intrinsics_for(size: tuple[int, int], hfov_deg: float = 58.0) -> np.ndarray:
    W, H = size
    f = (W / 2) / math.tan(math.radians(hfov_deg) / 2)
    return np.array([[f, 0.0, (W - 1) / 2], [0.0, f, (H - 1) / 2], [0.0, 0.0, 1.0]])


def _align_for(scene: RoomScene, rng: np.random.Generator) -> np.ndarray:
    """seq2map: the sequence frame is the map turned about z and shifted near the room."""
    theta = rng.uniform(-math.pi, math.pi)
    r = scene.rects[0]
    T = np.eye(4)
    T[:3, :3] = _rot_z(theta)
    T[:3, 3] = [r.x0 + rng.uniform(0.2, 0.8) * r.width, r.y0 + rng.uniform(0.2, 0.8) * r.height, 0.0]
    return T


# --------------------------------------------------------------------------- rendering


def render_room_sequence(
    house: House,
    room_id: str,
    out_dir: str | os.PathLike[str],
    *,
    n_frames: int = 60,
    size: tuple[int, int] = (320, 240),
    depth_size: tuple[int, int] | None = None,
    seed: int = 0,
    fps: float = 30.0,
    n_blurred: int | None = None,
    n_no_pose: int = 2,
    jpeg_quality: int = 95,
    look: Look | None = None,
) -> RenderTruth:
    """Render one room of ``house`` as a ScanNet-layout sequence in ``out_dir`` (replaced atomically).

    Parameters
    ----------
    house : House
    room_id : str
    out_dir : path-like
        The sequence folder to create (an old one is replaced when done).
    n_frames : int
        Frames to render (at least 12).
    size : (W, H)
        Colour resolution (ScanNet: 1296x968).
    depth_size : (w, h), optional
        Depth resolution; default half the colour size (ScanNet: 640x480).
    seed : int
        Chooses the sequence frame, the starting direction, and which frames
        are blurred or lose their pose; same seed, same files.
    fps : float
        ``timestamps.txt`` holds ``i / fps``.
    n_blurred : int, optional
        Frames to motion-blur (default ``n_frames // 12``).
    n_no_pose : int
        Frames whose pose is written as ``-inf``.
    look : Look, optional
        Appearance style, blur and sensor noise (:class:`tsm_kg.sim.appearance.Look`;
        default the ``checker`` style, motion blur of ``max(5, W // 25)`` pixels).

    Returns
    -------
    RenderTruth
    """
    from tsm_kg.io.scannet import ScanNetWriter

    if n_frames < 12:
        raise ValueError(f"n_frames must be at least 12, got {n_frames}")
    W, H = size
    depth_size = depth_size or (max(1, W // 2), max(1, H // 2))
    scene = room_scene(house, room_id)
    rng = np.random.default_rng(seed)
    align = _align_for(scene, rng)
    poses, still = _trajectory(scene, n_frames, rng)
    moving = np.arange(still, n_frames)
    n_blurred = n_frames // 12 if n_blurred is None else n_blurred
    picked = rng.choice(moving, size=min(len(moving), n_blurred + n_no_pose), replace=False)
    blurred = tuple(sorted(int(i) for i in picked[:n_blurred]))
    no_pose = tuple(sorted(int(i) for i in picked[n_blurred:]))
    Kc, Kd = _intrinsics_for((W, H)), _intrinsics_for(depth_size)
    color_caster, depth_caster = Caster(Kc, (W, H)), Caster(Kd, depth_size)
    map2seq = np.linalg.inv(align)
    look = look or Look()
    exposure = appearance.room_exposure(room_id, seed)
    blur: dict[int, list] = {}
    with atomic_dir(out_dir) as tmp:
        with ScanNetWriter(tmp, Kc, Kd, label_names=scene.label_names, align=align, jpeg_quality=jpeg_quality) as w:
            for i, cam2map in enumerate(poses):
                hits = color_caster.cast(scene, cam2map)
                rgb = _shade_float(scene, hits, style=look.style, fx=Kc[0, 0], exposure=exposure)
                if i in blurred:
                    rgb, blur[i] = look.blur_frame(rgb, W, rng)
                color = appearance.sensor(rgb, rng, look.sensor_noise)
                depth = depth_caster.cast(scene, cam2map, surfaces=False).depth
                pose = np.full((4, 4), -np.inf) if i in no_pose else map2seq @ cam2map
                w.write(i, color, depth, pose, labels=hits.labels, instances=hits.instances, timestamp=i / fps)
        objects = []
        names = scene.label_names
        for instance, fid in sorted(scene.furniture_ids.items()):
            if fid in STRUCTURE_LABELS.values():
                continue
            f = house.piece(fid)
            c_seq = map2seq[:3, :3] @ np.asarray(f.centre) + map2seq[:3, 3]
            label_id = next(k for k, v in names.items() if v == f.label)
            objects.append(TruthObject(instance, fid, f.label, label_id, tuple(map(float, f.centre)),
                                       tuple(float(x) for x in c_seq), tuple(map(float, f.size)), f.on, f.yaw))
        truth = RenderTruth(
            room_id=room_id, path=str(Path(out_dir)), n_frames=n_frames, seed=seed,
            color_size=(W, H), depth_size=tuple(depth_size),
            color_intrinsics=Kc.tolist(), depth_intrinsics=Kd.tolist(), align=align.tolist(),
            cam2map=[p.tolist() for p in poses], cam2seq=[(map2seq @ p).tolist() for p in poses],
            blurred=blurred, no_pose=no_pose, still=(0, still), objects=tuple(objects),
            label_names=dict(names), style=look.style, blur=blur,
        )
        (tmp / _TRUTH_FILE).write_text(truth.to_json(), encoding="utf-8")
    return truth


def render_house(
    house: House,
    cache_dir: str | os.PathLike[str],
    *,
    rooms: Iterable[str] | None = None,
    n_frames: int = 60,
    size: tuple[int, int] = (320, 240),
    depth_size: tuple[int, int] | None = None,
    seed: int = 0,
    progress: bool = True,
    look: Look | None = None,
) -> dict[str, RenderTruth]:
    """Render every room (or ``rooms``) of ``house`` into ``cache_dir/<room_id>/``, reusing up-to-date renders.

    A room is re-rendered when its folder is missing or was made from a
    different house, setting or :data:`RENDER_VERSION` (a key stored in
    ``cache_dir/<room_id>/render_key.txt``). Room ``k`` (in house order)
    uses seed ``seed + k``.

    Returns
    -------
    dict of room id -> RenderTruth
    """
    root = Path(cache_dir)
    root.mkdir(parents=True, exist_ok=True)
    wanted = list(rooms) if rooms is not None else [r.id for r in house.rooms]
    order = {r.id: k for k, r in enumerate(house.rooms)}
    out: dict[str, RenderTruth] = {}
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(wanted), desc="rendering rooms", unit="room")
    for room_id in wanted:
        room_seed = seed + order[house.room(room_id).id]
        key = hashlib.sha256(
            repr((RENDER_VERSION, repr(house), room_id, n_frames, tuple(size), depth_size, room_seed,
                  repr(look or Look()))).encode()
        ).hexdigest()
        folder = root / room_id
        key_file = folder / "render_key.txt"
        if key_file.is_file() and key_file.read_text().strip() == key and (folder / _TRUTH_FILE).is_file():
            out[room_id] = read_truth(folder)
        else:
            out[room_id] = render_room_sequence(house, room_id, folder, n_frames=n_frames, size=size,
                                                depth_size=depth_size, seed=room_seed, look=look)
            key_file.write_text(key + "\n")
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return out


def render_demo_house(
    cache: str | os.PathLike[str] | None = None,
    *,
    n_frames: int = 60,
    size: tuple[int, int] = (320, 240),
    depth_size: tuple[int, int] | None = None,
    seed: int = 0,
    progress: bool = True,
    look: Look | None = None,
) -> dict[str, RenderTruth]:
    """Film every room of the demo house into ``<cache>/demo_house_scans/<room_id>/`` (reused while current).

    ``cache`` defaults to :func:`tsm_kg.sim.demo.default_cache` (``$TSM_KG_CACHE``,
    else ``~/.cache/tsm-kg``).
    """
    from tsm_kg.sim.demo import default_cache, demo_house

    root = Path(cache) if cache is not None else default_cache()
    return render_house(demo_house(), root / "demo_house_scans", n_frames=n_frames, size=size,
                        depth_size=depth_size, seed=seed, progress=progress, look=look)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m tsm_kg.sim.render [OUT] [--frames N] [--size WxH] [--depth-size WxH] [--seed S] [--quiet]``."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m tsm_kg.sim.render",
                                     description="Film every room of the demo house as ScanNet-layout sequences.")
    parser.add_argument("out", nargs="?", type=Path,
                        help="cache folder; rooms go to OUT/demo_house_scans/<room> (default: the demo cache)")
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--size", default="320x240", help="colour WxH (default 320x240)")
    parser.add_argument("--depth-size", default=None, help="depth WxH (default half the colour size)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args(argv)

    def wh(text: str) -> tuple[int, int]:
        w, _, h = text.lower().partition("x")
        return int(w), int(h)

    truths = render_demo_house(
        args.out,
        n_frames=args.frames, size=wh(args.size),
        depth_size=None if args.depth_size is None else wh(args.depth_size), seed=args.seed,
        progress=not args.quiet,
    )
    for room_id, truth in truths.items():
        print(f"{room_id}: {truth.path}")
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(main())

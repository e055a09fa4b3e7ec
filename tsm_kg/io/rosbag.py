"""ROS bags in: colour, depth, intrinsics, tf and the map of a recording, as the folder of FORMATS.md 8.

:func:`import_bag` reads a ROS 1 ``.bag``, a ROS 2 bag folder or a bare
``.db3`` / ``.mcap`` file with the ``rosbags`` library (no ROS install) and
writes what a build consumes:

``color/<i>.jpg``, ``depth/<i>.png``, ``pose/<i>.txt``, ``intrinsic/``, ``timestamps.txt``
    the ScanNet layout (FORMATS.md 4). Frame ``i`` is the ``i``-th colour/depth
    pair in colour-stamp order; its timestamp is the colour message's header
    stamp in seconds; its pose is the camera-to-map transform at that stamp.
``trajectory.csv``
    the exploration log (FORMATS.md 3): ``t,x,y,yaw`` of the base frame in
    the map frame.
``map.yaml``, ``map.pgm``
    the last ``nav_msgs/OccupancyGrid`` on the map topic (FORMATS.md 1).
``import.json``
    what was read: topics and message counts, frames paired and dropped, the
    time span and the tf chains used.

The whole folder is written into a temporary folder beside the target and
moved into place at the end, so a failed import leaves nothing half-written.

Messages
    ``sensor_msgs/Image`` colour in ``rgb8``, ``bgr8``, ``rgba8``, ``bgra8``
    or ``mono8``, depth in ``16UC1``/``mono16`` (millimetres) or ``32FC1``
    (metres); ``sensor_msgs/CompressedImage`` colour in JPEG or PNG and depth
    as image_transport's ``compressedDepth`` (PNG) or a 16-bit PNG;
    ``sensor_msgs/CameraInfo`` for the intrinsics (``K``; distortion is not
    applied, which is right for rectified or registered images);
    ``tf2_msgs/TFMessage`` on ``/tf`` and ``/tf_static``.

Depth is written as uint16 millimetres whatever the bag's encoding: metres
are rounded to the nearest millimetre, NaN, inf, negative and out-of-range
values become 0 (no depth).

Colour is written as JPEG (quality 95) by default; JPEG messages are copied
byte for byte, so nothing is re-compressed. ``color_format="png"`` writes
lossless PNGs instead (the ScanNet reader reads both).

Pairing
    Each colour message is paired with the depth message whose header stamp
    is nearest, if within ``max_dt`` seconds; pairs are taken in order of
    their time difference and every message is used at most once, so a
    faster stream leaves the surplus of its messages unmatched (counted).

Poses (tf)
    Transforms are kept per link (parent, child) as tf2 keeps them: a link
    from ``/tf_static`` holds at every time; a link from ``/tf`` is
    interpolated between its two samples around the asked time, the
    translation linearly and the rotation by slerp, and is undefined outside
    its first and last sample (tf2 does not extrapolate either). The camera
    pose of a frame is the chain from the map frame to the camera frame
    (``map -> odom -> base_link -> camera`` on a typical robot, any chain of
    the tree in general), each link at the frame's stamp. A frame the chain
    does not cover is written with a ``-inf`` pose, which readers skip and
    count (FORMATS.md 4). The camera frame must be an optical frame (z
    forward, x right, y down), as the ``frame_id`` of image messages is.

Examples
--------
Slerp halfway between no turn and a quarter turn about z is an eighth turn:

>>> import numpy as np
>>> q = slerp(np.array([0.0, 0.0, 0.0, 1.0]), np.array([0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]), 0.5)
>>> round(float(np.degrees(2 * np.arctan2(q[2], q[3]))), 6)
45.0

A tf tree with a static and a moving link:

>>> tf = TfBuffer()
>>> tf.add("base_link", "camera", 0, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 1.0), static=True)
>>> tf.add("map", "base_link", 0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
>>> tf.add("map", "base_link", 2_000_000_000, (2.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
>>> tf.lookup("map", "camera", 500_000_000)[:3, 3].tolist()
[0.5, 0.0, 1.0]
>>> tf.lookup("map", "camera", 3_000_000_000) is None
True
"""

from __future__ import annotations

import json
import math
import os
import struct
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tsm_kg.errors import BagError
from tsm_kg.io.atomic import atomic_dir
from tsm_kg.io.images import DEPTH_SCALE, cv2_module, decode

__all__ = [
    "BagOptions",
    "TfBuffer",
    "import_bag",
    "slerp",
    "quaternion_matrix",
    "decode_color_message",
    "decode_depth_message",
    "grid_from_message",
    "COLOR_ENCODINGS",
    "DEPTH_ENCODINGS",
]

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
OCCUPANCY_GRID = "nav_msgs/msg/OccupancyGrid"
TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
TF_TOPICS = ("/tf", "/tf_static")

#: Raw colour encodings: name -> (channels, channel order as OpenCV reads the bytes).
COLOR_ENCODINGS = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "mono8": 1}
#: Raw depth encodings: name -> metres per unit.
DEPTH_ENCODINGS = {"16UC1": 1.0 / DEPTH_SCALE, "mono16": 1.0 / DEPTH_SCALE, "32FC1": 1.0}

_PNG = b"\x89PNG\r\n\x1a\n"
_JPEG = b"\xff\xd8"
#: map_saver's occupancy thresholds (percent): free at or below, occupied at or above.
MAP_FREE_MAX = 25
MAP_OCCUPIED_MIN = 65


# --------------------------------------------------------------------------- rotations


def quaternion_matrix(q: Sequence[float]) -> np.ndarray:
    """The (3, 3) rotation of a unit quaternion ``(x, y, z, w)`` (ROS order); normalised first.

    >>> quaternion_matrix((0.0, 0.0, 1.0, 0.0)).round(12).tolist()  # half a turn about z
    [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]
    """
    x, y, z, w = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def slerp(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    """Spherical linear interpolation of unit quaternions ``(x, y, z, w)`` at fraction ``s`` in [0, 1].

    ``q`` and ``-q`` are one rotation: the shorter arc is taken. The angle
    between the two is measured as ``2 atan2(|q1 - q0|, |q1 + q0|)``, which
    stays exact for nearly equal quaternions (``acos`` of their dot product
    does not), so small turns are slerped too rather than approximated.
    """
    q0 = np.asarray(q0, dtype=np.float64)
    q1 = np.asarray(q1, dtype=np.float64)
    if float(np.dot(q0, q1)) < 0.0:
        q1 = -q1
    omega = 2.0 * math.atan2(float(np.linalg.norm(q1 - q0)), float(np.linalg.norm(q1 + q0)))
    if omega < 1e-12:
        return q0.copy()
    sin = math.sin(omega)
    q = (math.sin((1.0 - s) * omega) / sin) * q0 + (math.sin(s * omega) / sin) * q1
    return q / np.linalg.norm(q)


def _transform(translation: np.ndarray, q: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = quaternion_matrix(q)
    T[:3, 3] = translation
    return T


def _inverse(T: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    R = T[:3, :3]
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


# --------------------------------------------------------------------------- tf


def _frame(name: str) -> str:
    # ROS 1 allowed a leading slash ("/map"); tf2 strips it
    return str(name).lstrip("/")


@dataclass
class _Link:
    """One parent -> child link of the tf tree: static, or samples in time (ns)."""

    parent: str
    child: str
    static: bool
    stamps: list[int] = field(default_factory=list)
    translations: list[np.ndarray] = field(default_factory=list)
    rotations: list[np.ndarray] = field(default_factory=list)
    _sorted: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def add(self, stamp: int, translation: np.ndarray, rotation: np.ndarray) -> None:
        if self.static:  # a re-published static transform replaces the old one
            self.stamps, self.translations, self.rotations = [stamp], [translation], [rotation]
        else:
            self.stamps.append(stamp)
            self.translations.append(translation)
            self.rotations.append(rotation)
        self._sorted = None

    def _arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._sorted is None:
            stamps = np.asarray(self.stamps, dtype=np.int64)
            order = np.argsort(stamps, kind="stable")
            stamps = stamps[order]
            # a repeated stamp keeps its last sample (tf2 replaces it too)
            last = np.r_[stamps[1:] != stamps[:-1], True]
            keep = order[last]
            self._sorted = (stamps[last], np.asarray(self.translations)[keep], np.asarray(self.rotations)[keep])
        return self._sorted

    def span(self) -> tuple[int, int] | None:
        if self.static:
            return None
        stamps = self._arrays()[0]
        return int(stamps[0]), int(stamps[-1])

    def at(self, stamp: int) -> np.ndarray | None:
        """parent_T_child at ``stamp`` (ns), or None outside the samples."""
        if self.static:
            return _transform(self.translations[-1], self.rotations[-1])
        stamps, trans, rots = self._arrays()
        i = int(np.searchsorted(stamps, stamp, side="right")) - 1
        if i < 0:
            return None
        if stamps[i] == stamp:
            return _transform(trans[i], rots[i])
        if i + 1 >= len(stamps):
            return None
        s = (stamp - int(stamps[i])) / (int(stamps[i + 1]) - int(stamps[i]))
        return _transform(trans[i] + s * (trans[i + 1] - trans[i]), slerp(rots[i], rots[i + 1], s))


class TfBuffer:
    """The transforms of a recording, looked up between any two frames of the tree at any time.

    Times are integer nanoseconds, as in the bag. ``add`` takes
    ``parent_T_child``: the transform of ``child`` coordinates into
    ``parent`` coordinates (a ``geometry_msgs/TransformStamped`` with
    ``header.frame_id`` = parent and ``child_frame_id`` = child).
    """

    def __init__(self) -> None:
        self._links: dict[tuple[str, str], _Link] = {}
        self._neighbours: dict[str, set[tuple[str, str]]] = {}
        self._chains: dict[tuple[str, str], list[tuple[str, str, bool]] | None] = {}
        self.counts = {"static": 0, "dynamic": 0}

    def add(
        self,
        parent: str,
        child: str,
        stamp: int,
        translation: Sequence[float],
        rotation: Sequence[float],
        *,
        static: bool = False,
    ) -> None:
        """Add one transform sample (``rotation`` as ``(x, y, z, w)``)."""
        parent, child = _frame(parent), _frame(child)
        key = (parent, child)
        self._chains.clear()
        link = self._links.get(key)
        if link is None:
            link = self._links[key] = _Link(parent, child, static)
            self._neighbours.setdefault(parent, set()).add(key)
            self._neighbours.setdefault(child, set()).add(key)
        elif link.static != static:
            # the same link on /tf and /tf_static: the static one wins, as a fixed mount is what it means
            if not static:
                return
            link = self._links[key] = _Link(parent, child, True)
        q = np.asarray(rotation, dtype=np.float64)
        norm = np.linalg.norm(q)
        if not (np.all(np.isfinite(q)) and norm > 0):
            return  # a zero or non-finite quaternion is no rotation; tf2 rejects it too
        link.add(int(stamp), np.asarray(translation, dtype=np.float64), q / norm)
        self.counts["static" if static else "dynamic"] += 1

    def frames(self) -> list[str]:
        """Every frame named by a transform, sorted."""
        return sorted(self._neighbours)

    def chain(self, target: str, source: str) -> list[tuple[str, str, bool]] | None:
        """The links from ``target`` to ``source``: ``(parent, child, forward)`` each, or None if unconnected.

        ``forward`` is True where the chain walks from parent to child.
        """
        target, source = _frame(target), _frame(source)
        if (target, source) not in self._chains:
            self._chains[(target, source)] = self._search(target, source)
        return self._chains[(target, source)]

    def _search(self, target: str, source: str) -> list[tuple[str, str, bool]] | None:
        if target == source:
            return []
        if target not in self._neighbours or source not in self._neighbours:
            return None
        previous: dict[str, tuple[str, tuple[str, str]] | None] = {target: None}
        todo = deque([target])
        while todo:
            here = todo.popleft()
            if here == source:
                break
            for key in sorted(self._neighbours[here]):
                there = key[1] if key[0] == here else key[0]
                if there not in previous:
                    previous[there] = (here, key)
                    todo.append(there)
        if source not in previous:
            return None
        steps: list[tuple[str, str, bool]] = []
        node = source
        while previous[node] is not None:
            here, key = previous[node]
            steps.append((key[0], key[1], key[0] == here))
            node = here
        return steps[::-1]

    def lookup(self, target: str, source: str, stamp: int) -> np.ndarray | None:
        """``target_T_source`` (4, 4) at ``stamp`` ns; None if unconnected or a link has no sample then."""
        steps = self.chain(target, source)
        if steps is None:
            return None
        out = np.eye(4)
        for parent, child, forward in steps:
            T = self._links[(parent, child)].at(stamp)
            if T is None:
                return None
            out = out @ (T if forward else _inverse(T))
        return out

    def describe(self, target: str, source: str) -> list[dict[str, Any]]:
        """The chain from ``target`` to ``source`` for ``import.json``: each link, its kind and sample count."""
        out = []
        for parent, child, _ in self.chain(target, source) or []:
            link = self._links[(parent, child)]
            item: dict[str, Any] = {"parent": parent, "child": child, "kind": "static" if link.static else "dynamic",
                                    "samples": len(link._arrays()[0])}  # fmt: skip
            span = link.span()
            if span is not None:
                item["span"] = [_seconds(span[0]), _seconds(span[1])]
            out.append(item)
        return out


# --------------------------------------------------------------------------- message decoding


def _seconds(ns: int) -> float:
    """Nanoseconds as seconds; a division, so 10_100_000_000 ns reads 10.1, not 10.100000000000001."""
    return ns / 1e9


def _stamp_ns(header: Any) -> int:
    stamp = header.stamp
    sec = getattr(stamp, "sec", None)
    if sec is None:  # ROS 1 names them secs/nsecs in some typestores
        sec, nsec = stamp.secs, stamp.nsecs
    else:
        nsec = stamp.nanosec
    return int(sec) * 1_000_000_000 + int(nsec)


def _raw_pixels(msg: Any, channels: int, dtype: str, where: str) -> np.ndarray | None:
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    itemsize = np.dtype(dtype).itemsize
    data = np.frombuffer(bytes(msg.data) if not isinstance(msg.data, np.ndarray) else msg.data, dtype=np.uint8)
    row = w * channels * itemsize
    if h <= 0 or w <= 0 or step < row or data.size < h * step:
        return None  # the message's data does not hold its own size: a corrupt frame
    rows = data[: h * step].reshape(h, step)[:, :row]
    order = ">" if int(getattr(msg, "is_bigendian", 0)) and itemsize > 1 else "<"
    pixels = np.ascontiguousarray(rows).view(np.dtype(dtype).newbyteorder(order))
    return pixels.reshape(h, w, channels) if channels > 1 else pixels.reshape(h, w)


def decode_color_message(msg: Any, msgtype: str, where: str) -> tuple[np.ndarray, bytes | None] | None:
    """(H, W, 3) uint8 RGB of a colour message and its JPEG bytes when it is JPEG; None if the data is corrupt.

    A corrupt message (a truncated JPEG, bytes no decoder reads, too few
    pixels for its size) is one bad frame of a recording, which the import
    skips and counts; an encoding this module does not read is an error.

    Raises
    ------
    BagError
        The encoding is not supported (the message names ``where``: topic and stamp).
    """
    from tsm_kg.io.images import jpeg_complete

    cv2 = cv2_module()
    if msgtype == COMPRESSED:
        data = bytes(msg.data)
        if data[:2] == _JPEG and not jpeg_complete(data):
            return None  # libjpeg would decode a truncated file into grey with only a warning
        img = decode(data, cv2.IMREAD_COLOR)
        if img is None or img.ndim != 3:
            return None
        jpeg = data if data[:2] == _JPEG else None
        return cv2.cvtColor(img, cv2.COLOR_BGR2RGB), jpeg
    encoding = str(msg.encoding)
    channels = COLOR_ENCODINGS.get(encoding)
    if channels is None:
        raise BagError(f"{where}: colour encoding {encoding!r} is not supported "
                       f"(supported: {', '.join(COLOR_ENCODINGS)})")  # fmt: skip
    px = _raw_pixels(msg, channels, "u1", where)
    if px is None:
        return None
    if encoding == "mono8":
        return np.repeat(px[:, :, None], 3, axis=2), None
    rgb = px[:, :, :3] if encoding.startswith("rgb") else px[:, :, 2::-1]
    return np.ascontiguousarray(rgb), None


def decode_depth_message(msg: Any, msgtype: str, where: str) -> np.ndarray | None:
    """(h, w) uint16 millimetres of a depth message (0 = no depth); None if the data is corrupt.

    ``compressedDepth`` is image_transport's format: a 12-byte header (the
    format and two float quantisation parameters) before a PNG; ``16UC1``
    PNGs hold millimetres, ``32FC1`` ones quantised inverse depth
    ``v = A / d + B``, decoded as ``d = A / (v - B)``.

    Raises
    ------
    BagError
        The encoding or format is not supported.
    """
    cv2 = cv2_module()
    if msgtype == COMPRESSED:
        fmt = str(msg.format)
        data = bytes(msg.data)
        if "rvl" in fmt.lower():
            raise BagError(f"{where}: depth format {fmt!r} (RVL) is not supported; record compressedDepth png")
        encoding = fmt.split(";")[0].strip() or "16UC1"
        params: tuple[float, float] | None = None
        if data[:8] != _PNG and data[12:20] == _PNG:
            _, a, b = struct.unpack("<iff", data[:12])
            params, data = (a, b), data[12:]
        img = decode(data, cv2.IMREAD_UNCHANGED)
        if img is None:
            return None
        if img.ndim != 2 or img.dtype != np.uint16:
            raise BagError(f"{where}: compressed depth (format {fmt!r}) is not a 16-bit single-channel PNG")
        if encoding in ("16UC1", "mono16"):
            return img
        if encoding == "32FC1":
            if params is None:
                raise BagError(f"{where}: compressedDepth 32FC1 without its quantisation header")
            a, b = params
            v = img.astype(np.float64)
            with np.errstate(divide="ignore", invalid="ignore"):
                metres = np.where(img > 0, a / (v - b), 0.0)
            return _millimetres(metres)
        raise BagError(f"{where}: compressed depth encoding {encoding!r} is not supported (16UC1, 32FC1)")
    encoding = str(msg.encoding)
    scale = DEPTH_ENCODINGS.get(encoding)
    if scale is None:
        raise BagError(f"{where}: depth encoding {encoding!r} is not supported "
                       f"(supported: {', '.join(DEPTH_ENCODINGS)})")  # fmt: skip
    px = _raw_pixels(msg, 1, "f4" if encoding == "32FC1" else "u2", where)
    if px is None:
        return None
    if encoding == "32FC1":
        return _millimetres(px.astype(np.float64))
    return px.astype(np.uint16)


def _millimetres(metres: np.ndarray) -> np.ndarray:
    mm = np.rint(np.asarray(metres, dtype=np.float64) * DEPTH_SCALE)
    ok = np.isfinite(mm) & (mm > 0) & (mm <= 65535)
    return np.where(ok, mm, 0).astype(np.uint16)


def grid_from_message(msg: Any, where: str):
    """A :class:`~tsm_kg.model.grid.OccupancyGrid` from a ``nav_msgs/OccupancyGrid``.

    Cells -1 are unknown, 0..25 free and 65..100 occupied (``map_saver``'s
    thresholds), anything between unknown. The message's row 0 is the bottom
    of the map; the grid's row 0 is the top.

    Raises
    ------
    BagError
        The origin is rotated (a yaw other than 0) or the data does not fill
        width x height cells.
    """
    from tsm_kg.model.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid

    info = msg.info
    w, h = int(info.width), int(info.height)
    data = np.asarray(msg.data, dtype=np.int8).reshape(-1)
    if w <= 0 or h <= 0 or data.size != w * h:
        raise BagError(f"{where}: occupancy grid has {data.size} cells for width {w} x height {h}")
    o = info.origin.orientation
    yaw = math.atan2(2 * (o.w * o.z + o.x * o.y), 1 - 2 * (o.y * o.y + o.z * o.z))
    if abs(yaw) > 1e-6 or abs(o.x) > 1e-6 or abs(o.y) > 1e-6:
        raise BagError(f"{where}: the map origin is rotated (yaw {math.degrees(yaw):.3f} degrees); only yaw 0 is supported")
    cells = data.reshape(h, w)[::-1]
    state = np.full(cells.shape, UNKNOWN, dtype=np.int8)
    state[(cells >= 0) & (cells <= MAP_FREE_MAX)] = FREE
    state[cells >= MAP_OCCUPIED_MIN] = OCCUPIED
    # the message's float32, as the shortest decimal that reads back to it (0.05, not 0.05000000074505806)
    resolution = float(str(np.float32(info.resolution)))
    if not (math.isfinite(resolution) and resolution > 0):
        raise BagError(f"{where}: map resolution {resolution!r} is not positive")
    return OccupancyGrid(state, resolution, (float(info.origin.position.x), float(info.origin.position.y)), where)


def _intrinsics(msg: Any, where: str) -> np.ndarray:
    k = getattr(msg, "k", None)
    if k is None:
        k = msg.K  # ROS 1 field names are upper case
    K = np.asarray(k, dtype=np.float64).reshape(3, 3)
    if not (np.all(np.isfinite(K)) and K[0, 0] > 0 and K[1, 1] > 0):
        raise BagError(f"{where}: camera info has no calibration (fx {K[0, 0]}, fy {K[1, 1]})")
    out = np.eye(3)
    out[0, 0], out[1, 1], out[0, 2], out[1, 2] = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    return out


def _distortion(msg: Any) -> list[float]:
    d = getattr(msg, "d", None)
    if d is None:
        d = getattr(msg, "D", [])
    return [float(v) for v in d]


# --------------------------------------------------------------------------- the import


@dataclass(frozen=True)
class BagOptions:
    """What :func:`import_bag` reads; the fields are the options of ``tsm-kg import-bag``.

    Attributes
    ----------
    rgb, depth : str
        The colour and depth topics (``Image`` or ``CompressedImage``).
    camera_info : str, optional
        The colour camera's ``CameraInfo`` topic; default ``<rgb namespace>/camera_info``.
    depth_camera_info : str, optional
        The depth camera's; default ``<depth namespace>/camera_info`` when the
        bag has it, else the colour intrinsics scaled to the depth resolution
        (depth registered to colour).
    map_topic : str, optional
        The ``OccupancyGrid`` topic; when None, ``/map`` is read if the bag has it.
    map_frame, base_frame : str
        The tf frames of the map and of the robot base.
    camera_frame : str, optional
        The camera's optical frame; default the colour messages' ``frame_id``.
    max_dt : float
        Seconds: the largest colour/depth stamp difference of a pair.
    color_format : {"jpg", "png"}
        How colour frames are written.
    log_interval : float, optional
        Seconds between ``trajectory.csv`` rows, sampled from the first to the
        last frame; default one row per frame with a pose.
    """

    rgb: str
    depth: str
    camera_info: str | None = None
    depth_camera_info: str | None = None
    map_topic: str | None = None
    map_frame: str = "map"
    base_frame: str = "base_link"
    camera_frame: str | None = None
    max_dt: float = 0.02
    color_format: str = "jpg"
    log_interval: float | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.max_dt, (int, float)) and math.isfinite(self.max_dt) and self.max_dt >= 0):
            raise BagError(f"--max-dt must be a number of seconds >= 0, got {self.max_dt!r}")
        if self.color_format not in ("jpg", "png"):
            raise BagError(f"colour format must be 'jpg' or 'png', got {self.color_format!r}")
        if self.log_interval is not None and not (math.isfinite(self.log_interval) and self.log_interval > 0):
            raise BagError(f"--log-interval must be a positive number of seconds, got {self.log_interval!r}")


@dataclass(frozen=True)
class BagImport:
    """What :func:`import_bag` did: the folder it wrote and the report it wrote there as ``import.json``."""

    out_dir: Path
    report: dict[str, Any]

    def format(self) -> str:
        """A few lines for the command line."""
        r = self.report
        f = r["frames"]
        lines = [
            f"imported {r['bag']}: {f['written']} frames ({f['no_pose']} without a pose, {f['corrupt']} corrupt), "
            f"{f['color_unmatched']} colour and {f['depth_unmatched']} depth messages unpaired",
            f"  camera pose: {' -> '.join(r['tf']['camera_chain'])}",
        ]
        if r["map"] is not None:
            m = r["map"]
            lines.append(f"  map: {m['topic']} {m['size'][0]}x{m['size'][1]} cells at {m['resolution']} m")
        lines.append(f"wrote: {self.out_dir}")
        return "\n".join(lines)


def _open_reader(path: Path):
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.typesys import Stores, get_typestore

    if not path.exists():
        raise BagError(f"{path}: bag not found")
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.LATEST))
        reader.open()
    except (AnyReaderError, FileNotFoundError, OSError, ValueError, KeyError) as exc:
        raise BagError(f"{path}: cannot be read as a ROS 1 or ROS 2 bag ({' '.join(str(exc).split())})") from None
    return reader


def _bag_format(path: Path, reader: Any) -> str:
    if not reader.is2:
        return "rosbag1"
    if path.suffix == ".mcap" or any(p.suffix == ".mcap" for p in path.glob("*.mcap")):
        return "rosbag2-mcap"
    return "rosbag2-sqlite3"


def _topic_table(reader: Any) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for c in reader.connections:
        item = out.setdefault(c.topic, {"type": c.msgtype, "messages": 0})
        item["messages"] += int(c.msgcount)
    return dict(sorted(out.items()))


def _namespace_sibling(topic: str, name: str) -> str:
    """``name`` in the namespace of an image topic, as image_transport pairs a camera_info with its image.

    >>> _namespace_sibling("/camera/color/image_raw/compressed", "camera_info")
    '/camera/color/camera_info'
    """
    for transport in ("/compressed", "/compressedDepth"):
        if topic.endswith(transport):
            topic = topic[: -len(transport)]
    head = topic.rsplit("/", 1)[0]
    return f"{head}/{name}" if head else f"/{name}"


def _connections(reader: Any, topic: str, types: Iterable[str], path: Path, what: str) -> list[Any]:
    conns = [c for c in reader.connections if c.topic == topic]
    if not conns:
        known = ", ".join(sorted({c.topic for c in reader.connections})) or "none"
        raise BagError(f"{path}: no topic {topic!r} for the {what} (topics: {known})")
    types = tuple(types)
    bad = sorted({c.msgtype for c in conns if c.msgtype not in types})
    if bad:
        raise BagError(f"{path}: topic {topic!r} ({what}) carries {', '.join(bad)}, expected {' or '.join(types)}")
    return conns


def _where(topic: str, stamp: int) -> str:
    return f"topic {topic} message at {_seconds(stamp):.9f} s"


def _pair(color: Sequence[int], depth: Sequence[int], max_dt_ns: int) -> list[tuple[int, int]]:
    """One-to-one colour/depth pairs by nearest stamp within ``max_dt_ns``, as (colour rank, depth rank).

    Candidate pairs (each colour message with its nearest depth messages on
    either side) are taken in order of their time difference; a message
    already paired is skipped.
    """
    order = np.argsort(np.asarray(depth, dtype=np.int64), kind="stable")
    ds = np.asarray(depth, dtype=np.int64)[order]
    cands: list[tuple[int, int, int]] = []
    for ci, t in enumerate(color):
        j = int(np.searchsorted(ds, t))
        for k in (j - 2, j - 1, j, j + 1):
            if 0 <= k < len(ds):
                dt = abs(int(ds[k]) - int(t))
                if dt <= max_dt_ns:
                    cands.append((dt, ci, int(order[k])))
    cands.sort()
    used_c: set[int] = set()
    used_d: set[int] = set()
    pairs = []
    for _, ci, di in cands:
        if ci in used_c or di in used_d:
            continue
        used_c.add(ci)
        used_d.add(di)
        pairs.append((ci, di))
    return sorted(pairs, key=lambda p: (color[p[0]], p[0]))


def _matrix_text(M: np.ndarray) -> str:
    def num(x: float) -> str:
        return "-inf" if x == -math.inf else repr(float(x))

    return "\n".join(" ".join(num(x) for x in row) for row in np.asarray(M, dtype=np.float64)) + "\n"


def _intrinsic_file(K: np.ndarray) -> str:
    M = np.eye(4)
    M[:3, :3] = K
    return _matrix_text(M)


def _encode(ext: str, img: np.ndarray, params: list[int] | None = None) -> bytes:
    ok, buf = cv2_module().imencode(ext, img, params or [])
    if not ok:  # pragma: no cover - OpenCV encodes every uint8/uint16 image it is given here
        raise BagError(f"OpenCV could not encode a {img.dtype} {img.shape} image as {ext}")
    return buf.tobytes()


def _scaled(K: np.ndarray, from_size: tuple[int, int], to_size: tuple[int, int]) -> np.ndarray:
    from tsm_kg.model.frame import scale_intrinsics

    return scale_intrinsics(K, to_size[0] / from_size[0], to_size[1] / from_size[1])


def import_bag(
    bag: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    options: BagOptions,
    *,
    progress: bool = True,
) -> BagImport:
    """Import a ROS bag into the folder of FORMATS.md 8 (see the module docstring).

    Parameters
    ----------
    bag : path-like
        A ROS 1 ``.bag`` file, a ROS 2 bag folder, or a ``.db3``/``.mcap`` file.
    out_dir : path-like
        The folder to write; replaced as a whole, and only when the import succeeds.
    options : BagOptions
    progress : bool
        Show progress bars.

    Returns
    -------
    BagImport

    Raises
    ------
    BagError
        The bag cannot be read; a topic is missing or carries the wrong
        type; an encoding is not supported; no transform joins the map frame
        to the camera or base frame; no colour/depth pair falls within
        ``max_dt`` or under the transforms.
    """
    from tqdm import tqdm

    path = Path(bag)
    opt = options
    reader = _open_reader(path)
    try:
        if opt.rgb == opt.depth:
            raise BagError(f"{path}: --rgb and --depth name the same topic {opt.rgb!r}")
        rgb = _connections(reader, opt.rgb, (IMAGE, COMPRESSED), path, "colour images (--rgb)")
        depth = _connections(reader, opt.depth, (IMAGE, COMPRESSED), path, "depth images (--depth)")
        info_topic = opt.camera_info or _namespace_sibling(opt.rgb, "camera_info")
        if opt.camera_info is None and not any(c.topic == info_topic for c in reader.connections):
            raise BagError(f"{path}: no camera info for {opt.rgb} (no topic {info_topic}); give --camera-info TOPIC")
        info = _connections(reader, info_topic, (CAMERA_INFO,), path, "colour camera info (--camera-info)")
        dinfo_topic = opt.depth_camera_info or _namespace_sibling(opt.depth, "camera_info")
        dinfo: list[Any] = []
        if opt.depth_camera_info is not None or any(c.topic == dinfo_topic for c in reader.connections):
            dinfo = _connections(reader, dinfo_topic, (CAMERA_INFO,), path, "depth camera info")
        map_topic = opt.map_topic or "/map"
        grid_conns: list[Any] = []
        if opt.map_topic is not None or any(c.topic == map_topic for c in reader.connections):
            grid_conns = _connections(reader, map_topic, (OCCUPANCY_GRID,), path, "map (--map-topic)")
        tf_conns = [c for c in reader.connections if c.topic in TF_TOPICS and c.msgtype in TF_TYPES]
        if not tf_conns:
            raise BagError(f"{path}: no tf2_msgs/TFMessage on /tf or /tf_static: the camera poses cannot be found")

        # pass 1: transforms, intrinsics and the map
        tf = TfBuffer()
        K = Kd = None
        info_msg: dict[str, Any] = {}
        dinfo_msg: dict[str, Any] = {}
        grid_msg = None
        grid_count = 0
        small = list({id(c): c for c in tf_conns + info + dinfo + grid_conns}.values())
        for conn, _, raw in reader.messages(connections=small):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic in TF_TOPICS:
                static = conn.topic == "/tf_static"
                for t in msg.transforms:
                    tr, q = t.transform.translation, t.transform.rotation
                    tf.add(t.header.frame_id, t.child_frame_id, _stamp_ns(t.header), (tr.x, tr.y, tr.z),
                           (q.x, q.y, q.z, q.w), static=static)  # fmt: skip
            elif conn.topic == info_topic:
                if K is None:
                    K = _intrinsics(msg, f"topic {conn.topic}")
                    info_msg = {"topic": conn.topic, "frame_id": msg.header.frame_id, "size": [int(msg.width), int(msg.height)],
                                "distortion_model": msg.distortion_model, "distortion": _distortion(msg)}  # fmt: skip
            elif dinfo and conn.topic == dinfo_topic:
                if Kd is None:
                    Kd = _intrinsics(msg, f"topic {conn.topic}")
                    dinfo_msg = {"topic": conn.topic, "frame_id": msg.header.frame_id, "size": [int(msg.width), int(msg.height)]}
            else:
                grid_msg, grid_count = msg, grid_count + 1
        if K is None:
            raise BagError(f"{path}: topic {info_topic!r} has no messages: no intrinsics for the colour camera")

        # pass 2: the stamps (and frame ids) of the images, for pairing
        images = rgb + depth
        stamps: dict[str, list[int]] = {"color": [], "depth": []}
        frame_ids: set[str] = set()
        n_images = sum(int(c.msgcount) for c in images)
        with tqdm(total=n_images, desc="import-bag: stamps", unit="msg", disable=not progress, leave=False) as bar:
            for conn, _, raw in reader.messages(connections=images):
                msg = reader.deserialize(raw, conn.msgtype)
                kind = "color" if conn.topic == opt.rgb else "depth"
                stamps[kind].append(_stamp_ns(msg.header))
                if kind == "color":
                    frame_ids.add(_frame(msg.header.frame_id))
                bar.update(1)
        if not stamps["color"]:
            raise BagError(f"{path}: topic {opt.rgb!r} has no messages")
        if not stamps["depth"]:
            raise BagError(f"{path}: topic {opt.depth!r} has no messages")
        pairs = _pair(stamps["color"], stamps["depth"], int(round(opt.max_dt * 1e9)))
        if not pairs:
            raise BagError(f"{path}: no colour message on {opt.rgb} has a depth message on {opt.depth} within "
                           f"--max-dt {opt.max_dt} s ({len(stamps['color'])} colour, {len(stamps['depth'])} depth)")

        camera = _frame(opt.camera_frame) if opt.camera_frame else None
        if camera is None:
            named = sorted(f for f in frame_ids if f)
            if len(named) != 1:
                what = "no header.frame_id" if not named else f"several frame ids {named}"
                raise BagError(f"{path}: colour messages on {opt.rgb} carry {what}; give --camera-frame FRAME")
            camera = named[0]
        map_frame, base = _frame(opt.map_frame), _frame(opt.base_frame)
        for frame, what in ((camera, "camera"), (base, "base")):
            if tf.chain(map_frame, frame) is None:
                known = ", ".join(tf.frames()) or "none"
                raise BagError(f"{path}: no transform between frames {map_frame!r} (--map-frame) and {frame!r} "
                               f"({what}) in /tf and /tf_static (frames: {known})")  # fmt: skip

        # poses of the pairs, before any file is written
        c_stamps = stamps["color"]
        poses = [tf.lookup(map_frame, camera, c_stamps[ci]) for ci, _ in pairs]
        if all(p is None for p in poses):
            raise BagError(f"{path}: no colour frame falls within the span of the transforms from {map_frame!r} "
                           f"to {camera!r}: {json.dumps(tf.describe(map_frame, camera))}")
        grid = grid_from_message(grid_msg, f"topic {map_topic}") if grid_msg is not None else None
        if grid_msg is not None:
            frame = _frame(grid_msg.header.frame_id)
            if frame and frame != map_frame:
                raise BagError(f"{path}: the map on {map_topic} is in frame {frame!r}, not the map frame "
                               f"{map_frame!r} (--map-frame)")  # fmt: skip

        frame_of_color = {ci: k for k, (ci, _) in enumerate(pairs)}
        frame_of_depth = {di: k for k, (_, di) in enumerate(pairs)}
        out = Path(out_dir)
        report: dict[str, Any] = {}
        with atomic_dir(out) as tmp:
            for sub in ("color", "depth", "pose", "intrinsic"):
                (tmp / sub).mkdir()
            result = _write_frames(reader, rgb, depth, frame_of_color, frame_of_depth, poses, tmp, opt, progress)
            color_size, depth_size, color_enc, depth_enc, corrupt = result
            kept = [k for k in range(len(pairs)) if k not in corrupt]
            if not kept:
                raise BagError(f"{path}: none of the {len(pairs)} colour/depth pairs on {opt.rgb} and {opt.depth} "
                               f"could be decoded")  # fmt: skip
            if tuple(info_msg["size"]) not in ((0, 0), color_size):
                raise BagError(f"{path}: camera info on {info_msg['topic']} is for {info_msg['size'][0]}x"
                               f"{info_msg['size'][1]} images, colour images on {opt.rgb} are "
                               f"{color_size[0]}x{color_size[1]}")  # fmt: skip
            if Kd is not None and tuple(dinfo_msg["size"]) not in ((0, 0), depth_size):
                raise BagError(f"{path}: camera info on {dinfo_msg['topic']} is for {dinfo_msg['size'][0]}x"
                               f"{dinfo_msg['size'][1]} images, depth images on {opt.depth} are "
                               f"{depth_size[0]}x{depth_size[1]}")  # fmt: skip
            depth_K = Kd if Kd is not None else _scaled(K, color_size, depth_size)
            (tmp / "intrinsic" / "intrinsic_color.txt").write_text(_intrinsic_file(K), encoding="utf-8")
            (tmp / "intrinsic" / "intrinsic_depth.txt").write_text(_intrinsic_file(depth_K), encoding="utf-8")
            # a corrupt pair leaves a gap in the frame numbers; timestamps.txt lists the frames there are
            times = [c_stamps[pairs[k][0]] for k in kept]
            (tmp / "timestamps.txt").write_text("".join(f"{_seconds(t)!r}\n" for t in times), encoding="utf-8")
            rows = _trajectory(tf, map_frame, base, times, opt.log_interval)
            if not rows:
                raise BagError(f"{path}: the transforms from {map_frame!r} to the base frame {base!r} cover no "
                               f"frame's time: {json.dumps(tf.describe(map_frame, base))}")
            _write_trajectory(rows, tmp / "trajectory.csv")
            if grid is not None:
                from tsm_kg.io.rosmap import write_map

                write_map(grid, tmp / "map.yaml")
            no_pose = sum(poses[k] is None for k in kept)
            report = {
                "bag": str(path),
                "format": _bag_format(path, reader),
                "topics": _topic_table(reader),
                "color": {"topic": opt.rgb, "type": rgb[0].msgtype, "encoding": color_enc,
                          "size": list(color_size), "messages": len(c_stamps)},
                "depth": {"topic": opt.depth, "type": depth[0].msgtype, "encoding": depth_enc,
                          "size": list(depth_size), "messages": len(stamps["depth"])},
                "camera_info": info_msg,
                "depth_camera_info": dinfo_msg or "colour intrinsics scaled to the depth resolution",
                "frames": {
                    "written": len(kept),
                    "no_pose": no_pose,
                    "corrupt": len(corrupt),
                    "color_unmatched": len(c_stamps) - len(pairs),
                    "depth_unmatched": len(stamps["depth"]) - len(pairs),
                    "max_dt": opt.max_dt,
                    "largest_pair_dt": _seconds(max(abs(c_stamps[ci] - stamps["depth"][di]) for ci, di in pairs)),
                    "color_format": opt.color_format,
                },
                "time_span": [_seconds(times[0]), _seconds(times[-1])],
                "tf": {
                    "map_frame": map_frame,
                    "camera_frame": camera,
                    "base_frame": base,
                    "camera_chain": [map_frame] + [c if f else p for p, c, f in tf.chain(map_frame, camera)],
                    "camera_links": tf.describe(map_frame, camera),
                    "base_chain": [map_frame] + [c if f else p for p, c, f in tf.chain(map_frame, base)],
                    "messages": dict(tf.counts),
                },
                "trajectory": {"rows": len(rows), "log_interval": opt.log_interval,
                               "median_interval": float(np.median(np.diff([r[0] for r in rows]))) if len(rows) > 1 else None},
                "map": None if grid is None else {
                    "topic": map_topic, "messages": grid_count, "size": [grid.width, grid.height],
                    "resolution": grid.resolution, "origin": list(grid.origin),
                },
            }  # fmt: skip
            (tmp / "import.json").write_text(json.dumps(report, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    finally:
        reader.close()
    return BagImport(out, report)


def _write_frames(reader, rgb, depth, frame_of_color, frame_of_depth, poses, tmp: Path, opt: BagOptions,
                  progress: bool) -> tuple[tuple[int, int], tuple[int, int], str, str, set[int]]:  # fmt: skip
    """Decode and write every paired frame: the colour and depth sizes and encodings seen, the corrupt pairs."""
    from tqdm import tqdm

    cv2 = cv2_module()
    # A pair's two messages are close in the bag, so few images wait for their partner.
    waiting: dict[str, dict[int, Any]] = {"color": {}, "depth": {}}
    sizes: dict[str, set[tuple[int, int]]] = {"color": set(), "depth": set()}
    encodings: dict[str, set[str]] = {"color": set(), "depth": set()}
    ranks = {"color": 0, "depth": 0}
    corrupt: set[int] = set()

    def write(k: int, color: tuple[np.ndarray, bytes | None] | None, mm: np.ndarray | None) -> None:
        if color is None or mm is None:
            corrupt.add(k)
            return
        rgb_img, jpeg = color
        if opt.color_format == "jpg":
            data = jpeg if jpeg is not None else _encode(".jpg", cv2.cvtColor(rgb_img, cv2.COLOR_RGB2BGR),
                                                         [cv2.IMWRITE_JPEG_QUALITY, 95])  # fmt: skip
            (tmp / "color" / f"{k}.jpg").write_bytes(data)
        else:
            (tmp / "color" / f"{k}.png").write_bytes(_encode(".png", cv2.cvtColor(rgb_img, cv2.COLOR_RGB2BGR)))
        (tmp / "depth" / f"{k}.png").write_bytes(_encode(".png", mm))
        pose = poses[k] if poses[k] is not None else np.full((4, 4), -np.inf)
        (tmp / "pose" / f"{k}.txt").write_text(_matrix_text(pose), encoding="utf-8")

    with tqdm(total=len(frame_of_color), desc="import-bag: frames", unit="frame", disable=not progress) as bar:
        for conn, _, raw in reader.messages(connections=rgb + depth):
            kind = "color" if conn.topic == opt.rgb else "depth"
            rank = ranks[kind]
            ranks[kind] += 1
            k = (frame_of_color if kind == "color" else frame_of_depth).get(rank)
            if k is None:
                continue  # an unpaired message is not decoded
            msg = reader.deserialize(raw, conn.msgtype)
            where = _where(conn.topic, _stamp_ns(msg.header))
            encodings[kind].add(str(msg.format if conn.msgtype == COMPRESSED else msg.encoding))
            if kind == "color":
                image = decode_color_message(msg, conn.msgtype, where)
                if image is not None:
                    sizes["color"].add((image[0].shape[1], image[0].shape[0]))
            else:
                image = decode_depth_message(msg, conn.msgtype, where)
                if image is not None:
                    sizes["depth"].add((image.shape[1], image.shape[0]))
            other = "depth" if kind == "color" else "color"
            if k in waiting[other]:
                partner = waiting[other].pop(k)
                write(k, *((image, partner) if kind == "color" else (partner, image)))
                bar.update(1)
            else:
                waiting[kind][k] = image
            for what, topic in (("color", opt.rgb), ("depth", opt.depth)):
                if len(sizes[what]) > 1:
                    seen = ", ".join(f"{w}x{h}" for w, h in sorted(sizes[what]))
                    raise BagError(f"topic {topic}: images change size within the recording ({seen})")
    if waiting["color"] or waiting["depth"]:  # pragma: no cover - every paired rank is visited once
        raise BagError("internal: some paired images were never written")
    color_size = sizes["color"].pop() if sizes["color"] else (0, 0)
    depth_size = sizes["depth"].pop() if sizes["depth"] else (0, 0)
    return (color_size, depth_size, ", ".join(sorted(encodings["color"])), ", ".join(sorted(encodings["depth"])),
            corrupt)  # fmt: skip


def _trajectory(tf: TfBuffer, map_frame: str, base: str, frame_times: Sequence[int],
                interval: float | None) -> list[tuple[float, float, float, float]]:  # fmt: skip
    """Rows ``(t, x, y, yaw)`` of the base in the map frame, yaw unwrapped to run on continuously."""
    if interval is None:
        times = list(frame_times)
    else:
        step = int(round(interval * 1e9))
        times = list(range(int(frame_times[0]), int(frame_times[-1]) + 1, step))
    rows = []
    for t in times:
        T = tf.lookup(map_frame, base, t)
        if T is None:
            continue
        rows.append((_seconds(t), float(T[0, 3]), float(T[1, 3]), math.atan2(T[1, 0], T[0, 0])))
    seen: set[float] = set()
    unique = []
    for row in rows:  # the log's timestamps must increase; equal frame stamps give one row
        if row[0] not in seen:
            seen.add(row[0])
            unique.append(row)
    if not unique:
        return []
    yaws = np.unwrap([r[3] for r in unique])
    return [(t, x, y, float(yaw)) for (t, x, y, _), yaw in zip(unique, yaws)]


def _write_trajectory(rows: Sequence[tuple[float, float, float, float]], path: Path) -> None:
    from tsm_kg.io import explog

    log = explog.ExplorationLog(tuple(r[0] for r in rows), tuple(r[1] for r in rows), tuple(r[2] for r in rows),
                                tuple(r[3] for r in rows))  # fmt: skip
    path.write_text(explog.dumps(log), encoding="utf-8")

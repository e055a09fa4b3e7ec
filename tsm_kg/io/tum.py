"""RGB-D sequences in the TUM RGB-D benchmark layout: read as a stream of frames.

A TUM sequence folder holds ``rgb.txt`` and ``depth.txt`` (lines
``timestamp filename``, ``#`` comments), the images they name (colour PNG,
depth uint16 PNG in units of 1/5000 m, 0 = no depth) and ``groundtruth.txt``
(lines ``timestamp tx ty tz qx qy qz qw``: the colour camera's optical centre
and orientation in the world). Colour and depth are registered, 640x480.

Frames are associated as the benchmark's own ``associate.py`` does: each
colour image takes the depth image nearest in time if it is within
``max_difference`` (0.02 s), each depth image serving at most one colour
image (closest pairs first); the pose is the ground-truth sample nearest the
colour timestamp, also within ``max_difference``. Colour images without a
depth partner count as ``missing_depth``, without a pose as ``no_pose``;
corrupt images are skipped and counted as in :mod:`tsm_kg.io.scannet`.

Intrinsics: the published calibration of the Freiburg camera named in the
folder (``freiburg1``, ``freiburg2``, ``freiburg3``; see :data:`TUM_INTRINSICS`),
else the ROS default (525, 525, 319.5, 239.5), unless given.

Examples
--------
>>> associate([0.0, 0.033, 0.066], [0.001, 0.04, 0.2])
[(0, 0), (1, 1)]
"""

from __future__ import annotations

import os
import re
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from tsm_kg.errors import SequenceError
from tsm_kg.io.files import read_text
from tsm_kg.io.images import decode_color, decode_depth, read_bytes
from tsm_kg.io.scannet import SequenceStats, SequenceWarning, check_size
from tsm_kg.model.frame import Frame, intrinsics

__all__ = ["TumSequence", "TUM_INTRINSICS", "TUM_DEPTH_SCALE", "associate", "quaternion_pose", "read_tum_list"]

#: TUM depth PNGs hold 5000 units per metre.
TUM_DEPTH_SCALE = 5000.0

#: fx, fy, cx, cy of the TUM cameras (the benchmark's published calibration) and the ROS default.
TUM_INTRINSICS: dict[str, tuple[float, float, float, float]] = {
    "freiburg1": (517.3, 516.5, 318.6, 255.3),
    "freiburg2": (520.9, 521.0, 325.1, 249.7),
    "freiburg3": (535.4, 539.2, 320.1, 247.6),
    "default": (525.0, 525.0, 319.5, 239.5),
}


def read_tum_list(path: str | os.PathLike[str], min_fields: int) -> list[tuple[float, list[str]]]:
    """Lines ``timestamp field...`` of a TUM list file, ``#`` comments and blank lines skipped.

    Raises
    ------
    SequenceError
        If the file is missing, a line has fewer than ``min_fields`` fields
        after the timestamp, or a timestamp is not a number.
    """
    path = Path(path)
    lines = read_text(path, "TUM list file", error=SequenceError, missing="file not found").splitlines()
    out = []
    for n, line in enumerate(lines, start=1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        cells = line.replace(",", " ").split()
        if len(cells) < 1 + min_fields:
            raise SequenceError(f"{path}: line {n}: expected a timestamp and {min_fields} field(s), got {line!r}")
        try:
            stamp = float(cells[0])
        except ValueError:
            raise SequenceError(f"{path}: line {n}: timestamp {cells[0]!r} is not a number") from None
        out.append((stamp, cells[1:]))
    return out


def associate(first: Sequence[float], second: Sequence[float], max_difference: float = 0.02) -> list[tuple[int, int]]:
    """One-to-one pairs ``(i, j)`` of timestamps within ``max_difference``, closest pairs first.

    The rule of the TUM benchmark's ``associate.py``; pairs come back sorted by ``i``.
    """
    a = np.asarray(first, dtype=np.float64)
    b = np.sort(np.asarray(second, dtype=np.float64))
    order = np.argsort(np.asarray(second, dtype=np.float64), kind="stable")
    candidates = []
    for i, t in enumerate(a):
        lo = np.searchsorted(b, t - max_difference, side="left")
        hi = np.searchsorted(b, t + max_difference, side="right")
        for k in range(lo, hi):
            candidates.append((abs(b[k] - t), i, int(order[k])))
    candidates.sort()
    used_a: set[int] = set()
    used_b: set[int] = set()
    pairs = []
    for _, i, j in candidates:
        if i not in used_a and j not in used_b:
            used_a.add(i)
            used_b.add(j)
            pairs.append((i, j))
    return sorted(pairs)


def quaternion_pose(t: Sequence[float], q: Sequence[float]) -> np.ndarray:
    """(4, 4) pose from a translation and a unit quaternion ``(qx, qy, qz, qw)`` (normalised here).

    >>> quaternion_pose([1, 2, 3], [0, 0, 0, 1])[:3, 3].tolist()
    [1.0, 2.0, 3.0]
    """
    x, y, z, w = (float(c) for c in q)
    n = np.sqrt(x * x + y * y + z * z + w * w)
    if not np.isfinite(n) or n == 0:
        raise ValueError(f"quaternion {tuple(q)} has no direction")
    x, y, z, w = x / n, y / n, z / n, w / n
    T = np.eye(4)
    T[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    T[:3, 3] = [float(c) for c in t]
    return T


class TumSequence:
    """A TUM RGB-D sequence folder, read as a stream of :class:`~tsm_kg.perception.geometry.Frame`.

    Parameters
    ----------
    path : path-like
        The sequence folder (with ``rgb.txt``, ``depth.txt``, ``groundtruth.txt``).
    camera_intrinsics : (fx, fy, cx, cy) or (3, 3) array, optional
        Overrides the calibration chosen from the folder name.
    max_difference : float
        Association tolerance in seconds (0.02).
    depth_scale : float
        Depth units per metre (5000).

    Attributes
    ----------
    indices : list[int]
        Frame index = rank of the colour image in ``rgb.txt``.
    label_names, align, stats
        As :class:`tsm_kg.io.scannet.ScanNetSequence` (TUM has no labels or align: ``{}`` and None).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        camera_intrinsics: Sequence[float] | np.ndarray | None = None,
        max_difference: float = 0.02,
        depth_scale: float = TUM_DEPTH_SCALE,
    ) -> None:
        self.path = Path(path)
        if not self.path.is_dir():
            raise SequenceError(f"{self.path}: sequence folder not found")
        self.max_difference = float(max_difference)
        self.depth_scale = float(depth_scale)
        self._given = camera_intrinsics is not None
        self._checked: set[tuple[int, int]] = set()
        self.color_intrinsics = self._intrinsics(camera_intrinsics)
        self.depth_intrinsics = self.color_intrinsics
        self.label_names: dict[int, str] = {}
        self.align: np.ndarray | None = None
        rgb = read_tum_list(self.path / "rgb.txt", 1)
        depth = read_tum_list(self.path / "depth.txt", 1)
        gt_path = self.path / "groundtruth.txt"
        gt = read_tum_list(gt_path, 7)
        self._rgb = [(t, cells[0]) for t, cells in rgb]
        self._depth_files = [cells[0] for _, cells in depth]
        pairs = associate([t for t, _ in rgb], [t for t, _ in depth], self.max_difference)
        self._depth_of = dict(pairs)
        self._gt_t = np.array([t for t, _ in gt], dtype=np.float64)
        self._gt_order = np.argsort(self._gt_t, kind="stable")
        self._gt_sorted = self._gt_t[self._gt_order]
        self._gt: list[np.ndarray] = []
        for n, (_, cells) in enumerate(gt):
            try:
                vals = [float(c) for c in cells[:7]]
                self._gt.append(quaternion_pose(vals[:3], vals[3:7]))
            except ValueError as exc:
                raise SequenceError(f"{gt_path}: ground-truth entry {n + 1}: {exc}") from None
        self.indices = list(range(len(self._rgb)))
        self.stats = SequenceStats()

    def _intrinsics(self, given: Sequence[float] | np.ndarray | None) -> np.ndarray:
        if given is not None:
            arr = np.asarray(given, dtype=np.float64)
            if arr.shape == (3, 3):
                return arr
            if arr.shape == (4,):
                return intrinsics(*arr)
            raise SequenceError(f"camera_intrinsics must be (fx, fy, cx, cy) or 3x3, got shape {arr.shape}")
        match = re.search(r"freiburg([123])", self.path.name)
        return intrinsics(*TUM_INTRINSICS[f"freiburg{match.group(1)}" if match else "default"])

    def __len__(self) -> int:
        return len(self._rgb)

    def __repr__(self) -> str:
        return f"TumSequence({str(self.path)!r}, {len(self)} frames)"

    def pose_at(self, stamp: float) -> np.ndarray | None:
        """Ground-truth pose nearest ``stamp`` within ``max_difference``, else None."""
        if self._gt_sorted.size == 0:
            return None
        k = int(np.searchsorted(self._gt_sorted, stamp))
        best = None
        for c in (k - 1, k):
            if 0 <= c < self._gt_sorted.size:
                d = abs(self._gt_sorted[c] - stamp)
                if d <= self.max_difference and (best is None or d < best[0]):
                    best = (d, c)
        if best is None:
            return None
        pose = self._gt[int(self._gt_order[best[1]])]
        return pose if np.all(np.isfinite(pose)) else None

    def __iter__(self) -> Iterator[Frame]:
        return self.frames()

    def frames(self) -> Iterator[Frame]:
        """Yield associated frames in ``rgb.txt`` order, skipping and counting the rest."""
        self.stats = SequenceStats()
        warned = False
        for index, (stamp, name) in enumerate(self._rgb):
            self.stats.seen += 1
            problem = None
            pose = self.pose_at(stamp)
            if pose is None:
                self.stats.no_pose += 1
                continue
            if index not in self._depth_of:
                self.stats.missing_depth += 1
                continue
            cpath = self.path / name
            dpath = self.path / self._depth_files[self._depth_of[index]]
            cdata = read_bytes(cpath)
            color = decode_color(cdata, cpath.suffix) if cdata is not None else None
            ddata = read_bytes(dpath) if color is not None else None
            depth = decode_depth(ddata, self.depth_scale) if ddata is not None else None
            if cdata is None:
                self.stats.missing_color += 1
                problem = f"colour image {name} missing"
            elif color is None:
                self.stats.corrupt += 1
                problem = f"colour image {name} cannot be decoded"
            elif ddata is None:
                self.stats.missing_depth += 1
                problem = f"depth image {dpath.name} missing"
            elif depth is None:
                self.stats.corrupt += 1
                problem = f"depth image {dpath.name} cannot be decoded as uint16 PNG"
            if problem is not None:
                if not warned:
                    warned = True
                    warnings.warn(
                        f"{self.path}: frame {index}: {problem}; such frames are skipped and counted "
                        f"(no further warnings for this sequence)",
                        SequenceWarning,
                        stacklevel=2,
                    )
                continue
            source = "camera_intrinsics" if self._given else "the TUM calibration of this camera"
            for img, where in ((color, cpath), (depth, dpath)):
                if (img.shape[1], img.shape[0]) not in self._checked:
                    check_size(where, (img.shape[1], img.shape[0]), self.color_intrinsics, source)
                    self._checked.add((img.shape[1], img.shape[0]))
            self.stats.frames += 1
            yield Frame(index, stamp, color, depth, pose, self.color_intrinsics, self.depth_intrinsics)

"""Keyframe Group Extraction, KGE (paper III-C-2, eqs. 15-17).

KGE thins a stream of sharp frames into *keyframe groups*. Every frame gets
one of three roles:

- **keyframe**: the first frame of a group, the reference that decides how
  far the group reaches. The first (non-blurry) frame is the first keyframe.
- **anchor frame**: a frame that shows enough that is new compared with the
  *active* anchor frame (the latest one; all earlier anchors of the group
  are inactive). Before a group has its first anchor, the keyframe plays
  the active anchor's part.
- **garbage frame**: everything else, redundant and dropped.

For each incoming frame (paper, III-C-2):

1. if its overlap with the keyframe is below ``t_keyframe``, it becomes the
   new keyframe, and the previous keyframe with its anchors is emitted as a
   keyframe group;
2. else, if its overlap with the active anchor (or the keyframe, before the
   first anchor) is below ``t_anchor``, it becomes the new active anchor;
3. else it is garbage.

A still camera thus yields one group of one keyframe, however long it
stays; a turning camera yields a new anchor every ``1 - t_anchor`` of a field
of view and a new group whenever the view has left the keyframe's.

Overlap (eqs. 15-17): ``n_points`` (1000) pixels with depth are sampled from
the incoming frame, lifted into 3-D with its depth and depth intrinsics
(``D(p) K^-1 p``), moved into the reference camera with the relative pose
``T_{i,j}``, and projected with the reference's colour intrinsics ``K``; the
overlap is the fraction that lands on the reference image
``I_{W,H} = {(x, y) | 0 <= x < W, 0 <= y < H}`` in front of the camera
(eq. 15's mean of the indicator over the image, estimated by sampling).
Pixels without depth cannot be projected and are not sampled; a frame with
fewer than ``min_points`` depth pixels cannot be compared and is garbage.

The paper gives ``t_anchor`` (0.68, Table 2) but no ``t_keyframe``; the
default 0.3 here is this project's choice (it must sit below ``t_anchor``
for a group to hold several anchors).

Examples
--------
>>> import numpy as np
>>> from tsm_kg.model.frame import Frame, intrinsics
>>> K = intrinsics(40.0, 40.0, 31.5, 23.5)
>>> def frame(i, x):
...     T = np.eye(4); T[0, 3] = x
...     return Frame(i, i / 30, np.zeros((48, 64, 3), np.uint8), np.full((48, 64), 2.0, np.float32), T, K, K)
>>> kge = Kge()   # a 3.2 m wide view of a wall 2 m away; the camera slides along x
>>> [kge.push(frame(i, x)).role.value for i, x in enumerate([0.0, 0.0, 1.2, 1.4, 2.6])]
['keyframe', 'garbage', 'anchor', 'garbage', 'keyframe']
>>> kge.keyframes, kge.anchor_frames, kge.garbage_frames
(2, 1, 2)
>>> kge.finish().indices   # the first group, (0, 2), closed when frame 4 arrived
(4,)
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from tsm_kg.perception.abir import Abir, AbirParams
from tsm_kg.model.frame import Frame
from tsm_kg.perception.geometry import backproject_pixels, relative_pose, transform_points

__all__ = [
    "KgeParams",
    "FrameRole",
    "KeyframeGroup",
    "KgeStep",
    "Kge",
    "overlap",
    "FrontEndStats",
    "keyframe_groups",
]


@dataclass(frozen=True)
class KgeParams:
    """Parameters of KGE.

    Attributes
    ----------
    anchor_threshold : float
        ``t_anchor``: a frame overlapping the active anchor less than this
        becomes the next anchor (paper: 0.68, Table 2).
    keyframe_threshold : float
        ``t_keyframe``: a frame overlapping the keyframe less than this starts
        a new group (not given in the paper; 0.3).
    n_points : int
        Depth pixels sampled for an overlap (paper: 1000).
    min_points : int
        Fewer depth pixels than this and a frame cannot be compared (garbage).
    seed : int
        Seed of the pixel sampling, so runs repeat exactly.
    keep_frames : bool
        Keep the frames themselves in the groups (False keeps only indices,
        for callers that process frames as they arrive).
    """

    anchor_threshold: float = 0.68
    keyframe_threshold: float = 0.3
    n_points: int = 1000
    min_points: int = 10
    seed: int = 0
    keep_frames: bool = True

    def __post_init__(self) -> None:
        for name in ("anchor_threshold", "keyframe_threshold"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"KGE {name} must lie in [0, 1], got {value}")
        if self.n_points < 1:
            raise ValueError(f"KGE n_points must be positive, got {self.n_points}")


class FrameRole(str, Enum):
    """The part KGE gives a frame."""

    KEYFRAME = "keyframe"
    ANCHOR = "anchor"
    GARBAGE = "garbage"


@dataclass(frozen=True, eq=False)
class KeyframeGroup:
    """A keyframe and its anchor frames, in stream order.

    Attributes
    ----------
    indices : tuple[int, ...]
        Frame indices, keyframe first.
    frames : tuple[Frame, ...]
        The frames themselves (empty when ``KgeParams.keep_frames`` is False).
    """

    indices: tuple[int, ...]
    frames: tuple[Frame, ...] = ()

    @property
    def keyframe_index(self) -> int:
        """Index of the group's keyframe."""
        return self.indices[0]

    @property
    def anchor_indices(self) -> tuple[int, ...]:
        """Indices of the group's anchor frames."""
        return self.indices[1:]


@dataclass(frozen=True, eq=False)
class KgeStep:
    """What :meth:`Kge.push` decided about one frame.

    ``overlap_keyframe`` and ``overlap_anchor`` are None where they were not
    computed; ``closed`` is the group this frame's arrival closed (only when
    it became a new keyframe).
    """

    role: FrameRole
    overlap_keyframe: float | None = None
    overlap_anchor: float | None = None
    closed: KeyframeGroup | None = None


def _sample_points(frame: Frame, n_points: int, rng: np.random.Generator) -> np.ndarray | None:
    """Camera points (n, 3) of ``n_points`` depth pixels of ``frame`` drawn with replacement; None without depth."""
    if frame.depth is None:
        return None
    depth = frame.depth
    flat = depth.reshape(-1)
    # Draw a few times more positions than needed and keep the valid ones;
    # only sparse depth falls back to listing every valid pixel.
    pick = rng.integers(0, flat.size, size=2 * n_points)
    pick = pick[flat[pick] > 0][:n_points]
    if pick.size < n_points:
        valid = np.flatnonzero(flat > 0)
        if valid.size == 0:
            return None
        pick = valid[rng.integers(0, valid.size, size=n_points)]
    v, u = np.divmod(pick, depth.shape[1])
    return backproject_pixels(frame.depth_intrinsics, u, v, flat[pick])


def _fraction_inside(points_ref: np.ndarray, K: np.ndarray, size: tuple[int, int]) -> float:
    """Eqs. 15-16: the share of camera points whose pixel lies on the ``size`` image."""
    W, H = size
    z = points_ref[:, 2]
    front = z > 1e-9
    zs = np.where(front, z, 1.0)
    u = np.floor(K[0, 0] * points_ref[:, 0] / zs + K[0, 1] * points_ref[:, 1] / zs + K[0, 2] + 0.5)
    v = np.floor(K[1, 1] * points_ref[:, 1] / zs + K[1, 2] + 0.5)
    inside = front & (u >= 0) & (u < W) & (v >= 0) & (v < H)
    return float(np.count_nonzero(inside)) / len(points_ref)


def overlap(source: Frame, target: Frame, n_points: int = 1000, seed: int = 0) -> float:
    """Overlap of ``source`` onto ``target`` (eqs. 15-17), from ``n_points`` sampled depth pixels.

    Returns the fraction of the source's sampled depth points that project
    onto the target's colour image; ``nan`` if the source has no depth.
    """
    points = _sample_points(source, n_points, np.random.default_rng(seed))
    if points is None:
        return float("nan")
    src2dst = relative_pose(source.cam2world, target.cam2world)
    return _fraction_inside(transform_points(src2dst, points), target.color_intrinsics, target.color_size)


class Kge:
    """Stateful KGE over one sequence: :meth:`push` frames in order, then :meth:`finish`.

    Attributes
    ----------
    keyframes, anchor_frames, garbage_frames : int
        Frames given each role so far (the first frame of a group counts as a
        keyframe only).
    no_depth : int
        Garbage frames that had too little depth to compare.
    """

    def __init__(self, params: KgeParams | None = None) -> None:
        self.params = params or KgeParams()
        self._rng = np.random.default_rng(self.params.seed)
        self._keyframe: Frame | None = None
        self._anchor: Frame | None = None
        self._members: list[Frame] = []
        self._indices: list[int] = []
        self.keyframes = 0
        self.anchor_frames = 0
        self.garbage_frames = 0
        self.no_depth = 0

    def _overlap_with(self, points: np.ndarray, frame: Frame, ref: Frame) -> float:
        src2ref = relative_pose(frame.cam2world, ref.cam2world)
        return _fraction_inside(transform_points(src2ref, points), ref.color_intrinsics, ref.color_size)

    def _start(self, frame: Frame) -> KeyframeGroup | None:
        closed = self._group()
        self._keyframe, self._anchor = frame, None
        self._indices = [frame.index]
        self._members = [frame] if self.params.keep_frames else []
        self.keyframes += 1
        return closed

    def _group(self) -> KeyframeGroup | None:
        if not self._indices:
            return None
        return KeyframeGroup(tuple(self._indices), tuple(self._members))

    def push(self, frame: Frame) -> KgeStep:
        """Give ``frame`` its role (see the module notes for the rules)."""
        p = self.params
        if self._keyframe is None:
            return KgeStep(FrameRole.KEYFRAME, closed=self._start(frame))
        points = _sample_points(frame, p.n_points, self._rng)
        if points is None or (frame.depth is not None and np.count_nonzero(frame.depth) < p.min_points):
            self.garbage_frames += 1
            self.no_depth += 1
            return KgeStep(FrameRole.GARBAGE)
        ov_key = self._overlap_with(points, frame, self._keyframe)
        if ov_key < p.keyframe_threshold:
            return KgeStep(FrameRole.KEYFRAME, ov_key, closed=self._start(frame))
        reference = self._anchor if self._anchor is not None else self._keyframe
        ov_anchor = ov_key if reference is self._keyframe else self._overlap_with(points, frame, reference)
        if ov_anchor < p.anchor_threshold:
            self._anchor = frame  # the previous active anchor becomes inactive
            self._indices.append(frame.index)
            if p.keep_frames:
                self._members.append(frame)
            self.anchor_frames += 1
            return KgeStep(FrameRole.ANCHOR, ov_key, ov_anchor)
        self.garbage_frames += 1
        return KgeStep(FrameRole.GARBAGE, ov_key, ov_anchor)

    def finish(self) -> KeyframeGroup | None:
        """Close and return the last group (None if no frame was pushed)."""
        closed = self._group()
        self._keyframe = self._anchor = None
        self._indices, self._members = [], []
        return closed


@dataclass
class FrontEndStats:
    """Counters of :func:`keyframe_groups` (the ABIR and KGE part of ``report.json``)."""

    frames: int = 0
    blurry: int = 0
    keyframes: int = 0
    anchor_frames: int = 0
    garbage_frames: int = 0
    groups: int = 0
    roles: dict[int, str] = field(default_factory=dict)

    def as_dict(self) -> dict[str, int]:
        """The counters (without per-frame roles) as a plain dict."""
        return {k: v for k, v in self.__dict__.items() if k != "roles"}


def keyframe_groups(
    frames: Iterable[Frame],
    kge: KgeParams | None = None,
    abir: AbirParams | None = None,
    *,
    use_abir: bool = True,
    stats: FrontEndStats | None = None,
    record_roles: bool = False,
) -> Iterator[KeyframeGroup]:
    """Run ABIR then KGE over a frame stream and yield keyframe groups as they close.

    Parameters
    ----------
    frames : iterable of Frame
        In stream order (e.g. a :class:`tsm_kg.io.scannet.ScanNetSequence`).
    kge, abir : parameters, optional
        Paper defaults when omitted.
    use_abir : bool
        Reject blurry frames first (they never reach KGE).
    stats : FrontEndStats, optional
        Filled in as the stream is consumed.
    record_roles : bool
        Also record each frame's role (``"blurry"``, ``"keyframe"``,
        ``"anchor"``, ``"garbage"``) in ``stats.roles`` by frame index.
    """
    stats = stats if stats is not None else FrontEndStats()
    blur = Abir(abir) if use_abir else None
    machine = Kge(kge)
    for frame in frames:
        stats.frames += 1
        if blur is not None and not blur.update(frame.color).sharp:
            stats.blurry += 1
            if record_roles:
                stats.roles[frame.index] = "blurry"
            continue
        step = machine.push(frame)
        if record_roles:
            stats.roles[frame.index] = step.role.value
        stats.keyframes, stats.anchor_frames, stats.garbage_frames = (
            machine.keyframes, machine.anchor_frames, machine.garbage_frames
        )
        if step.closed is not None:
            stats.groups += 1
            yield step.closed
    last = machine.finish()
    if last is not None:
        stats.groups += 1
        yield last

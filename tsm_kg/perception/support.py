"""Support of a scene-graph node: in how many of the frames that could see it was it seen?

A node enters the graph only with enough support (issue 10): at least two
observations, and either a share of at least ``min_share`` (0.5) of the
processed frames whose view covers its place, or observations in at least
``min_groups`` (3) keyframe groups. A detector's spurious blob is seen once
and dies for lack of support, and so do two blobs that land on one spot by
chance (seen in two of the many frames that look there); a real object is
seen in most frames that cover it, and one whose cover is hard to judge
(the view's depth hides it behind something thin) lives on its groups.

"Covers" is decided per processed frame (the keyframes and anchors that
went through detection), from a small record of the frame kept as it
passes (:func:`view_of`: its pose and a subsampled depth image):

- the node's centre projects inside the image, in front of the camera;
- the node is big enough there to be detected: its size (the middle one
  of its extent's three sides, at most 1.5 m; a cup's width, a table's depth)
  spans at least ``min_pixels`` colour pixels;
- nothing stands in front of it: the depth at that pixel is not nearer
  than the node's front (its centre less half its size) by more than
  ``tolerance``. A pixel without depth does not cover.

Examples
--------
>>> import numpy as np
>>> from tsm_kg.model.frame import intrinsics
>>> K = intrinsics(50.0, 50.0, 31.5, 23.5)
>>> view = View(np.eye(4), K, np.full((48, 64), 3.0, np.float32), 1, 50.0)
>>> covering_frames([np.array([0.0, 0.0, 2.0])], [np.full(3, 0.2)], [view, view])
[2]
>>> covering_frames([np.array([0.0, 0.0, 4.0])], [np.full(3, 0.2)], [view])   # behind the wall at 3 m
[0]
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["View", "view_of", "covering_frames", "supported"]


@dataclass(frozen=True, eq=False)
class View:
    """What is kept of a processed frame to decide later which nodes it covered.

    ``out2cam`` maps the output frame (sequence or map) to the camera;
    ``K`` projects onto ``depth`` (the depth image taken every ``stride``-th
    pixel, its intrinsics scaled to match); ``fx`` is the colour camera's
    focal length, for apparent sizes.
    """

    out2cam: np.ndarray
    K: np.ndarray
    depth: np.ndarray
    stride: int
    fx: float


def view_of(frame, cam2out: np.ndarray, max_width: int = 64) -> View | None:
    """The :class:`View` of ``frame`` (None without depth), its depth taken every ``stride`` pixels."""
    if frame.depth is None:
        return None
    depth = np.asarray(frame.depth, dtype=np.float32)
    stride = max(1, int(np.ceil(depth.shape[1] / max_width)))
    K = np.asarray(frame.depth_intrinsics, dtype=np.float64).copy()
    K[:2] /= stride  # pixel stride * i of the full image is pixel i of the subsampled one
    return View(np.linalg.inv(np.asarray(cam2out, dtype=np.float64)), K, depth[::stride, ::stride].copy(), stride,
                float(frame.color_intrinsics[0, 0]))  # fmt: skip


def covering_frames(
    centres: Sequence[np.ndarray],
    sizes: Sequence[np.ndarray],
    views: Sequence[View],
    *,
    min_pixels: float = 4.0,
    tolerance: float = 0.1,
) -> list[int]:
    """For each node (centre and extent size, metres), how many of ``views`` cover its place."""
    if not views:
        return [0] * len(centres)
    R = np.stack([v.out2cam[:3, :3] for v in views])
    t = np.stack([v.out2cam[:3, 3] for v in views])
    out = []
    for c, size in zip(centres, sizes):
        r = min(float(np.median(size)), 1.5) / 2
        p = np.einsum("vij,j->vi", R, np.asarray(c, dtype=np.float64)) + t
        count = 0
        for k, v in enumerate(views):
            z = p[k, 2]
            if z <= 0.05 or 2 * r * v.fx / z < min_pixels:
                continue
            u = v.K[0, 0] * p[k, 0] / z + v.K[0, 2]
            w = v.K[1, 1] * p[k, 1] / z + v.K[1, 2]
            col, row = int(np.floor(u + 0.5)), int(np.floor(w + 0.5))
            h, wd = v.depth.shape
            if not (0 <= row < h and 0 <= col < wd):
                continue
            d = float(v.depth[row, col])
            if d > 0 and d >= z - r - tolerance:
                count += 1
        out.append(count)
    return out


def supported(observations: int, groups: int, covering: int, *, min_groups: int = 3, min_share: float = 0.5) -> bool:
    """The support rule: seen twice or more, and in ``min_share`` of the frames covering it or in ``min_groups`` groups.

    A node seen once is never supported: one detection is what a spurious
    blob gives, and its one frame may be the only one that covers it. Two
    blobs that happen to land on one spot in two frames make a node seen
    twice, but in a small share of the frames that look at that spot.

    >>> supported(1, 1, 6), supported(4, 1, 6), supported(2, 2, 9), supported(3, 3, 12), supported(2, 2, 3)
    (False, True, False, True, True)
    """
    share = observations / max(covering, observations, 1)
    return observations >= 2 and (share >= min_share or groups >= min_groups)

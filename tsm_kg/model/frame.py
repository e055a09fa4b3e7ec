"""The posed RGB-D frame a sequence reader yields, and the named coordinate frames.

A :class:`Frame` is one posed RGB-D image as :mod:`tsm_kg.io.scannet` or
:mod:`tsm_kg.io.tum` yields it. Colour and depth keep their own resolutions
and intrinsics, as ScanNet records them (colour 1296x968, depth 640x480);
both cameras share one optical centre and pose. The geometry that works on
frames (projection, back-projection, depth registration) is in
:mod:`tsm_kg.perception.geometry`.

Conventions (pytransform3d style: frames in names, shapes in docstrings):

- pixel ``(u, v)``: column, row; integer coordinates are pixel *centres*
  (the OpenCV/ScanNet convention), so ``u = fx * x / z + cx``;
- camera frame: x right, y down, z forward (OpenCV), metres;
- ``cam2world`` maps camera coordinates into the sequence's world frame
  (``align.txt`` is *not* applied by the readers).

Examples
--------
>>> import numpy as np
>>> K = intrinsics(100.0, 100.0, 2.0, 1.5)
>>> f = Frame(0, 0.0, np.zeros((4, 5, 3), np.uint8), np.full((4, 5), 2.0, np.float32), np.eye(4), K, K)
>>> f.color_size, f.depth_size
((5, 4), (5, 4))
>>> CoordinateFrame("map") is CoordinateFrame.MAP
True
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

__all__ = ["CoordinateFrame", "Frame", "intrinsics", "scale_intrinsics"]


class CoordinateFrame(StrEnum):
    """The frame an object position is expressed in (``Room.frame``, FORMATS.md 6)."""

    MAP = "map"  #: the ROS map's frame (x right, y up, z up)
    SEQUENCE = "sequence"  #: a room's own recording's world frame (no ``align.txt`` was given)


@dataclass(frozen=True, eq=False)
class Frame:
    """One posed RGB-D frame.

    Attributes
    ----------
    index : int
        Frame index ``<i>`` of the sequence (the file's number, not its rank).
    timestamp : float
        Seconds: ``timestamps.txt`` when present, else ``index / fps``.
    color : ndarray, shape (H, W, 3), uint8
        RGB at colour resolution.
    depth : ndarray, shape (h, w), float32, or None
        Metres at depth resolution; 0 means no depth.
    cam2world : ndarray, shape (4, 4), float64
        Camera-to-world pose in the sequence's own frame.
    color_intrinsics, depth_intrinsics : ndarray, shape (3, 3)
        Pinhole matrices ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``.
    labels : ndarray, shape (H, W), uint16, or None
        Label id per colour pixel (ScanNet ``label-filt``), 0 none.
    instances : ndarray, shape (H, W), uint16, or None
        Instance id per colour pixel (ScanNet ``instance-filt``), 0 none.
    """

    index: int
    timestamp: float
    color: np.ndarray
    depth: np.ndarray | None
    cam2world: np.ndarray
    color_intrinsics: np.ndarray
    depth_intrinsics: np.ndarray
    labels: np.ndarray | None = None
    instances: np.ndarray | None = None

    @property
    def color_size(self) -> tuple[int, int]:
        """``(width, height)`` of the colour image."""
        return int(self.color.shape[1]), int(self.color.shape[0])

    @property
    def depth_size(self) -> tuple[int, int] | None:
        """``(width, height)`` of the depth image, None without depth."""
        if self.depth is None:
            return None
        return int(self.depth.shape[1]), int(self.depth.shape[0])


def intrinsics(fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    """The (3, 3) pinhole matrix of focal lengths ``fx, fy`` and principal point ``cx, cy`` (pixels)."""
    import numpy as np  # here, so that importing the model does not load numpy (the question path)

    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]], dtype=np.float64)


def scale_intrinsics(K: np.ndarray, sx: float, sy: float) -> np.ndarray:
    """Intrinsics of the same camera after resizing the image by ``sx`` (width) and ``sy`` (height).

    Pixel centres sit at integer coordinates, so the principal point moves as
    ``cx' = (cx + 0.5) * sx - 0.5``.

    >>> scale_intrinsics(intrinsics(100, 100, 49.5, 39.5), 0.5, 0.5)[0].tolist()
    [50.0, 0.0, 24.5]
    """
    import numpy as np

    K = np.asarray(K, dtype=np.float64)
    out = K.copy()
    out[0, 0] *= sx
    out[0, 1] *= sx
    out[1, 1] *= sy
    out[0, 2] = (K[0, 2] + 0.5) * sx - 0.5
    out[1, 2] = (K[1, 2] + 0.5) * sy - 0.5
    return out

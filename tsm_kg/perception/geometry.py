"""Geometry of posed RGB-D frames: depth registered to colour, projection and back-projection.

Functions of :class:`~tsm_kg.model.frame.Frame` and plain arrays; the
conventions are those of :mod:`tsm_kg.model.frame` (pixel centres at integer
coordinates, OpenCV camera axes, ``cam2world`` into the sequence's world).

Examples
--------
>>> import numpy as np
>>> from tsm_kg.model.frame import Frame, intrinsics
>>> K = intrinsics(100.0, 100.0, 2.0, 1.5)
>>> f = Frame(0, 0.0, np.zeros((4, 5, 3), np.uint8), np.full((4, 5), 2.0, np.float32),
...           np.eye(4), K, K)
>>> backproject(f, np.array([2.0]), np.array([1.5]), np.array([2.0])).tolist()
[[0.0, 0.0, 2.0]]
>>> float(depth_in_color(f)[3, 4])
2.0
"""

from __future__ import annotations

import numpy as np

from tsm_kg.model.frame import Frame

__all__ = [
    "depth_in_color",
    "color_to_depth_index",
    "backproject",
    "backproject_pixels",
    "project_points",
    "transform_points",
    "cam_to_world",
    "relative_pose",
    "invert_pose",
]


def color_to_depth_index(
    color_intrinsics: np.ndarray,
    depth_intrinsics: np.ndarray,
    color_size: tuple[int, int],
    depth_size: tuple[int, int],
) -> tuple[np.ndarray, np.ndarray]:
    """Nearest depth pixel of every colour column and row.

    Colour and depth share the optical centre, so the colour pixel ``(u, v)``
    sees along the ray ``K_c^-1 (u, v, 1)``, which meets the depth image at
    ``K_d K_c^-1 (u, v, 1)``; with zero skew that map is separable, one affine
    function per axis (skew must be zero, as in ScanNet and TUM).

    Returns
    -------
    cols : ndarray, shape (W,), int64
        Depth column of each colour column, -1 where it falls outside.
    rows : ndarray, shape (H,), int64
        Depth row of each colour row, -1 where it falls outside.
    """
    Kc = np.asarray(color_intrinsics, dtype=np.float64)
    Kd = np.asarray(depth_intrinsics, dtype=np.float64)
    if Kc[0, 1] != 0.0 or Kd[0, 1] != 0.0:
        raise ValueError(f"skewed intrinsics are not supported (skew {Kc[0, 1]} and {Kd[0, 1]})")
    W, H = color_size
    w, h = depth_size
    x = (np.arange(W, dtype=np.float64) - Kc[0, 2]) / Kc[0, 0]
    y = (np.arange(H, dtype=np.float64) - Kc[1, 2]) / Kc[1, 1]
    ud = np.floor(Kd[0, 0] * x + Kd[0, 2] + 0.5).astype(np.int64)
    vd = np.floor(Kd[1, 1] * y + Kd[1, 2] + 0.5).astype(np.int64)
    ud[(ud < 0) | (ud >= w)] = -1
    vd[(vd < 0) | (vd >= h)] = -1
    return ud, vd


def depth_in_color(frame: Frame) -> np.ndarray:
    """Depth registered to the colour pixels: (H, W) float32 metres, 0 = none.

    Each colour pixel takes the depth of the nearest depth pixel on its
    viewing ray (:func:`color_to_depth_index`); pixels whose ray leaves the
    depth image, and every pixel of a frame without depth, get 0.
    """
    W, H = frame.color_size
    if frame.depth is None:
        return np.zeros((H, W), dtype=np.float32)
    depth = np.asarray(frame.depth, dtype=np.float32)
    h, w = depth.shape
    if (W, H) == (w, h) and np.allclose(frame.color_intrinsics, frame.depth_intrinsics):
        return depth
    cols, rows = color_to_depth_index(frame.color_intrinsics, frame.depth_intrinsics, (W, H), (w, h))
    # A padded copy whose last row/column is 0 lets the -1 indices read "no depth".
    padded = np.zeros((h + 1, w + 1), dtype=np.float32)
    padded[:h, :w] = depth
    return padded[rows[:, None], cols[None, :]]


def backproject_pixels(K: np.ndarray, u: np.ndarray, v: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Camera points of pixels ``(u, v)`` at depth ``z``: the ``D(p) K^-1 p`` of eqs. 17 and 20.

    Parameters
    ----------
    K : ndarray, shape (3, 3)
    u, v, z : array-like, shape (N,)
        Column, row (pixels) and depth (metres, along the optical axis).

    Returns
    -------
    points_cam : ndarray, shape (N, 3), float64
    """
    K = np.asarray(K, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64).ravel()
    v = np.asarray(v, dtype=np.float64).ravel()
    z = np.asarray(z, dtype=np.float64).ravel()
    y = (v - K[1, 2]) / K[1, 1]
    x = (u - K[0, 2] - K[0, 1] * y) / K[0, 0]
    return np.stack([x * z, y * z, z], axis=1)


def backproject(frame: Frame, u: np.ndarray, v: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Camera points (N, 3) of *colour* pixels ``(u, v)`` at depth ``z`` metres.

    Take ``z`` from :func:`depth_in_color`; map the result into the world
    with :func:`cam_to_world`.
    """
    return backproject_pixels(frame.color_intrinsics, u, v, z)


def project_points(K: np.ndarray, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixels of camera points: ``K p`` divided by depth (the outer ``K`` of eq. 17).

    Returns ``(u, v, z)``, each shape (N,); points with ``z <= 0`` get
    ``u = v = nan``.
    """
    K = np.asarray(K, dtype=np.float64)
    p = np.asarray(points_cam, dtype=np.float64).reshape(-1, 3)
    z = p[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.where(z > 0, 1.0 / np.where(z > 0, z, 1.0), np.nan)
    u = (K[0, 0] * p[:, 0] + K[0, 1] * p[:, 1]) * inv + K[0, 2]
    v = K[1, 1] * p[:, 1] * inv + K[1, 2]
    return u, v, z


def transform_points(A2B: np.ndarray, points_A: np.ndarray) -> np.ndarray:
    """Apply the (4, 4) rigid transform ``A2B`` to points (N, 3) given in frame A.

    >>> T = np.eye(4); T[:3, 3] = [1, 2, 3]
    >>> transform_points(T, np.zeros((1, 3))).tolist()
    [[1.0, 2.0, 3.0]]
    """
    T = np.asarray(A2B, dtype=np.float64)
    p = np.asarray(points_A, dtype=np.float64).reshape(-1, 3)
    return p @ T[:3, :3].T + T[:3, 3]


def cam_to_world(frame: Frame, points_cam: np.ndarray) -> np.ndarray:
    """Camera points (N, 3) of ``frame`` in the sequence's world frame."""
    return transform_points(frame.cam2world, points_cam)


def invert_pose(A2B: np.ndarray) -> np.ndarray:
    """The inverse ``B2A`` of a rigid (4, 4) transform, without a general matrix inverse."""
    T = np.asarray(A2B, dtype=np.float64)
    out = np.eye(4)
    R = T[:3, :3]
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


def relative_pose(src2world: np.ndarray, dst2world: np.ndarray) -> np.ndarray:
    """``src2dst``: maps camera points of one frame into the camera of another (``T_{i,j}`` of eq. 17)."""
    return invert_pose(dst2world) @ np.asarray(src2world, dtype=np.float64)

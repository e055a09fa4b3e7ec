"""The local scene graph of one frame (paper III-C-4).

Every detection that survives SDR becomes a :class:`LocalObject` with a
temporary id (its rank in the frame) and the attributes that same-node
detection (:mod:`tsm_kg.perception.global_graph`) compares:

- the top-k labels and their scores, as the detector gave them;
- the 3-D position as a Gaussian (eq. 20): the box is split into 5x5
  sub-rectangles, the centre one is cut out, each of its pixels with depth is
  lifted to 3-D, ``p'' = T D(p) K^-1 p``, and the mean and per-axis variance
  of these points (x, y, z treated as independent) are kept with their
  number;
- the HSV colour histogram (eq. 21), ``c = 8`` bins per axis (512 cells),
  holding pixel counts ``N * Pr(H = h, S = s, V = v)`` over the object's
  pixels (its mask where the detector gives one, else its box);
- a thumbnail of the box region.

Beyond the paper, each object also carries the axis-aligned 3-D extent of
its pixels (robust percentiles of the back-projected mask, less the border
whose depth may come from the background where depth is coarser than colour,
and less the pixels in another depth layer than the mask's centre
(:func:`depth_layer`: what a dilated or sloppy mask picks up on the wall
behind); or of the box pixels near the centre depth when there is no mask). The geometric
relations (:mod:`tsm_kg.perception.relations`) and the candidate search of
the global graph need it.

Frames. The paper expresses positions relative to the first keyframe
(``T_{i,o}``). Here ``T`` is ``cam2out = seq2out @ cam2world``: the
sequence's world frame, or the map frame when the sequence has
``align.txt`` (FORMATS.md 6). The two differ by one fixed rigid transform,
so nothing downstream changes.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
import numpy as np

from tsm_kg.perception.detection import FrameDetections
from tsm_kg.model.frame import Frame
from tsm_kg.perception.geometry import backproject_pixels, color_to_depth_index, transform_points

__all__ = ["LocalObject", "LocalGraph", "build_local_graph", "centre_cell", "depth_layer", "hsv_histogram", "voxel_cells",
           "HIST_BINS", "VOXEL_SIZE"]

#: Bins per HSV axis (paper IV-C: 8, a 512-cell histogram).
HIST_BINS = 8

#: Edge in metres of the grid on which an object's seen surface is recorded (:func:`voxel_cells`).
VOXEL_SIZE = 0.05


def voxel_cells(points: np.ndarray, size: float = VOXEL_SIZE) -> np.ndarray:
    """The distinct grid cells ``floor(p / size)`` that ``points`` (n, 3) fall in, as an (m, 3) int64 array, sorted.

    Recording cells instead of points keeps the record of a surface bounded by
    its area, however many views add to it.

    >>> voxel_cells(np.array([[0.01, 0.02, 0.0], [0.04, 0.0, 0.03], [0.06, -0.01, 0.0]]), 0.05)
    array([[ 0,  0,  0],
           [ 1, -1,  0]])
    """
    cells = np.floor(np.asarray(points, dtype=np.float64) / size).astype(np.int64).reshape(-1, 3)
    return np.unique(cells, axis=0)


@dataclass(eq=False)
class LocalObject:
    """One object of a local scene graph.

    Attributes
    ----------
    temp_id : int
        Temporary id, unique within the frame.
    labels : tuple of (str, float)
        Top-k labels, best first.
    box : tuple of 4 floats
        ``(x0, y0, x1, y1)`` colour pixels.
    mean, var : ndarray, shape (3,)
        Mean and per-axis variance of the centre-cell points (eq. 20), in the
        output frame (sequence or map).
    points : int
        Number of centre-cell points behind ``mean``/``var``.
    hist : ndarray, shape (c**3,), float64
        HSV histogram (eq. 21) in pixel counts; its sum is the pixel count.
    thumbnail : ndarray, shape (h, w, 3), uint8
    lo, hi : ndarray, shape (3,)
        Axis-aligned 3-D extent of the object's pixels.
    frame_index : int
    instance : int or None
        The detector's instance id (ground truth with ``scannet-labels``).
    voxels : ndarray, shape (n, 3), int64, or None
        The distinct cells of a ``voxel_size`` grid (the output frame's
        axes, cell ``floor(p / voxel_size)``) that the object's extent
        points fall in: a bounded record of the surface this view saw,
        which the global graph unites over views (:attr:`GlobalNode.centre
        <tsm_kg.perception.global_graph.GlobalNode.centre>`).
    """

    temp_id: int
    labels: tuple[tuple[str, float], ...]
    box: tuple[float, float, float, float]
    mean: np.ndarray
    var: np.ndarray
    points: int
    hist: np.ndarray
    thumbnail: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    frame_index: int
    instance: int | None = None
    voxels: np.ndarray | None = None

    @property
    def label(self) -> str:
        return self.labels[0][0]

    @property
    def score(self) -> float:
        return float(self.labels[0][1])


@dataclass(eq=False)
class LocalGraph:
    """The local scene graph of one frame: objects and relations ``(temp_i, predicate, temp_j, score)``."""

    frame_index: int
    objects: list[LocalObject]
    relations: list[tuple[int, str, int, float]]


def centre_cell(box: tuple[float, float, float, float], size: tuple[int, int]) -> tuple[int, int, int, int]:
    """Pixel ranges ``(c0, r0, c1, r1)`` (ends exclusive) of the centre one of the box's 5x5 sub-rectangles.

    The box is first snapped outwards to whole pixels and clipped to the
    image ``size = (W, H)``; the centre cell always holds at least one pixel.

    >>> centre_cell((10, 20, 20, 30), (100, 100))
    (14, 24, 16, 26)
    >>> centre_cell((0, 0, 3, 3), (100, 100))
    (1, 1, 2, 2)
    """
    W, H = size
    x0, y0, x1, y1 = _pixel_box(box, size)
    w, h = x1 - x0, y1 - y0
    c0, c1 = x0 + int(round(2 * w / 5)), x0 + int(round(3 * w / 5))
    r0, r1 = y0 + int(round(2 * h / 5)), y0 + int(round(3 * h / 5))
    if c1 <= c0:
        c0, c1 = x0 + (w - 1) // 2, x0 + (w - 1) // 2 + 1
    if r1 <= r0:
        r0, r1 = y0 + (h - 1) // 2, y0 + (h - 1) // 2 + 1
    return c0, r0, min(c1, W), min(r1, H)


def _pixel_box(box: tuple[float, ...], size: tuple[int, int]) -> tuple[int, int, int, int]:
    W, H = size
    x0 = max(0, int(np.floor(box[0])))
    y0 = max(0, int(np.floor(box[1])))
    x1 = min(W, int(np.ceil(box[2])))
    y1 = min(H, int(np.ceil(box[3])))
    return x0, y0, max(x1, x0 + 1), max(y1, y0 + 1)


def hsv_histogram(rgb: np.ndarray, mask: np.ndarray | None = None, bins: int = HIST_BINS) -> np.ndarray:
    """Eq. 21: the HSV histogram of ``rgb`` pixels (under ``mask``), ``bins`` per axis, in pixel counts.

    OpenCV's 8-bit HSV (hue 0-179, saturation and value 0-255) is cut into
    ``bins`` equal ranges per axis; the cell index is ``(h * bins + s) * bins + v``.

    >>> img = np.zeros((2, 2, 3), np.uint8); img[0, 0] = (255, 0, 0)
    >>> hist = hsv_histogram(img)
    >>> int(hist.sum()), int(hist[0]), int(hist[(0 * 8 + 7) * 8 + 7])  # 3 black pixels, 1 pure red
    (4, 3, 1)
    """
    import cv2

    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    if rgb.ndim == 2:
        rgb = rgb.reshape(-1, 1, 3)
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    m = None if mask is None else np.ascontiguousarray(mask, dtype=np.uint8).reshape(hsv.shape[:2])
    # calcHist's uniform bins are floor(h * bins / 180), floor(s * bins / 256), floor(v * bins / 256)
    hist = cv2.calcHist([hsv], [0, 1, 2], m, [bins, bins, bins], [0, 180, 0, 256, 0, 256])
    return hist.reshape(-1).astype(np.float64)


class _DepthLookup:
    """Depth of colour pixels through the per-axis nearest-pixel maps of :func:`color_to_depth_index`."""

    def __init__(self, frame: Frame) -> None:
        self.depth = None
        if frame.depth is None:
            return
        depth = np.asarray(frame.depth, dtype=np.float32)
        h, w = depth.shape
        self.cols, self.rows = color_to_depth_index(frame.color_intrinsics, frame.depth_intrinsics, frame.color_size, (w, h))
        padded = np.zeros((h + 1, w + 1), dtype=np.float32)  # index -1 reads the zero border: no depth
        padded[:h, :w] = depth
        self.depth = padded

    def block(self, c0: int, r0: int, c1: int, r1: int, step: int = 1) -> np.ndarray:
        """Depth (rows, cols) of the colour pixel block ``[r0:r1:step, c0:c1:step]``."""
        if self.depth is None:
            return np.zeros(((r1 - r0 + step - 1) // step, (c1 - c0 + step - 1) // step), np.float32)
        return self.depth[self.rows[r0:r1:step, None], self.cols[None, c0:c1:step]]


def _cell_points(lookup, mask_box, inner_box, box, cell):
    """Depth, columns, rows and validity of the pixels eq. 20 lifts.

    Without a mask: every pixel of the centre cell with depth. With one, only
    the object's own pixels of it, preferring those away from the mask's
    edge (``inner_box``, whose depth cannot come from the background). When
    something in front hides the whole centre cell, the middle 3x3 cells and
    then the whole box stand in (a centre cell of another object's pixels
    would put the node elsewhere).
    """
    x0, y0, x1, y1 = box
    c0, r0, c1, r1 = cell
    regions = [(c0, r0, c1, r1)]
    masks = [None] if mask_box is None else [inner_box, mask_box]
    if mask_box is not None:
        w, h = x1 - x0, y1 - y0
        regions.append((x0 + int(round(w / 5)), y0 + int(round(h / 5)), x0 + int(round(4 * w / 5)), y0 + int(round(4 * h / 5))))
        regions.append((x0, y0, x1, y1))
    for a0, b0, a1, b1 in regions:
        a1, b1 = max(a1, a0 + 1), max(b1, b0 + 1)
        z = lookup.block(a0, b0, a1, b1)
        vv, uu = np.mgrid[b0:b1, a0:a1]
        for m in masks:
            valid = z > 0
            if m is not None:
                valid &= m[b0 - y0 : b1 - y0, a0 - x0 : a1 - x0]
            if valid.any():
                return z, uu, vv, valid
    return z, uu, vv, valid


def depth_layer(z: np.ndarray, keep: np.ndarray, reference: float, *, gap: float = 0.12, relative: float = 0.06) -> np.ndarray:
    """The pixels of ``z`` under ``keep`` that lie in the same depth layer as depth ``reference``.

    Sorted, the kept depths split into layers wherever two neighbours differ
    by more than ``max(gap, relative * depth)`` metres; the layer holding
    ``reference`` (the median depth of the mask's centre) is the object, the
    others are what a mask that bleeds past the object's outline (a dilated
    or sloppy detector mask) picked up behind or in front of it.

    >>> z = np.array([[1.0, 1.02, 1.05, 2.5, 2.6]])
    >>> depth_layer(z, z > 0, 1.02).tolist()
    [[True, True, True, False, False]]
    """
    out = np.zeros(z.shape, dtype=bool)
    vals = z[keep]
    if vals.size == 0:
        return out
    order = np.sort(vals)
    breaks = np.diff(order) > np.maximum(gap, relative * order[1:])
    layer = np.concatenate([[0], np.cumsum(breaks)])
    ref = layer[min(int(np.searchsorted(order, reference)), len(order) - 1)]
    lo, hi = order[layer == ref][[0, -1]]
    out[keep] = (vals >= lo) & (vals <= hi)
    return out


def _thumbnail(crop: np.ndarray, size: int) -> np.ndarray:
    """``crop`` scaled so its longer side is at most ``size`` pixels (a copy, never a view of the frame)."""
    import cv2

    longer = max(crop.shape[0], crop.shape[1])
    if longer <= size:
        return crop.copy()
    step = longer // (2 * size)  # a stride first, so area averaging works on few pixels
    if step > 1:
        crop = crop[::step, ::step]
    scale = size / longer
    w = max(1, round(crop.shape[1] * step * scale))
    h = max(1, round(crop.shape[0] * step * scale))
    return cv2.resize(np.ascontiguousarray(crop), (w, h), interpolation=cv2.INTER_AREA)


def _eroded(mask: np.ndarray, radius: int) -> np.ndarray:
    """``mask`` without the pixels within ``radius`` (chessboard distance) of its outside (may be empty)."""
    if radius < 1:
        return mask
    import cv2

    kernel = np.ones((2 * radius + 1, 2 * radius + 1), np.uint8)
    return cv2.erode(mask.astype(np.uint8), kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0).astype(bool)


def build_local_graph(
    frame: Frame,
    detections: FrameDetections,
    *,
    relations: list[tuple[int, str, int, float]] | None = None,
    seq2out: np.ndarray | None = None,
    bins: int = HIST_BINS,
    thumbnail_size: int = 64,
    extent_percentiles: tuple[float, float] = (2.0, 98.0),
    extent_samples: int = 1500,
    depth_band: float = 0.25,
    min_points: int = 1,
    voxel_size: float = VOXEL_SIZE,
) -> tuple[LocalGraph, Counter]:
    """The local scene graph of ``frame`` from its (SDR-filtered) detections.

    Parameters
    ----------
    frame : Frame
    detections : FrameDetections
    relations : list of (i, predicate, j, score), optional
        Relations among ``detections`` (e.g. :func:`tsm_kg.perception.sdr.prior_filter`'s
        output); default ``detections.relations``. Re-indexed to temporary ids.
    seq2out : ndarray, shape (4, 4), optional
        Sequence frame -> output frame (``align.txt``); identity if omitted.
    bins : int
        Histogram bins per HSV axis (eq. 21).
    thumbnail_size : int
        Longer side of the thumbnail in pixels.
    extent_percentiles : (float, float)
        Percentiles of the object's points taken as its 3-D extent (robust
        to stray pixels at mask borders).
    extent_samples : int
        At most about this many pixels (a regular stride) feed the extent.
    depth_band : float
        Without a mask, box pixels count for the extent when their depth is
        within this many metres of the centre cell's median depth.
    min_points : int
        A detection with fewer centre-cell depth points is dropped, counted
        as ``"no_depth"``.
    voxel_size : float
        Cell edge, metres, of :attr:`LocalObject.voxels` (the extent points
        between the extent percentiles, on a grid).

    Returns
    -------
    graph : LocalGraph
    rejected : collections.Counter
        Dropped detections by reason (``"no_depth"``).
    """
    import cv2

    W, H = frame.color_size
    cam2out = np.asarray(frame.cam2world, dtype=np.float64)
    if seq2out is not None:
        cam2out = np.asarray(seq2out, dtype=np.float64) @ cam2out
    lookup = _DepthLookup(frame)
    # Where depth is coarser than colour, a colour pixel at a mask's edge takes the depth of the nearest
    # depth pixel, which may lie on the background behind the object: skip that border of the mask.
    erode = 0
    if frame.depth is not None:
        ratio = frame.color_intrinsics[0, 0] / frame.depth_intrinsics[0, 0]
        erode = max(0, int(np.ceil(ratio - 1.0 - 1e-9)))
    K = frame.color_intrinsics
    objects: list[LocalObject] = []
    temp_of: dict[int, int] = {}
    rejected: Counter = Counter()
    for k, det in enumerate(detections.detections):
        x0, y0, x1, y1 = _pixel_box(det.box, (W, H))
        c0, r0, c1, r1 = centre_cell(det.box, (W, H))
        mask_box = None if det.mask is None else np.asarray(det.mask[y0:y1, x0:x1], dtype=bool)
        inner_box = None if mask_box is None else _eroded(mask_box, erode)
        # eq. 20 on the centre cell; with a mask, only the object's own pixels of it
        z, uu, vv, valid = _cell_points(lookup, mask_box, inner_box, (x0, y0, x1, y1), (c0, r0, c1, r1))
        n = int(valid.sum())
        if n < min_points or n == 0:
            rejected["no_depth"] += 1
            continue
        pts = transform_points(cam2out, backproject_pixels(K, uu[valid], vv[valid], z[valid]))
        mean = pts.mean(axis=0)
        var = pts.var(axis=0)
        # extent from (a stride over) the object's pixels
        area = (x1 - x0) * (y1 - y0)
        step = max(1, int(np.sqrt(area / max(extent_samples, 1))))
        ze = lookup.block(x0, y0, x1, y1, step)
        ve, ue = np.mgrid[y0:y1:step, x0:x1:step]
        keep = ze > 0
        if mask_box is not None:
            keep &= inner_box[::step, ::step]
            keep &= depth_layer(ze, keep, float(np.median(z[valid])))
        else:
            keep &= np.abs(ze - float(np.median(z[valid]))) <= depth_band
        if keep.sum() >= 2:
            ext = transform_points(cam2out, backproject_pixels(K, ue[keep], ve[keep], ze[keep]))
            lo, hi = np.percentile(ext, extent_percentiles, axis=0)
            inside = np.all((ext >= lo) & (ext <= hi), axis=1)
            voxels = voxel_cells(ext[inside], voxel_size)
        else:
            lo, hi = pts.min(axis=0), pts.max(axis=0)
            voxels = voxel_cells(pts, voxel_size)
        lo, hi = np.minimum(lo, mean), np.maximum(hi, mean)
        crop = frame.color[y0:y1, x0:x1]
        hist = hsv_histogram(crop, mask_box if mask_box is not None and mask_box.any() else None, bins)
        thumb = _thumbnail(crop, thumbnail_size)
        temp_of[k] = len(objects)
        objects.append(
            LocalObject(len(objects), det.labels, det.box, mean, var, n, hist, thumb, lo, hi, frame.index, det.instance,
                        voxels)
        )
    rels = detections.relations if relations is None else relations
    local_rels = [(temp_of[i], p, temp_of[j], float(s)) for i, p, j, s in rels if i in temp_of and j in temp_of]
    return LocalGraph(frame.index, objects, local_rels), rejected

"""Exact, faster stand-ins for the grid operations the segmentation repeats on maps of millions of cells.

Each function returns exactly what the slower call it replaces returns
(the same floats, the same ties), so that a speed-up never changes a
segmentation; tests/topology/test_fastgrid.py compares them on varied
inputs.

* :func:`edt` is ``scipy.ndimage.distance_transform_edt(mask)``. OpenCV's
  precise Euclidean transform (Felzenszwalb's algorithm, several times
  faster and threaded) gives each squared distance as an integer held
  exactly in float32, then a float32 square root; squaring that back and
  rounding recovers the integer while it is below 2**22 (distances under
  2048 cells), and its float64 root is then scipy's value to the bit.
  Beyond that, without OpenCV, or where the mask has no zero cell, scipy
  runs.
* :func:`nearest_at` is the index part of
  ``distance_transform_edt(mask, return_indices=True)`` at chosen cells
  only: which obstacle cell scipy names nearest, ties included (see there),
  found among the cells at exactly the known distance.
* :func:`dilate8` is a binary dilation by the 3 x 3 square (OpenCV's).
* :func:`parts` is ``scipy.ndimage.label``'s partition (OpenCV's, numbered
  its own way).
* :func:`first_occurrence` is the ``return_index`` part of
  ``numpy.unique(labels.ravel(), return_index=True)`` for non-negative
  integer labels, without sorting millions of cells.

Examples
--------
>>> import numpy as np
>>> m = np.ones((3, 4), dtype=bool); m[1, 1] = False
>>> edt(m).round(3).tolist()
[[1.414, 1.0, 1.414, 2.236], [1.0, 0.0, 1.0, 2.0], [1.414, 1.0, 1.414, 2.236]]
>>> nearest_at(m, edt(m), np.array([0, 2]), np.array([3, 0])).tolist()  # rows, then columns
[[1, 1], [1, 1]]
>>> first_occurrence(np.array([[0, 2, 2], [1, 2, 0]]))
(array([0, 1, 2]), array([0, 3, 1]))
"""

from __future__ import annotations

import numpy as np

#: Largest distance (cells) whose square OpenCV's float32 root still gives back exactly.
_EXACT_BELOW = 2000.0


def _cv2():
    try:
        import cv2
    except ImportError:  # OpenCV is optional: scipy gives the same numbers, slower
        return None
    return cv2


def edt(mask: np.ndarray) -> np.ndarray:
    """Euclidean distance of each cell to the nearest ``False`` cell, as ``scipy.ndimage.distance_transform_edt``."""
    from scipy import ndimage

    mask = np.asarray(mask, dtype=bool)
    cv2 = _cv2()
    if cv2 is None or mask.ndim != 2 or mask.size == 0 or mask.all():
        return ndimage.distance_transform_edt(mask)
    d32 = cv2.distanceTransform(np.ascontiguousarray(mask, dtype=np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    if not float(d32.max()) < _EXACT_BELOW:
        return ndimage.distance_transform_edt(mask)
    sq = d32.astype(np.float64)
    np.multiply(sq, sq, out=sq)
    np.rint(sq, out=sq)
    return np.sqrt(sq, out=sq)


def dilate8(mask: np.ndarray) -> np.ndarray:
    """``scipy.ndimage.binary_dilation(mask, structure=np.ones((3, 3)))``: each cell or one of its 8 neighbours set."""
    from scipy import ndimage

    mask = np.asarray(mask, dtype=bool)
    cv2 = _cv2()
    if cv2 is None or mask.ndim != 2 or mask.size == 0:
        return ndimage.binary_dilation(mask, structure=np.ones((3, 3), dtype=bool))
    # Outside the map counts as unset, as in scipy's default border.
    out = cv2.dilate(np.ascontiguousarray(mask, dtype=np.uint8), np.ones((3, 3), np.uint8),
                     borderType=cv2.BORDER_CONSTANT, borderValue=0)
    return out.astype(bool)


def parts(mask: np.ndarray, eight: bool) -> tuple[np.ndarray, int]:
    """The connected parts of ``mask`` (4- or 8-connected): labels ``1..n`` and ``n``, as ``scipy.ndimage.label``.

    The partition is scipy's; the numbering may differ (OpenCV's), so use
    this only where a result does not depend on which part gets which number.
    """
    from scipy import ndimage

    mask = np.asarray(mask, dtype=bool)
    cv2 = _cv2()
    if cv2 is None or mask.ndim != 2 or mask.size == 0 or mask.size >= 1 << 31:
        structure = np.ones((3, 3), dtype=bool) if eight else ndimage.generate_binary_structure(2, 1)
        return ndimage.label(mask, structure=structure)
    n, labels = cv2.connectedComponents(np.ascontiguousarray(mask, dtype=np.uint8), connectivity=8 if eight else 4,
                                        ltype=cv2.CV_32S)
    return labels, int(n) - 1


def _offsets_by_square(kmax: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Integer offsets (dr, dc) with dr**2 + dc**2 <= kmax, grouped by that square and ordered by (dc, dr) within it.

    Returns the offsets and, per square k, where its group starts and ends.
    """
    reach = int(np.floor(np.sqrt(kmax))) + 1
    dr, dc = np.meshgrid(np.arange(-reach, reach + 1), np.arange(-reach, reach + 1), indexing="ij")
    dr, dc = dr.ravel(), dc.ravel()
    sq = dr * dr + dc * dc
    keep = sq <= kmax
    dr, dc, sq = dr[keep], dc[keep], sq[keep]
    order = np.lexsort((dr, dc, sq))
    dr, dc, sq = dr[order], dc[order], sq[order]
    start = np.searchsorted(sq, np.arange(kmax + 1), side="left")
    end = np.searchsorted(sq, np.arange(kmax + 1), side="right")
    return np.stack([dr, dc], axis=1), start, end


def nearest_at(mask: np.ndarray, dist: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """The nearest ``False`` cell of ``mask`` to each query cell, as scipy's feature transform names it.

    ``dist`` is :func:`edt` of ``mask``. scipy's transform (Maurer's
    algorithm: a pass down each column, then lower envelopes along each row)
    gives, of the ``False`` cells at the least distance, the one in the
    leftmost column and, within it, the upper one. Here each query looks
    only at the cells at exactly its distance, in that order; the whole
    transform is computed for no cell that is not asked about.

    Returns an array of shape (2, n): rows and columns.
    """
    from scipy import ndimage

    rows = np.asarray(rows, dtype=np.int64)
    cols = np.asarray(cols, dtype=np.int64)
    out = np.zeros((2, rows.size), dtype=np.int64)
    if rows.size == 0:
        return out
    sq = np.rint(np.square(dist[rows, cols])).astype(np.int64)
    if mask.all() or int(sq.max()) > 1 << 16:
        _, full = ndimage.distance_transform_edt(mask, return_indices=True)
        return full[:, rows, cols].astype(np.int64)
    offsets, start, end = _offsets_by_square(int(sq.max()))
    h, w = mask.shape
    todo = np.arange(rows.size)
    pos = start[sq]
    stop = end[sq]
    while todo.size:
        live = pos[todo] < stop[todo]
        if not live.all():
            break  # a cell without a False cell at its distance: let scipy decide them all
        todo_r = rows[todo] + offsets[pos[todo], 0]
        todo_c = cols[todo] + offsets[pos[todo], 1]
        inside = (todo_r >= 0) & (todo_r < h) & (todo_c >= 0) & (todo_c < w)
        hit = np.zeros(todo.size, dtype=bool)
        hit[inside] = ~mask[todo_r[inside], todo_c[inside]]
        out[0, todo[hit]] = todo_r[hit]
        out[1, todo[hit]] = todo_c[hit]
        pos[todo[~hit]] += 1
        todo = todo[~hit]
    if todo.size:
        _, full = ndimage.distance_transform_edt(mask, return_indices=True)
        return full[:, rows, cols].astype(np.int64)
    return out


def first_occurrence(labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The label values present in ``labels`` (non-negative integers), ascending, and each one's first flat index.

    The values and indices ``numpy.unique(labels.ravel(), return_index=True)``
    gives: the first row a label occurs in comes from its bounding box, the
    first column from that row alone.
    """
    from scipy import ndimage

    labels = np.asarray(labels)
    if labels.ndim != 2 or labels.size == 0:
        return np.unique(labels.ravel(), return_index=True)
    width = labels.shape[1]
    values, firsts = [], []
    zero = labels.ravel() == 0
    first_zero = int(np.argmax(zero))
    if zero[first_zero]:
        values.append(0)
        firsts.append(first_zero)
    for value, box in enumerate(ndimage.find_objects(labels), start=1):
        if box is None:
            continue
        row = box[0].start
        line = labels[row, box[1]]
        values.append(value)
        firsts.append(row * width + box[1].start + int(np.argmax(line == value)))
    return np.asarray(values, dtype=labels.dtype), np.asarray(firsts, dtype=np.intp)

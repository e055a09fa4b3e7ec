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
* :func:`edt_indices` is ``distance_transform_edt(mask, return_indices=True)``:
  scipy's feature transform (its tie-breaking decides which of two equally
  near obstacle cells is "the" nearest) with the distances from :func:`edt`,
  which saves scipy's own float conversion of the whole index array.
* :func:`first_occurrence` is the ``return_index`` part of
  ``numpy.unique(labels.ravel(), return_index=True)`` for non-negative
  integer labels, without sorting millions of cells.

Examples
--------
>>> import numpy as np
>>> m = np.ones((3, 4), dtype=bool); m[1, 1] = False
>>> edt(m).round(3).tolist()
[[1.414, 1.0, 1.414, 2.236], [1.0, 0.0, 1.0, 2.0], [1.414, 1.0, 1.414, 2.236]]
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


def edt_indices(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``distance_transform_edt(mask, return_indices=True)``: the distances and the nearest ``False`` cell's indices."""
    from scipy import ndimage

    mask = np.asarray(mask, dtype=bool)
    if mask.all():
        return ndimage.distance_transform_edt(mask, return_indices=True)
    indices = ndimage.distance_transform_edt(mask, return_distances=False, return_indices=True)
    return edt(mask), indices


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
    zero = np.flatnonzero(labels.ravel() == 0)
    if zero.size:
        values.append(0)
        firsts.append(int(zero[0]))
    for value, box in enumerate(ndimage.find_objects(labels), start=1):
        if box is None:
            continue
        row = box[0].start
        line = labels[row, box[1]]
        values.append(value)
        firsts.append(row * width + box[1].start + int(np.argmax(line == value)))
    return np.asarray(values, dtype=labels.dtype), np.asarray(firsts, dtype=np.intp)

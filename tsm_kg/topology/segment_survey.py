"""The classic room segmentations compared by Bormann et al. (ICRA 2016), on a free-space mask.

Each function takes the cleaned free space (``True`` = free) and the
resolution, and returns a label image (0 = no room, ``1..n``). Parameters
are in metres and square metres, so one setting serves maps at any
resolution. They follow the survey's descriptions; the code is this
project's own:

* :func:`morphological`: erode the free space step by step; a part that
  breaks off with a room-sized area is a room seed and is not eroded
  further; the seeds then grow back over the free space (a wavefront).
  Erosion by *k* cells with a disc is the distance transform above *k*.
* :func:`distance`: threshold the distance transform at each level; take
  the level that gives the most room-sized parts as the seeds; grow them.
* :func:`voronoi`: on the medial axis (the pruned generalized Voronoi
  diagram), critical points are the cells with the least clearance in their
  neighbourhood; each is joined to its two nearest obstacle points (the
  critical line), the free space is cut along the lines, and the parts are
  merged by the survey's rules: a part smaller than the least room area
  joins its neighbour with the longest shared border, and so does a part
  whose border is mostly shared with one neighbour.

:func:`boundary_doors` turns any label image into doors: each run of
boundary between two regions is a door, its jambs at the run's two ends.

Examples
--------
>>> import numpy as np
>>> free = np.zeros((40, 81), dtype=bool)
>>> free[1:-1, 1:40] = True; free[1:-1, 41:80] = True; free[15:25, 40] = True
>>> labels = distance(free, 0.05, min_area=1.0, max_area=100.0)
>>> sorted(int(v) for v in np.unique(labels))
[0, 1, 2]
>>> [(u, v) for _, _, (u, v), _ in boundary_doors(labels, free)]
[(1, 2)]
"""

from __future__ import annotations

import math

import numpy as np

from tsm_kg.topology.fastgrid import edt, first_occurrence, nearest_at

__all__ = ["morphological", "distance", "voronoi", "grow", "renumber", "boundary_doors"]


def grow(seeds: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Spread seed labels over the free cells they reach, nearest seed first (a 4-connected wavefront)."""
    from skimage.segmentation import watershed

    if not (seeds > 0).any():
        return np.zeros(free.shape, dtype=np.int32)
    out = watershed(np.zeros(free.shape, dtype=np.uint8), markers=seeds.astype(np.int32), mask=free,
                    connectivity=1)
    return out.astype(np.int32)


def renumber(labels: np.ndarray) -> np.ndarray:
    """Labels renumbered ``1..n`` in scan order of their first cell; 0 stays 0."""
    uniq, first = first_occurrence(labels)
    order = [int(u) for _, u in sorted(zip(first.tolist(), uniq.tolist())) if u != 0]
    lut = np.zeros(int(labels.max()) + 1 if labels.size else 1, dtype=np.int32)
    for new, old in enumerate(order, start=1):
        lut[old] = new
    return lut[labels]


def _parts(mask: np.ndarray) -> tuple[np.ndarray, int]:
    from scipy import ndimage

    return ndimage.label(mask, structure=ndimage.generate_binary_structure(2, 1))


def morphological(free: np.ndarray, res: float, *, min_area: float, max_area: float) -> np.ndarray:
    """Morphological segmentation: seeds are the parts that break off room-sized as the free space erodes."""
    from scipy import ndimage

    dist = edt(free)
    seeds = np.zeros(free.shape, dtype=np.int32)
    taken = np.zeros(free.shape, dtype=bool)
    cell_area = res * res
    n = 0
    for k in range(1, int(dist.max()) + 1):
        parts, m = _parts((dist > k) & ~taken)
        if m == 0:
            break
        area = np.bincount(parts.ravel(), minlength=m + 1) * cell_area
        room = (area >= min_area) & (area <= max_area)
        room[0] = False
        if room.any():
            ids = np.flatnonzero(room)
            lut = np.zeros(m + 1, dtype=np.int32)
            lut[ids] = np.arange(n + 1, n + 1 + ids.size)
            new = lut[parts]
            seeds[new > 0] = new[new > 0]
            # A seed's whole part at the previous level is its own, so that
            # what erodes off it later does not seed a second room.
            taken |= ndimage.binary_dilation(new > 0, iterations=1) | (new > 0)
            n += ids.size
    return grow(seeds, free)


def distance(free: np.ndarray, res: float, *, min_area: float, max_area: float) -> np.ndarray:
    """Distance-transform segmentation: the threshold giving the most room-sized parts seeds the rooms."""
    dist = edt(free)
    best = (0, 0.0, None)
    cell_area = res * res
    for k in range(1, int(dist.max()) + 1):
        parts, m = _parts(dist > k)
        if m == 0:
            break
        area = np.bincount(parts.ravel(), minlength=m + 1) * cell_area
        room = (area >= min_area) & (area <= max_area)
        room[0] = False
        count = int(room.sum())
        if count > best[0]:
            best = (count, k, np.where(room[parts], parts, 0))
    if best[2] is None:
        parts, _ = _parts(free)
        return parts.astype(np.int32)
    return grow(best[2].astype(np.int32), free)


def _crossings(free: np.ndarray, dist: np.ndarray, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Jambs (a, b) of the crossing through each cell: nearest obstacle, and the first obstacle beyond the cell."""
    s = cells.astype(float)
    a = nearest_at(free, dist, cells[:, 0], cells[:, 1]).T.astype(float)
    d = s - a
    u = d / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)[:, None]
    steps = np.arange(1, int(2 * dist[cells[:, 0], cells[:, 1]].max()) + 5, dtype=float)
    ri = np.clip(np.rint(s[:, 0, None] + u[:, 0, None] * steps).astype(np.int64), 0, free.shape[0] - 1)
    ci = np.clip(np.rint(s[:, 1, None] + u[:, 1, None] * steps).astype(np.int64), 0, free.shape[1] - 1)
    hit = ~free[ri, ci]
    first = np.argmax(hit, axis=1)
    k = np.arange(len(cells))
    b = np.stack([ri[k, first], ci[k, first]], axis=1).astype(float)
    return a, b


def voronoi(free: np.ndarray, res: float, *, min_area: float, neighbourhood: float,
            max_door_width: float, shared_fraction: float = 0.4, min_point_distance: float = 0.8) -> np.ndarray:
    """Voronoi segmentation: critical lines at the medial axis's narrow points, then the survey's merging.

    Parameters
    ----------
    neighbourhood : float
        Radius (m) within which a critical point has the least clearance.
    max_door_width : float
        Critical points with a wider clearance (twice the distance) are dropped.
    shared_fraction : float
        A part whose border is more than this share one neighbour's merges into it.
    min_point_distance : float
        Of critical points closer than this (m), the narrowest stays.
    """
    from scipy import ndimage
    from skimage.draw import line as draw_line
    from skimage.morphology import skeletonize

    dist = edt(free)
    skeleton = skeletonize(free)
    neighbours = ndimage.convolve(skeleton.astype(np.uint8), np.ones((3, 3), np.uint8), mode="constant") - 1
    edge = skeleton & (neighbours == 2)
    clear = np.where(edge, dist, np.inf)
    k = max(1, int(round(neighbourhood / res)))
    local = clear <= ndimage.minimum_filter(clear, size=2 * k + 1, mode="constant", cval=np.inf)
    cells = np.argwhere(edge & local & (dist >= 1.5) & (2 * dist * res <= max_door_width))
    order = sorted(range(len(cells)), key=lambda i: (dist[tuple(cells[i])], tuple(cells[i])))
    kept: list[int] = []
    sup = min_point_distance / res
    for i in order:
        if all(math.dist(cells[i], cells[j]) >= sup for j in kept):
            kept.append(i)
    cut = np.zeros_like(free)
    if kept:
        pts = cells[kept]
        a, b = _crossings(free, dist, pts)
        for (ar, ac), (br, bc), (sr, sc) in zip(a.astype(int), b.astype(int), pts):
            # The two lines from the critical point to its two basis points.
            for (r0, c0) in ((ar, ac), (br, bc)):
                rr, cc = draw_line(int(sr), int(sc), int(r0), int(c0))
                cut[rr, cc] = True
    parts, n = _parts(free & ~cut)
    labels = grow(parts, free)
    return _merge_parts(labels, free, res, min_area, shared_fraction)


def _adjacency(labels: np.ndarray) -> tuple[dict[tuple[int, int], int], np.ndarray]:
    """Shared border length (4-neighbour steps) of every pair of touching labels, and each label's perimeter."""
    n = int(labels.max())
    perim = np.zeros(n + 1, dtype=np.int64)
    shared: dict[tuple[int, int], int] = {}
    for x, y in ((labels[:, :-1], labels[:, 1:]), (labels[:-1, :], labels[1:, :])):
        diff = x != y
        perim += np.bincount(x[diff], minlength=n + 1) + np.bincount(y[diff], minlength=n + 1)
        m = diff & (x > 0) & (y > 0)
        if m.any():
            pairs = np.stack([np.minimum(x[m], y[m]), np.maximum(x[m], y[m])])
            uniq, counts = np.unique(pairs, axis=1, return_counts=True)
            for (u, v), c in zip(uniq.T.tolist(), counts.tolist()):
                shared[(u, v)] = shared.get((u, v), 0) + c
    return shared, perim


def _merge_parts(labels: np.ndarray, free: np.ndarray, res: float, min_area: float, shared_fraction: float) -> np.ndarray:
    labels = renumber(labels)
    for _ in range(200):
        n = int(labels.max())
        if n <= 1:
            break
        area = np.bincount(labels.ravel(), minlength=n + 1) * res * res
        shared, perim = _adjacency(labels)
        best: dict[int, tuple[int, int]] = {}
        for (u, v), c in shared.items():
            for r, o in ((u, v), (v, u)):
                if r not in best or c > best[r][0]:
                    best[r] = (c, o)
        victim = None
        for r in sorted(range(1, n + 1), key=lambda r: area[r]):
            if r not in best:
                continue
            c, o = best[r]
            if area[r] < min_area or c > shared_fraction * perim[r]:
                victim = (r, o)
                break
        if victim is None:
            break
        labels = np.where(labels == victim[0], victim[1], labels)
        labels = renumber(labels)
    return labels


def boundary_doors(labels: np.ndarray, free: np.ndarray) -> list[tuple[tuple[float, float], tuple[float, float], tuple[int, int], float]]:
    """Doors of a label image: ``(jamb a, jamb b, (u, v), width)`` per boundary run, in cells (row, col).

    A run is a connected piece of the cells where regions ``u < v`` touch
    (4-neighbours); its jambs are its two extreme cells along its main
    direction, moved half a cell outward, and its width their distance.
    """
    from scipy import ndimage

    marks: dict[tuple[int, int], list[tuple[int, int]]] = {}
    h, w = labels.shape
    for dr, dc in ((0, 1), (1, 0)):
        x = labels[: h - dr, : w - dc]
        y = labels[dr:, dc:]
        m = (x != y) & (x > 0) & (y > 0)
        rr, cc = np.nonzero(m)
        for r, c in zip(rr.tolist(), cc.tolist()):
            u, v = int(x[r, c]), int(y[r, c])
            key = (min(u, v), max(u, v))
            marks.setdefault(key, []).extend([(r, c), (r + dr, c + dc)])
    out = []
    for key in sorted(marks):
        pts = np.array(sorted(set(marks[key])))
        r0, c0 = pts.min(axis=0)
        box = np.zeros(tuple(pts.max(axis=0) - pts.min(axis=0) + 1), dtype=bool)
        box[pts[:, 0] - r0, pts[:, 1] - c0] = True
        runs, m = ndimage.label(box, structure=np.ones((3, 3), dtype=bool))
        for i in range(1, m + 1):
            q = np.argwhere(runs == i).astype(float) + (r0, c0)
            centre = q.mean(axis=0)
            if len(q) > 1:
                _, _, vt = np.linalg.svd(q - centre, full_matrices=False)
                axis = vt[0]
            else:
                axis = np.array([1.0, 0.0])
            t = (q - centre) @ axis
            ja = centre + axis * (t.min() - 0.5)
            jb = centre + axis * (t.max() + 0.5)
            width = float(t.max() - t.min() + 1.0)
            out.append(((float(ja[0]), float(ja[1])), (float(jb[0]), float(jb[1])), key, width))
    return out

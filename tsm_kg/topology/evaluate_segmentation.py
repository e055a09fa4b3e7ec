"""Scores of a room segmentation against ground truth: rooms, room areas and doors.

Three views, as in the room-segmentation literature (Bormann et al., ICRA
2016, score segments by area overlap):

* **rooms**: predicted regions and true rooms are matched one to one by
  intersection over union (IoU) >= ``iou_threshold`` (the assignment that
  maximises total IoU). Precision = matched / predicted regions, recall =
  matched / true rooms.
* **area**, per cell, over the cells that belong to some true room: each
  predicted region counts the cells it shares with the true room it
  overlaps most (precision, over all its cells); each true room counts the
  cells it shares with the region that overlaps it most (recall, over all
  its cells). Over-segmentation lowers recall, under-segmentation lowers
  precision. These are *pixel-pooled*: big rooms weigh more.
* **Bormann** recall and precision, as the survey defines them: for each
  true room, its best overlap with one segment over the room's area, and
  for each segment, its best overlap with one true room over the segment's
  area (its cells inside true rooms), each averaged over rooms or segments.
* **doors**: door midpoints matched one to one (least total distance)
  within ``door_tolerance`` metres; and, of the matched doors, how many
  join the right rooms (through the room matching).

Examples
--------
>>> import numpy as np
>>> truth = np.array([[1, 1, 0, 2, 2]] * 2)
>>> pred = np.array([[1, 1, 1, 1, 1]] * 2)      # one region over both rooms
>>> s = evaluate_segmentation(pred, [], truth, [], resolution=1.0)
>>> s.rooms_matched, round(s.area_precision, 3), s.area_recall
(0, 0.5, 1.0)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from tsm_kg.errors import MapError
from tsm_kg.io.truth import DoorRecord
from tsm_kg.model.annotation import Annotation
from tsm_kg.topology.matching import match_points


@dataclass(frozen=True)
class SegmentationScores:
    """Figures of one evaluation (see the module docstring)."""

    rooms_true: int
    rooms_found: int
    rooms_matched: int
    room_precision: float
    room_recall: float
    room_f1: float
    mean_iou: float
    bormann_recall: float
    bormann_precision: float
    area_precision: float
    area_recall: float
    doors_true: int
    doors_found: int
    doors_matched: int
    door_precision: float
    door_recall: float
    door_rooms_correct: int
    mean_door_error: float

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def _ratio(n: float, d: float) -> float:
    return float(n) / d if d else (1.0 if n == 0 else 0.0)


def _f1(p: float, r: float) -> float:
    return 2 * p * r / (p + r) if p + r > 0 else 0.0


def evaluate_segmentation(
    pred_labels: np.ndarray,
    pred_doors: Sequence[DoorRecord],
    true_labels: np.ndarray,
    true_doors: Sequence[DoorRecord],
    *,
    resolution: float,
    iou_threshold: float = 0.5,
    door_tolerance: float = 0.5,
) -> SegmentationScores:
    """Score a segmentation (label image + doors) against the true one.

    Parameters
    ----------
    pred_labels, true_labels : ndarray of int, shape (H, W)
        0 = no room, ``k > 0`` = room k. Same shape.
    pred_doors, true_doors : sequences of :class:`DoorRecord`
        ``rooms`` hold label ids of the respective image, if known.
    resolution : float
        Metres per cell (for nothing but checks; distances are in metres).
    iou_threshold : float
        Least IoU of a room match.
    door_tolerance : float
        Largest midpoint distance of a door match, metres.
    """
    from scipy.optimize import linear_sum_assignment

    pred = np.asarray(pred_labels)
    true = np.asarray(true_labels)
    if pred.shape != true.shape:
        raise MapError(f"label images differ in shape: predicted {pred.shape}, true {true.shape}")
    if not resolution > 0:
        raise MapError(f"resolution {resolution!r} must be positive")
    p_ids = [int(i) for i in np.unique(pred) if i != 0]
    t_ids = [int(i) for i in np.unique(true) if i != 0]
    # Overlap counts between every region and every true room, in one pass.
    both = (pred > 0) & (true > 0)
    overlap = np.zeros((len(p_ids), len(t_ids)), dtype=np.int64)
    if both.any():
        pi = np.searchsorted(p_ids, pred[both])
        ti = np.searchsorted(t_ids, true[both])
        np.add.at(overlap, (pi, ti), 1)
    p_count = np.bincount(pred.ravel().astype(np.int64) - min(0, int(pred.min(initial=0))))
    t_count = np.bincount(true.ravel().astype(np.int64) - min(0, int(true.min(initial=0))))
    p_size = p_count[np.array(p_ids, dtype=np.int64)] if p_ids else np.zeros(0, np.int64)
    t_size = t_count[np.array(t_ids, dtype=np.int64)] if t_ids else np.zeros(0, np.int64)
    p_in_truth = overlap.sum(axis=1)

    iou = np.zeros_like(overlap, dtype=float)
    if overlap.size:
        union = p_size[:, None] + t_size[None, :] - overlap
        iou = np.where(union > 0, overlap / np.maximum(union, 1), 0.0)
    matches: dict[int, int] = {}  # predicted label -> true label
    ious: list[float] = []
    if iou.size:
        rows, cols = linear_sum_assignment(-iou)
        for r, c in zip(rows, cols):
            if iou[r, c] >= iou_threshold:
                matches[p_ids[r]] = t_ids[c]
                ious.append(float(iou[r, c]))

    best_p = overlap.max(axis=1) if overlap.size else np.zeros(len(p_ids))
    best_t = overlap.max(axis=0) if overlap.size else np.zeros(len(t_ids))
    seen = p_in_truth > 0
    bormann_p = float(np.mean(best_p[seen] / p_in_truth[seen])) if seen.any() else (1.0 if not t_ids else 0.0)
    bormann_r = float(np.mean(best_t / np.maximum(t_size, 1))) if t_ids else 1.0
    area_p = _ratio(overlap.max(axis=1).sum() if overlap.size else 0, p_in_truth.sum())
    area_r = _ratio(overlap.max(axis=0).sum() if overlap.size else 0, t_size.sum())

    # Doors: one-to-one by least total midpoint distance, within the tolerance.
    d_matched = 0
    d_correct = 0
    errors: list[float] = []
    for r, c, dist in match_points([d.midpoint for d in pred_doors], [d.midpoint for d in true_doors], door_tolerance):
        d_matched += 1
        errors.append(dist)
        pd, td = pred_doors[r], true_doors[c]
        if pd.rooms is not None and td.rooms is not None:
            mapped = {matches.get(k) for k in pd.rooms}
            if mapped == set(td.rooms):
                d_correct += 1
    return SegmentationScores(
        rooms_true=len(t_ids),
        rooms_found=len(p_ids),
        rooms_matched=len(matches),
        room_precision=_ratio(len(matches), len(p_ids)),
        room_recall=_ratio(len(matches), len(t_ids)),
        room_f1=_f1(_ratio(len(matches), len(p_ids)), _ratio(len(matches), len(t_ids))),
        mean_iou=float(np.mean(ious)) if ious else 0.0,
        bormann_recall=bormann_r,
        bormann_precision=bormann_p,
        area_precision=float(area_p),
        area_recall=float(area_r),
        doors_true=len(true_doors),
        doors_found=len(pred_doors),
        doors_matched=d_matched,
        door_precision=_ratio(d_matched, len(pred_doors)),
        door_recall=_ratio(d_matched, len(true_doors)),
        door_rooms_correct=d_correct,
        mean_door_error=float(np.mean(errors)) if errors else 0.0,
    )


def doors_of_annotation(annotation: Annotation) -> list[DoorRecord]:
    """Doors of an automatic annotation, rooms as label ids (``room_<k>`` -> k, the label image's ids)."""
    index = {r.id: k for k, r in enumerate(annotation.rooms, start=1)}
    return [
        DoorRecord(d.a, d.b, None if d.rooms is None else (index[d.rooms[0]], index[d.rooms[1]]))
        for d in annotation.doors
    ]


def annotation_labels(grid, annotation: Annotation, source: str = "") -> np.ndarray:
    """The label image of an annotation: room ``k`` (its ``k``-th room) on its region once the doors are closed.

    Door cells, which the closing leaves unlabelled, go to the room beside
    them (the nearest labelled cell, within two cells).
    """
    from scipy import ndimage

    from tsm_kg.topology.doors import close_doors

    regions = close_doors(grid, annotation, source)
    lut = np.zeros(int(regions.labels.max()) + 1, dtype=np.int32)
    for k, room in enumerate(annotation.rooms, start=1):
        lut[regions.room_region[room.id]] = k
    labels = lut[regions.labels]
    missing = (grid.state == 0) & (labels == 0)
    if missing.any() and (labels > 0).any():
        dist, (ir, ic) = ndimage.distance_transform_edt(labels == 0, return_indices=True)
        take = missing & (dist <= 2.0)
        labels[take] = labels[ir[take], ic[take]]
    return labels


def true_doors_of_regions(grid, labels: np.ndarray, closing: np.ndarray | None = None) -> list[DoorRecord]:
    """Doors of a true region image: its closing lines' pieces on free cells, or else the rooms' boundaries.

    ``closing`` is the black mask of a closed-doorways image
    (:func:`tsm_kg.io.regions.closing_lines`): each 8-connected piece of it
    on the map's free cells is a doorway line, its jambs at the piece's two
    ends. Without it, every run of boundary between two rooms is a door
    (:func:`tsm_kg.topology.segment_survey.boundary_doors`).
    """
    from scipy import ndimage

    from tsm_kg.topology.segment_survey import boundary_doors

    def world(r: float, c: float) -> tuple[float, float]:
        x = grid.origin[0] + (c + 0.5) * grid.resolution
        y = grid.origin[1] + (grid.height - r - 0.5) * grid.resolution
        return (round(float(x), 6), round(float(y), 6))

    if closing is None:
        return [DoorRecord(world(*a), world(*b), rooms) for a, b, rooms, _ in boundary_doors(labels, grid.state == 0)]
    lines, n = ndimage.label(closing & (grid.state == 0), structure=np.ones((3, 3), dtype=bool))
    near = ndimage.grey_dilation(labels, size=(3, 3))
    out = []
    for i, sl in enumerate(ndimage.find_objects(lines), start=1):
        if sl is None:
            continue
        q = np.argwhere(lines[sl] == i).astype(float) + (sl[0].start, sl[1].start)
        centre = q.mean(axis=0)
        axis = np.linalg.svd(q - centre, full_matrices=False)[2][0] if len(q) > 1 else np.array([1.0, 0.0])
        t = (q - centre) @ axis
        a, b = centre + axis * (t.min() - 0.5), centre + axis * (t.max() + 0.5)
        touching = sorted({int(v) for v in near[lines == i] if v > 0})
        rooms = (touching[0], touching[1]) if len(touching) == 2 else None
        out.append(DoorRecord(world(*a), world(*b), rooms))
    return out


def evaluate_segmentation_files(map_yaml, topology_yaml, truth_png, *, iou_threshold: float = 0.5,
                                door_tolerance: float = 0.5) -> SegmentationScores:
    """Score a topology annotation (e.g. from ``tsm-kg topology --auto``) against a true region image.

    Only the map's free cells are scored: wall and furniture pixels of the
    truth belong to no room. Raises :class:`~tsm_kg.errors.FormatError` (or
    a subclass) naming the file when a file is unusable or the image's size
    is not the map's.
    """
    from tsm_kg.io import annotation as annotation_io
    from tsm_kg.io.regions import closing_lines, read_regions
    from tsm_kg.io.rosmap import load_map

    grid = load_map(map_yaml)
    ann = annotation_io.read(topology_yaml)
    kind, truth = read_regions(truth_png)
    if truth.shape != grid.state.shape:
        raise MapError(f"{truth_png}: region image is {truth.shape[1]}x{truth.shape[0]} pixels, "
                       f"the map {map_yaml} is {grid.width}x{grid.height}")
    truth = np.where(grid.state == 0, truth, 0)
    pred = annotation_labels(grid, ann, str(topology_yaml))
    closing = closing_lines(truth_png) if kind == "closed" else None
    true_doors = true_doors_of_regions(grid, truth, closing)
    return evaluate_segmentation(pred, doors_of_annotation(ann), truth, true_doors, resolution=grid.resolution,
                                 iou_threshold=iou_threshold, door_tolerance=door_tolerance)

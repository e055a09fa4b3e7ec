"""Spurious Detection Rejection (SDR, paper III-C-3): the online filters of each frame's detections.

SDR cleans the detector's output at three places:

1. *region proposals*: non-maximum suppression (:func:`tsm_kg.boxes.nms`) deletes boxes
   that repeat a better-scored box;
2. *object recognition*: detections below the object threshold and
   detections of ignored classes (floor, wall, ceiling and the paper's road,
   sky, building, people and animals: :data:`DEFAULT_IGNORE`) are deleted
   (:func:`filter_detections`, which also counts every rejection by reason);
3. *relation extraction*: within one keyframe group every object pair keeps
   its most frequent relation, all of them on a tie (:func:`vote_relations`),
   and a relation survives only if the relation prior gives it a probability
   of at least the threshold (0.5 in the paper), eqs. 18-19
   (:func:`prior_filter`).

The prior itself, a dictionary counted offline (from Visual Genome or by
hand), is :mod:`tsm_kg.perception.prior`.

Examples
--------
>>> vote_relations([("a", "on", "b", 1.0), ("a", "on", "b", 1.0), ("a", "near", "b", 1.0)])
[('a', 'on', 'b', 1.0)]
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Iterable
from typing import Any

import numpy as np

from tsm_kg.boxes import nms
from tsm_kg.perception.detection import Detection, FrameDetections
from tsm_kg.perception.prior import PredicateStats, RelationPrior, normalize_label, normalize_predicate, pixel_distance

__all__ = [
    "DEFAULT_IGNORE",
    "filter_detections",
    "vote_relations",
    "prior_filter",
]

DEFAULT_IGNORE: frozenset[str] = frozenset(
    {
        # room structure (ScanNet names them; they are not objects of a scene graph)
        "floor", "wall", "ceiling", "floor mat",
        # outdoor classes of the paper
        "road", "sky", "building", "street", "sidewalk", "tree", "grass", "cloud",
        # people
        "person", "people", "man", "woman", "boy", "girl", "child", "kid", "lady", "guy", "player", "men",
        # animals
        "animal", "dog", "cat", "bird", "horse", "cow", "sheep", "elephant", "bear", "zebra", "giraffe",
    }
)  # fmt: skip


def filter_detections(
    dets: FrameDetections,
    *,
    score_threshold: float = 0.25,
    ignore: Iterable[str] = DEFAULT_IGNORE,
    nms_iou: float = 0.5,
    class_agnostic_nms: bool = False,
    min_box_size: float = 0.0,
) -> tuple[FrameDetections, Counter]:
    """Object-level SDR: drop low scores, ignored classes, tiny boxes and duplicates (NMS).

    Parameters
    ----------
    dets : FrameDetections
    score_threshold : float
        The object detection threshold of Table 2: a detection whose best
        score is below it is rejected (``"low_score"``).
    ignore : iterable of str
        Class names to delete (``"ignored_label"``), compared after
        :func:`normalize_label`.
    nms_iou : float
        IoU above which the lower-scored of two boxes is deleted (``"nms"``);
        per class unless ``class_agnostic_nms``.
    min_box_size : float
        Boxes whose shorter side is below this many pixels are deleted
        (``"too_small"``).

    Returns
    -------
    kept : FrameDetections
        The surviving detections in their original order, with the relations
        among them re-indexed (relations touching a deleted detection go).
    rejected : collections.Counter
        Number of deleted detections by reason.

    Examples
    --------
    >>> d = lambda box, lab, s: Detection(box, ((lab, s),))
    >>> fd = FrameDetections(0, (d((0, 0, 9, 9), "cup", 0.9), d((0, 0, 9, 9), "wall", 0.9),
    ...                          d((1, 0, 9, 9), "cup", 0.8), d((20, 0, 29, 9), "cup", 0.1)))
    >>> kept, rejected = filter_detections(fd)
    >>> [k.box for k in kept.detections], sorted(rejected.items())
    ([(0, 0, 9, 9)], [('ignored_label', 1), ('low_score', 1), ('nms', 1)])
    """
    ignored = {normalize_label(x) for x in ignore}
    rejected: Counter = Counter(dets.rejected)
    candidates: list[int] = []
    for i, d in enumerate(dets.detections):
        x0, y0, x1, y1 = d.box
        if d.score < score_threshold:
            rejected["low_score"] += 1
        elif normalize_label(d.label) in ignored:
            rejected["ignored_label"] += 1
        elif min(x1 - x0, y1 - y0) < min_box_size:
            rejected["too_small"] += 1
        else:
            candidates.append(i)
    keep: set[int] = set()
    groups: dict[str, list[int]] = defaultdict(list)
    for i in candidates:
        groups["" if class_agnostic_nms else normalize_label(dets.detections[i].label)].append(i)
    for members in groups.values():
        boxes = np.array([dets.detections[i].box for i in members], dtype=np.float64)
        scores = np.array([dets.detections[i].score for i in members], dtype=np.float64)
        kept_local = nms(boxes, scores, nms_iou)
        keep.update(members[k] for k in kept_local)
        rejected["nms"] += len(members) - len(kept_local)
    if not rejected["nms"]:
        del rejected["nms"]
    order = sorted(keep)
    new_index = {old: new for new, old in enumerate(order)}
    relations = tuple(
        (new_index[i], p, new_index[j], s) for i, p, j, s in dets.relations if i in new_index and j in new_index
    )
    return FrameDetections(dets.frame_index, tuple(dets.detections[i] for i in order), relations), rejected


# --------------------------------------------------------------------------- relation voting


def vote_relations(votes: Iterable[tuple[Any, str, Any, float]]) -> list[tuple[Any, str, Any, float]]:
    """Keep the most frequent predicate of every ordered object pair; on a tie keep them all.

    ``votes`` are ``(subject, predicate, object, score)`` from all frames of
    one keyframe group. The result holds one ``(subject, predicate, object,
    mean score)`` per kept relation, sorted by pair then predicate.

    >>> vote_relations([(1, "on", 2, 0.6), (1, "near", 2, 0.8), (2, "under", 1, 1.0)])
    [(1, 'near', 2, 0.8), (1, 'on', 2, 0.6), (2, 'under', 1, 1.0)]
    """
    tally: dict[tuple[Any, Any], dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for subject, predicate, obj, score in votes:
        tally[(subject, obj)][predicate].append(float(score))
    out: list[tuple[Any, str, Any, float]] = []
    for (subject, obj), by_predicate in sorted(tally.items(), key=lambda kv: (str(kv[0][0]), str(kv[0][1]))):
        most = max(len(v) for v in by_predicate.values())
        for predicate in sorted(by_predicate):
            scores = by_predicate[predicate]
            if len(scores) == most:
                out.append((subject, predicate, obj, sum(scores) / len(scores)))
    return out


# --------------------------------------------------------------------------- the prior, online (eqs. 18-19)


def prior_filter(
    dets: FrameDetections,
    prior: RelationPrior,
    threshold: float = 0.5,
    *,
    unknown_pairs: str = "keep",
) -> tuple[list[tuple[int, str, int, float]], int]:
    """Relation-level SDR on one frame: keep relations whose eq. 18 probability reaches ``threshold``.

    Each relation ``(i, predicate, j, score)`` of ``dets`` is looked up by the
    best labels of detections ``i`` and ``j`` and the :func:`pixel_distance`
    of their boxes. ``unknown_pairs`` says what happens to a class pair the
    prior has never seen: ``"keep"`` it with the detector's score (the prior
    cannot judge it) or ``"reject"`` it.

    Returns
    -------
    kept : list of (i, predicate, j, probability)
        Predicates normalised (:func:`normalize_predicate`).
    rejected : int
        How many relations fell below the threshold or were unknown and rejected.

    Examples
    --------
    >>> prior = RelationPrior({("cup", "table"): {"on": PredicateStats(0.8, 0.3, 0.1)}})
    >>> d = lambda box, lab: Detection(box, ((lab, 1.0),))
    >>> fd = FrameDetections(0, (d((4, 0, 6, 2), "cup"), d((0, 1, 10, 8), "table")),
    ...                      ((0, "on", 1, 0.9), (0, "near", 1, 0.9)))
    >>> kept, rejected = prior_filter(fd, prior)
    >>> [(i, p, j, round(s, 3)) for i, p, j, s in kept], rejected
    ([(0, 'on', 1, 0.772)], 1)
    """
    if unknown_pairs not in ("keep", "reject"):
        raise ValueError(f"unknown_pairs must be 'keep' or 'reject', not {unknown_pairs!r}")
    kept: list[tuple[int, str, int, float]] = []
    rejected = 0
    for i, predicate, j, score in dets.relations:
        a, b = dets.detections[i], dets.detections[j]
        predicate = normalize_predicate(predicate)
        pr = prior.probability(a.label, predicate, b.label, pixel_distance(a.box, b.box))
        if pr is None:
            if unknown_pairs == "keep":
                kept.append((i, predicate, j, float(score)))
            else:
                rejected += 1
        elif pr >= threshold:
            kept.append((i, predicate, j, pr))
        else:
            rejected += 1
    return kept, rejected

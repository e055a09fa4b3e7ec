"""Scene-graph evaluation: Recall@K with and without graph constraint, and mean recall.

A ground-truth triplet ``(subject, predicate, object)`` is recalled at K
when one of the image's K best predicted triplets has the same subject
class, predicate and object class, and boxes overlapping the ground-truth
subject and object boxes by IoU >= 0.5 each. A predicted triplet's score is
``subject class score x object class score x predicate score``.

- **With graph constraint** (``constraint=True``): each ordered pair
  contributes one triplet, its best predicate other than "no relation".
- **Without** (``constraint=False``): each pair contributes a triplet for
  every predicate (Newell & Deng 2017; Neural Motifs' "no graph constraint").

``R@K`` is the mean over images with ground-truth triplets of the recalled
fraction. ``mR@K`` averages, for each predicate, its per-image recall over
the images where it occurs, then averages over the predicates that occur.

Every figure this module reports is a :class:`Recall` that carries its
protocol (predcls, sgcls, sgdet), its K and its constraint mode, and prints
them with the value.

Examples
--------
>>> import numpy as np
>>> gt = GroundTruth(np.array([[0, 0, 10, 10], [20, 0, 30, 10.]]), np.array([1, 2]), np.array([[0, 1, 1]]))
>>> pred = Prediction(gt.boxes, np.array([1, 2]), np.ones(2), np.zeros((2, 3)), np.array([[0, 1], [1, 0]]),
...                   np.array([[0.1, 0.2, 0.7], [0.5, 0.3, 0.2]]))
>>> r = evaluate_predictions([pred], [gt], "predcls", ks=(1, 3), num_predicates=2)
>>> print(r["R@1"])
PredCls R@1 (graph constraint) = 0.0000 on 1 images
>>> print(r["ngR@3"].value, r["R@3"].value)
1.0 0.0
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from tsm_kg.boxes import box_iou
from tsm_kg.sgg.predict import PROTOCOLS, Prediction

__all__ = ["GroundTruth", "Recall", "triplets", "evaluate_predictions", "FrequencyBaseline", "Prediction"]

_PROTOCOL_NAMES = {"predcls": "PredCls", "sgcls": "SGCls", "sgdet": "SGDet"}


@dataclass(frozen=True, eq=False)
class GroundTruth:
    """One image's ground truth: boxes (N, 4), labels (N,) 1-based, relations (M, 3) ``(s, predicate, o)``."""

    boxes: np.ndarray
    labels: np.ndarray
    relations: np.ndarray


@dataclass(frozen=True)
class Recall:
    """One recall figure with its protocol, K, constraint mode and kind ("R" or "mR")."""

    protocol: str
    k: int
    constraint: bool
    kind: str
    value: float
    images: int

    def __str__(self) -> str:
        mode = "graph constraint" if self.constraint else "no graph constraint"
        return f"{_PROTOCOL_NAMES[self.protocol]} {self.kind}@{self.k} ({mode}) = {self.value:.4f} on {self.images} images"


def triplets(pred: Prediction, constraint: bool) -> tuple[np.ndarray, np.ndarray]:
    """Predicted triplets ``(pair index, predicate)`` (T, 2) and scores (T,), best first (stable)."""
    P = len(pred.pairs)
    ps = np.asarray(pred.predicate_scores, float).reshape(P, -1)
    if P == 0 or ps.shape[1] < 2:
        return np.zeros((0, 2), int), np.zeros(0)
    obj = pred.label_scores[pred.pairs[:, 0]] * pred.label_scores[pred.pairs[:, 1]]
    fg = ps[:, 1:] * obj[:, None]
    if constraint:
        best = np.argmax(fg, axis=1)  # first best on ties
        trip = np.stack([np.arange(P), best + 1], axis=1)
        scores = fg[np.arange(P), best]
    else:
        pp, cc = np.meshgrid(np.arange(P), np.arange(1, ps.shape[1]), indexing="ij")
        trip = np.stack([pp.ravel(), cc.ravel()], axis=1)
        scores = fg.ravel()
    order = np.argsort(-scores, kind="stable")
    return trip[order], scores[order]


def _hits(pred: Prediction, gt: GroundTruth, constraint: bool, k: int) -> np.ndarray:
    """For each ground-truth relation: recalled among the ``k`` best triplets?"""
    rels = np.asarray(gt.relations, int).reshape(-1, 3)
    hit = np.zeros(len(rels), bool)
    trip, _ = triplets(pred, constraint)
    trip = trip[:k]
    if len(trip) == 0 or len(rels) == 0:
        return hit
    overlap = box_iou(pred.boxes, gt.boxes) >= 0.5  # (N_pred, N_gt)
    same = pred.labels[:, None] == np.asarray(gt.labels)[None, :]
    ok = overlap & same
    s, o = pred.pairs[trip[:, 0], 0], pred.pairs[trip[:, 0], 1]
    for r, (gs, gp, go) in enumerate(rels):
        hit[r] = bool(np.any((trip[:, 1] == gp) & ok[s, gs] & ok[o, go]))
    return hit


def evaluate_predictions(preds: Sequence[Prediction], gts: Sequence[GroundTruth], protocol: str,
                         ks: Iterable[int] = (20, 50, 100), num_predicates: int | None = None) -> dict[str, Recall]:  # fmt: skip
    """Recall figures of ``preds`` against ``gts`` (same order), all labelled with ``protocol``.

    Returns a dict with keys ``R@K`` / ``mR@K`` (graph constraint) and
    ``ngR@K`` / ``ngmR@K`` (no graph constraint) for each K.
    """
    if protocol not in PROTOCOLS:
        raise ValueError(f"unknown protocol {protocol!r}; expected one of {', '.join(PROTOCOLS)}")
    if len(preds) != len(gts):
        raise ValueError(f"{len(preds)} predictions for {len(gts)} ground truths")
    if num_predicates is None:
        num_predicates = max([p.predicate_scores.shape[1] - 1 for p in preds if len(p.pairs)] or [0])
    out: dict[str, Recall] = {}
    for constraint in (True, False):
        prefix = "" if constraint else "ng"
        for k in ks:
            per_image, per_pred = [], [[] for _ in range(num_predicates + 1)]
            for pred, gt in zip(preds, gts):
                rels = np.asarray(gt.relations, int).reshape(-1, 3)
                if len(rels) == 0:
                    continue
                hit = _hits(pred, gt, constraint, k)
                per_image.append(hit.mean())
                for c in np.unique(rels[:, 1]):
                    per_pred[c].append(hit[rels[:, 1] == c].mean())
            n = len(per_image)
            out[f"{prefix}R@{k}"] = Recall(protocol, k, constraint, "R", float(np.mean(per_image)) if n else 0.0, n)
            seen = [np.mean(v) for v in per_pred if v]
            out[f"{prefix}mR@{k}"] = Recall(protocol, k, constraint, "mR", float(np.mean(seen)) if seen else 0.0, n)
    return out


class FrequencyBaseline:
    """Predicate prior from training triplets given the subject and object classes (Zellers et al. 2018's FREQ).

    ``p(predicate | subject class, object class)`` is the predicate's share
    among training relations of that class pair (uniform for unseen pairs);
    the "no relation" column is 0.

    >>> fb = FrequencyBaseline(2, 2).fit([(np.array([1, 2]), np.array([[0, 2, 1], [1, 1, 0]]))])
    >>> fb.scores(np.array([1, 2]), np.array([[0, 1], [1, 0]])).tolist()
    [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]
    """

    def __init__(self, num_objects: int, num_predicates: int) -> None:
        self.counts = np.zeros((num_objects + 1, num_objects + 1, num_predicates + 1))

    def fit(self, samples: Iterable[tuple[np.ndarray, np.ndarray]]) -> FrequencyBaseline:
        """Count ``(labels, relations)`` of training images."""
        for labels, rels in samples:
            for s, p, o in np.asarray(rels, int).reshape(-1, 3):
                self.counts[labels[s], labels[o], p] += 1
        return self

    def scores(self, labels: np.ndarray, pairs: np.ndarray) -> np.ndarray:
        """Predicate distributions (P, num_predicates + 1) for ``pairs`` of objects of classes ``labels``."""
        c = self.counts[labels[pairs[:, 0]], labels[pairs[:, 1]]] if len(pairs) else np.zeros((0, self.counts.shape[2]))
        c = c.copy()
        c[:, 0] = 0.0
        total = c.sum(axis=1, keepdims=True)
        uniform = np.full_like(c, 1.0 / max(1, c.shape[1] - 1))
        uniform[:, 0] = 0.0
        return np.where(total > 0, c / np.maximum(total, 1e-12), uniform)

    def predict(self, boxes: np.ndarray, labels: np.ndarray, label_scores: np.ndarray | None = None) -> Prediction:
        """A :class:`Prediction` over all ordered pairs of the given objects (PredCls when labels are ground truth)."""
        n = len(labels)
        ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        off = ii != jj
        pairs = np.stack([ii[off], jj[off]], axis=1).reshape(-1, 2)
        ls = np.ones(n) if label_scores is None else np.asarray(label_scores, float)
        return Prediction(np.asarray(boxes, float), np.asarray(labels, int), ls,
                          np.zeros((n, self.counts.shape[0])), pairs, self.scores(np.asarray(labels, int), pairs))  # fmt: skip

"""``fnet``: a Factorizable Network checkpoint (:mod:`tsm_kg.sgg`) as a detector backend.

Per frame the model proposes boxes with its RPN (SGDet), classifies them
and scores every ordered pair's predicates (paper III-B). Each kept object
becomes a :class:`~tsm_kg.perception.detectors.base.Detection` with its
top-k labels (the class distribution without background, best first); each
pair whose best predicate reaches ``relation_threshold`` becomes one
relation ``(i, predicate, j, score)`` with ``score`` the predicate's
probability. From there detections and relations go through SDR, the local
graphs and the same-node merge like any backend's.

Options
-------
weights : path
    An F-Net checkpoint (``tsm-kg sgg train`` writes one).
vocabulary : path, optional
    A folder holding ``objects.txt`` and ``predicates.txt``, or a text file
    of object names one a line, renaming the checkpoint's classes (same
    count and order); default: the names stored in the checkpoint.
top_k, score_threshold, relation_threshold, max_relations : as named.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from tsm_kg.errors import ModelError
from tsm_kg.perception.detection import Detection, FrameDetections
from tsm_kg.perception.detectors.base import register

__all__ = ["FNetDetector"]


def _names(path: Path) -> list[str]:
    try:
        names = [ln.strip() for ln in path.read_text(encoding="utf-8").splitlines() if ln.strip()]
    except OSError as exc:
        raise ModelError(f"vocabulary file {path} cannot be read: {exc.strerror or exc}") from None
    if not names:
        raise ModelError(f"vocabulary file {path} lists no names")
    return names


@register("fnet")
class FNetDetector:
    """Objects and relations of one frame from an F-Net checkpoint (see the module docstring)."""

    name = "fnet"

    def __init__(self, weights: str | os.PathLike[str], vocabulary: str | os.PathLike[str] | None = None,
                 top_k: int = 5, score_threshold: float = 0.05, relation_threshold: float = 0.1,
                 max_relations: int = 50, threads: int | None = None) -> None:  # fmt: skip
        import torch

        from tsm_kg.sgg.model import load_checkpoint

        if threads:
            torch.set_num_threads(int(threads))
        self.model, vocab, _ = load_checkpoint(weights)
        objects, predicates = list(vocab["objects"]), list(vocab["predicates"])
        if vocabulary is not None:
            v = Path(vocabulary)
            if v.is_dir():
                objects, predicates = _names(v / "objects.txt"), _names(v / "predicates.txt")
            else:
                objects = _names(v)
            if len(objects) != len(vocab["objects"]) or len(predicates) != len(vocab["predicates"]):
                raise ModelError(
                    f"vocabulary {v} names {len(objects)} objects / {len(predicates)} predicates but the checkpoint "
                    f"{weights} has {len(vocab['objects'])} / {len(vocab['predicates'])}"
                )
        self.objects = objects
        self.predicates = predicates
        self.top_k = int(top_k)
        self.score_threshold = float(score_threshold)
        self.relation_threshold = float(relation_threshold)
        self.max_relations = int(max_relations)

    def detect(self, frame: Any) -> FrameDetections:
        """Detections (top-k labels, no masks) and scored relations of one frame."""
        from tsm_kg.sgg.predict import predict

        pred = predict(self.model, frame.color, "sgdet")
        keep: dict[int, int] = {}
        dets = []
        for n, (box, probs) in enumerate(zip(pred.boxes.tolist(), pred.object_probs)):
            fg = probs[1:]
            ranked = np.argsort(-fg, kind="stable")[: self.top_k]
            if fg[ranked[0]] < self.score_threshold or not (box[2] > box[0] and box[3] > box[1]):
                continue
            keep[n] = len(dets)
            dets.append(Detection(tuple(box), tuple((self.objects[k], float(fg[k])) for k in ranked)))
        rels = []
        for (i, j), ps in zip(pred.pairs.tolist(), pred.predicate_scores):
            if i not in keep or j not in keep:
                continue
            c = int(np.argmax(ps[1:])) + 1
            if ps[c] >= self.relation_threshold:
                rels.append((keep[i], self.predicates[c - 1], keep[j], float(ps[c])))
        rels.sort(key=lambda r: -r[3])
        return FrameDetections(frame.index, tuple(dets), tuple(rels[: self.max_relations]))

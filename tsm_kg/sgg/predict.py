"""Inference: one image -> a scored scene graph, under the three standard protocols.

Protocols (Xu et al. 2017):

``predcls``
    Ground-truth boxes and object classes are given; only predicates are predicted.
``sgcls``
    Ground-truth boxes are given; object classes and predicates are predicted.
``sgdet``
    Nothing is given: the RPN proposes boxes (F-Net's "SGGen"/"SGDet").

A :class:`Prediction` keeps every ordered pair's whole predicate
distribution, so the evaluator can rank triplets with or without the graph
constraint.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from tsm_kg.boxes import nms
from tsm_kg.errors import ConfigError
from tsm_kg.sgg.model import FNet

__all__ = ["PROTOCOLS", "Prediction", "predict"]

PROTOCOLS = ("predcls", "sgcls", "sgdet")


@dataclass(frozen=True, eq=False)
class Prediction:
    """A scored scene graph of one image.

    Attributes
    ----------
    boxes : ndarray (N, 4) float
        Object boxes in image pixels.
    labels : ndarray (N,) int
        Object classes, 1-based.
    label_scores : ndarray (N,) float
        Probability of each object's class (1.0 when given).
    object_probs : ndarray (N, num_objects + 1) float
        Each object's whole class distribution (column 0 background).
    pairs : ndarray (P, 2) int
        ``(subject, object)`` indices.
    predicate_scores : ndarray (P, num_predicates + 1) float
        Softmax over predicates per pair, column 0 "no relation".
    """

    boxes: np.ndarray
    labels: np.ndarray
    label_scores: np.ndarray
    object_probs: np.ndarray
    pairs: np.ndarray
    predicate_scores: np.ndarray


def predict(model: FNet, image: Any, protocol: str = "sgdet", boxes: Any = None, labels: Any = None) -> Prediction:
    """Run ``model`` on an RGB uint8 image (H, W, 3) under ``protocol``.

    ``boxes`` (image pixels) are required for ``predcls`` and ``sgcls``,
    ``labels`` (1-based) for ``predcls``; for ``sgdet``, ``boxes`` may give
    proposals from another detector instead of the RPN's.

    Raises
    ------
    ConfigError
        For an unknown protocol or missing ground truth.
    """
    if protocol not in PROTOCOLS:
        raise ConfigError(f"unknown protocol {protocol!r}; expected one of {', '.join(PROTOCOLS)}")
    if protocol in ("predcls", "sgcls") and boxes is None:
        raise ConfigError(f"protocol {protocol!r} needs the ground-truth boxes")
    if protocol == "predcls" and labels is None:
        raise ConfigError("protocol 'predcls' needs the ground-truth labels")
    model.eval()
    x, scale = model.prepare_image(image)
    with torch.inference_mode():
        feat = model.features(x)
        if boxes is not None:
            b = torch.as_tensor(np.asarray(boxes, np.float32)).reshape(-1, 4) * scale
            box_scores = None
        else:
            b, box_scores = model.propose(feat, tuple(x.shape[-2:]))
        out = model.relate(feat, b, box_scores)
        probs = torch.softmax(out.object_logits, dim=1)
        if protocol == "predcls":
            lab = torch.as_tensor(np.asarray(labels, np.int64)).reshape(-1)
            lab_scores = torch.ones(len(lab))
        else:
            lab_scores, lab = probs[:, 1:].max(dim=1)
            lab = lab + 1
        pred = torch.softmax(out.predicate_logits, dim=1)
        keep = torch.arange(len(b))
        if boxes is None and len(b):
            # SGDet: the best-scoring objects after class-aware NMS (object_nms_iou), at most max_objects
            iou = model.config.object_nms_iou
            order = nms(b + (lab[:, None] * 1e4).float(), lab_scores, iou)[: model.config.max_objects]
            keep = torch.sort(order).values
        remap = torch.full((len(b),), -1, dtype=torch.long)
        remap[keep] = torch.arange(len(keep))
        pair_ok = (remap[out.pairs[:, 0]] >= 0) & (remap[out.pairs[:, 1]] >= 0) if len(out.pairs) else torch.zeros(0, dtype=torch.bool)
        pairs = remap[out.pairs[pair_ok]] if len(out.pairs) else torch.zeros((0, 2), dtype=torch.long)
        return Prediction(
            (b[keep] / scale).numpy().astype(np.float64), lab[keep].numpy(), lab_scores[keep].numpy().astype(np.float64),
            probs[keep].numpy().astype(np.float64), pairs.numpy().reshape(-1, 2), pred[pair_ok].numpy().astype(np.float64),
        )  # fmt: skip


def predict_file(checkpoint: Any, image: Any, top_relations: int = 20, min_score: float = 0.05) -> dict[str, Any]:
    """SGDet on an image file with a checkpoint: a JSON-ready dict of ``objects`` and ``relations``.

    Objects are ``{"id", "label", "score", "box"}``; relations
    ``{"subject", "predicate", "object", "score"}`` (graph constraint: each
    pair's best predicate, best ``top_relations`` kept). Object scores below
    ``min_score`` are dropped.
    """
    from tsm_kg.sgg.data import load_image
    from tsm_kg.sgg.model import load_checkpoint

    model, vocab, _ = load_checkpoint(checkpoint)
    pred = predict(model, load_image(image), "sgdet")
    keep = [n for n in range(len(pred.labels)) if pred.label_scores[n] >= min_score]
    ids = {n: k for k, n in enumerate(keep)}
    objects = [{"id": ids[n], "label": vocab["objects"][int(pred.labels[n]) - 1],
                "score": round(float(pred.label_scores[n]), 4),
                "box": [round(float(v), 1) for v in pred.boxes[n]]} for n in keep]  # fmt: skip
    rels = []
    for (i, j), ps in zip(pred.pairs.tolist(), pred.predicate_scores):
        if i in ids and j in ids:
            c = int(np.argmax(ps[1:])) + 1
            score = float(ps[c] * pred.label_scores[i] * pred.label_scores[j])
            rels.append({"subject": ids[i], "predicate": vocab["predicates"][c - 1], "object": ids[j],
                         "score": round(score, 4)})  # fmt: skip
    rels.sort(key=lambda r: -r["score"])
    return {"image": str(image), "objects": objects, "relations": rels[:top_relations]}

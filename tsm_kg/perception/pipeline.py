"""One room's scene graph from its RGB-D sequence (paper III-C, end to end).

:func:`build_room_graph` streams the frames of one sequence through

    ABIR (blurry frames out) -> KGE (keyframes and anchor frames kept, garbage out)
    -> detector -> SDR (scores, ignore list, NMS; relation prior)
    -> local scene graph -> same-node detection into the global graph
    -> relation voting per keyframe group -> geometric relations

and returns a :class:`~tsm_kg.model.SceneGraph` with the counters that
``report.json`` lists per room (FORMATS.md 6). Frames are processed as
they arrive and dropped, so memory does not grow with the video's length.

All parameters live in one :class:`PerceptionParams` (the paper's defaults),
which :meth:`PerceptionParams.from_mapping` builds from the ``perception:``
mapping of a build configuration.
"""

from __future__ import annotations

import os
import time
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from tsm_kg.errors import ConfigError
from tsm_kg.model import CoordinateFrame, SceneGraph, check_id
from tsm_kg.perception.detectors.base import Detector, get_detector
from tsm_kg.perception.global_graph import GlobalSceneGraph
from tsm_kg.perception.local_graph import build_local_graph
from tsm_kg.perception.relations import ObjectBox, RelationParams, combine_relations, geometric_relations
from tsm_kg.perception.prior import default_prior, load_prior
from tsm_kg.perception.sdr import DEFAULT_IGNORE, filter_detections, prior_filter, vote_relations

__all__ = ["PerceptionParams", "build_room_graph"]


@dataclass(frozen=True)
class PerceptionParams:
    """Every parameter of the per-room pipeline; defaults follow the paper (IV-C, Table 2).

    Attributes
    ----------
    use_abir, abir_alpha, abir_gain, abir_offset
        ABIR on/off, ``alpha``, ``g`` and ``b`` of eqs. 12-14 (0.9, 30, 25).
    anchor_threshold, keyframe_threshold, overlap_points
        KGE: ``t_anchor`` (0.68), ``t_keyframe`` (0.3, not in the paper) and
        the points sampled per overlap (1000).
    object_threshold
        SDR: detections whose best score is below it are rejected (0.25,
        Table 2's object detection threshold).
    ignore, also_ignore
        SDR: class names deleted (default :data:`~tsm_kg.perception.sdr.DEFAULT_IGNORE`),
        and names added to that list.
    nms_iou, class_agnostic_nms, min_box_size
        SDR: NMS overlap (0.5), NMS across classes, shortest box side in pixels.
    prior, relation_threshold, unknown_pairs
        SDR relation prior file (None: the shipped default), eq. 18's
        threshold (0.5) and what to do with pairs the prior does not know
        (``"keep"`` or ``"reject"``).
    top_k, hist_bins, thumbnail_size
        Local graph: labels kept per object, HSV bins per axis (8), thumbnail side.
    same_node_threshold, w_label, w_color, w_position, gate, sigma_min, voxel_size, merge_nodes
        Same-node detection: threshold (0.5), weights of eq. 28 (0.375, 0.25,
        0.375), candidate gate (m), floor of ``sigma_o`` (m), index cell (m),
        and whether grown nodes merge with the nodes they come to meet.
    min_observations
        Nodes seen in fewer frames are left out of the result.
    geometric_relations, geometric_votes, support_tol, min_overlap, xy_tol, clearance,
    in_fraction, next_to_gap, next_to_same_support
        Geometric relations (:mod:`tsm_kg.perception.relations`): on/off, the
        votes each one brings, and the rules' tolerances.
    """

    use_abir: bool = True
    abir_alpha: float = 0.9
    abir_gain: float = 30.0
    abir_offset: float = 25.0
    anchor_threshold: float = 0.68
    keyframe_threshold: float = 0.3
    overlap_points: int = 1000
    object_threshold: float = 0.25
    ignore: tuple[str, ...] = tuple(sorted(DEFAULT_IGNORE))
    also_ignore: tuple[str, ...] = ()
    nms_iou: float = 0.5
    class_agnostic_nms: bool = False
    min_box_size: float = 4.0
    prior: str | None = None
    relation_threshold: float = 0.5
    unknown_pairs: str = "keep"
    top_k: int = 5
    hist_bins: int = 8
    thumbnail_size: int = 64
    same_node_threshold: float = 0.5
    w_label: float = 0.375
    w_color: float = 0.25
    w_position: float = 0.375
    gate: float = 0.15
    sigma_min: float = 0.05
    voxel_size: float = 0.5
    merge_nodes: bool = True
    min_observations: int = 1
    geometric_relations: bool = True
    geometric_votes: int = 1
    support_tol: float = 0.08
    min_overlap: float = 0.5
    xy_tol: float = 0.1
    clearance: float = 0.1
    in_fraction: float = 0.8
    next_to_gap: float = 0.5
    next_to_same_support: bool = True

    def __post_init__(self) -> None:
        for name in ("object_threshold", "relation_threshold", "same_node_threshold", "anchor_threshold",
                     "keyframe_threshold", "nms_iou"):  # fmt: skip
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ConfigError(f"perception {name} must lie in [0, 1], got {value!r}")
        if self.unknown_pairs not in ("keep", "reject"):
            raise ConfigError(f"perception unknown_pairs must be 'keep' or 'reject', got {self.unknown_pairs!r}")
        for name in ("top_k", "hist_bins", "overlap_points", "thumbnail_size"):
            if getattr(self, name) < 1:
                raise ConfigError(f"perception {name} must be >= 1, got {getattr(self, name)!r}")

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any] | None, base_dir: str | os.PathLike[str] | None = None
                     ) -> PerceptionParams:  # fmt: skip
        """Parameters from a build configuration's ``perception:`` mapping.

        ``base_dir`` is the configuration file's folder: a relative ``prior``
        path is taken relative to it (FORMATS.md 5).

        Raises
        ------
        ConfigError
            On a key that is not a parameter (the message names it and lists
            the known ones) or a value of the wrong type.

        >>> PerceptionParams.from_mapping({"same_node_threshold": 0.8}).same_node_threshold
        0.8
        >>> PerceptionParams.from_mapping({"same_node_treshold": 0.8})  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        tsm_kg.errors.ConfigError: unknown perception parameter 'same_node_treshold'; known: ...
        """
        if mapping is None:
            return cls()
        if not isinstance(mapping, Mapping):
            raise ConfigError(f"perception must be a mapping of parameters, not {type(mapping).__name__}")
        known = {f.name: f for f in fields(cls)}
        values: dict[str, Any] = {}
        for key, value in mapping.items():
            if key not in known:
                raise ConfigError(f"unknown perception parameter {key!r}; known: {', '.join(sorted(known))}")
            default = getattr(cls(), key)
            values[key] = _coerce(key, value, default)
        if values.get("prior") and base_dir is not None:
            values["prior"] = str(Path(base_dir) / values["prior"])
        return cls(**values)

    def ignore_set(self) -> frozenset[str]:
        return frozenset(self.ignore) | frozenset(self.also_ignore)

    def relation_params(self) -> RelationParams:
        return RelationParams(self.support_tol, self.min_overlap, self.xy_tol, self.clearance, self.in_fraction,
                              self.next_to_gap, same_support=self.next_to_same_support)  # fmt: skip

    def with_(self, **changes: Any) -> PerceptionParams:
        """A copy with some parameters changed (as ``dataclasses.replace``)."""
        return replace(self, **changes)


def _coerce(key: str, value: Any, default: Any) -> Any:
    """Check one configured value against its default's type."""
    bad = ConfigError(f"perception {key} must be {type(default).__name__ if default is not None else 'a path'}, got {value!r}")
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise bad
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise bad
        return float(value)
    if isinstance(default, tuple):
        if isinstance(value, str) or not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
            raise ConfigError(f"perception {key} must be a list of class names, got {value!r}")
        return tuple(value)
    if default is None or isinstance(default, str):
        if value is not None and not isinstance(value, str):
            raise bad
        return value
    return value  # pragma: no cover - every field has one of the types above


def build_room_graph(
    sequence: Any,
    params: PerceptionParams | None = None,
    detector: Detector | None = None,
    *,
    progress: bool = True,
    room_id: str = "room",
    word_similarity: Any = None,
    details: dict[str, Any] | None = None,
) -> tuple[SceneGraph, dict[str, Any]]:
    """Build one room's scene graph from its sequence.

    Parameters
    ----------
    sequence : iterable of Frame
        A sequence reader (:class:`tsm_kg.io.scannet.ScanNetSequence`,
        :class:`tsm_kg.io.tum.TumSequence`, ...). Its ``align`` (4x4 or
        None), ``stats`` and ``label_names`` are used where present.
    params : PerceptionParams, optional
        Paper defaults when omitted.
    detector : Detector, optional
        Default ``scannet-labels``. Its ``prepare(sequence)`` is called first
        when it has one.
    progress : bool
        Show a progress bar (tqdm) over the frames.
    room_id : str
        Object ids are ``<room_id>_obj_<n>``, ``n`` from 1 in the order the
        objects were first seen.
    word_similarity : callable, optional
        ``(label_a, label_b) -> similarity`` replacing the sentence-model word
        vectors of eq. 22 (tests inject cheap ones).
    details : dict, optional
        Filled with ``"global_graph"`` (the :class:`GlobalSceneGraph`, whose
        nodes keep their extents and the detector's instance ids) and
        ``"ids"`` (node key -> object id), for evaluation against ground truth.

    Returns
    -------
    graph : SceneGraph
        Positions are in the map frame when ``sequence.align`` is set, else
        in the sequence's frame (``report["frame"]`` says which).
    report : dict
        The per-room counters of ``report.json`` (FORMATS.md 6): ``frames``,
        ``no_pose``, ``blurry``, ``keyframes``, ``anchor_frames``,
        ``garbage_frames``, ``detections_kept``, ``detections_rejected`` (by
        reason), ``objects_before_merge``, ``objects``; plus ``frame``,
        ``groups``, ``relations``, ``relations_rejected``, ``skipped`` (the
        reader's other counters) and ``seconds`` (time per stage).
    """
    from tqdm import tqdm

    from tsm_kg.perception.abir import Abir, AbirParams
    from tsm_kg.perception.kge import FrameRole, Kge, KgeParams

    check_id(f"{room_id}_obj_1", "object id")
    p = params or PerceptionParams()
    detector = detector or get_detector("scannet-labels")
    prepare = getattr(detector, "prepare", None)
    if callable(prepare):
        prepare(sequence)
    align = getattr(sequence, "align", None)
    seq2out = None if align is None else np.asarray(align, dtype=np.float64)
    prior = load_prior(p.prior) if p.prior else default_prior()
    ignore = p.ignore_set()
    abir = Abir(AbirParams(p.abir_alpha, p.abir_gain, p.abir_offset)) if p.use_abir else None
    kge = Kge(
        KgeParams(anchor_threshold=p.anchor_threshold, keyframe_threshold=p.keyframe_threshold,
                  n_points=p.overlap_points, keep_frames=False)
    )  # fmt: skip
    graph = GlobalSceneGraph(
        threshold=p.same_node_threshold, w_label=p.w_label, w_color=p.w_color, w_position=p.w_position,
        top_k=p.top_k, gate=p.gate, sigma_min=p.sigma_min, voxel_size=p.voxel_size, merge_nodes=p.merge_nodes,
        word_similarity=word_similarity,
    )  # fmt: skip

    seconds: Counter = Counter()
    rejected: Counter = Counter()
    frames = blurry = kept = before_merge = groups = relations_rejected = 0
    group_votes: list[tuple[int, str, int, float]] = []
    learned: list[tuple[int, str, int, float]] = []

    def close_group() -> None:
        nonlocal groups
        groups += 1
        # nodes may have merged since the votes were cast: count them under their surviving keys
        votes = [(graph.resolve(a), pred, graph.resolve(b), sc) for a, pred, b, sc in group_votes]
        learned.extend(vote_relations([v for v in votes if v[0] != v[2]]))  # one vote per group and relation
        group_votes.clear()

    total = len(sequence) if hasattr(sequence, "__len__") else None
    stream = iter(sequence)
    bar = tqdm(total=total, desc=f"{room_id} frames", unit="frame", disable=not progress, leave=False)
    t = time.perf_counter()
    try:
        for frame in stream:
            now = time.perf_counter()
            seconds["read"] += now - t
            t = now
            frames += 1
            bar.update(1)
            if abir is not None and not abir.update(frame.color).sharp:
                blurry += 1
                t = _tick(seconds, "abir", t)
                continue
            t = _tick(seconds, "abir", t)
            step = kge.push(frame)
            if step.closed is not None:
                close_group()
            t = _tick(seconds, "kge", t)
            if step.role is FrameRole.GARBAGE:
                continue
            dets = detector.detect(frame)
            t = _tick(seconds, "detect", t)
            dets, why = filter_detections(
                dets, score_threshold=p.object_threshold, ignore=ignore, nms_iou=p.nms_iou,
                class_agnostic_nms=p.class_agnostic_nms, min_box_size=p.min_box_size,
            )  # fmt: skip
            rejected.update(why)
            rels, n_bad = prior_filter(dets, prior, p.relation_threshold, unknown_pairs=p.unknown_pairs)
            relations_rejected += n_bad
            t = _tick(seconds, "sdr", t)
            local, why = build_local_graph(
                frame, dets, relations=rels, seq2out=seq2out, bins=p.hist_bins, thumbnail_size=p.thumbnail_size
            )
            rejected.update(why)
            kept += len(local.objects)
            before_merge += len(local.objects)
            t = _tick(seconds, "local_graph", t)
            mapping = graph.merge(local.objects)
            group_votes.extend(
                (mapping[i], pred, mapping[j], s) for i, pred, j, s in local.relations if mapping[i] != mapping[j]
            )
            t = _tick(seconds, "merge", t)
    finally:
        bar.close()
    if kge.finish() is not None:
        close_group()

    t = time.perf_counter()
    objects, ids = graph.scene_objects(room_id, min_observations=p.min_observations)
    learned_named = []
    for s, pred, o, score in learned:
        s, o = graph.resolve(s), graph.resolve(o)
        if s != o and s in ids and o in ids:
            learned_named.append((ids[s], pred, ids[o], score))
    geometric = []
    if p.geometric_relations:
        boxes = [ObjectBox(ids[k], tuple(graph.nodes[k].lo), tuple(graph.nodes[k].hi)) for k in ids]
        geometric = geometric_relations(boxes, p.relation_params())
    relations = combine_relations(learned_named, geometric, geometric_votes=p.geometric_votes)
    seconds["relations"] += time.perf_counter() - t

    if details is not None:
        details["global_graph"] = graph
        details["ids"] = ids
    stats = getattr(sequence, "stats", None)
    stats_dict = stats.as_dict() if hasattr(stats, "as_dict") else {}
    report: dict[str, Any] = {
        "frames": int(stats_dict.get("seen", frames)),
        "no_pose": int(stats_dict.get("no_pose", 0)),
        "blurry": blurry,
        "keyframes": kge.keyframes,
        "anchor_frames": kge.anchor_frames,
        "garbage_frames": kge.garbage_frames,
        "detections_kept": kept,
        "detections_rejected": dict(sorted(rejected.items())),
        "objects_before_merge": before_merge,
        "objects": len(objects),
        "frame": CoordinateFrame.MAP if seq2out is not None else CoordinateFrame.SEQUENCE,
        "groups": groups,
        "relations": len(relations),
        "relations_rejected": relations_rejected,
        "skipped": {k: int(v) for k, v in stats_dict.items() if k not in ("seen", "frames", "no_pose")},
        "seconds": {k: round(v, 4) for k, v in sorted(seconds.items())},
    }
    return SceneGraph(tuple(objects), tuple(relations)), report


def _tick(seconds: Counter, stage: str, since: float) -> float:
    now = time.perf_counter()
    seconds[stage] += now - since
    return now

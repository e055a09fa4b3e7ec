"""One room's scene graph from its RGB-D frames (paper III-C, end to end), one frame at a time.

:class:`RoomGraphBuilder` takes the frames of one recording in order
(:meth:`~RoomGraphBuilder.add`) and streams each through

    ABIR (blurry frames out) -> KGE (keyframes and anchor frames kept, garbage out)
    -> detector -> SDR (scores, ignore list, NMS; relation prior)
    -> local scene graph -> same-node detection into the global graph

voting the learned relations per keyframe group. :meth:`~RoomGraphBuilder.finish`
then folds rival nodes, keeps the nodes with enough support
(:mod:`tsm_kg.perception.support`), derives the geometric relations and
returns a :class:`RoomResult`: the :class:`~tsm_kg.model.SceneGraph`, a
typed :class:`RoomReport` (the per-room counters of ``report.json``,
FORMATS.md 6) and the kept nodes, which the build may still move to the
room that holds them (:mod:`tsm_kg.perception.rooms`). Frames are processed
as they arrive and dropped, so memory does not grow with the video's length.

A builder can start from an existing :class:`GlobalSceneGraph` (``graph=``):
the frames of a new recording of the same room are then associated with the
nodes of the old one by the same gates and same-node test.

All parameters live in one :class:`PerceptionParams`, which
:meth:`PerceptionParams.from_mapping` builds from the ``perception:``
mapping of a build configuration.

Examples
--------
>>> builder = RoomGraphBuilder(PerceptionParams(use_abir=False), room_id="room_1")
>>> result = builder.finish()
>>> result.graph.objects, result.report.frames, result.report.objects
((), 0, 0)
"""

from __future__ import annotations

import os
import time
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from tsm_kg.errors import ConfigError
from tsm_kg.model import CoordinateFrame, SceneGraph, check_id
from tsm_kg.model.frame import Frame
from tsm_kg.perception.abir import ABIR_MODES, AbirParams, AdaptiveAbirParams, make_abir
from tsm_kg.perception.detectors.base import Detector, get_detector
from tsm_kg.perception.global_graph import GlobalSceneGraph
from tsm_kg.perception.kge import FrameRole, Kge, KgeParams
from tsm_kg.perception.kge import overlap as kge_overlap
from tsm_kg.perception.local_graph import build_local_graph
from tsm_kg.perception.prior import default_prior, load_prior
from tsm_kg.perception.relations import ObjectBox, RelationParams, combine_relations, geometric_relations
from tsm_kg.perception.sdr import DEFAULT_IGNORE, filter_detections, prior_filter, vote_relations
from tsm_kg.perception.support import View, covering_frames, supported, view_of

__all__ = ["PerceptionParams", "RoomGraphBuilder", "RoomReport", "RoomResult", "FrameStep", "compose",
           "build_room_graph"]

_REL = RelationParams()


@dataclass(frozen=True)
class PerceptionParams:
    """Every parameter of the per-room pipeline; defaults follow the paper (IV-C, Table 2) where it gives one.

    Attributes
    ----------
    use_abir, abir_mode
        ABIR on/off; ``"adaptive"`` (default: scale-free, the sequence's own
        sharpness) or ``"paper"`` (eqs. 10-14 exactly), see :mod:`tsm_kg.perception.abir`.
    abir_alpha, abir_gain, abir_offset
        The paper mode's ``alpha``, ``g`` and ``b`` of eqs. 12-14 (0.9, 30, 25).
    abir_window, abir_k, abir_floor, abir_gate
        The adaptive mode's look-back, MADs, least drop and structure gate.
    anchor_threshold, keyframe_threshold, overlap_points
        KGE: ``t_anchor`` (0.68), ``t_keyframe`` (0.3, not in the paper) and
        the points sampled per overlap (1000).
    view_threshold
        A garbage frame (KGE's) that overlaps the last detected frame less
        than this is detected too, as a *support view* (0.84, halfway between
        ``t_anchor`` and 1; 0 turns it off): it adds observations and cover to
        the nodes, not a keyframe group. KGE's anchors leave each place seen
        about ``1 / (1 - t_anchor)`` = 3 times a pass, too few for the support
        rule to tell a real object a noisy detector missed once from a blob.
    object_threshold
        SDR: detections whose best score is below it are rejected (0.25,
        Table 2's object detection threshold).
    ignore, also_ignore
        SDR: class names deleted (default :data:`~tsm_kg.perception.sdr.DEFAULT_IGNORE`:
        room structure, outdoor classes, people and animals), and names added to that list.
    nms_iou, class_agnostic_nms, min_box_size
        SDR: NMS overlap (0.5), NMS across classes, shortest box side in pixels.
    prior, relation_threshold, unknown_pairs
        SDR relation prior file (None: the shipped default), eq. 18's
        threshold (0.5) and what to do with pairs the prior does not know
        (``"keep"`` or ``"reject"``).
    top_k, hist_bins, thumbnail_size
        Local graph: labels kept per object, HSV bins per axis (8), thumbnail side.
    same_node_threshold, w_label, w_color, w_position
        Same-node detection: threshold (0.5) and weights of eq. 28 (0.375, 0.25, 0.375).
    gate, min_extent_overlap, label_gate
        The gates before eq. 28 (:mod:`tsm_kg.perception.global_graph`): extents
        grown by ``gate`` metres must overlap by ``min_extent_overlap`` of the
        smaller, and the labels must share one or have a word similarity of
        at least ``label_gate``.
    sigma_min, voxel_size, merge_nodes
        Floor of ``sigma_o`` (m), index cell (m), and whether grown nodes
        merge with the nodes they come to meet.
    support_groups, support_share
        The support rule (:mod:`tsm_kg.perception.support`): a node is kept
        when seen at least twice, and in ``support_share`` of the processed
        frames that cover its place or in ``support_groups`` keyframe groups.
    rival_overlap, rival_area_ratio
        Rival nodes (one place read twice) are folded into the better seen one
        (:meth:`~tsm_kg.perception.global_graph.GlobalSceneGraph.resolve_overlaps`).
    min_observations
        Nodes seen in fewer frames are left out of the result.
    floor_completion
        A piece standing on no other whose lowest seen point is at most this
        many metres above the room's floor reports the height of its whole
        body, floor to seen top (0 turns it off; see :func:`compose`).
    geometric_relations, geometric_votes, support_tol, min_overlap, xy_tol, clearance,
    in_fraction, next_to_gap, next_to_same_support
        Geometric relations (:mod:`tsm_kg.perception.relations`): on/off, the
        votes each one brings, and the rules' tolerances, whose defaults are
        :class:`~tsm_kg.perception.relations.RelationParams`' own.
    """

    use_abir: bool = True
    abir_mode: str = "adaptive"
    abir_alpha: float = AbirParams.alpha
    abir_gain: float = AbirParams.gain
    abir_offset: float = AbirParams.offset
    abir_window: int = AdaptiveAbirParams.window
    abir_k: float = AdaptiveAbirParams.k
    abir_floor: float = AdaptiveAbirParams.floor
    abir_gate: float = AdaptiveAbirParams.gate
    anchor_threshold: float = KgeParams.anchor_threshold
    keyframe_threshold: float = KgeParams.keyframe_threshold
    overlap_points: int = KgeParams.n_points
    view_threshold: float = 0.84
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
    gate: float = 0.1
    min_extent_overlap: float = 0.2
    label_gate: float = 0.7
    sigma_min: float = 0.05
    voxel_size: float = 0.5
    merge_nodes: bool = True
    support_groups: int = 3
    support_share: float = 0.5
    rival_overlap: float = 0.5
    rival_area_ratio: float = 0.25
    min_observations: int = 1
    floor_completion: float = 0.6
    geometric_relations: bool = True
    geometric_votes: int = 1
    support_tol: float = _REL.support_tol
    min_overlap: float = _REL.min_overlap
    xy_tol: float = _REL.xy_tol
    clearance: float = _REL.clearance
    in_fraction: float = _REL.in_fraction
    next_to_gap: float = _REL.next_to_gap
    next_to_same_support: bool = _REL.same_support

    def __post_init__(self) -> None:
        for name in ("object_threshold", "relation_threshold", "same_node_threshold", "anchor_threshold",
                     "keyframe_threshold", "view_threshold", "nms_iou", "min_extent_overlap", "support_share", "rival_overlap",
                     "rival_area_ratio"):  # fmt: skip
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ConfigError(f"perception {name} must lie in [0, 1], got {value!r}")
        if self.unknown_pairs not in ("keep", "reject"):
            raise ConfigError(f"perception unknown_pairs must be 'keep' or 'reject', got {self.unknown_pairs!r}")
        if self.abir_mode not in ABIR_MODES:
            raise ConfigError(f"perception abir_mode must be one of {', '.join(ABIR_MODES)}, got {self.abir_mode!r}")
        for name in ("top_k", "hist_bins", "overlap_points", "thumbnail_size", "abir_window", "support_groups"):
            if getattr(self, name) < 1:
                raise ConfigError(f"perception {name} must be >= 1, got {getattr(self, name)!r}")
        for name in ("gate", "sigma_min", "abir_k", "abir_floor", "abir_gate"):
            if getattr(self, name) < 0:
                raise ConfigError(f"perception {name} must be >= 0, got {getattr(self, name)!r}")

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


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class FrameStep:
    """What :meth:`RoomGraphBuilder.add` did with one frame.

    ``role`` is ``"blurry"``, ``"keyframe"``, ``"anchor"``, ``"view"`` (a
    garbage frame detected as a support view) or ``"garbage"``;
    ``detections`` the detections SDR kept and ``objects`` the local objects
    that entered the merge (0 unless the frame was processed).
    """

    index: int
    role: str
    detections: int = 0
    objects: int = 0


@dataclass(frozen=True)
class RoomReport:
    """The per-room counters of ``report.json`` (FORMATS.md 6) and what else the build reports.

    ``frames`` counts the frames the reader visited (given to the builder,
    plus those it skipped: ``no_pose`` and ``skipped``); ``blurry`` those
    ABIR rejected; ``keyframes``, ``anchor_frames`` and ``garbage_frames``
    KGE's roles; ``detections_kept`` the detections that passed SDR and
    ``detections_rejected`` the others by reason; ``objects_before_merge``
    the nodes the same-node test created (candidates before nodes were
    merged, rivals folded and unsupported nodes dropped); ``objects`` the
    objects in the room's scene graph; ``support_views`` the garbage frames
    detected as support views (``PerceptionParams.view_threshold``).
    """

    frames: int = 0
    no_pose: int = 0
    blurry: int = 0
    keyframes: int = 0
    anchor_frames: int = 0
    garbage_frames: int = 0
    detections_kept: int = 0
    detections_rejected: Mapping[str, int] = field(default_factory=dict)
    objects_before_merge: int = 0
    objects: int = 0
    frame: CoordinateFrame = CoordinateFrame.SEQUENCE
    groups: int = 0
    relations: int = 0
    relations_rejected: int = 0
    unsupported: int = 0
    rivals_folded: int = 0
    support_views: int = 0
    abir: Mapping[str, Any] = field(default_factory=dict)
    skipped: Mapping[str, int] = field(default_factory=dict)
    seconds: Mapping[str, float] = field(default_factory=dict)

    @property
    def abir_kept(self) -> int:
        """Frames given to ABIR (those with a pose) that it kept."""
        return self.keyframes + self.anchor_frames + self.garbage_frames

    @property
    def kge_kept(self) -> int:
        """Frames KGE kept for detection: keyframes and anchor frames."""
        return self.keyframes + self.anchor_frames

    @property
    def detected(self) -> int:
        """Frames that went through detection: KGE's keyframes and anchors, and the support views."""
        return self.kge_kept + self.support_views

    def as_dict(self) -> dict[str, Any]:
        """The report as JSON-ready values (``report.json``'s room entry)."""
        out = asdict(self)
        out["frame"] = str(self.frame)
        out["detections_rejected"] = dict(sorted(self.detections_rejected.items()))
        out["abir"] = dict(self.abir)
        out["skipped"] = dict(self.skipped)
        out["seconds"] = {k: round(v, 4) for k, v in sorted(self.seconds.items())}
        return out


@dataclass(eq=False)
class RoomResult:
    """What :meth:`RoomGraphBuilder.finish` returns.

    ``graph`` is the room's scene graph (positions in the map frame when the
    builder was given ``seq2out``, else in the sequence's frame); ``nodes``
    the global graph holding exactly the objects of ``graph`` (``ids``: node
    key -> object id); ``learned`` the voted learned relations between node
    keys, kept so that :func:`compose` can rebuild the graph after nodes
    have moved between rooms; ``regions`` what
    :func:`tsm_kg.perception.rooms.assign_objects` did to the room.
    """

    room_id: str
    graph: SceneGraph
    report: RoomReport
    nodes: GlobalSceneGraph
    ids: dict[int, str]
    learned: list[tuple[int, str, int, float]]
    params: PerceptionParams
    regions: dict[str, Any] = field(default_factory=dict)
    #: ``[first, last]`` timestamps of the frames read (seconds), set by the build; None when unknown.
    recording_time: list[float] | None = None


def compose(nodes: GlobalSceneGraph, learned: Iterable[tuple[int, str, int, float]], params: PerceptionParams,
            room_id: str, *, floor: float | None = None) -> tuple[SceneGraph, dict[int, str]]:  # fmt: skip
    """The scene graph of ``nodes``: objects ``<room_id>_obj_<n>``, learned relations voted with geometric ones.

    Floor-standing pieces report their whole height (:func:`_stand_on_the_floor`,
    ``params.floor_completion``), with the floor at height ``floor`` (None: estimated).
    """
    objects, ids = nodes.scene_objects(room_id, min_observations=params.min_observations)
    named = []
    for s, pred, o, score in learned:
        s, o = nodes.resolve(s), nodes.resolve(o)
        if s != o and s in ids and o in ids:
            named.append((ids[s], pred, ids[o], score))
    geometric = []
    if params.geometric_relations:
        boxes = [ObjectBox(ids[k], *(tuple(float(v) for v in e) for e in nodes.nodes[k].extent())) for k in ids]
        geometric = geometric_relations(boxes, params.relation_params())
    relations = combine_relations(named, geometric, geometric_votes=params.geometric_votes)
    if params.floor_completion > 0:
        objects = _stand_on_the_floor(objects, relations, nodes, ids, params.floor_completion, floor)
    return SceneGraph(tuple(objects), tuple(relations)), ids


def _stand_on_the_floor(objects, relations, nodes: GlobalSceneGraph, ids: Mapping[int, str], reach: float,
                        floor: float | None):  # fmt: skip
    """Reported positions of floor-standing pieces, their hidden lower part completed down to the floor.

    A chair seen over a table, a table seen from above: the cells seen are the
    upper part, and their middle lies half a hidden height too high. A piece
    that stands on no other (no ``on``, ``in`` or ``above`` relation as its
    subject) stands on the floor; when its lowest seen point is at most
    ``reach`` metres above the room's floor (the lowest seen point of any
    object, 0 in the map frame's usual terms), its reported height becomes
    the middle between the floor and its seen top. Pieces hung higher (a
    picture, a wall cabinet) are out of reach and keep what was seen.

    ``floor`` is the floor's height: 0 in the map frame (a ROS map lies on the
    floor, z up); in a recording's own frame, whose height is arbitrary, the
    lowest seen point of the room's objects (at least three of them).
    """
    from tsm_kg.model import SceneObject

    extents = {oid: nodes.nodes[key].surface_extent() for key, oid in ids.items()}
    if floor is None:
        if len(extents) < 3:
            return objects
        floor = min(float(lo[2]) for lo, _ in extents.values())
    supported = {r.subject for r in relations if r.predicate in ("on", "in", "above")}
    out = []
    for o in objects:
        lo, hi = extents[o.id]
        if o.id not in supported and float(lo[2]) - floor <= reach and float(hi[2]) > floor:
            o = SceneObject(o.id, o.label, (o.position[0], o.position[1], (floor + float(hi[2])) / 2), o.sigma, o.labels,
                            o.points)  # fmt: skip
        out.append(o)
    return out


class _Counters:
    """The running counters of a builder (a plain namespace, filled into :class:`RoomReport` at the end)."""

    def __init__(self) -> None:
        self.frames = self.blurry = self.kept = self.relations_rejected = self.groups = self.views = 0
        self.rejected: Counter = Counter()
        self.seconds: Counter = Counter()


class _Sequence(Protocol):  # pragma: no cover - typing only
    align: np.ndarray | None

    def __iter__(self): ...


# --------------------------------------------------------------------------- the builder


class RoomGraphBuilder:
    """Build one room's scene graph frame by frame: :meth:`add` each frame in order, then :meth:`finish`.

    Parameters
    ----------
    params : PerceptionParams, optional
        Defaults when omitted.
    detector : Detector, optional
        Default ``scannet-labels``. Use :meth:`for_sequence` to have its
        ``prepare(sequence)`` called (``scannet-labels`` takes the names of
        ``labels.tsv`` there).
    room_id : str
        Object ids are ``<room_id>_obj_<n>``, ``n`` from 1 in the order the
        objects were first seen.
    seq2out : ndarray, shape (4, 4), optional
        The recording's frame to the output frame (``align.txt``, or the
        identity for a video already in the map frame): positions are then
        in the map frame.
    word_similarity : callable, optional
        ``(label_a, label_b) -> similarity`` replacing the sentence-model word
        vectors of eq. 22 (tests inject cheap ones).
    graph : GlobalSceneGraph, optional
        Continue from an existing global graph (another recording of the room).
    """

    def __init__(
        self,
        params: PerceptionParams | None = None,
        detector: Detector | None = None,
        *,
        room_id: str = "room",
        seq2out: np.ndarray | None = None,
        word_similarity: Any = None,
        graph: GlobalSceneGraph | None = None,
    ) -> None:
        check_id(f"{room_id}_obj_1", "object id")
        p = params or PerceptionParams()
        self.params = p
        self.room_id = room_id
        self.detector = detector or get_detector("scannet-labels")
        self.seq2out = None if seq2out is None else np.asarray(seq2out, dtype=np.float64)
        self.prior = load_prior(p.prior) if p.prior else default_prior()
        self.ignore = p.ignore_set()
        self.abir = (make_abir(p.abir_mode, AbirParams(p.abir_alpha, p.abir_gain, p.abir_offset),
                               AdaptiveAbirParams(p.abir_window, p.abir_k, p.abir_floor, p.abir_gate))
                     if p.use_abir else None)  # fmt: skip
        self.kge = Kge(KgeParams(anchor_threshold=p.anchor_threshold, keyframe_threshold=p.keyframe_threshold,
                                 n_points=p.overlap_points, keep_frames=False))  # fmt: skip
        self.graph = graph if graph is not None else GlobalSceneGraph(
            threshold=p.same_node_threshold, w_label=p.w_label, w_color=p.w_color, w_position=p.w_position,
            top_k=p.top_k, gate=p.gate, min_extent_overlap=p.min_extent_overlap, label_gate=p.label_gate,
            sigma_min=p.sigma_min, voxel_size=p.voxel_size, merge_nodes=p.merge_nodes,
            word_similarity=word_similarity,
        )  # fmt: skip
        self.views: list[View] = []
        self._last_detected: Frame | None = None
        self._n = _Counters()
        self._group_votes: list[tuple[int, str, int, float]] = []
        self._learned: list[tuple[int, str, int, float]] = []
        self._finished = False

    @classmethod
    def for_sequence(cls, sequence: Any, params: PerceptionParams | None = None, detector: Detector | None = None,
                     **options: Any) -> RoomGraphBuilder:  # fmt: skip
        """A builder for ``sequence`` (a reader): the detector prepared for it, ``seq2out`` from its ``align``."""
        detector = detector or get_detector("scannet-labels")
        prepare = getattr(detector, "prepare", None)
        if callable(prepare):
            prepare(sequence)
        options.setdefault("seq2out", getattr(sequence, "align", None))
        return cls(params, detector, **options)

    def _tick(self, stage: str, since: float) -> float:
        now = time.perf_counter()
        self._n.seconds[stage] += now - since
        return now

    def _close_group(self) -> None:
        self._n.groups += 1
        g = self.graph
        # nodes may have merged since the votes were cast: count them under their surviving keys
        votes = [(g.resolve(a), pred, g.resolve(b), sc) for a, pred, b, sc in self._group_votes]
        self._learned.extend(vote_relations([v for v in votes if v[0] != v[2]]))  # one vote per group and relation
        self._group_votes.clear()

    def add(self, frame: Frame) -> FrameStep:
        """Take the next frame of the recording (in stream order)."""
        if self._finished:
            raise RuntimeError("the room graph builder has finished; start a new one")
        p, n = self.params, self._n
        n.frames += 1
        t = time.perf_counter()
        if self.abir is not None and not self.abir.update(frame.color).sharp:
            n.blurry += 1
            self._tick("abir", t)
            return FrameStep(frame.index, "blurry")
        t = self._tick("abir", t)
        step = self.kge.push(frame)
        if step.closed is not None:
            self._close_group()
        t = self._tick("kge", t)
        role = step.role.value
        if step.role is FrameRole.GARBAGE:
            if not self._support_view(frame):
                return FrameStep(frame.index, role)
            role = "view"
            n.views += 1
        self._last_detected = frame
        dets = self.detector.detect(frame)
        t = self._tick("detect", t)
        dets, why = filter_detections(dets, score_threshold=p.object_threshold, ignore=self.ignore, nms_iou=p.nms_iou,
                                      class_agnostic_nms=p.class_agnostic_nms, min_box_size=p.min_box_size)  # fmt: skip
        n.rejected.update(why)
        n.kept += len(dets.detections)
        rels, n_bad = prior_filter(dets, self.prior, p.relation_threshold, unknown_pairs=p.unknown_pairs)
        n.relations_rejected += n_bad
        t = self._tick("sdr", t)
        local, why = build_local_graph(frame, dets, relations=rels, seq2out=self.seq2out, bins=p.hist_bins,
                                       thumbnail_size=p.thumbnail_size)  # fmt: skip
        n.rejected.update(why)
        cam2out = frame.cam2world if self.seq2out is None else self.seq2out @ frame.cam2world
        view = view_of(frame, cam2out)
        if view is not None:
            self.views.append(view)
        t = self._tick("local_graph", t)
        mapping = self.graph.merge(local.objects, group=n.groups)
        self._group_votes.extend(
            (mapping[i], pred, mapping[j], s) for i, pred, j, s in local.relations if mapping[i] != mapping[j]
        )
        self._tick("merge", t)
        return FrameStep(frame.index, role, len(dets.detections), len(local.objects))

    def _support_view(self, frame: Frame) -> bool:
        """Whether garbage ``frame`` has moved far enough from the last detected frame to be a support view."""
        last, t = self._last_detected, self.params.view_threshold
        if last is None or t <= 0 or frame.depth is None:
            return False
        ov = kge_overlap(frame, last, n_points=self.params.overlap_points)
        return bool(ov < t)  # nan (no depth to sample) is not a view

    def finish(self, stats: Mapping[str, int] | None = None) -> RoomResult:
        """Close the last keyframe group, fold rivals, drop unsupported nodes and compose the scene graph.

        ``stats`` are the reader's counters (``SequenceStats.as_dict()``):
        ``seen`` gives ``frames``, ``no_pose`` its own, the rest ``skipped``.
        """
        self._finished = True
        p, n, g = self.params, self._n, self.graph
        if self.kge.finish() is not None:
            self._close_group()
        t = time.perf_counter()
        # Pieces of one object under one label (a mask split, a view that missed the node) pool their
        # support first: each alone may hold too few of the frames that cover the place.
        folded = g.resolve_overlaps(p.rival_overlap, p.rival_area_ratio, same_label=True)
        keys = sorted(g.nodes)
        nodes = [g.nodes[k] for k in keys]
        covering = covering_frames([nd.centre for nd in nodes], [nd.hi - nd.lo for nd in nodes], self.views)
        unsupported = 0
        for key, node, cover in zip(keys, nodes, covering):
            if not supported(node.observations, len(node.groups), cover, min_groups=p.support_groups,
                             min_share=p.support_share):  # fmt: skip
                g.drop(key)
                unsupported += 1
        # rivals of other labels are folded after the support test: a detector's blobs, whose labels are drawn
        # at random, must not add up to support on a spot
        folded += g.resolve_overlaps(p.rival_overlap, p.rival_area_ratio)
        t = self._tick("support", t)
        graph, ids = compose(g, self._learned, p, self.room_id, floor=0.0 if self.seq2out is not None else None)
        self._tick("relations", t)
        stats = dict(stats or {})
        abir: dict[str, Any] = {"mode": p.abir_mode if p.use_abir else "off", "rejected": n.blurry}
        if self.abir is not None and hasattr(self.abir, "relearnt"):
            abir["relearnt"] = self.abir.relearnt
        report = RoomReport(
            frames=int(stats.get("seen", n.frames)),
            no_pose=int(stats.get("no_pose", 0)),
            blurry=n.blurry,
            keyframes=self.kge.keyframes,
            anchor_frames=self.kge.anchor_frames,
            garbage_frames=self.kge.garbage_frames,
            detections_kept=n.kept,
            detections_rejected=dict(sorted(n.rejected.items())),
            objects_before_merge=g.created,
            objects=len(graph.objects),
            frame=CoordinateFrame.MAP if self.seq2out is not None else CoordinateFrame.SEQUENCE,
            groups=n.groups,
            relations=len(graph.relations),
            relations_rejected=n.relations_rejected,
            unsupported=unsupported,
            rivals_folded=folded,
            support_views=n.views,
            abir=abir,
            skipped={k: int(v) for k, v in stats.items() if k not in ("seen", "frames", "no_pose")},
            seconds=dict(n.seconds),
        )
        return RoomResult(self.room_id, graph, report, g, ids, list(self._learned), p)


def build_room_graph(
    sequence: _Sequence,
    params: PerceptionParams | None = None,
    detector: Detector | None = None,
    *,
    progress: bool = True,
    room_id: str = "room",
    word_similarity: Any = None,
) -> RoomResult:
    """Build one room's scene graph from a whole sequence: :class:`RoomGraphBuilder` over every frame.

    Parameters
    ----------
    sequence : iterable of Frame
        A sequence reader (:class:`tsm_kg.io.scannet.ScanNetSequence`,
        :class:`tsm_kg.io.tum.TumSequence`, ...). Its ``align`` (4x4 or
        None), ``stats`` and ``label_names`` are used where present.
    params, detector, room_id, word_similarity
        As :class:`RoomGraphBuilder`.
    progress : bool
        Show a progress bar (tqdm) over the frames.

    Returns
    -------
    RoomResult
    """
    from tqdm import tqdm

    builder = RoomGraphBuilder.for_sequence(sequence, params, detector, room_id=room_id,
                                            word_similarity=word_similarity)  # fmt: skip
    total = len(sequence) if hasattr(sequence, "__len__") else None
    with tqdm(total=total, desc=f"{room_id} frames", unit="frame", disable=not progress, leave=False) as bar:
        t = time.perf_counter()
        for frame in sequence:
            builder._n.seconds["read"] += time.perf_counter() - t
            builder.add(frame)
            bar.update(1)
            t = time.perf_counter()
    stats = getattr(sequence, "stats", None)
    return builder.finish(stats.as_dict() if hasattr(stats, "as_dict") else None)

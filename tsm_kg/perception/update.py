"""A map that lives: associate a new recording's objects with an existing build (FORMATS.md 10).

:func:`associate` takes the objects of an existing TSM and the objects a
new recording gives, per room, each merged over its frames by the
perception pipeline (:class:`Observation`), and decides for each old object
and each observation:

kept
    The same-node test of the paper (eqs. 22-28: label, colour and position
    similarities weighted 0.375 / 0.25 / 0.375 against the threshold 0.5),
    between an observation and the old objects of its room whose extents it
    meets (both grown by ``gate``, as the pipeline's candidate search):
    the same node, in the same place. Pairs are matched best first, one to
    one. Support grows (point counts add up), the label vote updates (each
    label keeps its best score, the best label wins), the Gaussian and the
    colour histogram pool, and the position is the latest one.
moved
    Same identity in a new place, in the same room or another: the labels
    agree (``s_label`` of eq. 22), the colours agree (``s_color`` of eqs.
    26-27) and so does the size (the extents' longest sides). Only an old object that is *gone* can have moved: its
    place was seen empty in this recording, or it was already absent. The
    pairs are assigned one to one (the Hungarian method) by the least total
    distance moved plus identity dissimilarity (``1 - s``, with ``s`` the
    identity similarity weighted as eq. 28): of two chairs that look alike
    and are both gone, the nearer took the new place. It keeps its
    id, gains a sighting, and is listed under the room that holds it now.
new
    Every other observation: a fresh node ``<room>_obj_<n>``, ``n`` above
    every number the map has used in that room.
absent
    An old object that matched nothing and whose place the camera saw, by a
    depth visibility test through the poses (:class:`VisibilityCounter`),
    and found empty. An old object whose place was not seen keeps its status
    ("not looked at" is not absent).

Fragments. The pipeline sometimes leaves one object as two nodes (the
halves of a tall bottle; the frames a detector called it something else).
Before the association, an object of the recording whose centre lies in a
larger one's extent and shares a label or the colour with it is joined to
it (:func:`_join_fragments`); after the kept test, an old node that lies
in what was seen again and agrees with it the same way is seen again too
(present, not absent, not made anew). Last, an object of the recording left
for *new* that lies wholly inside (5 cm margin) an old object of its room
that is still there, and shares a label of its top k with it, is that object
seen again under another best label or in part (a noisy detector's relabel
or split): it makes no node.

The pipeline's global-graph nodes hold more than a TSM stores (the colour
histogram, the Gaussian of eq. 20, the robust extent): :class:`Appearance`
keeps them, a build writes them to ``appearance.json`` and the update reads
them back. A build made without it is compared by label and position
alone, with an extent guessed from ``sigma``.

Examples
--------
>>> import numpy as np
>>> from tsm_kg.model import TSM, TopoMap, Room, SceneGraph, SceneObject
>>> cup = SceneObject("room_1_obj_1", "cup", (1.0, 1.0, 0.8), (0.02, 0.02, 0.02), (("cup", 1.0),), 40)
>>> old = TSM(TopoMap({"room_1": Room("room_1", "kitchen_1", (1.0, 1.0), SceneGraph((cup,)))}, {}))
>>> seen = Observation("k1", "room_1", (("cup", 1.0),), (1.02, 1.0, 0.8), (0.02, 0.02, 0.02), 30,
...                    Appearance.around((1.02, 1.0, 0.8), (0.04, 0.04, 0.05)))
>>> result = associate(old, {}, {"room_1": [seen]}, {}, {"room_1": 200.0}, old_time=100.0)
>>> [(c.kind, c.object) for c in result.changes]
[('kept', 'room_1_obj_1')]
>>> kept = result.tsm.rooms["room_1"].scene_graph.objects[0]
>>> kept.points, kept.first_seen, kept.last_seen, kept.status.value
(70, 100.0, 200.0, 'present')
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from tsm_kg.errors import FormatError, UpdateError
from tsm_kg.model import TSM, CoordinateFrame, ObjectStatus, Relation, Room, SceneGraph, SceneObject, Sighting, TopoMap
from tsm_kg.perception.geometry import invert_pose, project_points, transform_points
from tsm_kg.perception.global_graph import color_similarity, label_similarity, position_similarity

__all__ = [
    "Appearance",
    "Observation",
    "PlaceEvidence",
    "VisibilityCounter",
    "AssociationParams",
    "Change",
    "UpdateResult",
    "associate",
    "appearances_of",
    "observations_of",
    "appearances_to_json",
    "appearances_from_json",
    "APPEARANCE_FILE",
]

#: The file beside ``tsm.json`` that keeps what the next update compares (see :class:`Appearance`).
APPEARANCE_FILE = "appearance.json"

LabelSim = Callable[[str, str], float]


# --------------------------------------------------------------------------- records


def _vec3(value: Any) -> np.ndarray:
    return np.asarray(value, dtype=np.float64).reshape(3)


@dataclass(frozen=True, eq=False)
class Appearance:
    """What same-node detection compares of an object beyond its labels.

    Attributes
    ----------
    mean, var : ndarray, shape (3,)
        The Gaussian of eq. 20 (map frame), compared by eqs. 24-25.
    lo, hi : ndarray, shape (3,)
        Corners of the object's robust 3-D extent: its place, and its size.
    hist : ndarray, shape (bins**3,), or None
        The HSV histogram of eq. 21 in pixel counts, compared by eqs.
        26-27; ``None`` when unknown.
    """

    mean: np.ndarray
    var: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    hist: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in ("mean", "var", "lo", "hi"):
            object.__setattr__(self, name, _vec3(getattr(self, name)))
        if self.hist is not None:
            object.__setattr__(self, "hist", np.asarray(self.hist, dtype=np.float64).reshape(-1))

    @property
    def size(self) -> np.ndarray:
        return np.maximum(self.hi - self.lo, 0.0)

    @classmethod
    def around(cls, centre: Sequence[float], size: Sequence[float], hist: np.ndarray | None = None,
               sigma: Sequence[float] | None = None) -> Appearance:
        """A box of ``size`` about ``centre`` (its Gaussian: that centre, ``sigma`` or a sixth of the size)."""
        c, s = _vec3(centre), _vec3(size)
        sd = s / 6 if sigma is None else _vec3(sigma)
        return cls(c, sd ** 2, c - s / 2, c + s / 2, hist)

    @classmethod
    def guess(cls, obj: SceneObject) -> Appearance:
        """An object's appearance from the TSM alone: its position, an extent of four sigma (at least 10 cm), no colour."""
        sigma = np.maximum(_vec3(obj.sigma), 0.025)
        return cls.around(obj.position, 4 * sigma, None, sigma)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {k: [float(v) for v in getattr(self, k)] for k in ("mean", "var", "lo", "hi")}
        if self.hist is not None:
            cells = np.flatnonzero(self.hist)
            out["hist"] = {"size": int(self.hist.size), "cells": [[int(i), float(self.hist[i])] for i in cells]}
        return out

    @classmethod
    def from_json(cls, data: Any, where: str) -> Appearance:
        """Read :meth:`to_json`'s dict; a :class:`FormatError` names ``where`` and the field."""
        if not isinstance(data, dict):
            raise FormatError(f"{where}: expected an object")
        values = {}
        for key in ("mean", "var", "lo", "hi"):
            v = data.get(key)
            if not (isinstance(v, list) and len(v) == 3 and all(_is_number(x) for x in v)):
                raise FormatError(f"{where}.{key}: expected 3 finite numbers, got {v!r}")
            values[key] = v
        hist = None
        if data.get("hist") is not None:
            h = data["hist"]
            size = h.get("size") if isinstance(h, dict) else None
            cells = h.get("cells") if isinstance(h, dict) else None
            if not (isinstance(size, int) and size > 0 and isinstance(cells, list)):
                raise FormatError(f"{where}.hist: expected {{'size': n, 'cells': [[index, count], ...]}}")
            hist = np.zeros(size)
            for cell in cells:
                if not (isinstance(cell, list) and len(cell) == 2 and isinstance(cell[0], int)
                        and 0 <= cell[0] < size and _is_number(cell[1]) and cell[1] >= 0):
                    raise FormatError(f"{where}.hist: bad cell {cell!r} (expected [index < {size}, count >= 0])")
                hist[cell[0]] = cell[1]
        return cls(hist=hist, **values)


def _is_number(x: Any) -> bool:
    return not isinstance(x, bool) and isinstance(x, (int, float)) and math.isfinite(x)


def appearances_to_json(appearances: Mapping[str, Appearance],
                        labels: Mapping[tuple[str, str], float] | None = None) -> str:
    """The text of ``appearance.json``: ``{"objects": {id: appearance}, "label_similarity": [[a, b, s], ...]}``.

    ``labels`` are the word similarities (``1 - d_WV`` of eq. 22) the build
    used, so that an update need not load the sentence model for them.

    >>> looks = {"cup_1": Appearance.around((1.0, 2.0, 0.5), (0.1, 0.1, 0.1), np.array([0.0, 3.0]))}
    >>> text = appearances_to_json(looks, {("cup", "mug"): 0.75})
    >>> back, table = appearances_from_json(text, "appearance.json")
    >>> back["cup_1"].hist.tolist(), table
    ([0.0, 3.0], {('cup', 'mug'): 0.75})
    """
    body: dict[str, Any] = {"objects": {oid: appearances[oid].to_json() for oid in sorted(appearances)}}
    if labels:
        body["label_similarity"] = [[a, b, float(v)] for (a, b), v in sorted(labels.items())]
    return json.dumps(body, separators=(",", ":")) + "\n"


def appearances_from_json(text: str, source: str) -> tuple[dict[str, Appearance], dict[tuple[str, str], float]]:
    """Parse ``appearance.json`` text into appearances and word similarities; errors name ``source`` and the field."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise FormatError(f"{source}: not valid JSON: {exc}") from None
    objects = data.get("objects") if isinstance(data, dict) else None
    if not isinstance(objects, dict):
        raise FormatError(f"{source}: expected {{'objects': {{id: appearance}}}}")
    looks = {oid: Appearance.from_json(v, f"{source}: objects.{oid}") for oid, v in objects.items()}
    table: dict[tuple[str, str], float] = {}
    for i, row in enumerate(data.get("label_similarity") or ()):
        if not (isinstance(row, list) and len(row) == 3 and isinstance(row[0], str) and isinstance(row[1], str)
                and _is_number(row[2])):
            raise FormatError(f"{source}: label_similarity[{i}]: expected [label, label, similarity], got {row!r}")
        a, b = sorted(row[:2])
        table[a, b] = float(row[2])
    return looks, table


@dataclass(frozen=True, eq=False)
class Observation:
    """One object of the new recording, merged over its frames: a room, labels, a place and an appearance.

    ``key`` names it within the recording (the id the pipeline gave it).
    """

    key: str
    room: str
    labels: tuple[tuple[str, float], ...]
    position: tuple[float, float, float]
    sigma: tuple[float, float, float]
    points: int
    appearance: Appearance

    @property
    def label(self) -> str:
        return self.labels[0][0]


def appearances_of(graph: Any, ids: Mapping[int, str]) -> dict[str, Appearance]:
    """The appearance of each object the pipeline built: ``graph`` a room's global graph, ``ids`` node key -> object id.

    This is the one function that reads the pipeline's global-graph nodes
    (their Gaussian ``mean``/``var``, ``hist`` and ``surface_extent``); the
    two arguments are a :class:`~tsm_kg.perception.pipeline.RoomResult`'s
    ``nodes`` and ``ids``.
    """
    out = {}
    for key, oid in ids.items():
        node = graph.nodes[key]
        lo, hi = node.surface_extent()
        out[oid] = Appearance(node.mean, node.var, lo, hi, getattr(node, "hist", None))
    return out


def observations_of(room_id: str, graph: SceneGraph, appearances: Mapping[str, Appearance]) -> list[Observation]:
    """A room's new scene graph as observations (each object with its appearance, or one guessed from sigma)."""
    return [Observation(o.id, room_id, o.labels or ((o.label, 1.0),), o.position, o.sigma, o.points,
                        appearances.get(o.id) or Appearance.guess(o)) for o in graph.objects]


# --------------------------------------------------------------------------- visibility


@dataclass
class PlaceEvidence:
    """What the frames of a recording showed of one object's place.

    ``empty`` frames looked through the place (their depth lies behind
    it), ``occupied`` frames saw a surface inside it; frames that looked
    elsewhere, or whose view of it was blocked by something nearer, count in
    neither.
    """

    empty: int = 0
    occupied: int = 0

    def add(self, other: PlaceEvidence) -> None:
        self.empty += other.empty
        self.occupied += other.occupied

    def seen_empty(self, min_frames: int, fraction: float) -> bool:
        """Whether the place was seen empty: in at least ``min_frames`` frames and ``fraction`` of those that saw it."""
        seen = self.empty + self.occupied
        return self.empty >= min_frames and self.empty >= fraction * seen

    def to_json(self) -> dict[str, int]:
        return {"empty": self.empty, "occupied": self.occupied}


class VisibilityCounter:
    """The depth visibility test: per frame, did the camera see each target's place, and was it empty?

    Each target is a box (its :class:`Appearance` extent, at least
    :attr:`MIN_SIDE` a side). Its sample points
    lie in the box's upper half, where nothing but the object itself can be
    (it stands on what is below it): the centre and the four points half way
    to its side faces, at the centre's height and a quarter of the height
    above. A point in the image, ``near`` to ``far`` metres in front of the
    camera, with a depth reading ``d`` at its pixel (nearest), gives

    - *empty* evidence when the ray went on past it (``d > z + tol``), or
      stopped inside the box's (grown) footprint no higher than its bottom part
      (the lowest fifth, at least 1.5 cm): the surface the object stood on,
      which the object would have hidden;
    - *occupied* evidence when the ray stopped on a surface inside the box
      (grown by 2 cm and 0.5 % of the distance sideways, the error of the
      box itself, and by ``tol`` up and down);
    - no evidence otherwise: something nearer blocks the view.

    A frame with evidence votes *empty* when at least half its evidence
    points are empty, else *occupied*. ``tol`` is ``depth_tolerance`` plus
    1 % of the distance (depth noise grows with range).

    Parameters
    ----------
    targets : mapping of id -> Appearance
        Boxes in the output frame (the map's).
    depth_tolerance, near, far : float
        Metres.

    Examples
    --------
    >>> from tsm_kg.model.frame import Frame, intrinsics
    >>> K = intrinsics(50.0, 50.0, 31.5, 23.5)
    >>> wall = np.full((48, 64), 3.0, np.float32)        # the camera looks at a wall 3 m away
    >>> box = Appearance.around((0.0, 0.0, 1.5), (0.3, 0.3, 0.3))   # a place 1.5 m in front (camera frame = map)
    >>> counter = VisibilityCounter({"cup": box})
    >>> frame = Frame(0, 0.0, np.zeros((48, 64, 3), np.uint8), wall, np.eye(4), K, K)
    >>> counter.add(frame, np.eye(4)); counter.evidence["cup"]
    PlaceEvidence(empty=1, occupied=0)
    """

    #: The shortest side a tested place has, metres (a thinner extent is widened about its middle).
    MIN_SIDE = 0.1

    #: Sample points as fractions of the box's size from its centre.
    OFFSETS = np.array([[x, y, z] for z in (0.0, 0.25) for x, y in ((0, 0), (-0.25, -0.25), (-0.25, 0.25),
                                                                    (0.25, -0.25), (0.25, 0.25))])

    def __init__(self, targets: Mapping[str, Appearance], *, depth_tolerance: float = 0.05, near: float = 0.2,
                 far: float = 8.0) -> None:
        self.ids = list(targets)
        self.tolerance = depth_tolerance
        self.near, self.far = near, far
        if self.ids:
            boxes = [_widened(targets[i], self.MIN_SIDE) for i in self.ids]
            lo, hi = np.stack([b[0] for b in boxes]), np.stack([b[1] for b in boxes])
        else:
            lo = hi = np.zeros((0, 3))
        self.lo, self.hi = lo, hi
        centre, size = (lo + hi) / 2, hi - lo
        self.points = centre[:, None, :] + self.OFFSETS[None, :, :] * size[:, None, :]  # (n, k, 3)
        self.floor = lo[:, 2] + np.maximum(0.015, 0.2 * size[:, 2])  # the top of each box's bottom part
        self.evidence = {i: PlaceEvidence() for i in self.ids}

    def add(self, frame: Any, cam2out: np.ndarray) -> None:
        """Test every target's place in one frame (``cam2out``: its camera-to-map pose)."""
        if not self.ids or frame.depth is None:
            return
        depth = np.asarray(frame.depth, dtype=np.float64)
        h, w = depth.shape
        n, k = self.points.shape[:2]
        pts_cam = transform_points(invert_pose(cam2out), self.points.reshape(-1, 3))
        u, v, z = project_points(frame.depth_intrinsics, pts_cam)
        inside = np.isfinite(u) & (z > self.near) & (z < self.far)
        ui = np.rint(np.where(inside, u, -1)).astype(int)
        vi = np.rint(np.where(inside, v, -1)).astype(int)
        inside &= (ui >= 0) & (ui < w) & (vi >= 0) & (vi < h)
        d = np.zeros(n * k)
        d[inside] = depth[vi[inside], ui[inside]]
        valid = inside & (d > 0)
        tol = (self.tolerance + 0.01 * z).reshape(n, k)
        # where each ray stopped: the sample point scaled to the measured depth, in the map frame
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.where(valid, d / np.where(z > 0, z, 1.0), 0.0)
        hit = transform_points(cam2out, pts_cam * scale[:, None]).reshape(n, k, 3)
        valid = valid.reshape(n, k)
        lo, hi = self.lo[:, None, :], self.hi[:, None, :]
        grow = (0.02 + 0.005 * z).reshape(n, k)[..., None]  # the box's own error: about half a 5 cm voxel
        in_foot = np.all((hit[..., :2] >= lo[..., :2] - grow) & (hit[..., :2] <= hi[..., :2] + grow), axis=2)
        past = d.reshape(n, k) > z.reshape(n, k) + tol
        below = in_foot & (hit[..., 2] <= self.floor[:, None])
        empty = valid & (past | below)
        occupied = valid & ~empty & in_foot & (hit[..., 2] >= lo[..., 2] - tol) & (hit[..., 2] <= hi[..., 2] + tol)
        n_empty, n_occupied = empty.sum(axis=1), occupied.sum(axis=1)
        for i in np.flatnonzero(n_empty + n_occupied):
            ev = self.evidence[self.ids[i]]
            if n_empty[i] >= n_occupied[i]:
                ev.empty += 1
            else:
                ev.occupied += 1


# --------------------------------------------------------------------------- association


@dataclass(frozen=True)
class AssociationParams:
    """The thresholds of :func:`associate` (same-node values from the paper, IV-C).

    Attributes
    ----------
    same_node_threshold, w_label, w_color, w_position
        Eq. 28 and its threshold (0.5; 0.375, 0.25, 0.375): the kept test.
    gate, sigma_min
        Extents are grown by ``gate`` metres before "meets" (the same place);
        ``sigma_o`` of eq. 25 is floored at ``sigma_min``.
    top_k
        Labels an object keeps.
    identity_label, identity_color, identity_size
        The moved test: each similarity must reach its threshold.
    min_empty_frames, empty_fraction
        A place is seen empty in at least ``min_empty_frames`` frames and at
        least ``empty_fraction`` of the frames that saw it.
    fragment_color
        A part of a larger object of the recording agrees with it in colour at
        least this much (or in label) to be joined to it.
    """

    same_node_threshold: float = 0.5
    w_label: float = 0.375
    w_color: float = 0.25
    w_position: float = 0.375
    gate: float = 0.15
    sigma_min: float = 0.05
    top_k: int = 5
    identity_label: float = 0.5
    identity_color: float = 0.4
    identity_size: float = 0.4
    min_empty_frames: int = 2
    empty_fraction: float = 0.6
    fragment_color: float = 0.6


@dataclass(frozen=True)
class Change:
    """One outcome of :func:`associate`: ``kind`` is ``kept``, ``moved``, ``new`` or ``absent``.

    ``from_room`` / ``from_position`` are where the map had the object
    (``None`` for a new one), ``to_room`` / ``to_position`` where the
    recording saw it (``None`` for an absent one); ``observation`` is the
    recording's key of the object it was matched with.
    """

    kind: str
    object: str
    label: str
    from_room: str | None
    to_room: str | None
    from_position: tuple[float, float, float] | None
    to_position: tuple[float, float, float] | None
    observation: str | None = None

    def to_json(self) -> dict[str, Any]:
        return {"kind": self.kind, "object": self.object, "label": self.label, "from_room": self.from_room,
                "to_room": self.to_room, "from": None if self.from_position is None else list(self.from_position),
                "to": None if self.to_position is None else list(self.to_position)}


@dataclass
class UpdateResult:
    """The updated TSM, the appearances to keep beside it, and what happened to every object."""

    tsm: TSM
    appearances: dict[str, Appearance]
    changes: list[Change]
    not_seen: list[str] = field(default_factory=list)

    def counts(self) -> dict[str, int]:
        """Changes per kind, plus ``not_seen``: old objects whose place the recording did not see."""
        out = {k: 0 for k in ("kept", "moved", "new", "absent")}
        for c in self.changes:
            out[c.kind] += 1
        out["not_seen"] = len(self.not_seen)
        return out


def _meets(a: Appearance, b: Appearance, gate: float) -> bool:
    return bool(np.all(a.lo - gate <= b.hi + gate) and np.all(b.lo - gate <= a.hi + gate))


def _size_similarity(a: Appearance, b: Appearance) -> float:
    """Agreement of two extents' sizes: the ratio of their longest sides, 10 cm added to each.

    Only the longest side: an extent is what the views saw of an object,
    and a view from one side sees no depth (a chair seen face-on is 0 m
    thick), so shorter sides tell apart partial views more than objects.
    The 10 cm (two cells of the 5 cm grid extents are measured on) keep
    small objects, whose extents are a cell or two, from being told apart
    by their rounding.
    """
    la, lb = float(a.size.max()) + 0.1, float(b.size.max()) + 0.1
    return min(la, lb) / max(la, lb)


class _Matcher:
    def __init__(self, params: AssociationParams, word_similarity: LabelSim | None) -> None:
        self.p = params
        self._words = word_similarity

    def words(self, a: str, b: str) -> float:
        if a == b:
            return 1.0
        if self._words is None:
            from tsm_kg.perception.global_graph import word_vector_similarity

            self._words = word_vector_similarity()
        return self._words(a, b)

    def same_node(self, obj: SceneObject, old: Appearance, obs: Observation) -> float:
        """``s_total`` of eq. 28; colour counts as agreeing when either histogram is unknown."""
        p = self.p
        s_label = label_similarity(obj.labels or ((obj.label, 1.0),), obs.labels, self.words)
        a, b = old.hist, obs.appearance.hist
        s_color = color_similarity(a, b) if a is not None and b is not None and a.size == b.size else 1.0
        s_pos = position_similarity(old.mean, np.maximum(np.sqrt(old.var), p.sigma_min), obs.appearance.mean)
        return p.w_label * s_label + p.w_color * s_color + p.w_position * s_pos

    def fragment_of(self, host: Observation, obs: Observation, *, by_points: bool = True) -> bool:
        """Whether ``obs`` is a part of ``host`` (see :func:`_join_fragments`); ``by_points``: and has fewer points."""
        a, b = host.appearance, obs.appearance
        if by_points and obs.points > host.points:
            return False
        same_label = host.labels[0][0] == obs.labels[0][0]
        if same_label and _stacked(a, b):
            return True
        if not bool(np.all((a.lo - 0.05 <= b.mean) & (b.mean <= a.hi + 0.05))):
            return False
        if {lab for lab, _ in host.labels} & {lab for lab, _ in obs.labels}:
            return True
        return a.hist is not None and b.hist is not None and a.hist.size == b.hist.size and \
            color_similarity(a.hist, b.hist) >= self.p.fragment_color

    def identity(self, obj: SceneObject, old: Appearance, obs: Observation) -> float | None:
        """The moved test: the weighted identity similarity, or ``None`` when label, colour or size disagree."""
        p = self.p
        s_label = label_similarity(obj.labels or ((obj.label, 1.0),), obs.labels, self.words)
        if obj.label == obs.label:
            # the same best label is agreement, whatever stray labels a noisy detector added to either top-k set
            s_label = max(s_label, min(obj.labels[0][1] if obj.labels else 1.0, obs.labels[0][1]))
        a, b = old.hist, obs.appearance.hist
        known = a is not None and b is not None and a.size == b.size
        s_color = color_similarity(a, b) if known else 1.0
        s_size = _size_similarity(old, obs.appearance)
        if s_label < p.identity_label or s_color < p.identity_color or s_size < p.identity_size:
            return None
        return p.w_label * s_label + p.w_color * s_color + p.w_position * s_size


def _widened(a: Appearance, side: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """An extent at least ``side`` a side about its middle (a grazing view can leave a sliver)."""
    mid, half = (a.lo + a.hi) / 2, np.maximum((a.hi - a.lo) / 2, side / 2)
    return mid - half, mid + half


def _stacked(a: Appearance, b: Appearance) -> bool:
    """Whether two extents are one above the other: most of the smaller footprint under the larger, 5 cm apart at most."""
    (alo, ahi), (blo, bhi) = _widened(a), _widened(b)
    lo, hi = np.maximum(alo[:2], blo[:2]), np.minimum(ahi[:2], bhi[:2])
    overlap = float(np.prod(np.maximum(hi - lo, 0.0)))
    smaller = min(float(np.prod(ahi[:2] - alo[:2])), float(np.prod(bhi[:2] - blo[:2])))
    gap = max(blo[2] - ahi[2], alo[2] - bhi[2], 0.0)
    return overlap >= 0.5 * smaller and gap <= 0.05


def _merge_labels(a: Sequence[tuple[str, float]], b: Sequence[tuple[str, float]], k: int) -> tuple[tuple[str, float], ...]:
    """The label vote of the paper's update: the union of the top-k sets, each label with its best score."""
    scores: dict[str, float] = {}
    for label, score in list(a) + list(b):
        scores[label] = max(score, scores.get(label, 0.0))
    return tuple(sorted(scores.items(), key=lambda kv: (-kv[1], kv[0]))[:k])


def _pool(a: Appearance, na: int, b: Appearance, nb: int) -> Appearance:
    """Two observations of one object in one place pooled as the pipeline merges nodes (weights: point counts)."""
    na, nb = max(na, 1), max(nb, 1)
    n = na + nb
    mean = (na * a.mean + nb * b.mean) / n
    var = (na * (a.var + (a.mean - mean) ** 2) + nb * (b.var + (b.mean - mean) ** 2)) / n
    hist = b.hist if a.hist is None else a.hist if b.hist is None else (
        a.hist + b.hist if a.hist.size == b.hist.size else b.hist)
    return Appearance(mean, var, np.minimum(a.lo, b.lo), np.maximum(a.hi, b.hi), hist)


def _inside(outer: Appearance, inner: Appearance, margin: float = 0.05) -> bool:
    """Whether ``inner``'s extent lies within ``outer``'s, grown by ``margin`` metres on every side."""
    return bool(np.all(inner.lo >= outer.lo - margin) and np.all(inner.hi <= outer.hi + margin))


def _join_fragments(observations: Mapping[str, Sequence[Observation]], match: _Matcher, p: AssociationParams
                    ) -> tuple[dict[str, list[Observation]], dict[tuple[str, str], str]]:
    """The recording's objects with each fragment joined to the object it is part of; and fragment key -> its host's.

    A fragment is an object whose centre (eq. 20 mean) lies inside the
    extent of a larger object of the same room (grown by 5 cm) and that
    shares a label with it (their top-k sets of eq. 22 meet) or agrees
    with it in colour (eqs. 26-27 at least ``fragment_color``), or one with
    the same best label right above or below it (most of the smaller
    footprint under the larger, at most 5 cm between them): a piece of it
    that the pipeline kept apart, such as the lower half of a tall bottle,
    or the frames in which a detector called it something else. A cup on a
    table has its own colour and label, and stays.
    """
    out: dict[str, list[Observation]] = {}
    alias: dict[tuple[str, str], str] = {}
    for rid, items in observations.items():
        hosts: list[Observation] = []
        for obs in sorted(items, key=lambda o: (-o.points, o.key)):
            host = next((h for h in hosts if match.fragment_of(h, obs)), None)
            if host is None:
                hosts.append(obs)
                continue
            k = hosts.index(host)
            labels = _merge_labels(host.labels, obs.labels, p.top_k)
            hosts[k] = replace(host, labels=labels, points=host.points + obs.points,
                               appearance=_pool(host.appearance, host.points, obs.appearance, obs.points))
            alias[rid, obs.key] = host.key
        order = {o.key: i for i, o in enumerate(items)}
        out[rid] = sorted(hosts, key=lambda o: order[o.key])
    return out, alias


def _next_ids(old: TSM, rooms: Iterable[str]) -> dict[str, int]:
    """Per room, the next free ``n`` of ``<room>_obj_<n>`` (above every number any object of the map uses)."""
    used: dict[str, int] = {r: 0 for r in rooms}
    for room in old.rooms.values():
        for o in room.scene_graph.objects:
            for r in used:
                m = re.fullmatch(re.escape(r) + r"_obj_(\d+)", o.id)
                if m:
                    used[r] = max(used[r], int(m.group(1)))
    return {r: n + 1 for r, n in used.items()}


def associate(
    old: TSM,
    appearances: Mapping[str, Appearance],
    observations: Mapping[str, Sequence[Observation]],
    evidence: Mapping[str, PlaceEvidence],
    times: Mapping[str, float],
    *,
    relations: Mapping[str, Sequence[Relation]] | None = None,
    old_time: float | Mapping[str, float] = 0.0,
    params: AssociationParams | None = None,
    word_similarity: LabelSim | None = None,
) -> UpdateResult:
    """Update ``old`` with one new recording; see the module notes for the four outcomes.

    Parameters
    ----------
    old : TSM
        The existing map; every room the recording covers must hold map-frame positions.
    appearances : mapping of object id -> Appearance
        The old objects' appearances (``appearance.json``); a missing one is guessed (:meth:`Appearance.guess`).
    observations : mapping of room id -> observations
        The recording's objects, per room it covers (an empty list: the room was recorded and is empty).
    evidence : mapping of object id -> PlaceEvidence
        The visibility test of the old objects' places over the recording's frames.
    times : mapping of room id -> float
        When the recording saw each of its rooms, seconds since 1970.
    relations : mapping of room id -> relations, optional
        The recording's relations per room, between observation keys.
    old_time : float or mapping of room id -> float
        When the objects of ``old`` that carry no time were seen (the old build's recording).
    params : AssociationParams, optional
    word_similarity : callable, optional
        ``(a, b) -> 1 - d_WV`` for eq. 22 when two label sets share nothing
        (default: the offline sentence model, loaded on first use).

    Returns
    -------
    UpdateResult

    Raises
    ------
    UpdateError
        A recorded room is not in the map, its positions are in a sequence's
        own frame, or the recording is older than a sighting in the map.
    """
    p = params or AssociationParams()
    match = _Matcher(p, word_similarity)
    relations = relations or {}
    for rid in observations:
        if rid not in old.rooms:
            raise UpdateError(f"the recording has room {rid!r}, which the map lacks (rooms: {', '.join(old.rooms)})")
        if old.rooms[rid].frame is not CoordinateFrame.MAP:
            raise UpdateError(f"room {rid}: its object positions are in its sequence's own frame (no align.txt), "
                              f"so a new recording cannot be compared with them")
    latest = max((s.time for r in old.rooms.values() for o in r.scene_graph.objects for s in o.sightings), default=None)
    for rid, t in times.items():
        if latest is not None and t < latest:
            raise UpdateError(f"room {rid}: the recording's time {t!r} is earlier than the map's latest sighting "
                              f"{latest!r}; give its time with --time")

    def dated(obj: SceneObject, room_id: str) -> SceneObject:
        if obj.timed:
            return obj
        t = old_time.get(room_id, 0.0) if isinstance(old_time, Mapping) else float(old_time)
        return replace(obj, first_seen=t, last_seen=t, sightings=(Sighting(t, room_id, obj.position),))

    home: dict[str, str] = {}
    objects: dict[str, SceneObject] = {}
    for room in old.rooms.values():
        for o in room.scene_graph.objects:
            home[o.id] = room.id
            objects[o.id] = dated(o, room.id)
    looks = {oid: appearances.get(oid) or Appearance.guess(objects[oid]) for oid in objects}
    observations, alias = _join_fragments(observations, match, p)
    relations = {rid: [replace(r, subject=alias.get((rid, r.subject), r.subject),
                               object=alias.get((rid, r.object), r.object)) for r in rels]
                 for rid, rels in relations.items()}
    all_obs = [obs for rid in observations for obs in observations[rid]]

    # 1. kept: the same node in the same place (eqs. 22-28 within the gate), best pairs first
    pairs = []
    for i, obs in enumerate(all_obs):
        for oid, rid in home.items():
            if rid == obs.room and _meets(looks[oid], obs.appearance, p.gate):
                total = match.same_node(objects[oid], looks[oid], obs)
                if total > p.same_node_threshold:
                    pairs.append((-total, i, oid))
    kept: dict[str, int] = {}
    taken: set[int] = set()
    for _, i, oid in sorted(pairs):
        if oid not in kept and i not in taken:
            kept[oid] = i
            taken.add(i)
    # an old node inside what was seen again, agreeing with it, is a part of it the first build kept apart
    echoes: dict[str, int] = {}
    for oid, rid in home.items():
        if oid in kept:
            continue
        part = Observation(oid, rid, objects[oid].labels or ((objects[oid].label, 1.0),), objects[oid].position,
                           objects[oid].sigma, objects[oid].points, looks[oid])
        host = next((i for i in sorted(set(kept.values())) if all_obs[i].room == rid
                     and match.fragment_of(all_obs[i], part, by_points=False)), None)
        if host is not None:
            echoes[oid] = host

    # 2. moved: the same identity elsewhere, for objects that are gone from their place
    gone = [oid for oid in objects if oid not in kept and oid not in echoes and (
        evidence.get(oid, PlaceEvidence()).seen_empty(p.min_empty_frames, p.empty_fraction)
        or objects[oid].status is ObjectStatus.ABSENT)]
    free = [i for i in range(len(all_obs)) if i not in taken]
    moved: dict[str, int] = {}
    if gone and free:
        from scipy.optimize import linear_sum_assignment

        big = 1e6
        cost = np.full((len(gone), len(free)), big)
        for a, oid in enumerate(gone):
            for b, i in enumerate(free):
                score = match.identity(objects[oid], looks[oid], all_obs[i])
                if score is not None:
                    # among pieces that look alike, the one that moved least is the likelier
                    cost[a, b] = math.dist(objects[oid].position, all_obs[i].position) + (1.0 - score)
        rows, cols = linear_sum_assignment(cost)
        for a, b in zip(rows, cols):
            if cost[a, b] < big:
                moved[gone[a]] = free[b]
        taken.update(moved.values())

    # 2b. what is left is new, unless it lies wholly inside an old object of its room that is still there and
    # shares a label of its top k with it: the same piece seen again under another best label or in part (a
    # noisy detector's relabel or split), which must not be made anew. Colour alone is not enough: a bowl
    # put in the place of a cup of its colour is new.
    gone_set = set(gone)
    ghost: dict[int, str] = {}
    for i, obs in enumerate(all_obs):
        if i in taken:
            continue
        for oid, rid in home.items():
            if rid != obs.room or oid in gone_set or oid in moved or not _inside(looks[oid], obs.appearance):
                continue
            known = {lab for lab, _ in objects[oid].labels} | {objects[oid].label}
            if known & {lab for lab, _ in obs.labels}:
                ghost[i] = oid
                if oid not in kept:
                    echoes.setdefault(oid, i)
                break
    taken.update(ghost)

    # 3. the outcome of every object, old and new
    changes: list[Change] = []
    not_seen: list[str] = []
    new_looks: dict[str, Appearance] = {}
    placed: dict[str, list[SceneObject]] = {rid: [] for rid in old.rooms}
    appended: dict[str, list[SceneObject]] = {rid: [] for rid in old.rooms}
    key_to_id: dict[tuple[str, str], str] = {}
    for oid, obj in objects.items():
        rid = home[oid]
        if oid in kept:
            obs = all_obs[kept[oid]]
            t = times[obs.room]
            labels = _merge_labels(obj.labels, obs.labels, p.top_k)
            pooled = _pool(looks[oid], obj.points, obs.appearance, obs.points)
            obj = replace(obj, label=labels[0][0], labels=labels, position=tuple(obs.position),
                          sigma=tuple(float(x) for x in np.sqrt(pooled.var)), points=obj.points + obs.points,
                          status=ObjectStatus.PRESENT, last_seen=t,
                          sightings=obj.sightings + (Sighting(t, obs.room, obs.position),))
            new_looks[oid] = pooled
            changes.append(Change("kept", oid, obj.label, rid, obs.room, objects[oid].position, obj.position, obs.key))
            key_to_id[obs.room, obs.key] = oid
            placed[rid].append(obj)
        elif oid in echoes:
            # seen again as part of another node: present, in its own place, with no support of its own this time
            obs = all_obs[echoes[oid]]
            t = times[obs.room]
            obj = replace(obj, status=ObjectStatus.PRESENT, last_seen=t,
                          sightings=obj.sightings + (Sighting(t, rid, obj.position),))
            new_looks[oid] = looks[oid]
            changes.append(Change("kept", oid, obj.label, rid, rid, objects[oid].position, obj.position, None))
            placed[rid].append(obj)
        elif oid in moved:
            obs = all_obs[moved[oid]]
            t = times[obs.room]
            labels = _merge_labels(obj.labels, obs.labels, p.top_k)
            hist = obs.appearance.hist
            if hist is not None and looks[oid].hist is not None and hist.size == looks[oid].hist.size:
                hist = hist + looks[oid].hist  # the colour stays the object's own wherever it stands
            new_looks[oid] = replace(obs.appearance, hist=hist)
            obj = replace(obj, label=labels[0][0], labels=labels, position=tuple(obs.position), sigma=tuple(obs.sigma),
                          points=obs.points, status=ObjectStatus.MOVED, last_seen=t,
                          sightings=obj.sightings + (Sighting(t, obs.room, obs.position),))
            changes.append(Change("moved", oid, obj.label, rid, obs.room, objects[oid].position, obj.position, obs.key))
            key_to_id[obs.room, obs.key] = oid
            (placed if obs.room == rid else appended)[obs.room].append(obj)
        else:
            new_looks[oid] = looks[oid]
            if evidence.get(oid, PlaceEvidence()).seen_empty(p.min_empty_frames, p.empty_fraction):
                if obj.status is not ObjectStatus.ABSENT:
                    changes.append(Change("absent", oid, obj.label, rid, None, obj.position, None))
                obj = replace(obj, status=ObjectStatus.ABSENT)
            else:
                not_seen.append(oid)
            placed[rid].append(obj)
    for i, oid in ghost.items():
        key_to_id.setdefault((all_obs[i].room, all_obs[i].key), oid)
    next_n = _next_ids(old, observations)
    for i, obs in enumerate(all_obs):
        if i in taken:
            continue
        oid = f"{obs.room}_obj_{next_n[obs.room]}"
        next_n[obs.room] += 1
        t = times[obs.room]
        obj = SceneObject(oid, obs.label, tuple(obs.position), tuple(obs.sigma), tuple(obs.labels), obs.points,
                          first_seen=t, last_seen=t, sightings=(Sighting(t, obs.room, obs.position),))
        new_looks[oid] = obs.appearance
        changes.append(Change("new", oid, obs.label, None, obs.room, None, obj.position, obs.key))
        key_to_id[obs.room, obs.key] = oid
        appended[obs.room].append(obj)

    # 4. the rooms: who is where now, and the relations that still hold
    rooms: dict[str, Room] = {}
    observed_now = {oid for (_, _), oid in key_to_id.items()}
    for rid, room in old.rooms.items():
        members = placed[rid] + appended[rid]
        present = {o.id for o in members if o.status is not ObjectStatus.ABSENT}
        rels: list[Relation] = []
        for r in relations.get(rid, ()):
            s, o = key_to_id.get((rid, r.subject)), key_to_id.get((rid, r.object))
            if s is not None and o is not None and s in present and o in present and s != o:
                rels.append(replace(r, subject=s, object=o))
        fresh = {(r.subject, r.predicate, r.object) for r in rels}
        for r in room.scene_graph.relations:
            both_now = r.subject in observed_now and r.object in observed_now and rid in observations
            if r.subject in present and r.object in present and not both_now and \
                    (r.subject, r.predicate, r.object) not in fresh:
                rels.append(r)
        rooms[rid] = replace(room, scene_graph=SceneGraph(tuple(members), tuple(rels)))
    tsm = replace(old, topo=TopoMap(rooms, dict(old.doors), old.edges))
    return UpdateResult(tsm, new_looks, changes, not_seen)


# --------------------------------------------------------------------------- one room of a new recording


@dataclass
class RoomRecording:
    """What a new recording gave for one room: its objects, their relations, the old places it saw, its time.

    ``start`` is the timestamp of the first frame read (``None`` for no
    frame); ``frame`` the coordinate frame of the positions; ``report`` the
    pipeline's per-room counters (FORMATS.md 6).
    """

    room: str
    observations: list[Observation]
    relations: list[Relation]
    evidence: dict[str, PlaceEvidence]
    start: float | None
    frame: CoordinateFrame
    report: dict[str, Any]
    thumbnails: dict[str, Any] = field(default_factory=dict)
    #: the pipeline's :class:`~tsm_kg.perception.pipeline.RoomResult`, so that the update can file its objects
    #: by room region as the build does (:func:`refiled`)
    result: Any = None


class _Watched:
    """A sequence seen through: every frame the pipeline reads is also tested by the visibility counter."""

    def __init__(self, sequence: Any, counter: VisibilityCounter) -> None:
        self._sequence = sequence
        self._counter = counter
        align = getattr(sequence, "align", None)
        self._seq2out = None if align is None else np.asarray(align, dtype=np.float64)
        self.start: float | None = None

    def __iter__(self):
        for frame in self._sequence:
            if self.start is None:
                self.start = float(frame.timestamp)
            if self._seq2out is not None:
                self._counter.add(frame, self._seq2out @ np.asarray(frame.cam2world, dtype=np.float64))
            yield frame

    def __len__(self) -> int:
        return len(self._sequence)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._sequence, name)


def observe(sequence: Any, room_id: str, targets: Mapping[str, Appearance], *, params: Any = None,
            detector: Any = None, word_similarity: LabelSim | None = None, progress: bool = False,
            depth_tolerance: float = 0.05) -> RoomRecording:
    """Run the perception pipeline on one room's part of a new recording, and the visibility test on its frames.

    ``targets`` are the places of the map's objects to look for
    (:class:`VisibilityCounter`); the other arguments go to
    :func:`tsm_kg.perception.pipeline.build_room_graph`. Frames are read
    once: the counter sees each frame as the pipeline reads it.
    """
    from tsm_kg.perception.pipeline import build_room_graph

    counter = VisibilityCounter(targets, depth_tolerance=depth_tolerance)
    watched = _Watched(sequence, counter)
    res = build_room_graph(watched, params, detector, progress=progress, room_id=room_id,
                           word_similarity=word_similarity)
    graph = res.graph
    looks = appearances_of(res.nodes, res.ids)
    nodes = res.nodes.nodes
    thumbs = {oid: nodes[key].thumbnail for key, oid in res.ids.items()
              if getattr(nodes[key], "thumbnail", None) is not None}
    return RoomRecording(room_id, observations_of(room_id, graph, looks), list(graph.relations), counter.evidence,
                         watched.start, res.report.frame, res.report.as_dict(), thumbs, res)


def refiled(recording: RoomRecording, result: Any) -> RoomRecording:
    """A room's recording with its objects as ``result`` holds them: after
    :func:`tsm_kg.perception.rooms.assign_objects` moved objects seen through a doorway into the room whose
    region holds them (and joined them with the same nodes there)."""
    looks = appearances_of(result.nodes, result.ids)
    nodes = result.nodes.nodes
    thumbs = {oid: nodes[key].thumbnail for key, oid in result.ids.items()
              if getattr(nodes[key], "thumbnail", None) is not None}
    return replace(recording, room=result.room_id, observations=observations_of(result.room_id, result.graph, looks),
                   relations=list(result.graph.relations), thumbnails=thumbs, result=result)

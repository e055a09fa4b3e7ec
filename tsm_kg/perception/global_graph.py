"""The global scene graph of a room: same-node detection and merging (paper III-C-5).

Local scene graphs (:mod:`tsm_kg.perception.local_graph`) arrive one frame at
a time. Each of their objects ``c`` is compared with the nodes ``o`` already
in the global graph:

- label similarity (eqs. 22-23)::

      s_label = |C_o & C_c| / min(|C_o|, |C_c|) * score      if the top-k sets share a label
              = (1 - d_WV(l_o, l_c)) * score                 otherwise
      score   = the best score in C_o or C_c

  ``d_WV`` is the cosine distance of the best labels' word vectors
  (sentence-transformers, the offline ``all-MiniLM-L6-v2``), cached per
  label. The paper writes ``|C_o & C_c| * score``; dividing by the smaller
  set keeps ``s_label`` in [0, 1] so that the threshold keeps its meaning
  for k > 1, and changes nothing for k = 1 (``scannet-labels``).
- position similarity (eqs. 24-25): per axis ``j``, ``I^j = 1`` when
  ``|mu_c - mu_o| < sigma_o``, else the two-sided normal tail beyond the
  z-score ``Z = |mu_c - mu_o| / sigma_o`` over the tail beyond 1,
  ``(1 - Phi(Z) + Phi(-Z)) / (1 - Phi(1) + Phi(-1))``; ``s_position`` is the
  product over x, y, z. ``sigma_o`` is floored at ``sigma_min`` so that a flat
  surface seen face-on (variance 0 along the view) is not infinitely strict.
- colour similarity (eqs. 26-27): the histogram intersection
  ``sum min(h_o, h_c) / min(|h_o|, |h_c|)``. The paper prints
  ``s_color = 1 - d_h`` with ``d_h`` this very intersection, which would make
  identical colours score 0; the intersection is read here as the
  similarity, i.e. ``d_h`` as the histogram *distance* ``1 - intersection``.
- total (eq. 28): ``w_label s_label + w_color s_color + w_position s_position``
  with the paper's weights 0.375, 0.25, 0.375; ``c`` and ``o`` are the same
  node when the total exceeds the threshold (0.5).

Candidates. Only nodes whose 3-D extent meets the object's extent (both
grown by ``gate`` metres) are compared. They are found through a uniform
voxel hash of the node extents, so the work per frame does not grow with
the size of the map. (With the paper's weights, label and colour alone
reach 0.625 > 0.5: without such a gate two identical chairs anywhere in a
room would be one node.) Within one frame a node takes at most one object
(the best pairs are matched first), since one image shows an object once.
Beyond the paper, a node that has grown is compared with the nodes it now
meets, by the same similarity and threshold, and merged with them: two
nodes begun from partial views of one large object join once a view shows
that they are one.

Merge (paper): the labels become the union of the top-k sets, each label
keeping its best score, and the best one is the node's label; the position
Gaussian is updated with the observation (the pooled mean and variance of
both point sets, weighted by their point counts); histograms add up; point
counts add up; the thumbnail is replaced when the best label now comes from
the incoming object. The 3-D extents are joined (union).

Reported position (a departure from the paper). The paper gives a node the
mean of its eq. 20 Gaussian as its position. That mean is taken over the
pixels of the box's centre cell, i.e. over the surface the camera sees, so
for a large piece (a bed seen from its foot, a sofa from the front) it lies
on the near face or the top, half a metre and more from the piece's centre.
The Gaussian is kept for what the paper uses it for, same-node detection
(eqs. 24-25), but the position a :class:`~tsm_kg.model.SceneObject` reports
is :attr:`GlobalNode.centre`: the middle of the robust extent of everything
seen of the object. Each view brings the cells of a 5 cm grid that its
extent points fall in (:attr:`LocalObject.voxels
<tsm_kg.perception.local_graph.LocalObject.voxels>`); a node keeps the union
of its views' cells, a record bounded by the object's surface area however
often it is seen, and its centre is halfway between per-axis percentiles
(``extent_percentiles``) of the cell centres, so a few stray cells from a
mask's edge move it little. The union of the views' extents (``lo``/``hi``)
still serves the candidate search.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from tsm_kg import textmodel
from tsm_kg.model import SceneObject
from tsm_kg.perception.local_graph import LocalObject

__all__ = [
    "GlobalNode",
    "GlobalSceneGraph",
    "box_overlap",
    "label_similarity",
    "position_similarity",
    "color_similarity",
    "WordVectorSimilarity",
    "word_vector_similarity",
]

LabelSim = Callable[[str, str], float]

_ERFC1 = math.erfc(1 / math.sqrt(2))  # 1 - Phi(1) + Phi(-1)


# --------------------------------------------------------------------------- the three similarities


def label_similarity(
    labels_o: Sequence[tuple[str, float]], labels_c: Sequence[tuple[str, float]], word_similarity: LabelSim
) -> float:
    """``s_label`` of eqs. 22-23 for two top-k label lists (best first).

    >>> exact = lambda a, b: 1.0 if a == b else 0.0
    >>> label_similarity([("chair", 0.9), ("sofa", 0.1)], [("sofa", 0.6), ("bed", 0.3)], exact)  # 1 shared of 2, best 0.9
    0.45
    >>> round(label_similarity([("sofa", 0.8)], [("couch", 0.5)], lambda a, b: 0.86), 6)  # no shared label
    0.688
    """
    C_o = {l for l, _ in labels_o}
    C_c = {l for l, _ in labels_c}
    score = max(max(s for _, s in labels_o), max(s for _, s in labels_c))  # eq. 23
    common = len(C_o & C_c)
    if common:
        return common / min(len(C_o), len(C_c)) * score
    sim = word_similarity(labels_o[0][0], labels_c[0][0])
    return min(1.0, max(0.0, sim)) * score


def position_similarity(mu_o: np.ndarray, sigma_o: np.ndarray, mu_c: np.ndarray) -> float:
    """``s_position`` of eqs. 24-25: per-axis normal-tail ratios, multiplied.

    >>> position_similarity(np.zeros(3), np.ones(3), np.array([0.5, -0.9, 0.0]))  # inside sigma on every axis
    1.0
    >>> round(position_similarity(np.zeros(3), np.ones(3), np.array([2.0, 0.0, 0.0])), 6)  # erfc(2/sqrt2)/erfc(1/sqrt2)
    0.143393
    """
    z = np.abs(np.asarray(mu_c, float) - np.asarray(mu_o, float)) / np.asarray(sigma_o, float)
    out = 1.0
    for zj in z:
        if zj >= 1.0:
            out *= math.erfc(zj / math.sqrt(2)) / _ERFC1
    return out


def color_similarity(h_o: np.ndarray, h_c: np.ndarray) -> float:
    """``s_color`` of eqs. 26-27: histogram intersection over the smaller histogram's magnitude.

    >>> color_similarity(np.array([2.0, 2.0, 0.0]), np.array([1.0, 0.0, 3.0]))  # min sums to 1; sizes 4 and 4
    0.25
    """
    n = min(float(h_o.sum()), float(h_c.sum()))
    return float(np.minimum(h_o, h_c).sum()) / n if n > 0 else 0.0


# --------------------------------------------------------------------------- word vectors


class WordVectorSimilarity:
    """``1 - d_WV``: cosine similarity of label embeddings, each label embedded once, each pair cached.

    ``encode`` maps a list of labels to an (n, d) array; the default loads
    the offline sentence model on first use.
    """

    def __init__(self, encode: Callable[[list[str]], np.ndarray] | None = None) -> None:
        self._encode = encode
        self._vectors: dict[str, np.ndarray] = {}
        self._pairs: dict[tuple[str, str], float] = {}

    def _vector(self, label: str) -> np.ndarray:
        v = self._vectors.get(label)
        if v is None:
            encode = self._encode or (
                lambda xs: textmodel.sentence_model().encode(xs, convert_to_numpy=True, show_progress_bar=False)
            )
            v = np.asarray(encode([label.replace("_", " ")]), dtype=np.float64).reshape(-1)
            v = v / (np.linalg.norm(v) or 1.0)
            self._vectors[label] = v
        return v

    def __call__(self, a: str, b: str) -> float:
        if a == b:
            return 1.0
        key = (a, b) if a < b else (b, a)
        sim = self._pairs.get(key)
        if sim is None:
            sim = float(self._vector(a) @ self._vector(b))
            self._pairs[key] = sim
        return sim


_SHARED: WordVectorSimilarity | None = None


def word_vector_similarity() -> WordVectorSimilarity:
    """A process-wide :class:`WordVectorSimilarity` (its caches live as long as the process)."""
    global _SHARED
    if _SHARED is None:
        _SHARED = WordVectorSimilarity()
    return _SHARED


# --------------------------------------------------------------------------- nodes and the graph


@dataclass(eq=False)
class GlobalNode:
    """A node of the global scene graph (mutable while the room is being built).

    ``votes`` sums, per label, the scores of the observations that gave it
    (label voting); ``groups`` holds the keyframe groups it was observed in.
    """

    key: int
    votes: dict[str, float]
    mean: np.ndarray
    var: np.ndarray
    points: int
    hist: np.ndarray
    thumbnail: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    observations: int = 1
    instances: Counter = field(default_factory=Counter)
    voxels: np.ndarray | None = None
    voxel_size: float = 0.05
    extent_percentiles: tuple[float, float] = (2.0, 98.0)
    groups: set[int] = field(default_factory=set)
    counts: np.ndarray | None = None
    seen_in: set[int] = field(default_factory=set)
    view_lo: list[np.ndarray] = field(default_factory=list)
    view_hi: list[np.ndarray] = field(default_factory=list)

    def core(self) -> tuple[np.ndarray, np.ndarray]:
        """The consensus extent: the box of :meth:`agreed_cells`, what the gates compare.

        A node's ``lo``/``hi`` are the union of every view's extent, so one bad
        view (a mask that swallowed the neighbouring object) would widen them
        for good; cells seen by one view only drop out of the core once the
        node has been seen three times.
        """
        cells = self.agreed_cells()
        if cells is None:
            return self.lo, self.hi
        return cells.min(axis=0) * self.voxel_size, (cells.max(axis=0) + 1) * self.voxel_size

    def agreed_cells(self) -> np.ndarray | None:
        """The seen cells two views or more agree on, once the node has been seen three times (else all)."""
        if self.voxels is None or len(self.voxels) == 0:
            return None
        if self.observations >= 3 and self.counts is not None:
            agreed = self.counts >= 2
            if agreed.any():
                return self.voxels[agreed]
        return self.voxels

    def surface_extent(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-axis percentiles (``extent_percentiles``) of the seen cells' centres, each cell weighted by its views.

        A cell that ten views saw is surely the object's; one that a single
        view's bleeding mask added weighs a tenth as much. ``lo``/``hi``
        without cells.
        """
        cells = self.voxels
        if cells is None or len(cells) == 0:
            return self.lo, self.hi
        centres = (cells + 0.5) * self.voxel_size
        weights = np.ones(len(cells)) if self.counts is None else self.counts.astype(np.float64)
        lo, hi = (np.array([_weighted_percentile(centres[:, a], weights, q) for a in range(3)])
                  for q in self.extent_percentiles)  # fmt: skip
        return lo, hi

    def extent(self) -> tuple[np.ndarray, np.ndarray]:
        """The extent the relations compare: the union of the views' extents, less one outlier a side.

        Seen four times or more, each side of the box is the second most
        extreme of the views' (a single view whose mask bled onto the object
        above or beside, a detector's blob, moves it no more); seen fewer
        times, the plain union ``lo``/``hi``.
        """
        if len(self.view_lo) < 4:
            return self.lo, self.hi
        lo = np.sort(np.stack(self.view_lo), axis=0)[1]
        hi = np.sort(np.stack(self.view_hi), axis=0)[-2]
        return np.minimum(lo, hi), np.maximum(lo, hi)

    @property
    def centre(self) -> np.ndarray:
        """The reported position: the middle of :meth:`surface_extent` (see the module notes)."""
        lo, hi = self.surface_extent()
        return (lo + hi) / 2

    @property
    def label_scores(self) -> dict[str, float]:
        """Per label, its summed score over the observations: the mean score an observation gave it."""
        n = max(self.observations, 1)
        return {label: min(1.0, v / n) for label, v in self.votes.items()}

    def top_labels(self, k: int) -> list[tuple[str, float]]:
        """The k most voted ``(label, mean score)``; ties by name, so the order is deterministic."""
        n = max(self.observations, 1)
        ranked = sorted(self.votes.items(), key=lambda kv: (-kv[1], kv[0]))[:k]
        return [(label, min(1.0, v / n)) for label, v in ranked]

    @property
    def label(self) -> str:
        return self.top_labels(1)[0][0]

    @property
    def sigma(self) -> np.ndarray:
        return np.sqrt(self.var)


class _NodeView:
    """A node seen as an incoming observation (for node-to-node same-node detection)."""

    def __init__(self, node: GlobalNode, k: int) -> None:
        self.labels = tuple(node.top_labels(k))
        self.score = self.labels[0][1]
        self.mean, self.var, self.points, self.hist = node.mean, node.var, node.points, node.hist
        self.thumbnail, self.instance = node.thumbnail, None
        self.lo, self.hi = node.core()
        self.voxels, self.counts = node.voxels, node.counts
        self.observations = node.observations


class _VoxelIndex:
    """Uniform voxel hash of node extents: which nodes may hold a point."""

    def __init__(self, size: float) -> None:
        self.size = size
        self.cells: dict[tuple[int, int, int], set[int]] = {}
        self.of: dict[int, list[tuple[int, int, int]]] = {}

    def _range(self, lo: np.ndarray, hi: np.ndarray) -> list[tuple[int, int, int]]:
        a = np.floor(lo / self.size).astype(int)
        b = np.floor(hi / self.size).astype(int)
        return [(i, j, k) for i in range(a[0], b[0] + 1) for j in range(a[1], b[1] + 1) for k in range(a[2], b[2] + 1)]

    def put(self, key: int, lo: np.ndarray, hi: np.ndarray) -> None:
        self.drop(key)
        cells = self._range(lo, hi)
        for c in cells:
            self.cells.setdefault(c, set()).add(key)
        self.of[key] = cells

    def drop(self, key: int) -> None:
        for c in self.of.pop(key, ()):
            members = self.cells[c]
            members.discard(key)
            if not members:
                del self.cells[c]

    def query(self, lo: np.ndarray, hi: np.ndarray) -> set[int]:
        """Keys of the nodes registered in any cell that the box ``lo``-``hi`` touches."""
        out: set[int] = set()
        for c in self._range(lo, hi):
            members = self.cells.get(c)
            if members:
                out |= members
        return out


def _rivals(lo_a, hi_a, lo_b, hi_b, same_label: bool, min_overlap: float, min_area_ratio: float) -> bool:
    """Whether two extents are one place read twice (see :meth:`GlobalSceneGraph.resolve_overlaps`)."""
    lo_a, hi_a, lo_b, hi_b = (np.asarray(v, dtype=np.float64) for v in (lo_a, hi_a, lo_b, hi_b))
    side = np.clip(np.minimum(hi_a, hi_b) - np.maximum(lo_a, lo_b), 0.0, None)
    size_a, size_b = np.clip(hi_a - lo_a, 1e-9, None), np.clip(hi_b - lo_b, 1e-9, None)
    if same_label:
        inside = np.prod(side) / min(np.prod(size_a), np.prod(size_b))
        if inside >= 0.8:
            return True
    z_share = side[2] / min(size_a[2], size_b[2])
    area_a, area_b = size_a[0] * size_a[1], size_b[0] * size_b[1]
    xy_share = side[0] * side[1] / min(area_a, area_b)
    return bool(z_share >= min_overlap and xy_share >= min_overlap and min(area_a, area_b) / max(area_a, area_b) >= min_area_ratio)


def _hue_saturation(hist: np.ndarray) -> np.ndarray:
    """An HSV histogram (eq. 21, ``(h * c + s) * c + v``) summed over value: the hue-saturation histogram."""
    c = round(len(hist) ** (1 / 3))
    return hist.reshape(c, c, -1).sum(axis=2).reshape(-1) if c**3 == len(hist) else hist


def _weighted_percentile(values: np.ndarray, weights: np.ndarray, q: float) -> float:
    """The ``q``-th percentile of ``values`` counted with ``weights`` (the lowest value whose share reaches ``q``)."""
    order = np.argsort(values, kind="stable")
    cum = np.cumsum(weights[order])
    k = int(np.searchsorted(cum, q / 100.0 * cum[-1], side="left"))
    return float(values[order][min(k, len(order) - 1)])


def _boxes_touch(a: tuple[float, ...], b: tuple[float, ...], gap: float = 1.0) -> bool:
    """Whether two image boxes ``(x0, y0, x1, y1)`` overlap or lie within ``gap`` pixels of each other."""
    return a[0] <= b[2] + gap and b[0] <= a[2] + gap and a[1] <= b[3] + gap and b[1] <= a[3] + gap


def _extent(x) -> tuple[np.ndarray, np.ndarray]:
    """An object's extent, or a node's consensus extent."""
    return x.core() if isinstance(x, GlobalNode) else (x.lo, x.hi)


def _volume(lo: np.ndarray, hi: np.ndarray, grow: float = 0.0) -> float:
    return float(np.prod(np.clip(np.asarray(hi) - np.asarray(lo) + 2 * grow, 0.0, None)))


def box_overlap(lo_a: np.ndarray, hi_a: np.ndarray, lo_b: np.ndarray, hi_b: np.ndarray, grow: float = 0.0) -> tuple[float, float, float]:
    """``(intersection, volume a, volume b)`` of two axis-aligned boxes, each first grown by ``grow`` metres a side.

    >>> box_overlap(np.zeros(3), np.ones(3), np.full(3, 0.5), np.full(3, 2.0))
    (0.125, 1.0, 3.375)
    """
    la, ha = np.asarray(lo_a) - grow, np.asarray(hi_a) + grow
    lb, hb = np.asarray(lo_b) - grow, np.asarray(hi_b) + grow
    inter = float(np.prod(np.clip(np.minimum(ha, hb) - np.maximum(la, lb), 0.0, None)))
    return inter, float(np.prod(np.clip(ha - la, 0.0, None))), float(np.prod(np.clip(hb - lb, 0.0, None)))


class GlobalSceneGraph:
    """The global scene graph of one room, grown by :meth:`merge` one local graph at a time.

    Parameters
    ----------
    threshold : float
        Same-node threshold on ``s_total`` (paper: 0.5).
    w_label, w_color, w_position : float
        Weights of eq. 28 (paper: 0.375, 0.25, 0.375).
    top_k : int
        Labels a node keeps in ``C_o``.
    gate : float
        Metres by which extents are grown before their overlap is measured.
    min_extent_overlap : float
        The 3-D gate: an object and a node are compared only when the
        intersection of their grown extents is at least this share of the
        smaller one (see the module notes).
    label_gate : float
        The label gate: an object and a node whose top-k labels share none
        are compared only when the word similarity of their best labels is
        at least this.
    max_growth : float
        An object whose grown extent holds more than this many times the
        volume of a node seen at least twice is not compared with it.
    sigma_min : float
        Floor of ``sigma_o`` in eq. 25, metres.
    voxel_size : float
        Cell size of the candidate index, metres.
    merge_nodes : bool
        After a node grows, merge into it other nodes that now pass same-node
        detection against it (see :meth:`_absorb`).
    word_similarity : callable, optional
        ``(label_a, label_b) -> 1 - d_WV``; default the shared sentence-model
        similarity (loaded only when two candidates share no label).
    voxel_cell : float
        Edge, metres, of the grid of the objects' ``voxels`` (must match the
        local graphs').
    extent_percentiles : (float, float)
        Percentiles of a node's seen cells that bound :meth:`GlobalNode.surface_extent`.

    Examples
    --------
    >>> from tsm_kg.perception.local_graph import LocalObject
    >>> def obj(label, x, temp=0):
    ...     m = np.array([x, 0.0, 0.5])
    ...     return LocalObject(temp, ((label, 1.0),), (0, 0, 1, 1), m, np.full(3, 0.01), 10,
    ...                        np.ones(8), np.zeros((1, 1, 3), np.uint8), m - 0.2, m + 0.2, 0)
    >>> g = GlobalSceneGraph(word_similarity=lambda a, b: 0.0)
    >>> g.merge([obj("chair", 0.0), obj("chair", 2.0, 1)])
    {0: 0, 1: 1}
    >>> g.merge([obj("chair", 0.05)])          # the first chair again, seen 5 cm off
    {0: 0}
    >>> [(n.label, n.observations) for n in g.nodes.values()]
    [('chair', 2), ('chair', 1)]
    """

    def __init__(
        self,
        *,
        threshold: float = 0.5,
        w_label: float = 0.375,
        w_color: float = 0.25,
        w_position: float = 0.375,
        top_k: int = 5,
        gate: float = 0.1,
        min_extent_overlap: float = 0.2,
        label_gate: float = 0.7,
        max_growth: float = 4.0,
        sigma_min: float = 0.05,
        voxel_size: float = 0.5,
        merge_nodes: bool = True,
        word_similarity: LabelSim | None = None,
        voxel_cell: float = 0.05,
        extent_percentiles: tuple[float, float] = (2.0, 98.0),
    ) -> None:
        self.threshold = threshold
        self.weights = (w_label, w_color, w_position)
        self.top_k = top_k
        self.gate = gate
        self.min_extent_overlap = min_extent_overlap
        self.label_gate = label_gate
        self.max_growth = max_growth
        self.sigma_min = sigma_min
        self.word_similarity = word_similarity
        self.merge_nodes = merge_nodes
        self.voxel_cell = voxel_cell
        self.extent_percentiles = extent_percentiles
        self.nodes: dict[int, GlobalNode] = {}
        self.alias: dict[int, int] = {}
        self._index = _VoxelIndex(voxel_size)
        self._next = 0
        self.comparisons = 0
        self.created = 0
        self.frames = 0

    def _words(self, a: str, b: str) -> float:
        if self.word_similarity is None:
            self.word_similarity = word_vector_similarity()
        return self.word_similarity(a, b)

    def similarity(self, node: GlobalNode, obj: LocalObject, *, any_exposure: bool = False) -> tuple[float, float, float, float]:
        """``(s_label, s_color, s_position, s_total)`` of eqs. 22-28 for one node and one object.

        With ``any_exposure`` the histograms are compared over hue and
        saturation only (eq. 26 on the histograms summed over value): a node
        that another room's recording built was seen under that camera's
        exposure, which shifts every value bin.
        """
        s_label = label_similarity(node.top_labels(self.top_k), obj.labels, self._words)
        if any_exposure:
            s_color = color_similarity(_hue_saturation(node.hist), _hue_saturation(obj.hist))
        else:
            s_color = color_similarity(node.hist, obj.hist)
        s_pos = position_similarity(node.mean, np.maximum(node.sigma, self.sigma_min), obj.mean)
        w_l, w_c, w_p = self.weights
        return s_label, s_color, s_pos, w_l * s_label + w_c * s_color + w_p * s_pos  # eq. 28

    def compatible(self, labels_a: Sequence[tuple[str, float]], labels_b: Sequence[tuple[str, float]]) -> bool:
        """The label gate: the top-k sets share a label, or the best labels' word similarity reaches ``label_gate``."""
        if {lab for lab, _ in labels_a} & {lab for lab, _ in labels_b}:
            return True
        return self.label_gate <= 1.0 and self._words(labels_a[0][0], labels_b[0][0]) >= self.label_gate

    def overlap(self, a: LocalObject | GlobalNode | _NodeView, b: LocalObject | GlobalNode | _NodeView) -> float:
        """Intersection of the two grown extents (a node's: its :meth:`~GlobalNode.core`) over the smaller one."""
        (la, ha), (lb, hb) = _extent(a), _extent(b)
        inter, va, vb = box_overlap(la, ha, lb, hb, self.gate)
        small = min(va, vb)
        return inter / small if small > 0 else 0.0

    def candidates(self, obj: LocalObject | GlobalNode | _NodeView) -> list[GlobalNode]:
        """Nodes passing the 3-D gate against ``obj`` (grown extents overlapping enough), in node order."""
        o_lo, o_hi = _extent(obj)
        lo, hi = o_lo - self.gate, o_hi + self.gate
        out = []
        v_obj = _volume(o_lo, o_hi, self.gate)
        for key in sorted(self._index.query(lo, hi)):
            node = self.nodes[key]
            if node is obj or self.overlap(node, obj) < self.min_extent_overlap:
                continue
            # an observation far larger than a node seen more than once is not a view of it but a mask
            # that swallowed it with its surroundings (a detector's blob over an object and what is beside)
            if node.observations >= 2 and v_obj > self.max_growth * _volume(*node.core(), self.gate):
                continue
            out.append(node)
        return out

    def resolve(self, key: int) -> int:
        """The key a node lives on under after merges of nodes (itself if never absorbed)."""
        while key in self.alias:
            key = self.alias[key]
        return key

    def merge(self, objects: Iterable[LocalObject], *, group: int | None = None) -> dict[int, int]:
        """Merge one frame's local objects (of keyframe group ``group``); return ``temp_id -> node key``.

        Object-node pairs that pass both gates and the threshold are matched
        best first, each node and each object at most once. An object left
        over whose label a node matched in this frame shares, and whose extent
        lies mostly inside that node's, is a piece of the same object (a
        detector's mask split in two) and joins it; the rest become new nodes.
        """
        objects = list(objects)
        self.frames += 1
        pairs: list[tuple[float, int, int]] = []
        for i, obj in enumerate(objects):
            for node in self.candidates(obj):
                if not self.compatible(node.top_labels(self.top_k), obj.labels):
                    continue
                self.comparisons += 1
                total = self.similarity(node, obj)[3]
                if total > self.threshold:
                    pairs.append((total, i, node.key))
        pairs.sort(key=lambda t: (-t[0], t[1], t[2]))
        mapping: dict[int, int] = {}
        used: set[int] = set()
        for _total, i, key in pairs:
            if i in mapping or key in used:
                continue
            self._update(self.nodes[key], objects[i], group=group)
            mapping[i] = key
            used.add(key)
        matched = {key: objects[i] for i, key in mapping.items()}
        for i, obj in enumerate(objects):
            if i in mapping:
                continue
            host = self._split_host(obj, [(self.nodes[k], matched[k]) for k in sorted(used)])
            if host is not None:
                self._update(host, obj, observations=0, group=group, vote=False)
                mapping[i] = host.key
        for i, obj in enumerate(objects):
            if i not in mapping:
                mapping[i] = self._add(obj, group)
        for key in set(mapping.values()):
            self.nodes[key].seen_in.add(self.frames)
        if self.merge_nodes:
            for key in sorted(used):
                if key in self.nodes:
                    self._absorb(self.nodes[key])
        return {objects[i].temp_id: self.resolve(key) for i, key in sorted(mapping.items())}

    def _split_host(self, obj: LocalObject, matched: list[tuple[GlobalNode, LocalObject]]) -> GlobalNode | None:
        """The node matched in this frame that ``obj`` is a piece of, if any.

        A piece has the node's label, its box touches the box of the object
        that matched the node in this image (a mask cut in two leaves two
        abutting boxes), and its extent lies mostly inside the node's.
        """
        best, best_share = None, 0.6
        for node, other in matched:
            if node.label != obj.label or not _boxes_touch(obj.box, other.box):
                continue
            inter, v_obj, _ = box_overlap(obj.lo, obj.hi, *node.core(), self.gate)
            share = inter / v_obj if v_obj > 0 else 0.0
            if share >= best_share:
                best, best_share = node, share
        return best

    def _absorb(self, node: GlobalNode) -> None:
        """Merge into ``node`` the other nodes that now pass same-node detection against it.

        A node grows as views add to it; two nodes begun from two partial
        views of one large object (a bed seen from its two ends) then meet.
        Two nodes that one frame showed side by side are two objects and
        never merge (two chairs that a bad mask once bridged stay two). The
        older node (smaller key) survives, so ids stay stable.
        """
        changed = True
        while changed:
            changed = False
            view = _NodeView(node, self.top_k)
            for other in self.candidates(node):
                if other.seen_in & node.seen_in or not self.compatible(other.top_labels(self.top_k), view.labels):
                    continue
                self.comparisons += 1
                if self.similarity(other, view)[3] > self.threshold:
                    keep, gone = (node, other) if node.key < other.key else (other, node)
                    self._join(keep, gone)
                    node = keep
                    changed = True
                    break

    def absorb(self, node: GlobalNode) -> int:
        """Take a node built elsewhere (another room's graph): join the node it is the same as, else add it.

        The same gates and threshold decide as for an incoming object, colour
        compared over hue and saturation (another camera position, another
        exposure); the best passing node takes it. Returns the key it lives
        under here.
        """
        view = _NodeView(node, self.top_k)
        best = None
        for other in self.candidates(view):
            if not self.compatible(other.top_labels(self.top_k), view.labels):
                continue
            self.comparisons += 1
            total = self.similarity(other, view, any_exposure=True)[3]
            if total > self.threshold and (best is None or total > best[0]):
                best = (total, other)
        if best is None:
            key = self._next
            self._next += 1
            self.created += 1
            copy = GlobalNode(key, dict(node.votes), node.mean.copy(), node.var.copy(), node.points, node.hist.copy(),
                              node.thumbnail, node.lo.copy(), node.hi.copy(), node.observations, Counter(node.instances),
                              None if node.voxels is None else node.voxels.copy(), self.voxel_cell,
                              self.extent_percentiles, set(node.groups),
                              None if node.counts is None else node.counts.copy(), set(),
                              list(node.view_lo), list(node.view_hi))  # fmt: skip
            self.nodes[key] = copy
            self._index.put(key, *copy.core())
            return key
        self._join(best[1], node, drop=False)
        return best[1].key

    def resolve_overlaps(self, min_overlap: float = 0.5, min_area_ratio: float = 0.25, *,
                         same_label: bool = False) -> int:
        """Fold nodes that are rival readings of one object into the better supported one; return how many went.

        Two nodes (their :meth:`~GlobalNode.core` extents) are rivals when
        they share one place: their heights overlap by at least
        ``min_overlap`` of the shorter, their footprints by at least
        ``min_overlap`` of the smaller, and the smaller footprint holds at
        least ``min_area_ratio`` of the larger; or when they have the same
        label and one lies inside the other (a piece of an object that a split
        mask started and that never re-merged). A class confusion that began a
        node of its own is a rival; a cup on a table, a lamp on a nightstand
        (heights apart), a chair under a table or a book in a shelf (far
        smaller footprints, other labels) are not. The node observed more
        often survives (the older on a tie) and takes the other's votes, so
        the majority label wins. With ``same_label``, only nodes of one label
        are folded.
        """
        folded = 0
        changed = True
        while changed:
            changed = False
            for key in sorted(self.nodes):
                node = self.nodes[key]
                n_lo, n_hi = node.core()
                for other_key in sorted(self._index.query(n_lo, n_hi)):
                    if other_key == key or other_key not in self.nodes:
                        continue
                    other = self.nodes[other_key]
                    if same_label and node.label != other.label:
                        continue
                    if not _rivals(n_lo, n_hi, *other.core(), node.label == other.label, min_overlap, min_area_ratio):
                        continue
                    keep, gone = sorted((node, other), key=lambda n: (-n.observations, n.key))
                    self._join(keep, gone)
                    folded += 1
                    changed = True
                    break
                if changed:
                    break
        return folded

    def _join(self, keep: GlobalNode, gone: GlobalNode, *, drop: bool = True) -> None:
        """Merge node ``gone`` into ``keep`` (votes, Gaussian, histogram, points, extent, cells, support)."""
        for label, v in gone.votes.items():
            keep.votes[label] = keep.votes.get(label, 0.0) + v
        if gone.observations > keep.observations:
            keep.thumbnail = gone.thumbnail
        self._pool(keep, gone.mean, gone.var, gone.points)
        keep.hist = keep.hist + gone.hist
        keep.lo = np.minimum(keep.lo, gone.lo)
        keep.hi = np.maximum(keep.hi, gone.hi)
        keep.voxels, keep.counts = _union_cells(keep.voxels, keep.counts, gone.voxels, gone.counts)
        keep.observations += gone.observations
        keep.instances.update(gone.instances)
        keep.groups |= gone.groups
        keep.seen_in |= gone.seen_in
        keep.view_lo.extend(gone.view_lo)
        keep.view_hi.extend(gone.view_hi)
        self._index.put(keep.key, *keep.core())
        if drop:
            self._index.drop(gone.key)
            del self.nodes[gone.key]
            self.alias[gone.key] = keep.key

    def drop(self, key: int) -> None:
        """Remove a node (it went to another room, or it lacked support)."""
        self._index.drop(key)
        del self.nodes[key]

    def _add(self, obj: LocalObject, group: int | None = None) -> int:
        key = self._next
        self._next += 1
        self.created += 1
        votes: dict[str, float] = {}
        for label, score in obj.labels:
            votes[label] = votes.get(label, 0.0) + float(score)
        node = GlobalNode(
            key, votes, obj.mean.copy(), obj.var.copy(), obj.points, obj.hist.copy(), obj.thumbnail,
            obj.lo.copy(), obj.hi.copy(), voxels=getattr(obj, "voxels", None), voxel_size=self.voxel_cell,
            extent_percentiles=self.extent_percentiles, groups=set() if group is None else {group},
        )  # fmt: skip
        if node.voxels is not None:
            node.counts = np.ones(len(node.voxels), np.int64)
        node.view_lo.append(obj.lo.copy())
        node.view_hi.append(obj.hi.copy())
        if obj.instance is not None:
            node.instances[obj.instance] += 1
        self.nodes[key] = node
        self._index.put(key, *node.core())
        return key

    @staticmethod
    def _pool(node: GlobalNode, mean: np.ndarray, var: np.ndarray, points: int) -> None:
        n_o, n_c = node.points, points
        n = n_o + n_c
        if n <= 0:
            return
        pooled = (n_o * node.mean + n_c * mean) / n
        node.var = (n_o * (node.var + (node.mean - pooled) ** 2) + n_c * (var + (mean - pooled) ** 2)) / n
        node.mean = pooled
        node.points = n

    def _update(self, node: GlobalNode, obj: LocalObject, *, observations: int = 1, group: int | None = None,
                vote: bool = True) -> None:  # fmt: skip
        best_before = node.top_labels(1)[0][1]
        if vote:
            for label, score in obj.labels:
                node.votes[label] = node.votes.get(label, 0.0) + float(score)
        if obj.score > best_before:  # the best label now comes from the incoming object
            node.thumbnail = obj.thumbnail
        self._pool(node, obj.mean, obj.var, obj.points)
        node.hist = node.hist + obj.hist
        node.lo = np.minimum(node.lo, obj.lo)
        node.hi = np.maximum(node.hi, obj.hi)
        if observations:
            node.view_lo.append(np.asarray(obj.lo, dtype=np.float64).copy())
            node.view_hi.append(np.asarray(obj.hi, dtype=np.float64).copy())
        elif node.view_lo:  # a piece of a split mask widens the view it belongs to, the latest
            node.view_lo[-1] = np.minimum(node.view_lo[-1], obj.lo)
            node.view_hi[-1] = np.maximum(node.view_hi[-1], obj.hi)
        cells = getattr(obj, "voxels", None)
        node.voxels, node.counts = _union_cells(node.voxels, node.counts, cells, None if cells is None else np.ones(len(cells), np.int64))
        node.observations += observations
        if group is not None:
            node.groups.add(group)
        if obj.instance is not None:
            node.instances[obj.instance] += 1
        self._index.put(node.key, *node.core())

    def __len__(self) -> int:
        return len(self.nodes)

    def scene_objects(self, room_id: str, *, min_observations: int = 1,
                      keys: Iterable[int] | None = None) -> tuple[list[SceneObject], dict[int, str]]:  # fmt: skip
        """The nodes as :class:`~tsm_kg.model.SceneObject` with ids ``<room_id>_obj_<n>``.

        Only ``keys`` (default all) seen at least ``min_observations`` times
        are kept; ``n`` counts the kept nodes from 1 in creation order, so ids
        repeat exactly from run to run. Returns the objects and ``node key ->
        object id``.
        """
        wanted = None if keys is None else set(keys)
        objects: list[SceneObject] = []
        ids: dict[int, str] = {}
        for key in sorted(self.nodes):
            node = self.nodes[key]
            if node.observations < min_observations or (wanted is not None and key not in wanted):
                continue
            oid = f"{room_id}_obj_{len(objects) + 1}"
            ids[key] = oid
            top = node.top_labels(self.top_k)
            objects.append(
                SceneObject(
                    oid,
                    top[0][0],
                    tuple(float(x) for x in node.centre),
                    tuple(float(x) for x in node.sigma),
                    tuple((label, float(score)) for label, score in top),
                    int(node.points),
                )
            )
        return objects, ids


def _union_cells(a: np.ndarray | None, ca: np.ndarray | None, b: np.ndarray | None,
                 cb: np.ndarray | None) -> tuple[np.ndarray | None, np.ndarray | None]:  # fmt: skip
    """The union of two cell sets with their view counts added (a count of 1 where none is given)."""
    if b is None:
        return a, ca
    cb = np.ones(len(b), np.int64) if cb is None else cb
    if a is None:
        return b, cb
    ca = np.ones(len(a), np.int64) if ca is None else ca
    cells, inverse = np.unique(np.concatenate([a, b]), axis=0, return_inverse=True)
    return cells, np.bincount(inverse.reshape(-1), weights=np.concatenate([ca, cb]), minlength=len(cells)).astype(np.int64)

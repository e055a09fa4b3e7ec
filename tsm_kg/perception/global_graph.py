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
    """A node of the global scene graph (mutable while the room is being built)."""

    key: int
    label_scores: dict[str, float]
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

    def surface_extent(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-axis percentiles (``extent_percentiles``) of the centres of the seen cells; ``lo``/``hi`` without cells."""
        if self.voxels is None or len(self.voxels) == 0:
            return self.lo, self.hi
        centres = (self.voxels + 0.5) * self.voxel_size
        lo, hi = np.percentile(centres, self.extent_percentiles, axis=0)
        return lo, hi

    @property
    def centre(self) -> np.ndarray:
        """The reported position: the middle of :meth:`surface_extent` (see the module notes)."""
        lo, hi = self.surface_extent()
        return (lo + hi) / 2

    def top_labels(self, k: int) -> list[tuple[str, float]]:
        """The k best ``(label, score)``; ties by name, so the order is deterministic."""
        return sorted(self.label_scores.items(), key=lambda kv: (-kv[1], kv[0]))[:k]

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
        self.thumbnail, self.lo, self.hi, self.instance = node.thumbnail, node.lo, node.hi, None
        self.voxels = node.voxels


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
        Metres by which extents are grown before testing whether an object's
        and a node's extents meet (only such pairs are compared; see the
        module notes).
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
        gate: float = 0.15,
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

    def _words(self, a: str, b: str) -> float:
        if self.word_similarity is None:
            self.word_similarity = word_vector_similarity()
        return self.word_similarity(a, b)

    def similarity(self, node: GlobalNode, obj: LocalObject) -> tuple[float, float, float, float]:
        """``(s_label, s_color, s_position, s_total)`` of eqs. 22-28 for one node and one object."""
        s_label = label_similarity(node.top_labels(self.top_k), obj.labels, self._words)
        s_color = color_similarity(node.hist, obj.hist)
        s_pos = position_similarity(node.mean, np.maximum(node.sigma, self.sigma_min), obj.mean)
        w_l, w_c, w_p = self.weights
        return s_label, s_color, s_pos, w_l * s_label + w_c * s_color + w_p * s_pos  # eq. 28

    def candidates(self, obj: LocalObject | GlobalNode) -> list[GlobalNode]:
        """Nodes whose extent, grown by ``gate``, meets the object's extent, in node order."""
        lo, hi = obj.lo - self.gate, obj.hi + self.gate
        out = []
        for key in sorted(self._index.query(lo, hi)):
            node = self.nodes[key]
            if node is not obj and np.all(lo <= node.hi) and np.all(node.lo <= hi):
                out.append(node)
        return out

    def resolve(self, key: int) -> int:
        """The key a node lives on under after merges of nodes (itself if never absorbed)."""
        while key in self.alias:
            key = self.alias[key]
        return key

    def merge(self, objects: Iterable[LocalObject]) -> dict[int, int]:
        """Merge one frame's local objects; return ``temp_id -> node key``.

        Object-node pairs above the threshold are matched best first, each
        node and each object at most once; the objects left over become new
        nodes.
        """
        objects = list(objects)
        pairs: list[tuple[float, int, int]] = []
        for i, obj in enumerate(objects):
            for node in self.candidates(obj):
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
            self._update(self.nodes[key], objects[i])
            mapping[i] = key
            used.add(key)
        for i, obj in enumerate(objects):
            if i not in mapping:
                mapping[i] = self._add(obj)
        if self.merge_nodes:
            # nodes this frame saw side by side are distinct objects: they never absorb each other
            seen_now = set(mapping.values())
            for key in sorted(used):
                if key in self.nodes:
                    self._absorb(self.nodes[key], seen_now)
        return {objects[i].temp_id: self.resolve(key) for i, key in sorted(mapping.items())}

    def _absorb(self, node: GlobalNode, keep_apart: set[int]) -> None:
        """Merge into ``node`` the other nodes that now pass same-node detection against it.

        A node grows as views add to it; two nodes begun from two partial
        views of one large object (a bed seen from its two ends) then meet.
        The older node (smaller key) survives, so ids stay stable.
        """
        changed = True
        while changed:
            changed = False
            view = _NodeView(node, self.top_k)
            for other in self.candidates(node):
                if other.key in keep_apart:
                    continue
                self.comparisons += 1
                if self.similarity(other, view)[3] > self.threshold:
                    keep, gone = (node, other) if node.key < other.key else (other, node)
                    self._join(keep, gone)
                    if gone.key in keep_apart:  # the survivor now stands for an object of this frame
                        keep_apart.add(keep.key)
                    node = keep
                    changed = True
                    break

    def _join(self, keep: GlobalNode, gone: GlobalNode) -> None:
        self._update(keep, _NodeView(gone, len(gone.label_scores)), observations=gone.observations,
                     instances=gone.instances)  # fmt: skip
        self._index.drop(gone.key)
        del self.nodes[gone.key]
        self.alias[gone.key] = keep.key

    def _add(self, obj: LocalObject) -> int:
        key = self._next
        self._next += 1
        node = GlobalNode(
            key, dict(obj.labels), obj.mean.copy(), obj.var.copy(), obj.points, obj.hist.copy(), obj.thumbnail,
            obj.lo.copy(), obj.hi.copy(), voxels=getattr(obj, "voxels", None), voxel_size=self.voxel_cell,
            extent_percentiles=self.extent_percentiles,
        )  # fmt: skip
        if obj.instance is not None:
            node.instances[obj.instance] += 1
        self.nodes[key] = node
        self._index.put(key, node.lo, node.hi)
        return key

    def _update(self, node: GlobalNode, obj: LocalObject | _NodeView, *, observations: int = 1,
                instances: Counter | None = None) -> None:  # fmt: skip
        best_before = node.top_labels(1)[0][1]
        for label, score in obj.labels:
            node.label_scores[label] = max(score, node.label_scores.get(label, 0.0))
        if obj.score > best_before:  # the best label now comes from the incoming object
            node.thumbnail = obj.thumbnail
        n_o, n_c = node.points, obj.points
        n = n_o + n_c
        mean = (n_o * node.mean + n_c * obj.mean) / n
        node.var = (n_o * (node.var + (node.mean - mean) ** 2) + n_c * (obj.var + (obj.mean - mean) ** 2)) / n
        node.mean = mean
        node.points = n
        node.hist = node.hist + obj.hist
        node.lo = np.minimum(node.lo, obj.lo)
        node.hi = np.maximum(node.hi, obj.hi)
        cells = getattr(obj, "voxels", None)
        if cells is not None:
            node.voxels = cells if node.voxels is None else np.unique(np.concatenate([node.voxels, cells]), axis=0)
        node.observations += observations
        if instances is not None:
            node.instances.update(instances)
        elif obj.instance is not None:
            node.instances[obj.instance] += 1
        self._index.put(node.key, node.lo, node.hi)

    def __len__(self) -> int:
        return len(self.nodes)

    def scene_objects(self, room_id: str, *, min_observations: int = 1) -> tuple[list[SceneObject], dict[int, str]]:
        """The nodes as :class:`~tsm_kg.model.SceneObject` with ids ``<room_id>_obj_<n>``.

        Nodes seen fewer than ``min_observations`` times are left out; ``n``
        counts the kept nodes from 1 in creation order, so ids repeat exactly
        from run to run. Returns the objects and ``node key -> object id``.
        """
        objects: list[SceneObject] = []
        ids: dict[int, str] = {}
        for key in sorted(self.nodes):
            node = self.nodes[key]
            if node.observations < min_observations:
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
